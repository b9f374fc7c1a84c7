"""Where one step of the reference solver goes, part by part, and what switching a part off saves.

Issue 14 ("model only what a scene requires"): a scene that does not use a
feature should not pay for it. Two views, both on one thread
(``NUMBA_NUM_THREADS=1``, set here unless given), both timed in the
process's CPU time (not counting what the scheduler gives to other
processes), the fastest of several interleaved rounds kept: on a shared
machine a round can only be slowed down, and interleaving spreads a slow
spell over all items alike. Even so, differences below ~10 % are noise on a
loaded machine (compare ``full`` with ``full_again`` in part 2).

1. **Kernel level.** Each numba kernel that one step of
   :func:`geodem.solver.simulation._advance` calls is timed alone, in a
   compiled loop (no Python dispatch counted), on the state of a specimen in
   its elastic phase (frame moving, no bond broken): bond forces
   (``gather.bond_forces`` without its check), the break check of Eq. 6-8
   fused into that pass (with ``alpha = 0``, less the pass alone; the same
   with the scene's progressive failure, the difference being the
   progressive bookkeeping in the pass, which reads each bond's damaged
   strengths, taken once per chunk and after each break by
   ``forces.damaged_strengths``: that refresh is amortised over a chunk;
   ``break_bonds``' own pass, which runs only in a
   step where some bond is at its strength, is reported beside), the
   particle force gather
   (``particle_forces``, split into its bond gather and its loop over the
   neighbour list, which holds the unbonded pairs only), the plates
   (``wall_contacts``, ``integrate_walls``), the integrator, the stability
   scan (every ``check_interval`` steps), the drift check (once per
   chunk) and the neighbour-list rebuild amortised over the steps between
   two rebuilds. Each specimen is loaded by glued end layers (the example)
   and by seated platens (``test.frame = "platens"``). The shared runtime
   loop's history row (:meth:`geodem.runtime.loop.Loop.record`) and one VTK
   snapshot are timed as the engine calls them. All in ns per
   particle-step; the sum of the step's parts is set against the measured
   whole step (``Simulation.advance``, in one call and in chunks of
   ``record_interval`` as the loop calls it), so that what no kernel
   accounts for (the dispatch of ``_advance`` with its ~60 arrays, Python
   between chunks, kernels evicting each other's data from the caches) is
   visible. Specimens: the granite UCS example as
   ``tests/engines/test_yade_agreement.py`` builds it (``examples/granite_ucs.toml``,
   1000 particles; packed once, then cached under ``-o``) and a larger one,
   a bonded FCC lattice (:mod:`geodem.construct.lattice`, 4800 particles,
   bond coordination 12, no clusters, built in milliseconds) or, with
   ``--large granite``, the example packed with ``--large-n`` particles
   (5000: over 2 min on a loaded 2-core machine; cached).

2. **Toggle level.** Whole runs of a fixed number of loading steps of the
   1000-particle example through the reference engine (``write`` +
   ``execute``: the shared loop, CSV rows, VTK, final state), no settle
   phase, with one feature switched off (for plates: on) at a time: break
   check once (at the first loading step, see :func:`toggle_configs`) vs
   every step, progressive ``alpha`` 0 vs 1.5, clusters off vs on (the same
   packing bonded again without clusters), seated platens vs glued end
   layers, ``record_interval`` = the whole run vs the example's 100,
   ``vtk_strains`` empty (and no VTK at all) vs four snapshots, and all of
   them off together. Each configuration is run ``--repeats`` times,
   interleaved, after a warm-up round; the median is kept.

Prints one JSON object; ``--plot PNG`` also draws the two tables as bars.

    python benchmarks/profile.py [--steps 1000] [--repeats 8] [--rounds 15]
                                 [--large lattice|granite|none] [--no-toggles]
                                 [--plot runs/bench_profile/profile.png] [-o runs/bench_profile]
"""
import argparse
import dataclasses
import json
import math
import os
import shutil
import sys
import time
from pathlib import Path

# This file's name is a standard module's (cProfile imports ``profile``): run
# as a script, its folder heads sys.path and would shadow it for every import.
# The checkout this file is in goes first instead: a profile of this tree's
# solver, not of whichever geodem is installed (an editable install may
# point at another worktree).
_HERE = Path(__file__).resolve().parent
sys.path[:] = [str(_HERE.parent)] + [q for q in sys.path if Path(q or ".").resolve() != _HERE]
os.environ.setdefault("NUMBA_NUM_THREADS", "1")

import numba as nb  # noqa: E402  (after the thread count is fixed)
import numpy as np  # noqa: E402

