"""One pair of particles in contact: Eq. 1-2's push on ``i`` from ``j``, and how the force
pass sums the pushes (:mod:`geodem.solver.gather`, :mod:`geodem.solver.bodies`)."""
import math

import numba as nb
import numpy as np

from .forces import contact_stiffness, repulsive_force, sliding_friction


@nb.njit(inline="always")
def _index(a, q):
    """``a[q]``, a particle or bond index, as unsigned: numba then leaves out the
    wrap-around of negative indices at each array it indexes (the particle
    force pass 23 -> 21 ns a particle on the granite example). Indices are
    below 2^32 (4e9 particles or bonds)."""
    return np.uint32(a[q])


@nb.njit(inline="always")
def _pair_normal(i, j, ref, pos, radius, E):
    """Distance, overlap from ``ref`` (0 where apart), unit normal from i to j and Eq. 2's k."""
    d0 = pos[j, 0] - pos[i, 0]
    d1 = pos[j, 1] - pos[i, 1]
    d2 = pos[j, 2] - pos[i, 2]
    d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    inv = 1.0 / d
    # 0.5 * rs is exact: r_ij costs no rounding.
    return (d, max(ref - d, 0.0), d0 * inv, d1 * inv, d2 * inv,
            contact_stiffness(E, 0.5 * (radius[i] + radius[j])))


@nb.njit(inline="always")
def _apart(i, j, ref, pos):
    """``|x_j - x_i| >= ref`` from the squares (no root); where it holds,
    :func:`elastic_push` adds exact zeros."""
    d0 = pos[j, 0] - pos[i, 0]
    d1 = pos[j, 1] - pos[i, 1]
    d2 = pos[j, 2] - pos[i, 2]
    return d0 * d0 + d1 * d1 + d2 * d2 >= ref * ref


@nb.njit(inline="always")
def elastic_push(i, j, ref, pos, radius, E):
    """:func:`contact_push` without damping or friction (``zeta == mu == 0``).

    Without a branch on contact: a neighbour-list pair touches or not at
    random (two in three in a dense packing), and the mispredicted branch
    cost more than the force of a pair that does not touch, which is
    computed with an overlap of zero (every term then is an exact zero).
    :func:`_list_contacts` takes it untested for a particle that touched
    something the step before and after :func:`_apart` otherwise (measured
    on a relaxed 1e5 packing, one thread: the particle force pass 166 ns a
    particle with the branch, ~80 without).
    """
    d, delta, n0, n1, n2, k = _pair_normal(i, j, ref, pos, radius, E)
    f = k * delta
    return (-f * n0, -f * n1, -f * n2, 0.0, 0.0, 0.0, 0.5 * f * d, delta > 0.0,
            delta / min(radius[i], radius[j]))


@nb.njit(inline="always")
def contact_push(i, j, ref, pos, vel, omega, radius, mass, law):
    """Eq. 1-2 on particle ``i`` from its unbonded contact with ``j``, pushing from ``ref``.

    Returns ``(fx, fy, fz, tx, ty, tz, half F d, touching, overlap / smaller
    radius)``; all zero when ``|x_j - x_i| >= ref``. Friction
    (``law[2] > 0``) adds the regularised Coulomb force and its torque.
    ``law`` is ``(E, zeta, mu)``.

    With a branch on contact, unlike :func:`elastic_push`: in a bonded
    specimen hardly any list pair touches, the branch is always predicted,
    and the damped, frictional law of a pair apart would cost a division
    and a velocity gather for nothing (branch-free, even the elastic law
    doubled the granite example's contact loop, 7.5 -> 15 ns a particle).
    """
    E, zeta, mu = law
    if _apart(i, j, ref, pos):
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0
    d, delta, n0, n1, n2, k = _pair_normal(i, j, ref, pos, radius, E)
    vr0 = vel[j, 0] - vel[i, 0]
    vr1 = vel[j, 1] - vel[i, 1]
    vr2 = vel[j, 2] - vel[i, 2]
    meff = 0.0
    if zeta > 0.0 or mu > 0.0:
        meff = mass[i] * mass[j] / (mass[i] + mass[j])
    f = repulsive_force(k, delta, zeta, meff, vr0 * n0 + vr1 * n1 + vr2 * n2)
    fx = -f * n0
    fy = -f * n1
    fz = -f * n2
    tx = 0.0
    ty = 0.0
    tz = 0.0
    if mu > 0.0 and f > 0.0:
        ri = radius[i]
        g0, g1, g2, vt = sliding_friction(mu * f, 2.0 * math.sqrt(k * meff), ri, radius[j],
                                          omega, i, j, (vr0, vr1, vr2), (n0, n1, n2))
        if vt > 0.0:
            fx += g0
            fy += g1
            fz += g2
            # torque = (r_i n) x F_t
            tx = ri * (n1 * g2 - n2 * g1)
            ty = ri * (n2 * g0 - n0 * g2)
            tz = ri * (n0 * g1 - n1 * g0)
    return fx, fy, fz, tx, ty, tz, 0.5 * f * d, True, delta / min(radius[i], radius[j])


@nb.njit(inline="always")
def _accumulate(acc, push):
    """Add one :func:`contact_push` to a particle's running sums.

    ``acc`` is (fx, fy, fz, tx, ty, tz, half virial, contacts, max overlap
    ratio); a pair that does not touch adds exact zeros (no branch).
    """
    return (acc[0] + push[0], acc[1] + push[1], acc[2] + push[2], acc[3] + push[3],
            acc[4] + push[4], acc[5] + push[5], acc[6] + push[6],
            acc[7] + (1 if push[7] else 0), max(acc[8], push[8]))
