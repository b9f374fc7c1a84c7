"""Engine-vs-engine comparison of two runs: metrics side by side and curve distance.

Used by ``geodem compare`` and by the agreement tests. Curves are compared in
the loading sense (see :mod:`geodem.analysis.stress_strain`): B's stress is
interpolated at A's strains, and the largest difference up to the point where
A first reaches ``up_to`` of its peak is reported as a fraction of A's peak.
"""
import math

import sys

import numpy as np

from .cracking import CRACK_STRESS_KEYS
from .stress_strain import loading_sign

#: Metrics compared by default (the rest of result.json is provenance).
METRICS = ("youngs_modulus_Pa", "peak_stress_Pa", "peak_strain", "crack_initiation_stress_Pa",
           *CRACK_STRESS_KEYS, "breakage_strain", "bonds_broken_at_peak", "bonds_broken_tension",
           "bonds_broken_compression", "compression_break_fraction_at_peak", "steps",
           "wall_time_s")


#: Strain window of the running median that the smoothed curve distance uses:
#: about 1 % of a granite peak strain, longer than the elastic transient of
#: one break, so a break one record apart in two engines is no difference.
CURVE_SMOOTHING = 5e-5


def relative_difference(a, b):
    """(b - a) / |a|, None when either is missing or a is 0."""
    if a is None or b is None:
        return None
    try:
        a, b = float(a), float(b)
    except (TypeError, ValueError):
        return None
    if not (math.isfinite(a) and math.isfinite(b)) or a == 0:
        return None
    return (b - a) / abs(a)


def peak_row(result):
    """Index of the history row of the run's peak (result.json's ``peak_strain``).

    The metrics define the peak (the largest quasi-static stress, which
    ignores the impact spike of a brittle collapse); this finds the same row.
    """
    h = result.history
    sg = loading_sign(result.loadcase.kind)
    e = sg * h["axial_strain"].to_numpy(float)
    m = result.metrics or {}
    if m.get("peak_strain") is None:
        return int(np.argmax(sg * h["axial_stress_Pa"].to_numpy(float)))
    return int(np.argmin(np.abs(e - float(m["peak_strain"]))))


def curve_difference(a, b, up_to=0.8, window=None):
    """Max |s_b(e) - s_a(e)| / peak_a over A's rows before it first exceeds ``up_to`` x peak_a.

    Where A has no peak (it did not fail), over all of A's rows, divided by
    A's largest quasi-static stress (``max_stress_Pa``).

    ``a`` and ``b`` are Results; B is interpolated at A's strains on its own
    branch up to its peak, so that B's post-peak rows never pair with A's.
    ``window`` (strain) smooths both curves with a running median: a break
    sets off an elastic transient of a few records, and a break one record
    earlier in one engine would
    otherwise count as a difference of the curves. ``None`` compares raw rows.
    """
    sg = loading_sign(a.loadcase.kind)
    ha, hb = a.history, b.history
    ea = sg * ha["axial_strain"].to_numpy(float)
    sa = sg * ha["axial_stress_Pa"].to_numpy(float)
    eb = sg * hb["axial_strain"].to_numpy(float)
    sb = sg * hb["axial_stress_Pa"].to_numpy(float)
    if window:
        from .stress_strain import running_median
        sa = running_median(ea, sa, window)
        sb = running_median(eb, sb, window)
    ma = a.metrics or {}
    if ma.get("peak_strain") is None:
        # No peak in A (it did not fail): the whole curves, over A's largest
        # quasi-static stress (its first rows' jolt may be the raw maximum).
        ref = float(ma.get("max_stress_Pa") or np.max(sa))
        if ref <= 0:
            return math.nan
        return float(np.abs(np.interp(ea, eb, sb) - sa).max() / ref)
    ipa, ipb = peak_row(a), peak_row(b)
    peak = float(ma.get("peak_stress_Pa") or sa[ipa])
    over = np.nonzero(sa[: ipa + 1] > up_to * peak)[0]
    end = int(over[0]) if len(over) else ipa + 1
    if end == 0 or peak <= 0:
        return math.nan
    sbi = np.interp(ea[:end], eb[: ipb + 1], sb[: ipb + 1])
    return float(np.abs(sbi - sa[:end]).max() / peak)


def breaks_at_peak_by_mode(result):
    """{tension, compression}: bonds broken up to the peak row of a Result."""
    h = result.history
    ip = peak_row(result)
    return {"tension": int(h["bonds_broken_tension"].iloc[ip]),
            "compression": int(h["bonds_broken_compression"].iloc[ip])}


def breaks_at_strain(result, strain):
    """{tension, compression}: bonds broken by the row nearest ``strain`` (loading sense)."""
    h = result.history
    sg = loading_sign(result.loadcase.kind)
    k = int(np.argmin(np.abs(sg * h["axial_strain"].to_numpy(float) - strain)))
    return {"tension": int(h["bonds_broken_tension"].iloc[k]),
            "compression": int(h["bonds_broken_compression"].iloc[k])}


#: How it failed (result.json's ``failure``), compared too: name -> path in it.
FAILURE_METRICS = {"crack_initiation_over_peak": ("crack_initiation_over_peak",),
                   "broken_fraction_final": ("broken_fraction_final",),
                   "band_excess_2d": ("localisation", "final", "band_2d", "excess")}