from geodem.engines import reference  # noqa: E402
from geodem.scene import compile as scene_compile  # noqa: E402
from geodem.runtime import contract, loop  # noqa: E402
from geodem.solver import forces, gather, integrate, simulation, wall_forces  # noqa: E402
from geodem.solver.state import Control  # noqa: E402
from geodem.solver.twins import one_thread  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
EXAMPLES = ROOT / "examples"
EXAMPLE = "granite_ucs.toml"
#: ~4800 particles, as benchmarks/engines.py's 5000-particle lattice.
LATTICE_CELLS = (10, 10, 12)
#: CPU seconds one timing of a kernel aims at (several calls in a compiled
#: loop): short, so that many interleaved rounds fit and the fastest of them
#: has missed the machine's slow spells.
TARGET_S = 0.02


# -- compiled loops: each kernel called ``reps`` times from numba, as _advance calls it ------

@nb.njit
def _rep_bond_forces(p, b, law, check, virial, serial, reps):
    # the count is used: a serial kernel inlined here would otherwise lose its check
    n = 0
    for _ in range(reps):
        n += gather.bond_forces(p, b, law, check, virial, serial)
    return n


@nb.njit
def _rep_break(p, b, log, law, reps):
    for _ in range(reps):
        forces.break_bonds(p, b, log, law, 0)


@nb.njit
def _rep_strengths(b, law, reps):
    for _ in range(reps):
        forces.damaged_strengths(b, law)


@nb.njit
def _rep_particle_forces(p, b, nl, law, stats, virial, serial, reps):
    for _ in range(reps):
        gather.particle_forces(p, b, nl, law, stats, virial, serial)


@nb.njit
def _rep_wall_contacts(p, walls, nl, law, stats, reps):
    for _ in range(reps):
        wall_forces.wall_contacts(p, walls, nl, law, stats)


@nb.njit
def _rep_leapfrog(p, nl, law, dt, serial, reps):
    s = 0.0
    for _ in range(reps):
        s += integrate.leapfrog(p, nl, law, dt, serial)
    return s


@nb.njit
def _rep_integrate_walls(walls, law, dt, reps):
    s = 0.0
    for _ in range(reps):
        s += integrate.integrate_walls(walls, law, dt)
    return s


@nb.njit
def _rep_stability(pos, vel, radius, max_overlap, dt, reps):
    s = 0.0
    for _ in range(reps):
        bad, mo, mv = integrate.stability_scan(pos, vel, radius, max_overlap, dt)
        s += mo + mv + bad
    return s


@nb.njit
def _rep_moved(pos, pos_ref, radius, radius_ref, reps):
    s = 0.0
    for _ in range(reps):
        d2, dr = integrate.moved_since_rebuild(pos, pos_ref, radius, radius_ref)
        s += d2 + dr
    return s


@nb.njit
def _rep_step(s, walls, law, break_every, virial, serial, dt, reps):
    """The kernels of one step of ``_advance``, in its order, without its control.

    With ``dt = 0``, against the sum of the kernels timed alone: what they
    cost each other (data one evicts from the caches that the next reads
    again). With the specimen's time step (on a twin: nothing rebuilds its
    neighbour list here), against ``dt = 0``: what the kernels timed on a
    state that does not move cannot show, branches on data that changes
    from step to step (a state at rest repeats one pattern, which the
    branch predictor learns; the break check's sign tests cost 10 ns a
    particle that way, unseen).
    """
    p, b, nl, stats = s.particles, s.bonds, s.neighbours, s.stats
    m = 0.0
    for k in range(reps):
        check = break_every > 0 and k % break_every == 0
        if b.i.shape[0] > 0 and gather.bond_forces(p, b, law, check, virial, serial) > 0:
            forces.break_bonds(p, b, s.breaks, law, 0)
        gather.particle_forces(p, b, nl, law, stats, virial, serial)
        if walls.kind.shape[0] > 0:
            wall_forces.wall_contacts(p, walls, nl, law, stats)
        m += integrate.leapfrog(p, nl, law, dt, serial)
        if walls.kind.shape[0] > 0:
            m += integrate.integrate_walls(walls, law, dt)
    return m


def advance_with(sim, steps, **attrs):
    """``sim.advance(steps)`` with some of its attributes changed for the call, then restored.

    The same Simulation (the same arrays at the same addresses) with a
    feature switched off: an A/B comparison free of what two allocations of
    the same state can differ by (up to ~25 % here, alignment, caches).
    """
    old = {k: getattr(sim, k) for k in attrs}
    for k, v in attrs.items():
        setattr(sim, k, v)
    try:
        sim.advance(steps)
    finally:
        for k, v in old.items():
            setattr(sim, k, v)


