"""Metrics of a stress-strain history: E, peak, crack initiation, breakage strain, breaks.

All metrics are taken in the *loading sense*: stress and strain as in
``history.csv`` (positive in compression) for compression and Brazilian
tests, both negated for direct tension, so a peak is always a maximum.

How each number is measured
---------------------------
- **Dynamic ratio** of a row: the kinetic energy of the free particles
  relative to the frame-following motion (``kinetic_energy_nonaffine_J``:
  velocities minus the field interpolated linearly between the two loading
  boundaries, :class:`geodem.runtime.signals.FrameMotion`) over the work the
  loading frame has done on the specimen so far, ``W = V * integral(s de)``
  (``V = area_m2 * length_m``), less the kinetic energy of the settled
  first row (particles freed while settling fly undamped through the whole
  test: no inertia of the loading; :func:`geodem.runtime.stop.settled_kinetic`).
  While the specimen is loaded
  quasi-statically it is 1e-5-1e-3; when a brittle specimen collapses, the
  energy released by the breaking bonds turns into motion and the ratio
  jumps to 0.1-1 within a record or two. (The total kinetic energy would
  count the harmless motion with the frame, which grows with the rate
  squared.)
- **Peak stress** (C0 in compression, T in tension, T_B for the Brazilian
  test) and **peak strain**: the largest stress among the rows whose dynamic
  ratio is at most ``dynamic_ratio`` (default 1e-2), i.e. the largest
  stress the specimen carried in (near) equilibrium. During the collapse the
  frame force is an impact of released particles on the rigid frame (up to
  three times the strength, growing with the loading rate and the time
  step), not a stress the specimen sustains; those rows are left out. The
  unfiltered maximum is ``peak_stress_raw_Pa``. (A running median over the
  strain, used before, only hid the spike where it was shorter than the
  window: at twice the default rate it reported 226 MPa for a 185 MPa
  specimen.)
- **Quasi-static check** (``quasi_static``): the median dynamic ratio of the
  pre-peak rows above half the peak and before the first break of the
  loading (or, where cracking starts earlier, of the rows E is fitted on),
  against ``quasi_static_limit`` (default 5e-4). Above it, inertia carries
  part of the load and the peak depends on the loading rate:
  ``quasi_static.ok`` is false, the figure says by how much, and a warning
  says so. (Rows after breaks are not used: a particle freed by its broken
  bonds flies undamped -- local damping acts on forces -- and holds the
  ratio at ~3e-3 for thousands of steps whatever the loading rate; the rows
  of the frame's start carry its jolt.)
- **Failure**: the specimen failed when, after the peak, the stress falls
  below ``drop_fraction`` (the stop rule's) times the peak, and at least the
  crack-initiation number of bonds broke during the loading (a drop with
  fewer is a seating transient or one weak link). A run that never does
  (it reached ``max_strain`` still carrying its load) has no peak:
  ``status = "no_failure"``, the peak, breakage strain and crack initiation
  are None and ``max_stress_Pa`` is a lower bound of the strength. A
  specimen that lost more than ``SETTLE_FAILURE_FRACTION`` (5 %) of its
  breakable bonds while it settled (an IL1 specimen whose bonds start
  beyond their strength) stops there, with ``status =
  "failed_before_loading"`` and no figures at all.
- **Young's modulus E**: least-squares line ``s = E e + c`` through the
  pre-peak quasi-static rows whose stress lies in the window
  ``s_base + [lo, hi] x (peak - s_base)`` (``modulus_window``, default
  [0.1, 0.5]; ``s_base`` is the stress of the first quasi-static row: the
  first rows carry the jolt of the frame's start, which grows with the
  rate, and an IL1 preload must not shift the window). It is a tangent
  modulus of the linear part, as read off a curve like the paper's Fig. 2a.
  Not reported for the Brazilian test (its "strain" is platen travel over
  D, not a material strain). In a run without failure the window is taken
  below the largest stress reached.
- **Poisson's ratio**: ``-d(lateral strain) / d(axial strain)`` with both
  strains in the loading sense (extension positive), fitted over the same
  window as E, with the lateral strain of the middle third of the specimen
  (see the engines) against the axial strain of the same particles
  (``axial_strain_mid``), so that the glued end layers, which hold the ends
  of the specimen laterally, bias neither. None for the Brazilian test.
- **E of the middle third** (``youngs_modulus_mid_Pa``): the stress
  against ``axial_strain_mid`` over the same window, as strain gauges on
  the specimen read it: without the compliance of the loading frame's
  contacts and of the ends (seated platens, ``test.frame = "platens"``).
- **Initial stress** ``c``: the elastic line at zero strain, i.e. the
  stress the specimen carried before the loading: the IL1 preload, ~0 for
  IL0 (the first history row would read the frame's start-up jolt).
- **Breakage strain**: ``peak_strain + c / E``, the strain at peak counted
  from the line's zero-stress intercept (the paper's "true breakage strain",
  which puts IL0 and IL1 on one footing).
- **Poisson's ratio** outside [-1, 0.5] is not reported (None, with a
  warning): a stable isotropic solid has none, and a middle third that does
  not deform as one body (a sub-isostatic or damaged network) gives any.
- **Crack initiation** (``crack_initiation_stress_Pa``: ``crack_initiation_fraction``
  of the breakable bonds broken), the **first break**, and Martin's crack
  initiation and crack damage read off the middle third's volumetric strain:
  :mod:`geodem.analysis.cracking`.
- **Break counts** at the end of the run and at the peak (bonds broken
  while settling, ``bonds_broken_before_loading``, included), and the
  fraction of compressive breaks among all breaks (``compression_break_fraction``, end
  of run; ``..._at_peak`` too).
"""
import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..scene.kinds import get_kind
from ..runtime.stop import (SETTLE_FAILURE_FRACTION, breaks_needed, settle_failed, settled_kinetic)
from .cracking import (CRACK_STRESS_KEYS, Loading, breaks_reached, compaction_warning,
                       crack_measures)
