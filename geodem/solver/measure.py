"""Measurements over the contact network (called at record times, not every step)."""
import math

import numba as nb
import numpy as np


@nb.njit(cache=True)
def contact_statistics(pos, radius, nstart, nbr, nbond, intact):
    """Statistics of unbonded particle-particle contacts (each pair once).

    Returns
    -------
    n_contacts, sum of overlap / mean pair radius, max of overlap / smaller
    radius, sum of |F|/(pi/2 E) (force over modulus, i.e. k delta / (pi/2 E)).
    """
    n = pos.shape[0]
    count = 0
    s_ov = 0.0
    m_ov = 0.0
    s_f = 0.0
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nbr[q]
            if j < i:
                continue
            bid = nbond[q]
            if bid >= 0 and intact[bid]:
                continue
            rs = radius[i] + radius[j]
            d2 = 0.0
            for k in range(3):
                e = pos[j, k] - pos[i, k]
                d2 += e * e
            if d2 >= rs * rs:
                continue
            delta = rs - math.sqrt(d2)
            count += 1
            s_ov += delta / (0.5 * rs)
            m_ov = max(m_ov, delta / min(radius[i], radius[j]))
            s_f += 0.5 * rs * delta
    return count, s_ov, m_ov, s_f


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


@nb.njit(cache=True)
def contact_pairs(pos, radius, nstart, nbr, nbond, intact):
    """Arrays (i, j) of touching unbonded pairs with i < j."""
    n = pos.shape[0]
    cnt = 0
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nbr[q]
            if j > i and not (nbond[q] >= 0 and intact[nbond[q]]):
                rs = radius[i] + radius[j]
                d2 = 0.0
                for k in range(3):
                    e = pos[j, k] - pos[i, k]
                    d2 += e * e
                if d2 < rs * rs:
                    cnt += 1
    pi = np.empty(cnt, np.int64)
    pj = np.empty(cnt, np.int64)
    c = 0
    for i in range(n):
        for q in range(nstart[i], nstart[i + 1]):
            j = nbr[q]
            if j > i and not (nbond[q] >= 0 and intact[nbond[q]]):
                rs = radius[i] + radius[j]
                d2 = 0.0
                for k in range(3):
                    e = pos[j, k] - pos[i, k]
                    d2 += e * e
                if d2 < rs * rs:
                    pi[c] = i
                    pj[c] = j
                    c += 1
    return pi, pj
