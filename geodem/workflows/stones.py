"""``geodem series SCENE --stones M --particles 300,500,700,1000``: the paper's Table 2.

A crushing scene (``specimen.shape = "stone"``, ``test.kind = "crushing"``)
is run for ``M`` stones at each particle count: stone ``k`` has ``run.seed =
k`` (its packing, shape and clusters). The packing of seed ``k`` is made
once, large enough for the largest stone (the scene's ratio of
``packing.n_particles`` to ``stone.particles``, at the scene's particle
size), and every particle count of that seed cuts its stone out of it
(``specimen.source``): a stone of fewer particles is the same shape around
the same centre, scaled down, then to ``stone.size``. So the rows of one
count are independent stones and the counts are paired by seed, which
makes the trend with N less noisy than independent packings would.

Packings (``packings/seed_K/packing.npz``) and runs (``N{N}_seed{K}/``) are
resumable; the runs go through the batch machinery (:mod:`geodem.workflows.batch`).
Written: ``stones_table.csv`` (the batch table), ``summary.csv`` (every
run), ``table2.csv`` and ``table2.md`` (per count: Weibull ``sigma_0``,
``m``, ``R^2`` of ``sigma_char``, ``p_min`` and ``p_avg`` by least squares,
Eq. 11, with the mean contact area, breakage strain and compression-break
share; the paper's row beside ours in the Markdown) and
``weibull_N{N}.png`` (Fig. 8b).
"""
import math
import time
from pathlib import Path

from ..errors import GeodemError, SceneError
from .tables import write_csv, write_job_table
from .packings import make_seed_packings, without_packing

STONES_TABLE = "stones_table.csv"
TABLE2_CSV = "table2.csv"
TABLE2_MD = "table2.md"
#: Packing particles per stone particle below which a series is refused: at
#: 3.5, 2 of 20 shapes of 1000 particles did not fit their packing.
MIN_PACKING_RATIO = 3.0
#: (result.json metric, Table 2 prefix, plot label) of the three strength measures.
MEASURES = (("sigma_char_Pa", "sigma", "sigma_char"), ("p_min_Pa", "p_min", "p_min"),
            ("p_avg_Pa", "p_avg", "p_avg"))
#: The measures also fitted by maximum likelihood, with intervals.
MEANS_ML = MEASURES
#: Means per count beside the Weibull fits: (metric, column, scale).
MEANS = (("contact_area_mean_m2", "contact_area_mean_mm2", 1e6),
         ("breakage_strain", "breakage_strain_pct", 100.0),
         ("compression_break_fraction", "compression_breaks_pct", 100.0),
         ("wall_time_s", "wall_time_s", 1.0))


def parse_counts(text, default):
    """``--particles 300,500`` as sorted distinct ints (``default`` without the option)."""
    if text is None:
        return [int(default)]
    try:
        counts = sorted({int(x) for x in str(text).split(",") if x.strip()})
    except ValueError:
        raise SceneError("--particles", f"{text!r} is not a comma-separated list of whole "
                         "numbers") from None
    if not counts or counts[0] < 4:
        raise SceneError("--particles", f"particle counts must be at least 4 (got {text!r})")
    return counts


def _packing_overrides(scene, overrides, seed, n_max):
    """Overrides of the packing of ``seed`` that holds a stone of ``n_max`` particles."""
    ratio = scene.packing.n_particles / scene.stone.particles
    n = int(math.ceil(ratio * n_max))
    f = (n / scene.packing.n_particles) ** (1.0 / 3.0)
    size = "[" + ",".join(f"{f * x:.9g}" for x in scene.packing.size) + "]"
    return {**overrides, "run.seed": str(seed), "packing.n_particles": str(n),
            "packing.size": size}


def make_packings(scene_path, scene, overrides, seeds, n_max, out, executor, quiet):
    """The packing of every seed that has none yet, made on ``executor``; {seed: path}. A
    failed one is an error."""
    asked = {k: _packing_overrides(scene, overrides, k, n_max) for k in seeds}
    ratio = scene.packing.n_particles / scene.stone.particles
    return make_seed_packings(
        scene_path, asked, out, executor, quiet,
        f"stones: packings of {asked[seeds[0]]['packing.n_particles']} particles, one per "
        f"seed (packing.n_particles / stone.particles = {ratio:.3g} of the scene, times the "
        f"largest count {n_max})")


def write_stones_table(out, seeds, counts, overrides, packings):
    """The batch table: one row per (count, seed)."""
    keys = ["run.seed", "stone.particles", "specimen.source"] + list(overrides)
    return write_job_table(Path(out) / STONES_TABLE, keys,
                           ((f"N{n}_seed{k}", [k, n, str(packings[k])]
                             + [overrides[x] for x in keys[3:]])
                            for n in counts for k in seeds))


