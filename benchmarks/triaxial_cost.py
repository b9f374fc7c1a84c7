#!/usr/bin/env python3
"""What the membrane costs: one triaxial run against the UCS run of the same specimen.

Runs examples/granite_triaxial.toml on one bonded specimen (``--specimen``, e.g. a
packing of ``geodem envelope``'s ``packings/seed_1/packing.npz``) to ``--strain``,
either as the uniaxial test (``--mode ucs``: sigma_3 = 0, no plate) or in the
membrane (``--mode membrane``) or rigid walls (``--mode walls``) at
``--confinement``, and prints JSON: steps (the confining phase's among them),
wall and loop time, and the loop's time per step. Pair two modes with farm-bench
for the ratio (the figure the README reports)::

    farm-bench -n 3 --timeout 3000 -- python benchmarks/triaxial_cost.py --mode membrane \\
        --specimen SP.npz --vs "python benchmarks/triaxial_cost.py --mode ucs --specimen SP.npz"
"""
import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--mode", choices=("ucs", "membrane", "walls"), required=True)
    ap.add_argument("--specimen", required=True, help="a packed or bonded specimen .npz")
    ap.add_argument("--confinement", default="10 MPa")
    ap.add_argument("--strain", type=float, default=0.005, help="max_strain of the run")
    ap.add_argument("--out", default=None, help="run directory (default: a temporary one)")
    a = ap.parse_args()
    from geodem.workflows.run import run_scene
    from geodem.scene.schema import load_scene, parse_set
    conf = "0 MPa" if a.mode == "ucs" else a.confinement
    sets = [f"specimen.source={Path(a.specimen).resolve()}", f"triaxial.confinement={conf}",
            f"test.max_strain={a.strain}", "test.stop=max_strain"]
    if a.mode == "walls":
        sets.append("triaxial.membrane=walls")
    scene = load_scene(ROOT / "examples" / "granite_triaxial.toml", parse_set(sets))
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(a.out or tmp)
        t0 = time.perf_counter()
        res, m = run_scene(scene, ROOT / "examples", out, progress=False)
        wall = time.perf_counter() - t0
        st = res.status
    print(json.dumps({
        "mode": a.mode, "confinement": conf, "max_strain": a.strain,
        "n_particles": st.n_particles, "plates": len(res.loadcase.plates),
        "steps": st.steps, "confinement_steps": st.confinement_steps,
        "wall_time_s": wall, "loop_wall_time_s": st.loop_wall_time_s,
        "loop_us_per_step": 1e6 * st.loop_wall_time_s / st.steps,
        "peak_MPa": None if m["peak_stress_Pa"] is None else m["peak_stress_Pa"] / 1e6,
    }, indent=1))


if __name__ == "__main__":
    main()
