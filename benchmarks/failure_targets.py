"""The paper's failure targets against the keys that move them: scatter plots of a
sensitivity study's points and a calibration's evaluations (docs/failure_process.md).

    python benchmarks/failure_targets.py SENSITIVITY_DIR [CALIBRATION_DIR ...] -o PNG

Reads ``points.csv`` of a ``geodem sensitivity`` folder (each point's mean responses)
and ``calibration.csv`` of ``geodem calibrate`` folders; draws, for the friction angle
and the crack-initiation ratio, the value at every point against each key, with the
paper's target as a line. Prints a JSON summary (ranges reached per response).
"""
import argparse
import csv
import json
import math
from pathlib import Path

TARGETS = {  # response column (sensitivity / calibration) -> (label, paper's value)
    "phi[0,10MPa]@examples/granite_triaxial.toml": ("friction angle 0-10 MPa [deg]", None),
    "phi[0,1MPa]@examples/granite_triaxial.toml_mean": ("friction angle 0-1 MPa [deg]", 49.0),
    "phi[1,10MPa]@examples/granite_triaxial.toml_mean": ("friction angle 1-10 MPa [deg]", 31.0),
    "first_break_over_peak": ("first break / C0", None),
    "ci_vol_over_peak": ("Martin's sigma_ci / C0", 0.45),
    "ci_vol_over_peak_mean": ("Martin's sigma_ci / C0", 0.45),
}


def _rows(path):
    with open(path, newline="") as fh:
        return list(csv.DictReader(fh))


def _num(v):
    try:
        x = float(v)
    except (TypeError, ValueError):
        return math.nan
    return x


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("folders", nargs="+")
    ap.add_argument("-o", "--output", default="failure_targets.png")
    args = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    series = []                               # (source, rows, keys, responses)
    for folder in map(Path, args.folders):
        name = "points.csv" if (folder / "points.csv").exists() else "calibration.csv"
        rows = _rows(folder / name)
        cols = list(rows[0])
        resp = [c for c in cols if c in TARGETS]
        skip = set(resp) | {"point", "evaluation"}
        keys = [c for c in cols if c not in skip and not c.endswith(("_ci95_half", "_n", "_met",
                                                                     "_mean"))
                and not c.startswith(("E", "C0", "nu", "cd_", "bonds_", "residual",
                                      "compression"))]
        series.append((folder.name, rows, keys, resp))
    panels = [(src, rows, k, r) for src, rows, keys, resp in series for r in resp for k in keys]
    cols = 4
    nrow = max(1, math.ceil(len(panels) / cols))
    fig, axes = plt.subplots(nrow, cols, figsize=(3.3 * cols, 2.6 * nrow), squeeze=False)
    summary = {}
    for ax, (src, rows, key, resp) in zip(axes.flat, panels):
        x = [_num(r[key]) for r in rows]
        y = [_num(r[resp]) for r in rows]
        ax.scatter(x, y, s=10)
        label, paper = TARGETS[resp]
        if paper is not None:
            ax.axhline(paper, color="k", lw=0.8)
        ax.set_xlabel(key, fontsize=7)
        ax.set_ylabel(label, fontsize=7)
        ax.set_title(src, fontsize=7)
        ax.tick_params(labelsize=6)
        ys = [v for v in y if math.isfinite(v)]
        summary.setdefault(src, {})[resp] = {"n": len(ys), "min": min(ys) if ys else None,
                                             "max": max(ys) if ys else None}
    for ax in list(axes.flat)[len(panels):]:
        ax.set_visible(False)
    fig.tight_layout()
    fig.savefig(args.output, dpi=100)
    print(json.dumps({"plot": args.output, "ranges": summary}, indent=1))


if __name__ == "__main__":
    main()