def table2(rows, counts):
    """Per particle count: the Weibull fits of the three measures and the means.

    The least-squares fit of Eq. 11 (the paper's), then the maximum-likelihood
    estimate with its 95 % intervals (``*_ml``, ``*_ml_lo``, ``*_ml_hi``).
    """
    from ..analysis.weibull import weibull_least_squares
    out = []
    for n in counts:
        mine = [r.metrics for r in rows if int(r.overrides["stone.particles"]) == n]
        ok = [m for m in mine if m.get("status") == "ok"]
        # a stone that did not fail is stronger than it was loaded to: left out of the
        # fits (not censored), it biases them to the weaker stones; counted here
        row = {"n_particles": n, "n_stones": len(ok),
               "n_survivors": sum(m.get("status") == "no_failure" for m in mine)}
        for metric, prefix, _ in MEASURES:
            vals = [m[metric] for m in ok if m.get(metric) is not None]
            fit = _fit(weibull_least_squares, vals)
            row.update({f"{prefix}_0_MPa": None if fit is None else fit["sigma_0"] / 1e6,
                        f"m_{prefix}": None if fit is None else fit["modulus"],
                        f"r2_{prefix}": None if fit is None else fit["r_squared"]})
        for metric, prefix, _ in MEANS_ML:
            row.update(_ml_columns(prefix, [m[metric] for m in ok if m.get(metric) is not None]))
        for metric, col, scale in MEANS:
            vals = [m[metric] * scale for m in ok if m.get(metric) is not None]
            row[col] = sum(vals) / len(vals) if vals else None
        out.append(row)
    return out


def _ml_columns(prefix, values):
    """Maximum-likelihood modulus and scale [MPa] with their 95 % intervals (None where
    the values cannot be fitted)."""
    from ..analysis.weibull import weibull_max_likelihood
    ml = _fit(weibull_max_likelihood, values)
    keys = (f"m_{prefix}_ml", f"m_{prefix}_ml_lo", f"m_{prefix}_ml_hi", f"{prefix}_0_ml_MPa",
            f"{prefix}_0_ml_lo_MPa", f"{prefix}_0_ml_hi_MPa")
    if ml is None:
        return dict.fromkeys(keys)
    vals = (ml["modulus"], *ml["modulus_ci"], ml["sigma_0"] / 1e6,
            *(x / 1e6 for x in ml["sigma_0_ci"]))
    return dict(zip(keys, vals))


def _fit(fit, values):
    """The fit, or None where the values cannot be fitted (fewer than two, all equal)."""
    try:
        return fit(values) if len(values) >= 2 else None
    except ValueError:
        return None


def _fmt(v):
    return "" if v is None else f"{v:.4g}"


def write_table2(out, t2):
    """table2.csv and table2.md (ours, with the paper's row of the same count beside)."""
    from ..scene.paper import paper_table
    cols = list(t2[0])
    write_csv(Path(out) / TABLE2_CSV, cols, ([_fmt(r[c]) for c in cols] for r in t2))
    paper = paper_table("crushing.strength_statistics")
    by_n = {int(r[0]): r for r in paper.rows}
    head = ["N", "stones", "did not fail", "sigma_0", "m", "R^2", "p_min,0", "m", "R^2", "p_avg,0", "m",
            "R^2", "area [mm^2]", "e_b [%]", "comp. [%]", "wall [s]"]
    md = ["Weibull fits by least squares (Eq. 11); stresses in MPa. `paper`: Table 2 of the "
          "paper (20 stones a row).", "", "| | " + " | ".join(head) + " |",
          "|" + "---|" * (len(head) + 1)]
    main_cols = [c for c in cols if "_ml" not in c]
    for r in t2:
        md.append("| geodem | " + " | ".join(_fmt(r[c]) for c in main_cols) + " |")
        p = by_n.get(r["n_particles"])
        if p is not None:
            vals = [p[0], None, None] + [p[k] / 1e6 if k in (1, 4, 7) else p[k]
                                         for k in range(1, 10)]
            md.append("| paper | " + " | ".join(_fmt(v) for v in vals) + " | 600 (N >= 500) "
                      "| 4 (N >= 500) | 30 | |")
    md += ["", "Maximum likelihood, 95 % intervals (MPa):", "",
           "| N | " + " | ".join(f"m {p} | {p}_0" for _, p, _ in MEASURES) + " |",
           "|---|" + "---|---|" * len(MEASURES)]
    for r in t2:
        cells = []
        for _, p, _ in MEASURES:
            cells += [f"{_fmt(r[f'm_{p}_ml'])} [{_fmt(r[f'm_{p}_ml_lo'])}, "
                      f"{_fmt(r[f'm_{p}_ml_hi'])}]",
                      f"{_fmt(r[f'{p}_0_ml_MPa'])} [{_fmt(r[f'{p}_0_ml_lo_MPa'])}, "
                      f"{_fmt(r[f'{p}_0_ml_hi_MPa'])}]"]
        md.append(f"| {r['n_particles']} | " + " | ".join(cells) + " |")
    (Path(out) / TABLE2_MD).write_text("\n".join(md) + "\n")
    return Path(out) / TABLE2_CSV


def weibull_figures(out, rows, counts):
    """weibull_N{N}.png: the three measures of each count (Fig. 8b); their paths."""
    from ..analysis.weibull import weibull_least_squares
    from ..report.weibull import weibull_plot_many
    paths = []
    for n in counts:
        ok = [r.metrics for r in rows if int(r.overrides["stone.particles"]) == n and r.ok]
        series = []
        for metric, _, label in MEASURES:
            vals = [m[metric] / 1e6 for m in ok if m.get(metric) is not None]
            fit = _fit(weibull_least_squares, vals)
            if fit is not None:
                series.append((f"{label} [MPa]", vals, fit))
        if series:
            path = Path(out) / f"weibull_N{n}.png"
            weibull_plot_many(series, path, f"{len(ok)} stones of {n} particles")
            paths.append(path)
    return paths