from .kind_metrics import EXTRA_METRICS, peak_row


@dataclass(frozen=True)
class Analysis:
    """How the metrics are read: ``loadcase.json``'s ``analysis`` plus the stop rule's drop.

    The defaults live in the scene (``[test]``); here every key is required.
    """
    modulus_window: tuple
    crack_initiation_fraction: float
    dynamic_ratio: float
    quasi_static_limit: float
    vtk_strains: tuple
    drop_fraction: float
    #: sigma_3 of a confined test: the failure criterion, the peak, the E fit
    #: and the quasi-static check read the deviator sigma_1 - sigma_3; the
    #: stresses reported are sigma_1 (0 for every unconfined test).
    confinement_Pa: float = 0.0

    @classmethod
    def from_loadcase(cls, loadcase):
        """From a :class:`~geodem.runtime.contract.LoadCase` (already checked on read)."""
        an = loadcase.analysis
        return cls(modulus_window=tuple(an.modulus_window),
                   crack_initiation_fraction=an.crack_initiation_fraction,
                   dynamic_ratio=an.dynamic_ratio, quasi_static_limit=an.quasi_static_limit,
                   vtk_strains=tuple(an.vtk_strains), drop_fraction=loadcase.stop.drop_fraction,
                   confinement_Pa=loadcase.confinement.pressure_Pa)


def loading_sign(kind):
    """+1 or -1: the sign that turns ``kind``'s history into the loading sense (geodem.scene.kinds)."""
    return get_kind(kind).loading_sign


def _fit_line(x, y):
    if len(x) < 2 or np.ptp(x) == 0:
        return math.nan, math.nan
    a, b = np.polyfit(x, y, 1)
    return float(a), float(b)


def _num(x):
    """JSON-safe float (None for nan)."""
    if x is None:
        return None
    x = float(x)
    return x if math.isfinite(x) else None


def running_median(e, s, width):
    """Centred running median of ``s`` over a strain window ``width`` (rows evenly spaced).

    Used to compare curves of two engines, whose elastic transients after a
    break may sit a record apart; not for the peak (see the module doc).
    """
    if width <= 0 or len(s) < 3:
        return s
    de = np.median(np.abs(np.diff(e))) if len(e) > 1 else 0.0
    if de <= 0:
        return s
    n = int(round(width / de)) | 1
    if n < 3:
        return s
    import pandas as pd
    return pd.Series(s).rolling(n, center=True, min_periods=1).median().to_numpy()



