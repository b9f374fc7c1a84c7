"""``break_check.resolution`` on hand-built chains, where the answer can be written down.

A straight chain of bonded particles, every bond stretched by the same
amount (the same tensile force F), with strengths F / u: bond b is
overloaded by the factor u[b]. Positions are binary fractions, so that every
bond carries exactly the same force and overloads compare exactly.

- Static (no motion; the numba kernel ``forces.break_bonds`` and the numpy
  :class:`~geodem.runtime.breakage.BreakageEngine` on the same positions):
  "all" breaks every overloaded bond at once, "worst" the most overloaded
  one, "worst_per_particle" the most overloaded of each neighbourhood, and
  with damage (Eq. 7/8) "cascade" breaks in one check what "all" breaks over
  several checks at the same positions; ``progressive.count`` decides whether
  a cluster bond keeps a particle's strength up.
- Dynamic (the reference solver, ends held): after the worst bond breaks, the
  chain recoils and the other overloaded bonds unload before the next check,
  so "worst" breaks fewer bonds in total than "all".
"""

import numpy as np
import pytest

from geodem.specimen import Bonds
from geodem.solver import forces
from geodem.solver.simulation import Simulation
from geodem.solver.settings import Settings


E = 3.5e11
R = 2.0 ** -10                 # radius [m] (~1 mm), exact in binary
L = 2.0 * R                    # rest length: touching spheres (IL0)
STRETCH = 2.0 ** -16           # every chain bond is this much longer than L
K = 0.5 * np.pi * E * R        # Eq. 2
F = K * STRETCH                # the tension in every chain bond


def _chain(u, cluster_at=None):
    """Positions, radii and bonds of a chain along x with overloads ``u`` (one per bond);
    ``cluster_at``: an unbreakable, unloaded bond from that particle to one more particle."""
    u = np.asarray(u, float)
    n = len(u) + 1
    pos = np.zeros((n, 3))
    pos[:, 0] = np.arange(n) * (L + STRETCH)
    i, j = list(range(n - 1)), list(range(1, n))
    ft, breakable = list(F / u), [True] * (n - 1)
    if cluster_at is not None:
        pos = np.vstack([pos, pos[cluster_at] + [0.0, L, 0.0]])
        i.append(cluster_at)
        j.append(n)
        ft.append(F)
        breakable.append(False)
    m = len(i)
    bonds = Bonds(i, j, np.full(m, L), np.full(m, K), ft, np.full(m, 100.0 * F), breakable)
    return pos, np.full(len(pos), R), bonds


@pytest.fixture
def engines(numpy_breakage):
    """A function: the reference Simulation and the numpy engine (built as YADE builds
    it) on ``(pos, radius, bonds, resolution, alpha=0.0, count="all", interval=1)``."""
    def build(pos, radius, bonds, resolution, alpha=0.0, count="all", interval=1):
        sim = Simulation(pos, radius, Settings(density=2650.0, youngs_modulus=E, damping="local", alpha=alpha, b=4.0, variant="product", threads=1, bond_count=count, break_resolution=resolution, break_check_interval=interval, damping_coefficient=0.7), bonds=bonds)
        return sim, numpy_breakage(bonds, radius, alpha, count=count, resolution=resolution,
                                   interval=interval)
    return build


@pytest.fixture
def static_checks(engines):
    """A function ``(u, resolution, checks, alpha=0.0, count="all", cluster_at=None)``:
    bonds broken at each of ``checks`` checks at the same positions, by the kernel and
    by the numpy engine (asserted equal, with their modes)."""
    def run(u, resolution, checks, alpha=0.0, count="all", cluster_at=None):
        pos, radius, bonds = _chain(u, cluster_at)
        sim, eng = engines(pos, radius, bonds, resolution, alpha, count)
        out = []
        logged = 0
        for step in range(checks):
            forces.break_bonds(sim.state.particles, sim.state.bonds, sim.state.breaks, sim.law(), step)
            b, st, mode = sim.breaks_since(logged)
            logged += len(b)
            nb, nmode = eng.check(step, pos)
            assert np.array_equal(b, nb), (resolution, step, b, nb)
            assert np.all(mode == forces.MODE_TENSION) and np.all(nmode == forces.MODE_TENSION)
            assert np.all(st == step)
            out.append(b.tolist())
        np.testing.assert_array_equal(eng.intact, sim.intact)
        np.testing.assert_array_equal(eng.n, sim.n_bonds)
        return out
    return run


# Overloads: three bonds over strength at the first check; bond 0 the worst,
# bonds 3 and 4 share particle 4 (bond 3 the worse of them).
U = [1.3, 0.8, 0.8, 1.2, 1.1, 0.8, 0.6, 0.4]


