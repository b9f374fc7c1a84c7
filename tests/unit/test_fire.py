"""FIRE relaxation: reaches a force-balanced rest, faster than damped dynamics."""
import numpy as np
import pytest

from geodem.errors import SceneError
from geodem.solver import fire
from geodem.solver.measure import unbalanced_force_ratio
from geodem.solver.simulation import Simulation
from geodem.solver.settings import Settings

E = 1e9
RHO = 2650.0


def test_power_reduction_matches_python():
    # numba once dropped reductions written inside an inner loop of a prange
    # body: the power came back 0 and FIRE stopped at every step.
    rng = np.random.default_rng(3)
    v, f = rng.normal(size=(500, 3)), rng.normal(size=(500, 3))
    g = np.zeros(500, np.int32)
    g[::7] = 1  # kinematic particles do not count
    got = fire.power(v, f, g)
    want = fire.power.py_func(v, f, g)
    assert np.allclose(got, want, rtol=1e-12)
    free = g == 0
    assert got[0] == pytest.approx(float((v[free] * f[free]).sum()), rel=1e-12)


def _grown_box(n=300, seed=0):
    """A box packing grown (Eq. 3) to a mean overlap of 1 %: jammed and far from rest."""
    from geodem.construct.domain import domain_walls
    from geodem.construct.packing import contact_time, initial_state
    from geodem.scene.schema import scene_from_dict
    sc = scene_from_dict({"run": {"seed": seed},
                          "material": {"preset": "granite", "youngs_modulus": "10 GPa"},
                          "packing": {"n_particles": n, "size": ["8 mm", "8 mm", "8 mm"]}})
    geometry, pos, rad = initial_state(sc, np.random.default_rng(seed))
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=10e9, damping="local", damping_coefficient=0.7), walls=domain_walls(geometry, 0.1))
    while sim.contact_stats()["mean_overlap_over_radius"] < 1e-2 or sim.contacts.mean() < 4:
        sim.growth_rate = 1e-3 / contact_time(sim.radius.mean(), RHO, 10e9)
        sim.dt = 0.2 * sim.critical_timestep()
        sim.advance(50)
    sim.growth_rate = 0.0
    return sim


def _copy(sim):
    twin = Simulation(sim.pos, sim.radius, Settings(density=RHO, youngs_modulus=sim.E, damping="local", damping_coefficient=0.7), walls=sim.walls)
    twin.vel[:] = sim.vel
    twin.dt = sim.dt
    return twin


def _steps_to_rest(sim, tol, chunk=100, budget=200_000):
    while sim.step < budget:
        sim.advance(chunk)
        cs = sim.contact_stats()
        ubf = unbalanced_force_ratio(sim.force, sim.group, cs["mean_contact_force"])
        if ubf < tol:
            return sim.step
    return None


def test_fire_relaxes_to_rest_in_fewer_steps_than_damping():
    damped = _grown_box()
    quick = _copy(damped)
    quick.start_fire()
    t0 = quick.time
    ke0 = damped.kinetic_energy()
    n_fire = _steps_to_rest(quick, 1e-3)
    n_damped = _steps_to_rest(damped, 1e-3)
    assert n_fire is not None and n_damped is not None
    assert n_fire < n_damped
    # at rest, not just slow, and still jammed
    assert quick.kinetic_energy() < 1e-3 * ke0
    assert quick.contacts.mean() > 4.0
    # time is the sum of FIRE's varying steps, not steps x the initial dt
    assert quick.time - t0 > n_fire * quick.dt
    assert quick.relax_time_step() > quick.dt


def test_fire_refuses_friction_and_growth():
    sim = Simulation(np.zeros((1, 3)), np.ones(1) * 1e-3, Settings(density=RHO, youngs_modulus=E, friction=0.5))
    with pytest.raises(ValueError, match="frictionless"):
        sim.start_fire()
    sim = Simulation(np.zeros((1, 3)), np.ones(1) * 1e-3, Settings(density=RHO, youngs_modulus=E))
    sim.start_fire()
    sim.growth_rate = 1.0
    with pytest.raises(ValueError, match="grow"):
        sim.advance(1)


def test_pack_with_friction_and_fire_names_the_field(small_packing_scene):
    from geodem.construct.packing import pack
    from geodem.scene.schema import scene_from_dict
    d = dict(small_packing_scene, material={"preset": "granite", "youngs_modulus": "10 GPa",
                                            "friction": 0.3})
    sc = scene_from_dict(d)
    with pytest.raises(SceneError, match="packing.relax_method"):
        pack(sc, progress=False)