def skin_steps(sim):
    """Steps between two neighbour rebuilds, extrapolated from the drift since the last one.

    ``_advance`` rebuilds when ``2 max|dx| >= skin`` or ``max|dx| + wall
    travel >= skin``; both grow about linearly in the steps of a steady
    loading. Assumes the only rebuild so far was the constructor's (step 0).
    """
    if sim.n_rebuilds != 1 or sim.step == 0:
        return math.nan
    maxd = float(np.sqrt(((sim.pos - sim.pos_ref) ** 2).sum(axis=1)).max())
    rate_d, rate_w = maxd / sim.step, float(sim.wall_travel[0]) / sim.step
    if rate_d <= 0.0:
        return math.inf
    return min(sim.skin / (2.0 * rate_d), sim.skin / (rate_d + rate_w))


def dispatch(sim):
    """What one :meth:`Simulation.advance` call costs beyond its steps, called as it calls it.

    The same Python (the walls' and the law's tuples, the Control) and one
    ``_advance`` call that runs no step: numba unboxes every array of the
    state on each call.
    """
    walls, law = sim.walls.state(), sim.law()
    clock = np.zeros(1)
    ctl = Control(sim.step, float(sim.dt), sim.break_check_interval, sim.check_interval,
                  sim.max_overlap, float(sim.growth_rate), float(sim.c_hat),
                  bool(sim.count_wall_contacts), False, sim.track_virial,
                  one_thread())
    simulation._advance(sim.state, walls, law, ctl, 0, simulation._NO_FIRE, clock)


class Rounds:
    """Interleaved timings: every item once per round, the fastest round of each kept.

    The clock is the process's CPU time (one numba thread: all of it is the
    work timed), so that the time the scheduler gives to other processes on
    a shared machine is not counted; what sharing still costs (caches,
    memory bandwidth) only ever makes a round slower, hence the fastest.
    Interleaving spreads a slow spell of the machine over all items alike.
    """

    def __init__(self):
        self.items = {}

    def add(self, name, fn, per=1):
        """Time ``fn()``, which does ``per`` units of work (steps, calls)."""
        self.items[name] = (fn, per)

    def add_kernel(self, name, loop_fn, args, per=1):
        """Time one call of the kernel that ``loop_fn(*args, reps)`` calls ``reps`` times.

        ``reps`` is chosen so that one timing lasts about :data:`TARGET_S`;
        the result is divided by ``per`` as well (an amortised part).
        """
        loop_fn(*args, 1)                        # compiles or loads from the cache
        # a first estimate, long enough that the dispatch of loop_fn (tens of
        # us: it unboxes every array of the tuples) does not count
        t = measure(lambda: loop_fn(*args, 64)) / 64
        reps = max(64, int(TARGET_S / max(t, 1e-8)))
        self.add(name, lambda: loop_fn(*args, reps), reps * per)

    def run(self, rounds):
        """{name: CPU seconds per unit}, the fastest of ``rounds`` (after one warm-up round)."""
        best = {name: math.inf for name in self.items}
        for k in range(rounds + 1):
            for name, (fn, per) in self.items.items():
                t = measure(fn) / per
                if k:
                    best[name] = min(best[name], t)
        return best


def measure(fn):
    """CPU seconds of one call of ``fn()``."""
    t = time.process_time()
    fn()
    return time.process_time() - t


# -- specimens -------------------------------------------------------------------------------

def example_scene(overrides=()):
    """The granite UCS example with ``overrides`` (``section.key=value``)."""
    from geodem.scene.schema import load_scene, parse_set
    return load_scene(EXAMPLES / EXAMPLE, parse_set(list(overrides)))


def granite_specimen(n, cache_dir, fresh=False):
    """The example's bonded specimen with ``n`` particles, as test_yade_agreement's _example.

    Packing is deterministic (seeded) but slow, so the specimen is kept in
    ``cache_dir`` and read back on later calls (``fresh``: build again); the
    file name carries a hash of the example, so an edited example is packed
    again. Returns (specimen, build seconds or None when read from the cache).
    """
    import hashlib

    from geodem.construct.specimen import build_specimen
    from geodem.specimen import Specimen
    tag = hashlib.sha1((EXAMPLES / EXAMPLE).read_bytes()).hexdigest()[:10]
    path = Path(cache_dir) / f"specimen_granite_ucs_{n}_{tag}.npz"
    if path.exists() and not fresh:
        return Specimen.load(path), None
    t0 = time.perf_counter()
    sp = build_specimen(example_scene([f"packing.n_particles={n}"]), EXAMPLES)
    took = time.perf_counter() - t0
    path.parent.mkdir(parents=True, exist_ok=True)
    sp.save(path)
    return sp, took


