"""The bonded rock model: Eq. 2, 5, 6, 7, 8, clusters, bond/contact exclusivity, lattice modulus."""
import math

import numpy as np
import pytest

from geodem.construct.bonding import bonded_pairs, make_bonds
from geodem.specimen import bond_statistics
from geodem.construct.clusters import stamp_clusters
from geodem.specimen import Bonds
from geodem.solver import forces
from geodem.solver.simulation import Simulation
from geodem.solver.settings import Settings

E = 350e9
RHO = 2650.0
R = 1e-3
RMT, RMC = 845e6, 2600e6


def _bond(pos, radius, rest="IL0", breakable=True, cluster_factor=1.0):
    b = make_bonds(pos, radius, E, RMT, RMC, rest, pairs=([0], [1]))
    if not breakable:
        b = Bonds(b.i, b.j, b.rest_length, b.stiffness * cluster_factor, b.f_tension,
                  b.f_compression, [False])
    return b


def _pair_sim(gap=-0.004, rest="IL0", breakable=True, r2=R, **kw):
    pos = np.array([[0.0, 0, 0], [R + r2 + gap * R, 0, 0]])
    rad = np.array([R, r2])
    b = _bond(pos, rad, rest, breakable)
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="none", **kw), bonds=b)
    return sim, b


# -- Eq. 2, 5, 6 ----------------------------------------------------------------

def test_eq2_eq5_eq6_values():
    pos = np.array([[0.0, 0, 0], [2.9e-3, 0, 0]])
    rad = np.array([1e-3, 2e-3])
    rij = 1.5e-3
    b0 = make_bonds(pos, rad, E, RMT, RMC, "IL0")
    b1 = make_bonds(pos, rad, E, RMT, RMC, "IL1")
    assert len(b0) == 1
    assert b0.stiffness[0] == pytest.approx(math.pi / 2 * E * rij, rel=1e-14)
    assert b0.rest_length[0] == pytest.approx(2.9e-3, rel=1e-14)
    assert b1.rest_length[0] == pytest.approx(3.0e-3, rel=1e-14)
    assert b0.f_tension[0] == pytest.approx(RMT * math.pi * rij ** 2, rel=1e-14)
    assert b0.f_compression[0] == pytest.approx(RMC * math.pi * rij ** 2, rel=1e-14)


def test_only_overlapping_pairs_unless_tolerance():
    pos = np.array([[0.0, 0, 0], [2.0e-3 * 0.999, 0, 0], [4.0e-3, 0, 0]])  # 1-2 gap 0.1 % r
    rad = np.full(3, 1e-3)
    i, j = bonded_pairs(pos, rad, 0.0)
    assert list(zip(i, j)) == [(0, 1)]
    i, j = bonded_pairs(pos, rad, 0.01)  # gap 2e-6 m < 0.01 r_ij
    assert list(zip(i, j)) == [(0, 1), (1, 2)]


def test_clusters_are_stiffer_and_unbreakable():
    pos = np.array([[0.0, 0, 0], [1.99e-3, 0, 0], [3.98e-3, 0, 0]])
    rad = np.full(3, 1e-3)
    b = make_bonds(pos, rad, E, RMT, RMC, cluster=np.array([0, 0, -1]),
                   cluster_stiffness_factor=5.0)
    k = math.pi / 2 * E * 1e-3
    assert b.stiffness.tolist() == pytest.approx([5 * k, k])
    assert b.breakable.tolist() == [False, True]


# -- breakage at exactly R_m pi r_ij^2 -------------------------------------------

def _check(pos, b, n_bonds=None, n_bonds0=None, alpha=0.0, bmax=4.0, sum_variant=False):
    m = len(b)
    mode = np.zeros(m, np.int8)
    nb_ = np.ones(2, np.int32) if n_bonds is None else np.asarray(n_bonds, np.int32)
    nb0 = nb_.copy() if n_bonds0 is None else np.asarray(n_bonds0, np.int32)
    forces.bond_breakage_check(pos, (b.i, b.j, b.rest_length, b.stiffness, b.f_tension,
                                     b.f_compression, b.breakable, np.ones(m, bool),
                                     np.zeros(m)),
                               (nb_, nb0), (alpha, bmax, sum_variant), mode)
    return mode


