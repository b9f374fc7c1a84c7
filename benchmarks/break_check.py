"""What the YADE break-check period costs and how it moves the answer.

One specimen (a scene, default the granite UCS example shrunk to 500
particles), run on YADE with the check every step, every 10 and 100 steps,
and adaptive (every step near failure, else every 10), plus the reference
solver (every step). Prints JSON: peak stress, E, breaks at the end,
steps, break checks done, and YADE loop time per setting.

    python benchmarks/break_check.py [--scene examples/granite_ucs.toml] [--set KEY=VALUE ...] [-o DIR]
"""
import argparse
import dataclasses
import json
import sys
from pathlib import Path

from geodem.workflows.execute import run_written
from geodem.engines import reference, yade
from geodem.scene import compile as scene_compile
from geodem.runtime import contract as C

SETTINGS = {"every_1": {"mode": "every", "interval": 1, "near_fraction": 0.9, "resolution": "all"},
            "every_10": {"mode": "every", "interval": 10, "near_fraction": 0.9, "resolution": "all"},
            "every_100": {"mode": "every", "interval": 100, "near_fraction": 0.9, "resolution": "all"},
            "adaptive_10": {"mode": "adaptive", "interval": 10, "near_fraction": 0.9, "resolution": "all"}}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default="examples/granite_ucs.toml")
    ap.add_argument("--set", dest="overrides", action="append",
                    default=None, help="scene override (default: packing.n_particles=500)")
    ap.add_argument("--only", nargs="+", default=list(SETTINGS))
    ap.add_argument("-o", "--output", default="runs/bench_break_check")
    args = ap.parse_args(argv)
    from geodem.construct.specimen import build_specimen
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene.schema import load_scene, parse_set
    overrides = args.overrides or ["packing.n_particles=500"]
    scene = load_scene(args.scene, parse_set(overrides))
    sp = build_specimen(scene, Path(args.scene).resolve().parent)
    lc = loadcase_from_scene(scene, sp)
    params = scene_compile.params_from_scene(scene, sp, lc)
    out = {"scene": args.scene, "overrides": overrides, "n_particles": len(sp.particles),
           "n_bonds": len(sp.bonds), "runs": {}}
    keys = ("peak_stress_Pa", "youngs_modulus_Pa", "bonds_broken_tension",
            "bonds_broken_compression", "steps")
    res = run_written(reference.ENGINE, reference.write(sp, lc, params, Path(args.output) / "reference"),
                        vtk=False)
    out["runs"]["reference_every_1"] = {k: res.metrics.get(k) for k in keys}
    out["runs"]["reference_every_1"]["wall_time_s"] = res.metrics["wall_time_s"]
    for name in args.only:
        pr = dataclasses.replace(params, break_check=C.BreakCheck(**SETTINGS[name]))
        rd = yade.write(sp, lc, pr, Path(args.output) / f"yade_{name}")
        r = run_written(yade.ENGINE, rd)
        row = {k: r.metrics.get(k) for k in keys}
        row.update(break_checks=r.status.break_checks,
                   loop_wall_time_s=r.status.loop_wall_time_s)
        out["runs"][f"yade_{name}"] = row
        print(name, json.dumps(row), file=sys.stderr)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