def without_clusters(specimen):
    """The same particles bonded again with ``clusters.enabled = false``.

    The same pairs are bonded (the network does not depend on the
    clusters), all of them breakable and of Eq. 2's stiffness.
    """
    from geodem.construct.specimen import bond_specimen
    from geodem.specimen import Particles
    p = specimen.particles
    parts = Particles(p.pos, p.radius, p.density, np.full(len(p), -1, np.int32))
    return bond_specimen(example_scene(["clusters.enabled=false"]), parts, specimen.geometry,
                         dict(specimen.info))


def loaded(specimen, overrides=()):
    """(load case, params) of the example's scene with ``overrides`` on ``specimen``."""
    from geodem.loadcases import loadcase_from_scene
    scene = example_scene(overrides)
    lc = loadcase_from_scene(scene, specimen)
    return lc, scene_compile.params_from_scene(scene, specimen, lc)


def elastic_simulation(specimen, lc, params, steps=300):
    """A reference Simulation of the load case, ``steps`` into the loading (elastic phase)."""
    sim = reference.make_simulation(specimen, lc, params)
    sim.advance(steps)
    if int(sim.n_log[0]):
        raise RuntimeError(f"{int(sim.n_log[0])} bonds broke in the first {steps} steps: "
                           "not the elastic phase")
    return sim


# -- part 1: kernels ---------------------------------------------------------------------------

def _empty_neighbours(sim):
    """The neighbour list without any entry: ``particle_forces`` is left its bond gather.

    (The list holds no bonded pair: those are reached through the bonds.)
    """
    nl = sim.state.neighbours
    return nl._replace(start=np.zeros(sim.n + 1, np.int64), nbr=np.zeros(0, np.int32))


def recording_loop(specimen, lc, params, sim, run_dir):
    """The shared runtime :class:`~geodem.runtime.loop.Loop` of ``sim``, ready to ``record``.

    Set up as :meth:`Loop.run` sets it up (history and break writers), on a
    written run directory. Returns (loop, close).
    """
    run_dir = Path(run_dir)
    shutil.rmtree(run_dir, ignore_errors=True)
    reference.write(specimen, lc, params, run_dir)
    spec = loop.load_specimen(str(run_dir))
    run = loop.Loop(reference.ReferenceBackend(sim, lc), lc, spec, str(run_dir), "reference")
    run.hist = loop.CsvWriter(str(run_dir / "history.csv"), run.columns)
    run.breaks = loop.BreakLog(str(run_dir / "breaks.csv"), run.b, spec)

    def close():
        run.hist.close()
        run.breaks.out.close()
    return run, close


#: The parts of one step, in the order ``_advance`` runs them; their sum is
#: set against the whole step.
STEP_PARTS = ("bond_forces", "break_check", "progressive_bookkeeping",
              "particle_forces_bond_gather", "particle_forces_contact_loop", "walls",
              "integration", "integrate_walls", "stability_scan_amortised",
              "drift_check_per_chunk_amortised", "strength_refresh_per_chunk_amortised",
              "neighbour_rebuild_amortised")


def _add_step_kernels(r, sim, lc, law, empty, bare, frame):
    """Put each compiled kernel of one step of ``_advance`` into the rounds ``r``."""
    st, walls = sim.state, sim.walls.state()
    p, b, nl, stats = st.particles, st.bonds, st.neighbours, st.stats
    chunk, every = lc.record_interval, max(sim.check_interval, 1)
    vir, ser = sim.track_virial, one_thread()
    r.add_kernel("bond_forces", _rep_bond_forces, (p, b, law, False, vir, ser))
    # the break check of Eq. 6-8 is fused into the bond pass; break_bonds' own
    # pass runs only in a step where a bond is at its strength (timed alone)
    r.add_kernel("bond_forces_and_break_check", _rep_bond_forces,
                 (p, b, law._replace(alpha=0.0), True, vir, ser))
    r.add_kernel("bond_forces_and_break_check_progressive", _rep_bond_forces,
                 (p, b, law, True, vir, ser))
    r.add_kernel("break_bonds_pass", _rep_break, (p, b, st.breaks, law._replace(alpha=0.0)))
    r.add_kernel("break_bonds_pass_progressive", _rep_break, (p, b, st.breaks, law))
    r.add_kernel("particle_forces", _rep_particle_forces, (p, b, nl, law, stats, vir, ser))
    r.add_kernel("particle_forces_bond_gather", _rep_particle_forces,
                 (p, b, empty, law, stats, vir, ser))
    if len(sim.walls):
        r.add_kernel("walls", _rep_wall_contacts, (p, walls, nl, law, stats))
        # dt = 0: the same work, nothing moves
        r.add_kernel("integrate_walls", _rep_integrate_walls, (walls, law, 0.0))
    r.add_kernel("integration", _rep_leapfrog, (p, nl, law, 0.0, ser))
    r.add_kernel("stability_scan_amortised", _rep_stability,
                 (p.pos, p.vel, p.radius, stats.max_overlap, sim.dt), every)
    r.add_kernel("drift_check_per_chunk_amortised", _rep_moved,
                 (p.pos, nl.pos_ref, p.radius, nl.radius_ref), chunk)
    r.add_kernel("strength_refresh_per_chunk_amortised", _rep_strengths, (b, law), chunk)
    if bare is not None:
        sim_b = elastic_simulation(bare, *loaded(bare, [f"test.frame='{frame}'"]))
        sb = sim_b.state
        r.add_kernel("break_bonds_pass_without_clusters", _rep_break,
                     (sb.particles, sb.bonds, sb.breaks, law._replace(alpha=0.0)))


