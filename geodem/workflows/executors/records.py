"""What a study hands an executor and what comes back: one run asked for (:class:`Task`),
what the run itself returns on the worker (:class:`Outcome`), and the finished run the
study's table is written from (:class:`Finished`)."""
from typing import NamedTuple, Optional

from ...errors import GeodemError

#: How many times a run is started again after the process running it died (a worker
#: killed, out of memory, its node lost): a run that dies three times is recorded as failed.
#: A run that fails for its own reasons (a refused scene, an unstable run) is not retried.
MAX_RETRIES = 2


class Task(NamedTuple):
    """One run of a study, as the client submits it (picklable: it travels to a worker).

    Attributes
    ----------
    name : str
        The run's name in the study (``seed_3``); its folder is ``run_dir``.
    scene_path : str
        The scene file (the worker reads it: a shared filesystem).
    overrides : dict
        ``{section.key: text}`` this run sets.
    run_dir : str
        Where the worker writes the run.
    engine : str
    scene_hash : str
        What identifies the run: the hash of its resolved scene and engine
        (:func:`geodem.workflows.batch.job_key`; a packing's own key for a packing). The
        worker computes it again; a worker that resolves another scene (another geodem,
        another scene file) is told apart by it.
    """
    name: str
    scene_path: str
    overrides: dict
    run_dir: str
    engine: str
    scene_hash: str


class Outcome(NamedTuple):
    """What a job function returns on the worker: its status (``done``, ``done
    (no_failure)``, ``failed: ...``), the result's values (result.json's scalars and
    nested sections such as ``failure``; ``{}`` without a result), its wall time [s] and the
    scene hash the worker computed."""
    status: str
    metrics: dict
    wall: Optional[float]
    scene_hash: str


class Finished(NamedTuple):
    """A run as the study's table records it.

    Attributes
    ----------
    name : str
    overrides : dict
    status : str
        ``done``, ``done (<result status>)``, ``done (skipped: finished)``, ``failed: ...``
        or ``not finished (interrupted)``.
    metrics : dict
        result.json's values (:class:`Outcome`); ``{}`` without a result.
    wall : float or None
        Seconds the run took where it ran (None: not run, or its time is unknown).
    scene_hash : str
    retries : int or None
        Times it was started again after its worker died; None where it was not run
        by this study (skipped as finished, or interrupted).
    """
    name: str
    overrides: dict
    status: str
    metrics: dict
    wall: Optional[float]
    scene_hash: str
    retries: Optional[int]

    @property
    def ok(self):
        """Whether the run gave a result (result.json's status ``ok``)."""
        return self.metrics.get("status") == "ok"

    @property
    def failed(self):
        return self.status.startswith("failed")


def finished(task, outcome, retries):
    """The :class:`Finished` of ``task`` from the worker's ``outcome``; a worker that
    computed another scene hash ran another scene than the study asked for, and its result
    is refused."""
    if outcome.scene_hash and outcome.scene_hash != task.scene_hash:
        return Finished(task.name, task.overrides,
                        f"failed: the worker resolved another scene (hash "
                        f"{outcome.scene_hash}, the study's {task.scene_hash}): another "
                        "geodem or another scene file on the worker", {}, outcome.wall,
                        outcome.scene_hash, retries)
    return Finished(task.name, task.overrides, outcome.status, outcome.metrics, outcome.wall,
                    outcome.scene_hash, retries)


def failed(task, why, retries, wall=None):
    """A :class:`Finished` of a run that gave no outcome (``why``: what happened to it)."""
    return Finished(task.name, task.overrides, f"failed: {why}", {}, wall, task.scene_hash,
                    retries)


class Cancelled(GeodemError):
    """The study that asked for a run cancelled it (Ctrl-C of a study on a cluster): the run
    stops at its next history row, its directory keeping what it wrote."""


def never():
    """The stop check of a run nobody can cancel mid-way (the local pool ends its workers'
    processes instead)."""
    return False
