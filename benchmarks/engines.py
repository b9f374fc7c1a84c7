"""Speed of the reference solver, YADE and LIGGGHTS on the same bonded specimen.

Same FCC-lattice specimen (geodem.construct.lattice, ~1000 / 5000 / 20000 /
100 000 particles), uniaxial compression in its elastic phase, a fixed number
of steps, one thread each (the reference with the check every step also on
two: ``--pairs`` interleaved pairs of one- and two-thread timings on one
Simulation, the one-thread time and the speed-up their medians), with the
breakage check on (every step) and off.
Prints one JSON object: particle-steps per second per engine and setting,
and the ratios reference / YADE and reference / LIGGGHTS. LIGGGHTS is timed
with its driver (chunks, break checks and contact compensation in numpy:
``loop_wall_time_s``) and without it (``deck.in`` plus one ``run`` in the
``liggghts`` binary, its own "Loop time"); ``--mpi-size N`` also runs an
N-particle specimen with the driver under ``mpirun -np 2`` against one process. Only the stepping loop is timed (YADE's
``loop_wall_time_s``; the reference's ``Simulation.advance`` after a warm-up
that compiles/loads the numba kernels), not start-up or bond creation.

    python benchmarks/engines.py [--sizes 1000 5000 20000] [--steps 200] [--mpi-size 100000]
                                 [--no-yade] [--pairs 3] [-o DIR]

Writes its run directories under ``-o`` (default: runs/bench_engines).
"""
import argparse
import json
import os
import sys
import time
from pathlib import Path


# two numba threads at most (this machine's cores), one by default: fixed
# before numba is imported
os.environ.setdefault("NUMBA_NUM_THREADS", str(min(2, os.cpu_count() or 1)))
TWO_THREADS = int(os.environ["NUMBA_NUM_THREADS"]) >= 2

import numpy as np  # noqa: E402

from geodem.workflows.execute import run_written
from geodem.construct.lattice import E, lattice_specimen  # noqa: E402
from geodem.engines import liggghts, reference, yade  # noqa: E402
from geodem.scene import compile as scene_compile  # noqa: E402
from geodem.loadcases import uniaxial_compression  # noqa: E402
from geodem.runtime import contract as C  # noqa: E402

CELLS = {1000: (5, 5, 10), 5000: (10, 10, 12), 20000: (14, 14, 25), 100000: (25, 25, 40)}


def section(steps):
    """The ``[test]`` section's defaults, loaded for ``steps`` steps without a stop."""
    import dataclasses
    from types import SimpleNamespace

    from geodem.scene.sections import LabTestSection
    return SimpleNamespace(**dataclasses.replace(
        LabTestSection(), axis=2, end_layer=0.6, strain_rate=1.0, record_interval=steps,
        stop="max_strain", max_strain=1.0, drop_fraction=0.0, min_strain_after_peak=1.0,
        max_steps=steps, crack_initiation_fraction=0.05, quasi_static_limit=1e-3,
        settle_steps=0).__dict__)


def params(sp, breakage):
    return C.Params(
        schema=C.SCHEMA_VERSION,
        material=C.Material(density=2650.0, youngs_modulus=E, friction=0.0),
        damping=C.Damping(kind="local", coefficient=0.7),
        timestep_s=scene_compile.stable_timestep(sp, E, 1.0, 0.2),
        progressive=C.Progressive(alpha=1.5, b=4.0, variant="product", count="all"),
        break_check=C.BreakCheck(**breakage, resolution="all"),
        broken_contact="surface",
        solver=C.SolverSettings(timestep_safety=0.2, skin=0.3, check_interval=100,
                                max_overlap=0.5, threads=1))


def time_reference(sp, lc, pr, steps, threads=1):
    """Wall time of ``steps`` steps of the reference solver on ``threads`` numba threads.

    The thread count goes in through ``params.solver.threads``: the
    Simulation sets it, so a ``numba.set_num_threads`` before making it
    would be undone (it was, until 2026-12-22: the two-thread column ran on
    one thread).
    """
    import dataclasses

    import numba
    pr = dataclasses.replace(pr, solver=dataclasses.replace(pr.solver, threads=threads))
    try:
        sim = reference.make_simulation(sp, lc, pr)
        if numba.get_num_threads() != threads:
            raise RuntimeError(f"the reference runs on {numba.get_num_threads()} threads, "
                               f"not {threads}")
        sim.advance(2)                       # numba kernels loaded/compiled
        t0 = time.perf_counter()
        sim.advance(steps)
        return time.perf_counter() - t0
    finally:
        numba.set_num_threads(1)