def _kernel_summary(label, frame, sim, lc, t, steps, per_rebuild, rebuilds_measured,
                    has_bare):
    """Part 1's JSON for one specimen and frame from the rounds' timings ``t`` [s]."""
    n, chunk, nl = sim.n, lc.record_interval, sim.state.neighbours
    part = dict(t)
    part["break_check"] = t["bond_forces_and_break_check"] - t["bond_forces"]
    part["progressive_bookkeeping"] = t["bond_forces_and_break_check_progressive"] - \
        t["bond_forces_and_break_check"]
    part["particle_forces_contact_loop"] = t["particle_forces"] - \
        t["particle_forces_bond_gather"]
    part["neighbour_rebuild_amortised"] = t["rebuild"] / per_rebuild
    part.setdefault("walls", 0.0)
    part.setdefault("integrate_walls", 0.0)
    ns = {k: 1e9 * part[k] / n for k in STEP_PARTS}
    total = sum(ns.values())
    whole = 1e9 * t["advance_one_call"] / n
    # in chunks of record_interval, as the shared loop calls it: one
    # dispatch of _advance more per chunk
    chunked = whole + 1e9 * t["advance_dispatch"] / chunk / n
    out = {
        "specimen": label, "frame": frame, "n_particles": n, "n_bonds": int(len(sim.bi)),
        # the timings assume the elastic phase throughout: this stays 0
        "bonds_broken_during_timing": int(sim.n_log[0]),
        "n_breakable_bonds": int(sim.breakable.sum()), "timestep_s": sim.dt,
        "neighbour_entries_per_particle": len(nl.nbr) / n,
        "unbonded_contacts_per_particle": float(sim.contacts.mean()),
        "wall_pairs_per_particle": len(nl.wall_i) / n,
        "ns_per_particle_step": ns,
        "sum_of_parts_ns": total,
        "whole_step_one_call_ns": whole,
        "whole_step_chunked_ns": chunked,
        # the same Simulation with the break check off, or alpha = 0
        "whole_step_break_check_off_ns": 1e9 * t["advance_break_check_off"] / n,
        "whole_step_alpha_0_ns": 1e9 * t["advance_alpha_0"] / n,
        "unaccounted_one_call_ns": whole - total,
        "unaccounted_chunked_ns": chunked - total,
        "chunk_steps": chunk, "whole_step_timing_steps": steps,
        # the parts' sum without the amortised ones, run back to back
        "kernels_in_sequence_ns": 1e9 * t["kernels_in_sequence"] / n,
        # the same with the time step: the specimen moves (see _rep_step)
        "kernels_in_sequence_moving_ns": 1e9 * t["kernels_in_sequence_moving"] / n,
        "advance_call_overhead_us": 1e6 * t["advance_dispatch"],
        "rebuild_us": 1e6 * t["rebuild"],
        "steps_per_rebuild": per_rebuild, "steps_per_rebuild_measured": rebuilds_measured,
        "particle_forces_ns": 1e9 * t["particle_forces"] / n,
        "record_us_per_row": 1e6 * t["record_row"],
        "record_amortised_ns": 1e9 * t["record_row"] / chunk / n,
        "vtk_ms_per_snapshot": 1e3 * t["vtk_snapshot"],
        # break_bonds' own pass, run only in a step where a bond is at its strength
        "break_bonds_pass_ns": 1e9 * t["break_bonds_pass"] / n,
        "break_bonds_pass_progressive_ns": 1e9 * t["break_bonds_pass_progressive"] / n,
    }
    if has_bare:
        out["break_bonds_pass_without_clusters_ns"] = \
            1e9 * t["break_bonds_pass_without_clusters"] / n
    return out


