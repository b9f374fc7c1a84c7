"""Where a small granite specimen's peak stops being a property of the specimen.

The granite UCS example shrunk to 150 particles (sub-isostatic: bond
coordination ~5.3, E ~4.4 GPa) fails twice: a first avalanche at ~0.9 %
strain, from which it re-hardens, and a second one at ~1.14 % that the
metrics call the peak. This script runs the same specimen on the
reference solver (as it is, after 1e-15 position perturbations, and with
the break check every 2 and 5 steps) and on LIGGGHTS (default chunks, and
chunks of one step), prints one JSON line per run (E, peak, largest stress,
whether it failed) and draws the curves. Whether the second failure comes
within 1.2 % depends on the break-check resolution of the reference itself,
so the LIGGGHTS default's missing it is not an engine disagreement.

    python benchmarks/branch_sensitivity.py [-o benchmarks/branch_sensitivity.png]
"""
from geodem.workflows.execute import run_written
import argparse
import json
import sys
import tempfile
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def _specimen(overrides):
    from geodem.construct.specimen import build_specimen
    from geodem.scene import compile as scene_compile
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene.schema import load_scene, parse_set
    scene = load_scene(ROOT / "examples" / "granite_ucs.toml",
                       parse_set(["packing.n_particles=150"] + overrides))
    sp = build_specimen(scene, ROOT / "examples")
    lc = loadcase_from_scene(scene, sp)
    return sp, lc, scene_compile.params_from_scene(scene, sp, lc)


def runs(tmp):
    """(label, Result) of every run of the study."""
    from geodem.engines import liggghts, reference
    sp, lc, params = _specimen([])
    yield "reference", run_written(reference.ENGINE, reference.write(sp, lc, params, tmp / "ref"), vtk=False)
    for k in range(3):
        sp2, _, _ = _specimen([])
        rng = np.random.default_rng(k)
        sp2.particles.pos = sp2.particles.pos * (1 + 1e-15 * rng.standard_normal(
            sp2.particles.pos.shape))
        yield f"reference, 1e-15 perturbation {k}", run_written(reference.ENGINE, 
            reference.write(sp2, lc, params, tmp / f"pert{k}"), vtk=False)
    for every in (2, 5):
        s, c, p = _specimen([f"test.break_check_interval={every}"])
        yield f"reference, break check every {every} steps", run_written(reference.ENGINE, 
            reference.write(s, c, p, tmp / f"chk{every}"), vtk=False)
    if not liggghts.available():
        print("LIGGGHTS not installed: its runs are left out", file=sys.stderr)
        return
    for chunk in (liggghts.DEFAULTS.chunk_steps, 1):
        eng = liggghts.ENGINE.configured(chunk_steps=chunk)
        yield f"LIGGGHTS, chunks of {chunk}", run_written(eng, eng.write(sp, lc, params,
                                                               tmp / f"lig{chunk}"))


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-o", "--output", default=str(ROOT / "benchmarks" /
                                                  "branch_sensitivity.png"))
    args = ap.parse_args(argv)
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(8, 5))
    with tempfile.TemporaryDirectory() as tmp:
        for label, res in runs(Path(tmp)):
            m, h = res.metrics, res.history
            print(json.dumps({"run": label, "E_GPa": m["youngs_modulus_Pa"] / 1e9,
                              "peak_MPa": None if m["peak_stress_Pa"] is None
                              else m["peak_stress_Pa"] / 1e6,
                              "max_stress_MPa": m["max_stress_Pa"] / 1e6,
                              "status": m["status"]}), flush=True)
            ax.plot(100 * np.abs(h["axial_strain"]), np.abs(h["axial_stress_Pa"]) / 1e6,
                    lw=1, label=label, ls="--" if "LIGGGHTS" in label else "-")
    ax.set_xlabel("axial strain [%]")
    ax.set_ylabel("axial stress [MPa]")
    ax.set_title("granite UCS, 150 particles: the second failure is a branch")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.output, dpi=110)
    print(json.dumps({"figure": args.output}))


if __name__ == "__main__":
    main()