def failure_value(metrics, path):
    """The value at ``path`` in ``metrics["failure"]``, None where any level is missing."""
    v = (metrics or {}).get("failure")
    for key in path:
        if not isinstance(v, dict):
            return None
        v = v.get(key)
    return v


def compare_results(a, b, up_to=0.8, metrics=METRICS):
    """Dict: per metric (a, b, relative difference), curve distance, breaks by mode at peak."""
    ma, mb = a.metrics or {}, b.metrics or {}
    rows = {k: {"a": ma.get(k), "b": mb.get(k), "rel_diff": relative_difference(ma.get(k),
                                                                                mb.get(k))}
            for k in metrics}
    for name, path in FAILURE_METRICS.items():
        va, vb = failure_value(ma, path), failure_value(mb, path)
        rows[f"failure.{name}"] = {"a": va, "b": vb, "rel_diff": relative_difference(va, vb)}
    pa, pb = breaks_at_peak_by_mode(a), breaks_at_peak_by_mode(b)
    # Also at A's peak strain: a peak on a plateau, where breaks pile up
    # fast, can sit some records apart in two runs that agree.
    e_peak = (a.metrics or {}).get("peak_strain")
    if e_peak is not None:
        pbs = breaks_at_strain(b, float(e_peak))
        for mode in ("tension", "compression"):
            rows[f"bonds_broken_{mode}_at_peak_strain_of_a"] = {
                "a": pa[mode], "b": pbs[mode], "rel_diff": relative_difference(pa[mode],
                                                                               pbs[mode])}
    for mode in ("tension", "compression"):
        rows[f"bonds_broken_{mode}_at_peak"] = {"a": pa[mode], "b": pb[mode],
                                                "rel_diff": relative_difference(pa[mode],
                                                                                pb[mode])}
    return {"run_a": str(a.run_dir), "run_b": str(b.run_dir),
            "engine_a": ma.get("engine"), "engine_b": mb.get("engine"),
            "metrics": rows,
            "curve_max_diff_over_peak": curve_difference(a, b, up_to),
            "curve_max_diff_over_peak_smoothed": curve_difference(
                a, b, up_to, CURVE_SMOOTHING),
            "curve_up_to_fraction_of_peak": up_to}


def plot_overlay(path, a, b, label_a="A", label_b="B"):
    """PNG of both stress-strain curves (loading sense, MPa vs %)."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6, 4))
    for res, lab, style in ((a, label_a, "-"), (b, label_b, "--")):
        sg = loading_sign(res.loadcase.kind)
        h = res.history
        ax.plot(100 * sg * h["axial_strain"], sg * h["axial_stress_Pa"] / 1e6, style, label=lab)
    ax.set_xlabel("axial strain [%]")
    ax.set_ylabel("stress [MPa]")
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def comparison_warnings(a, b):
    """What makes two runs' numbers not comparable: other specimens, a run without a peak."""
    out = []
    ma, mb = a.metrics, b.metrics
    # The content decides (the same specimen read through specimen.source
    # has another build key); results written before fingerprints fall back
    # to the build keys.
    sa, sb = ma["specimen"], mb["specimen"]
    if "fingerprint" in sa and "fingerprint" in sb:
        what, ka, kb = "fingerprints", sa["fingerprint"][:12], sb["fingerprint"][:12]
    else:
        what, ka, kb = "build keys", sa.get("build_key"), sb.get("build_key")
    if ma["n_particles"] != mb["n_particles"] or (ka and kb and ka != kb):
        out.append(f"A and B are different specimens ({ma['n_particles']} and "
                   f"{mb['n_particles']} particles, {what} {ka} and {kb}): differences "
                   "are not the engines' or the settings' alone")
    for name, m in (("A", ma), ("B", mb)):
        if m["status"] != "ok":
            out.append(f"{name} has no result ({m['status']}): its peak and at-peak figures "
                       "are missing or bounds")
    from ..loadcases.common import loading_frame
    differ = model_differences(getattr(a, "params", None), getattr(b, "params", None))
    fa, fb = (loading_frame(getattr(r, "loadcase", None)) for r in (a, b))
    if fa and fb and fa != fb:
        differ.append(f"loading frame: {fa} vs {fb}")
    if differ:
        out.append("A and B are different models: " + "; ".join(differ))
    return out


def model_differences(pa, pb):
    """The failure-model readings in which two runs' Params differ ("name: a vs b")."""
    if pa is None or pb is None:
        return []
    pairs = {"broken_contact": (pa.broken_contact, pb.broken_contact),
             "break_check.resolution": (pa.break_check.resolution, pb.break_check.resolution),
             "progressive.count": (pa.progressive.count, pb.progressive.count),
             "progressive.variant": (pa.progressive.variant, pb.progressive.variant),
             "progressive.alpha": (pa.progressive.alpha, pb.progressive.alpha),
             "progressive.b": (pa.progressive.b, pb.progressive.b)}
    return [f"{k}: {x} vs {y}" for k, (x, y) in pairs.items() if x != y]


