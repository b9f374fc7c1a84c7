"""Measures of the failure process of a test: how far cracking had gone, the arrest, the band.

The metrics of :mod:`geodem.analysis.stress_strain` say how strong a
specimen was; these say how it failed (SPEC section 5, "the failure
process": first breaks, arrest of the fracture after about 20 % stress
release, a localised fracture rather than a disintegrated specimen). They
are in the *loading sense* of that module (tension negated) and use its
peak (the largest quasi-static stress) and crack initiation stress.

How each number is measured
---------------------------
- **Crack stresses over the peak**: ``crack_initiation_over_peak`` (the
  bond count), ``crack_initiation_volumetric_over_peak``,
  ``crack_damage_over_peak`` and ``first_break_over_peak``: the metrics'
  stresses (:mod:`geodem.analysis.cracking`) over its peak, both sigma_1;
  None where the stress is (see ``crack_measure_reasons``).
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
- **Localisation** of the broken bonds
  (:func:`geodem.analysis.localisation.localisation`): the planar band,
  1 and 2 mean particle diameters wide, where the breaks are most
  concentrated relative to the specimen: the band maximising ``fraction``
  (breaks inside) less ``baseline_fraction`` (the specimen's breakable
  bonds inside the same band: where breaks at random bonds would be),
  their difference ``excess``, the ``chance_excess`` the same search finds
  for as many breaks at random bonds (a set is localised where ``excess``
  is well above it), the band's normal and its inclination to the loading
  axis (0 deg: the plane contains the axis, axial splitting; 90 deg:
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
from dataclasses import dataclass

import numpy as np

from ..runtime.stop import settled_kinetic
from .cracking import RATIO_KEYS
from .localisation import localisation
from .stress_strain import dynamic_ratio, loading_sign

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
    e, _, total = _loading_curves(history, kind)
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


def _empty_measures(broken_final, settings):
    keys = ("crack_initiation_over_peak", *RATIO_KEYS.values(), "broken_fraction_at_peak",
            "broken_fraction_at_80_post_peak", "strain_at_80_post_peak", "arrest_stress_Pa",
            "arrest_strain", "stress_drop_at_arrest")
    out = {k: None for k in keys}
    out.update({"broken_fraction_final": broken_final,
                "localisation": {"final": None, "at_80_post_peak": None, "first": None},
                "settings": settings})
    return out


def _loading_curves(history, kind):
    """Strain, stress (loading sense) and bonds broken (tension + compression) per row."""
    sg = loading_sign(kind)
    total = (history["bonds_broken_tension"].to_numpy(np.int64)
             + history["bonds_broken_compression"].to_numpy(np.int64))
    return (sg * history["axial_strain"].to_numpy(float),
            sg * history["axial_stress_Pa"].to_numpy(float), total)


def _over_peak(metrics, peak):
    """{ratio key: crack stress / peak} of the bond-count crack initiation and of
    :data:`~geodem.analysis.cracking.RATIO_KEYS` (None where the stress is)."""
    pairs = (("crack_initiation_stress_Pa", "crack_initiation_over_peak"), *RATIO_KEYS.items())
    return {ratio: None if metrics.get(key) is None else float(metrics[key] / peak)
            for key, ratio in pairs}


def _first_below(s, row, level):
    """The first row after ``row`` whose stress is below ``level``, or None."""
    below = np.nonzero(s[row + 1:] < level)[0]
    return row + 1 + int(below[0]) if len(below) else None


@dataclass(frozen=True)
class FailureOptions:
    """How the failure process is read (see the module doc).

    ``first_fraction``: ``localisation["first"]`` is that of the first breaks,
    up to this fraction of the breakable bonds: the process zone as it forms,
    before the debris of a collapse (which breaks everything within a wave
    transit) hides it.
    """
    recovery_tolerance: float = 0.02
    post_peak_fraction: float = 0.8
    band_widths: tuple = (1.0, 2.0)
    first_fraction: float = 0.1


def _settings_record(o, mean_diameter, bond_baseline):
    """``failure["settings"]`` of result.json: how the measures were read."""
    return {"post_peak_fraction": float(o.post_peak_fraction),
            "recovery_tolerance": float(o.recovery_tolerance),
            "band_widths_diameters": [float(w) for w in o.band_widths],
            "mean_diameter_m": float(mean_diameter), "first_fraction": float(o.first_fraction),
            "baseline": "the breakable bonds" if bond_baseline
            else "uniform in the breaks' bounding box"}


def _final_and_first_bands(loc, pts, bands, n_first):
    """``loc["final"]`` of all breaks and ``loc["first"]`` of the first ``n_first``."""
    loc["final"] = _band_set(pts, **bands)
    if 0 < n_first < len(pts):
        loc["first"] = _band_set(pts[:n_first], **bands)


def failure_measures(history, breaks_positions, metrics, axis, mean_diameter, n_breakable,
                     kind="uniaxial_compression", break_steps=None, reference=None,
                     calm_rows=None, options=FailureOptions(), **localisation_kw):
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
        ``crack_initiation_stress_Pa`` and the other crack stresses (None
        where the run did not fail or the measure is withheld).
    axis, mean_diameter, n_breakable : int, float, int
        The loading axis; the mean particle diameter [m] (the band widths are
        multiples of it); the specimen's breakable bonds.
    kind : str
        Load case kind (its loading sign).
    break_steps : (B,) array_like, optional
        Step of each break, to take the breaks up to a row; default the first
        ``bonds broken`` of that row (breaks.csv is written in order).
    reference, calm_rows : optional
        The chance cloud (:func:`localisation`); the quasi-static rows
        (:func:`quasi_static_rows`) the arrest is read on, default all.
    options : FailureOptions
        ``localisation_kw`` go to :func:`localisation`.

    Returns
    -------
    dict
        ``crack_initiation_over_peak`` and the other ``*_over_peak`` (module
        doc), ``broken_fraction_at_peak``, ``_at_80_post_peak``
        and ``_final``, ``strain_at_80_post_peak``, ``arrest_stress_Pa``,
        ``arrest_strain``, ``stress_drop_at_arrest``, ``localisation`` (``final``,
        ``at_80_post_peak``, ``first``: each ``{"band_1d", "band_2d"}`` of
        :func:`localisation` dicts, or None) and ``settings``; None where a run
        has no such value (no failure, no breaks).
    """
    o = options
    settings = _settings_record(o, mean_diameter, reference is not None)
    if history is None or len(history) == 0:
        return _empty_measures(None, settings)
    e, s, total = _loading_curves(history, kind)
    nb = int(n_breakable)

    def fraction(row):
        return float(total[row] / nb) if nb > 0 else None

    out = _empty_measures(fraction(-1), settings)
    pts = np.asarray(breaks_positions, dtype=float).reshape(-1, 3)
    bands = dict(widths=o.band_widths, diameter=float(mean_diameter), axis=int(axis),
                 reference=reference, **localisation_kw)
    _final_and_first_bands(out["localisation"], pts, bands, int(math.ceil(o.first_fraction * nb)))
    peak, e_peak = metrics.get("peak_stress_Pa"), metrics.get("peak_strain")
    if peak is None or e_peak is None or not peak > 0:
        return out       # no failure: no peak to measure the process from
    ip = _row_of(e, s, peak, e_peak)
    out.update(_over_peak(metrics, peak))
    out["broken_fraction_at_peak"] = fraction(ip)
    k = _first_below(s, ip, o.post_peak_fraction * peak)
    if k is not None:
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
    arrest = first_arrest(e, s, ip, peak, o.recovery_tolerance, calm_rows)
    if arrest is not None:
        out.update({"arrest_stress_Pa": arrest[1], "arrest_strain": arrest[2],
                    "stress_drop_at_arrest": float(1.0 - arrest[1] / peak)})
    return out


def run_failure_measures(result, specimen, metrics):
    """:func:`failure_measures` of a parsed run directory.

    Parameters
    ----------
    result : geodem.engines.base.Result
        Its history, breaks and load case.
    specimen : geodem.specimen.Specimen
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
