"""Engines: each module offers ``write(specimen, loadcase, params, run_dir)``,
``run(run_dir)`` and ``parse(run_dir) -> Result``; shared run-directory code is
in :mod:`geodem.engines.base`."""
import importlib

from ..errors import EngineNotFound

ENGINES = ("reference", "yade")
#: Engines that are planned but not built yet, with what to say about them.
PLANNED = {"liggghts": "the LIGGGHTS engine is not built yet (LIGGGHTS is installed by "
                       "`make test` for it); use --engine reference or --engine yade"}


def get_engine(name):
    """The engine module ``name`` (imported lazily)."""
    if name in PLANNED:
        raise EngineNotFound(PLANNED[name])
    if name not in ENGINES:
        raise EngineNotFound(f"unknown engine {name!r} (known: {', '.join(ENGINES)})")
    try:
        return importlib.import_module(f"{__name__}.{name}")
    except ModuleNotFoundError as exc:
        if exc.name and exc.name.endswith(f"engines.{name}"):
            raise EngineNotFound(f"engine {name!r} is not available in this geodem") from None
        raise