@pytest.mark.parametrize("sense", ["tension", "compression"])
def test_single_bond_threshold_is_exact(sense):
    r1, r2 = 1e-3, 1.4e-3
    pos0 = np.array([[0.0, 0, 0], [r1 + r2 - 1e-6, 0, 0]])
    b = make_bonds(pos0, np.array([r1, r2]), E, RMT, RMC, "IL0", pairs=([0], [1]))
    rij = 0.5 * (r1 + r2)
    fmax = (RMT if sense == "tension" else RMC) * math.pi * rij ** 2
    sgn = 1.0 if sense == "tension" else -1.0  # tension: stretch
    for factor, expect in ((1 - 1e-9, 0), (1 + 1e-9, 1 if sense == "tension" else 2)):
        d = b.rest_length[0] + sgn * factor * fmax / b.stiffness[0]
        pos = np.array([[0.0, 0, 0], [d, 0, 0]])
        assert _check(pos, b)[0] == expect, (sense, factor)


def test_the_branch_free_strength_test_is_eq6s_mode_test():
    """The bond pass counts with forces.outside the force_limits of the strengths
    (taken once per break), break_bonds decides with mode_at:
    they must agree on every force, at the thresholds, at zero and infinite
    strength, at f = +-0, the least doubles either side of it, and NaN."""
    import numba as nb

    @nb.njit
    def both(f, st, sc):
        lo, hi = forces.force_limits(st, sc)
        return forces.outside(f, lo, hi), forces.mode_at(f, st, sc)

    values = [0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0, 2.5, -2.5, 1e-300, -1e-300, math.inf,
              -math.inf, math.nan]
    strengths = [0.0, 5e-324, 1.0, 2.5, math.inf]
    for f in values:
        for st in strengths:
            for sc in strengths:
                over, mode = both(f, st, sc)
                assert over == (mode != forces.MODE_NONE), (f, st, sc)


@pytest.mark.parametrize("sense", ["tension", "compression"])
def test_single_bond_breaks_dynamically_at_its_strength(sense):
    """Pull (push) a bond apart with the loading frame: it breaks at R_m pi r^2."""
    sim, b = _pair_sim(gap=-0.004)
    v = 0.05 if sense == "tension" else -0.3  # ~ 500 and 2000 steps to failure
    sim.set_groups(np.array([1, 2]), np.array([[0, 0, 0], [0, 0, 0], [v, 0, 0]]))
    fmax = (b.f_tension if sense == "tension" else b.f_compression)[0]
    k = b.stiffness[0]
    for _ in range(20000):
        d_before = sim.pos[1, 0] - sim.pos[0, 0]
        sim.advance(1)
        if not sim.intact[0]:
            break
    assert not sim.intact[0]
    # checked before this step's move: the elastic force at d_before reached fmax,
    # one step earlier it had not
    f_at_break = k * abs(b.rest_length[0] - d_before)
    assert f_at_break >= fmax
    assert f_at_break - fmax <= k * abs(v) * sim.dt * 1.0001
    bond, step, mode = sim.breaks_since(0)
    assert bond.tolist() == [0] and mode.tolist() == [1 if sense == "tension" else 2]


# -- Eq. 7 / 8 on a hand-checked network -------------------------------------------

@pytest.mark.parametrize("variant,ratio", [("product", (3 * 4) / (4 * 5)),
                                           ("sum", (3 + 4) / (4 + 5))])
