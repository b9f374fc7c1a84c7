"""The engine interface every engine implements, and the one way to run any of them.

An engine is an :class:`Engine`: ``profile`` finds its executable and
version (or raises :class:`EngineNotFound` saying why not), ``write`` lays
out a self-contained run directory, ``execute`` runs it (the engine's
runtime writes the outputs of :mod:`geodem.runtime.loop`), ``read`` checks
the outputs and returns the engine's :class:`~geodem.runtime.contract.RunStatus`.
:func:`geodem.workflows.execute.run_engine` is write -> execute -> read -> finish
for all of them.
"""
import abc
from dataclasses import dataclass

from ..errors import EngineNotFound
from . import rundir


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
        """The RunStatus of an executed run directory; ParseError when it did not finish.

        Whether its recorded files are whole is judged with the metrics
        (:func:`geodem.analysis.results.finish`), the same for every engine.
        """
        return rundir.read_status(run_dir)

    def available(self):
        """(True, Profile) or (False, reason)."""
        try:
            return True, self.profile()
        except EngineNotFound as exc:
            return False, str(exc)
