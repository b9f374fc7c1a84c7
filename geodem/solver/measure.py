"""Measurements over the contact network (called at record times, not every step)."""
import math

import numba as nb
import numpy as np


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


@nb.njit(cache=True)
def contact_statistics(pos, radius, nstart, nbr, bi, bj, intact):
    """Statistics of the unbonded particle-particle contacts (:func:`unbonded_pairs`).

    Returns
    -------
    n_contacts, sum of overlap / mean pair radius, max of overlap / smaller
    radius, sum of |F|/(pi/2 E) (force over modulus, i.e. k delta / (pi/2 E)).
    """
    pi, pj = unbonded_pairs(pos, radius, nstart, nbr, bi, bj, intact)
    s_ov = 0.0
    m_ov = 0.0
    s_f = 0.0
    for c in range(pi.shape[0]):
        i = pi[c]
        j = pj[c]
        rs = radius[i] + radius[j]
        delta = _overlap(pos, radius, i, j)
        s_ov += delta / (0.5 * rs)
        m_ov = max(m_ov, delta / min(radius[i], radius[j]))
        s_f += 0.5 * rs * delta
    return pi.shape[0], s_ov, m_ov, s_f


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
