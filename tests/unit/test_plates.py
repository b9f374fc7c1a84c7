"""Walls and plates on the reference solver: velocity control and pressure control with a mass."""
import math

import numpy as np
import pytest

from geodem.solver.simulation import Simulation

from geodem.solver.settings import Settings
from geodem.solver.walls import Wall, PLANE, Walls

E = 1e9
RHO = 2650.0
R = 1e-3


def _plate_sim(walls, pos=((0.0, 0.0, 0.05),), damping="none", **kw):
    return Simulation(np.array(pos, float), np.full(len(pos), R), Settings(density=RHO, youngs_modulus=E, damping=damping, **kw), walls=walls)


@pytest.mark.parametrize("damping, factor", [("none", 1.0), ("local", 1.0 - 0.7)])
def test_a_free_plate_accelerates_as_pressure_times_area_over_mass(damping, factor):
    """Alone, ``m dv/dt = p A`` along the inward normal; Cundall damping (same as the
    particles') scales an accelerating force by ``1 - lambda``."""
    p, area, m = 2e5, 4e-6, 1e-4
    w = Walls()
    w.add(Wall("plate", PLANE, [0, 0, 0], [0, 0, 1], half=(R, R), control="pressure", pressure=p,
          area=area, mass=m))
    sim = _plate_sim(w, damping=damping, damping_coefficient=0.7)
    n = 500
    sim.advance(n)
    a = factor * p * area / m
    # semi-implicit Euler: v_k = k a dt, x_n = a dt^2 n (n + 1) / 2
    assert sim.walls.velocity[0, 2] == pytest.approx(n * a * sim.dt, rel=1e-12)
    assert sim.walls.point[0, 2] == pytest.approx(a * sim.dt ** 2 * n * (n + 1) / 2, rel=1e-12)
    assert sim.walls.velocity[0, :2].tolist() == [0.0, 0.0]
    assert np.abs(sim.wall_force).max() == 0.0  # nothing touched it
    assert sim.pos[0].tolist() == [0.0, 0.0, 0.05]


def test_a_pressure_plate_comes_to_rest_where_the_contact_carries_p_times_area():
    """A sphere between a fixed floor and a pressure plate: both contacts carry p A,
    each with its own stiffness of Eq. 2 (``scale pi/2 E r``)."""
    p, area, scale = 3e5, (2 * R) ** 2, 0.5
    mass = 5 * RHO * 4 / 3 * math.pi * R ** 3
    w = Walls()
    w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1]))
    w.add(Wall("plate", PLANE, [0, 0, 2 * R], [0, 0, -1], scale, half=(R, R), control="pressure",
          pressure=p, area=area, mass=mass))
    sim = _plate_sim(w, pos=((0.0, 0.0, R),), damping="local", damping_coefficient=0.7)
    sim.advance(6000)
    f = p * area
    k = math.pi / 2 * E * R
    d_floor, d_plate = f / k, f / (scale * k)
    assert sim.pos[0, 2] == pytest.approx(R - d_floor, abs=1e-6 * d_floor)
    assert sim.walls.point[1, 2] == pytest.approx(2 * R - d_floor - d_plate, abs=1e-6 * d_plate)
    assert sim.wall_force[1, 2] == pytest.approx(f, rel=1e-6)
    assert sim.wall_force[0, 2] == pytest.approx(-f, rel=1e-6)
    assert abs(sim.walls.velocity[1, 2]) < 1e-9
    assert sim.walls.velocity[0].tolist() == [0.0, 0.0, 0.0]


def test_velocity_walls_move_as_prescribed_whatever_pushes_them():
    v = 0.05
    w = Walls()
    w.add(Wall("piston", PLANE, [0, 0, -0.999 * R], [0, 0, 1], velocity=(0, 0, v)))
    w.add(Wall("fixed", PLANE, [0, 0, 0.999 * R], [0, 0, -1]))
    sim = _plate_sim(w, pos=((0.0, 0.0, 0.0),), damping="local")
    n = 400
    sim.advance(n)
    z = -0.999 * R
    for _ in range(n):
        z += v * sim.dt
    assert sim.walls.point[0, 2] == z  # the same sum, bit for bit
    assert sim.walls.point[1, 2] == 0.999 * R
    assert sim.walls.velocity.tolist() == [[0, 0, v], [0, 0, 0]]
    # the sphere, squeezed between them, pushes both back without effect
    assert sim.wall_force[0, 2] < -math.pi / 2 * E * R * 0.005 * R
    assert sim.wall_force[1, 2] > 0.0


