"""Each law of ``geodem.runtime.laws`` is written once and gives the same bits everywhere.

The reference solver compiles the laws into its kernels
(``numba.njit(inline="always")``); numpy and Python call the same functions
(the YADE and LIGGGHTS drivers, the numpy breakage engine, the bond network's
checks). Here: the compiled and the plain function agree to the bit on grids
that include the edge cases (zero force, zero strength, ``s = 0`` of the
damping, counts with nothing broken), the numpy callers agree with the
formulas they replaced, and the LIGGGHTS deck's damping is the law's.
No YADE or LIGGGHTS needed.
"""
import itertools
import re
from types import SimpleNamespace

import numba as nb
import numpy as np
import pytest

from geodem.runtime import laws
from geodem.runtime.breakage import BreakageEngine
from geodem.solver import forces, integrate

#: Forces and strengths around the edges of Eq. 6 (both zeros, the least
#: double, exact ties, NaN and infinities).
EDGES = [0.0, -0.0, 5e-324, -5e-324, 1.0, -1.0, 2.0, -2.0, 1.5, -1.5, np.inf, -np.inf, np.nan]


@nb.njit
def _modes(f, st, sc, out):
    for q in range(f.shape[0]):
        out[q] = forces.mode_at(f[q], st[q], sc[q])


@nb.njit
def _limits_outside(f, st, sc, out):
    for q in range(f.shape[0]):
        lo, hi = forces.force_limits(st[q], sc[q])
        out[q] = forces.outside(f[q], lo, hi)


def test_eq6_mode_is_one_law_in_numba_python_and_numpy():
    f, st, sc = (np.array(v) for v in zip(*itertools.product(EDGES, EDGES[:10], EDGES[:10])))
    compiled = np.zeros(len(f), np.int64)
    _modes(f, st, sc, compiled)
    plain = np.array([laws.break_mode(*v) for v in zip(f.tolist(), st.tolist(), sc.tolist())])
    np.testing.assert_array_equal(compiled, plain)
    # element by element on arrays (the numpy breakage engine, the specimen's warning)
    tens, comp = laws.breaks_in_tension(f, st), laws.breaks_in_compression(f, sc)
    np.testing.assert_array_equal(plain, np.where(tens, laws.MODE_TENSION,
                                                  np.where(comp, laws.MODE_COMPRESSION, 0)))
    assert (forces.MODE_TENSION, forces.MODE_COMPRESSION) == (1, 2)
    # a zero force breaks nothing, even at a zero strength
    assert laws.break_mode(0.0, 0.0, 0.0) == laws.break_mode(-0.0, 0.0, 0.0) == laws.MODE_NONE
    # the interval form decides alike where the strengths are positive (the
    # bond pass's test; zero strengths are tests/unit/test_bonds.py's)
    pos = (st > 0) & (sc > 0) & np.isfinite(st) & np.isfinite(sc)
    out = np.zeros(int(pos.sum()), np.bool_)
    _limits_outside(f[pos], st[pos], sc[pos], out)
    np.testing.assert_array_equal(out, plain[pos] != laws.MODE_NONE)


def test_the_bond_networks_warning_is_eq6():
    """The specimen's 'bonds start beyond their strength' count is Eq. 6's (it tested
    ``-f >= st`` without the sign, which differs only at strengths <= 0)."""
    from geodem.construct.specimen import _over_strength_warning
    from geodem.specimen import Bonds, Particles
    r = 1e-3
    pos = np.array([[0.0, 0, 0], [1.9 * r, 0, 0], [4.1 * r, 0, 0], [6.0 * r, 0, 0]])
    k = laws.contact_stiffness(1e10, r)
    # bond 0 pushed at twice its strength, bond 1 pulled at twice, bond 2 unloaded
    f = 0.05 * k * r
    bonds = Bonds(np.array([0, 1, 2]), np.array([1, 2, 3]), np.array([2.0 * r, 2.1 * r, 1.9 * r]),
                  np.full(3, k), np.array([f, f, f]), np.array([f, f, f]), np.ones(3, bool))
    msg = _over_strength_warning(bonds, Particles(pos, np.full(4, r), 2650.0))
    assert msg.startswith("2 of 3 breakable bonds")


