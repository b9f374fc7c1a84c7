"""``geodem series``: one scene over several seeds, and the spread of every metric.

One result is an anecdote: the granite UCS at 500 particles gives C0 from
154 to 218 MPa over three seeds. A series runs the scene with ``run.seed =
1..N`` (and the same ``--set`` overrides) through the batch machinery
(:mod:`geodem.workflows.batch`: resumable, in parallel), then writes
``series_summary.csv`` and ``series_summary.md``: for every numeric metric
of ``result.json`` the number of runs that have it, mean, standard
deviation, minimum, maximum and the 95 % confidence interval of the mean
(Student's t).
"""
import math
from pathlib import Path

from ..errors import SceneError
from .tables import metric_statistics, write_csv, write_job_table

SERIES_TABLE = "series_table.csv"
SUMMARY_CSV = "series_summary.csv"
SUMMARY_MD = "series_summary.md"
#: Metrics shown first in the printed table (all are in the files).
HEADLINE = ("youngs_modulus_Pa", "youngs_modulus_mid_Pa", "peak_stress_Pa",
            "tensile_strength_Pa", "crack_initiation_stress_Pa", "breakage_strain",
            "compression_break_fraction", "poisson_ratio", "wall_time_s")


def _fmt(v):
    return "" if v is None else f"{v:.6g}"


def write_statistics(out_dir, stats, n_runs, n_ok):
    """series_summary.csv and .md (the Markdown with the runs counted)."""
    cols = ["metric", "n", "mean", "std", "min", "max", "ci95_low", "ci95_high"]
    order = [k for k in HEADLINE if k in stats] + sorted(k for k in stats if k not in HEADLINE)
    path = write_csv(Path(out_dir) / SUMMARY_CSV, cols,
                     ([k, stats[k]["n"]] + [_fmt(stats[k][c]) for c in (
                         "mean", "std", "min", "max", "ci_low", "ci_high")] for k in order))
    md = [f"{n_ok} of {n_runs} runs with a result (the others are left out)", "",
          "| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for k in order:
        s = stats[k]
        md.append(f"| {k} | {s['n']} | " + " | ".join(_fmt(s[c]) for c in (
            "mean", "std", "min", "max", "ci_low", "ci_high")) + " |")
    (Path(out_dir) / SUMMARY_MD).write_text("\n".join(md) + "\n")
    return path


def write_table(out_dir, seeds, overrides):
    """The batch table of the series: ``seed_K`` jobs with ``run.seed`` and the overrides
    (which must not set ``run.seed`` themselves)."""
    keys = ["run.seed"] + list(overrides)
    return write_job_table(Path(out_dir) / SERIES_TABLE, keys,
                           ((f"seed_{s}", [s] + [overrides[k] for k in keys[1:]]) for s in seeds))


def main(args):
    """``geodem series SCENE --seeds N [--set K=V] [--engine] [-j N] [-o OUT]`` (with
    ``--stones M``, the CLI runs :mod:`geodem.workflows.stones` instead)."""
    from .batch import parse_overrides, run_batch
    from .run import scene_with
    from .paths import output_dir
    if args.particles is not None:
        raise SceneError("--particles", "is a setting of a stone series (--stones)")
    if args.seeds < 1:
        raise SceneError("--seeds", f"at least one seed is needed (got {args.seeds})")
    overrides = parse_overrides(args.set)
    out = output_dir(args, "_series")
    # a bad scene or override is refused before the folder exists
    scene_with(args.scene, {**overrides, "run.seed": "1"})
    out.mkdir(parents=True, exist_ok=True)
    table = write_table(out, range(1, args.seeds + 1), overrides)
    rows = run_batch(args.scene, table, out, args.engine, args.jobs, args.quiet)
    ok = [r["metrics"] for r in rows if r["metrics"].get("status") == "ok"]
    stats = metric_statistics(ok)
    path = write_statistics(out, stats, len(rows), len(ok))
    print(f"{len(ok)} of {len(rows)} runs with a result; mean, sd and 95 % interval of the "
          "mean:")
    for k in HEADLINE:
        s = stats.get(k)
        if s:
            spread = "" if s["std"] is None else (f" +- {s['std']:.4g}  [{s['ci_low']:.4g}, "
                                                  f"{s['ci_high']:.4g}]")
            print(f"  {k:30s} {s['mean']:.4g}{spread}  (n = {s['n']})")
    print(f"summary: {path} and {Path(out) / SUMMARY_MD}")
    return 0 if ok else 1
