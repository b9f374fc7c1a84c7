"""Does breakage matter to a bed's settlement? The same settled bed with breakable and
unbreakable stones, in the oedometer and under N sleeper cycles (issue 33).

Each run is ``geodem run`` of the scene on the reference solver with the settled bed as
``specimen.source`` (so that the four runs load one and the same bed) and
``bed.breakable`` true or false. Prints one JSON object (per run: settlement, the
platen's largest force, bonds broken, stones broken, fragments, Marsal's index, the
settlement after the first and the last cycle, steps, wall time and threads, the force
chains' measures settled and at the end) and draws
``bed_breakage.png``: force against settlement in the oedometer, settlement against
cycle under the sleeper, breakable beside unbreakable.

    python benchmarks/bed_breakage.py --source runs/ballast_bed/specimen.npz \\
        [--scene examples/ballast_bed.toml] [--cycles 100] [--set KEY=VALUE ...] [-o DIR]

(the scene's ``[bed]`` must be the source's: its container is the load case's).
"""
import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
KEYS = ("settlement_m", "max_platen_force_N", "bonds_broken", "stones_broken", "fragments",
        "breakage_index_marsal", "load_cycles", "stop_reason", "status", "steps")


def runs(cycles):
    """(name, --set overrides) of the four runs."""
    sleeper = ["test.kind=sleeper", f"bed.cycles={cycles}"]
    return [(f"{test}_{'breakable' if b else 'unbreakable'}",
             (sleeper if test == "sleeper" else []) + [f"bed.breakable={str(b).lower()}"])
            for test in ("oedometer", "sleeper") for b in (True, False)]


def one(scene_path, source, sets, run_dir):
    """Run one scene; its measures and the history file."""
    from geodem.scene.schema import load_scene, parse_set
    from geodem.workflows.run import run_scene
    scene = load_scene(scene_path, parse_set([f"specimen.source={source}"] + sets))
    t = time.perf_counter()
    _, m = run_scene(scene, Path(scene_path).parent, run_dir, progress=False)
    out = {k: m[k] for k in KEYS if k in m}
    out["wall_s"] = time.perf_counter() - t
    out["threads"] = scene.solver.threads
    # the normal forces between stones, settled and at the end (analysis/force_chains.py)
    out["force_chains"] = m["bed"]["force_chains"]
    cyc = Path(run_dir) / "cycles.csv"
    if cyc.exists():
        import pandas as pd
        c = pd.read_csv(cyc)
        if len(c):
            out["settlement_after_first_cycle_m"] = float(c["settlement_at_end_m"].iloc[0])
            out["settlement_after_last_cycle_m"] = float(c["settlement_at_end_m"].iloc[-1])
    return out


def plot(out_dir, names):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import pandas as pd
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    for name in names:
        h = pd.read_csv(Path(out_dir) / name / "bed_history.csv")
        style = "-" if name.endswith("_breakable") else "--"
        if name.startswith("oedometer"):
            a.plot(1e3 * h["settlement_m"], 1e-3 * h["axial_force_N"], style, label=name)
        else:
            c = pd.read_csv(Path(out_dir) / name / "cycles.csv")
            b.plot(c["cycle"] + 1, 1e3 * c["settlement_at_end_m"], style, label=name)
    a.set(xlabel="settlement [mm]", ylabel="platen force [kN]", title="oedometer")
    b.set(xlabel="cycle", ylabel="settlement after the cycle [mm]", title="sleeper")
    for ax in (a, b):
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(Path(out_dir) / "bed_breakage.png", dpi=120)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", required=True, help="a settled bed's specimen.npz")
    ap.add_argument("--scene", default=str(ROOT / "examples" / "ballast_bed.toml"))
    ap.add_argument("--cycles", type=int, default=100)
    ap.add_argument("--set", action="append", default=[], help="KEY=VALUE for every run")
    ap.add_argument("--only", nargs="+", help="run only these of the four")
    ap.add_argument("-o", "--output", default=str(ROOT / "runs" / "bed_breakage"))
    args = ap.parse_args(argv)
    source = str(Path(args.source).resolve())
    out = {"source": source, "cycles": args.cycles, "set": args.set, "runs": {}}
    names = []
    for name, sets in runs(args.cycles):
        if args.only and name not in args.only:
            continue
        out["runs"][name] = one(args.scene, source, sets + args.set,
                                Path(args.output) / name)
        names.append(name)
        print(name, out["runs"][name], file=sys.stderr, flush=True)
    plot(args.output, names)
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
