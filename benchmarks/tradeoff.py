#!/usr/bin/env python3
"""Accuracy against cost: what each solver setting buys, measured against a converged reference.

Runs the granite UCS example (``examples/granite_ucs.toml``, loaded to
``test.max_strain = 0.01``: the post-peak curve to 1 %) and the Brazilian
example (``examples/granite_brazilian.toml``, as it is: it stops at the
stress drop) on fixed bonded specimens, one per (test, particle count,
seed), built once from the example (packing time recorded, not counted in
the run cost) and reused by every run through ``specimen.source`` (the
run's own ``[solver]`` and ``[material]`` then change the run, never the
specimen). Each setting changes one thing against the example's baseline
(strain rate, time-step safety factor, damping model and coefficient,
density (mass) scaling), then a few combinations; particle count and the
break-check period of every engine are studies of their own (see
``grid``). Every run is compared with the **converged reference** of the
same specimen (``REFERENCE``: the example at half its strain rate, 5 1/s,
time-step safety 0.2, a break check every step; the study ``check`` runs
it at half that rate, 2.5 1/s, to the stress drop), on:

- ``youngs_modulus_Pa`` (E), ``peak_stress_Pa`` (C0, or T_B), the
  ``crack_initiation_stress_Pa``, ``breakage_strain`` (the metrics'
  ``peak_strain + c / E``: the strain at the peak from the elastic line's
  zero-stress intercept; None for the Brazilian), ``peak_strain`` and
  ``compression_break_fraction`` (bonds broken in compression over all
  broken): relative difference to the reference of the same seed;
- the curve: ``axial_stress_Pa`` of history.csv interpolated at the strains
  ``CURVE_STRAINS`` (0.2 ... 1.0 %), its difference to the reference's
  over the strains both runs reached, normalised by the reference's peak:
  root mean square (``curve_l2``) and largest (``curve_max``). For the UCS
  this is the post-peak curve (peak near 0.34 %); the Brazilian stops at the
  stress drop (peak near 1.1 % platen travel over D), so there it is the
  seating and loading curve;
- the result's ``quasi_static`` flag and ratio, ``status``;
- cost: ``wall_s`` (``time.perf_counter`` around ``run_scene``: loading,
  output and figures; the packing is not in it, the cheap re-bonding of the
  cached specimen is), ``cpu_s`` (CPU time of this process and its engine
  subprocesses over the same span: the cost the ratios and the plot use, as
  a shared machine stretches the wall time), the engine's ``wall_time_s``
  and ``steps``.

Per setting: mean and max of the absolute error over the seeds, and the
mean cost; per (test, size): the seed spread (std and range over the seeds)
at the baseline and the reference, so that an error can be read against
the scatter of the specimens themselves.

Every finished run is one line of ``OUT/runs.jsonl`` keyed by a hash of
the engine and the fully resolved scene, so an interrupted study resumes
where it stopped and two settings that resolve to the same scene (a preset
equal to a grid point) are run once. The script prints one JSON object
(also written to ``--json``) and draws ``--plot``: each setting's error
against its cost (log axis), the seed spread as a band.

    # the committed results (85 runs, 75 min of CPU plus 3 min of packing, one core):
    NUMBA_NUM_THREADS=1 python benchmarks/tradeoff.py --out runs/tradeoff \
        --presets benchmarks/tradeoff_presets.toml \
        --json benchmarks/results/tradeoff.json --plot benchmarks/tradeoff.png
    cp runs/tradeoff/runs.jsonl benchmarks/results/tradeoff_runs.jsonl
    # the same report again from the committed runs, running nothing:
    python benchmarks/tradeoff.py --out runs/tradeoff --report-only \
        --runs benchmarks/results/tradeoff_runs.jsonl --presets benchmarks/tradeoff_presets.toml
    python benchmarks/tradeoff.py --quick --out runs/tradeoff_quick   # smoke test: 200 particles, ~3 min

``--studies`` runs a part of the grid (``ucs``, ``check``, ``brazilian``,
``damping``, ``engines``, ``sizes``, ``extra``, ``optional``), in the order
given; the default is all but ``optional`` (checks left out of the
committed results for the budget); ``--presets`` alone (``--studies``
with no name) runs only the presets and the references they need.
``--presets FILE`` (TOML: one
table per preset of dotted scene keys, e.g. ``[fast] test.strain_rate =
40``) runs each preset as plain scene overrides on seeds 1-3 of both
tests and reports its error and cost beside the accurate preset's. Run it
with ``NUMBA_NUM_THREADS=1``: the costs are one core's (``solver.threads =
1`` is set on every run).
"""
import argparse
import hashlib
import json
import resource
import sys
import time
import tomllib
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

EXAMPLES = {"ucs": ROOT / "examples" / "granite_ucs.toml",
            "brazilian": ROOT / "examples" / "granite_brazilian.toml"}
