"""Metrics of a stress-strain history: E, peak, crack initiation, breakage strain, breaks.

All metrics are taken in the *loading sense*: stress and strain as in
``history.csv`` (positive in compression) for compression and Brazilian
tests, both negated for direct tension, so a peak is always a maximum.

How each number is measured
---------------------------
- **Young's modulus E**: least-squares line ``s = E e + c`` through the
  pre-peak rows whose stress lies in the window
  ``s_first + [lo, hi] x (peak - s_first)`` (``modulus_window``, default
  [0.1, 0.5]; ``s_first`` is the first recorded stress, so an IL1 preload
  does not shift the window). It is a tangent modulus of the linear part, as
  read off a curve like the paper's Fig. 2a. Not reported for the Brazilian
  test (its "strain" is platen travel over D, not a material strain).
- **Initial stress** ``s0``: the stress of the first history row
  (``record_interval`` steps into the loading, strain ~ 0): the IL1 preload.
- **Peak stress** (C0 in compression, T in tension, T_B for the Brazilian
  test) and **peak strain**: the maximum of the stress after a centred
  running median over a strain window ``peak_window`` (default 5e-5, ~1 %
  of the peak strain). The brittle collapse is dynamic: for a few hundred
  steps, shorter than one elastic wave transit, particles released by the
  breaking bonds hit the rigid loading frame and the frame force spikes (by
  20-60 %, and more at higher rates). That spike is an impact, not the
  strength; the median removes it and leaves every feature that lasts
  longer than the window. The unfiltered maximum is ``peak_stress_raw_Pa``.
- **Breakage strain**: ``peak_strain + s0 / E``, the strain at peak counted
  from the unstressed state (the paper's "true breakage strain", which puts
  IL0 and IL1 on one footing); for IL0, s0 ~ 0 and it equals the peak strain.
- **Crack initiation stress**: the stress of the first row where the
  cumulative number of broken bonds reaches ``crack_initiation_fraction``
  (default 0.5 %) of the specimen's breakable bonds (at least one bond):
  the onset of sustained cracking rather than the first isolated break.
  (A fraction of the bonds broken *at the peak* was tried and rejected: the
  peak may fall just before or inside the collapse, which changes that
  count tenfold.)
- **Break counts** at the end of the run and at the peak, and the fraction
  of compressive breaks among all breaks (``compression_break_fraction``, end
  of run; ``..._at_peak`` too).
"""
import math

import numpy as np

TENSION_KINDS = ("direct_tension",)


def loading_sign(kind):
    return -1.0 if kind in TENSION_KINDS else 1.0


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


def _running_median(e, s, width):
    """Centred running median of ``s`` over a strain window ``width`` (rows evenly spaced)."""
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


def stress_strain_metrics(history, kind, modulus_window=(0.1, 0.5),
                          crack_initiation_fraction=0.005, peak_window=5e-5,
                          n_breakable=None):
    """Metrics of one test from its history (pandas DataFrame of history.csv rows).

    Parameters
    ----------
    history : DataFrame
        Columns of docs/run_directory.md.
    kind : str
        The load case kind.
    modulus_window : (lo, hi)
        See module doc.
    crack_initiation_fraction : float
        See module doc.
    peak_window : float
        Strain width of the running median the peak is taken from.
    n_breakable : int, optional
        Number of breakable bonds of the specimen (crack initiation).

    Returns
    -------
    dict
        ``youngs_modulus_Pa``, ``initial_stress_Pa``, ``peak_stress_Pa``,
        ``peak_strain``, ``breakage_strain``, ``crack_initiation_stress_Pa``,
        ``poisson_ratio``, break counts and fractions, and
        ``tensile_strength_Pa`` for tension and Brazilian tests. Values that
        cannot be measured (no breaks, too few rows) are None.
    """
    out = {}
    if history is None or len(history) == 0:
        return {"youngs_modulus_Pa": None, "peak_stress_Pa": None, "peak_strain": None,
                "crack_initiation_stress_Pa": None, "breakage_strain": None,
                "bonds_broken_tension": 0, "bonds_broken_compression": 0,
                "compression_break_fraction": None}
    sg = loading_sign(kind)
    e = sg * history["axial_strain"].to_numpy(float)
    s = sg * history["axial_stress_Pa"].to_numpy(float)
    raw_peak = float(np.max(s))
    sm = _running_median(e, s, peak_window)
    ip = int(np.argmax(sm))
    peak, e_peak = float(sm[ip]), float(e[ip])
    s_first = float(s[0])
    lo, hi = modulus_window
    pre = np.arange(ip + 1)
    span = peak - s_first
    sel = pre[(s[pre] >= s_first + lo * span) & (s[pre] <= s_first + hi * span)]
    E, _ = _fit_line(e[sel], s[sel])
    s0 = s_first
    if "lateral_strain" in history:
        lat = history["lateral_strain"].to_numpy(float)
        nu, _ = _fit_line(e[sel], lat[sel])
    else:
        nu = math.nan
    bt = history["bonds_broken_tension"].to_numpy(np.int64)
    bc = history["bonds_broken_compression"].to_numpy(np.int64)
    total = bt + bc
    # Bonds broken before the loading (IL1 settling) are no cracks of the test.
    loading = total - total[0]
    n_peak = int(total[ip])
    sci = math.nan
    if n_breakable is None:
        n_breakable = max(int(total[-1]), 1)
    need = max(1, int(math.ceil(crack_initiation_fraction * n_breakable)))
    if loading[-1] >= need:
        k = int(np.argmax(loading >= need))
        sci = float(sm[k])
    t_end, c_end = int(bt[-1]), int(bc[-1])
    brazil = kind == "brazilian"
    out.update({
        "youngs_modulus_Pa": None if brazil else _num(E),
        "initial_stress_Pa": None if brazil else _num(s0),
        "peak_stress_Pa": peak,
        "peak_stress_raw_Pa": raw_peak,
        "peak_strain": e_peak,
        "breakage_strain": None if brazil or not math.isfinite(E) or E <= 0
        else float(e_peak + s0 / E),
        "crack_initiation_stress_Pa": _num(sci),
        "poisson_ratio": None if brazil else _num(nu),
        "bonds_broken_tension": t_end,
        "bonds_broken_compression": c_end,
        "bonds_broken_cluster": int(history["bonds_broken_cluster"].iloc[-1])
        if "bonds_broken_cluster" in history else 0,
        "compression_break_fraction": (c_end / (t_end + c_end)) if t_end + c_end else None,
        "bonds_broken_at_peak": n_peak,
        "compression_break_fraction_at_peak": (int(bc[ip]) / n_peak) if n_peak else None,
        "final_strain": float(e[-1]),
        "final_stress_Pa": float(s[-1]),
        "modulus_window": [float(lo), float(hi)],
        "crack_initiation_fraction": float(crack_initiation_fraction),
        "peak_window": float(peak_window),
    })
    if kind != "uniaxial_compression":
        out["tensile_strength_Pa"] = peak
    return out


def broken_fraction(n_particles, bi, bj, intact):
    """Per particle: broken bonds over initial bonds (0 for unbonded particles)."""
    n0 = np.bincount(bi, minlength=n_particles) + np.bincount(bj, minlength=n_particles)
    br = ~intact
    nb = np.bincount(bi[br], minlength=n_particles) + np.bincount(bj[br], minlength=n_particles)
    return np.where(n0 > 0, nb / np.maximum(n0, 1), 0.0)
