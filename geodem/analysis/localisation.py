"""Localisation of a set of breaks: the planar band where they are densest relative to the specimen.

Part of :mod:`geodem.analysis.failure` (how a specimen failed): the band
search is a module of its own because it is one idea with its own
numerics (a quasi-uniform set of directions, binned projections, a local
refinement, a chance baseline). :func:`localisation` is its entry point.
"""
import math

import numpy as np

#: Golden angle [rad]: successive Fibonacci lattice points turn by it.
_GOLDEN = math.pi * (3.0 - math.sqrt(5.0))


def hemisphere_directions(n):
    """``n`` unit vectors quasi-uniform on the upper hemisphere (Fibonacci lattice).

    A plane's normal and its opposite are the same plane, so the hemisphere
    ``z > 0`` holds every orientation once. Equal steps in ``z`` are equal
    areas (Archimedes), the golden-angle turn spreads them in azimuth.

    Returns
    -------
    (n, 3) ndarray
    """
    k = np.arange(n) + 0.5
    z = 1.0 - k / n
    r = np.sqrt(1.0 - z * z)
    phi = k * _GOLDEN
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def _cap_directions(pole, half_angle, n):
    """``n`` Fibonacci directions in the spherical cap of ``half_angle`` [rad] around ``pole``."""
    k = np.arange(n) + 0.5
    z = 1.0 - (1.0 - math.cos(half_angle)) * k / n
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = k * _GOLDEN
    # An orthonormal frame (u, v, pole): the cap's own z axis is the pole.
    helper = np.eye(3)[int(np.argmin(np.abs(pole)))]
    u = np.cross(pole, helper)
    u /= np.linalg.norm(u)
    v = np.cross(pole, u)
    return (np.outer(r * np.cos(phi), u) + np.outer(r * np.sin(phi), v)
            + np.outer(z, pole))


#: Bins per band width of the coarse scan: a band there starts on a bin edge.
_SUB = 8
#: Points of the chance cloud: a seeded uniform sample of the box when no
#: reference is given, a seeded subset of a larger reference (the fraction
#: of the cloud in a band to about +-0.01; the cost grows with it).
_N_REFERENCE = 2000


def _project(normals, x):
    """``normals @ x.T`` (einsum: a threaded matrix product of inner size 3 is slower)."""
    return np.einsum("ik,jk->ij", normals, x)


def _windows(idx, n_bins, weight):
    """Points per band of ``_SUB`` consecutive bins, per row of bin indices, times ``weight``."""
    m = len(idx)
    rows = np.arange(m)[:, None] * n_bins
    c = np.bincount((idx + rows).ravel(), minlength=m * n_bins).reshape(m, n_bins)
    cs = np.concatenate([np.zeros((m, 1), np.int64), np.cumsum(c, axis=1)], axis=1)
    return (cs[:, _SUB:] - cs[:, :-_SUB]) * weight


#: The most bins a cloud may span along a normal: a specimen is some tens of band
#: widths long, so the (normals x bins) table stays within tens of megabytes.
_MAX_BINS = 20_000


