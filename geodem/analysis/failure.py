"""Measures of the failure process of a test: how far cracking had gone, the arrest, the band.

The metrics of :mod:`geodem.analysis.stress_strain` say how strong a
specimen was; these say how it failed (SPEC section 5, "the failure
process": first breaks, arrest of the fracture after about 20 % stress
release, a localised fracture rather than a disintegrated specimen). They
are in the *loading sense* of that module (tension negated) and use its
peak (the largest quasi-static stress) and crack initiation stress.

How each number is measured
---------------------------
- **Broken fractions**: bonds broken (tension + compression, settling
  included, as ``bonds_broken_at_peak``) over the specimen's breakable
  bonds, at the peak row, at the *80 % post-peak row* (the first row after
  the peak whose stress is below ``post_peak_fraction`` = 0.8 times the
  peak, quasi-static or not: the drop is a state, not a force to trust) and
  at the end of the run.
- **Arrest** (``arrest_stress_Pa``, ``arrest_strain``,
  ``stress_drop_at_arrest``): the first post-peak arrest of the fracture.
  Among the quasi-static rows after the peak (dynamic ratio at most
  ``analysis.dynamic_ratio``, as for the peak: during a collapse the frame
  force is the impact of released particles, whose ups and downs are no
  recovery), follow the running minimum of the stress; the arrest is that
  minimum at the first row where the stress has risen above it by more than
  ``recovery_tolerance`` (2 %) of the peak -- a stress minimum followed by a
  recovery before any further fall (a further fall first would have lowered
  the running minimum). None when the stress never recovers (a clean brittle
  collapse, or a run that ends in the drop). ``stress_drop_at_arrest`` is
  ``1 - arrest / peak`` (the paper reads about 0.2).
- **Localisation** of the broken bonds (:func:`localisation`): the fraction
  of the breaks inside the best planar band of width 1 and 2 mean particle
  diameters, the same fraction for as many breaks drawn at random among the
  specimen's breakable bonds (the baseline: a fraction near it is chance),
  their difference ``excess``, the band's normal and its inclination to the
  loading axis (0 deg: the plane contains the axis, axial splitting; 90 deg:
  normal to the axis). Of all breaks at the end and of those up to the 80 %
  post-peak row. A break is at the bond's centre where ``breaks.csv`` logs
  it, else at the midpoint of the pair at the start.
- **Break rate** (:func:`break_rate`): bonds broken per strain bin, for the
  stress-strain figure.

The Brazilian test's "strain" is platen travel over D: its strains here
(``arrest_strain``, ``strain_at_80_post_peak``) are that travel, as its
``peak_strain``.
"""
import math

import numpy as np

from ..runtime.stop import settled_kinetic
from .stress_strain import dynamic_ratio, loading_sign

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


