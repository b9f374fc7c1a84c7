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
