"""The reference solver core on systems with known answers."""
import math

import numpy as np
import pytest

from geodem.errors import UnstableRun
from geodem.solver.neighbors import NEIGHBOUR_CAPACITY, bond_csr, build_neighbors
from geodem.solver.simulation import Simulation
from geodem.solver.settings import Settings
from geodem.solver.walls import Wall, PLANE, Walls

E = 1e9
RHO = 2650.0
R = 1e-3


@pytest.mark.parametrize("box", [0.02, 0.006])
def test_neighbour_list_matches_brute_force_and_leaves_out_the_bonded_pairs(box):
    # box 0.006: crowded, most particles have more neighbours than the
    # rebuild's first visit lists (NEIGHBOUR_CAPACITY), so the second runs
    rng = np.random.default_rng(0)
    n = 400
    pos = rng.random((n, 3)) * box
    rad = 0.5e-3 + 0.5e-3 * rng.random(n)
    skin = 2e-4
    bi, bj = np.array([0, 5], np.int32), np.array([1, 7], np.int32)
    # the bonded pairs are close, so that the list would hold them
    pos[1], pos[7] = pos[0] + 1e-4, pos[5] + 1e-4
    s, _, p, _ = bond_csr(n, bi, bj)
    start, nbr = build_neighbors(pos, rad, skin, s, p)
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2)
    want = (d < rad[:, None] + rad[None] + skin) & ~np.eye(n, dtype=bool)
    want[bi, bj] = want[bj, bi] = False
    got = np.zeros((n, n), bool)
    for i in range(n):
        got[i, nbr[start[i]:start[i + 1]]] = True
    assert np.array_equal(got, want)
    assert (np.diff(start).max() > NEIGHBOUR_CAPACITY) == (box < 0.01)


def test_bond_csr_lists_each_particles_bonds_first_as_i_then_as_j():
    bi, bj = np.array([3, 0, 1, 0], np.int32), np.array([0, 2, 0, 1], np.int32)
    start, mid, partner, bond = bond_csr(4, bi, bj)
    assert start.tolist() == [0, 4, 6, 7, 8]
    # first the bonds it is the i of, then those it is the j of, each in bond order
    assert bond[start[0]:start[1]].tolist() == [1, 3, 0, 2]
    assert partner[start[0]:start[1]].tolist() == [2, 1, 3, 1]
    assert mid.tolist() == [2, 5, 6, 8]


def _pair(gap_fraction=-0.01, **kw):
    pos = np.array([[0.0, 0, 0], [2 * R * (1 + gap_fraction), 0, 0]])
    kw.setdefault("damping", "none")
    return Simulation(pos, np.full(2, R), Settings(density=RHO, youngs_modulus=E, **kw))


def test_contact_force_is_eq1_eq2():
    sim = _pair(-0.01)
    sim.advance(1)
    delta = 0.02 * R
    k = math.pi / 2 * E * R
    # after one step positions moved slightly; recompute from the force kernel input
    assert sim.force[0, 0] == pytest.approx(-k * delta, rel=1e-3)
    assert sim.force[1, 0] == pytest.approx(k * delta, rel=1e-3)
    assert sim.contacts.tolist() == [1, 1]



def test_contact_forces_without_and_with_the_branch_on_touching_agree_to_the_bit():
    """A particle with contacts the step before sums its list pairs without a
    test of touching (pairs apart add exact zeros), one without tests first:
    the same forces at the same positions either way."""
    rng = np.random.default_rng(3)
    n = 300
    pos = rng.random((n, 3)) * 0.012
    rad = 0.6e-3 + 0.4e-3 * rng.random(n)
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="none"))
    sim.set_groups(np.ones(n, np.int32), np.zeros((2, 3)))  # held: the same positions
    sim.advance(1)  # no contacts counted yet: the tested path
    first = (sim.force.copy(), sim.contacts.copy(), sim.max_ov.copy(), sim.virial.copy())
    assert 0 < (first[1] > 0).mean() < 1 and len(sim.nbr) > first[1].sum()
    sim.advance(1)  # particles that touched take the untested path
    for a, b in zip(first, (sim.force, sim.contacts, sim.max_ov, sim.virial)):
        assert np.array_equal(a, b)