#: Status values of result.json.
STATUS_OK = "ok"
STATUS_NO_FAILURE = "no_failure"
STATUS_FAILED_BEFORE_LOADING = "failed_before_loading"
STATUS_NO_DATA = "no_data"
STATUS_CONFINEMENT_NOT_REACHED = "confinement_not_reached"
#: The peak came within the first rows of the loading: the bonds gave way at once
#: (a strength without its unit, 845 Pa, broke 81 % of them at 2e-5 strain).
STATUS_FAILED_AT_ONSET = "failed_at_onset"
#: A modulus above the affine bound of the bond network (geodem.analysis.bounds).
STATUS_IMPOSSIBLE_MODULUS = "impossible_modulus"
#: Rows before the peak that the loading needs for the peak to be a strength; and
#: the fraction of the breakable bonds that, broken within as many rows of the
#: loading, is a failure at its onset (the 845 Pa run broke 81 % at 2e-5 strain;
#: a rock's first bonds break near 0.7 of its peak, hundreds of rows in).
MIN_ROWS_BEFORE_PEAK = 3
ONSET_BREAK_FRACTION = 0.5


def dynamic_ratio(e, s, kinetic, volume):
    """Kinetic energy over the work the frame has done, per row (inf where no work yet)."""
    w = np.zeros(len(s))
    if len(s) > 1:
        w[1:] = volume * np.cumsum(0.5 * (s[1:] + s[:-1]) * np.diff(e))
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(w > 0, kinetic / np.where(w > 0, w, 1.0), np.inf)


def empty_metrics(status, counts=(0, 0, 0, 0)):
    """The metrics of a run without a result: every value None, ``status`` saying why."""
    keys = ("youngs_modulus_Pa", "youngs_modulus_mid_Pa", "initial_stress_Pa", "peak_stress_Pa",
            "peak_stress_raw_Pa", "peak_strain", "load_onset_strain", "breakage_strain", "crack_initiation_stress_Pa", "poisson_ratio",
            "max_stress_Pa", "compression_break_fraction", "compression_break_fraction_at_peak",
            "quasi_static", "final_strain", "final_stress_Pa", "residual_stress_Pa",
            "confinement_Pa", "deviator_peak_Pa", "crack_volumetric_strain_at_peak"
            ) + CRACK_STRESS_KEYS
    out = {k: None for k in keys}
    out["crack_measure_reasons"] = dict.fromkeys(CRACK_STRESS_KEYS, f"no result ({status})")
    before, tension, compression, cluster = (int(c) for c in counts)
    out.update({"status": status, "bonds_broken_before_loading": before,
                "bonds_broken_tension": tension, "bonds_broken_compression": compression,
                "bonds_broken_cluster": cluster, "bonds_broken_at_peak": 0, "warnings": []})
    return out


def _slope(x, y, sel):
    return _fit_line(x[sel], y[sel]) if len(sel) else (math.nan, math.nan)


def _modulus_rows(s, calm, ip, window):
    """Rows of the E window, the stress it starts from and the span it is a fraction of.

    The frame's start jolts the first rows (a stress that grows with the
    rate): the window counts from the first quasi-static row's stress.
    """
    s_base = float(s[calm[0]])
    lo, hi = window
    span = float(s[ip]) - s_base
    pre = calm[calm <= ip]
    return pre[(s[pre] >= s_base + lo * span) & (s[pre] <= s_base + hi * span)], s_base, span


def _middle_third_fits(history, spec, s, sel):
    """Poisson's ratio and the middle third's own modulus over the rows ``sel`` (nan
    where the kind's strain is no material strain or the history lacks the columns)."""
    if not (spec.strain_is_material and "axial_strain_mid" in history):
        return math.nan, math.nan
    # Loading sense for both strains: lateral expansion is positive in
    # compression, contraction in tension reads negative after the sign.
    sg = spec.loading_sign
    mid = sg * history["axial_strain_mid"].to_numpy(float)
    nu = _slope(mid, sg * history["lateral_strain"].to_numpy(float), sel)[0]
    # The middle third's own modulus, as strain gauges on the specimen
    # read it: free of the frame's and the ends' compliance.
    return nu, _slope(mid, s, sel)[0]


def _quasi_static(ratio, s, sel, ip, s_base, span, loading, limit):
    """The quasi-static check (see the module doc) and the rows it read."""
    pre = np.arange(ip + 1)
    rows = pre[(s[pre] >= s_base + 0.5 * span) & (loading[pre] == 0) & np.isfinite(ratio[pre])]
    if len(rows) < 3:      # cracking from early on: the elastic window instead
        rows = sel[np.isfinite(ratio[sel])]
    q = float(np.median(ratio[rows])) if len(rows) else math.nan
    return {"kinetic_over_work_before_peak": _num(q), "limit": float(limit),
            "ok": bool(math.isfinite(q) and q <= limit)}


