"""The numpy breakage engine (YADE's, LIGGGHTS's) and the numba kernel flag the same bonds.

Random bonded networks whose bonds sit near their strength (Eq. 6), with and
without progressive failure (Eq. 7/8, product and sum), for every
``break_check.resolution`` and both ``progressive.count``, and with the
option of a confinement-dependent strength (``confinement_friction`` =
tan(phi_b)): step the reference solver one step at a time and feed the
positions it checked to :class:`geodem.runtime.breakage.BreakageEngine`
(built by ``from_inputs``, as YADE builds it); every step both must break
the same bonds, in the same order, with the same modes. No YADE needed.

Then the option on a network whose answer is written down by hand: a bond
pulled between two particles that other bonds squeeze breaks at
``F_t + tan(phi_b) p_ij pi r_ij^2`` with the option and at ``F_t`` without,
in the kernel, the solver's step and the numpy engine; and the adaptive
check's ``near_fraction`` reads the confined strengths.
"""
import math


import numpy as np
import pytest

from geodem.specimen import Bonds
from geodem.runtime import contract as C



TAN30 = math.tan(math.radians(30.0))


def _network(seed, n_side=5, confinement_friction=0.0):
    """A jittered cubic network, bonded to its 6 (and some diagonal) neighbours, loaded
    so that the bond forces lie around their strengths (with ``confinement_friction``:
    their confined strengths, the confinement term taken off Eq. 6's part)."""
    rng = np.random.default_rng(seed)
    r = 1e-3
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    rest_pos = g * 2.0 * r
    n = len(rest_pos)
    d = np.linalg.norm(rest_pos[:, None] - rest_pos[None], axis=2)
    i, j = np.nonzero(np.triu((d > 0) & (d < 2.0 * r * 1.5)))
    rest = d[i, j]
    k = 0.5 * np.pi * 3.5e11 * r * np.ones(len(i))
    # Displace the particles randomly: bond forces k (L - d) of both signs.
    pos = rest_pos + rng.normal(0.0, 0.01 * r, rest_pos.shape)
    f = k * (rest - np.linalg.norm(pos[j] - pos[i], axis=1))
    scale = rng.uniform(0.7, 1.6, len(i))
    ft = np.maximum(np.abs(f), 1e-9) * scale
    fc = np.maximum(np.abs(f), 1e-9) * rng.uniform(0.7, 1.6, len(i))
    breakable = rng.random(len(i)) > 0.1          # some cluster bonds
    radius = np.full(n, r)
    if confinement_friction > 0:
        from types import SimpleNamespace
        from geodem.runtime.breakage import BreakageEngine
        eng = BreakageEngine(
            {"bond_i": i, "bond_j": j, "bond_rest_length": rest, "bond_stiffness": k,
             "bond_f_tension": ft, "bond_f_compression": fc, "bond_breakable": breakable,
             "radius": radius},
            C.Progressive(alpha=0.0, b=4.0, variant="product", count="all"),
            C.BreakCheck(mode="every", interval=1, near_fraction=0.9, resolution="all"),
            SimpleNamespace(confinement_friction=confinement_friction))
        c = eng.confinement(pos)
        assert (c > 0).sum() > len(c) / 4          # the option acts on many bonds
        ft = np.maximum(ft - c, 1e-9 * ft)
        fc = np.maximum(fc - c, 1e-9 * fc)
    bonds = Bonds(i, j, rest, k, ft, fc, breakable)
    return pos, radius, bonds


@pytest.mark.parametrize("count", C.BOND_COUNTS)
@pytest.mark.parametrize("resolution", C.BREAK_RESOLUTIONS)
@pytest.mark.parametrize("alpha,variant,seed,friction", [
    (0.0, "product", 1, 0.0), (1.5, "product", 2, 0.0), (1.5, "sum", 3, 0.0),
    (4.0, "product", 4, 0.0),
    # the confinement-dependent strength, with and without damage
    (0.0, "product", 5, TAN30), (1.5, "product", 6, TAN30)])
