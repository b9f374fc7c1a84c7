"""Gravity, contacts between bodies (Cundall-Strack friction with history), load cycles and
the stress limit: the parts of contract schema 7 that the bed of stones (issue 33) needs."""
import dataclasses
from pathlib import Path

import numpy as np
import pytest

from geodem.runtime import contract as C
from geodem.runtime.stop import StopRule
from geodem.solver.settings import Settings
from geodem.solver.simulation import Simulation
from geodem.specimen import Bonds, Particles, Specimen
from geodem.geometry.box import Box

R = 0.005
ROOT = Path(__file__).resolve().parents[2]


def test_a_free_fall_under_local_damping_accelerates_at_one_minus_lambda_g():
    """YADE's NewtonIntegrator damps the weight with the rest: a free sphere under
    damping 0.5 and g = 10 reached -5.000 m/s after 1 s there (measured with YADE 2023.02a);
    the reference solver gives the same."""
    s = Settings(density=2650, youngs_modulus=1e9, damping="local", damping_coefficient=0.5,
                 timestep=1e-4, gravity=(0.0, 0.0, -10.0), threads=1)
    sim = Simulation(np.zeros((1, 3)), np.array([0.01]), s)
    sim.advance(10000)
    assert sim.vel[0] == pytest.approx([0.0, 0.0, -5.0], abs=1e-9)


def _tripod_on_floor():
    """A floor of 8 x 8 fixed spheres (body 0) and three bonded spheres resting on it
    (body 1), just apart."""
    xs = np.arange(8) * 2 * R
    floor = np.array([[x, y, 0.0] for x in xs for y in xs])
    c = 3.5 * 2 * R
    tri = np.array([[c + 1.2 * R * np.cos(a), c + 1.2 * R * np.sin(a), 0.0]
                    for a in (0.0, 2.1, 4.2)])
    for t in tri:
        dh = np.linalg.norm(floor[:, :2] - t[:2], axis=1).min()
        t[2] = np.sqrt(max((2.001 * R) ** 2 - dh ** 2, 0.0))
    tri[:, 2] = tri[:, 2].max()
    pos = np.vstack([floor, tri])
    nf = len(floor)
    bi, bj = np.array([nf, nf, nf + 1]), np.array([nf + 1, nf + 2, nf + 2])
    rest = np.linalg.norm(pos[bj] - pos[bi], axis=1)
    bonds = Bonds(bi, bj, rest, np.full(3, np.pi / 2 * 1e9 * R), np.full(3, 1e9),
                  np.full(3, 1e9), np.zeros(3, bool))
    return pos, bonds, nf


def _slope(deg, friction, skin=0.3):
    pos, bonds, nf = _tripod_on_floor()
    a = np.radians(deg)
    s = Settings(density=2650, youngs_modulus=1e9, damping="local", damping_coefficient=0.3,
                 gravity=(9.81 * np.sin(a), 0.0, -9.81 * np.cos(a)), threads=1,
                 body_friction=friction, skin=skin)
    sim = Simulation(pos, np.full(len(pos), R), s, bonds=bonds,
                     bodies=np.r_[np.zeros(nf), np.ones(3)])
    sim.set_groups(np.r_[np.ones(nf, int), np.zeros(3, int)], np.zeros((2, 3)))
    sim.advance(30000)
    x = sim.pos[nf:, 0].mean()
    sim.advance(10000)
    return sim, sim.pos[nf:, 0].mean() - x, nf


def test_friction_between_bodies_holds_a_block_on_a_slope_and_without_it_the_block_slides():
    """mu = 0.5 on a 15 degree slope (tan 15 = 0.27): the tripod comes to rest (the
    tangential springs hold it; a history-free friction would let it creep); mu = 0: it
    slides."""
    held, moved, nf = _slope(15, 0.5)
    assert abs(moved) < 1e-7 and np.abs(held.vel[nf:]).max() < 1e-5
    assert np.abs(held.state.neighbours.shear).max() > 0
    _, slid, _ = _slope(15, 0.0)
    assert slid > 100 * 1e-7          # 30 um in the last 27 ms, still going