#: The load onset: the last row before the peak below this fraction of it.
LOAD_ONSET_FRACTION = 0.02


def _load_onset(e, s, ip):
    """Strain of the last row before the peak ``ip`` whose stress is below
    :data:`LOAD_ONSET_FRACTION` of the peak (the first row where there is none)."""
    below = np.nonzero(s[:ip + 1] < LOAD_ONSET_FRACTION * s[ip])[0]
    return float(e[below[-1]]) if len(below) else float(e[0])


def _break_counts(bt, bc, bcl, ip):
    """Bonds broken by mode (settling included), at the end and at the peak row ``ip``."""
    total = bt + bc
    return {
        "bonds_broken_before_loading": int(total[0]),
        "bonds_broken_tension": int(bt[-1]),
        "bonds_broken_compression": int(bc[-1]),
        "bonds_broken_cluster": int(bcl[-1]),
        "compression_break_fraction": float(bc[-1] / total[-1]) if total[-1] else None,
        "bonds_broken_at_peak": int(total[ip]),
        "compression_break_fraction_at_peak": float(bc[ip] / total[ip]) if total[ip] else None,
    }


def _modulus_warning(E, sel):
    """Why E and the breakage strain are not reported (``E`` not a positive number)."""
    if len(sel) < 2:
        return (f"E and the breakage strain are not reported: {len(sel)} quasi-static "
                "row(s) in the modulus window (a row is quasi-static while its kinetic "
                "energy is below analysis.dynamic_ratio of the frame's work); the loading "
                "is too fast for this specimen: lower test.strain_rate")
    return (f"the elastic line's slope {E:.3g} Pa is not a positive modulus: E and the "
            "breakage strain are not reported")


def _cracking(history, spec, rows, need, elastic, failed, quasi_ok, warnings):
    """``crack_initiation_stress_Pa`` (``need`` bonds broken) and the other crack measures
    of :mod:`geodem.analysis.cracking`, as deviators; their warnings into ``warnings``."""
    ci = _num(breaks_reached(rows, need)) if failed else None
    if failed and ci is None:
        warnings.append("crack initiation is not reported: no quasi-static row before the "
                        "bonds reached analysis.crack_initiation_fraction of breaks; lower "
                        "test.strain_rate")
    out = {"crack_initiation_stress_Pa": ci,
           **crack_measures(history, spec, rows, elastic, failed, quasi_ok)}
    compaction = compaction_warning(out)
    if compaction:
        warnings.append(compaction)
    return out


def _warnings(nu, quasi):
    out = []
    if nu is not None and not -1.0 <= nu <= 0.5:
        out.append(f"Poisson's ratio {nu:.3g} is outside [-1, 0.5], the bounds of a stable "
                   "isotropic solid: the middle third does not deform as one (a "
                   "sub-isostatic or damaged network?); not reported")
    if not quasi["ok"]:
        q = quasi["kinetic_over_work_before_peak"]
        out.append(f"not quasi-static: kinetic energy {'unknown' if q is None else f'{q:.3g}'} "
                   f"of the frame's work before the peak (limit {quasi['limit']:g}); the "
                   "peak depends on the loading rate: lower test.strain_rate")
    return out


