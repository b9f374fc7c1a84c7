"""The reference solver core on systems with known answers."""
import math

import numpy as np
import pytest

from geodem.errors import UnstableRun
from geodem.solver.neighbors import bond_csr, build_neighbors
from geodem.solver.simulation import Simulation
from geodem.solver.walls import PLANE, Walls

E = 1e9
RHO = 2650.0
R = 1e-3


def test_neighbour_list_matches_brute_force():
    rng = np.random.default_rng(0)
    n = 400
    pos = rng.random((n, 3)) * 0.02
    rad = 0.5e-3 + 0.5e-3 * rng.random(n)
    skin = 2e-4
    s, p, b = bond_csr(n, np.array([0, 5], np.int32), np.array([1, 7], np.int32))
    start, nbr, bond = build_neighbors(pos, rad, skin, s, p, b)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    want = (d < rad[:, None] + rad[None] + skin) & ~np.eye(n, dtype=bool)
    got = np.zeros((n, n), bool)
    for i in range(n):
        got[i, nbr[start[i]:start[i + 1]]] = True
    assert np.array_equal(got, want)
    for i in range(n):
        for q in range(start[i], start[i + 1]):
            pair = {i, int(nbr[q])}
            expect = 0 if pair == {0, 1} else 1 if pair == {5, 7} else -1
            assert bond[q] == expect


def _pair(gap_fraction=-0.01, **kw):
    pos = np.array([[0.0, 0, 0], [2 * R * (1 + gap_fraction), 0, 0]])
    return Simulation(pos, np.full(2, R), RHO, E, damping=kw.pop("damping", "none"), **kw)


def test_contact_force_is_eq1_eq2():
    sim = _pair(-0.01)
    sim.advance(1)
    delta = 0.02 * R
    k = math.pi / 2 * E * R
    # after one step positions moved slightly; recompute from the force kernel input
    assert sim.force[0, 0] == pytest.approx(-k * delta, rel=1e-3)
    assert sim.force[1, 0] == pytest.approx(k * delta, rel=1e-3)
    assert sim.contacts.tolist() == [1, 1]


def test_elastic_collision_conserves_energy_and_viscous_restitution():
    # The force is clamped at zero (no attraction), which raises e slightly
    # above the linear-oscillator value at large zeta; at 0.05 they agree.
    for damping, zeta in (("none", 0.0), ("viscous", 0.05)):
        sim = _pair(0.001, damping=damping, viscous_damping=zeta)
        v0 = 0.5
        sim.vel[0, 0], sim.vel[1, 0] = v0, -v0
        sim.advance(4000)
        v_out = sim.vel[1, 0] - sim.vel[0, 0]
        e = v_out / (2 * v0)
        expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
        assert e == pytest.approx(expected, rel=0.002), damping


def test_local_damping_brings_a_clamped_particle_to_rest():
    w = Walls()
    w.add("floor", PLANE, [0, 0, 0], [0, 0, 1])
    w.add("roof", PLANE, [0, 0, 1.98 * R], [0, 0, -1])
    sim = Simulation(np.array([[0.0, 0, 0.995 * R]]), [R], RHO, E, walls=w, damping="local",
                     local_damping=0.7)
    sim.advance(3000)
    assert sim.pos[0, 2] == pytest.approx(0.99 * R, rel=1e-9)
    assert sim.kinetic_energy() < 1e-25
    undamped = Simulation(np.array([[0.0, 0, 0.995 * R]]), [R], RHO, E, walls=w, damping="none")
    undamped.advance(3000)
    assert undamped.kinetic_energy() > 1e-12


def test_wall_contact_and_reaction():
    w = Walls()
    w.add("floor", PLANE, [0, 0, 0], [0, 0, 1], stiffness_scale=0.5)
    pos = np.array([[0.0, 0.0, 0.99 * R]])
    sim = Simulation(pos, [R], RHO, E, walls=w, damping="none")
    sim.advance(1)
    f = 0.5 * math.pi / 2 * E * R * 0.01 * R
    assert sim.force[0, 2] == pytest.approx(f, rel=1e-3)
    assert sim.wall_force[0, 2] == pytest.approx(-f, rel=1e-3)
    assert sim.wall_contacts[0] == 1


def test_finite_plate_only_touches_inside_its_extent():
    w = Walls()
    w.add("plate", PLANE, [0, 0, 0], [0, 0, 1], half=(R, R))
    pos = np.array([[0.0, 0.0, 0.99 * R], [5 * R, 0.0, 0.99 * R]])
    sim = Simulation(pos, [R, R], RHO, E, walls=w, damping="none")
    sim.advance(1)
    assert sim.wall_contacts.tolist() == [1, 0]


def test_moving_wall_pushes_particle():
    w = Walls()
    w.add("piston", PLANE, [0, 0, -R], [0, 0, 1], velocity=(0, 0, 0.1))
    sim = Simulation(np.array([[0.0, 0, 0.5 * R]]), [R], RHO, E, walls=w, damping="local")
    sim.advance(20000)
    assert sim.pos[0, 2] > 0.5 * R + 0.5 * 20000 * sim.dt * 0.1


def test_kinematic_group_moves_with_its_velocity():
    pos = np.array([[0.0, 0, 0], [3 * R, 0, 0]])
    sim = Simulation(pos, [R, R], RHO, E)
    sim.set_groups(np.array([1, 0]), np.array([[0, 0, 0], [0.2, 0, 0]]))
    sim.advance(100)
    assert sim.pos[0, 0] == pytest.approx(0.2 * 100 * sim.dt)
    assert sim.pos[1, 0] == 3 * R


def test_too_large_time_step_raises_unstable_run():
    rng = np.random.default_rng(1)
    pos = rng.random((200, 3)) * 0.006
    sim = Simulation(pos, np.full(200, 0.55e-3), RHO, E, damping="none",
                     timestep_safety=8.0, check_interval=10)
    with pytest.raises(UnstableRun) as err:
        sim.advance(5000)
    assert err.value.step > 0
    assert "time step" in str(err.value)


def test_time_step_follows_stiffest_contact_and_lightest_particle():
    sim = Simulation(np.array([[0.0, 0, 0], [1.0, 0, 0]]), [R, 2 * R], RHO, E)
    m = RHO * 4 / 3 * math.pi * R ** 3
    k = math.pi / 2 * E * 1.5 * R
    assert sim.critical_timestep() == pytest.approx(math.sqrt(m / k))


def test_friction_spins_a_sliding_sphere():
    # two spheres in contact, one sliding over the other (no gravity: pressed
    # together by an initial overlap); friction must create spin and torque
    pos = np.array([[0.0, 0, 0], [0.0, 0, 1.99 * R]])
    sim = Simulation(pos, [R, R], RHO, E, friction=0.5, damping="none")
    sim.vel[1, 0] = 0.1
    sim.advance(5)
    assert abs(sim.omega[1, 1]) > 0 and abs(sim.omega[0, 1]) > 0
    assert sim.vel[1, 0] < 0.1