def time_threads(sim, steps, pairs):
    """Wall times of ``steps`` steps on one and on two numba threads, ``pairs`` times, interleaved.

    The two thread counts alternate which goes first (1, 2, 2, 1, 1, 2, ...):
    on a shared machine a slow spell then slows both alike, and the ratio of
    each pair is a figure of the solver, not of the spell (single runs of
    the same command gave 1.42-1.88x at 10^5 in one day). Returns
    ({threads: median wall time and particle-steps/s, with every run's wall
    and CPU time (a CPU time under twice the wall time on two threads: a
    thread was off its core)},
    [one-thread time / two-thread time of each pair]); no pairs where numba
    has only one thread.
    """
    import numba
    counts = [1, 2] if numba.config.NUMBA_NUM_THREADS >= 2 else [1]
    runs = {t: [] for t in counts}
    cpu = {t: [] for t in counts}
    for threads in counts:
        numba.set_num_threads(threads)
        sim.advance(2)                 # kernels loaded (compiled on a first run)
    for k in range(max(pairs, 1)):
        for threads in (counts if k % 2 == 0 else counts[::-1]):
            numba.set_num_threads(threads)
            c0, t0 = time.process_time(), time.perf_counter()
            sim.advance(steps)
            runs[threads].append(time.perf_counter() - t0)
            cpu[threads].append(time.process_time() - c0)
            if numba.get_num_threads() != threads:
                raise RuntimeError(f"stepped on {numba.get_num_threads()} threads, not {threads}")
    numba.set_num_threads(1)
    out = {}
    for threads, walls in runs.items():
        wall = float(np.median(walls))
        out[str(threads)] = {"wall_s": wall, "particle_steps_per_s": sim.n * steps / wall,
                             "wall_s_runs": walls, "cpu_s_runs": cpu[threads]}
    ratios = [a / b for a, b in zip(runs[1], runs[2])] if 2 in runs else []
    return out, ratios


def time_reference_pairs(sp, lc, pr, steps, pairs):
    """(one-thread wall time, the two-thread figures) of :func:`time_threads` on a new Simulation."""
    runs, ratios = time_threads(reference.make_simulation(sp, lc, pr), steps, pairs)
    t2 = runs["2"]["wall_s"]
    return runs["1"]["wall_s"], {
        "reference_2_threads_particle_steps_per_s": len(sp.particles) * steps / t2,
        "reference_2_threads_loop_s": t2, "speedup_2_threads": float(np.median(ratios)),
        "speedup_2_threads_pairs": ratios}


def time_yade(sp, lc, pr, steps, run_dir):
    yade.write(sp, lc, pr, run_dir)
    return run_written(yade.ENGINE, run_dir).status.loop_wall_time_s


def time_liggghts(sp, lc, pr, steps, run_dir, ranks=1):
    eng = liggghts.ENGINE.configured(ranks=ranks)
    eng.write(sp, lc, pr, run_dir)
    return run_written(eng, run_dir).status.loop_wall_time_s


def time_liggghts_plain(run_dir, steps):
    """deck.in + ``run steps`` in the liggghts binary (no driver): its own loop time."""
    import re
    import subprocess
    deck = Path(run_dir) / "bare.in"
    deck.write_text(f"include deck.in\nrun {steps}\n")
    out = subprocess.run(["liggghts", "-in", "bare.in", "-log", "none"], cwd=run_dir,
                         capture_output=True, text=True, check=True).stdout
    return float(re.search(r"Loop time of ([0-9.eE+-]+)", out).group(1))


