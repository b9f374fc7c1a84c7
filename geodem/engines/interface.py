"""The engine interface every engine implements, and the one way to run any of them.

An engine is an :class:`Engine`: ``profile`` finds its executable and
version (or raises :class:`EngineNotFound` saying why not), ``write`` lays
out a self-contained run directory, ``execute`` runs it (the engine's
runtime writes the outputs of :mod:`geodem.runtime.loop`), ``read`` checks
the outputs and returns the engine's :class:`~geodem.runtime.contract.RunStatus`.
:func:`run_engine` is write -> execute -> read -> finish for all of them.
"""
import abc
from dataclasses import dataclass
from pathlib import Path

from ..errors import EngineNotFound, ParseError
from . import base


@dataclass(frozen=True)
class Profile:
    """What an engine is on this machine."""
    name: str
    version: str          # the engine's own version string
    executable: str       # what runs it (interpreter, binary) or "in-process"
    details: str = ""     # anything else worth knowing (module path, threads)


class Engine(abc.ABC):
    """One simulation engine behind the run-directory contract."""

    #: Registry name (``--engine``).
    name = None

    @abc.abstractmethod
    def profile(self):
        """The :class:`Profile` of the engine here; :class:`EngineNotFound` says why not."""

    def check_scene(self, scene, running=True):
        """Refuse (GeodemError), before anything is built, a scene this engine cannot run
        (``running``: here, not only written for elsewhere)."""

    @abc.abstractmethod
    def write(self, specimen, loadcase, params, run_dir, scene_text=None):
        """Write a run directory the engine alone can run; return its path."""

    @abc.abstractmethod
    def execute(self, run_dir, progress=False, timeout=None, on_row=None):
        """Run a written run directory to its stop rule.

        Raises UnstableRun (what was recorded stays) or RunFailed; writes no
        result.json.
        """

    def read(self, run_dir):
        """The RunStatus of an executed run directory; ParseError when incomplete."""
        status = base.read_status(run_dir)
        base.check_outputs(run_dir, status)
        return status

    def run(self, run_dir, progress=False, timeout=None, before_result=None, on_row=None,
            **opts):
        """execute -> read -> finish on a written run directory (:func:`run_written`)."""
        return run_written(self, run_dir, progress, timeout, before_result, on_row, **opts)

    def parse(self, run_dir):
        """The :class:`~geodem.engines.base.Result` of a finished run directory.

        Raises ParseError when status.json or result.json is missing (an
        unfinished run) or the recorded files are truncated: nothing
        half-parsed is returned.
        """
        run_dir = Path(run_dir)
        self.read(run_dir)
        res = base.parse_run_dir(run_dir)
        if not res.finished:
            raise ParseError(f"{run_dir}: no result.json (the run did not finish)")
        if res.status.engine != self.name:
            raise ParseError(f"{run_dir}: run by the {res.status.engine} engine, not "
                             f"{self.name}")
        return res

    def available(self):
        """(True, Profile) or (False, reason)."""
        try:
            return True, self.profile()
        except EngineNotFound as exc:
            return False, str(exc)


def run_written(engine, run_dir, progress=False, timeout=None, before_result=None,
                on_row=None, **opts):
    """execute -> read -> finish on a written run directory; return its Result.

    ``opts`` are the engine's own ``execute`` options (the reference's ``vtk``).
    """
    engine.execute(run_dir, progress=progress, timeout=timeout, on_row=on_row, **opts)
    status = engine.read(run_dir)
    base.finish(run_dir, status, before_result)
    return base.parse_run_dir(run_dir)


def run_engine(engine, specimen, loadcase, params, run_dir, scene_text=None, progress=False,
               timeout=None, before_result=None, on_row=None):
    """write -> execute -> read -> finish: the one way every engine is run.

    Parameters
    ----------
    engine : Engine
    specimen : geodem.model.Specimen
    loadcase, params : contract.LoadCase, contract.Params
    run_dir : path
    before_result : callable(run_dir, metrics), optional
        Figures, drawn before result.json (the last file) is written.
    on_row : callable(row, loading_strain), optional
        In-process engines call it after each history row.

    Returns
    -------
    Result
    """
    run_dir = Path(engine.write(specimen, loadcase, params, run_dir, scene_text))
    return run_written(engine, run_dir, progress, timeout, before_result, on_row)


def finish_executed(run_dir, before_result=None):
    """result.json for a run directory an engine ran by hand (``python3 driver.py``).

    The engine is the one status.json names; returns the Result.
    """
    from . import get_engine
    # An older geodem's run directory: say its schema, not "no status.json".
    base._contract(base.contract.read_inputs, str(run_dir))
    status = base.read_status(run_dir)
    engine = get_engine(status.engine)
    engine.read(run_dir)
    base.finish(run_dir, status, before_result)
    return engine.parse(run_dir)