@nb.njit
def _factors(n, n0, alpha, bmax, sum_variant, out):
    q = 0
    for a in range(n0.shape[0]):
        for b in range(n0.shape[0]):
            out[q] = forces.progressive_factor(n[a], n[b], n0[a], n0[b], alpha, bmax,
                                               sum_variant)
            q += 1


@pytest.mark.parametrize("alpha,bmax", [(0.5, 4.0), (1.5, 4.0), (4.0, 4.0), (0.25, 1.0)])
@pytest.mark.parametrize("sum_variant", [False, True])
def test_eq7_8_factor_is_one_law_in_numba_python_and_the_numpy_engine(alpha, bmax, sum_variant):
    """Every count a particle may have (0..n0 of 1..12 bonds): the kernel's factor, the
    plain law's and the numpy engine's (which calls the law per distinct counts) are
    the same bits, 1.0 exactly where nothing broke."""
    n0 = np.array([c0 for c0 in range(1, 13) for c in range(c0 + 1)], np.int64)
    n = np.array([c for c0 in range(1, 13) for c in range(c0 + 1)], np.int64)
    compiled = np.zeros(len(n) ** 2)
    _factors(n, n0, alpha, bmax, sum_variant, compiled)
    pairs = list(itertools.product(range(len(n)), repeat=2))
    plain = np.array([laws.progressive_factor(int(n[a]), int(n[b]), int(n0[a]), int(n0[b]),
                                              alpha, bmax, sum_variant) for a, b in pairs])
    assert np.array_equal(compiled, plain)
    a, b = np.array(pairs).T
    assert np.all(plain[(n[a] == n0[a]) & (n[b] == n0[b])] == 1.0)
    eng = SimpleNamespace(n=n, n0=n0, alpha=alpha, bmax=bmax, sum_variant=sum_variant)
    assert np.array_equal(BreakageEngine._factors(eng, a, b), plain)


def test_sphere_mass_is_the_formula_every_caller_had():
    """numpy callers (the specimen, Simulation, the YADE and LIGGGHTS drivers) had
    ``rho (4/3) pi r**3`` (the drivers ``rho 4 / 3 pi r**3``, within two ulps); the
    packing's growth kernel keeps ``((rho (4/3) pi) r) r) r``, within two ulps."""
    from geodem.solver.simulation import Simulation
    from geodem.solver.settings import Settings
    from geodem.specimen import Particles
    rng = np.random.default_rng(5)
    r = rng.uniform(1e-4, 2e-3, 4000)
    rho = 2650.0
    m = laws.sphere_mass(rho, r)
    assert np.array_equal(m, rho * (4.0 / 3.0) * np.pi * r ** 3)
    assert np.array_equal(Particles(np.zeros((len(r), 3)), r, rho).mass, m)
    sim = Simulation(rng.uniform(0, 1, (50, 3)), r[:50], Settings(density=rho, youngs_modulus=1e10))
    assert np.array_equal(sim.mass, m[:50])
    np.testing.assert_array_max_ulp(m, float(rho) * 4.0 / 3.0 * np.pi * r ** 3, maxulp=2)
    assert laws.sphere_mass(rho, float(r[0])) == pytest.approx(m[0], rel=3e-16)
    # one step of growth: the kernel's masses of the grown radii
    radius, mass, inv = r.copy(), m.copy(), 1.0 / m
    zeros = np.zeros(len(r), np.int64)
    integrate.grow(radius, mass, inv, rho, zeros, zeros, False, 1.0, np.inf, 1e-9, r.copy())
    assert np.all(radius > r)
    np.testing.assert_array_max_ulp(mass, laws.sphere_mass(rho, radius), maxulp=2)


@nb.njit
def _damped(f, v, im, dt, lam, out):
    for q in range(f.shape[0]):
        out[q] = integrate.local_damping(f[q], v[q], im[q], dt, lam)