def test_progressive_factor_hand_checked(variant, ratio):
    # particle 0 had 4 bonds and lost 1, particle 1 had 5 and lost 1:
    # a = min(1.5 * (1 + 1), 4) = 3; factor = ratio^3
    factor = ratio ** 3
    pos0 = np.array([[0.0, 0, 0], [2e-3 - 1e-6, 0, 0]])
    b = make_bonds(pos0, np.full(2, 1e-3), E, RMT, RMC, pairs=([0], [1]))
    nb_, nb0 = [3, 4], [4, 5]
    for f, expect in ((1 - 1e-9, 0), (1 + 1e-9, 1)):
        d = b.rest_length[0] + f * factor * b.f_tension[0] / b.stiffness[0]
        pos = np.array([[0.0, 0, 0], [d, 0, 0]])
        got = _check(pos, b, nb_, nb0, alpha=1.5, bmax=4.0, sum_variant=variant == "sum")
        assert got[0] == expect


def test_progressive_exponent_is_capped_by_b():
    # 3 + 2 broken bonds: alpha * 5 = 7.5 > b = 4, so a = 4
    ratio = (2 * 3) / (5 * 5)
    pos0 = np.array([[0.0, 0, 0], [2e-3 - 1e-6, 0, 0]])
    b = make_bonds(pos0, np.full(2, 1e-3), E, RMT, RMC, pairs=([0], [1]))
    for f, expect in ((1 - 1e-9, 0), (1 + 1e-9, 2)):
        d = b.rest_length[0] - f * ratio ** 4 * b.f_compression[0] / b.stiffness[0]
        got = _check(np.array([[0.0, 0, 0], [d, 0, 0]]), b, [2, 3], [5, 5], 1.5, 4.0)
        assert got[0] == expect


def test_alpha_zero_means_no_damage():
    pos0 = np.array([[0.0, 0, 0], [2e-3 - 1e-6, 0, 0]])
    b = make_bonds(pos0, np.full(2, 1e-3), E, RMT, RMC, pairs=([0], [1]))
    d = b.rest_length[0] + 0.99 * b.f_tension[0] / b.stiffness[0]
    got = _check(np.array([[0.0, 0, 0], [d, 0, 0]]), b, [1, 1], [9, 9], alpha=0.0)
    assert got[0] == 0


def test_breaking_one_bond_weakens_the_neighbour_in_a_chain():
    """Chain 0-1-2 pulled at both ends by the frame: once one bond breaks, Eq. 7
    lowers the strength of bonds sharing its particles (checked via the solver)."""
    pos = np.array([[0.0, 0, 0], [1.998e-3, 0, 0], [3.996e-3, 0, 0], [1.998e-3, 1.998e-3, 0]])
    rad = np.full(4, 1e-3)
    b = make_bonds(pos, rad, E, RMT, RMC, pairs=([0, 1, 1], [1, 2, 3]))
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="none", alpha=1.5, b=4.0, variant="product"), bonds=b)
    assert sim.n_bonds0.tolist() == [1, 3, 1, 1]
    # break bond 0 by hand through the solver's own bookkeeping
    sim.intact[0] = False
    sim.n_bonds[[0, 1]] -= 1
    # bond 1 (1-2): a = 1.5 * (1 + 0) = 1.5, factor = (2*1 / (3*1))^1.5
    factor = (2.0 / 3.0) ** 1.5
    stretched = sim.pos.copy()
    stretched[2, 0] = pos[1, 0] + b.rest_length[1] + 1.001 * factor * b.f_tension[1] / b.stiffness[1]
    got = np.zeros(3, np.int8)
    forces.bond_breakage_check(stretched, (sim.bi, sim.bj, sim.rest, sim.kb, sim.ft, sim.fc,
                                           sim.breakable, sim.intact, np.zeros(3)),
                               (sim.n_bonds, sim.n_bonds0), (1.5, 4.0, False), got)
    assert got.tolist() == [0, 1, 0]