def test_the_tangential_history_survives_the_neighbour_list_rebuilds():
    """A small skin rebuilds the list many times while the block settles: it still holds."""
    sim, moved, nf = _slope(15, 0.5, skin=0.02)
    assert sim.n_rebuilds > 3 and abs(moved) < 1e-7


def _touching_unbonded_pairs(sim):
    """The pairs (i, j) of different bodies whose spheres overlap, by brute force."""
    d = np.linalg.norm(sim.pos[:, None] - sim.pos[None], axis=2)
    body = sim.state.particles.body
    i, j = np.nonzero((d < sim.radius[:, None] + sim.radius[None]) & (body[:, None] != body))
    return set(zip(i.tolist(), j.tolist()))


def test_a_running_bed_sees_what_a_fresh_one_sees_once_it_has_the_history():
    """After the list's rebuilds, every touching pair of two bodies is in the Verlet list,
    and the forces are those of a fresh Simulation at the same positions and velocities
    given the same tangential history: the list and its carried springs miss nothing. A
    fresh one without the history does not hold the block (the hand-off of a settled
    bed's positions alone loses what holds it, docs/bed.md)."""
    from geodem.solver import bodies
    sim, _, nf = _slope(15, 0.5, skin=0.02)
    assert sim.n_rebuilds > 3
    nl = sim.state.neighbours
    listed = {(i, int(nl.nbr[q])) for i in range(sim.n)
              for q in range(nl.start[i], nl.start[i + 1])}
    touching = _touching_unbonded_pairs(sim)
    assert touching and touching <= listed
    forces = {}
    for history in ("running", "carried", "none"):
        if history == "running":
            s = sim
        else:
            s = Simulation(sim.pos, sim.radius, sim.settings, bonds=sim.bonds,
                           bodies=sim.state.particles.body)
            s.set_groups(sim.group, sim.state.particles.group_vel)
            s.vel[:] = sim.vel
            if history == "carried":
                new = s.state.neighbours
                bodies.carry_shear(nl.start, nl.nbr, nl.shear, new.start, new.nbr, new.shear)
        s.advance(1)
        forces[history] = s.force[nf:].sum(axis=0) + s.mass[nf:].sum() * np.asarray(s.gravity)
    weight = sim.mass[nf:].sum() * 9.81
    assert np.linalg.norm(forces["carried"] - forces["running"]) < 1e-9 * weight
    assert np.linalg.norm(forces["none"] - forces["running"]) > 0.1 * weight


def _tripods_on_a_wall(deg, bodies):
    """Two bonded tripods apart on a frictional plane (mu = 0.5) under gravity tilted by
    ``deg``; ``bodies`` ids of the two. Returns (the simulation, drift of the last 27 ms)."""
    from geodem.solver.walls import PLANE, Wall, Walls
    tri = np.array([[1.2 * R * np.cos(a), 1.2 * R * np.sin(a), R] for a in (0.0, 2.1, 4.2)])
    pos = np.vstack([tri, tri + [6 * R, 0.0, 0.0]])
    bi, bj = np.array([0, 0, 1, 3, 3, 4]), np.array([1, 2, 2, 4, 5, 5])
    rest = np.linalg.norm(pos[bj] - pos[bi], axis=1)
    bonds = Bonds(bi, bj, rest, np.full(6, np.pi / 2 * 1e9 * R), np.full(6, 1e9),
                  np.full(6, 1e9), np.zeros(6, bool))
    walls = Walls()
    walls.add(Wall("floor", PLANE, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1.0, friction=0.5))
    a = np.radians(deg)
    s = Settings(density=2650, youngs_modulus=1e9, damping="local", damping_coefficient=0.3,
                 gravity=(9.81 * np.sin(a), 0.0, -9.81 * np.cos(a)), threads=1,
                 body_friction=0.5)
    sim = Simulation(pos, np.full(6, R), s, bonds=bonds, walls=walls,
                     bodies=np.repeat(bodies, 3))
    sim.advance(30000)
    x = sim.pos[:, 0].mean()
    sim.advance(10000)
    return sim, sim.pos[:, 0].mean() - x


