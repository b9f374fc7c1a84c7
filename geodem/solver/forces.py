"""Force kernels, named by the interaction and law they compute.

Sign convention: for a pair (i, j) the unit normal ``n`` points from i to j;
the overlap ``delta`` is positive in compression; a positive normal force
pushes the particles apart (force on i is ``-F n``).
"""
import functools
import inspect
import math

import numba as nb
import numpy as np
from numba import extending

from ..runtime import laws

#: Eq. 6's modes (:data:`geodem.runtime.laws.MODE_TENSION` ...).
MODE_NONE = laws.MODE_NONE
MODE_TENSION = laws.MODE_TENSION
MODE_COMPRESSION = laws.MODE_COMPRESSION

#: How the bonds over strength at one check break (contract.BREAK_RESOLUTIONS).
RESOLVE_ALL = 0
RESOLVE_CASCADE = 1
RESOLVE_WORST = 2
RESOLVE_WORST_PER_PARTICLE = 3
RESOLUTIONS = {"all": RESOLVE_ALL, "cascade": RESOLVE_CASCADE, "worst": RESOLVE_WORST,
               "worst_per_particle": RESOLVE_WORST_PER_PARTICLE}


def _as_numba_sees_it(law):
    """Register ``law`` as numba's (inlined) implementation of the plain function."""
    def typer(*args):
        return law
    extending.overload(law, inline="always")(functools.wraps(law)(typer))


# Every law, so that a law which calls another (break_mode calls
# breaks_in_tension) compiles: runtime/ imports no numba, and its functions
# call each other as plain Python functions, which numba types by these.
for _law in vars(laws).values():
    if inspect.isfunction(_law) and _law.__module__ == laws.__name__:
        _as_numba_sees_it(_law)


def law_kernel(law):
    """A law of :mod:`geodem.runtime.laws` as a kernel inlines it:
    ``numba.njit(inline="always")(law)``, the same arithmetic as in numpy."""
    return nb.njit(inline="always")(law)


#: Eq. 2, the one definition (:func:`geodem.runtime.laws.contact_stiffness`).
contact_stiffness = law_kernel(laws.contact_stiffness)
regularised_coulomb = law_kernel(laws.regularised_coulomb)


@nb.njit(inline="always")
def repulsive_force(k, delta, zeta, meff, vn):
    """Eq. 1 for an unbonded contact: ``F = k delta - 2 zeta sqrt(k m) v_n``, never attractive.

    ``v_n`` is the normal relative velocity, negative while the pair closes;
    ``meff`` the effective mass of the pair (read only when ``zeta > 0``).
    """
    f = k * delta
    if zeta > 0.0:
        f -= 2.0 * zeta * math.sqrt(k * meff) * vn
        if f < 0.0:
            f = 0.0
    return f


@nb.njit(inline="always")
def bond_elastic_force(k, rest, d):
    """Eq. 1 and 5 for a bond: ``F = k (L - d)``, positive in compression."""
    return k * (rest - d)


#: Eq. 7/8 (:func:`geodem.runtime.laws.progressive_factor`).
progressive_factor = law_kernel(laws.progressive_factor)


@nb.njit(inline="always")
def damage_factor(i, j, count, count0, alpha, bmax, sum_variant):
    """Eq. 7/8's factor of a bond of particles ``i, j``: 1 with ``alpha == 0``, no counts read."""
    if alpha > 0.0:
        return progressive_factor(count[i], count[j], count0[i], count0[j], alpha, bmax,
                                  sum_variant)
    return 1.0


#: Eq. 6, the one definition (:mod:`geodem.runtime.laws`): the mode in which a
#: bond of elastic force ``f`` (positive in compression) breaks at these
#: (damaged) strengths, or MODE_NONE where it holds (``mode_at(f, st, sc)``);
#: and as an interval, tested branch-free by the bond pass in every step.
breaks_in_tension = law_kernel(laws.breaks_in_tension)
breaks_in_compression = law_kernel(laws.breaks_in_compression)
mode_at = law_kernel(laws.break_mode)
TINY = laws.TINY
force_limits = law_kernel(laws.force_limits)
outside = law_kernel(laws.outside)