def test_numpy_engine_breaks_what_the_kernel_breaks(numpy_breakage, alpha, variant, seed,
                                                    friction, resolution, count):
    from geodem.solver.simulation import Simulation
    from geodem.solver.settings import Settings
    pos, radius, bonds = _network(seed, confinement_friction=friction)
    sim = Simulation(pos, radius, Settings(density=2650.0, youngs_modulus=3.5e11, damping="local", alpha=alpha, b=4.0, variant=variant, threads=1, bond_count=count, break_resolution=resolution, damping_coefficient=0.7, confinement_friction=friction), bonds=bonds)
    eng = numpy_breakage(bonds, radius, alpha, variant, count, resolution,
                         confinement_friction=friction)
    assert (eng.count, eng.resolution) == (count, resolution)
    np.testing.assert_array_equal(eng.n0, sim.n_bonds0)
    total = 0
    logged = 0
    several = 0                 # checks at which more than one bond broke
    for step in range(60):
        before = sim.pos.copy()
        sim.advance(1)
        b, st, mode = sim.breaks_since(logged)
        logged += len(b)
        # the same mean stresses, to the bit, as last computed (cascade: after its
        # last pass, from the bonds left)
        pressure = eng.pressures(before) if friction > 0 else None
        nb, nmode = eng.check(step, before)
        if friction > 0:
            if resolution == "cascade":
                pressure = eng.pressures(before)
            np.testing.assert_array_equal(sim.pressure, pressure)
        # the same bonds in the same order (cascade: pass by pass, bond order in each)
        assert np.array_equal(b, nb), f"step {step}: bonds differ"
        assert np.array_equal(mode.astype(np.int64), nmode), f"step {step}: modes differ"
        assert np.all(st == step)
        if resolution == "worst":
            assert len(b) <= 1
        several += len(b) > 1
        total += len(b)
    # the networks are built near failure: the comparison is not vacuous
    assert total > (20 if resolution != "worst" else 10)
    if resolution != "worst":
        assert several > 0
    assert np.array_equal(eng.intact, sim.intact)
    np.testing.assert_array_equal(eng.n, sim.n_bonds)
    assert not np.any(~eng.intact & ~bonds.breakable), "a cluster bond broke"


# -- the confinement-dependent strength on a network worked out by hand ----------------
R = 1e-3
E_B = 3.5e11
K_B = 0.5 * np.pi * E_B * R               # Eq. 2, r_ij = R
L_B = 2.0 * R                             # rest length (IL1-like: touching spheres)
F_T = 845e6 * np.pi * R ** 2              # Eq. 6, R_mT pi r_ij^2
F_SIDE = 10.0 * F_T                       # the squeeze of the side bonds


def _squeezed(stretch):
    """Bond 0 (particles 0-1, along x) pulled by ``stretch`` beyond its rest length; its two
    particles squeezed by the unbreakable bonds 1 (0-2) and 2 (1-3), along y, each
    pushing with F_SIDE. (pos, radius, bonds)."""
    d_side = L_B - F_SIDE / K_B
    d = L_B + stretch
    pos = np.array([[0.0, 0.0, 0.0], [d, 0.0, 0.0], [0.0, d_side, 0.0], [d, d_side, 0.0]])
    bonds = Bonds([0, 0, 1], [1, 2, 3], np.full(3, L_B), np.full(3, K_B),
                  np.full(3, F_T), np.full(3, 3.0 * F_T), [True, False, False])
    return pos, np.full(4, R), bonds


def _by_hand(stretch, phi_deg):
    """(tension in bond 0, its confined strength) by hand: p_0 = p_1 = (f_0 d_0 / 2 +
    F_SIDE d_side / 2) / (3 V), V = 4/3 pi R^3; strength F_T + tan(phi) p_01 pi R^2."""
    d = L_B + stretch
    d_side = L_B - F_SIDE / K_B
    f0 = K_B * (L_B - d)                                 # < 0: tension
    p = (0.5 * f0 * d + 0.5 * F_SIDE * d_side) / (4.0 * np.pi * R ** 3)
    return -f0, F_T + math.tan(math.radians(phi_deg)) * max(p, 0.0) * np.pi * R ** 2


def _threshold(phi_deg):
    """The stretch at which bond 0's tension reaches its confined strength (bisection)."""
    lo, hi = 0.0, 20.0 * F_T / K_B
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        f, s = _by_hand(mid, phi_deg)
        lo, hi = (mid, hi) if f < s else (lo, mid)
    return 0.5 * (lo + hi)