@pytest.mark.parametrize("over", [0.999, 1.001])
def test_the_solver_breaks_a_bond_at_its_damaged_strength_after_counts_set_by_hand(over):
    """The bond pass tests each bond against its damaged strength, derived from
    the counts at the start of every advance: counts lowered from Python count."""
    pos = np.array([[0.0, 0, 0], [1.998e-3, 0, 0], [3.996e-3, 0, 0], [1.998e-3, 1.998e-3, 0]])
    rad = np.full(4, 1e-3)
    b = make_bonds(pos, rad, E, RMT, RMC, pairs=([0, 1, 1], [1, 2, 3]))
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="none", alpha=1.5, b=4.0, variant="product"), bonds=b)
    sim.advance(1)  # strengths derived once, undamaged
    sim.intact[0] = False
    sim.n_bonds[[0, 1]] -= 1
    factor = (2.0 / 3.0) ** 1.5
    sim.pos[2, 0] = sim.pos[1, 0] + b.rest_length[1] + over * factor * b.f_tension[1] / \
        b.stiffness[1]
    sim.set_groups(np.ones(4, np.int32), np.zeros((2, 3)))  # held where they are
    sim.advance(1)
    assert bool(sim.intact[1]) == (over < 1.0)
    assert sim.intact[2]

# -- clusters never break; bond xor contact; broken bond -> contact ------------------

def test_cluster_bonds_never_break():
    sim, b = _pair_sim(gap=-0.004, breakable=False)
    sim.set_groups(np.array([1, 2]), np.array([[0, 0, 0], [0, 0, 0], [0.5, 0, 0]]))
    sim.advance(3000)  # stretched to ~ 10 x its tensile breaking force
    assert -sim.bond_f[0] > 5 * b.f_tension[0]
    assert sim.intact.all() and sim.n_log[0] == 0


def test_il0_gives_zero_force_and_no_contact_force_at_t0():
    sim, b = _pair_sim(gap=-0.01, rest="IL0")
    sim.set_groups(np.array([1, 1]), np.zeros((2, 3)))
    sim.advance(1)
    # overlapping by 1 % of r: a contact would push with k delta; the bond rules alone
    assert np.abs(sim.force).max() == 0.0


def test_bonded_pair_never_also_gets_a_contact_force():
    sim, b = _pair_sim(gap=-0.01, rest="IL1")
    sim.set_groups(np.array([1, 1]), np.zeros((2, 3)))
    sim.advance(1)
    k = b.stiffness[0]
    delta = 2 * R - (sim.pos[1, 0] - sim.pos[0, 0])
    # IL1: exactly the bond force k (r_i + r_j - d); a contact would double it
    assert sim.force[1, 0] == pytest.approx(k * delta, rel=1e-12)
    assert sim.force[0, 0] == pytest.approx(-k * delta, rel=1e-12)


def test_broken_bond_becomes_a_repulsive_contact():
    sim, b = _pair_sim(gap=-0.004, rest="IL0")
    sim.set_groups(np.array([1, 2]), np.array([[0, 0, 0], [0, 0, 0], [-0.02, 0, 0]]))
    while sim.intact[0]:
        sim.advance(1)
    assert sim.breaks_since(0)[2].tolist() == [2]  # compression
    d = sim.pos[1, 0] - sim.pos[0, 0]  # forces of a step use the positions before it
    sim.advance(1)
    k_contact = math.pi / 2 * E * R
    # contact law of Eq. 1 on the full overlap r_i + r_j - d
    assert sim.force[1, 0] == pytest.approx(k_contact * (2 * R - d), rel=1e-9)
    # pull apart past touching: a contact carries no tension
    sim.group_vel[2] = [0.5, 0, 0]
    sim.advance(2000)
    assert sim.pos[1, 0] - sim.pos[0, 0] > 2 * R
    assert np.abs(sim.force).max() == 0.0


# -- IL1 internal stress and the modulus of a regular lattice ------------------------

def _cubic(n, a, r):
    g = np.arange(n) * a
    pos = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    return pos, np.full(len(pos), r)


def _frame_force(sim, top):
    return sim.force[top, 2].sum()


