"""``geodem run SCENE``: build the specimen and run the scene's test; ``geodem finish RUN_DIR``:
result.json of a run directory an engine ran by hand."""
import sys
from pathlib import Path

from ..errors import GeodemError
from ..workflows.paths import run_dir_arg
from .common import EXIT_NO_RESULT, engine_from_args, load_args
from .signals import interrupt_code as _interrupt_code, interrupt_of


def cmd_finish(args):
    from ..workflows.execute import finish_executed
    from ..workflows.run import write_figures
    res = finish_executed(args.run_dir, before_result=write_figures)
    print(f"result: {Path(args.run_dir) / 'result.json'} ({res.metrics['status']})")
    return 0


def _notify(message):
    print(f"geodem: {message}", file=sys.stderr)


def _log_interrupt(run_dir):
    """End log.txt with the interrupt, so that the log says why the run is unfinished."""
    log = Path(run_dir) / "log.txt"
    if log.is_file():
        sep = "" if log.read_bytes().endswith(b"\n") else "\n"
        with open(log, "a") as fh:
            fh.write(f"{sep}interrupted (Ctrl-C / SIGINT or SIGTERM): unfinished, no "
                     "result.json\n")


def _model_options(scene):
    """The scene's model options beyond the paper's (docs/model_options.md), in words."""
    on = []
    if scene.bonds.strength_weibull_modulus:
        on.append(f"bonds.strength_weibull_modulus = {scene.bonds.strength_weibull_modulus:g}")
    if scene.breakage.confinement_friction_angle:
        on.append("breakage.confinement_friction_angle = "
                  f"{scene.breakage.confinement_friction_angle:g} deg")
    return ", ".join(on)


def cmd_run(args):
    import json as _json

    from ..report.paper import SINGLE_SEED_CAVEAT, format_table, is_paper_material, paper_rows
    from ..scene.kinds import get_kind
    from ..workflows.run import run_scene, status_message

    scene = load_args(args)
    engine = engine_from_args(args)
    out = run_dir_arg(args.output or Path("runs") / scene.run.name, "-o")
    told = []

    def notify(message):
        told.append(message)
        _notify(message)

    if args.write_only:
        from ..workflows.run import write_scene
        run_dir = write_scene(scene, Path(args.scene).resolve().parent, out, engine,
                              progress=not args.quiet, notify=notify)
        how = ("geodem run SCENE -o RUN_DIR (it reuses the specimen there)"
               if engine.name == "reference" else
               "cd RUN_DIR && python3 driver.py (the command line is in the driver's header)")
        print(f"run directory written (not run): {run_dir}\n  run it: {how}\n  then: geodem "
              "finish RUN_DIR writes result.json and the figures")
        return 0
    try:
        res, m = run_scene(scene, Path(args.scene).resolve().parent, out, engine,
                           progress=not args.quiet, notify=notify)
    except (KeyboardInterrupt, Exception) as exc:
        intr = interrupt_of(exc)
        if intr is None:
            if isinstance(exc, OSError) and not exc.filename:
                # a write that failed on its own (a full disk): name where it was writing
                raise GeodemError(f"{out}: {exc.strerror or exc} (writing the run directory; "
                                  "what was written so far is kept)") from None
            raise
        _log_interrupt(out)
        if Path(out).is_dir():
            print(f"geodem: interrupted; {out} keeps what was written so far (unfinished: no "
                  "result.json)", file=sys.stderr)
        else:
            print(f"geodem: interrupted before anything was written to {out}", file=sys.stderr)
        return _interrupt_code(intr)
    # The specimen's warnings were told before the run; the analysis's come now.
    for w in m["warnings"]:
        if f"warning: {w}" not in told:
            _notify(f"warning: {w}")
    problem = status_message(m)
    if args.json:
        # stdout holds the JSON alone, so that it can be piped into a parser.
        print(_json.dumps(m, indent=2))
    else:
        print(f"run directory: {res.run_dir}")
        if m.get("loading_frame"):
            print(f"loading frame: {m['loading_frame']}")
        options = _model_options(scene)
        if options:
            # the paper's column is the paper's model; a reader must see this run's is not
            print(f"model options on (docs/model_options.md): {options}")
        if not problem:
            paper = is_paper_material(scene.material, get_kind(scene.test.kind).paper_material)
            print(format_table(m, paper_material=paper))
            if paper and any(ref is not None for _, _, ref in paper_rows(m)):
                print(SINGLE_SEED_CAVEAT)
    if problem:
        # A finished run without the asked-for quantity: no table of numbers
        # that could be read as a result.
        _notify(f"no result: {problem}")
        return EXIT_NO_RESULT
    return 0