#: Eq. 6's strength with the options (:func:`geodem.runtime.laws.confined_strength`:
#: Eq. 7/8's factor on the cohesive part, plus the confinement term) and the
#: confinement term and the mean stress it reads (:mod:`geodem.runtime.laws`).
confined_strength = law_kernel(laws.confined_strength)
confinement_strength = law_kernel(laws.confinement_strength)
particle_pressure = law_kernel(laws.particle_pressure)


@nb.njit(inline="always")
def strength_mode(f, q, i, j, breakable, f_tension, f_compression, confinement, count, count0,
                  progressive):
    """The mode in which bond ``q`` (of particles ``i, j``) of elastic force ``f`` breaks
    (Eq. 6-8), MODE_NONE where it holds or is unbreakable: Eq. 6's mode at its
    :func:`confined_strength` s, its strengths times :func:`progressive_factor`
    (1 with ``alpha == 0``, no counts read) plus ``confinement[q]`` (0: the
    paper's model). ``progressive`` is ``(alpha, b_max, sum_variant)``.

    Over arrays, not the grouped state: an inline helper that reads a named
    tuple's arrays inside a kernel's loop slowed the loop several times over
    (benchmarks/profile.py), where a kernel reads them once.
    """
    if not breakable[q]:
        return MODE_NONE
    alpha, bmax, sum_variant = progressive
    factor = damage_factor(i, j, count, count0, alpha, bmax, sum_variant)
    c = confinement[q]
    return mode_at(f, confined_strength(f_tension[q], factor, c),
                   confined_strength(f_compression[q], factor, c))


@nb.njit(parallel=True, cache=True)
def damaged_strengths(b, law):
    """Set ``b.limits`` to each bond's :func:`force_limits` now: of its
    :func:`confined_strength` s (Eq. 6's strengths times Eq. 7/8's factor, plus
    ``b.confinement``, 0 without the option).

    The same product :func:`strength_mode` forms (so the bond pass's test
    against it decides as :func:`bond_breakage_check` does, to the bit);
    ``(-inf, inf)`` where a bond is unbreakable. Taken once per run call and
    after each break, so that the bond pass reads two numbers a bond instead
    of its particles' four counts.
    """
    breakable, ft, fc, count, count0, limits = b.breakable, b.f_tension, b.f_compression, \
        b.count, b.count0, b.limits
    bi, bj, conf = b.i, b.j, b.confinement
    alpha, bmax, sum_variant = law.alpha, law.b_max, law.sum_variant
    for q in nb.prange(bi.shape[0]):
        if breakable[q]:
            factor = damage_factor(bi[q], bj[q], count, count0, alpha, bmax, sum_variant)
            limits[q, 0], limits[q, 1] = force_limits(confined_strength(ft[q], factor, conf[q]),
                                                      confined_strength(fc[q], factor, conf[q]))
        else:
            limits[q, 0] = -np.inf
            limits[q, 1] = np.inf


@nb.njit(parallel=True, cache=True)
def bond_breakage_check(pos, bonds, counts, progressive, mode_out):
    """Flag bonds whose elastic force exceeds their strength (Eq. 6-8).

    ``bonds`` is ``(i, j, rest, k, f_tension, f_compression, breakable,
    intact, confinement)``, ``counts`` the particles' ``(n_bonds, n_bonds0)`` and
    ``progressive`` ``(alpha, b_max, sum_variant)``: tuples of arrays, so that
    a model's :class:`~geodem.specimen.Bonds` can be checked directly. The
    strength of a bond is its undamaged force times :func:`progressive_factor`
    plus its confinement term (:func:`confined_strength`; zeros: the paper's
    model); with ``alpha == 0`` the factor is 1 and no damage bookkeeping is read.
    Sets ``mode_out[b]`` to ``MODE_TENSION`` or ``MODE_COMPRESSION``; returns
    the number of flagged bonds.
    """
    bi, bj, rest, kb, ft, fc, breakable, intact, conf = bonds
    n_bonds, n_bonds0 = counts
    m = bi.shape[0]
    count = 0
    for b in nb.prange(m):
        mode_out[b] = MODE_NONE
        if not intact[b] or not breakable[b]:    # before the distance: cheaper
            continue
        i = bi[b]
        j = bj[b]
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        f = bond_elastic_force(kb[b], rest[b], d)
        mode = strength_mode(f, b, i, j, breakable, ft, fc, conf, n_bonds, n_bonds0,
                             progressive)
        if mode != MODE_NONE:
            mode_out[b] = mode
            count += 1
    return count


