"""Engines: each module defines one :class:`~geodem.engines.interface.Engine` as ``ENGINE``.

Engines are imported lazily (``geodem --help`` stays fast, and YADE's
module is only read when asked for). Run any of them with
:func:`geodem.workflows.execute.run_engine`.
"""
import importlib

from ..errors import EngineNotFound

#: Registered engines: name -> module defining ``ENGINE``.
ENGINES = {"reference": "geodem.engines.reference", "yade": "geodem.engines.yade",
           "liggghts": "geodem.engines.liggghts"}
#: Engines that are planned but not built yet, with what to say about them.
PLANNED = {}


def get_engine(name):
    """The :class:`~geodem.engines.interface.Engine` ``name`` (imported lazily)."""
    if name in PLANNED:
        raise EngineNotFound(PLANNED[name])
    if name not in ENGINES:
        raise EngineNotFound(f"unknown engine {name!r} (known: {', '.join(ENGINES)})")
    return importlib.import_module(ENGINES[name]).ENGINE


def engine_table():
    """One row per engine, registered or planned: name, available, version, details/reason."""
    rows = []
    for name in ENGINES:
        ok, info = get_engine(name).available()
        rows.append({"engine": name, "available": ok,
                     "version": info.version if ok else None,
                     "executable": info.executable if ok else None,
                     "details": info.details if ok else info})
    for name, why in PLANNED.items():
        rows.append({"engine": name, "available": False, "version": None, "executable": None,
                     "details": why})
    return rows