def stress_strain_metrics(history, kind, settings, n_breakable, volume):
    """Metrics of one test from its history (pandas DataFrame of history.csv rows).

    Parameters
    ----------
    history : DataFrame
        Columns of docs/run_directory.md.
    kind : str
        The load case kind.
    settings : Analysis
        ``modulus_window``, ``crack_initiation_fraction``, ``dynamic_ratio``,
        ``quasi_static_limit`` and ``drop_fraction`` (see the module doc).
    n_breakable : int
        Number of breakable bonds of the specimen.
    volume : float
        ``area_m2 * length_m`` of the load case: the frame's work is
        ``volume * integral(s de)``.

    Returns
    -------
    dict
        ``status``, ``youngs_modulus_Pa``, ``initial_stress_Pa``,
        ``peak_stress_Pa``, ``peak_strain``, ``breakage_strain``,
        ``crack_initiation_stress_Pa``, ``poisson_ratio``, ``quasi_static``,
        break counts and fractions, ``warnings``, and ``specimen_tensile_strength_Pa``
        for tension and Brazilian tests. Values that do not exist for this run
        are None.
    """
    if history is None or len(history) == 0:
        return empty_metrics(STATUS_NO_DATA)
    spec = get_kind(kind)
    c = _curves(history, spec.loading_sign, float(settings.confinement_Pa))
    counts = (c.total[0], c.bt[-1], c.bc[-1], c.bcl[-1])
    if settle_failed(int(c.total[0]), n_breakable):
        return empty_metrics(STATUS_FAILED_BEFORE_LOADING, counts)
    if len(history) < 2:
        return dict(empty_metrics(STATUS_NO_DATA, counts),
                    no_data_reason=f"{len(history)} history row(s): the run stopped at once")
    early = c.total[min(MIN_ROWS_BEFORE_PEAK, len(c.total) - 1)] - c.total[0]
    if early > ONSET_BREAK_FRACTION * n_breakable:
        return _failed_at_onset(c, None)
    ke = history["kinetic_energy_nonaffine_J"].to_numpy(float)
    ke = np.maximum(ke - settled_kinetic(c.e[0], ke[0]), 0.0)
    ratio = dynamic_ratio(c.e, c.s, ke, volume)
    calm = np.nonzero(ratio <= settings.dynamic_ratio)[0]
    if len(calm) == 0:
        return dict(empty_metrics(STATUS_NO_DATA, counts), no_data_reason=(
            f"every one of the {len(history)} rows is dynamic: the specimen's kinetic energy "
            "never fell below analysis.dynamic_ratio of the frame's work "
            f"(largest stress {float(np.max(c.s)) / 1e6:.3g} MPa), so the specimen carries "
            "no load the frame can measure: is its bond network connected from end to end "
            "(a few tens of particles rarely are), or is the loading far too fast?"))
    return _metrics(history, spec, settings, c, ratio, calm, n_breakable)


class _Curves(NamedTuple):
    """A history's columns in the loading sense: strain, deviator, break counts."""
    e: np.ndarray
    s: np.ndarray
    bt: np.ndarray
    bc: np.ndarray
    bcl: np.ndarray
    total: np.ndarray
    offset: float


def _curves(history, sign, offset):
    bt = history["bonds_broken_tension"].to_numpy(np.int64)
    bc = history["bonds_broken_compression"].to_numpy(np.int64)
    return _Curves(sign * history["axial_strain"].to_numpy(float),
                   sign * history["axial_stress_Pa"].to_numpy(float) - offset,
                   bt, bc, history["bonds_broken_cluster"].to_numpy(np.int64), bt + bc, offset)


def _failed_at_onset(c, max_stress):
    """The metrics of a specimen whose bonds gave way as the loading began."""
    out = empty_metrics(STATUS_FAILED_AT_ONSET, (c.total[0], c.bt[-1], c.bc[-1], c.bcl[-1]))
    out.update(max_stress_Pa=max_stress, final_strain=float(c.e[-1]))
    return out