def kernel_profile(label, specimen, frame, rounds, steps, scratch, bare=None):
    """Part 1 for one specimen and loading frame: ns per particle-step of every part.

    ``bare``: the same specimen without clusters, for the break check's cost
    when every bond is breakable.
    """
    lc, pr = loaded(specimen, [f"test.frame='{frame}'"])
    sim = elastic_simulation(specimen, lc, pr)
    st, law, walls = sim.state, sim.law(), sim.walls.state()
    r = Rounds()
    _add_step_kernels(r, sim, lc, law, _empty_neighbours(sim), bare, frame)
    # timed on a twin: a rebuild resets the drift reference, and the steps
    # timed here should see the rebuilds they would see anyway
    twin = elastic_simulation(specimen, lc, pr)
    r.add("rebuild", twin.rebuild)
    if not steps:
        # about 5 TARGET_S a timing: long against a dispatch, short enough
        # for many rounds
        steps = max(20, int(5 * TARGET_S / max(measure(lambda: twin.advance(20)) / 20, 1e-7)))
    r.add("advance_one_call", lambda: sim.advance(steps), steps)
    r.add("advance_break_check_off", lambda: advance_with(sim, steps, break_check_interval=0),
          steps)
    r.add("advance_alpha_0", lambda: advance_with(sim, steps, alpha=0.0), steps)
    vir, ser = sim.track_virial, one_thread()
    r.add_kernel("kernels_in_sequence", _rep_step,
                 (st, walls, law, sim.break_check_interval, vir, ser, 0.0))
    mover = elastic_simulation(specimen, lc, pr)
    r.add_kernel("kernels_in_sequence_moving", _rep_step,
                 (mover.state, mover.walls.state(), law, sim.break_check_interval, vir, ser,
                  sim.dt))
    r.add("advance_dispatch", lambda: [dispatch(sim) for _ in range(100)], 100)
    run, close = recording_loop(specimen, lc, pr, sim, Path(scratch) / f"record_{label}")
    r.add("record_row", lambda: [run.record(run.probe.strain()) for _ in range(10)], 10)
    cluster = specimen.particles.cluster
    r.add("vtk_snapshot", lambda: reference.write_state_vtk(run.run_dir, "probe", sim, cluster))
    s0, r0 = sim.step, sim.n_rebuilds
    try:
        t = r.run(rounds)
    finally:
        close()
    rebuilds = sim.n_rebuilds - r0
    per_rebuild = (sim.step - s0) / rebuilds if rebuilds > 0 else skin_steps(sim)
    return _kernel_summary(label, frame, sim, lc, t, steps, per_rebuild, rebuilds > 0,
                           bare is not None)


# -- part 2: whole runs with one feature off -------------------------------------------------

def toggle_configs(steps, vtk_strains):
    """name -> (scene overrides, params changes, clusters, execute(vtk=...)).

    ``full`` is the example as it is (loading only: no settle phase, a fixed
    step budget that no stop rule cuts short).
    """
    fixed = ["test.settle_steps=0", f"test.max_steps={steps}", "test.stop='max_strain'",
             "test.max_strain=1.0"]
    vtk = "test.vtk_strains=[" + ", ".join(f"{e:.3e}" for e in vtk_strains) + "]"
    full = fixed + [vtk]
    # "Never" is one check at the first loading step (interval > steps):
    # params' mode "none" runs, but the reference backend's break_checks()
    # then divides by the interval 0 when it writes status.json.
    none = {"break_check": {"interval": steps + 1}}
    return {
        "full": (full, {}, True, True),
        # the same run again: its difference from "full" is the noise floor
        "full_again": (full, {}, True, True),
        "break_check_once": (full, none, True, True),
        "progressive_alpha_0": (full + ["progressive.alpha=0.0"], {}, True, True),
        "clusters_off": (full, {}, False, True),
        "platens_instead_of_glued": (full + ["test.frame='platens'"], {}, True, True),
        "record_once": (full + [f"test.record_interval={steps}"], {}, True, True),
        "vtk_strains_empty": (fixed + ["test.vtk_strains=[]"], {}, True, True),
        "no_vtk_at_all": (fixed + ["test.vtk_strains=[]"], {}, True, False),
        "all_off": (fixed + ["test.vtk_strains=[]", "progressive.alpha=0.0",
                             f"test.record_interval={steps}"], none, False, False),
    }


def _with(params, changes):
    """``params`` with the fields of its sub-records in ``changes`` replaced."""
    return dataclasses.replace(params, **{k: dataclasses.replace(getattr(params, k), **v)
                                          for k, v in changes.items()})


