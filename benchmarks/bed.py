"""Speed of a bed of stones (issue 33) on the reference solver, YADE and LIGGGHTS.

The same settled bed under the oedometer's platen for a fixed number of steps on each
engine: the reference solver on one and two threads, YADE, LIGGGHTS in one process and
under ``mpirun -np 2``. Prints one JSON object: per engine the particle-steps per second
of the stepping loop (``status.json``'s ``loop_wall_time_s``: settle and loading, not
start-up), the steps and the particles.

    python benchmarks/bed.py [--source runs/ballast_bed/specimen.npz] [--scene SCENE]
                             [--steps 2000]
                             [--engines reference reference2 yade liggghts liggghts_mpi2]
                             [--liggghts-tolerance 0.02] [-o DIR]

Without ``--source`` the bed is the engine tests' small one (8 stones of 120 particles,
built here, ~30 s). The run directories go under ``-o`` (default runs/bench_bed).
``--liggghts-tolerance``: LIGGGHTS' ``stiffness_tolerance`` (its default 0.005 keeps each
pair's k_n within 0.5 %; a bed's atom types are its stones' radius classes, and LIGGGHTS
reads its per-type-pair tables in a time that grows faster than their size: 2068 types
of 40 stones did not get past reading them in 6 minutes).
"""
import argparse
import dataclasses
import json
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLE = ROOT / "examples" / "ballast_bed.toml"
SMALL = ["bed.particles=120", "packing.n_particles=480", "bed.size=[\"150 mm\",\"150 mm\"]",
         "bed.fill_height=\"200 mm\""]
ENGINES = ("reference", "reference2", "yade", "liggghts", "liggghts_mpi2")


def case(source, steps, sets=(), scene_path=EXAMPLE):
    """(specimen, load case, params) of the bed under the oedometer for ``steps`` steps
    (``sets``: --set overrides; ``scene_path``: the scene that built ``source``)."""
    from geodem.construct.specimen import build_specimen
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene import compile as scene_compile
    from geodem.scene.schema import load_scene, parse_set
    sets = ([f"specimen.source={Path(source).resolve()}"] if source else SMALL) + list(sets)
    scene = load_scene(scene_path, parse_set(sets + ["test.strain_rate=10",
                                                  f"test.max_steps={steps}",
                                                  "test.record_interval=500"]))
    sp = build_specimen(scene, Path(scene_path).parent)
    lc = loadcase_from_scene(scene, sp)
    return sp, lc, scene_compile.params_from_scene(scene, sp, lc)


def engine(name, liggghts_tolerance=None):
    """The engine of a row and its settings."""
    from geodem.engines import liggghts, reference, yade
    if name in ("reference", "reference2"):     # one thread, two: whatever the scene says
        return reference.ENGINE, {"threads": 2 if name == "reference2" else 1}
    if name.startswith("liggghts"):
        changes = {"ranks": 2} if name == "liggghts_mpi2" else {}
        if liggghts_tolerance is not None:
            changes["stiffness_tolerance"] = liggghts_tolerance
        return liggghts.ENGINE.configured(**changes), {}
    return yade.ENGINE, {}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--source", help="a settled bed's specimen.npz (default: the small bed)")
    ap.add_argument("--scene", default=str(EXAMPLE),
                    help="the scene that built --source (a reused bed refuses other stones)")
    ap.add_argument("--steps", type=int, default=2000)
    ap.add_argument("--set", action="append", default=[],
                    help="KEY=VALUE (the source's [bed] keys: its container is the load case's)")
    ap.add_argument("--engines", nargs="+", default=list(ENGINES), choices=ENGINES)
    ap.add_argument("--liggghts-tolerance", type=float, default=None,
                    help="LIGGGHTS' stiffness_tolerance (default: the engine's)")
    ap.add_argument("-o", "--output", default=str(ROOT / "runs" / "bench_bed"))
    args = ap.parse_args(argv)
    from geodem.workflows.execute import run_written
    t = time.perf_counter()
    sp, lc, params = case(args.source, args.steps, args.set, args.scene)
    out = {"particles": len(sp.particles), "stones": sp.particles.n_bodies,
           "steps": args.steps, "build_s": time.perf_counter() - t, "engines": {}}
    for name in args.engines:
        eng, solver = engine(name, args.liggghts_tolerance)
        p = dataclasses.replace(params, solver=dataclasses.replace(params.solver, **solver))
        try:
            res = run_written(eng, eng.write(sp, lc, p, Path(args.output) / name),
                              **({"vtk": False} if eng.name == "reference" else {}))
        except Exception as exc:           # an engine missing here: say so, go on
            out["engines"][name] = {"error": f"{type(exc).__name__}: {exc}"}
            continue
        st = res.status
        out["engines"][name] = {"steps": st.steps, "loop_wall_time_s": st.loop_wall_time_s,
                                "wall_time_s": st.wall_time_s,
                                "particle_steps_per_s": st.steps * st.n_particles
                                / st.loop_wall_time_s}
        if name.startswith("liggghts"):
            out["engines"][name]["stiffness_tolerance"] = eng.options.stiffness_tolerance
        print(name, out["engines"][name], file=sys.stderr, flush=True)
    ref = out["engines"].get("reference", {}).get("particle_steps_per_s")
    if ref:
        out["reference_over"] = {k: ref / v["particle_steps_per_s"]
                                 for k, v in out["engines"].items()
                                 if "particle_steps_per_s" in v and k != "reference"}
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