def test_stones_rest_on_a_frictional_floor_by_a_spring_with_history():
    """Where bodies meet, a frictional wall's contacts keep a tangential spring as the
    stones' own contacts: two tripods hold on a 15 degree slope at mu = 0.5. One body (a
    rock, a single stone) keeps the history-free law, under which the same tripods creep
    down the slope at rest (its force vanishes with the sliding)."""
    held, moved = _tripods_on_a_wall(15, [0, 1])
    assert abs(moved) < 1e-7 and np.abs(held.walls.shear).max() > 0
    crept, slid = _tripods_on_a_wall(15, [0, 0])
    assert crept.walls.shear.shape[1] == 0 and slid > 100 * 1e-7


def test_particles_of_a_bed_do_not_spin():
    """Normal-only bonds cannot hold a sphere's turn: with bodies the rotations are off."""
    sim, _, _ = _slope(15, 0.5)
    assert not sim.law().rotation and sim.law().bodies


def test_a_specimen_keeps_its_bodies_and_older_files_read_without_any(tmp_path):
    p = Particles(np.array([[0.0, 0, 0], [0.01, 0, 0]]), np.full(2, R), 2650.0,
                  body=np.array([0, 1]))
    sp = Specimen(p, Bonds.empty(), Box((-0.01, -0.01, -0.01), (0.03, 0.02, 0.02)))
    sp.save(tmp_path / "s.npz")
    back = Specimen.load(tmp_path / "s.npz")
    assert back.particles.body.tolist() == [0, 1] and back.particles.n_bodies == 2
    # a format-2 file (no body): every particle of no body
    with np.load(tmp_path / "s.npz") as d:
        data = {k: d[k] for k in d.files if k != "body"}
    data["format_version"] = 2
    np.savez(tmp_path / "v2.npz", **data)
    assert Specimen.load(tmp_path / "v2.npz").particles.body.tolist() == [-1, -1]


def _stop(**kw):
    base = dict(rule="max_strain", max_strain=1.0, drop_fraction=0.5, min_strain_after_peak=0.0,
                max_steps=10, require_breaks=False)
    return C.Stop(**{**base, **kw})


def test_the_stress_limit_stops_a_run_and_zero_means_none():
    rule = StopRule(_stop(max_stress_Pa=100.0), 1.0, 1.0, 1)
    assert rule.update(0.0, 0.0, 0.0, 0) is None
    assert rule.update(0.01, 99.0, 0.0, 0) is None
    assert rule.update(0.02, 100.0, 0.0, 0) == "max_stress"
    free = StopRule(_stop(), 1.0, 1.0, 1)
    assert free.update(0.0, 0.0, 0.0, 0) is None and free.update(0.01, 1e12, 0.0, 0) is None


def test_cycles_and_bodies_are_checked_by_the_contract():
    with pytest.raises(C.ParseError, match="low_Pa < high_Pa"):
        C.Cycles.from_dict({"count": 2, "low_Pa": 5.0, "high_Pa": 1.0}, "cycles")
    with pytest.raises(C.ParseError, match="friction"):
        C.Bodies.from_dict({"friction": -1.0, "tangential_ratio": 0.25}, "bodies")
    with pytest.raises(C.ParseError, match="max_stress_Pa"):
        dataclasses.replace(_stop(), max_stress_Pa=-1.0).check("stop")


def test_both_engines_run_a_beds_parts_and_refuse_what_their_walls_cannot_be():
    from geodem.engines import liggghts_rules, yade_rules
    params = dataclasses.replace(_params(), gravity=(0.0, 0.0, -9.81))
    lc = _loadcase()
    cycling = dataclasses.replace(lc, cycles=C.Cycles(count=1, low_Pa=0.0, high_Pa=1.0))
    assert liggghts_rules.unsupported(cycling, params, bodies=True) is None
    assert yade_rules.unsupported(params, cycling, bodies=True) is None
    # a frictional plate: a bed's floor (bodies meet) is built, a rock's platen is not
    rough = dataclasses.replace(lc, plates=tuple(dataclasses.replace(p, friction=0.5)
                                                 for p in lc.plates))
    assert liggghts_rules.unsupported(rough, params, bodies=True) is None
    assert "frictional" in liggghts_rules.unsupported(rough, params, bodies=False)
    sleeper = dataclasses.replace(lc, plates=lc.plates[:1] + (dataclasses.replace(
        lc.plates[1], tangent=(1.0, 0.0, 0.0), half_extents=(0.01, 0.01)),))
    assert liggghts_rules.unsupported(sleeper, params, bodies=True) is None
    # what YADE's walls cannot be: a cylinder's planes, a frictional sleeper in a bed
    assert "bed.container" in yade_rules.unsupported_bed("cylinder", "oedometer", 0.0)
    assert "platen_friction" in yade_rules.unsupported_bed("box", "sleeper", 0.5)
    assert yade_rules.unsupported_bed("box", "sleeper", 0.0) is None