def _snapshots(run_dir, sign, vtk_strains, vtk):
    """VTK snapshots the run wrote: the ``vtk_strains`` its rows reached, and the final one.

    Counted from history.csv, not from the files: strains this small share
    one file name (the engine names a snapshot by the strain to 5 decimals).
    """
    import csv
    with open(Path(run_dir) / "history.csv") as fh:
        rows = list(csv.DictReader(fh))
    reached = sign * float(rows[-1]["axial_strain"]) if rows else 0.0
    return (sum(e <= reached for e in vtk_strains) + 1) if vtk else 0, len(rows)


def toggle_profile(specimen, steps, repeats, scratch):
    """Part 2: CPU and loop wall time per loading step of whole reference runs.

    Each configuration is written and executed by the reference engine
    ``repeats`` times, interleaved, after one warm-up round.
    ``cpu_us_per_step`` is the median CPU time of the whole ``execute``
    (set-up, loop, final VTK and state) over the steps: every run allocates
    its state afresh, and two allocations of one state differed by up to
    ~25 % here, so the fastest run is luck. ``loop_wall_us_per_step_fastest``
    is the loop's own wall time (``status.json``), which a loaded machine
    inflates.
    """
    lc0, pr0 = loaded(specimen)
    # four snapshots inside the strain the run reaches at the nominal rate
    reach = lc0.strain_rate_per_s * pr0.timestep_s * steps
    vtk_strains = [reach * f for f in (0.2, 0.4, 0.6, 0.8)]
    configs = toggle_configs(steps, vtk_strains)
    bare = without_clusters(specimen)
    prepared = {}
    for name, (over, changes, clusters, _) in configs.items():
        sp = specimen if clusters else bare
        lc, pr = loaded(sp, over)
        prepared[name] = (sp, lc, _with(pr, changes))
    results = {name: {"loop_s": math.inf, "cpu_s": math.inf} for name in configs}
    for rep in range(repeats + 1):             # round 0 warms numba's caches, not kept
        for name, (sp, lc, pr) in prepared.items():
            vtk = configs[name][3]
            run_dir = Path(scratch) / "toggles" / name
            shutil.rmtree(run_dir, ignore_errors=True)
            reference.write(sp, lc, pr, run_dir)
            cpu = measure(lambda: reference.ENGINE.execute(run_dir, vtk=vtk))
            status = json.loads((run_dir / contract.STATUS_FILE).read_text())
            if status["steps"] != steps:
                raise RuntimeError(f"{name}: ran {status['steps']} steps, not {steps}")
            if rep == 0:
                continue
            r = results[name]
            r["loop_s"] = min(r["loop_s"], status["loop_wall_time_s"])
            r["cpu_s"] = min(r["cpu_s"], cpu)
            r.setdefault("runs", []).append(cpu)
            snaps, rows = _snapshots(run_dir, lc.sign, lc.analysis.vtk_strains, vtk)
            r.update(timestep_s=pr.timestep_s, n_bonds=int(len(sp.bonds)),
                     n_breakable_bonds=int(sp.bonds.breakable.sum()),
                     plates=len(lc.plates), vtk_snapshots=snaps, history_rows=rows,
                     break_checks=status["break_checks"])
    n = len(specimen.particles)

    def median_us(name):
        return float(np.median(results[name]["runs"])) * 1e6 / steps

    base_cpu, base_loop = median_us("full"), 1e6 * results["full"]["loop_s"] / steps
    out = {"steps": steps, "repeats": repeats, "n_particles": n, "vtk_strains": vtk_strains,
           "statistic": "median of the runs (each a fresh allocation: the fastest run is "
                        "an outlier of luck, not the cost)", "configs": {}}
    for name, r in results.items():
        cpu = median_us(name)
        wall = 1e6 * r["loop_s"] / steps
        out["configs"][name] = {
            "cpu_us_per_step": cpu, "cpu_ns_per_particle_step": 1e3 * cpu / n,
            "diff_from_full_cpu_us_per_step": cpu - base_cpu,
            "diff_from_full_percent": 100.0 * (cpu - base_cpu) / base_cpu,
            "cpu_us_per_step_fastest": 1e6 * r["cpu_s"] / steps,
            "cpu_us_per_step_runs": sorted(1e6 * c / steps for c in r["runs"]),
            "loop_wall_us_per_step_fastest": wall,
            "diff_from_full_loop_wall_us_per_step_fastest": wall - base_loop,
            # a longer step covers the same strain in fewer steps
            "timestep_over_full": r["timestep_s"] / results["full"]["timestep_s"],
            **{k: v for k, v in r.items() if k not in ("loop_s", "cpu_s", "runs")}}
    return out


# -- output -----------------------------------------------------------------------------------