def _damping_grid(dt):
    rng = np.random.default_rng(3)
    f = np.concatenate([rng.normal(0, 1, 300), [0.0, -0.0, 0.0, 2.0, -2.0, 1.0]])
    im = np.concatenate([rng.uniform(0.5, 2, 300), [1.0, 1.0, 1.0, 1.0, 1.0, 4.0]])
    v = np.concatenate([rng.normal(0, 1, 300), [0.0, 1.0, -1.0, 0.0, 0.0, 0.0]])
    # s = 0 exactly with f != 0: v = -f im dt/2
    v[-3:] = -(0.5 * dt * f[-3:] * im[-3:])
    return f, v, im


@pytest.mark.parametrize("lam", [0.7, 0.2, 0.0])
def test_local_damping_is_one_law_in_numba_and_python(lam):
    dt = 0.5
    f, v, im = _damping_grid(dt)
    s = f * (v + 0.5 * dt * f * im)
    assert np.sum((s == 0) & (f != 0)) == 3
    compiled = np.zeros(len(f))
    _damped(f, v, im, dt, lam, compiled)
    plain = np.array([laws.local_damping(*a, dt, lam) for a in zip(f.tolist(), v.tolist(),
                                                                    im.tolist())])
    assert np.array_equal(compiled, plain)
    # YADE's 1 - lam sign(s), sign(0) = 0: the force is kept where s = 0
    np.testing.assert_array_equal(plain, f * (1.0 - lam * np.sign(s)))
    assert np.array_equal(plain[s == 0], f[s == 0])


def _deck_damping(lam, dt):
    """The two atom-style variables of one axis of a rendered deck, as Python code."""
    from geodem.engines import liggghts_deck
    from geodem.runtime import contract as C
    inc = liggghts_deck.damping_increments(C.Damping(kind="local", coefficient=lam))
    deck = liggghts_deck.render("deck.in.j2", skin="1.0", ghost_cutoff="1.0", dt=repr(dt),
                                half_dt=repr(0.5 * dt), local_damping=inc, n_particles=1,
                                n_bonds=0, n_types=1, plates=[], groups=[],
                                contact_file="contact.in", tangential="no_history",
                                gravity="", integrator="nve/sphere")
    lines = {m.group(1): m.group(2) for m in
             re.finditer(r"^variable\s+(damp_sx|dx)\s+atom\s+(\S+)$", deck, re.M)}
    assert "fix             damping free addforce v_dx v_dy v_dz" in deck
    return lines["damp_sx"], lines["dx"]


def test_the_liggghts_deck_damps_by_the_law_with_the_hosts_numbers():
    """LIGGGHTS takes the sign of s in every step (an atom-style variable), so the deck
    keeps that formula; its factors are the host's (laws.local_damping_factors less
    one). Where s = 0 it adds nothing, as the law: the old deck's ``2 (s > 0) - 1``
    braked there (``F (1 + lam)``), and was ``F`` only at a zero force."""
    from geodem.engines import liggghts_deck
    from geodem.runtime import contract as C
    lam, dt = 0.7, 0.5
    s_expr, d_expr = _deck_damping(lam, dt)
    inc = liggghts_deck.damping_increments(C.Damping(kind="local", coefficient=lam))
    accelerating, braking = laws.local_damping_factors(lam)
    assert inc == {"accelerating": repr(accelerating - 1.0), "braking": repr(braking - 1.0)}
    assert inc["accelerating"] in d_expr and inc["braking"] in d_expr
    assert liggghts_deck.damping_increments(C.Damping(kind="local", coefficient=0.0)) == ""
    assert liggghts_deck.damping_increments(C.Damping(kind="none", coefficient=0.7)) == ""
    f, v, im = _damping_grid(dt)
    py = {}
    zero_s = 0
    for fq, vq, imq in zip(f.tolist(), v.tolist(), im.tolist()):
        py.update(fx=fq, vx=vq, mass=1.0 / imq)
        py["v_damp_sx"] = eval(s_expr, {}, dict(py))
        damped = fq + eval(d_expr, {}, dict(py))
        law = laws.local_damping(fq, vq, imq, dt, lam)
        s = py["v_damp_sx"]
        if s == 0.0:
            assert damped == law == fq
            zero_s += fq != 0.0
        else:
            assert np.sign(s) == np.sign(fq * (vq + 0.5 * dt * fq * imq))
            assert damped == pytest.approx(law, rel=4e-16, abs=0.0)
    assert zero_s == 3          # the grid's s = 0 cases with a force