def test_elastic_collision_conserves_energy_and_viscous_restitution():
    # The force is clamped at zero (no attraction), which raises e slightly
    # above the linear-oscillator value at large zeta; at 0.05 they agree.
    for damping, zeta in (("none", 0.0), ("viscous", 0.05)):
        sim = _pair(0.001, damping=damping, damping_coefficient=zeta)
        v0 = 0.5
        sim.vel[0, 0], sim.vel[1, 0] = v0, -v0
        sim.advance(4000)
        v_out = sim.vel[1, 0] - sim.vel[0, 0]
        e = v_out / (2 * v0)
        expected = math.exp(-math.pi * zeta / math.sqrt(1 - zeta ** 2))
        assert e == pytest.approx(expected, rel=0.002), damping


def test_local_damping_brings_a_clamped_particle_to_rest():
    w = Walls()
    w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1]))
    w.add(Wall("roof", PLANE, [0, 0, 1.98 * R], [0, 0, -1]))
    sim = Simulation(np.array([[0.0, 0, 0.995 * R]]), [R], Settings(density=RHO, youngs_modulus=E, damping="local", damping_coefficient=0.7), walls=w)
    sim.advance(3000)
    assert sim.pos[0, 2] == pytest.approx(0.99 * R, rel=1e-9)
    assert sim.kinetic_energy() < 1e-25
    undamped = Simulation(np.array([[0.0, 0, 0.995 * R]]), [R], Settings(density=RHO, youngs_modulus=E, damping="none"), walls=w)
    undamped.advance(3000)
    assert undamped.kinetic_energy() > 1e-12


def test_local_damping_is_yades_factor_to_the_bit():
    """f (1 - lam sign(f (v + f im dt / 2))), as YADE's NewtonIntegrator writes it, for
    forces that accelerate, brake or meet a particle at rest (the solver takes the
    factor by selects)."""
    import numba as nb

    from geodem.solver.integrate import local_damping
    damp = nb.njit(lambda f, v, im, dt, lam: local_damping(f, v, im, dt, lam))
    lam, im, dt = 0.7, 1.0 / 3.3e-6, 2.5e-7
    for f in (-2.0, -1e-300, 0.0, -0.0, 1e-300, 3.0, 1e6):
        for v in (-1.0, -1e-9, 0.0, 1e-9, 1.0):
            s = f * (v + 0.5 * dt * f * im)
            sign = (s > 0) - (s < 0)
            expect = f * (1.0 - lam * sign)
            got = damp(f, v, im, dt, lam)
            assert got == expect and math.copysign(1, got) == math.copysign(1, expect), (f, v)


def test_wall_contact_and_reaction():
    w = Walls()
    w.add(Wall("floor", PLANE, [0, 0, 0], [0, 0, 1], stiffness_scale=0.5))
    pos = np.array([[0.0, 0.0, 0.99 * R]])
    sim = Simulation(pos, [R], Settings(density=RHO, youngs_modulus=E, damping="none"), walls=w)
    sim.advance(1)
    f = 0.5 * math.pi / 2 * E * R * 0.01 * R
    assert sim.force[0, 2] == pytest.approx(f, rel=1e-3)
    assert sim.wall_force[0, 2] == pytest.approx(-f, rel=1e-3)
    assert sim.wall_contacts[0] == 1


def test_finite_plate_only_touches_inside_its_extent():
    w = Walls()
    w.add(Wall("plate", PLANE, [0, 0, 0], [0, 0, 1], half=(R, R)))
    pos = np.array([[0.0, 0.0, 0.99 * R], [5 * R, 0.0, 0.99 * R]])
    sim = Simulation(pos, [R, R], Settings(density=RHO, youngs_modulus=E, damping="none"), walls=w)
    sim.advance(1)
    assert sim.wall_contacts.tolist() == [1, 0]


def test_moving_wall_pushes_particle():
    w = Walls()
    w.add(Wall("piston", PLANE, [0, 0, -R], [0, 0, 1], velocity=(0, 0, 0.1)))
    sim = Simulation(np.array([[0.0, 0, 0.5 * R]]), [R], Settings(density=RHO, youngs_modulus=E, damping="local"), walls=w)
    sim.advance(20000)
    assert sim.pos[0, 2] > 0.5 * R + 0.5 * 20000 * sim.dt * 0.1


def test_kinematic_group_moves_with_its_velocity():
    pos = np.array([[0.0, 0, 0], [3 * R, 0, 0]])
    sim = Simulation(pos, [R, R], Settings(density=RHO, youngs_modulus=E))
    sim.set_groups(np.array([1, 0]), np.array([[0, 0, 0], [0.2, 0, 0]]))
    sim.advance(100)
    assert sim.pos[0, 0] == pytest.approx(0.2 * 100 * sim.dt)
    assert sim.pos[1, 0] == 3 * R