def liggghts_mpi(n, steps, output):
    """One process against ``mpirun -np 2`` on an ``n``-particle lattice, with the driver."""
    cells = (max(2, round((n / 4 / 2) ** (1 / 3))),) * 2 + (2 * max(2, round((n / 4 / 2) ** (1 / 3))),)
    sp = lattice_specimen(cells)
    lc = uniaxial_compression(sp, section(steps))
    pr = params(sp, {"mode": "every", "interval": 1, "near_fraction": 0.9})
    N = len(sp.particles)
    t1 = time_liggghts(sp, lc, pr, steps, Path(output) / f"liggghts_{n}_np1")
    t2 = time_liggghts(sp, lc, pr, steps, Path(output) / f"liggghts_{n}_np2", ranks=2)
    return {"n_particles": N, "n_bonds": len(sp.bonds), "np1_loop_s": t1, "np2_loop_s": t2,
            "np1_particle_steps_per_s": N * steps / t1, "np2_particle_steps_per_s": N * steps / t2,
            "speedup_np2": t1 / t2}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 5000, 20000, 100000])
    ap.add_argument("--steps", type=int, default=200)
    ap.add_argument("--mpi-size", type=int, default=None,
                    help="also LIGGGHTS on this many particles, one process against mpirun -np 2")
    ap.add_argument("--no-yade", action="store_true", help="leave YADE out (it is the slowest)")
    ap.add_argument("--pairs", type=int, default=3,
                    help="interleaved (one, two threads) timings of the reference, break check on")
    ap.add_argument("-o", "--output", default="runs/bench_engines")
    args = ap.parse_args(argv)
    out = {"steps": args.steps, "threads": 1, "reference_threads_also": 2,
           "machine_cpus": os.cpu_count(), "load_average_at_start": os.getloadavg(),
           "sizes": {}}
    settings = {"off": {"mode": "none", "interval": 1, "near_fraction": 0.9},
                "every_1": {"mode": "every", "interval": 1, "near_fraction": 0.9},
                "adaptive_10": {"mode": "adaptive", "interval": 10, "near_fraction": 0.9}}
    for n in args.sizes:
        cells = CELLS.get(n) or (max(2, round((n / 4) ** (1 / 3))),) * 3
        sp = lattice_specimen(cells)
        lc = uniaxial_compression(sp, section(args.steps))
        row = {"n_particles": len(sp.particles), "n_bonds": len(sp.bonds)}
        N = len(sp.particles)
        for name, bc in settings.items():
            pr = params(sp, bc)
            ref_bc = dict(bc, mode="every") if bc["mode"] == "adaptive" else bc
            two = {}                    # the two-thread figures, with the check every step
            if name == "adaptive_10":
                t_ref = None            # the reference checks at a fixed period only
            elif name == "every_1" and TWO_THREADS:
                t_ref, two = time_reference_pairs(sp, lc, params(sp, ref_bc), args.steps,
                                                  args.pairs)
            else:
                t_ref = time_reference(sp, lc, params(sp, ref_bc), args.steps)
            r = dict(two)
            if not args.no_yade:
                t_y = time_yade(sp, lc, pr, args.steps, Path(args.output) / f"yade_{n}_{name}")
                r.update(yade_particle_steps_per_s=N * args.steps / t_y, yade_loop_s=t_y)
            if name != "adaptive_10":     # the driver's own check is adaptive already
                rd = Path(args.output) / f"liggghts_{n}_{name}"
                t_l = time_liggghts(sp, lc, pr, args.steps, rd)
                r.update(liggghts_particle_steps_per_s=N * args.steps / t_l, liggghts_loop_s=t_l)
                if name == "off":
                    t_p = time_liggghts_plain(rd, args.steps)
                    r.update(liggghts_plain_particle_steps_per_s=N * args.steps / t_p,
                             liggghts_plain_loop_s=t_p)
            if t_ref is not None:
                r["reference_particle_steps_per_s"] = N * args.steps / t_ref
                r["reference_loop_s"] = t_ref
                if "yade_loop_s" in r:
                    r["ratio_reference_over_yade"] = r["yade_loop_s"] / t_ref
                if "liggghts_loop_s" in r:
                    r["ratio_reference_over_liggghts"] = r["liggghts_loop_s"] / t_ref
            row[name] = r
            print(f"{N} particles, breakage {name}: {json.dumps(r)}", file=sys.stderr)
        if not args.no_yade:
            off = row["off"]["yade_loop_s"]
            row["yade_break_check_cost_every_1"] = row["every_1"]["yade_loop_s"] / off - 1
            row["yade_break_check_cost_adaptive_10"] = row["adaptive_10"]["yade_loop_s"] / off - 1
        row["liggghts_break_check_cost_every_1"] = (row["every_1"]["liggghts_loop_s"]
                                                    / row["off"]["liggghts_loop_s"] - 1)
        row["reference_break_check_cost_every_1"] = (row["every_1"]["reference_loop_s"]
                                                     / row["off"]["reference_loop_s"] - 1)
        out["sizes"][str(n)] = row
    if args.mpi_size:
        out["liggghts_mpi"] = liggghts_mpi(args.mpi_size, args.steps, args.output)
        print(f"LIGGGHTS MPI: {json.dumps(out['liggghts_mpi'])}", file=sys.stderr)
    print(json.dumps(out, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
