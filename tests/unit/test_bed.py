"""The bed of stones' parts that need no run: the grading draw, the rigid part of a stone,
the deposition, fragments and Marsal's index (issue 33)."""
import numpy as np
import pytest

from geodem.analysis import bed as A
from geodem.construct import bed as B


def test_sizes_drawn_from_a_grading_reproduce_it_by_mass():
    sieves = np.array([0.0315, 0.040, 0.050, 0.063])
    passing = np.array([0.0, 0.3, 0.7, 1.0])
    d = B.sample_sizes(sieves, passing, 20000, np.random.default_rng(1))
    assert d.min() >= sieves[0] and d.max() <= sieves[-1]
    got = A.grading(d, d ** 3, sieves)
    assert got == pytest.approx(passing, abs=0.02)


def test_marsal_index_counts_the_mass_that_moved_to_finer_sieves():
    before = [0.0, 0.3, 0.7]
    assert A.marsal_index(before, before) == 0.0
    # 10 % of the mass from above the largest sieve into below the smallest
    after = [0.1, 0.4, 0.8]
    assert A.marsal_index(before, after) == pytest.approx(10.0)


def test_fragments_are_the_connected_sets_of_intact_bonds_and_their_mass_adds_up():
    bi, bj = np.array([0, 1, 3, 4]), np.array([1, 2, 4, 5])
    intact = np.array([True, False, True, True])
    lab = A.fragments(6, bi, bj, intact)
    assert lab[0] == lab[1] and lab[2] != lab[1] and lab[3] == lab[4] == lab[5]
    mass = np.arange(1.0, 7.0)
    t = A.fragment_table(lab, np.array([0, 0, 0, 1, 1, 1]), mass, 2650.0)
    assert len(t) == 3 and t["mass_kg"].sum() == pytest.approx(mass.sum())


def _lattice(nx):
    """A simple cubic lattice with face diagonals (rigid) and its bonds."""
    g = np.array([[x, y, z] for x in range(nx) for y in range(nx) for z in range(nx)], float)
    d = np.linalg.norm(g[:, None] - g[None], axis=2)
    i, j = np.nonzero(np.triu((d > 0) & (d < 1.5), 1))
    return g, i, j


def test_a_rigid_network_is_kept_whole_and_a_loose_grain_is_removed():
    g, i, j = _lattice(3)
    assert B.floppy_basis(g, i, j).shape[1] == 0
    assert B.rigid_part(g, i, j).all()
    # a grain hanging on two bonds swings: it goes, the rest stays
    pos = np.vstack([g, [[-1.0, 0.0, 0.0]]])
    bi, bj = np.r_[i, 27, 27], np.r_[j, 0, 1]
    keep = B.rigid_part(pos, bi, bj)
    assert not keep[27] and keep[:27].all()


def test_a_network_of_too_few_bonds_has_floppy_modes():
    g, i, j = _lattice(3)
    axis = np.abs(np.linalg.norm(g[j] - g[i], axis=1) - 1.0) < 1e-9   # cube edges only
    assert B.floppy_basis(g, i[axis], j[axis]).shape[1] > 0


def test_a_bed_is_loaded_not_failed_and_a_dynamic_one_says_so():
    from geodem.analysis.bed import bed_status
    m = {"status": "no_failure", "warnings": []}
    bed_status(m)
    assert m == {"status": "ok", "warnings": []}
    m = {"status": "no_data", "warnings": [], "no_data_reason": "every one of the 29 rows is "
         "dynamic: ..."}
    bed_status(m)
    assert m["status"] == "ok" and "not quasi-static" in m["warnings"][0]
    m = {"status": "failed_before_loading", "warnings": []}
    bed_status(m)
    assert m["status"] == "failed_before_loading"


