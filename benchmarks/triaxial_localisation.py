#!/usr/bin/env python3
"""Does the membrane let the lateral strain localise where rigid walls cannot? (Fig. 4)

Runs examples/granite_triaxial.toml on one specimen at one confinement twice,
in the membrane of pressure plates and between four rigid pressure walls
(``--membrane-run DIR`` reuses a finished membrane run, e.g. ``geodem
envelope``'s ``s3_10MPa_seed_1``, and takes its specimen), draws the lateral
strain along the height of one face's plate columns for both at the same
axial strains (``--figure``, default benchmarks/triaxial_localisation.png) and
prints JSON: per run and strain, the plates' lateral strains (outward
displacement over half the width) as mean, standard deviation, max and
max/mean over the plates, and the peak.

    python benchmarks/triaxial_localisation.py --membrane-run runs/x_envelope/s3_10MPa_seed_1
"""
import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def plate_spread(run_dir, strains):
    """Per strain: mean, sd, max and max/mean of the plates' lateral strains (all faces)."""
    import pandas as pd

    from geodem.analysis.results import parse_run_dir
    res = parse_run_dir(run_dir)
    lc = res.loadcase
    width = {}
    for k in lc.measure.lateral_axes:
        pts = [p.point[k] for p in lc.pressure_plates]
        width[k] = max(pts) - min(pts)
    half = np.array([0.5 * width[int(np.argmax(np.abs(p.normal)))] for p in lc.pressure_plates])
    t = pd.read_csv(Path(run_dir) / "plates.csv")
    e = lc.sign * t["axial_strain"].to_numpy(float)
    out = {}
    for s in strains:
        r = int(np.argmin(np.abs(e - s)))
        lat = t[[p.name for p in lc.pressure_plates]].iloc[r].to_numpy(float) / half
        out[f"{100 * e[r]:.3f} %"] = {
            "mean": float(lat.mean()), "sd": float(lat.std()), "max": float(lat.max()),
            "max_over_mean": float(lat.max() / lat.mean()) if lat.mean() > 0 else None}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--membrane-run", default=None, help="a finished membrane run directory")
    ap.add_argument("--specimen", default=None, help="specimen .npz (without --membrane-run)")
    ap.add_argument("--confinement", default="10 MPa")
    ap.add_argument("--strain", type=float, default=0.015)
    ap.add_argument("--out", default="runs/triaxial_localisation")
    ap.add_argument("--figure", default=str(ROOT / "benchmarks" / "triaxial_localisation.png"))
    a = ap.parse_args()
    from geodem.engines.rundir import read_json
    from geodem.report.triaxial import plot_profiles, profile_strains
    from geodem.workflows.run import run_scene
    from geodem.scene.schema import load_scene, parse_set
    out = Path(a.out)
    runs = {}
    if a.membrane_run:
        runs["membrane"] = Path(a.membrane_run)
        specimen = runs["membrane"] / "specimen.npz"
    else:
        specimen = Path(a.specimen)
    sets = [f"specimen.source={specimen.resolve()}", f"triaxial.confinement={a.confinement}",
            f"test.max_strain={a.strain}", "test.stop=max_strain"]
    for name in ("membrane", "walls"):
        if name in runs:
            continue
        scene = load_scene(ROOT / "examples" / "granite_triaxial.toml",
                           parse_set(sets + [f"triaxial.membrane="
                                             f"{'plates' if name == 'membrane' else 'walls'}"]))
        run_scene(scene, ROOT / "examples", out / name, progress=False)
        runs[name] = out / name
    m = {k: read_json(rd / "result.json") for k, rd in runs.items()}
    final = min(float(m[k]["final_strain"]) for k in m)
    strains = profile_strains(m["membrane"], final)
    plot_profiles(a.figure, runs, strains, f"lateral strain of the confining plates at "
                  f"sigma_3 = {a.confinement}, one specimen: membrane against rigid walls")
    print(json.dumps({
        "confinement": a.confinement, "figure": a.figure,
        "runs": {k: {"run_dir": str(rd), "peak_MPa": (m[k]["peak_stress_Pa"] or 0) / 1e6,
                     "peak_strain": m[k]["peak_strain"],
                     "residual_MPa": (m[k]["residual_stress_Pa"] or 0) / 1e6,
                     "plates": plate_spread(rd, strains)} for k, rd in runs.items()}},
        indent=1))


if __name__ == "__main__":
    main()
