"""When do more numba threads pay? One and two threads, on a quiet machine and beside a
busy process, on bonded lattices of 10^3 to 10^5 particles. Prints JSON.

A shared 2-core machine is the case: OpenMP's threads spin at each barrier
while they wait, so a second thread whose core another process holds makes
every parallel region wait for it (a new user's 300-particle packing took
50.6 s on the default threads against 0.27 s on one). Run once per OpenMP
wait policy, which OpenMP reads when numba loads it::

    python benchmarks/threads.py -o benchmarks/results/threads_active.json
    OMP_WAIT_POLICY=PASSIVE python benchmarks/threads.py -o benchmarks/results/threads_passive.json
"""
import argparse
import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from engines import CELLS, params, section, time_threads  # noqa: E402

from geodem.construct.lattice import lattice_specimen  # noqa: E402
from geodem.engines import reference  # noqa: E402
from geodem.loadcases import uniaxial_compression  # noqa: E402

#: steps per timing: ~0.2 s a timing on one thread at 10-20 M particle-steps/s
STEPS = {1000: 3000, 5000: 600, 20000: 150, 100000: 30}


def _busy():
    """A process that holds one core until killed (another user's job)."""
    return subprocess.Popen([sys.executable, "-c", "while True: pass"])


def measure(n, pairs, busy):
    sp = lattice_specimen(CELLS[n])
    steps = STEPS[n]
    lc = uniaxial_compression(sp, section(steps))
    sim = reference.make_simulation(sp, lc, params(sp, {"mode": "every", "interval": 1,
                                                        "near_fraction": 0.9}))
    other = _busy() if busy else None
    try:
        time.sleep(0.2 if busy else 0.0)
        runs, ratios = time_threads(sim, steps, pairs)
    finally:
        if other is not None:
            other.kill()
            other.wait()
    return {"n_particles": len(sp.particles), "steps": steps, "busy_process": busy,
            "one_thread_wall_s": runs["1"]["wall_s"],
            "two_threads_wall_s": runs.get("2", {}).get("wall_s"),
            "speedup_2_threads": float(np.median(ratios)) if ratios else None,
            "speedup_2_threads_pairs": ratios}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000, 100000])
    ap.add_argument("--pairs", type=int, default=3)
    ap.add_argument("-o", "--output", default=None, help="also write the JSON here")
    args = ap.parse_args(argv)
    out = {"omp_wait_policy": os.environ.get("OMP_WAIT_POLICY", "(OpenMP's default)"),
           "cpus": os.cpu_count(), "load_average_at_start": os.getloadavg(), "runs": []}
    for n in args.sizes:
        for busy in (False, True):
            out["runs"].append(measure(n, args.pairs, busy))
    text = json.dumps(out, indent=1)
    print(text)
    if args.output:
        Path(args.output).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