#: What every run of a test adds to its example: the UCS example loads to
#: 1.2 %, the study to 1 % (the post-peak curve it compares).
PROTOCOL = {"ucs": {"test.max_strain": 0.01}, "brazilian": {}}
#: The converged reference, on top of the example (which has rate 10 1/s,
#: safety 0.2, local damping 0.7, a break check every step).
REFERENCE = {"test.strain_rate": 5.0, "solver.timestep_safety": 0.2,
             "test.break_check_interval": 1}
#: Strains at which the curves are compared.
CURVE_STRAINS = tuple(round(0.001 * k, 4) for k in range(2, 11))
#: Metrics compared with the reference (keys of the result's metrics).
METRICS = ("youngs_modulus_Pa", "peak_stress_Pa", "crack_initiation_stress_Pa",
           "breakage_strain", "peak_strain", "compression_break_fraction")
SHORT = {"youngs_modulus_Pa": "E", "peak_stress_Pa": "C0", "crack_initiation_stress_Pa": "CI",
         "breakage_strain": "breakage_strain", "peak_strain": "peak_strain",
         "compression_break_fraction": "compression_share"}

#: One change at a time from the baseline (the example), then combinations.
DENSITY = 2650.0
ONE_AT_A_TIME = {
    "baseline": {},
    "reference": REFERENCE,
    "rate_20": {"test.strain_rate": 20.0},
    "rate_40": {"test.strain_rate": 40.0},
    "rate_80": {"test.strain_rate": 80.0},
    "rate_100": {"test.strain_rate": 100.0},
    "safety_0.5": {"solver.timestep_safety": 0.5},
    "safety_0.7": {"solver.timestep_safety": 0.7},
    "local_0.5": {"solver.local_damping": 0.5},
    "local_0.9": {"solver.local_damping": 0.9},
    "viscous_0.05": {"solver.damping": "viscous", "solver.viscous_damping": 0.05},
    "viscous_0.2": {"solver.damping": "viscous", "solver.viscous_damping": 0.2},
    "damping_none": {"solver.damping": "none"},
    "density_x10": {"material.density": 10 * DENSITY},
    "density_x100": {"material.density": 100 * DENSITY},
}
COMBINATIONS = {
    "rate_20+safety_0.5": {"test.strain_rate": 20.0, "solver.timestep_safety": 0.5},
    "rate_40+safety_0.5": {"test.strain_rate": 40.0, "solver.timestep_safety": 0.5},
    "rate_20+density_x10": {"test.strain_rate": 20.0, "material.density": 10 * DENSITY},
}
#: Checks of the reference itself: half its rate, and half its rate and time
#: step (to the stress drop only: C0, E, CI and breakage strain, not the
#: post-peak curve).
CHECK = {"rate_2.5": {"test.strain_rate": 2.5, "test.stop": "stress_drop"},
         "rate_2.5+safety_0.1": {"test.strain_rate": 2.5, "solver.timestep_safety": 0.1,
                                 "test.stop": "stress_drop"}}
SETTINGS = {**ONE_AT_A_TIME, **COMBINATIONS, **CHECK}


def case(study, test, n, seed, setting, overrides, engine="reference"):
    return {"study": study, "test": test, "n": n, "seed": seed, "setting": setting,
            "overrides": dict(overrides), "engine": engine}