def _metrics(history, spec, settings, c, ratio, calm, n_breakable):
    """:func:`stress_strain_metrics` of a history with calm rows ``calm``."""
    e, s, offset = c.e, c.s, c.offset
    ip = int(calm[np.argmax(s[calm])])
    peak, e_peak = float(s[ip]), float(e[ip])
    loading = c.total - c.total[0]
    need = breaks_needed(settings.crack_initiation_fraction, n_breakable)
    # A drop with fewer breaks than crack initiation needs is a seating or
    # settling transient (or one weak link), not the failure of the specimen.
    failed = bool(np.any(s[ip + 1:] < settings.drop_fraction * peak)) and loading[-1] >= need
    if failed and ip <= MIN_ROWS_BEFORE_PEAK:        # the peak among the first rows
        return _failed_at_onset(c, peak + offset)
    sel, s_base, span = _modulus_rows(s, calm, ip, settings.modulus_window)
    lo, hi = settings.modulus_window
    E, c0 = _slope(e, s, sel)
    nu, e_mid = _middle_third_fits(history, spec, s, sel)
    quasi = _quasi_static(ratio, s, sel, ip, s_base, span, loading, settings.quasi_static_limit)
    nu = _num(nu)
    warnings = _warnings(nu, quasi)
    nu = nu if nu is not None and -1.0 <= nu <= 0.5 else None
    travel = not spec.strain_is_material   # platen travel (Brazilian): no material strain
    ok = math.isfinite(E) and E > 0
    if not ok and not travel:
        warnings.append(_modulus_warning(E, sel))
    cracks = _cracking(history, spec, Loading(s, loading, calm, ip, sel), need,
                       (None if travel else _num(e_mid), nu), failed, quasi["ok"], warnings)
    # the strain from the unloaded state: with an IL1 preload it begins before the run
    e_break = float(e_peak + c0 / E) if failed and ok and not travel else None
    out = {
        "status": STATUS_OK if failed else STATUS_NO_FAILURE,
        "youngs_modulus_Pa": None if travel or not ok else _num(E),
        "youngs_modulus_mid_Pa": None if travel else _num(e_mid),
        # The elastic line at zero strain: the IL1 preload, ~0 for IL0.
        "initial_stress_Pa": None if travel or not ok else _num(c0),
        "peak_stress_Pa": peak if failed else None,
        "peak_stress_raw_Pa": float(np.max(s)) if failed else None,
        "max_stress_Pa": peak,
        "peak_strain": e_peak if failed else None,
        # where the frame starts to carry load (a stone's platens: bouncing
        # before it); a property of how the test starts, not of the material
        "load_onset_strain": _load_onset(e, s, ip) if failed else None,
        "breakage_strain": e_break,
        **cracks,
        "poisson_ratio": None if travel else nu,
        "quasi_static": quasi,
        "warnings": warnings,
        "final_strain": float(e[-1]),
        "final_stress_Pa": float(s[-1]),
        **_break_counts(c.bt, c.bc, c.bcl, ip),
        "modulus_window": [float(lo), float(hi)],
        "crack_initiation_fraction": float(settings.crack_initiation_fraction),
        "dynamic_ratio": float(settings.dynamic_ratio),
    }
    out.update(_residual_metrics(e, s, ip, peak, offset, warnings) if failed
               else {"residual_stress_Pa": None})
    for k in STRESS_KEYS:                 # the deviator back to sigma_1
        if out[k] is not None:
            out[k] += offset
    out["confinement_Pa"] = offset
    out["deviator_peak_Pa"] = peak if failed else None
    row = peak_row(history, ip) if failed else None
    for name in spec.metrics:
        out[name] = EXTRA_METRICS[name](out, row)
    return out


#: The stress metrics reported as sigma_1 (the analysis works on the deviator).
STRESS_KEYS = ("initial_stress_Pa", "peak_stress_Pa", "peak_stress_raw_Pa", "max_stress_Pa",
               "crack_initiation_stress_Pa", "final_stress_Pa", "residual_stress_Pa"
               ) + CRACK_STRESS_KEYS
#: The residual strength is the mean stress over this last fraction of the
#: strain after the peak (a run loaded on to its max_strain); it is warned
#: about where the mean over twice that fraction differs by more than
#: RESIDUAL_LEVEL of the peak (the curve still falls or rises).
RESIDUAL_FRACTION = 0.1
RESIDUAL_LEVEL = 0.05


def _residual_metrics(e, s, ip, peak, offset, warnings):
    """``residual_stress_Pa`` (still of the deviator) after the peak ``ip``; a warning
    into ``warnings`` where the curve has not levelled off."""
    res = _residual(e, s, ip)
    if res is not None:
        level = _residual(e, s, ip, 2 * RESIDUAL_FRACTION)
        if abs(level - res) > RESIDUAL_LEVEL * max(peak, 1.0):
            warnings.append(
                f"residual strength {(res + offset) / 1e6:.4g} MPa: the curve has not "
                "levelled off at the end of the run (the mean of the last "
                f"{100 * RESIDUAL_FRACTION:g} % of the strain after the peak differs from "
                f"that of the last {200 * RESIDUAL_FRACTION:g} % by more than "
                f"{100 * RESIDUAL_LEVEL:g} % of the peak): load further (test.max_strain)")
    return {"residual_stress_Pa": res}


def _residual(e, s, ip, fraction=RESIDUAL_FRACTION):
    """Mean stress over the last ``fraction`` of the strain after the peak."""
    tail = e >= e[ip] + (1.0 - fraction) * (e[-1] - e[ip])
    tail[:ip + 1] = False
    return float(s[tail].mean()) if tail.any() else None


def broken_fraction(n_particles, bi, bj, intact):
    """Per particle: broken bonds over initial bonds (0 for unbonded particles)."""
    n0 = np.bincount(bi, minlength=n_particles) + np.bincount(bj, minlength=n_particles)
    br = ~intact
    nb = np.bincount(bi[br], minlength=n_particles) + np.bincount(bj[br], minlength=n_particles)
    return np.where(n0 > 0, nb / np.maximum(n0, 1), 0.0)