def test_plates_fail_loudly_on_an_incomplete_or_mixed_control():
    w = Walls()
    with pytest.raises(ValueError, match="mass > 0 and area > 0"):
        w.add(Wall("a", PLANE, [0, 0, 0], [0, 0, 1], control="pressure", pressure=1e5, area=1e-6))
    with pytest.raises(ValueError, match="control='pressure'"):
        w.add(Wall("b", PLANE, [0, 0, 0], [0, 0, 1], mass=1.0))
    with pytest.raises(ValueError, match="control must be one of"):
        w.add(Wall("c", PLANE, [0, 0, 0], [0, 0, 1], control="force"))
    assert len(w) == 0


def test_a_seated_plane_starts_at_zero_force_and_pushes_from_the_start_gap():
    """Seated: the contact starts at min(r_i, gap_i) at the start; an unseated plane
    pushes with k (r_i - gap) at once."""
    over = 0.1 * R
    forces = {}
    for seated in (False, True):
        w = Walls()
        w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1], seated=seated))
        # the second sphere is clear of the floor: seating leaves it alone
        sim = _plate_sim(w, pos=((0.0, 0.0, R - over), (5 * R, 0.0, 1.5 * R)))
        sim.advance(1)
        forces[seated] = sim.wall_force[0, 2]
        if seated:
            assert sim.walls.seat[0].tolist() == [R - over, R]
    k = math.pi / 2 * E * R
    assert forces[False] == pytest.approx(-k * over, rel=1e-12)
    assert forces[True] == 0.0
    # pushed 0.05 r further into the seated floor: k times that
    w = Walls()
    w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1], seated=True))
    sim = _plate_sim(w, pos=((0.0, 0.0, R - over),))
    sim.pos[0, 2] -= 0.05 * R
    sim.advance(1)
    assert sim.wall_force[0, 2] == pytest.approx(-k * 0.05 * R, rel=1e-9)


def test_a_particle_sliding_on_a_plane_feels_coulomb_friction():
    """A glued sphere pressed into a fixed plane by 0.01 r, dragged along x: the plane
    is pulled along x by mu F_n (sliding: the regularised force is saturated); and
    below the saturation velocity by the dashpot c |v| (c = 2 sqrt(k m))."""
    mu, over = 0.4, 0.01 * R
    k = math.pi / 2 * E * R
    m = RHO * 4 / 3 * math.pi * R ** 3
    c = 2 * math.sqrt(k * m)
    for v, expect in ((1.0, mu * k * over), (1e-3 * mu * k * over / c,
                                             1e-3 * mu * k * over)):
        w = Walls()
        w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1], friction=mu))
        sim = _plate_sim(w, pos=((0.0, 0.0, R - over),))
        sim.set_groups([1], [[0, 0, 0], [v, 0, 0]])
        sim.advance(2)       # the frame's velocity is the particle's from the 2nd step
        assert sim.wall_force[0, 2] == pytest.approx(-k * over, rel=1e-9)
        assert sim.wall_force[0, 0] == pytest.approx(expect, rel=1e-9)
        assert sim.wall_force[0, 1] == 0.0


def test_wall_friction_spins_a_free_sphere_as_it_slides():
    """A free sphere shot along +x on a frictional floor it is pressed into: friction
    brakes it, and its torque ``(-r n) x F_t`` spins it towards rolling (omega_y > 0,
    as ``v_x = r omega_y`` without slip)."""
    w = Walls()
    w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1], friction=0.5, seated=True))
    sim = _plate_sim(w, pos=((0.0, 0.0, R - 0.01 * R),))
    sim.pos[0, 2] -= 0.01 * R          # pressed against the seated floor
    sim.state.particles.vel[0] = [1.0, 0.0, 0.0]
    sim.advance(20)
    assert sim.vel[0, 0] < 1.0
    assert sim.state.particles.omega[0, 1] > 0.0     # rolling: omega_y v_x > 0 on a floor
    assert abs(sim.state.particles.omega[0, 0]) < 1e-12


def test_seating_and_friction_are_checked():
    w = Walls()
    with pytest.raises(ValueError, match="friction must be >= 0"):
        w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1], friction=-0.1))
    from geodem.solver.walls import CYLINDER
    with pytest.raises(ValueError, match="only a plane can be seated"):
        w.add(Wall("mantle", CYLINDER, [0, 0, 0], [0, 0, 1], radius=1.0, seated=True))
