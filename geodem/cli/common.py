"""What the commands share: loading a scene with its --set overrides, the engine asked
for, the exit code of a run without a result."""
from pathlib import Path

from ..errors import GeodemError


#: Exit code of a run that finished but has no result (the specimen did not
#: fail, or failed before the loading); 2 is bad input, 130 an interrupt.
EXIT_NO_RESULT = 3


def load_args(args):
    from ..errors import SceneError
    from ..scene.schema import load_scene, parse_set
    if Path(args.scene).is_dir():
        raise SceneError("scene", f"{args.scene} is a directory: give a scene file (a run "
                         "directory keeps the scene it ran as scene.toml)")
    return load_scene(args.scene, parse_set(args.overrides))


def engine_from_args(args):
    """The engine of ``--engine`` with ``--mpi``/``--chunk``/``--stiffness-tolerance``
    (LIGGGHTS' driver settings)."""
    from ..engines import get_engine
    eng = get_engine(args.engine)
    flags = {"ranks": "--mpi", "chunk_steps": "--chunk",
             "stiffness_tolerance": "--stiffness-tolerance"}
    changes = {k: v for k, v in (("ranks", args.mpi), ("chunk_steps", args.chunk),
                                 ("stiffness_tolerance",
                                  getattr(args, "stiffness_tolerance", None)))
               if v is not None}
    if changes:
        if args.engine != "liggghts":
            raise GeodemError(f"{', '.join(flags[k] for k in changes)}: LIGGGHTS' options, "
                              f"not {args.engine}'s (use --engine liggghts)")
        bad = [f"{flags[k]} {v}" for k, v in changes.items()
               if k != "stiffness_tolerance" and v < 1]
        if bad:
            raise GeodemError(f"{', '.join(bad)}: must be at least 1")
        tol = changes.get("stiffness_tolerance")
        if tol is not None and not 0 < tol < 0.5:
            raise GeodemError(f"--stiffness-tolerance {tol}: must be in (0, 0.5) (a fraction "
                              "of each pair's k_n)")
        eng = eng.configured(**changes)
    return eng


def study_executor(args):
    """The executor of a many-run command (``--scheduler`` or ``-j``), a context manager
    (:func:`geodem.workflows.executors.open_executor`). Open it after the command's input
    is checked and before its folder is made: a bad or unreachable ``--scheduler`` is then
    a one-line error that leaves no folder."""
    from ..errors import SceneError
    from ..workflows.executors import open_executor
    if args.scheduler is not None and args.jobs is not None:
        raise SceneError("-j", "sets the local pool's processes; with --scheduler the Dask "
                               "workers run the study (local:N for N of them here)")
    return open_executor(args.scheduler, args.jobs or 1)
