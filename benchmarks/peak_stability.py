#!/usr/bin/env python3
"""Is the peak a property of the specimen? E and peak against loading rate and time step.

Runs the granite UCS example on *one* bonded specimen (built once, or given
with ``--specimen``) at several strain rates and time-step safety factors,
one setting at a time, and prints JSON: per setting E, the peak, the raw
(unfiltered) maximum, the quasi-static check of result.json, the run's
status and wall time; and the spread of E and the peak over the settings
that the quasi-static check accepts.

    python benchmarks/peak_stability.py                       # 1000 particles
    python benchmarks/peak_stability.py --n 300 --out runs/peak_stability
"""
import argparse
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

RATES = (5.0, 10.0, 20.0, 40.0, 80.0, 160.0)
SAFETIES = (0.1, 0.2, 0.5)


def _run(scene_path, out, overrides):
    from geodem.workflows.run import run_scene
    from geodem.scene.schema import load_scene, parse_set
    scene = load_scene(scene_path, parse_set(overrides))
    t0 = time.perf_counter()
    _, m = run_scene(scene, Path(scene_path).resolve().parent, out, progress=False)
    q = m.get("quasi_static") or {}
    return {
        "youngs_modulus_GPa": None if m["youngs_modulus_Pa"] is None else m["youngs_modulus_Pa"] / 1e9,
        "peak_MPa": None if m["peak_stress_Pa"] is None else m["peak_stress_Pa"] / 1e6,
        "raw_max_MPa": m["peak_stress_raw_Pa"] / 1e6 if m.get("peak_stress_raw_Pa") else None,
        "status": m.get("status"),
        "quasi_static": q.get("ok"),
        "kinetic_over_work_before_peak": q.get("kinetic_over_work_before_peak"),
        "wall_time_s": round(time.perf_counter() - t0, 2),
    }


def _spread(rows, key):
    vals = [r[key] for r in rows if r[key] is not None and r["quasi_static"] is not False]
    if not vals:
        return None
    mid = sorted(vals)[len(vals) // 2]
    return {"min": min(vals), "max": max(vals), "range_over_median": (max(vals) - min(vals)) / mid,
            "n": len(vals)}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scene", default=str(ROOT / "examples" / "granite_ucs.toml"))
    ap.add_argument("--n", type=int, default=None, help="packing.n_particles (default: the scene's)")
    ap.add_argument("--specimen", default=None, help="bonded specimen.npz to use (default: build)")
    ap.add_argument("--out", default="runs/peak_stability")
    ap.add_argument("--rates", type=float, nargs="*", default=RATES)
    ap.add_argument("--safeties", type=float, nargs="*", default=SAFETIES)
    a = ap.parse_args(argv)
    out = Path(a.out)
    base = [] if a.n is None else [f"packing.n_particles={a.n}"]
    spec = a.specimen
    if spec is None:
        from geodem.workflows.run import get_specimen
        from geodem.scene.schema import load_scene, parse_set
        scene = load_scene(a.scene, parse_set(base))
        sp, _ = get_specimen(scene, Path(a.scene).resolve().parent, out / "build", progress=False)
        out.mkdir(parents=True, exist_ok=True)
        spec = str((out / "specimen.npz").resolve())
        sp.save(spec)
    common = base + [f"specimen.source={json.dumps(str(Path(spec).resolve()))}"]
    rows = []
    for r in a.rates:
        rows.append({"strain_rate": r, "timestep_safety": 0.2,
                     **_run(a.scene, out / f"rate_{r:g}", common + [f"test.strain_rate={r}"])})
    for s in a.safeties:
        rows.append({"strain_rate": 10.0, "timestep_safety": s,
                     **_run(a.scene, out / f"safety_{s:g}", common + [f"solver.timestep_safety={s}"])})
    print(json.dumps({"specimen": spec, "runs": rows,
                      "spread_quasi_static": {"youngs_modulus_GPa": _spread(rows, "youngs_modulus_GPa"),
                                              "peak_MPa": _spread(rows, "peak_MPa")}}, indent=2))


if __name__ == "__main__":
    main()
