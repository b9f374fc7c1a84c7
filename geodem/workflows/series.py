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
            "specimen_tensile_strength_Pa", "crack_initiation_stress_Pa",
            "crack_initiation_volumetric_stress_Pa", "crack_damage_stress_Pa",
            "first_break_stress_Pa", "breakage_strain",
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


