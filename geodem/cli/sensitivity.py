"""``geodem sensitivity SCENE --vary KEY=LO:HI ... [--response NAME] [--seeds N]``."""


def main(args):
    """Morris screening of scene keys over seeds (geodem.workflows.sensitivity)."""
    import functools

    from ..errors import SceneError
    from ..scene.schema import scene_with
    from ..workflows import sensitivity as S
    from ..workflows.batch import parse_overrides
    from ..workflows.measure import measure, parse_response
    from ..workflows.paths import STUDY_MARKER, claim, output_dir
    from ..workflows.space import parse_parameter
    from .common import study_executor
    if args.seeds < 1:
        raise SceneError("--seeds", f"at least one seed is needed (got {args.seeds})")
    if args.trajectories < 2:
        raise SceneError("--trajectories", f"at least two (got {args.trajectories})")
    if args.levels < 2 or args.levels % 2:
        raise SceneError("--levels", f"an even number of at least 2 (got {args.levels})")
    from ..engines import get_engine
    get_engine(args.engine)                 # an unknown engine is refused before any run
    base = parse_overrides(args.set)
    scene = scene_with(args.scene, {**base, "run.seed": "1"})
    params = [parse_parameter(v, scene) for v in args.vary]
    if len({p.name for p in params}) < len(params):
        raise SceneError("--vary", "a key is varied twice")
    for p in params:
        if p.low is None:
            raise SceneError(p.name, "give its range as KEY=LO:HI (material.strengths: a "
                                     "factor on R_mT and R_mC, e.g. 0.5:2)")
    responses = ([parse_response(r, args.scene) for r in args.response] if args.response
                 else S.default_responses(scene, args.scene))
    if len({(r.metric, r.scene, r.confinements) for r in responses}) < len(responses):
        raise SceneError("--response", "a response is named twice")
    S.check_design(args.scene, base, params, scene, args.trajectories, args.levels)
    out = output_dir(args, "_sensitivity")
    notify = (lambda *_: None) if args.quiet else (lambda line: print(line, flush=True))
    with study_executor(args) as executor:
        claim(out, STUDY_MARKER)
        run = functools.partial(measure, responses=responses,
                                seeds=list(range(1, args.seeds + 1)), out=out,
                                engine=args.engine, executor=executor)
        n = args.trajectories * (len(params) + 1)
        print(f"sensitivity: {len(params)} keys, {args.trajectories} trajectories = {n} "
              f"points x {args.seeds} seed(s) on {args.engine} with {executor.describe()}; "
              f"{len(responses)} responses")
        problem, X, Y = S.study(params, responses, run, scene, base, args.trajectories,
                                args.levels, notify)
    rows = S.write_outputs(out, problem, X, Y, args.levels)
    for r in Y:
        mine = sorted((x for x in rows if x[0] == r and x[3] is not None), key=lambda x: -x[3])
        print(f"{r}: " + (", ".join(f"{x[1]} {x[3]:.3g}" for x in mine[:4]) if mine
                          else "no effects (too few points with a value)"))
    print(f"table: {out / S.TABLE}\nreport: {out / S.REPORT}\nplot: {out / S.PLOT}")
    return 0