def test_force_chains_are_the_normal_forces_between_stones():
    """Two particles of stones 0 and 1 overlap by 1 um: k delta with k = pi/2 E r_ij, on
    the line of centres; a third of stone 1 touching the second (the same stone) adds
    nothing; stones 2 and 0 overlap by 2 um elsewhere: a pair of its own, the strong one."""
    import math

    from geodem.analysis.force_chains import chain_statistics, chain_table, stone_contacts
    E, r = 10e9, 1e-3
    pos = np.array([[0, 0, 0], [2 * r - 1e-6, 0, 0], [4 * r - 2e-6, 0, 0],
                    [0, 0, 5 * r], [2 * r - 2e-6, 0, 5 * r]], float)
    radius = np.full(5, r)
    body = np.array([0, 1, 1, 2, 0])
    i, j, force, point = stone_contacts(pos, radius, body, E)
    pairs = {(int(a), int(b)) for a, b in zip(i, j)}
    assert pairs == {(0, 1), (3, 4)}
    k = 0.5 * math.pi * E * r
    f01 = force[[a == 0 and b == 1 for a, b in zip(i, j)]][0]
    assert f01 == pytest.approx([k * 1e-6, 0, 0], rel=1e-9)
    t = chain_table(pos, radius, body, E)
    assert list(zip(t["stone_a"], t["stone_b"])) == [(0, 1), (0, 2)]
    assert t["normal_force_N"].tolist() == pytest.approx([k * 1e-6, k * 2e-6], rel=1e-9)
    s = chain_statistics(t)
    assert s["stone_pairs"] == 2 and s["max_force_N"] == pytest.approx(k * 2e-6)
    assert s["strong_fraction"] == 0.5 and s["strong_force_share"] == pytest.approx(2 / 3)


class _Heap:
    """A stand-in for a settling Simulation: two stones of one particle each whose
    resultant is ``unbalance`` of their weight under the gravity it is given."""

    def __init__(self, unbalance):
        from types import SimpleNamespace
        self.unbalance, self.step, self.time = unbalance, 0, 0.0
        self.mass = np.array([1.0, 1.0])
        self.pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]])
        self.state = SimpleNamespace(particles=SimpleNamespace(body=np.array([0, 1])))
        self.gravity = (0.0, 0.0, -1.0)

    def advance(self, n):
        self.step += n

    @property
    def force(self):
        g = np.asarray(self.gravity)
        # contacts that carry the weight but for ``unbalance`` of it
        return -(1.0 - self.unbalance) * self.mass[:, None] * g

    def kinetic_energy(self):
        return 0.0


def test_a_heap_rests_under_a_multiple_of_gravity_only_on_the_scale_of_gravity_itself():
    """Under 1000 g an unbalance of 0.5 % of the weight there is 5 times the weight under
    g: what still moves keeps its momentum when gravity is brought down, so the phase
    goes on (to its budget); 5e-6 of the weight under 1000 g is 0.5 % under g: at rest."""
    from geodem.construct.settling import SETTLE_CHECK_STEPS, _settle_phase
    g = (0.0, 0.0, -9.81)
    moving = _Heap(0.005)
    ratio = _settle_phase(moving, g, 1000.0, 10 * SETTLE_CHECK_STEPS, 0.01, None)
    assert ratio == pytest.approx(5.0) and moving.step == 10 * SETTLE_CHECK_STEPS
    resting = _Heap(5e-6)
    ratio = _settle_phase(resting, g, 1000.0, 10 * SETTLE_CHECK_STEPS, 0.01, None)
    assert ratio == pytest.approx(0.005) and resting.step == SETTLE_CHECK_STEPS


def test_the_settling_tells_its_progress_on_stderr(capsys):
    """stdout is result.json alone under ``geodem run --json``: the settling's lines go to
    stderr with tqdm's bars (they went to stdout and broke the JSON)."""
    from geodem.construct.settling import SETTLE_CHECK_STEPS, _settle_phase
    _settle_phase(_Heap(0.5), (0.0, 0.0, -9.81), 1.0, 25 * SETTLE_CHECK_STEPS, 0.01, "x1")
    out, err = capsys.readouterr()
    assert out == "" and "settling (x1)" in err
