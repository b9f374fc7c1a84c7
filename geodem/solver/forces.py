"""Force kernels, named by the interaction and law they compute.

Sign convention: for a pair (i, j) the unit normal ``n`` points from i to j;
the overlap ``delta`` is positive in compression; a positive normal force
pushes the particles apart (force on i is ``-F n``).
"""
import math

import numba as nb
import numpy as np

from ..runtime import laws

MODE_NONE = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2

#: How the bonds over strength at one check break (contract.BREAK_RESOLUTIONS).
RESOLVE_ALL = 0
RESOLVE_CASCADE = 1
RESOLVE_WORST = 2
RESOLVE_WORST_PER_PARTICLE = 3
RESOLUTIONS = {"all": RESOLVE_ALL, "cascade": RESOLVE_CASCADE, "worst": RESOLVE_WORST,
               "worst_per_particle": RESOLVE_WORST_PER_PARTICLE}

#: Eq. 2, the one definition (:func:`geodem.runtime.laws.contact_stiffness`).
contact_stiffness = nb.njit(inline="always")(laws.contact_stiffness)
regularised_coulomb = nb.njit(inline="always")(laws.regularised_coulomb)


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


@nb.njit(inline="always")
def progressive_factor(n_i, n_j, n_i0, n_j0, alpha, bmax, sum_variant):
    """Eq. 7/8: a bond's strength over its undamaged one, from its particles' intact bonds.

    ``(n_i n_j / n_i0 n_j0)^a`` (or ``((n_i + n_j) / (n_i0 + n_j0))^a``) with
    ``a = min(alpha (nb_i + nb_j), b)``, nb the broken bonds; 1 while none broke.
    """
    broken = (n_i0 - n_i) + (n_j0 - n_j)
    if broken <= 0:
        return 1.0
    a = min(alpha * broken, bmax)
    if sum_variant:
        ratio = (n_i + n_j) / (n_i0 + n_j0)
    else:
        ratio = (n_i * n_j) / (n_i0 * n_j0)
    return ratio ** a


@nb.njit(inline="always")
def break_mode(f, f_tension, f_compression, factor):
    """Eq. 6: the mode in which a bond of elastic force ``f`` (positive in compression)
    breaks at the strengths times ``factor`` (Eq. 7/8), or MODE_NONE where it holds."""
    if f < 0.0 and -f >= f_tension * factor:
        return MODE_TENSION
    if f > 0.0 and f >= f_compression * factor:
        return MODE_COMPRESSION
    return MODE_NONE


@nb.njit(inline="always")
def over_strength(f, q, i, j, b, law):
    """Whether a bond's elastic force ``f`` is at or over its strength (Eq. 6-8):
    :func:`break_mode` on the bond state, as :func:`bond_breakage_check` judges it."""
    if not b.breakable[q]:
        return False
    factor = 1.0
    if law.alpha > 0.0:
        factor = progressive_factor(b.count[i], b.count[j], b.count0[i], b.count0[j],
                                    law.alpha, law.b_max, law.sum_variant)
    return break_mode(f, b.f_tension[q], b.f_compression[q], factor) != MODE_NONE


@nb.njit(parallel=True, cache=True, fastmath=False)
def bond_spring_dashpot(p, b, law, check):
    """Eq. 1 for bonds: F = k (L - d) + c d(delta)/dt, for every intact bond.

    Writes the scalar force (dashpot included), the unit normal and the product
    F d (for the virial) of each bond (``b.force``, ``b.normal``,
    ``b.force_dist``). Broken bonds get F = 0. With ``check``, returns the
    number of bonds whose elastic force is at or over their strength
    (:func:`over_strength`, the test of :func:`bond_breakage_check`), so that
    a step whose bonds all hold skips :func:`break_bonds`' second pass over
    them; 0 without.
    """
    pos, vel = p.pos, p.vel
    bi, bj, rest, kb, cb, intact = b.i, b.j, b.rest, b.k, b.c, b.intact
    f_out, n_out, fd_out = b.force, b.normal, b.force_dist
    m = bi.shape[0]
    over = 0
    for q in nb.prange(m):
        if not intact[q]:
            f_out[q] = 0.0
            fd_out[q] = 0.0
            continue
        i = bi[q]
        j = bj[q]
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / d
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        f = bond_elastic_force(kb[q], rest[q], d)
        if check and over_strength(f, q, i, j, b, law):
            over += 1
        if cb[q] != 0.0:
            vn = (vel[j, 0] - vel[i, 0]) * n0 + (vel[j, 1] - vel[i, 1]) * n1 \
                + (vel[j, 2] - vel[i, 2]) * n2
            f -= cb[q] * vn
        f_out[q] = f
        fd_out[q] = f * d
        n_out[q, 0] = n0
        n_out[q, 1] = n1
        n_out[q, 2] = n2
    return over