def _best_bands(x, normals, width, max_elements=4_000_000):
    """For each normal, the most points of ``x`` in one band of ``width`` and its offset.

    The best band along a direction starts at one of the sorted projections
    (sliding it up to the next point only loses points), so the count is a
    sliding window over the sorted projections, O(N log N) per direction.
    All directions of a chunk are searched at once: each row is shifted
    past the previous one's range, so a single ``searchsorted`` over the
    flattened rows never counts across rows.

    Returns
    -------
    counts : (M,) int ndarray
    offsets : (M,) ndarray
        Centre ``c`` of each best band, ``|n . x - c| <= width / 2``.
    """
    n = len(x)
    counts = np.empty(len(normals), dtype=np.int64)
    offsets = np.empty(len(normals))
    step = max(1, max_elements // max(n, 1))
    for a in range(0, len(normals), step):
        p = np.sort(normals[a:a + step] @ x.T, axis=1)
        m = len(p)
        rel = p - p[:, :1]
        shift = float(rel[:, -1].max()) + 2.0 * width + 1.0
        flat = (rel + shift * np.arange(m)[:, None]).ravel()
        hi = np.searchsorted(flat, flat + width, side="right")
        cnt = (hi - np.arange(m * n)).reshape(m, n)
        i = np.argmax(cnt, axis=1)
        rows = np.arange(m)
        counts[a:a + m] = cnt[rows, i]
        offsets[a:a + m] = p[rows, i] + 0.5 * width
    return counts, offsets


def _search(x, width, n_directions, refine):
    """The best band of ``x`` (centred points): (count, normal, offset)."""
    normals = hemisphere_directions(n_directions)
    counts, offsets = _best_bands(x, normals, width)
    k = int(np.argmax(counts))
    best = (int(counts[k]), normals[k], float(offsets[k]))
    # Mean spacing of the lattice: each refinement searches a cap a few
    # spacings wide around the best normal, then a tighter one.
    spacing = math.sqrt(2.0 * math.pi / n_directions)
    for half in (2.5 * spacing, 0.5 * spacing)[:2 if refine else 0]:
        cap = _cap_directions(best[1], half, 200)
        c, o = _best_bands(x, cap, width)
        k = int(np.argmax(c))
        if c[k] > best[0]:
            best = (int(c[k]), cap[k], float(o[k]))
    return _polish(x, width, *best)


def _polish(x, width, count, normal, offset):
    """The plane fitted to the band's points, where it keeps at least as many inside.

    Many normals tie for the largest count when the points lie in a band
    much thinner than ``width``; the first of them found can be several
    degrees off. The total-least-squares plane of the points inside (the
    normal of least variance) is the orientation they define.
    """
    inside = np.abs(x @ normal - offset) <= 0.5 * width
    if inside.sum() < 3:
        return count, normal, offset
    cand = np.linalg.eigh(np.cov(x[inside].T))[1][:, 0]
    c, o = _best_bands(x, cand[None, :], width)
    if c[0] >= count:
        return int(c[0]), cand, float(o[0])
    return count, normal, offset


def _baseline(points, width, box, reference, n_directions, refine, seed, samples):
    """Mean best-band fraction of ``samples`` chance clouds of ``len(points)`` points."""
    rng = np.random.default_rng(seed)
    n = len(points)
    out = []
    for _ in range(samples):
        if reference is not None:
            pick = rng.choice(len(reference), size=n, replace=n > len(reference))
            cloud = reference[pick]
        else:
            cloud = rng.uniform(box[0], box[1], size=(n, 3))
        cloud = cloud - cloud.mean(axis=0)
        out.append(_search(cloud, width, n_directions, refine)[0] / n)
    return float(np.mean(out))


def localisation(points, band_width, axis=2, box=None, reference=None, n_directions=1000,
                 refine=True, seed=0, baseline_samples=None, min_points=10):
    """The planar band of ``band_width`` holding the most ``points``, against chance.

    Parameters
    ----------
    points : (N, 3) array_like
        Break positions [m].
    band_width : float
        Full width of the band [m]: a point is inside when
        ``|n . x - c| <= band_width / 2``.
    axis : int
        The loading axis (0, 1, 2), for the inclination.
    box : ((3,), (3,)), optional
        Bounds of the uniform chance cloud; default the points' bounding box.
    reference : (K, 3) array_like, optional
        Draw the chance cloud from these points instead (e.g. the centres of
        the specimen's breakable bonds: breaks at random bonds, in the
        specimen's own shape, which a box misjudges for a cylinder or disc).
    n_directions : int
        Normals searched on the hemisphere (Fibonacci lattice), then, with
        ``refine``, two finer caps around the best one.
    seed : int
        Seed of the chance clouds: the same points give the same numbers.
    baseline_samples : int, optional
        Chance clouds averaged; default ``ceil(1000 / N)`` within [1, 8], so
        that a small set, whose chance fraction scatters most, gets more.
    min_points : int
        Fewer points define no band: all values None.

    Returns
    -------
    dict
        ``n_points``, ``band_width_m``, ``fraction`` (inside the best band),
        ``baseline_fraction`` (the same search on the chance clouds, mean),
        ``excess`` (``fraction - baseline_fraction``), ``normal`` (unit, its
        component along the axis >= 0), ``offset_m`` (``c``),
        ``inclination_deg`` (angle between the plane and the loading axis:
        0 the plane contains the axis, 90 it is normal to it).
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 3)
    out = {"n_points": int(len(pts)), "band_width_m": float(band_width), "fraction": None,
           "baseline_fraction": None, "excess": None, "normal": None, "offset_m": None,
           "inclination_deg": None}
    if len(pts) < max(min_points, 3) or not band_width > 0 or not np.isfinite(pts).all():
        return out
    centre = pts.mean(axis=0)
    count, normal, offset = _search(pts - centre, band_width, n_directions, refine)
    # One orientation per plane: the normal points up the loading axis.
    if normal[axis] < 0 or (normal[axis] == 0 and normal[np.argmax(np.abs(normal))] < 0):
        normal, offset = -normal, -offset
    if box is None:
        box = (pts.min(axis=0), pts.max(axis=0))
    ref = None if reference is None else np.asarray(reference, dtype=float).reshape(-1, 3)
    if baseline_samples is None:
        baseline_samples = int(np.clip(math.ceil(1000 / len(pts)), 1, 8))
    base = _baseline(pts, band_width, box, ref, n_directions, refine, seed, baseline_samples)
    frac = count / len(pts)
    cos = min(abs(float(normal[axis])), 1.0)
    out.update({"fraction": frac, "baseline_fraction": base, "excess": frac - base,
                "normal": [float(v) for v in normal],
                "offset_m": float(offset + normal @ centre),
                "inclination_deg": math.degrees(math.asin(cos))})
    return out


def nice_bin_width(span, n_bins=80):
    """A 1-2-5 bin width that cuts ``span`` into at least ``n_bins`` bins (0 for no span)."""
    if not span > 0:
        return 0.0
    raw = span / n_bins
    mag = 10.0 ** math.floor(math.log10(raw))
    for f in (5.0, 2.0, 1.0):
        if f * mag <= raw:
            return f * mag
    return mag


def break_rate(history, kind="uniaxial_compression", bin_width=None, n_bins=80):
    """Bonds broken per unit strain against strain (loading sense), in bins.

    Each row's new breaks (tension + compression, from the cumulative
    columns) count in the bin of that row's strain; bonds broken while the
    specimen settled (the first row) are at no strain and are left out.

    Parameters
    ----------
    history : DataFrame
        history.csv rows.
    kind : str
        Load case kind (its loading sign).
    bin_width : float, optional
        Strain per bin; default :func:`nice_bin_width` of the strain range.

    Returns
    -------
    dict or None
        ``edges`` (strain), ``counts`` (bonds broken per bin), ``rate``
        (per unit strain, ``counts / bin_width``), ``bin_width``. None
        without a strain range (fewer than two rows).
    """
    if history is None or len(history) < 2:
        return None
    e = loading_sign(kind) * history["axial_strain"].to_numpy(float)
    total = (history["bonds_broken_tension"].to_numpy(np.int64)
             + history["bonds_broken_compression"].to_numpy(np.int64))
    lo, hi = float(np.min(e)), float(np.max(e))
    width = float(bin_width) if bin_width else nice_bin_width(hi - lo, n_bins)
    if not width > 0:
        return None
    start = math.floor(lo / width) * width
    n = max(1, int(math.ceil((hi - start) / width)))
    edges = start + width * np.arange(n + 1)
    edges[-1] = max(edges[-1], hi)   # the last row inside despite roundoff
    counts, _ = np.histogram(e[1:], bins=edges, weights=np.diff(total))
    return {"edges": edges, "counts": counts, "rate": counts / width, "bin_width": width}


def first_arrest(strain, stress, peak_row, peak, tolerance=0.02, rows=None):
    """The first post-peak arrest: (row, stress, strain), or None (see the module doc).

    Parameters
    ----------
    strain, stress : (N,) array_like
        Loading sense.
    peak_row : int
        Row of the peak; only later rows are read.
    peak : float
        The peak stress (the tolerance is a fraction of it).
    tolerance : float
        A recovery is a rise above the running minimum by more than
        ``tolerance * peak``.
    rows : array_like of int, optional
        The rows to read (the quasi-static ones); default all.
    """
    s = np.asarray(stress, dtype=float)
    idx = np.arange(len(s)) if rows is None else np.asarray(rows, dtype=np.int64)
    idx = idx[idx > peak_row]
    if len(idx) < 2 or not peak > 0:
        return None
    post = s[idx]
    running = np.minimum.accumulate(post)
    up = np.nonzero(post > running + tolerance * peak)[0]
    if len(up) == 0:
        return None
    # The running minimum at the first recovery, at its first row.
    j = int(np.argmin(post[:up[0] + 1]))
    k = int(idx[j])
    return k, float(s[k]), float(np.asarray(strain, dtype=float)[k])


def quasi_static_rows(history, kind, volume, limit):
    """Rows whose dynamic ratio is at most ``limit`` (stress_strain's rule for the peak)."""
    sg = loading_sign(kind)
    e = sg * history["axial_strain"].to_numpy(float)
    s = sg * history["axial_stress_Pa"].to_numpy(float)
    ke = history["kinetic_energy_nonaffine_J"].to_numpy(float)
    ke = np.maximum(ke - settled_kinetic(e[0], ke[0]), 0.0)
    return np.nonzero(dynamic_ratio(e, s, ke, volume) <= limit)[0]


def break_positions(breaks, specimen):
    """(N, 3) positions of the logged breaks, in the order of ``breaks``.

    ``breaks.csv``'s ``x, y, z`` (the bond's centre when it broke) where the
    file has them, else the midpoint of the pair at the start.
    """
    if all(c in breaks.columns for c in ("x", "y", "z")):
        xyz = breaks[["x", "y", "z"]].to_numpy(float)
        if np.isfinite(xyz).all():
            return xyz
    pos = specimen.particles.pos
    i = breaks["i"].to_numpy(np.int64)
    j = breaks["j"].to_numpy(np.int64)
    return 0.5 * (pos[i] + pos[j])


def _row_of(e, s, peak, e_peak):
    """The history row of the metrics' peak (the same floats, so the nearest is it)."""
    scale_s = abs(peak) or 1.0
    scale_e = float(np.max(np.abs(e))) or 1.0
    return int(np.argmin(np.abs(s - peak) / scale_s + np.abs(e - e_peak) / scale_e))


def _band_set(points, widths, diameter, axis, reference, **kw):
    """Localisation of ``points`` for each band width (in diameters): {"band_1d": ...}."""
    return {f"band_{w:g}d": localisation(points, w * diameter, axis, reference=reference, **kw)
            for w in widths}


def _empty_measures(broken_final):
    keys = ("crack_initiation_over_peak", "broken_fraction_at_peak",
            "broken_fraction_at_80_post_peak", "strain_at_80_post_peak", "arrest_stress_Pa",
            "arrest_strain", "stress_drop_at_arrest")
    out = {k: None for k in keys}
    out["broken_fraction_final"] = broken_final
    out["localisation"] = {"final": None, "at_80_post_peak": None}
    return out


def failure_measures(history, breaks_positions, metrics, axis, mean_diameter, n_breakable,
                     kind="uniaxial_compression", break_steps=None, reference=None,
                     calm_rows=None, recovery_tolerance=0.02, post_peak_fraction=0.8,
                     band_widths=(1.0, 2.0), **localisation_kw):
    """The failure-process measures of one run (``result.json``'s ``failure``).

    Parameters
    ----------
    history : DataFrame
        history.csv rows.
    breaks_positions : (B, 3) array_like
        Break positions in the order they broke (:func:`break_positions`).
    metrics : dict
        :func:`~geodem.analysis.stress_strain.stress_strain_metrics` of the
        run: its ``peak_stress_Pa``, ``peak_strain`` and
        ``crack_initiation_stress_Pa`` (None where the run did not fail).
    axis : int
        The loading axis.
    mean_diameter : float
        Mean particle diameter [m]: the band widths are multiples of it.
    n_breakable : int
        Breakable bonds of the specimen.
    kind : str
        Load case kind (its loading sign).
    break_steps : (B,) array_like, optional
        Step of each break, to take the breaks up to a row; default the first
        ``bonds broken`` of that row (breaks.csv is written in order).
    reference : (K, 3) array_like, optional
        Points the chance baseline draws from (:func:`localisation`).
    calm_rows : array_like of int, optional
        Quasi-static rows (:func:`quasi_static_rows`), where the arrest is
        read; default all rows.
    recovery_tolerance, post_peak_fraction, band_widths :
        See the module doc.

    Returns
    -------
    dict
        ``crack_initiation_over_peak``, ``broken_fraction_at_peak``,
        ``broken_fraction_at_80_post_peak``, ``strain_at_80_post_peak``,
        ``broken_fraction_final``, ``arrest_stress_Pa``, ``arrest_strain``,
        ``stress_drop_at_arrest``, ``localisation`` (``final`` and
        ``at_80_post_peak``, each ``{"band_1d": ..., "band_2d": ...}`` of
        :func:`localisation` dicts, or None) and ``settings``. Values a run
        does not have (no failure, no breaks) are None.
    """
    settings = {"post_peak_fraction": float(post_peak_fraction),
                "recovery_tolerance": float(recovery_tolerance),
                "band_widths_diameters": [float(w) for w in band_widths],
                "mean_diameter_m": float(mean_diameter),
                "baseline": "uniform in the breaks' bounding box" if reference is None
                else "as many breaks at random breakable bonds"}
    if history is None or len(history) == 0:
        return {**_empty_measures(None), "settings": settings}
    sg = loading_sign(kind)
    e = sg * history["axial_strain"].to_numpy(float)
    s = sg * history["axial_stress_Pa"].to_numpy(float)
    total = (history["bonds_broken_tension"].to_numpy(np.int64)
             + history["bonds_broken_compression"].to_numpy(np.int64))
    nb = int(n_breakable)

    def fraction(row):
        return float(total[row] / nb) if nb > 0 else None

    out = _empty_measures(fraction(-1))
    out["settings"] = settings
    pts = np.asarray(breaks_positions, dtype=float).reshape(-1, 3)
    bands = dict(widths=band_widths, diameter=float(mean_diameter), axis=int(axis),
                 reference=reference, **localisation_kw)
    out["localisation"]["final"] = _band_set(pts, **bands)
    peak, e_peak = metrics.get("peak_stress_Pa"), metrics.get("peak_strain")
    if peak is None or e_peak is None or not peak > 0:
        return out       # no failure: no peak to measure the process from
    ip = _row_of(e, s, peak, e_peak)
    ci = metrics.get("crack_initiation_stress_Pa")
    out["crack_initiation_over_peak"] = float(ci / peak) if ci is not None else None
    out["broken_fraction_at_peak"] = fraction(ip)
    below = np.nonzero(s[ip + 1:] < post_peak_fraction * peak)[0]
    if len(below):
        k = ip + 1 + int(below[0])
        out["broken_fraction_at_80_post_peak"] = fraction(k)
        out["strain_at_80_post_peak"] = float(e[k])
        if break_steps is not None:
            upto = np.asarray(break_steps) <= history["step"].to_numpy()[k]
        else:
            upto = np.arange(len(pts)) < total[k]
        # A brittle collapse often breaks every bond it will before the
        # frame sees the drop: then the two sets are one (and cost once).
        out["localisation"]["at_80_post_peak"] = (
            out["localisation"]["final"] if upto.all() else _band_set(pts[upto], **bands))
    arrest = first_arrest(e, s, ip, peak, recovery_tolerance, calm_rows)
    if arrest is not None:
        _, s_a, e_a = arrest
        out.update({"arrest_stress_Pa": s_a, "arrest_strain": e_a,
                    "stress_drop_at_arrest": float(1.0 - s_a / peak)})
    return out


def run_failure_measures(result, specimen, metrics):
    """:func:`failure_measures` of a parsed run directory.

    Parameters
    ----------
    result : geodem.engines.base.Result
        Its history, breaks and load case.
    specimen : geodem.model.Specimen
        The specimen at the start: particle size, breakable bonds, and their
        centres for the chance baseline.
    metrics : dict
        The run's stress-strain metrics.
    """
    lc, h, br = result.loadcase, result.history, result.breaks
    p, b = specimen.particles, specimen.bonds
    centres = 0.5 * (p.pos[b.i] + p.pos[b.j])[b.breakable]
    calm = None
    if len(h) > 0:
        volume = lc.measure.area_m2 * lc.measure.length_m
        calm = quasi_static_rows(h, lc.kind, volume, lc.analysis.dynamic_ratio)
    return failure_measures(
        h, break_positions(br, specimen), metrics, int(lc.axis),
        2.0 * float(p.radius.mean()), int(b.breakable.sum()), kind=lc.kind,
        break_steps=br["step"].to_numpy(np.int64), calm_rows=calm,
        reference=centres if len(centres) else None)