def test_too_large_time_step_raises_unstable_run():
    rng = np.random.default_rng(1)
    pos = rng.random((200, 3)) * 0.006
    sim = Simulation(pos, np.full(200, 0.55e-3), Settings(density=RHO, youngs_modulus=E, damping="none", timestep_safety=8.0, check_interval=10))
    with pytest.raises(UnstableRun) as err:
        sim.advance(5000)
    assert err.value.step > 0
    assert "time step" in str(err.value)


def test_time_step_follows_stiffest_contact_and_lightest_particle():
    sim = Simulation(np.array([[0.0, 0, 0], [1.0, 0, 0]]), [R, 2 * R], Settings(density=RHO, youngs_modulus=E))
    m = RHO * 4 / 3 * math.pi * R ** 3
    k = math.pi / 2 * E * 1.5 * R
    assert sim.critical_timestep() == pytest.approx(math.sqrt(m / k))


def test_friction_spins_a_sliding_sphere():
    # two spheres in contact, one sliding over the other (no gravity: pressed
    # together by an initial overlap); friction must create spin and torque
    pos = np.array([[0.0, 0, 0], [0.0, 0, 1.99 * R]])
    sim = Simulation(pos, [R, R], Settings(density=RHO, youngs_modulus=E, friction=0.5, damping="none"))
    sim.vel[1, 0] = 0.1
    sim.advance(5)
    assert abs(sim.omega[1, 1]) > 0 and abs(sim.omega[0, 1]) > 0
    assert sim.vel[1, 0] < 0.1


# -- the grouped-state kernels reproduce the 77-argument kernel's trajectories ---------

def _bonded_pull():
    """A bonded block pulled apart by its end layers, with friction, progressive failure,
    a side wall pressing in and a finite plate (local damping)."""
    from geodem.construct.bonding import make_bonds
    rng = np.random.default_rng(7)
    g = np.stack(np.meshgrid(np.arange(4), np.arange(4), np.arange(6), indexing="ij"), -1)
    pos = g.reshape(-1, 3) * 1.98 * R + rng.normal(0, 0.01 * R, (96, 3))
    rad = R * (1 + 0.05 * (rng.random(96) - 0.5))
    b = make_bonds(pos, rad, 5 * E, 2.5e6, 60e6, tolerance=0.05)
    w = Walls()
    w.add(Wall("side", PLANE, [-R * 1.02, 0, 0], [1, 0, 0], 0.5, velocity=(0.02, 0, 0)))
    w.add(Wall("plate", PLANE, [0, 3.99 * R * 1.98 + R * 1.01, 0], [0, -1, 0], 1.0,
          half=(3 * R, 3 * R)))
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, friction=0.3, damping="local", alpha=1.5, b=4.0, variant="product", damping_coefficient=0.7), bonds=b, walls=w)
    z = pos[:, 2]
    sim.set_groups(np.where(z < 0.5 * R, 1, np.where(z > 9.5 * R, 2, 0)),
                   np.array([[0, 0, 0], [0, 0, 0], [0, 0, 0.1]]))
    return sim


def _growing_in_a_cylinder():
    """Loose spheres growing by Eq. 4 (wall contacts counted) in a soft cylinder whose
    lid comes down (viscous damping)."""
    from geodem.solver.walls import CYLINDER
    rng = np.random.default_rng(8)
    g = np.stack(np.meshgrid(np.arange(-2, 3), np.arange(-2, 3), np.arange(1, 5), indexing="ij"),
                 -1).reshape(-1, 3) * 2.0 * R
    pos = g + rng.normal(0, 0.05 * R, g.shape)
    rad = 0.8 * R * (1 + 0.1 * rng.random(len(pos)))
    w = Walls()
    w.add(Wall("mantle", CYLINDER, [0, 0, 0], [0, 0, 1], 0.5, radius=6 * R))
    w.add(Wall("bottom", PLANE, [0, 0, 0.5 * R], [0, 0, 1], 0.5))
    w.add(Wall("top", PLANE, [0, 0, 9.5 * R], [0, 0, -1], 0.5, velocity=(0, 0, -0.01)))
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="viscous", damping_coefficient=0.1), walls=w)
    sim.growth_rate = 100.0
    sim.c_hat = 8.0
    sim.count_wall_contacts = True
    return sim


def _summary(sim, pos0):
    b, st, mode = sim.breaks_since(0)
    return {"displacement": float(np.linalg.norm(sim.pos - pos0, axis=1).sum()),
            "kinetic_energy": sim.kinetic_energy(), "radius_sum": float(sim.radius.sum()),
            "wall_force": float(np.abs(sim.wall_force).sum()),
            "wall_point": float(np.abs(sim.walls.point).sum()), "time": sim.time,
            "contacts": int(sim.contacts.sum() + sim.wall_contacts.sum()), "n_breaks": len(b),
            "first_breaks": [b[:6].tolist(), st[:6].tolist(), mode[:6].tolist()]}


