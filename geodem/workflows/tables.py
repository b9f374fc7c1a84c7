"""Every table a study writes, one way: CSV written whole or not at all, and the
statistics over runs that series and envelopes report.

A table is written to ``NAME.part`` and renamed, so an interrupted study
never leaves a half-written table that looks like a result.
"""
import csv
import math
import os
from pathlib import Path


def write_csv(path, columns, rows):
    """Write ``rows`` (sequences in the order of ``columns``) under a header; return the path."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(columns)
        w.writerows(rows)
    os.replace(tmp, path)
    return path


def write_job_table(path, keys, jobs):
    """A batch table (:func:`geodem.workflows.batch.read_table`): ``name`` and the ``keys``
    (``section.key``) each job sets; ``jobs`` are (name, [value per key])."""
    return write_csv(path, ["name"] + list(keys), ([name] + list(values) for name, values in jobs))


def metric_statistics(rows, confidence=0.95):
    """{metric: {n, mean, std, min, max, ci_low, ci_high}} over the runs' numeric metrics.

    ``rows`` are result.json dicts; a metric missing, None, non-finite or not
    a number in a run is left out for that run (``n`` says how many have
    it). With one value the spread and interval are None.
    """
    from scipy.stats import t
    values = {}
    for m in rows:
        for k, v in m.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                continue
            if math.isfinite(v):
                values.setdefault(k, []).append(float(v))
    out = {}
    for k, vs in values.items():
        n = len(vs)
        mean = sum(vs) / n
        std = math.sqrt(sum((v - mean) ** 2 for v in vs) / (n - 1)) if n > 1 else None
        half = float(t.ppf(0.5 + 0.5 * confidence, n - 1)) * std / math.sqrt(n) \
            if n > 1 else None
        out[k] = {"n": n, "mean": mean, "std": std, "min": min(vs), "max": max(vs),
                  "ci_low": None if half is None else mean - half,
                  "ci_high": None if half is None else mean + half}
    return out