def plot(path, result):
    """Bars: ns per particle-step of each part (a bar per specimen and frame), and the toggles."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    kern = result["kernels"]
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(14, 6))
    keys = list(STEP_PARTS) + ["record (shared loop)", "unaccounted (chunked)"]
    y = np.arange(len(keys))
    h = 0.8 / len(kern)
    for k, row in enumerate(kern):
        vals = [row["ns_per_particle_step"][q] for q in STEP_PARTS] + \
            [row["record_amortised_ns"], row["unaccounted_chunked_ns"]]
        a1.barh(y + k * h, vals, h,
                label=f"{row['specimen']} ({row['n_particles']}), {row['frame']}: "
                      f"step {row['whole_step_chunked_ns']:.0f} ns")
    a1.set_yticks(y + 0.4 - h / 2, keys)
    a1.invert_yaxis()
    a1.set_xlabel("CPU ns per particle-step (one thread)")
    a1.set_title("one step of _advance, part by part (elastic phase)")
    a1.legend(fontsize=8)
    if "toggles" in result:
        tog = result["toggles"]["configs"]
        names = list(tog)
        vals = [tog[q]["cpu_us_per_step"] for q in names]
        a2.barh(names, vals, color="tab:gray")
        for q, v in zip(names, vals):
            a2.text(v, q, f" {tog[q]['diff_from_full_percent']:+.1f} %", va="center",
                    fontsize=8)
        a2.invert_yaxis()
        a2.set_xlabel("CPU time of execute per step [us]")
        a2.set_title(f"whole reference runs: {result['toggles']['steps']} steps, "
                     f"{result['toggles']['n_particles']} particles")
    fig.tight_layout()
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=1000,
                    help="loading steps of each whole run (part 2)")
    ap.add_argument("--repeats", type=int, default=8,
                    help="runs of each configuration in part 2, the fastest kept")
    ap.add_argument("--kernel-steps", type=int, default=0,
                    help="steps of each whole-step timing (part 1; 0: about 0.1 s of them)")
    ap.add_argument("--rounds", type=int, default=15,
                    help="rounds of part 1's timings, the fastest kept (one warm-up more)")
    ap.add_argument("--large", choices=("lattice", "granite", "none"), default="lattice",
                    help="the larger specimen of part 1: a ~4800-particle FCC lattice, the "
                         "example packed with --large-n particles (slow, cached), or none")
    ap.add_argument("--large-n", type=int, default=5000)
    ap.add_argument("--fresh", action="store_true", help="pack again, ignore the cache")
    ap.add_argument("--no-toggles", action="store_true", help="part 1 only")
    ap.add_argument("--plot", default=None, help="write a bar chart here (PNG)")
    ap.add_argument("-o", "--output", default="runs/bench_profile",
                    help="cache of packed specimens and scratch run directories")
    args = ap.parse_args(argv)
    t_start = time.perf_counter()
    out = {"benchmark": "profile", "threads": nb.get_num_threads(),
           "machine_cpus": os.cpu_count(), "clock": "process CPU time (part 1, part 2 cpu_*)",
           "load_average_at_start": list(os.getloadavg()), "phase_wall_s": {}, "kernels": []}
    phase = out["phase_wall_s"]

    def mark(name, t0):
        phase[name] = time.perf_counter() - t0
        return time.perf_counter()

    t0 = time.perf_counter()
    sp, built = granite_specimen(1000, args.output, args.fresh)
    out["granite_1000_build_s"] = built
    specimens = [("granite_ucs", sp, without_clusters(sp))]
    if args.large == "lattice":
        from geodem.construct.lattice import lattice_specimen
        specimens.append(("fcc_lattice", lattice_specimen(LATTICE_CELLS), None))
    elif args.large == "granite":
        big, built = granite_specimen(args.large_n, args.output, args.fresh)
        out[f"granite_{args.large_n}_build_s"] = built
        specimens.append((f"granite_ucs_{args.large_n}", big, None))
    t0 = mark("specimens", t0)
    for label, s, bare in specimens:
        for frame in ("glued", "platens"):
            out["kernels"].append(kernel_profile(label, s, frame, args.rounds,
                                                 args.kernel_steps, args.output,
                                                 bare if frame == "glued" else None))
        t0 = mark(f"kernels_{label}", t0)
    if not args.no_toggles:
        out["toggles"] = toggle_profile(sp, args.steps, args.repeats, args.output)
        t0 = mark("toggles", t0)
    out["load_average_at_end"] = list(os.getloadavg())
    out["wall_time_s"] = time.perf_counter() - t_start
    print(json.dumps(out, indent=2))
    if args.plot:
        plot(args.plot, out)


if __name__ == "__main__":
    main()