# Made by the solver of commit 0d8aee6 (one 77-argument kernel, walls moved inline)
# with the systems above; the restructured solver gave the same bits on that machine.
PINNED = {
    "bonded": {"displacement": 0.0025427436037307235, "kinetic_energy": 0.009862950697035449,
               "radius_sum": 0.09604971742232193, "wall_force": 187.94572824483802,
               "wall_point": 0.00992900548880125, "time": 5.972555993651436e-05,
               "contacts": 265, "n_breaks": 176,
               "first_breaks": [[88, 197, 85, 91, 199, 82], [199, 199, 200, 200, 200, 201],
                                [1, 1, 1, 1, 1, 1]]},
    "growing": {"displacement": 0.20243770540992592, "kinetic_energy": 0.032982506275572795,
                "radius_sum": 0.08669700984425692, "wall_force": 80.94768600184572,
                "wall_point": 0.009996677056555983, "time": 0.0003322943443970414,
                "contacts": 25, "n_breaks": 0, "first_breaks": [[], [], []]},
    "fire": {"displacement": 0.2023536862372514, "kinetic_energy": 1.953629407568527e-20,
             "radius_sum": 0.08669700984425692, "wall_force": 2.7595376459626024e-07,
             "wall_point": 0.009996246393708632, "time": 0.0003753606291350044,
             "contacts": 1, "n_breaks": 0, "first_breaks": [[], [], []]},
}


def _assert_pinned(got, want):
    # Counts exactly; floats to 1e-9: libm's pow (Eq. 7) may differ in the last
    # bit between machines, and a failing block amplifies it.
    for key, value in want.items():
        if isinstance(value, float):
            assert got[key] == pytest.approx(value, rel=1e-9, abs=1e-30), key
        else:
            assert got[key] == value, key


def test_trajectories_are_those_of_the_ungrouped_solver():
    sim = _bonded_pull()
    pos0 = sim.pos.copy()
    sim.advance(260)
    _assert_pinned(_summary(sim, pos0), PINNED["bonded"])
    sim = _growing_in_a_cylinder()
    pos0 = sim.pos.copy()
    sim.advance(800)
    _assert_pinned(_summary(sim, pos0), PINNED["growing"])
    sim.growth_rate = 0.0
    sim.start_fire()
    sim.advance(300)
    _assert_pinned(_summary(sim, pos0), PINNED["fire"])


def _bonded_lattice(reverse=False, virial=True):
    """A bonded FCC prism with every fifth bond left out, so that some list
    pairs touch; squeezed at random, so that every bond pushes or pulls."""
    from geodem.construct.lattice import lattice_specimen
    from geodem.specimen import Bonds
    sp = lattice_specimen((3, 3, 3), jitter=0.01)
    b = sp.bonds
    keep = np.arange(len(b)) % 5 != 0
    order = np.flatnonzero(keep)[::-1] if reverse else np.flatnonzero(keep)
    bonds = Bonds(b.i[order], b.j[order], b.rest_length[order], b.stiffness[order],
                  b.f_tension[order], b.f_compression[order], b.breakable[order])
    pos = sp.particles.pos + np.random.default_rng(5).normal(0, 1e-6, sp.particles.pos.shape)
    return Simulation(pos, sp.particles.radius, Settings(density=RHO, youngs_modulus=E, virial=virial), bonds=bonds)


def test_the_elastic_pass_and_the_general_pass_agree_to_the_bit():
    """particle_forces sums an intact, elastic bonded specimen without its virial in
    its own loop (and its serial twin on one thread), anything else in the general
    one: the same forces, contacts and overlaps at the same positions."""
    from geodem.solver import gather
    sim = _bonded_lattice()
    st, law = sim.state, sim.law()
    p, b, nl, stats = st.particles, st.bonds, st.neighbours, st.stats
    assert len(b.i_first) == sim.n + 1
    gather.bond_forces(p, b, law, False, True, False)
    touched = stats.contacts.copy()
    csr = b._replace(i_first=np.zeros(0, np.int64))
    passes = {"elastic": lambda: gather.elastic_pass(p, b, nl, law, stats),
              "elastic_serial": lambda: gather.elastic_pass_serial(p, b, nl, law, stats),
              "general": lambda: gather.general_pass(p, b, nl, law, stats, True, False),
              # the per-particle CSR instead of the runs of i_first: the same bonds
              "general_csr": lambda: gather.general_pass(p, csr, nl, law, stats, True, False),
              "dispatch": lambda: gather.particle_forces(p, b, nl, law, stats, False, True)}
    out = {}
    for name, run in passes.items():
        p.force[:] = np.nan
        stats.contacts[:] = touched
        run()
        out[name] = (p.force.copy(), stats.contacts.copy(), stats.max_overlap.copy())
    assert (out["general"][1] > 0).any()          # some list pairs touch
    for name in passes:
        for a, c in zip(out["general"], out[name]):
            assert np.array_equal(a, c), name


