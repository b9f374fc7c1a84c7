"""Measurements over the contact network (called at record times, not every step)."""
import math

import numba as nb
import numpy as np

from .integrate import BLOCK, sum_blocks


@nb.njit(inline="always")
def _overlap(pos, radius, i, j):
    """``r_i + r_j - |x_j - x_i|`` (positive while the spheres touch)."""
    d2 = 0.0
    for k in range(3):
        e = pos[j, k] - pos[i, k]
        d2 += e * e
    return radius[i] + radius[j] - math.sqrt(d2)


@nb.njit(cache=True)
def unbonded_pairs(pos, radius, nstart, nbr, bi, bj, intact):
    """Arrays (i, j) of the touching unbonded pairs, each once: the Verlet list's
    (with i < j) and the broken bonds' (the list holds no bonded pair)."""
    n = pos.shape[0]
    cnt = 0
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            if nbr[q] > i:
                cnt += 1
    cnt += np.sum(~intact)
    pi = np.empty(cnt, np.int64)
    pj = np.empty(cnt, np.int64)
    c = 0
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nbr[q]
            if j > i and _overlap(pos, radius, i, j) > 0.0:
                pi[c] = i
                pj[c] = j
                c += 1
    for q in range(bi.shape[0]):
        if not intact[q] and _overlap(pos, radius, bi[q], bj[q]) > 0.0:
            pi[c] = bi[q]
            pj[c] = bj[q]
            c += 1
    return pi[:c], pj[:c]


@nb.njit(inline="always")
def _add_pair(acc, pos, radius, i, j):
    """Add the pair ``i, j`` to (contacts, sum overlap / mean radius, max overlap /
    smaller radius, sum r_ij delta); without a branch on touching (as
    ``pairs.elastic_push``): a pair apart adds exact zeros."""
    delta = max(_overlap(pos, radius, i, j), 0.0)
    rs = radius[i] + radius[j]
    return (acc[0] + (1.0 if delta > 0.0 else 0.0), acc[1] + delta / (0.5 * rs),
            max(acc[2], delta / min(radius[i], radius[j])), acc[3] + 0.5 * rs * delta)


@nb.njit(parallel=True, cache=True)
def contact_statistics(pos, radius, nstart, nbr, bi, bj, intact):
    """Statistics of the unbonded particle-particle contacts (the pairs of
    :func:`unbonded_pairs`), without listing them.

    Called between every chunk of a growing packing, so it runs in parallel
    and allocates nothing per pair; sums are taken over fixed blocks of
    particles (:data:`~geodem.solver.integrate.BLOCK`) and added in block
    order, so the result is the same for any thread count.

    Returns
    -------
    n_contacts, sum of overlap / mean pair radius, max of overlap / smaller
    radius, sum of |F|/(pi/2 E) (force over modulus, i.e. k delta / (pi/2 E)).
    """
    n = pos.shape[0]
    nblk = (n + BLOCK - 1) // BLOCK
    part = np.zeros((4, nblk))
    for blk in nb.prange(nblk):
        acc = (0.0, 0.0, 0.0, 0.0)
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            for q in range(nstart[i], nstart[i + 1]):
                j = nbr[q]
                if j > i:
                    acc = _add_pair(acc, pos, radius, i, j)
        for k in range(4):
            part[k, blk] = acc[k]
    acc = (sum_blocks(part[0]), sum_blocks(part[1]), part[2].max() if nblk else 0.0,
           sum_blocks(part[3]))
    # the broken bonds' pairs (the Verlet list holds no bonded pair)
    for q in range(bi.shape[0]):
        if not intact[q]:
            acc = _add_pair(acc, pos, radius, bi[q], bj[q])
    return int(acc[0]), acc[1], acc[2], acc[3]


@nb.njit(parallel=True, cache=True)
def mean_net_force(force, group):
    """(mean |net force| on the free particles, their number), summed in fixed blocks."""
    n = force.shape[0]
    nblk = (n + BLOCK - 1) // BLOCK
    part = np.zeros((2, nblk))
    for blk in nb.prange(nblk):
        s = 0.0
        c = 0.0
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            if group[i] == 0:
                s += math.sqrt(force[i, 0] * force[i, 0] + force[i, 1] * force[i, 1] +
                               force[i, 2] * force[i, 2])
                c += 1.0
        part[0, blk] = s
        part[1, blk] = c
    s = sum_blocks(part[0])
    c = sum_blocks(part[1])
    return (s / c if c > 0.0 else 0.0), int(c)


def unbalanced_force_ratio(force, group, contact_force_scale):
    """Mean |net force| on free particles over the mean contact force (YADE's measure).

    Without contacts nothing balances the forces: inf, never "at rest".
    """
    mean, free = mean_net_force(force, group)
    if free == 0:
        return 0.0
    if contact_force_scale <= 0:
        return float("inf")
    return float(mean / contact_force_scale)


def non_rattlers(contact_pairs_i, contact_pairs_j, n, min_contacts=4, extra=None):
    """Mask of particles that keep ``min_contacts`` or more contacts after
    iteratively removing particles with fewer (rattlers).

    ``extra`` adds contacts that never go away (wall contacts), per particle.
    """
    alive = np.ones(n, bool)
    ci = np.asarray(contact_pairs_i)
    cj = np.asarray(contact_pairs_j)
    base = np.zeros(n, np.int64) if extra is None else np.asarray(extra, np.int64)
    while True:
        keep = alive[ci] & alive[cj]
        deg = base + np.bincount(ci[keep], minlength=n) + np.bincount(cj[keep], minlength=n)
        drop = alive & (deg < min_contacts)
        if not drop.any():
            return alive
        alive &= ~drop