def test_il1_gives_the_internal_stress_it_should():
    """A cubic lattice with overlap delta0 held by glued end layers: IL1 preloads
    every axial bond by k delta0, so the end layers feel sigma = k delta0 / a^2."""
    n, r = 4, 1e-3
    a = 2 * r * (1 - 0.004)
    pos, rad = _cubic(n, a, r)
    for rest, expect_zero in (("IL0", True), ("IL1", False)):
        b = make_bonds(pos, rad, E, RMT, RMC, rest)
        assert len(b) == 3 * n * n * (n - 1)
        sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="none"), bonds=b)
        top = np.nonzero(pos[:, 2] > (n - 1.5) * a)[0]
        bot = np.nonzero(pos[:, 2] < 0.5 * a)[0]
        g = np.zeros(len(pos), np.int32)
        g[bot], g[top] = 1, 2
        sim.set_groups(g, np.zeros((3, 3)))
        sim.advance(1)
        sigma = _frame_force(sim, top) / (n * n * a * a)
        k = b.stiffness[0]
        if expect_zero:
            assert abs(sigma) < 1e-9 * k * 0.008 * r / a ** 2
        else:
            assert sigma == pytest.approx(k * (2 * r - a) / a ** 2, rel=1e-9)


def test_modulus_of_a_bonded_cubic_lattice_matches_closed_form():
    """Simple cubic lattice, bonds along the axes: columns of springs in series,
    E = k / a (no lateral coupling), k = pi/2 E_b r, a ~ 2r -> E = pi/4 E_b."""
    from geodem.analysis.stress_strain import Analysis, stress_strain_metrics
    import pandas as pd
    n, r = 5, 1e-3
    a = 2 * r * (1 - 0.002)
    pos, rad = _cubic(n, a, r)
    b = make_bonds(pos, rad, E, RMT, RMC, "IL0")
    sim = Simulation(pos, rad, Settings(density=RHO, youngs_modulus=E, damping="local", damping_coefficient=0.7), bonds=b)
    top = np.nonzero(pos[:, 2] > (n - 1.5) * a)[0]
    bot = np.nonzero(pos[:, 2] < 0.5 * a)[0]
    g = np.zeros(len(pos), np.int32)
    g[bot], g[top] = 1, 2
    length = (n - 1) * a
    v = -1.0 * length * 20.0  # strain rate 20 /s
    sim.set_groups(g, np.array([[0, 0, 0], [0, 0, 0], [0, 0, v]]))
    rows = []
    for _ in range(60):
        sim.advance(200)
        strain = -v * sim.time / length
        rows.append({"axial_strain": strain,
                     "axial_stress_Pa": _frame_force(sim, top) / (n * n * a * a),
                     "bonds_broken_tension": 0, "bonds_broken_compression": 0,
                     "bonds_broken_cluster": 0,
                     "kinetic_energy_J": sim.kinetic_energy(),
                     "kinetic_energy_nonaffine_J": sim.kinetic_energy()})
    settings = Analysis((0.1, 0.9), 0.005, 1e-2, 1e-3, (), 0.5)
    m = stress_strain_metrics(pd.DataFrame(rows), "uniaxial_compression", settings, 0,
                              n * n * a * a * length)
    k = b.stiffness[0]
    assert m["youngs_modulus_Pa"] == pytest.approx(k / a, rel=0.01)
    assert k / a == pytest.approx(math.pi / 4 * E, rel=0.01)


# -- stamp clusters ----------------------------------------------------------------

def test_stamp_clusters_hit_the_free_fraction_and_are_deterministic():
    rng = np.random.default_rng(0)
    pos = rng.random((1500, 3)) * 0.01
    rad = np.full(1500, 0.4e-3)
    c1, info = stamp_clusters(pos, rad, np.random.default_rng(5), (1.5, 3.0), 0.25)
    c2, _ = stamp_clusters(pos, rad, np.random.default_rng(5), (1.5, 3.0), 0.25)
    assert np.array_equal(c1, c2)
    assert info["free_fraction"] == pytest.approx(0.25, abs=0.01)
    sizes = np.bincount(c1[c1 >= 0])
    assert sizes.min() >= 2 and len(sizes) == info["n_clusters"]
    st = bond_statistics(make_bonds(pos, rad, E, RMT, RMC, cluster=c1), 1500, c1)
    assert st["free_fraction"] == info["free_fraction"]