class _Binned:
    """The chance cloud binned along each of a set of normals, at ``width / _SUB``.

    The bins start ``_SUB`` bins below the cloud's lowest projection and end
    as far above its highest, so a band may reach past the specimen's
    surface; breaks are binned on the same edges (clipped into them: a
    break outside the specimen's own extent is on its surface). Binned
    once, it serves the breaks and every chance set of a search.
    """

    def __init__(self, ref, normals, width):
        self.normals, self.h = normals, width / _SUB
        p = _project(normals, ref)
        self.lo = p.min(axis=1) - _SUB * self.h
        span = float((p.max(axis=1) - self.lo).max() / self.h)
        if not span < _MAX_BINS:
            # one misplaced point made this (normals x bins) table ask for 24 GB
            raise ValueError(f"the cloud spans {span:.3g} band widths / {_SUB}: more than "
                             f"{_MAX_BINS} bins (a point far outside the specimen?)")
        self.n_bins = int(np.ceil(span)) + _SUB + 1
        self.windows = _windows(self.bins(p), self.n_bins, 1.0 / len(ref))

    def bins(self, proj, rows=slice(None)):
        """Bin indices of projections on the normals ``rows``."""
        idx = ((proj - self.lo[rows, None]) / self.h).astype(np.int64)
        return np.clip(idx, 0, self.n_bins - 1)

    def best(self, x):
        """Best band per normal on the bin grid: (score, centre) arrays.

        ``score = breaks inside / N - reference inside / M``: counting is a
        ``bincount`` and a cumulative sum, O(N) per direction instead of a
        sort; the exact offset is found afterwards for the best direction
        only (:func:`_exact_band`).
        """
        score, j = np.empty(len(self.normals)), np.empty(len(self.normals), np.int64)
        step = max(1, 4_000_000 // len(x))        # a few tens of MB at a time
        for a in range(0, len(self.normals), step):
            b = slice(a, a + step)
            sc = _windows(self.bins(_project(self.normals[b], x), b), self.n_bins, 1.0 / len(x))
            sc -= self.windows[b]
            j[b] = np.argmax(sc, axis=1)
            score[b] = sc[np.arange(len(sc)), j[b]]
        return score, self.lo + (j + 0.5 * _SUB) * self.h


def _exact_band(x, ref, normal, width):
    """The best band along one normal: (score, breaks inside, reference inside, centre).

    Candidate bands have a break on one edge (moving a band until a break
    touches an edge loses none; it may pass reference points, which only
    the grid of :func:`_scan` would catch, to about one point in ``M``).
    """
    p, q = np.sort(x @ normal), np.sort(ref @ normal)
    start = np.concatenate([p, p - width])          # band [start, start + width]
    kb = np.searchsorted(p, start + width, side="right") - np.searchsorted(p, start, side="left")
    kr = np.searchsorted(q, start + width, side="right") - np.searchsorted(q, start, side="left")
    sc = kb / len(p) - kr / len(q)
    i = int(np.argmax(sc))
    return float(sc[i]), int(kb[i]), int(kr[i]), float(start[i] + 0.5 * width)


def _search(x, ref, width, coarse, refine):
    """The band of the largest excess of ``x`` over ``ref`` (both centred alike).

    ``coarse`` is ``ref`` binned along the hemisphere's directions
    (:class:`_Binned`), shared by the chance sets of the same search.

    Returns
    -------
    (score, breaks inside, reference inside, normal, centre)
    """
    score, _ = coarse.best(x)
    k = int(np.argmax(score))
    best_score, normal = float(score[k]), coarse.normals[k]
    # Mean spacing of the lattice: each refinement searches a cap a few
    # spacings wide around the best normal, then a tighter one.
    spacing = math.sqrt(2.0 * math.pi / len(coarse.normals))
    for half in (2.5 * spacing, 0.5 * spacing)[:2 if refine else 0]:
        cap = _cap_directions(normal, half, 100)
        sc, _ = _Binned(ref, cap, width).best(x)
        k = int(np.argmax(sc))
        if sc[k] > best_score:
            best_score, normal = float(sc[k]), cap[k]
    best = (*_exact_band(x, ref, normal, width), normal)
    return _polish(x, ref, width, best)


def _polish(x, ref, width, best):
    """The plane fitted to the band's breaks, where its band holds as many of them.

    Many bands hold every point of a set that lies in a plane much thinner
    than ``width``; the search takes the one with the least of the chance
    cloud, tilted towards the specimen's shortest chords (5 deg off at two
    diameters on a test plane at 45 deg). The total-least-squares plane of
    the breaks inside (the normal of least variance, through their centre)
    is the orientation they define; it replaces the band's where it holds
    at least as many breaks (a thin plane), not where the breaks are a
    diffuse cloud (there the fit is the band's own orientation anyway).
    """
    score, kb, kr, centre, normal = best
    inside = np.abs(x @ normal - centre) <= 0.5 * width
    if inside.sum() < 3:
        return score, kb, kr, normal, centre
    cand = np.linalg.eigh(np.cov(x[inside].T))[1][:, 0]
    c2 = float(np.mean(x[inside] @ cand))
    kb2 = int(np.sum(np.abs(x @ cand - c2) <= 0.5 * width))
    if kb2 < kb:
        return score, kb, kr, normal, centre
    kr2 = int(np.sum(np.abs(ref @ cand - c2) <= 0.5 * width))
    return kb2 / len(x) - kr2 / len(ref), kb2, kr2, cand, c2


def _chance_excess(n, ref, width, box, coarse, refine, rng, samples):
    """Mean excess the search finds in ``samples`` chance sets of ``n`` points."""
    out = []
    for _ in range(samples):
        if box is None:      # breaks at random among the reference points
            cloud = ref[rng.choice(len(ref), size=n, replace=n > len(ref))]
        else:
            cloud = rng.uniform(box[0], box[1], size=(n, 3))
        out.append(_search(cloud, ref, width, coarse, refine)[0])
    return float(np.mean(out))


def _chance_cloud(pts, box, reference, rng):
    """(box, cloud): a uniform cloud in ``box`` (default the points' bounding box), or the
    ``reference`` points (a seeded subset of ``_N_REFERENCE`` where there are more)."""
    if reference is None:
        box = (pts.min(axis=0), pts.max(axis=0)) if box is None else box
        return box, rng.uniform(box[0], box[1], size=(_N_REFERENCE, 3))
    ref = np.asarray(reference, dtype=float).reshape(-1, 3)
    if len(ref) > _N_REFERENCE:
        ref = ref[np.sort(rng.choice(len(ref), size=_N_REFERENCE, replace=False))]
    return None, ref


def localisation(points, band_width, axis=2, box=None, reference=None, n_directions=1000,
                 refine=True, seed=0, chance_samples=None, min_points=10):
    """The planar band of ``band_width`` where ``points`` are most concentrated, against chance.

    The band maximises ``fraction - baseline_fraction``: the fraction of
    the points inside ``|n . x - c| <= band_width / 2`` less the fraction of
    a chance cloud inside the same band (a uniform cloud in the bounding
    box, or the ``reference`` points). Counting the points alone would pick,
    for any diffuse set, the band along the specimen's longest chords (2.6
    mm wide, a vertical diagonal band holds 37 % of a 10 x 10 x 20 mm
    prism, a horizontal one 13 %: the breaks of a direct tension test,
    concentrated in a horizontal zone, were read as a vertical band): the
    excess is where the points are denser than the specimen is. As any
    maximum over many bands, it is positive in noise too:
    ``chance_excess`` is what the same search finds in chance sets of as
    many points; a set is localised where ``excess`` is well above it.

    Parameters
    ----------
    points : (N, 3) array_like
        Break positions [m].
    band_width : float
        Full width of the band [m].
    axis : int
        The loading axis (0, 1, 2), for the inclination.
    box : ((3,), (3,)), optional
        Bounds of the uniform chance cloud; default the points' bounding box.
    reference : (K, 3) array_like, optional
        The chance cloud itself instead (e.g. the centres of the specimen's
        breakable bonds: breaks at random bonds, in the specimen's own
        shape, which a box misjudges for a cylinder or disc); a seeded
        subset of ``_N_REFERENCE`` where it has more.
    n_directions : int
        Normals searched on the hemisphere (Fibonacci lattice), then, with
        ``refine``, two finer caps around the best one.
    seed : int
        Seed of the chance clouds: the same points give the same numbers.
    chance_samples : int, optional
        Chance sets averaged for ``chance_excess``; default ``ceil(1000 / N)``
        within [1, 4] (a small set's chance excess scatters most).
    min_points : int
        Fewer points define no band: all values None.

    Returns
    -------
    dict
        ``n_points``, ``band_width_m``, ``fraction`` (inside the band),
        ``baseline_fraction`` (the chance cloud inside the same band),
        ``excess`` (their difference), ``chance_excess``, ``normal`` (unit,
        its component along the axis >= 0), ``offset_m`` (``c``),
        ``inclination_deg`` (angle between the plane and the loading axis:
        0 the plane contains the axis, 90 it is normal to it).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    out = {"n_points": int(len(pts)), "band_width_m": float(band_width), "fraction": None,
           "baseline_fraction": None, "excess": None, "chance_excess": None, "normal": None,
           "offset_m": None, "inclination_deg": None}
    if len(pts) < max(min_points, 3) or not band_width > 0 or not np.isfinite(pts).all():
        return out
    rng = np.random.default_rng(seed)
    box, ref = _chance_cloud(pts, box, reference, rng)
    centre = ref.mean(axis=0)       # one origin for both clouds: offsets compare
    ref = ref - centre
    coarse = _Binned(ref, hemisphere_directions(n_directions), band_width)
    score, kb, kr, normal, c = _search(pts - centre, ref, band_width, coarse, refine)
    if chance_samples is None:
        chance_samples = int(np.clip(math.ceil(1000 / len(pts)), 1, 4))
    box_c = None if box is None else (np.asarray(box[0]) - centre, np.asarray(box[1]) - centre)
    chance = _chance_excess(len(pts), ref, band_width, box_c, coarse, refine, rng,
                            chance_samples)
    # One orientation per plane: the normal points up the loading axis.
    if normal[axis] < 0 or (normal[axis] == 0 and normal[np.argmax(np.abs(normal))] < 0):
        normal, c = -normal, -c
    out.update({"fraction": kb / len(pts), "baseline_fraction": kr / len(ref),
                "excess": float(score), "chance_excess": chance,
                "normal": [float(v) for v in normal], "offset_m": float(c + normal @ centre),
                "inclination_deg": math.degrees(math.asin(min(abs(float(normal[axis])), 1.0)))})
    return out