@nb.njit(inline="always")
def overload(pos, b, law, q):
    """A flagged bond's force over its (damaged, confined) strength in the mode it breaks
    (>= 1)."""
    i = b.i[q]
    j = b.j[q]
    d0 = pos[j, 0] - pos[i, 0]
    d1 = pos[j, 1] - pos[i, 1]
    d2 = pos[j, 2] - pos[i, 2]
    f = bond_elastic_force(b.k[q], b.rest[q], math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
    factor = damage_factor(i, j, b.count, b.count0, law.alpha, law.b_max, law.sum_variant)
    if b.mode[q] == MODE_TENSION:
        return -f / confined_strength(b.f_tension[q], factor, b.confinement[q])
    return f / confined_strength(b.f_compression[q], factor, b.confinement[q])


@nb.njit(cache=True)
def keep_worst(pos, b, law):
    """Leave flagged only the most overloaded bond (ties: the lowest index)."""
    best = -1
    worst = 0.0
    for q in range(b.i.shape[0]):
        if b.mode[q] != MODE_NONE:
            u = overload(pos, b, law, q)
            if u > worst:
                worst = u
                best = q
    for q in range(b.i.shape[0]):
        if q != best:
            b.mode[q] = MODE_NONE


@nb.njit(cache=True)
def keep_worst_per_particle(pos, b, law):
    """Leave flagged the bonds that are the most overloaded flagged bond of both particles."""
    n = b.count.shape[0]
    worst = np.zeros(n)
    best = np.full(n, -1, np.int64)
    m = b.i.shape[0]
    util = np.zeros(m)
    for q in range(m):
        if b.mode[q] == MODE_NONE:
            continue
        u = overload(pos, b, law, q)
        util[q] = u
        for p in (b.i[q], b.j[q]):
            if u > worst[p]:
                worst[p] = u
                best[p] = q
    for q in range(m):
        if b.mode[q] != MODE_NONE and (best[b.i[q]] != q or best[b.j[q]] != q):
            b.mode[q] = MODE_NONE


@nb.njit(cache=True)
def _break_flagged(b, log, step):
    """Break the flagged bonds in bond order, log them and lower their particles' counts."""
    for q in range(b.i.shape[0]):
        if b.mode[q] != MODE_NONE:
            b.intact[q] = False
            b.force[q] = 0.0
            b.push[q, :] = 0.0
            b.count[b.i[q]] -= 1
            b.count[b.j[q]] -= 1
            k = log.count[0]
            log.bond[k] = q
            log.step[k] = step
            log.mode[k] = b.mode[q]
            log.count[0] = k + 1


@nb.njit(inline="always")
def _bond_virial(pos, i, j, k, rest):
    """A bond's share ``0.5 (f d)`` of each of its particles' virial: its elastic force
    (:func:`bond_elastic_force`) times the distance of the centres, halved."""
    d0 = pos[j, 0] - pos[i, 0]
    d1 = pos[j, 1] - pos[i, 1]
    d2 = pos[j, 2] - pos[i, 2]
    d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    return 0.5 * (bond_elastic_force(k, rest, d) * d)


@nb.njit(parallel=True, cache=True)
def confinement_terms(p, b, law):
    """Set ``b.pressure`` (each particle's :func:`particle_pressure` from its intact bonds
    at ``p.pos``) and ``b.confinement`` (each bond's :func:`confinement_strength` at
    ``law.confinement``): the option of a confinement-dependent strength.

    A particle sums its bonds in the order of its CSR (those it is the ``i``
    of, then the ``j`` of, each in bond order), as
    :class:`geodem.runtime.breakage.BreakageEngine` does with ``bincount``:
    the same bits. Run at every check step before the bond pass (and between
    the passes of ``cascade``), only with ``law.confinement > 0``.

    The two arrays written are taken one statement each: numba 0.68.1 left
    ``b.confinement`` at zero where it came out of one tuple assignment with
    ``b.i``, ``b.j`` and ``b.pressure`` in a parallel loop (writes into
    arrays taken out of tuples in a parallel function can be lost, numba
    issue #5872; tests/engines/test_breakage_equivalence.py checks these).
    """
    pos, radius = p.pos, p.radius
    bi, bj, kb, rest, intact = b.i, b.j, b.k, b.rest, b.intact
    p_start, p_bond = b.p_start, b.p_bond
    pressure = b.pressure
    conf = b.confinement
    friction = law.confinement
    for n in nb.prange(radius.shape[0]):
        s = 0.0
        for q in range(p_start[n], p_start[n + 1]):
            bid = p_bond[q]
            if intact[bid]:
                s += _bond_virial(pos, bi[bid], bj[bid], kb[bid], rest[bid])
        pressure[n] = particle_pressure(s, radius[n])
    for q in nb.prange(bi.shape[0]):
        i = bi[q]
        j = bj[q]
        conf[q] = confinement_strength(friction, pressure[i], pressure[j],
                                       0.5 * (radius[i] + radius[j]))


@nb.njit(cache=True)
def break_bonds(p, b, log, law, step):
    """Check Eq. 6-8 at ``step``; break the flagged bonds as ``law.resolution`` says; log them.

    Serial and in bond order: deterministic. ``RESOLVE_ALL`` judges every
    bond by the counts of the start of the step; ``RESOLVE_CASCADE`` then
    checks again at the same positions with the lowered counts (and, with
    ``law.confinement > 0``, the confinement terms of the bonds still intact)
    until no bond is over its strength; ``RESOLVE_WORST`` breaks only the most
    overloaded bond (force over strength) and ``RESOLVE_WORST_PER_PARTICLE``
    only the bonds that are the most overloaded of both their particles, the
    others being judged again at the next check, after the particles have
    moved. ``b.confinement`` must be that of ``p.pos`` (:func:`confinement_terms`).
    """
    pos = p.pos
    while True:
        flagged = bond_breakage_check(pos, (b.i, b.j, b.rest, b.k, b.f_tension,
                                            b.f_compression, b.breakable, b.intact,
                                            b.confinement),
                                      (b.count, b.count0),
                                      (law.alpha, law.b_max, law.sum_variant), b.mode)
        if flagged == 0:
            return
        if law.resolution == RESOLVE_WORST and flagged > 1:
            keep_worst(pos, b, law)
        elif law.resolution == RESOLVE_WORST_PER_PARTICLE and flagged > 1:
            keep_worst_per_particle(pos, b, law)
        _break_flagged(b, log, step)
        if law.resolution != RESOLVE_CASCADE:
            return
        if law.confinement > 0.0:
            confinement_terms(p, b, law)
        elif law.alpha == 0.0:
            return


@nb.njit(inline="always")
def sliding_friction(f_max, c, ri, rj, omega, i, j, vr, n):
    """History-free Coulomb friction, viscously regularised (Haff & Werner 1986).

    The tangential force on i is ``min(f_max, c v_t)`` along the sliding
    velocity ``v_t`` of j relative to i at the contact point (``c`` the
    contact's critical dashpot, ``f_max = mu F_n``; ``vr`` the relative
    velocity and ``n`` the unit normal, 3-tuples). Returns its components and
    ``|v_t|``; the force is meaningless when ``|v_t| = 0``.
    """
    vr0, vr1, vr2 = vr
    n0, n1, n2 = n
    wx = ri * omega[i, 0] + rj * omega[j, 0]
    wy = ri * omega[i, 1] + rj * omega[j, 1]
    wz = ri * omega[i, 2] + rj * omega[j, 2]
    # -(w x n) is the rotational part for both spheres combined.
    vc0 = vr0 - (wy * n2 - wz * n1)
    vc1 = vr1 - (wz * n0 - wx * n2)
    vc2 = vr2 - (wx * n1 - wy * n0)
    return regularised_coulomb(f_max, c, vc0, vc1, vc2, n0, n1, n2)