def test_bonds_out_of_i_order_take_the_general_pass_and_the_same_forces():
    """Bonds not sorted by i have no run per particle (``i_first`` empty); the
    CSR gather adds the same bonds in another order: equal to rounding."""
    a, c = _bonded_lattice(), _bonded_lattice(reverse=True)
    assert len(c.state.bonds.i_first) == 0
    for sim in (a, c):
        sim.track_virial = False
        sim.advance(3)
    assert np.allclose(a.force, c.force, rtol=1e-9, atol=1e-12 * np.abs(a.force).max())


def test_mean_pressure_needs_the_virial_summed():
    sim = _bonded_lattice(virial=False)
    sim.advance(2)
    with pytest.raises(RuntimeError, match="track_virial"):
        sim.mean_pressure(1e-6)
    sim.track_virial = True
    sim.advance(1)
    assert sim.mean_pressure(1e-6) != 0.0


@pytest.mark.parametrize("setting, value", [("skin", 0.0), ("skin", -1.0), ("damping", "Local"),
                                            ("broken_contact", "x"), ("threads", -1),
                                            ("timestep_safety", 0.0), ("timestep", 0.0),
                                            ("damping_coefficient", 1.0),
                                            ("break_resolution", "best"), ("variant", "max")])
def test_a_simulation_refuses_a_setting_out_of_range_by_name(setting, value):
    """From Python as from a scene: a skin of zero or less used to rebuild the
    neighbour list before every step without taking one (advance never returned).
    A local damping coefficient of 1 stops every particle dead."""
    kw = {"damping": "local"} if setting == "damping_coefficient" else {}
    with pytest.raises(ValueError, match=f"Simulation {setting}: must be"):
        _pair(**kw, **{setting: value})
    with pytest.raises(ValueError, match="volume must be > 0"):
        _pair().mean_pressure(0.0)


def test_a_rotating_system_takes_the_pass_that_zeroes_the_torques():
    """Frictional walls turn rotations on with frictionless particles: the wall
    pass adds its torques to what the particle pass wrote, so that pass must
    write them (zeros here) and not leave the last step's."""
    from geodem.solver import gather
    sim = _bonded_lattice()
    st = sim.state
    p, b, nl, stats = st.particles, st.bonds, st.neighbours, st.stats
    law = sim.law()._replace(rotation=True)
    p.torque[:] = np.nan
    gather.particle_forces(p, b, nl, law, stats, False, True)
    assert np.array_equal(p.torque, np.zeros_like(p.torque))


def test_auto_threads_take_one_below_the_size_or_on_a_busy_machine():
    """threads = 0 was 'all cores': on a 2-core machine beside one busy process two threads
    stepped at 0.40x one thread at 10^3 particles, 0.89-0.96x from 4 800 on
    (benchmarks/results/threads.json); a 300-particle packing took 50.6 s against 0.27."""
    from geodem.solver.settings import AUTO_PARALLEL_PARTICLES, auto_threads
    big = AUTO_PARALLEL_PARTICLES
    assert auto_threads(300, cores=2, load=0.0) == 1
    assert auto_threads(big, cores=2, load=0.0) == 2          # an idle machine
    assert auto_threads(big, cores=2, load=1.0) == 1          # one core taken
    assert auto_threads(big, cores=8, load=3.2) == 5
    assert auto_threads(big, cores=1, load=0.0) == 1


def test_a_simulation_sets_its_own_thread_count():
    """threads = 0 after an earlier Simulation(threads=1) left numba at one thread."""
    import numba
    if numba.config.NUMBA_NUM_THREADS < 2:
        pytest.skip("numba has one thread here")
    _pair(threads=2)
    assert numba.get_num_threads() == 2
    _pair(threads=1)
    assert numba.get_num_threads() == 1
    _pair()                                 # auto, 2 particles: one
    assert numba.get_num_threads() == 1
