"""Clusters by a 3-D stamp logic in the spirit of Cho, Martin & Sego (2007).

Cho et al. place non-overlapping "stamps" in the particle assembly and clump
the particles that fall inside each stamp. In 3-D, random sequential
placement of non-overlapping spheres jams at about 38 % of the volume, so
plain stamps leave most particles free, while the paper (section 2.3) keeps
only about one quarter free. The modification used here:

1. stamps are spheres with radii drawn uniformly from ``stamp_radius`` (in
   mean particle radii), placed at random positions (random sequential
   addition) so that no two stamps overlap, until ``max_attempts`` placements
   in a row fail or the budget is spent;
2. all stamps are then scaled by one common factor ``s`` (found by bisection)
   so that the fraction of particles outside every scaled stamp matches
   ``free_fraction``. Where scaled stamps overlap, a particle joins the stamp
   with the smallest ``|x - c| / R`` (a multiplicatively weighted Voronoi
   split), so the stamps keep their size ratios and never share a particle;
3. a stamp that catches a single particle is no cluster: that particle stays free.

The stamp centres are drawn in the bounding box of the particle centres, so
clusters are cut by the specimen surface as grains are.
"""
import numpy as np


def place_stamps(lo, hi, radius_range, rng, max_attempts=20000):
    """Non-overlapping random spheres in the box [lo, hi] (centres inside).

    Returns
    -------
    centres : (S, 3), radii : (S,)
    """
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    rmin, rmax = radius_range
    centres = []
    radii = []
    fails = 0
    # A failure streak this long means the box is (nearly) jammed.
    patience = max(200, max_attempts // 10)
    for _ in range(max_attempts):
        c = lo + (hi - lo) * rng.random(3)
        r = rmin + (rmax - rmin) * rng.random()
        if centres:
            d = np.linalg.norm(np.asarray(centres) - c, axis=1)
            if np.any(d < np.asarray(radii) + r):
                fails += 1
                if fails >= patience:
                    break
                continue
        centres.append(c)
        radii.append(r)
        fails = 0
    return np.asarray(centres, float).reshape(-1, 3), np.asarray(radii, float)


def _assign(pos, centres, radii, scale):
    """Cluster id of each particle for stamps scaled by ``scale`` (-1: none)."""
    if len(radii) == 0:
        return np.full(len(pos), -1, np.int64)
    # Chunked to bound memory: N x S distances.
    out = np.empty(len(pos), np.int64)
    for a in range(0, len(pos), 2048):
        p = pos[a:a + 2048]
        rel = np.linalg.norm(p[:, None, :] - centres[None, :, :], axis=2) / radii[None, :]
        best = np.argmin(rel, axis=1)
        out[a:a + 2048] = np.where(rel[np.arange(len(p)), best] < scale, best, -1)
    return out


def _drop_singletons(cid):
    ids, counts = np.unique(cid[cid >= 0], return_counts=True)
    single = ids[counts < 2]
    cid = cid.copy()
    cid[np.isin(cid, single)] = -1
    # renumber 0..K-1 in order of first appearance of the stamp index
    keep = np.unique(cid[cid >= 0])
    remap = np.full(cid.max() + 2 if len(cid) else 1, -1, np.int64)
    remap[keep] = np.arange(len(keep))
    out = np.where(cid >= 0, remap[np.maximum(cid, 0)], -1)
    return out


def stamp_clusters(pos, radius, rng, stamp_radius=(1.5, 3.0), free_fraction=0.25,
                   max_attempts=20000):
    """Cluster ids (-1 = free) of particles from the modified stamp logic.

    Parameters
    ----------
    pos, radius : arrays
        The particles.
    rng : numpy.random.Generator
    stamp_radius : (min, max)
        Stamp radii at placement, in mean particle radii.
    free_fraction : float
        Target fraction of particles outside every cluster.
    max_attempts : int
        Random placements tried.

    Returns
    -------
    cluster : (N,) int32
    info : dict
        ``n_stamps``, ``scale`` (the common factor of step 2),
        ``free_fraction`` (achieved), ``n_clusters``, ``mean_cluster_size``.
    """
    pos = np.asarray(pos, float)
    n = len(pos)
    rmean = float(np.mean(radius))
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    centres, radii = place_stamps(lo, hi, (stamp_radius[0] * rmean, stamp_radius[1] * rmean),
                                  rng, max_attempts)
    if free_fraction >= 1.0 or len(radii) == 0 or n == 0:
        cid = np.full(n, -1, np.int64)
        scale = 0.0
    else:
        def free_of(s):
            return np.mean(_drop_singletons(_assign(pos, centres, radii, s)) < 0)
        lo_s, hi_s = 0.0, 1.0
        while free_of(hi_s) > free_fraction and hi_s < 64:
            hi_s *= 2.0
        # The free fraction is a step function of s: 40 halvings pin it.
        for _ in range(40):
            mid = 0.5 * (lo_s + hi_s)
            if free_of(mid) > free_fraction:
                lo_s = mid
            else:
                hi_s = mid
        scale = hi_s
        cid = _drop_singletons(_assign(pos, centres, radii, scale))
    sizes = np.bincount(cid[cid >= 0]) if np.any(cid >= 0) else np.zeros(0)
    info = {
        "n_stamps": int(len(radii)),
        "scale": float(scale),
        "free_fraction": float(np.mean(cid < 0)) if n else 0.0,
        "n_clusters": int(len(sizes)),
        "mean_cluster_size": float(sizes.mean()) if len(sizes) else 0.0,
    }
    return cid.astype(np.int32), info
