"""``geodem calibrate SCENE --target NAME=VALUE ... --free KEY[=LO:HI] ...``."""
import shlex
import sys

from ..errors import SceneError


def main(args):
    """Calibrate the free keys of a scene to targets over seeds (geodem.workflows.calibrate)."""
    import functools

    from ..scene.schema import dump_scene, scene_with
    from ..workflows.batch import parse_overrides
    from ..workflows.calibrate import (STUDY, Calibration, check_storage, parse_target,
                                       study_name, write_outputs)
    from .common import study_executor
    from ..workflows.measure import measure
    from ..workflows.paths import STUDY_MARKER, claim, output_dir
    from ..workflows.space import parse_parameter
    if args.seeds < 1:
        raise SceneError("--seeds", f"at least one seed is needed (got {args.seeds})")
    if not 0 < args.tolerance < 1:
        raise SceneError("--tolerance", f"a relative tolerance in (0, 1), got {args.tolerance}")
    if args.trials < 1:
        raise SceneError("--trials", f"at least one trial (got {args.trials})")
    from ..engines import get_engine
    get_engine(args.engine)                 # an unknown engine is refused before any run
    base = parse_overrides(args.set)
    scene = scene_with(args.scene, {**base, "run.seed": "1"})
    targets = [parse_target(t, args.scene) for t in args.target]
    if len({t.response.name for t in targets}) < len(targets):
        raise SceneError("--target", "a response is targeted twice")
    for t in targets:
        if t.response.kind in ("stiffness", "strength") and not t.value > 0:
            raise SceneError(t.response.name, f"a modulus or a strength target must be > 0, "
                                              f"got {t.value:g}")
    params = [parse_parameter(f, scene) for f in args.free]
    _check_bounds(args.scene, base, params, scene)
    out = output_dir(args, "_calibration")
    seeds = list(range(1, args.seeds + 1))
    name = STUDY
    if args.storage is not None:
        check_storage(args.storage)
        name = study_name({"scene": dump_scene(scene), "set": base, "targets": args.target,
                           "free": args.free, "seeds": seeds, "engine": args.engine,
                           "tolerance": args.tolerance})
    notify = (lambda *_: None) if args.quiet else (lambda line: print(line, flush=True))
    with study_executor(args) as executor:
        run = functools.partial(measure, responses=[t.response for t in targets],
                                seeds=seeds, out=out, engine=args.engine, executor=executor)
        cal = Calibration(scene, targets, params, run, out, args.tolerance, args.trials,
                          base=base, notify=notify, storage=args.storage, study_name=name)
        claim(out, STUDY_MARKER)
        _same_study(out, targets, params, seeds, base, args.tolerance)
        print(f"calibrate: {len(targets)} target(s), {len(params)} free key(s), seeds "
              f"1..{args.seeds} on {args.engine} with {executor.describe()}; "
              f"{len(cal.log.rows)} evaluation(s) already in {out}"
              + (f"; optuna study {name!r} in {args.storage}" if args.storage else ""))
        outcome = cal.run()
    command = "geodem " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    scene_file, table, plot = write_outputs(cal, outcome, args.scene, command, seeds)
    print(f"{outcome.status} after {outcome.n_evaluations} evaluation(s); best: "
          + cal.describe(outcome.best))
    if outcome.explanation:
        print(outcome.explanation)
    print(f"calibrated scene: {scene_file}\ntable: {table}\nplot: {plot}")
    return 0 if outcome.status == "reached" else 1


def _check_bounds(scene_path, base, params, scene):
    """Each searched key's range ends are values its scene accepts (its section's own
    checks too), before any run: a range the model refuses failed after the first points."""
    from ..scene.schema import scene_with
    for p in params:
        if p.low is None:
            continue
        for x in (p.low, p.high):
            scene_with(scene_path, {**base, **p.overrides(x, scene)})


def _same_study(out, targets, params, seeds, base, tolerance):
    """The folder's study is this one (its targets, keys, seeds and base), or new: a call
    with other targets continued the old study's optuna trials silently."""
    import json

    from ..errors import GeodemError
    me = {"targets": {t.response.name: t.value for t in targets},
          "free": [[p.name, p.low, p.high] for p in params], "seeds": list(seeds),
          "set": base, "tolerance": tolerance}
    path = out / "study.json"
    if path.exists():
        old = json.loads(path.read_text())
        if old != me:
            raise GeodemError(f"-o: {out} holds a calibration of other targets, keys, seeds or "
                              "--set; give a new folder (its points would be reused, its "
                              "optuna trials not comparable)")
    else:
        path.write_text(json.dumps(me, indent=1) + "\n")
