"""Cost of a dense packing against N on the reference solver, and YADE's route.

For each N: wall time, steps, particle-steps per second, peak memory (each run
in its own process), final coordination (all conventions), and the fitted
exponent of wall time against N. When YADE is installed the same N is packed
with YADE's makeCloud + growParticles (benchmarks/yade_pack.py) and the ratio
of wall times is printed. Prints JSON; draws benchmarks/packing.png.

    python benchmarks/packing.py [--sizes 10000 100000] [--no-yade] [--growth coordination]

10^6 particles is left out by default: extrapolated from 10^5 (119 s) with
the fitted exponent (1.1) it takes ~25 minutes on this 2-core machine, over
the 20-minute budget (a run stopped after 21 minutes had not finished); pass
it in --sizes to try. YADE gets --yade-timeout
seconds per size; if it does not finish, the JSON gives a lower bound of the
ratio instead.
"""
import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent

CHILD = r"""
import json, sys, time
from geodem.scene.schema import load_scene, parse_set
from geodem.construct.packing import pack
n, growth = int(sys.argv[1]), sys.argv[2]
side = 25e-3 * (n / 1e4) ** (1 / 3)
sc = load_scene(sys.argv[3], parse_set([f"packing.n_particles={n}", f"packing.growth={growth}",
     f"packing.size=[{side}, {side}, {side}]", "packing.record_interval=1000"]))
res = pack(sc, progress=False)
st = dict(res.statistics)
st.update(wall_time_s=res.wall_time_s, steps=res.specimen.info["steps"])
print("RESULT " + json.dumps(st))
"""


def run_geodem(n, growth):
    before = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    out = subprocess.run([sys.executable, "-c", CHILD, str(n), growth,
                          str(ROOT / "examples" / "packing_coordination.toml")],
                         capture_output=True, text=True, check=True)
    peak = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss
    line = [x for x in out.stdout.splitlines() if x.startswith("RESULT ")][-1]
    st = json.loads(line[7:])
    st["peak_memory_MiB"] = max(peak, before) / 1024.0
    st["particle_steps_per_s"] = n * st["steps"] / st["wall_time_s"]
    return st


def yade_py():
    if not shutil.which("dpkg"):
        return None
    out = subprocess.run(["dpkg", "-L", "libyade"], capture_output=True, text=True)
    for line in out.stdout.splitlines():
        if line.endswith("yade-double/py"):
            return line
    return None


def run_yade(n, target, path, timeout):
    """YADE's route on one core; {"timed_out_after_s": T} if it takes longer than T."""
    with tempfile.TemporaryDirectory() as tmp:
        dest = Path(tmp) / "yade.json"
        env = dict(os.environ, OMP_NUM_THREADS="1", PYTHONPATH=path)
        try:
            subprocess.run(["/usr/bin/python3", str(HERE / "yade_pack.py"), str(n), str(target),
                            str(dest), "1e-2"], env=env, check=True, capture_output=True,
                           cwd=tmp, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"timed_out_after_s": timeout}
        return json.loads(dest.read_text())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--growth", default="coordination", choices=["coordination", "standard"])
    ap.add_argument("--no-yade", action="store_true")
    ap.add_argument("--yade-timeout", type=float, default=900.0,
                    help="seconds YADE may take per size; beyond, the ratio is a lower bound")
    ap.add_argument("--plot", default=str(HERE / "packing.png"))
    args = ap.parse_args()
    rows = []
    ypath = None if args.no_yade else yade_py()
    for n in args.sizes:
        row = {"n_particles": n, "geodem": run_geodem(n, args.growth)}
        if ypath:
            try:
                y = row["yade"] = run_yade(n, 5e-3, ypath, args.yade_timeout)
                t = row["geodem"]["wall_time_s"]
                if "wall_time_s" in y:
                    row["yade_over_geodem_time"] = y["wall_time_s"] / t
                else:
                    row["yade_over_geodem_time_at_least"] = y["timed_out_after_s"] / t
            except subprocess.CalledProcessError as exc:
                row["yade"] = {"error": exc.stderr[-500:]}
        rows.append(row)
    result = {"benchmark": "packing", "growth": args.growth, "results": rows,
              "goal": "1e5 particles to interior coordination >= 6.5 in < 180 s; exponent <= 1.15",
              "yade": "not installed" if not ypath and not args.no_yade else None}
    if len(rows) >= 2:
        ns = np.array([r["n_particles"] for r in rows], float)
        ts = np.array([r["geodem"]["wall_time_s"] for r in rows])
        result["cost_exponent"] = float(np.polyfit(np.log(ns), np.log(ts), 1)[0])
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        fig, ax = plt.subplots(figsize=(5, 3.5))
        ax.loglog(ns, ts, "o-", label="geodem reference")
        if all("yade" in r and "wall_time_s" in r["yade"] for r in rows):
            ax.loglog(ns, [r["yade"]["wall_time_s"] for r in rows], "s--", label="YADE")
        ax.set_xlabel("particles")
        ax.set_ylabel("wall time to a relaxed packing [s]")
        ax.legend()
        ax.grid(alpha=0.3, which="both")
        fig.tight_layout()
        fig.savefig(args.plot, dpi=120)
    print(json.dumps(result, indent=2))


if __name__ == "__main__":
    main()
