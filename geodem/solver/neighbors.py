"""Cell-grid neighbour search with a Verlet skin.

The list is a full one (every pair appears for both particles) in CSR form, so
force kernels can gather per particle in parallel without write conflicts.
It holds the unbonded pairs only: a bonded pair, intact or broken, is
reached through its particles' bonds (:func:`bond_csr`), so the force pass
does not walk the bonded pairs a second time only to skip them (about 3/4
of all close pairs in a bonded specimen).
"""
import numba as nb
import numpy as np

#: Neighbours a particle lists in the rebuild's single visit (see build_neighbors).
NEIGHBOUR_CAPACITY = 16


@nb.njit(cache=True)
def _cell_setup(pos, cell_size, max_cells):
    n = pos.shape[0]
    lo = np.empty(3)
    hi = np.empty(3)
    for k in range(3):
        lo[k] = pos[0, k]
        hi[k] = pos[0, k]
    for i in range(n):
        for k in range(3):
            x = pos[i, k]
            if x < lo[k]:
                lo[k] = x
            if x > hi[k]:
                hi[k] = x
    dims = np.empty(3, np.int64)
    cs = cell_size
    # Keep the grid bounded in memory even for a few particles flying far away.
    while True:
        total = 1
        for k in range(3):
            dims[k] = max(1, int((hi[k] - lo[k]) / cs) + 1)
            total *= dims[k]
        if total <= max_cells:
            break
        cs *= 1.26
    return lo, dims, cs


@nb.njit(cache=True)
def _bin(pos, lo, dims, cs):
    n = pos.shape[0]
    ncell = dims[0] * dims[1] * dims[2]
    cell_of = np.empty(n, np.int64)
    counts = np.zeros(ncell + 1, np.int64)
    for i in range(n):
        cx = min(int((pos[i, 0] - lo[0]) / cs), dims[0] - 1)
        cy = min(int((pos[i, 1] - lo[1]) / cs), dims[1] - 1)
        cz = min(int((pos[i, 2] - lo[2]) / cs), dims[2] - 1)
        c = (cx * dims[1] + cy) * dims[2] + cz
        cell_of[i] = c
        counts[c + 1] += 1
    for c in range(ncell):
        counts[c + 1] += counts[c]
    fill = counts[:-1].copy()
    order = np.empty(n, np.int64)
    for i in range(n):
        c = cell_of[i]
        order[fill[c]] = i
        fill[c] += 1
    return cell_of, counts, order


@nb.njit(cache=True)
def _bonded(i, j, pb_start, pb_partner):
    for q in range(pb_start[i], pb_start[i + 1]):
        if pb_partner[q] == j:
            return True
    return False