@nb.njit(parallel=True, cache=True)
def bond_breakage_check(pos, bi, bj, rest, kb, ft, fc, breakable, intact, n_bonds, n_bonds0,
                        alpha, bmax, sum_variant, mode_out):
    """Flag bonds whose elastic force exceeds their strength (Eq. 6-8).

    The strength of a bond is its undamaged force times
    :func:`progressive_factor`; with ``alpha == 0`` the factor is 1 and no
    damage bookkeeping is read. Sets ``mode_out[b]`` to ``MODE_TENSION`` or
    ``MODE_COMPRESSION``; returns the number of flagged bonds. Over arrays,
    so that a model's :class:`~geodem.model.Bonds` can be checked directly.
    """
    m = bi.shape[0]
    count = 0
    for b in nb.prange(m):
        mode_out[b] = MODE_NONE
        if not intact[b] or not breakable[b]:
            continue
        i = bi[b]
        j = bj[b]
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        f = bond_elastic_force(kb[b], rest[b], d)
        factor = 1.0
        if alpha > 0.0:
            factor = progressive_factor(n_bonds[i], n_bonds[j], n_bonds0[i], n_bonds0[j], alpha,
                                        bmax, sum_variant)
        mode = break_mode(f, ft[b], fc[b], factor)
        if mode != MODE_NONE:
            mode_out[b] = mode
            count += 1
    return count


@nb.njit(inline="always")
def overload(pos, b, law, q):
    """A flagged bond's force over its (damaged) strength in the mode it breaks (>= 1)."""
    i = b.i[q]
    j = b.j[q]
    d0 = pos[j, 0] - pos[i, 0]
    d1 = pos[j, 1] - pos[i, 1]
    d2 = pos[j, 2] - pos[i, 2]
    f = bond_elastic_force(b.k[q], b.rest[q], math.sqrt(d0 * d0 + d1 * d1 + d2 * d2))
    factor = 1.0
    if law.alpha > 0.0:
        factor = progressive_factor(b.count[i], b.count[j], b.count0[i], b.count0[j],
                                    law.alpha, law.b_max, law.sum_variant)
    if b.mode[q] == MODE_TENSION:
        return -f / (b.f_tension[q] * factor)
    return f / (b.f_compression[q] * factor)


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
            b.force_dist[q] = 0.0
            b.count[b.i[q]] -= 1
            b.count[b.j[q]] -= 1
            k = log.count[0]
            log.bond[k] = q
            log.step[k] = step
            log.mode[k] = b.mode[q]
            log.count[0] = k + 1


@nb.njit(cache=True)
def break_bonds(pos, b, log, law, step):
    """Check Eq. 6-8 at ``step``; break the flagged bonds as ``law.resolution`` says; log them.

    Serial and in bond order: deterministic. ``RESOLVE_ALL`` judges every
    bond by the counts of the start of the step; ``RESOLVE_CASCADE`` then
    checks again at the same positions with the lowered counts until no bond
    is over its strength; ``RESOLVE_WORST`` breaks only the most overloaded
    bond (force over strength) and ``RESOLVE_WORST_PER_PARTICLE`` only the
    bonds that are the most overloaded of both their particles, the others
    being judged again at the next check, after the particles have moved.
    """
    while True:
        flagged = bond_breakage_check(pos, b.i, b.j, b.rest, b.k, b.f_tension,
                                      b.f_compression, b.breakable, b.intact, b.count,
                                      b.count0, law.alpha, law.b_max, law.sum_variant, b.mode)
        if flagged == 0:
            return
        if law.resolution == RESOLVE_WORST and flagged > 1:
            keep_worst(pos, b, law)
        elif law.resolution == RESOLVE_WORST_PER_PARTICLE and flagged > 1:
            keep_worst_per_particle(pos, b, law)
        _break_flagged(b, log, step)
        if law.resolution != RESOLVE_CASCADE or law.alpha == 0.0:
            return


@nb.njit(inline="always")
def bond_push(i, pb_start, pb_bond, intact, bi, bond_f, bond_n, bond_fd):
    """Sum of the intact bonds' forces on particle ``i`` and half their ``F d``."""
    fx = 0.0
    fy = 0.0
    fz = 0.0
    vir = 0.0
    for q in range(pb_start[i], pb_start[i + 1]):
        bid = pb_bond[q]
        if not intact[bid]:
            continue
        f = bond_f[bid]
        vir += 0.5 * bond_fd[bid]
        s = -f if bi[bid] == i else f
        fx += s * bond_n[bid, 0]
        fy += s * bond_n[bid, 1]
        fz += s * bond_n[bid, 2]
    return fx, fy, fz, vir