def _params():
    from geodem.scene.compile import params_from_scene
    from geodem.scene.schema import scene_from_dict
    scene = scene_from_dict({"material": {"preset": "granite"}})
    return params_from_scene(scene, _specimen(), _loadcase())


def _specimen():
    p = Particles(np.array([[0.0, 0, 0], [0.01, 0, 0]]), np.full(2, R), 2650.0)
    return Specimen(p, Bonds.empty(), Box((-0.01, -0.01, -0.01), (0.03, 0.02, 0.02)))


def _loadcase():
    from geodem.loadcases.common import loadcase, velocity_plate
    from geodem.scene.schema import scene_from_dict
    test = scene_from_dict({"material": {"preset": "granite"}}).test
    plates = (velocity_plate("bottom", (0, 0, -R), (0, 0, 1), (0, 0, 0), test),
              velocity_plate("top", (0, 0, R), (0, 0, -1), (0, 0, -1e-3), test))
    return loadcase(test, kind="crushing", axis=2, sign=1.0, groups=(), plates=plates,
                    measure=C.Measure(source="plate", name="top", opposite="bottom",
                                      area_m2=1e-4, length_m=0.01, lateral_axes=(0, 1)))


def test_liggghts_types_give_friction_between_stones_and_none_within_one():
    """A bed's atom types are each stone's copy of the radius classes: LIGGGHTS' friction
    per pair of types is then the bodies' between stones, 0 within a stone, a plate's own
    against any stone; k_t is the tangential ratio of k_n."""
    from geodem.engines import liggghts_deck as D
    r = np.array([1.0, 1.0, 1.5, 1.0, 1.5, 1.5]) * 1e-3
    body = np.array([0, 0, 0, 1, 1, 1])
    t, tr, tb = D.body_types(r, body, 0.005)
    assert len(tr) == 4 and list(tb) == [0, 0, 1, 1]
    assert len(set(t[:3]) & set(t[3:])) == 0            # no type shared by two stones
    kn = D.stiffness_table(tr, [1.0], 1e9)
    kt, mu = D.contact_tables(kn, tb, [0.5], C.Bodies(friction=0.6, tangential_ratio=0.25))
    a, b = t[0] - 1, t[3] - 1
    assert mu[a, b] == 0.6 and mu[a, t[2] - 1] == 0.0 and mu[4, a] == mu[a, 4] == 0.5
    assert np.array_equal(kt, 0.25 * kn)
    t1, _, tb1 = D.body_types(r, np.zeros(6, int), 0.005)   # one body: the classes alone
    assert (tb1 == -1).all() and D.contact_tables(kn, tb1, [0.0], None) == (None, None)


