"""A 10^6-particle bonded specimen built and stepped on the reference solver; its memory.

Issue 14: "a 10^6-particle bonded specimen built and stepped; memory per
particle and per bond". The specimen is the bonded FCC lattice of
``benchmarks/engines.py`` (:mod:`geodem.construct.lattice`: bond coordination
12, so six bonds per particle, twice a rock packing's), loaded in uniaxial
compression in its elastic phase with the break check every step, as in
``engines.py``. A 10^6-particle *packing* is timed by
``benchmarks/packing.py --sizes 1000000``.

Measured, in one process: the wall time of building the lattice and its
bonds, of setting up the Simulation (bond CSR, first neighbour list), and of
``--steps`` steps on one and on two numba threads (two where numba has
them: ``NUMBA_NUM_THREADS=1`` leaves one), ``--pairs`` interleaved pairs
of them, the speed-up being the median of the pairs' ratios; the process's peak
resident memory after each phase (``ru_maxrss``); and the solver's own
arrays, byte by byte, split into what scales with the particles, with the
bonds and with the neighbour list, so that the memory of any other
specimen can be estimated from its counts.

    python benchmarks/million.py [--cells 63 63 63] [--steps 100] [--pairs 3] [-o FILE.json]

Prints one JSON object and writes it to ``-o`` (default
``benchmarks/results/million.json``).
"""
import argparse
import json
import os
import resource
import sys
import time
from pathlib import Path

os.environ.setdefault("NUMBA_NUM_THREADS", str(min(2, os.cpu_count() or 1)))

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

import numpy as np  # noqa: E402

from engines import params, section, time_threads  # noqa: E402  (the same load, settings, timing)


def peak_mib():
    """The process's peak resident memory so far [MiB] (Linux reports KiB)."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def solver_bytes(sim):
    """The solver state's array bytes, by what they scale with.

    Each array of the grouped state (:mod:`geodem.solver.state`) and of the
    Simulation's break log is put with the particles (leading dimension N or
    N + 1), the bonds (M or 2M) or the neighbour list (its ``nbr``); what is
    left (walls, groups) is "other".
    """
    n, m = sim.n, len(sim.bi)
    nnbr = len(sim.state.neighbours.nbr)
    out = {"particles": 0, "bonds": 0, "neighbour_list": 0, "other": 0}
    seen = set()
    groups = list(sim.state) + [sim.walls.state()]
    for g in groups:
        for name, a in zip(g._fields, g):
            if not isinstance(a, np.ndarray) or id(a) in seen:
                continue
            seen.add(id(a))
            lead = a.shape[0] if a.ndim else 0
            if g is sim.state.neighbours and name == "nbr":
                out["neighbour_list"] += a.nbytes
            elif lead in (n, n + 1) and m not in (n, n + 1):
                out["particles"] += a.nbytes
            elif lead in (m, 2 * m):
                out["bonds"] += a.nbytes
            else:
                out["other"] += a.nbytes
    return out, n, m, nnbr


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--cells", type=int, nargs=3, default=[63, 63, 63],
                    help="FCC unit cells (4 particles each); 63^3 gives 1 000 188 particles")
    ap.add_argument("--steps", type=int, default=100)
    ap.add_argument("--pairs", type=int, default=3,
                    help="interleaved (one thread, two threads) timings of --steps steps each")
    ap.add_argument("-o", "--output", default=str(HERE / "results" / "million.json"))
    args = ap.parse_args(argv)

    from geodem.construct.lattice import lattice_specimen
    from geodem.engines import reference
    from geodem.loadcases import uniaxial_compression

    out = {"benchmark": "million", "cells": args.cells, "steps": args.steps,
           "machine_cpus": os.cpu_count(), "load_average_at_start": os.getloadavg(),
           "peak_memory_MiB": {"start": peak_mib()}}
    t0 = time.perf_counter()
    sp = lattice_specimen(tuple(args.cells))
    out["build_lattice_and_bonds_s"] = time.perf_counter() - t0
    out["peak_memory_MiB"]["specimen"] = peak_mib()
    out["n_particles"], out["n_bonds"] = len(sp.particles), len(sp.bonds)

    lc = uniaxial_compression(sp, section(args.steps))
    pr = params(sp, {"mode": "every", "interval": 1, "near_fraction": 0.9})
    t0 = time.perf_counter()
    sim = reference.make_simulation(sp, lc, pr)
    out["simulation_setup_s"] = time.perf_counter() - t0
    out["peak_memory_MiB"]["simulation"] = peak_mib()

    out["stepping"], out["speedup_2_threads_pairs"] = time_threads(sim, args.steps, args.pairs)
    ratios = out["speedup_2_threads_pairs"]
    if ratios:
        out["speedup_2_threads"] = float(np.median(ratios))
        out["speedup_2_threads_range"] = [min(ratios), max(ratios)]
    out["peak_memory_MiB"]["stepped"] = peak_mib()
    out["bonds_broken"] = int(sim.n_log[0])
    if not np.isfinite(sim.pos).all():
        raise SystemExit("non-finite positions: the stepped specimen blew up")

    by, n, m, nnbr = solver_bytes(sim)
    out["solver_bytes"] = by
    out["neighbour_entries_per_particle"] = nnbr / n
    out["solver_bytes_per_particle"] = by["particles"] / n
    out["solver_bytes_per_bond"] = by["bonds"] / m
    # by its type, so that it reads right where the list is empty (the lattice's
    # close pairs are all bonded)
    out["solver_bytes_per_neighbour_entry"] = sim.state.neighbours.nbr.itemsize
    # the whole process (Python and numba, ~90 MiB before anything is built;
    # the specimen and its model arrays; the solver's copies) over the
    # particles, at this bond coordination: meaningful at 10^6, not at 10^3
    out["peak_process_bytes_per_particle"] = out["peak_memory_MiB"]["stepped"] * 2**20 / n
    text = json.dumps(out, indent=2)
    print(text)
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    Path(args.output).write_text(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