@nb.njit(inline="always")
def sliding_friction(f_max, c, ri, rj, omega, i, j, vr0, vr1, vr2, n0, n1, n2):
    """History-free Coulomb friction, viscously regularised (Haff & Werner 1986).

    The tangential force on i is ``min(f_max, c v_t)`` along the sliding
    velocity ``v_t`` of j relative to i at the contact point (``c`` the
    contact's critical dashpot, ``f_max = mu F_n``). Returns its components
    and ``|v_t|``; the force is meaningless when ``|v_t| = 0``.
    """
    wx = ri * omega[i, 0] + rj * omega[j, 0]
    wy = ri * omega[i, 1] + rj * omega[j, 1]
    wz = ri * omega[i, 2] + rj * omega[j, 2]
    # -(w x n) is the rotational part for both spheres combined.
    vc0 = vr0 - (wy * n2 - wz * n1)
    vc1 = vr1 - (wz * n0 - wx * n2)
    vc2 = vr2 - (wx * n1 - wy * n0)
    return regularised_coulomb(f_max, c, vc0, vc1, vc2, n0, n1, n2)


@nb.njit(parallel=True, cache=True)
def particle_forces(p, b, nl, law, stats):
    """Sum bond and unbonded-contact forces on every particle (gather, no races).

    Unbonded contacts (pairs without an intact bond) follow Eq. 1-2: repulsive
    linear spring :func:`contact_stiffness` with an optional dashpot of
    critical damping ratio ``law.zeta`` (:func:`repulsive_force`); friction
    ``law.friction > 0`` adds a history-free viscously regularised Coulomb
    force (Haff & Werner 1986) and its torque. Bond forces are those
    :func:`bond_spring_dashpot` wrote.

    Writes ``p.force`` (and ``p.torque`` with friction) and, per particle
    (``stats``): the number of particle contacts (bonds are not contacts), the
    largest overlap / smaller radius, and half the virial trace ``sum F d`` of
    its contacts and bonds (for the mean pressure).
    """
    pos, vel, omega, radius, mass, force, torque = (p.pos, p.vel, p.omega, p.radius, p.mass,
                                                    p.force, p.torque)
    E, mu, zeta = law.youngs_modulus, law.friction, law.zeta
    nstart, nbr, nbond = nl.start, nl.nbr, nl.bond
    intact, pb_start, pb_bond, bi, rest = b.intact, b.p_start, b.p_bond, b.i, b.rest
    rest_contact = law.rest_contact
    bond_f, bond_n, bond_fd = b.force, b.normal, b.force_dist
    contacts, max_overlap_ratio, virial = stats.contacts, stats.max_overlap, stats.virial
    n = pos.shape[0]
    use_friction = mu > 0.0
    rotation = law.rotation
    for i in nb.prange(n):
        fx, fy, fz, vir = bond_push(i, pb_start, pb_bond, intact, bi, bond_f, bond_n, bond_fd)
        tx = 0.0
        ty = 0.0
        tz = 0.0
        nc = 0
        mo = 0.0
        for q in range(nstart[i], nstart[i + 1]):
            bid = nbond[q]
            if bid >= 0 and intact[bid]:
                continue
            j = nbr[q]
            d0 = pos[j, 0] - pos[i, 0]
            d1 = pos[j, 1] - pos[i, 1]
            d2 = pos[j, 2] - pos[i, 2]
            rs = radius[i] + radius[j]
            # A broken bond's pair pushes from min(L, r_i + r_j) with
            # rest_contact: an IL0 pair stays relaxed where its bond left it.
            ref = rest[bid] if rest_contact and bid >= 0 and rest[bid] < rs else rs
            dd = d0 * d0 + d1 * d1 + d2 * d2
            if dd >= ref * ref:
                continue
            d = math.sqrt(dd)
            inv = 1.0 / d
            n0 = d0 * inv
            n1 = d1 * inv
            n2 = d2 * inv
            delta = ref - d
            # 0.5 * rs is exact: r_ij costs no rounding.
            k = contact_stiffness(E, 0.5 * rs)
            vr0 = vel[j, 0] - vel[i, 0]
            vr1 = vel[j, 1] - vel[i, 1]
            vr2 = vel[j, 2] - vel[i, 2]
            vn = vr0 * n0 + vr1 * n1 + vr2 * n2
            meff = 0.0
            if zeta > 0.0 or use_friction:
                meff = mass[i] * mass[j] / (mass[i] + mass[j])
            f = repulsive_force(k, delta, zeta, meff, vn)
            fx -= f * n0
            fy -= f * n1
            fz -= f * n2
            vir += 0.5 * f * d
            nc += 1
            ratio = delta / min(radius[i], radius[j])
            if ratio > mo:
                mo = ratio
            if use_friction and f > 0.0:
                ri = radius[i]
                g0, g1, g2, vt = sliding_friction(mu * f, 2.0 * math.sqrt(k * meff), ri,
                                                  radius[j], omega, i, j, vr0, vr1, vr2, n0,
                                                  n1, n2)
                if vt > 0.0:
                    fx += g0
                    fy += g1
                    fz += g2
                    # torque = (r_i n) x F_t
                    tx += ri * (n1 * g2 - n2 * g1)
                    ty += ri * (n2 * g0 - n0 * g2)
                    tz += ri * (n0 * g1 - n1 * g0)
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        if rotation:
            torque[i, 0] = tx
            torque[i, 1] = ty
            torque[i, 2] = tz
        contacts[i] = nc
        max_overlap_ratio[i] = mo
        virial[i] = vir