def grid(quick=False):
    """The cases of every study, in the order they run (cheap and essential first)."""
    if quick:                   # every path once, about 3 minutes
        return {"ucs": [case("ucs", "ucs", 200, 1, s, SETTINGS[s])
                        for s in ("reference", "baseline", "rate_40", "density_x100")],
                "brazilian": [case("brazilian", "brazilian", 200, 1, s, SETTINGS[s])
                              for s in ("reference", "rate_40")],
                "engines": [case("engines", "ucs", 200, 1, f"bci_{k}",
                                 {"test.break_check_interval": k, "test.stop": "stress_drop"}, e)
                            for e, k in (("reference", 1), ("reference", 10), ("liggghts", 10))],
                "sizes": [], "check": [], "damping": [], "extra": [], "optional": []}
    g = {}
    ucs = []
    first = ("reference", "baseline", "rate_20", "rate_40", "rate_80", "rate_100",
             "safety_0.5", "safety_0.7", "density_x10", "density_x100", *COMBINATIONS)
    for s in first:                                     # all seeds of the cheap ones first
        ucs += [case("ucs", "ucs", 1000, seed, s, SETTINGS[s]) for seed in (1, 2, 3)]
    g["ucs"] = ucs
    g["check"] = [case("check", "ucs", 1000, seed, "rate_2.5", CHECK["rate_2.5"])
                  for seed in (1, 2, 3)]
    # Damping changes the post-peak curve, not the cost: two of the four on
    # seeds 1-3, the others on seed 1 (the budget).
    g["damping"] = [case("ucs", "ucs", 1000, seed, s, SETTINGS[s])
                    for s in ("local_0.9", "viscous_0.05") for seed in (1, 2, 3)]
    g["damping"] += [case("ucs", "ucs", 1000, 1, s, SETTINGS[s])
                     for s in ("local_0.5", "viscous_0.2")]
    braz = [case("brazilian", "brazilian", 1000, seed, s, SETTINGS[s])
            for s in ("reference", "baseline") for seed in (1, 2, 3)]
    braz += [case("brazilian", "brazilian", 1000, 1, s, SETTINGS[s])
             for s in ("rate_20", "rate_40", "rate_100", "safety_0.5", "density_x10",
                       "density_x100", "rate_20+safety_0.5", "local_0.9")]
    braz += [case("brazilian", "brazilian", 1000, seed, s, SETTINGS[s])   # candidate presets
             for s in ("safety_0.5", "rate_20+safety_0.5") for seed in (2, 3)]
    g["brazilian"] = braz
    # The break-check period on every engine, 500 particles, seed 1, to the
    # stress drop (C0, E, CI; these engines are several times slower).
    eng = [case("engines", "ucs", 500, 1, "reference", REFERENCE)]
    for e in ("reference", "yade", "liggghts"):
        eng += [case("engines", "ucs", 500, 1, f"bci_{k}",
                     {"test.break_check_interval": k, "test.stop": "stress_drop"}, e)
                for k in (1, 10, 100)]
    g["engines"] = eng
    # Particle count at the baseline (the example's box: finer particles).
    sizes = [case("sizes", "ucs", 500, seed, "baseline", {}) for seed in (1, 2, 3)]
    sizes += [case("sizes", "ucs", 2000, 1, "baseline", {"test.stop": "stress_drop"}),
              case("sizes", "ucs", 4000, 1, "baseline", {"test.stop": "stress_drop"})]
    g["sizes"] = sizes
    g["extra"] = [case("ucs", "ucs", 1000, 1, "damping_none", SETTINGS["damping_none"]),
                  case("check", "brazilian", 1000, 1, "rate_2.5", CHECK["rate_2.5"])]
    # Not run for the committed results (the budget): see the JSON's "not_run".
    g["optional"] = [
        case("check", "ucs", 1000, 1, "rate_2.5+safety_0.1", CHECK["rate_2.5+safety_0.1"]),
        case("brazilian", "brazilian", 1000, 1, "viscous_0.05", SETTINGS["viscous_0.05"])]
    return g


def _value(v):
    return json.dumps(v) if isinstance(v, str) else repr(v)


def _overrides(d):
    return [f"{k}={_value(v)}" for k, v in d.items()]


def specimen_path(out, test, n, seed):
    return Path(out).resolve() / "specimens" / f"{EXAMPLES[test].stem}_n{n}_s{seed}" / "specimen.npz"