def test_a_beds_liggghts_deck_weighs_before_it_damps_and_does_not_spin():
    """fix gravity comes before the damping's addforce (Cundall's damping sees the weight,
    as the reference and YADE's NewtonIntegrator), fix nve (no rotation), tangential
    history in the pair style's include and the walls."""
    from geodem.engines import liggghts_deck as D
    inc = D.damping_increments(C.Damping(kind="local", coefficient=0.7))
    deck = D.render("deck.in.j2", skin="1.0", ghost_cutoff="1.0", dt="1e-7", half_dt="5e-8",
                    local_damping=inc, n_particles=1, n_bonds=0, n_types=1,
                    plates=[{"id": "p1", "name": "floor", "file": "p1.stl", "type": 2,
                             "velocity": ["0.0"] * 3, "servo": None}], groups=[],
                    contact_file="contact_bodies.in", tangential="history",
                    gravity=D._gravity((0.0, 0.0, -9.81)), integrator="nve")
    assert deck.index("fix             gravity free gravity 9.81 vector 0.0 0.0 -1.0") \
        < deck.index("fix             damping free addforce")
    assert "fix             integrate all nve\n" in deck
    assert "include         liggghts_inputs/contact_bodies.in" in deck
    assert "wall/gran model hooke/stiffness tangential history" in deck
    assert "tangential history" in (ROOT / "liggghts_inputs" / "contact_bodies.in").read_text()


def test_a_sleeper_is_a_solid_rectangle_and_a_membrane_plate_a_face():
    """A particle sliding sideways under a sleeper's edge meets the edge (its overlap grows
    from zero along the line from the edge): with the face rule alone it appeared at once
    three radii deep and the run blew up. (A pressure plate of a membrane keeps the face
    rule: its plates tile a surface.)"""
    from geodem.runtime.laws import block_contact
    from geodem.solver.walls import PLANE, Wall, Walls
    n, t1, t2, half = (0.0, 0.0, -1.0), (1.0, 0.0, 0.0), (0.0, -1.0, 0.0), (0.05, 0.05)
    ri = 0.003
    # under the face: the face's overlap along n
    assert block_contact((0.0, 0.0, -0.002), n, t1, t2, half, ri) == (
        pytest.approx(0.001), 0.0, 0.0, -1.0)
    # beside the edge, 2 mm below the face, 1 mm out: the edge pushes out and down
    d, *m = block_contact((0.051, 0.0, -0.002), n, t1, t2, half, ri)
    assert d == pytest.approx(ri - np.hypot(0.001, 0.002)) and m[0] > 0 and m[2] < 0
    assert block_contact((0.06, 0.0, -0.002), n, t1, t2, half, ri)[0] < 0
    # the solver: a particle moving in under the sleeper's edge meets it without a jump
    walls = Walls()
    walls.add(Wall("sleeper", PLANE, (0.0, 0.0, 0.01), n, 1.0, tangent=t1, half=half))
    s = Settings(density=2650, youngs_modulus=1e9, damping="none", threads=1, timestep=1e-7)
    sim = Simulation(np.array([[0.052, 0.0, 0.01 - 0.002]]), np.array([ri]), s, walls=walls)
    sim.set_groups(np.ones(1, int), np.array([[0.0, 0.0, 0.0], [-1.0, 0.0, 0.0]]))
    force = []
    for _ in range(40):             # 2 mm at 1 m/s, across the edge at x = 0.05
        sim.advance(500)
        force.append(float(np.linalg.norm(sim.walls.force[0])))
    k = np.pi / 2 * 1e9 * ri
    assert force[0] > 0 and max(force) == pytest.approx(k * 0.001, rel=1e-6)
    assert np.abs(np.diff(force)).max() < 0.2 * max(force)


def test_a_liggghts_deck_of_too_many_types_is_refused_with_a_tolerance_that_fits():
    """40 stones each of 30 radii spread by 2 % steps make 1200 types at the default 0.5 %
    (LIGGGHTS would not finish reading their tables): refused before a file is written,
    naming the --stiffness-tolerance that brings the types under the limit."""
    from geodem.engines import liggghts_deck as D
    from geodem.errors import GeodemError
    r = np.tile(1e-3 * 1.02 ** np.arange(30), 40)
    body = np.repeat(np.arange(40), 30)
    n = len(D.body_types(r, body, 0.005)[1])
    assert n > D.MAX_TYPES
    with pytest.raises(GeodemError, match=r"--stiffness-tolerance 0\.0[25]"):
        D.check_types(n, 1, r, body, 0.005)
    better = float(str(pytest.raises(GeodemError, D.check_types, n, 1, r, body, 0.005)
                       .value).split("--stiffness-tolerance ")[1].split()[0])
    D.check_types(len(D.body_types(r, body, better)[1]), 1, r, body, better)   # accepted