@nb.njit(cache=True)
def _visit(i, skin, grid, bonded, k0, limit, nbr):
    """Count particle ``i``'s unbonded neighbours, listing them from ``nbr[k0]`` up to
    ``nbr[limit - 1]`` (those past it are counted, not listed).

    ``grid`` is ``(cell_of, cstart, order, spos, srad, dims)``: ``spos, srad``
    are the positions and radii in cell order (``order``): for each of the
    3 x 3 columns around ``i``'s cell, the three cells along z are one
    contiguous run of them, read in a stream. The neighbours come out in the
    order of a cell-by-cell scan. ``bonded`` is the bond CSR ``(p_start,
    p_partner)``: bonded pairs are no neighbours.
    """
    cell_of, cstart, order, spos, srad, dims = grid
    pb_start, pb_partner = bonded
    c = cell_of[i]
    cz = c % dims[2]
    cy = (c // dims[2]) % dims[1]
    cx = c // (dims[1] * dims[2])
    q_i = cstart[c]
    while order[q_i] != i:
        q_i += 1
    p0 = spos[q_i, 0]
    p1 = spos[q_i, 1]
    p2 = spos[q_i, 2]
    ri = srad[q_i]
    z0 = max(cz - 1, 0)
    z1 = min(cz + 1, dims[2] - 1)
    k = k0
    for dx in range(-1, 2):
        x = cx + dx
        if x < 0 or x >= dims[0]:
            continue
        for dy in range(-1, 2):
            y = cy + dy
            if y < 0 or y >= dims[1]:
                continue
            column = (x * dims[1] + y) * dims[2]
            for q in range(cstart[column + z0], cstart[column + z1 + 1]):
                d0 = spos[q, 0] - p0
                d1 = spos[q, 1] - p1
                d2 = spos[q, 2] - p2
                cut = ri + srad[q] + skin
                if d0 * d0 + d1 * d1 + d2 * d2 < cut * cut and q != q_i:
                    j = order[q]
                    if not _bonded(i, j, pb_start, pb_partner):
                        if k < limit:
                            nbr[k] = j
                        k += 1
    return k - k0


@nb.njit(parallel=True, cache=True)
def build_neighbors(pos, radius, skin, pb_start, pb_partner):
    """Full neighbour list of the unbonded pairs closer than r_i + r_j + skin.

    ``pb_start, pb_partner`` are the bonds' per-particle CSR
    (:func:`bond_csr`); the pairs they list are left out.

    Returns
    -------
    start : (N+1,) int64, CSR offsets
    nbr : (K,) int32, neighbour index
    """
    n = pos.shape[0]
    rmax = 0.0
    for i in range(n):
        rmax = max(rmax, radius[i])
    lo, dims, cs = _cell_setup(pos, 2.0 * rmax + skin, max(8 * n, 1000))
    cell_of, cstart, order = _bin(pos, lo, dims, cs)
    spos = np.empty((n, 3))
    srad = np.empty(n)
    for q in nb.prange(n):
        j = order[q]
        for k in range(3):
            spos[q, k] = pos[j, k]
        srad[q] = radius[j]
    # One visit a particle, into a row of NEIGHBOUR_CAPACITY slots; a
    # particle with more neighbours is visited again once the list has room
    # for it (a dense packing of size ratio 1.7 has 16 at most, 9.3 on average).
    counts = np.zeros(n + 1, np.int64)
    rows = np.empty((n, NEIGHBOUR_CAPACITY), np.int32)
    grid = (cell_of, cstart, order, spos, srad, dims)
    bonded = (pb_start, pb_partner)
    for i in nb.prange(n):
        counts[i + 1] = _visit(i, skin, grid, bonded, 0, NEIGHBOUR_CAPACITY, rows[i])
    for i in range(n):
        counts[i + 1] += counts[i]
    nbr = np.empty(counts[n], np.int32)
    for i in nb.prange(n):
        m = counts[i + 1] - counts[i]
        if m <= NEIGHBOUR_CAPACITY:
            for q in range(m):
                nbr[counts[i] + q] = rows[i, q]
        else:
            _visit(i, skin, grid, bonded, counts[i], counts[i + 1], nbr)
    return counts, nbr


def bond_csr(n, bi, bj):
    """Per-particle CSR of bonds (numpy, once per specimen).

    Returns start (N + 1), mid (N), partner and bond id: a particle's bonds
    from ``start[p]`` to ``mid[p]`` are those it is the ``i`` of, from
    ``mid[p]`` to ``start[p + 1]`` those it is the ``j`` of (the bond's
    force vector on it taken with - and +, see
    :func:`geodem.solver.gather.bond_forces`), each in bond order.
    """
    m = len(bi)
    owner = np.concatenate([bi, bj]).astype(np.int64)
    partner = np.concatenate([bj, bi]).astype(np.int32)
    bond = np.concatenate([np.arange(m), np.arange(m)]).astype(np.int32)
    order = np.argsort(owner, kind="stable")
    start = np.zeros(n + 1, np.int64)
    np.cumsum(np.bincount(owner, minlength=n), out=start[1:])
    mid = start[:-1] + np.bincount(np.asarray(bi, np.int64), minlength=n)
    return start, mid, partner[order], bond[order]
