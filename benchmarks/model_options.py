#!/usr/bin/env python3
"""The model options beyond the paper's reading, measured on the granite UCS example.

Runs ``examples/granite_ucs.toml`` (1000 particles, as the scene stands) with
each option of docs/model_options.md set alone and every seed, one run at a
time, and prints a Markdown table (and writes
``benchmarks/results/model_options.json``): E, C0, the axial stress at the
first break (interpolated in strain on the history), the crack initiation
stress (``test.crack_initiation_fraction`` of the breakable bonds broken) and
the bonds broken at the peak (tension + compression).

    python benchmarks/model_options.py                 # seeds 1 and 2
    python benchmarks/model_options.py --seeds 1 --only off m3

A finished run directory (``--out/<option>/seed<k>`` with result.json) is
read again, not rerun.
"""
import argparse
import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

ROOT = Path(__file__).resolve().parents[1]
SCENE = ROOT / "examples" / "granite_ucs.toml"

#: name -> the overrides of the option (none: the paper's model).
OPTIONS = {
    "off": [],
    "m3": ["bonds.strength_weibull_modulus=3"],
    "m6": ["bonds.strength_weibull_modulus=6"],
    "phi10": ["breakage.confinement_friction_angle=10"],
    "phi20": ["breakage.confinement_friction_angle=20"],
    "phi30": ["breakage.confinement_friction_angle=30"],
}


def run(name, seed, out):
    """The run directory of option ``name`` at ``seed`` (run unless finished)."""
    rd = out / name / f"seed{seed}"
    if not (rd / "result.json").exists():
        sets = [f"run.seed={seed}"] + OPTIONS[name]
        cmd = [sys.executable, "-m", "geodem", "run", str(SCENE), "--quiet", "-o", str(rd)]
        for s in sets:
            cmd += ["--set", s]
        subprocess.run(cmd, check=True, cwd=ROOT, stdout=subprocess.DEVNULL)
    return rd


def measures(rd):
    """E, C0, first-break and crack-initiation stress [MPa], bonds broken at the peak."""
    r = json.loads((rd / "result.json").read_text())
    h = pd.read_csv(rd / "history.csv")
    b = pd.read_csv(rd / "breaks.csv")
    pre = h[h["axial_strain"] <= r["peak_strain"]]
    first = float(np.interp(b["axial_strain"].iloc[0], pre["axial_strain"],
                            pre["axial_stress_Pa"])) if len(b) else None
    return {"E_GPa": r["youngs_modulus_Pa"] / 1e9, "C0_MPa": r["peak_stress_Pa"] / 1e6,
            "first_break_MPa": None if first is None else first / 1e6,
            "first_break_mode": str(b["mode"].iloc[0]) if len(b) else None,
            "crack_initiation_MPa": r["crack_initiation_stress_Pa"] / 1e6,
            "broken_at_peak": int(r["bonds_broken_at_peak"]),
            "compression_fraction_at_peak": r["compression_break_fraction_at_peak"],
            "breakable_bonds": int(r["n_breakable_bonds"])}


def table(rows):
    head = ("| option | seed | E [GPa] | C0 [MPa] | first break [MPa] | crack initiation "
            "[MPa] | broken at the peak (compression) |\n|---|---|---|---|---|---|---|")
    lines = [head]
    for (name, seed), m in rows.items():
        lines.append(f"| {name} | {seed} | {m['E_GPa']:.1f} | {m['C0_MPa']:.0f} | "
                     f"{m['first_break_MPa']:.0f} | {m['crack_initiation_MPa']:.0f} | "
                     f"{m['broken_at_peak']} ({100 * m['compression_fraction_at_peak']:.0f} %) |")
    return "\n".join(lines)


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--only", nargs="+", choices=list(OPTIONS), default=list(OPTIONS))
    ap.add_argument("--out", type=Path, default=ROOT / "runs" / "model_options")
    args = ap.parse_args()
    rows = {}
    for seed in args.seeds:
        for name in args.only:
            rows[(name, seed)] = measures(run(name, seed, args.out))
            print(name, seed, rows[(name, seed)], file=sys.stderr, flush=True)
    print(table(rows))
    res = ROOT / "benchmarks" / "results" / "model_options.json"
    res.write_text(json.dumps({f"{n}/seed{s}": m for (n, s), m in rows.items()}, indent=1)
                   + "\n")


if __name__ == "__main__":
    main()