@pytest.mark.parametrize("resolution,first", [("all", [0, 3, 4]), ("cascade", [0, 3, 4]),
                                              ("worst", [0]),
                                              ("worst_per_particle", [0, 3])])
def test_one_check_without_damage(static_checks, resolution, first):
    # alpha = 0: nothing weakens, so what does not break now never breaks at
    # these positions; cascade is "all".
    got = static_checks(U, resolution, 4)
    assert got[0] == first
    if resolution in ("all", "cascade"):
        assert got[1:] == [[], [], []]


def test_worst_breaks_one_bond_per_check_most_overloaded_first(static_checks):
    # At fixed positions the overloaded bonds go one check at a time, worst first.
    assert static_checks(U, "worst", 4) == [[0], [3], [4], []]
    # worst_per_particle: bond 4 waits for bond 3, its worse neighbour.
    assert static_checks(U, "worst_per_particle", 3) == [[0, 3], [4], []]


def test_ties_go_to_the_lowest_bond_index(static_checks):
    # bonds 0 and 1 share particle 1 and are overloaded exactly alike
    assert static_checks([1.2, 1.2, 0.5, 1.2], "worst", 1) == [[0]]
    assert static_checks([1.2, 1.2, 0.5, 1.2], "worst_per_particle", 1) == [[0, 3]]


def test_cascade_breaks_in_one_check_what_all_breaks_in_three(static_checks):
    # alpha = 1: a particle that lost one of its two bonds halves the strength
    # of its other bond (Eq. 7/8: (1 * 2 / (2 * 2))^1), so a bond at 0.8 of
    # its strength is then at 1.6, and one at 0.6 at 1.2 once its neighbour
    # went (bond 7, at 0.4 -> 0.8, survives).
    waves = [[0, 3, 4], [1, 2, 5], [6], []]
    assert static_checks(U, "all", 4, alpha=1.0) == waves
    assert static_checks(U, "cascade", 2, alpha=1.0) == [[0, 3, 4, 1, 2, 5, 6], []]


@pytest.mark.parametrize("count,cascade", [
    # a cluster bond at particle 6 counts: bond 6 sees (2 * 2) / (3 * 2) and
    # is at 0.6 / (2/3) = 0.9 after bond 5 broke: it holds
    ("all", [0, 3, 4, 1, 2, 5]),
    # breakable bonds only: particle 6 has lost one of two, bond 6 is at 1.2
    ("breakable", [0, 3, 4, 1, 2, 5, 6])])
def test_count_decides_what_a_cluster_bond_is_worth(static_checks, count, cascade):
    got = static_checks(U, "cascade", 2, alpha=1.0, count=count, cluster_at=6)
    assert got == [cascade, []]


# The dynamic chain: held at both ends; bonds 1 and 3 only just over their
# strength, bond 2 well over it.
U_DYN = [0.8, 1.005, 1.3, 1.01, 0.8]


@pytest.fixture
def pull(engines):
    """A function ``(resolution, steps=300)``: run the held chain; return the break log
    (bond, step) and the bond forces at step 1."""
    def run(resolution, steps=300):
        pos, radius, bonds = _chain(U_DYN)
        sim, eng = engines(pos, radius, bonds, resolution)
        group = np.zeros(len(pos), np.int32)
        group[[0, len(pos) - 1]] = 1
        sim.set_groups(group, np.zeros((2, 3)))
        f1 = None
        logged = 0
        for step in range(steps):
            before = sim.pos.copy()
            sim.advance(1)
            if step == 1:
                f1 = -sim.bond_f.copy()            # tension at the check of step 1
            b, st, _ = sim.breaks_since(logged)
            logged += len(b)
            nb, _ = eng.check(step, before)
            assert np.array_equal(b, nb), (resolution, step)
        b, st, _ = sim.breaks_since(0)
        return b.tolist(), st.tolist(), f1
    return run


def test_worst_lets_the_chain_unload_before_the_next_check(pull):
    b_all, st_all, _ = pull("all")
    assert b_all == [1, 2, 3] and st_all == [0, 0, 0]      # all at once
    b_w, st_w, f1 = pull("worst")
    assert b_w == [2] and st_w == [0]                       # the worst only
    # One step after bond 2 broke, bonds 1 and 3 were already below their
    # strengths (they had been above by 0.5 % and 1 %), and stayed so.
    strength = F / np.asarray(U_DYN)
    assert np.all(f1[[1, 3]] < strength[[1, 3]])
    assert np.all(f1[[1, 3]] > 0.98 * F)
    assert pull("worst_per_particle")[:2] == ([2], [0])