def build(out, test, n, seed):
    """The bonded specimen of (test, n, seed), built from the example once; its build time."""
    from geodem.workflows.run import get_specimen
    from geodem.scene.schema import load_scene, parse_set
    path = specimen_path(out, test, n, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    scene = load_scene(EXAMPLES[test], parse_set(
        [f"packing.n_particles={n}", f"run.seed={seed}", "solver.threads=1"]))
    t0 = time.perf_counter()
    sp, cached = get_specimen(scene, EXAMPLES[test].parent, path.parent, progress=False)
    info = path.parent / "build.json"
    if not cached:
        sp.save(path)
        info.write_text(json.dumps({"build_s": round(time.perf_counter() - t0, 2),
                                    "n_particles": len(sp.particles), "n_bonds": len(sp.bonds)}))
    return path, json.loads(info.read_text()) if info.is_file() else {}


def scene_of(out, c):
    from geodem.scene.schema import load_scene, parse_set
    spec = specimen_path(out, c["test"], c["n"], c["seed"])
    ov = {"packing.n_particles": c["n"], "run.seed": c["seed"], "solver.threads": 1,
          "specimen.source": str(spec), **PROTOCOL[c["test"]], **c["overrides"]}
    return load_scene(EXAMPLES[c["test"]], parse_set(_overrides(ov)))


def run_key(out, c):
    """Hash of the engine and the resolved scene, with OUT's path taken out (so that a
    runs.jsonl can be read again from another directory)."""
    from geodem.scene.schema import dump_scene
    text = dump_scene(scene_of(out, c)).replace(str(Path(out).resolve()), "OUT")
    # A preset's name is no setting: the values it set are in the text (the
    # runs of runs.jsonl predate the examples naming a preset).
    text = "".join(line for line in text.splitlines(keepends=True)
                   if not line.startswith("accuracy ="))
    return hashlib.sha256((c["engine"] + "\n" + text).encode()).hexdigest()[:16]


def curve_at(run_dir, strains=CURVE_STRAINS):
    """Stress of history.csv at ``strains`` (None beyond the last row)."""
    import pandas as pd
    h = pd.read_csv(Path(run_dir) / "history.csv")
    e, s = h["axial_strain"].to_numpy(), h["axial_stress_Pa"].to_numpy()
    return [float(np.interp(x, e, s)) if e[0] <= x <= e[-1] else None for x in strains]


def _cpu():
    """CPU seconds of this process and of its finished children (YADE, the LIGGGHTS driver)."""
    own = resource.getrusage(resource.RUSAGE_SELF)
    kids = resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def run_case(out, c, key):
    from geodem.workflows.run import run_scene
    scene = scene_of(out, c)
    run_dir = Path(out) / "runs" / f"{c['test']}_n{c['n']}_s{c['seed']}_{c['engine']}_{c['setting']}"
    rec = {"key": key, **c}
    t0, c0 = time.perf_counter(), _cpu()
    try:
        _, m = run_scene(scene, EXAMPLES[c["test"]].parent, run_dir, engine=c["engine"],
                         progress=False)
    except Exception as exc:        # an unstable or failed run is a result too
        rec.update(status=f"error: {type(exc).__name__}: {str(exc).splitlines()[0][:300]}",
                   wall_s=round(time.perf_counter() - t0, 2), cpu_s=round(_cpu() - c0, 2))
        return rec
    rec["wall_s"] = round(time.perf_counter() - t0, 2)
    rec["cpu_s"] = round(_cpu() - c0, 2)
    q = m.get("quasi_static") or {}
    rec.update({k: m.get(k) for k in METRICS})
    rec.update(status=m.get("status"), quasi_static=q.get("ok"),
               kinetic_over_work_before_peak=q.get("kinetic_over_work_before_peak"),
               engine_wall_s=m.get("wall_time_s"), steps=m.get("steps"),
               timestep_s=m.get("timestep_s"), final_strain=m.get("final_strain"),
               stop_reason=m.get("stop_reason"), run_dir=str(run_dir),
               curve=curve_at(run_dir))
    return rec


def load_records(path):
    recs = {}
    if Path(path).is_file():
        for line in Path(path).read_text().splitlines():
            if line.strip():
                r = json.loads(line)
                recs[r["key"]] = r
    return recs


def warm_up(out, c, log=sys.stderr):
    """Compile and load the solver's kernels (and the figure code) before any run is timed:
    the first run of a process would otherwise carry ~10 s of numba start-up."""
    import dataclasses
    from geodem.workflows.run import run_scene
    scene = scene_of(out, c)
    scene = scene.replace(test=dataclasses.replace(
        scene.test, max_steps=scene.test.settle_steps + 2 * scene.test.record_interval))
    t0 = time.perf_counter()
    try:
        run_scene(scene, EXAMPLES[c["test"]].parent, Path(out) / "warmup", progress=False)
    except Exception as exc:
        print(f"[tradeoff] warm-up: {type(exc).__name__}: {exc}", file=log)
    print(f"[tradeoff] warm-up {time.perf_counter() - t0:.1f} s (not counted)", file=log, flush=True)


def execute(out, cases, jsonl, log=sys.stderr):
    """Run the cases not yet in ``jsonl``; return {key: record} of all of them."""
    recs = load_records(jsonl)
    builds = {}
    warm = False
    for c in cases:
        sk = (c["test"], c["n"], c["seed"])
        if sk not in builds:
            builds[sk] = build(out, *sk)[1]
        key = run_key(out, c)
        c["key"] = key
        if key in recs:
            continue
        if not warm:
            warm_up(out, {**c, "engine": "reference"}, log)
            warm = True
        print(f"[tradeoff] {c['study']}: {c['test']} n={c['n']} seed={c['seed']} "
              f"{c['engine']} {c['setting']} ...", file=log, flush=True)
        r = run_case(out, c, key)
        print(f"[tradeoff]   {r['status']} wall {r['wall_s']} s, cpu {r['cpu_s']} s", file=log,
              flush=True)
        recs[key] = r
        with open(jsonl, "a") as f:
            f.write(json.dumps(r) + "\n")
    return recs, builds


# ---------------------------------------------------------------- evaluation

def _rel(x, ref):
    if x is None or ref is None or ref == 0:
        return None
    return (x - ref) / abs(ref)


def curve_error(r, ref):
    """RMS and largest difference of the curves over the strains both reached, over ref's peak."""
    a, b, pk = r.get("curve"), ref.get("curve"), ref.get("peak_stress_Pa")
    if not a or not b or not pk:
        return None, None, 0
    d = [x - y for x, y in zip(a, b) if x is not None and y is not None]
    if not d:
        return None, None, 0
    d = np.asarray(d) / pk
    return float(np.sqrt(np.mean(d ** 2))), float(np.abs(d).max()), len(d)


def errors(r, ref):
    e = {SHORT[k]: _rel(r.get(k), ref.get(k)) for k in METRICS}
    e["curve_l2"], e["curve_max"], e["curve_points"] = curve_error(r, ref)
    return e


def _stats(vals):
    v = [abs(x) for x in vals if x is not None]
    if not v:
        return None
    s = [x for x in vals if x is not None]
    return {"mean_abs": float(np.mean(v)), "max_abs": float(np.max(v)),
            "mean_signed": float(np.mean(s)), "n": len(v)}


def _ok(r):
    return r is not None and r.get("status") == "ok"


def aggregate(cases, recs):
    """One row per (study, test, n, engine, setting): errors over seeds, cost."""
    by = {}
    refs = {}
    same_setting = {}       # the reference engine's run of the same setting (engine study)
    for c in cases:
        r = recs.get(c.get("key"))
        if r is None:
            continue
        if c["setting"] == "reference" and c["engine"] == "reference":
            refs[(c["test"], c["n"], c["seed"])] = r
        if c["engine"] == "reference":
            same_setting[(c["study"], c["test"], c["n"], c["seed"], c["setting"])] = r
        by.setdefault((c["study"], c["test"], c["n"], c["engine"], c["setting"]), []).append((c, r))
    rows = []
    for (study, test, n, engine, setting), items in by.items():
        per_seed, walls, cpus, ref_walls, steps = [], [], [], [], []
        for c, r in items:
            ref = refs.get((test, n, c["seed"]))
            row = {"seed": c["seed"], "status": r.get("status"), "quasi_static": r.get("quasi_static"),
                   "wall_s": r.get("wall_s"), "cpu_s": r.get("cpu_s"), "steps": r.get("steps"),
                   **{SHORT[k]: r.get(k) for k in METRICS}}
            if _ok(r) and _ok(ref):
                row["error"] = errors(r, ref)
                ref_walls.append(ref.get("cpu_s"))
            same = same_setting.get((study, test, n, c["seed"], setting))
            if engine != "reference" and _ok(r) and _ok(same):
                row["error_vs_reference_engine"] = errors(r, same)
            per_seed.append(row)
            walls.append(r.get("wall_s"))
            cpus.append(r.get("cpu_s"))
            steps.append(r.get("steps"))
        errs = [p["error"] for p in per_seed if "error" in p]
        errs_eng = [p["error_vs_reference_engine"] for p in per_seed
                    if "error_vs_reference_engine" in p]
        keys = ("E", "C0", "CI", "breakage_strain", "peak_strain", "compression_share",
                "curve_l2", "curve_max")
        wall = float(np.mean([w for w in walls if w is not None]))
        cpu = [x for x in cpus if x is not None]
        cpu = float(np.mean(cpu)) if cpu else None
        ref_cpu = [x for x in ref_walls if x is not None]
        rows.append({
            "study": study, "test": test, "n_particles": n, "engine": engine, "setting": setting,
            "overrides": items[0][0]["overrides"], "seeds": [c["seed"] for c, _ in items],
            "status": sorted({str(p["status"]) for p in per_seed}),
            "quasi_static_all": all(p["quasi_static"] for p in per_seed),
            "wall_s_mean": wall, "cpu_s_mean": cpu,
            "steps_mean": float(np.mean([s for s in steps if s is not None])) if any(
                s is not None for s in steps) else None,
            "cost_over_reference": cpu / float(np.mean(ref_cpu)) if cpu and ref_cpu else None,
            "error": {k: _stats([e[k] for e in errs]) for k in keys} if errs else None,
            "error_vs_reference_engine": {k: _stats([e[k] for e in errs_eng]) for k in keys}
            if errs_eng else None,
            "per_seed": per_seed})
    return rows, refs


def spread(cases, recs, settings=("baseline", "reference")):
    """Seed-to-seed spread of every metric at the baseline and the reference, per (test, n)."""
    groups = {}
    for c in cases:
        r = recs.get(c.get("key"))
        if c["engine"] == "reference" and c["setting"] in settings and _ok(r):
            groups.setdefault((c["test"], c["n"], c["setting"]), {})[c["seed"]] = r
    out = []
    for (test, n, setting), by_seed in sorted(groups.items()):
        if len(by_seed) < 2:
            continue
        row = {"test": test, "n_particles": n, "setting": setting, "seeds": sorted(by_seed)}
        for k in METRICS:
            v = [r[k] for r in by_seed.values() if r.get(k) is not None]
            if len(v) < 2:
                continue
            m = float(np.mean(v))
            row[SHORT[k]] = {"mean": m, "std": float(np.std(v, ddof=1)), "min": float(min(v)),
                             "max": float(max(v)), "std_over_mean": float(np.std(v, ddof=1) / abs(m)),
                             "range_over_mean": float((max(v) - min(v)) / abs(m))}
        row["wall_s_mean"] = float(np.mean([r["wall_s"] for r in by_seed.values()]))
        row["cpu_s_mean"] = float(np.mean([r.get("cpu_s") or np.nan for r in by_seed.values()]))
        out.append(row)
    return out


def extrapolate(specimens, recs, n_target):
    """Packing time and run cost at ``n_target`` particles from the measured sizes.

    Packing: the power law through the UCS build times of the two largest
    sizes (below ~1000 particles a fixed overhead of a few seconds hides
    the growth). A run:
    the measured CPU time per particle-step of the largest baseline UCS
    run, times n_target, times its steps scaled by (n_target / n)^(1/3)
    (the example's box: the time step shrinks with the particle radius).
    """
    pts = [(s["n_particles"], s["build_s"]) for s in specimens
           if s["test"] == "ucs" and s.get("build_s")]
    sizes = sorted({n for n, _ in pts})
    if len(sizes) < 2:
        return None
    pts = [p for p in pts if p[0] in sizes[-2:]]
    x, y = np.log([p[0] for p in pts]), np.log([p[1] for p in pts])
    slope, icpt = np.polyfit(x, y, 1)
    runs = [r for r in recs.values() if r.get("test") == "ucs" and r.get("setting") == "baseline"
            and r.get("engine") == "reference" and r.get("steps") and r.get("cpu_s")]
    out = {"n_particles": n_target, "packing_exponent": float(slope),
           "packing_s": float(np.exp(icpt) * n_target ** slope),
           "packing_fit_points": sorted(pts)}
    if runs:
        big = max(runs, key=lambda r: r["n"])
        per = big["cpu_s"] / (big["steps"] * big["n"])
        steps = big["steps"] * (n_target / big["n"]) ** (1 / 3)
        out.update(from_run={"n": big["n"], "seed": big["seed"], "stop": big.get("stop_reason"),
                             "final_strain": big.get("final_strain"), "cpu_s": big["cpu_s"],
                             "steps": big["steps"]},
                   cpu_s_per_particle_step=per, run_cpu_s_same_strain=per * n_target * steps)
        if big.get("final_strain"):
            settle = 5000               # the examples' test.settle_steps
            to1 = (settle + (big["steps"] - settle) * 0.01 / big["final_strain"]) * (
                n_target / big["n"]) ** (1 / 3)
            out["run_cpu_s_to_1_percent"] = per * n_target * to1
    return out


# ---------------------------------------------------------------- presets

def read_presets(path):
    """{name: {"section.key": value}} from a TOML file of one table per preset."""
    data = tomllib.loads(Path(path).read_text())
    out = {}
    for name, table in data.items():
        if not isinstance(table, dict):
            continue
        flat = {}
        for sec, vals in table.items():
            if not isinstance(vals, dict):
                raise SystemExit(f"{path}: [{name}] {sec}: give scene keys as section.key")
            for k, v in vals.items():
                flat[f"{sec}.{k}"] = v
        out[name] = flat
    return out


def preset_cases(presets, quick=False):
    n, seeds = (200, (1,)) if quick else (1000, (1, 2, 3))
    return [case("presets", test, n, seed, f"preset_{name}", ov)
            for name, ov in presets.items() for test in ("ucs", "brazilian") for seed in seeds]


def reference_cases(quick=False):
    """The references the presets are compared with (already in the grid)."""
    n, seeds = (200, (1,)) if quick else (1000, (1, 2, 3))
    return [case(t, t, n, s, "reference", REFERENCE) for t in ("ucs", "brazilian") for s in seeds]


# ---------------------------------------------------------------- plot

COLOURS = {"rate": "C0", "safety": "C1", "local": "C2", "viscous": "C3", "damping": "C4",
           "density": "C5", "bci": "C6"}


def _error_panel(ax, rows, spreads, test, n, key, engines=False):
    sp = next((s for s in spreads if s["test"] == test and s["n_particles"] == n
               and s["setting"] == "reference"), None)
    for r in rows:
        if (r["test"], r["n_particles"]) != (test, n) or not r["error"] or r["setting"] == "reference":
            continue
        if engines != (r["study"] == "engines") or r["study"] == "check" and key.startswith("curve"):
            continue
        st = r["error"].get(key)
        if st is None:
            continue
        name = f"{r['engine']} {r['setting']}" if engines else r["setting"].replace("preset_", "")
        col = "k" if r["study"] == "presets" else COLOURS.get(
            "bci" if engines else r["setting"].split("_")[0], "0.4")
        marker = ("*" if r["study"] == "presets" else "D" if "+" in r["setting"] else
                  {"reference": "o", "yade": "s", "liggghts": "^"}[r["engine"]])
        y, ymax = 100 * max(st["mean_abs"], 1e-4), 100 * max(st["max_abs"], 1e-4)
        x = r["cpu_s_mean"] or r["wall_s_mean"]
        ax.errorbar([x], [y], yerr=[[0], [ymax - y]], fmt=marker, color=col,
                    ms=11 if marker == "*" else 6, capsize=2,
                    mfc="none" if r["quasi_static_all"] is False else col)
        ax.annotate(name, (x, y), fontsize=6, xytext=(3, 2),
                    textcoords="offset points")
        cs = r["error"].get("compression_share") if engines else None
        if cs is not None:
            ax.plot([x], [100 * max(cs["mean_abs"], 1e-4)], "x", color=col, ms=6)
    band = sp.get("C0" if key.startswith("curve") else key) if sp else None
    if band:
        what = "C0's " if key.startswith("curve") else ""
        ax.axhspan(1e-2, 100 * band["std_over_mean"], color="0.85", zorder=0,
                   label=f"{what}seed std ({len(sp['seeds'])} seeds, reference)")
        ax.axhline(100 * band["range_over_mean"], color="0.5", ls="--", lw=0.8,
                   label=f"{what}seed range")
        ax.legend(fontsize=7, loc="lower left")
    ref = next((r for r in rows if (r["test"], r["n_particles"]) == (test, n)
                and r["setting"] == "reference" and r["engine"] == "reference"), None)
    if ref is not None:
        ax.axvline(ref["cpu_s_mean"] or ref["wall_s_mean"], color="k", lw=0.6, ls=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_ylim(1e-2, 300)
    ax.set_xlabel("CPU time of a run [s], one core (dotted: the reference)", fontsize=8)
    ax.set_ylabel("|error| vs reference [%]: mean over seeds, bar to max", fontsize=8)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)


def _size_panel(ax, rows):
    for key, col in (("C0", "C0"), ("E", "C1")):
        pts = []
        for r in rows:
            if r["test"] != "ucs" or r["setting"] != "baseline" or r["engine"] != "reference" \
                    or r["study"] not in ("sizes", "ucs"):
                continue
            v = [p[key] for p in r["per_seed"] if p.get(key) is not None]
            if not v:
                continue
            v = np.asarray(v) / (1e6 if key == "C0" else 1e9)
            pts.append((r["n_particles"], v.mean(), v.std(ddof=1) if len(v) > 1 else 0.0,
                        r["cpu_s_mean"] or r["wall_s_mean"], len(v)))
        pts.sort()
        if pts:
            n, m, s, cost, k = zip(*pts)
            ax.errorbar(n, m, yerr=s, fmt="o-", color=col, capsize=3,
                        label="C0 [MPa]" if key == "C0" else "E [GPa]")
            if key == "C0":
                for ni, mi, ci, ki in zip(n, m, cost, k):
                    ax.annotate(f"{ki} seed{'s' if ki > 1 else ''}, {ci:.0f} s", (ni, mi),
                                fontsize=6.5, xytext=(3, 3), textcoords="offset points")
    ax.set_xscale("log")
    ax.set_xlabel("particles (the example's box; CPU s of a run: to 1 % strain at 500 and "
                  "1000, to the stress drop above)", fontsize=7)
    ax.set_ylabel("baseline value, mean +- seed std", fontsize=8)
    ax.legend(fontsize=7)
    ax.grid(True, which="both", lw=0.3, alpha=0.5)


def plot(rows, spreads, path, n=1000, n_engines=500):
    """Each setting's error against its cost; the seed spread as a band."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(2, 4, figsize=(21, 10))
    panels = [("ucs", n, "C0", f"UCS {n}: C0", False), ("ucs", n, "E", f"UCS {n}: E", False),
              ("ucs", n, "CI", f"UCS {n}: crack initiation", False),
              ("ucs", n, "curve_l2", f"UCS {n}: curve 0.2-1 % (RMS diff. / C0_ref)", False),
              ("brazilian", n, "C0", f"Brazilian {n}: T_B", False),
              ("brazilian", n, "curve_l2", f"Brazilian {n}: curve 0.2-1 % (RMS / T_B,ref)", False),
              ("ucs", n_engines, "C0",
               f"UCS {n_engines}, seed 1, to the drop: C0 (x: compression share), "
               "engine x break check", True)]
    for ax, (test, nn, key, title, eng) in zip(axes.flat, panels):
        _error_panel(ax, rows, spreads, test, nn, key, engines=eng)
        ax.set_title(title, fontsize=9)
    _size_panel(axes.flat[7], rows)
    axes.flat[7].set_title("UCS: particle count at the baseline (same box)", fontsize=9)
    fig.suptitle("geodem granite examples: accuracy against cost (hollow: not quasi-static; "
                 "stars: presets; diamonds: combinations)", fontsize=10)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="runs/tradeoff", help="run directories and runs.jsonl")
    ap.add_argument("--quick", action="store_true", help="a tiny grid (200 particles): a smoke test")
    ap.add_argument("--studies", nargs="*", default=None,
                    help="parts of the grid to run, in this order (default: all; none: only presets)")
    ap.add_argument("--presets", default=None, help="TOML of presets to run on seeds 1-3")
    ap.add_argument("--report-only", action="store_true", help="run nothing, summarise runs.jsonl")
    ap.add_argument("--runs", default=None, help="the runs file (default OUT/runs.jsonl)")
    ap.add_argument("--json", default=None, help="also write the JSON here")
    ap.add_argument("--plot", default=None, help="the figure (default OUT/tradeoff.png)")
    a = ap.parse_args(argv)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    g = grid(a.quick)
    presets = read_presets(a.presets) if a.presets else {}
    t0 = time.perf_counter()
    cases, recs, builds = run_or_read(a, out, g, presets)
    rows, _ = aggregate(cases, recs)
    spreads = spread(cases, recs)
    result = summary(g, presets, rows, spreads, recs, builds)
    result["this_call_wall_s"] = round(time.perf_counter() - t0, 1)
    text = json.dumps(result, indent=1)
    if a.json:
        Path(a.json).parent.mkdir(parents=True, exist_ok=True)
        Path(a.json).write_text(text + "\n")
    plot(rows, spreads, a.plot or out / "tradeoff.png", n=g["ucs"][0]["n"],
         n_engines=g["engines"][0]["n"])
    print(text)
    return 0


def run_or_read(a, out, g, presets):
    """Run the cases asked for (or, with ``--report-only``, read them back).

    Returns (the cases that have a record, each once; records by run key;
    the specimens' build records by (test, n, seed)).
    """
    jsonl = Path(a.runs) if a.runs else out / "runs.jsonl"
    order = [s for s in g if s != "optional"] if a.studies is None else a.studies
    todo = [c for s in order for c in g[s]]
    pcases = (reference_cases(a.quick) + preset_cases(presets, a.quick)) if presets else []
    allcases = [c for s in g for c in g[s]] + pcases
    if a.report_only:
        recs = load_records(jsonl)
        builds = {}
        for c in allcases:
            c["key"] = run_key(out, c)
            p = specimen_path(out, c["test"], c["n"], c["seed"]).parent / "build.json"
            if p.is_file():
                builds[(c["test"], c["n"], c["seed"])] = json.loads(p.read_text())
    else:
        recs, builds = execute(out, pcases + todo, jsonl)     # presets first: they are asked for
        for c in allcases:
            c.setdefault("key", run_key(out, c))
    seen, cases = set(), []
    for c in allcases:          # the presets' references are grid cases too: count them once
        ident = (c["study"], c["test"], c["n"], c["seed"], c["engine"], c["setting"])
        if c["key"] in recs and ident not in seen:
            seen.add(ident)
            cases.append(c)
    return cases, recs, builds


def preset_rows(rows):
    """The presets' measured rows by preset and test, with their cost over ``accurate``'s."""
    prow = {}
    for r in rows:
        if r["study"] == "presets":
            prow.setdefault(r["setting"][len("preset_"):], {})[r["test"]] = {
                k: r[k] for k in ("wall_s_mean", "cpu_s_mean", "steps_mean", "cost_over_reference",
                                  "error", "quasi_static_all", "status")}
    for name, by_test in prow.items():
        for test, v in by_test.items():
            acc = prow.get("accurate", {}).get(test)
            v["cost_over_accurate"] = (v["cpu_s_mean"] / acc["cpu_s_mean"]
                                       if acc and v["cpu_s_mean"] and acc["cpu_s_mean"] else None)
    return prow


def summary(g, presets, rows, spreads, recs, builds):
    """The JSON of the study: protocol, reference, table, spreads, presets, what was not run."""
    prow = preset_rows(rows)
    result = {
        "benchmark": "tradeoff",
        "examples": {t: str(p.relative_to(ROOT)) for t, p in EXAMPLES.items()},
        "protocol": {"every_run": {"solver.threads": 1, "specimen.source": "the (test, n, seed) specimen"},
                     "per_test": PROTOCOL, "curve_strains": CURVE_STRAINS,
                     "cost": "wall_s: time.perf_counter around run_scene (loading, output, "
                             "figures; not the packing), one core; cpu_s: CPU time of this "
                             "process and its engine subprocesses over the same span (the "
                             "cost used for the ratios and the plot: the machine's two cores "
                             "were shared with other jobs, which stretched the wall time)"},
        "reference": {"overrides": REFERENCE,
                      "what": "the example with the strain rate halved (10 -> 5 1/s), the "
                              "example's time-step safety 0.2, local damping 0.7 and a "
                              "break check every step, on the same specimen per seed",
                      "check": "study 'check': rate 2.5 1/s (UCS seeds 1-3, Brazilian seed 1) "
                               "to the stress drop: the reference's own error"},
        "settings": SETTINGS,
        "specimens": [{"test": k[0], "n_particles": k[1], "seed": k[2], **v}
                      for k, v in sorted(builds.items())],
        "table": [{k: v for k, v in r.items() if k != "per_seed"} for r in rows],
        "seed_spread": spreads,
        "presets": {"definitions": presets, "measured": prow} if presets else None,
        "per_seed": {f"{r['study']}|{r['test']}|{r['n_particles']}|{r['engine']}|{r['setting']}":
                     r["per_seed"] for r in rows},
        "runs_wall_s_total": round(sum(r.get("wall_s") or 0 for r in recs.values()), 1),
        "runs_cpu_s_total": round(sum(r.get("cpu_s") or 0 for r in recs.values()), 1),
    }
    result["not_run"] = [{k: c[k] for k in ("study", "test", "n", "seed", "setting", "overrides")}
                         for c in g.get("optional", []) if c.get("key") not in recs]
    result["extrapolation_20000"] = extrapolate(result["specimens"], recs, 20000)
    return result


if __name__ == "__main__":
    sys.exit(main())