def _breaks(stretch, friction, numpy_breakage):
    """What bond 0 does at ``stretch``: (kernel static check, solver step, numpy engine),
    each the list of the bonds broken; and the kernel's particle pressures."""
    from geodem.solver import forces
    from geodem.solver.settings import Settings
    from geodem.solver.simulation import Simulation
    pos, radius, bonds = _squeezed(stretch)
    settings = Settings(density=2650.0, youngs_modulus=E_B, damping="local", threads=1,
                        confinement_friction=friction)
    out = []
    sim = Simulation(pos, radius, settings, bonds=bonds)
    if friction > 0:
        forces.confinement_terms(sim.state.particles, sim.state.bonds, sim.law())
    forces.break_bonds(sim.state.particles, sim.state.bonds, sim.state.breaks, sim.law(), 0)
    out.append(sim.breaks_since(0)[0].tolist())
    pressure = sim.pressure.copy()
    sim = Simulation(pos, radius, settings, bonds=bonds)
    sim.advance(1)                          # the fused check of the run loop, at rest
    out.append(sim.breaks_since(0)[0].tolist())
    eng = numpy_breakage(bonds, radius, 0.0, confinement_friction=friction)
    out.append(eng.check(0, pos)[0].tolist())
    return out, pressure


@pytest.mark.parametrize("phi", [10.0, 30.0])
def test_a_squeezed_bond_breaks_at_its_confined_strength(numpy_breakage, phi):
    friction = math.tan(math.radians(phi))
    s_star = _threshold(phi)
    f, strength = _by_hand(s_star, phi)
    assert strength > 1.3 * F_T and f == pytest.approx(strength, rel=1e-12)
    # the mean stresses by hand (the tension of bond 0 counts against the squeeze)
    _, pressure = _breaks(s_star * (1 - 1e-6), friction, numpy_breakage)
    d_side = L_B - F_SIDE / K_B
    p_side = 0.5 * F_SIDE * d_side / (4.0 * np.pi * R ** 3)
    f0 = K_B * (L_B - (L_B + s_star * (1 - 1e-6)))
    p_01 = p_side + 0.5 * f0 * (L_B + s_star * (1 - 1e-6)) / (4.0 * np.pi * R ** 3)
    np.testing.assert_allclose(pressure, [p_01, p_01, p_side, p_side], rtol=1e-12)
    # holds just below, breaks (in tension) just above, in all three
    assert _breaks(s_star * (1 - 1e-6), friction, numpy_breakage)[0] == [[], [], []]
    assert _breaks(s_star * (1 + 1e-6), friction, numpy_breakage)[0] == [[0], [0], [0]]
    # without the option it breaks at F_T: at 1.001 F_T, far below the confined strength
    s_t = 1.001 * F_T / K_B
    assert _breaks(s_t, 0.0, numpy_breakage)[0] == [[0], [0], [0]]
    assert _breaks(s_t, friction, numpy_breakage)[0] == [[], [], []]
    assert _breaks(0.999 * F_T / K_B, 0.0, numpy_breakage)[0] == [[], [], []]


def test_the_adaptive_check_reads_the_confined_strength(numpy_breakage):
    """break_check.mode = "adaptive" (YADE, LIGGGHTS' chunks): bond 0 at 0.95 F_T is near
    its strength without the option (check again next step) and far from it with
    phi_b = 30 deg (at about 0.4 of it: check again after the interval)."""
    from geodem.runtime.breakage import BreakageEngine
    pos, radius, bonds = _squeezed(0.95 * F_T / K_B)
    spec = {"bond_i": bonds.i, "bond_j": bonds.j, "bond_rest_length": bonds.rest_length,
            "bond_stiffness": bonds.stiffness, "bond_f_tension": bonds.f_tension,
            "bond_f_compression": bonds.f_compression, "bond_breakable": bonds.breakable,
            "radius": radius}
    check = C.BreakCheck(mode="adaptive", interval=10, near_fraction=0.9, resolution="all")
    progressive = C.Progressive(alpha=1.5, b=4.0, variant="product", count="all")
    for friction, nxt in ((0.0, 1), (TAN30, 10)):
        eng = BreakageEngine(spec, progressive, check,
                             C.BondStrength(confinement_friction=friction))
        assert eng.check(0, pos)[0].tolist() == []
        assert eng.next_check == nxt, friction
    _, strength = _by_hand(0.95 * F_T / K_B, 30.0)
    assert 0.3 < 0.95 * F_T / strength < 0.5
