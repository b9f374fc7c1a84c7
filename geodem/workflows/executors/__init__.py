"""The one way a study runs its many independent runs: an executor.

Every multi-run workflow (batch, series, the stone series, envelope, the seed packings,
calibrate and sensitivity through :func:`geodem.workflows.measure.measure`) hands its runs
to an executor as :class:`~.records.Task` records and gets each back as a
:class:`~.records.Finished` record; none keeps a pool of its own. Two executors share one
interface::

    with open_executor(scheduler=None, jobs=2) as ex:     # or scheduler="local:2" / ADDRESS
        ex.describe()                                     # "2 processes"
        ex.run(tasks, job, on_done, notify)               # on_done(Finished) per run

- :class:`~.local.LocalPool` (the default): spawned processes on this machine (``-j N``);
- :class:`~.dask_cluster.DaskExecutor`: a ``dask.distributed`` scheduler (``--scheduler
  ADDRESS``) or a LocalCluster of N processes it starts (``--scheduler local:N``).

``job(task, stop) -> Outcome`` is a module-level function (it travels to the worker by
name); ``stop()`` says whether the study cancelled the run, which a long run asks between
history rows. What finished, what is skipped as finished (by the scene hash) and the
progress lines are the workflows' (:mod:`geodem.workflows.batch`), the same for both.
"""
import re

from ...errors import SceneError
from .records import MAX_RETRIES, Cancelled, Finished, Outcome, Task  # noqa: F401 - the API

_LOCAL = re.compile(r"^local:(\d+)$")
#: What an address of a running scheduler looks like: [protocol://]host:port.
_ADDRESS = re.compile(r"^([a-z][a-z0-9+]*://)?[^\s:/]+:\d{1,5}$|^[a-z][a-z0-9+]*://\S+$")


def parse_scheduler(text):
    """``("local", n)`` of ``local:N``, or ``("address", text)`` of a scheduler's address;
    a :class:`~geodem.errors.SceneError` naming ``--scheduler`` otherwise."""
    text = (text or "").strip()
    m = _LOCAL.match(text)
    if m:
        n = int(m.group(1))
        if n < 1:
            raise SceneError("--scheduler", f"local:N needs at least one worker (got {text!r})")
        return "local", n
    if text.startswith("local"):
        raise SceneError("--scheduler", f"{text!r}: give local:N, N worker processes on this "
                                        "machine (e.g. local:2)")
    if not _ADDRESS.match(text):
        raise SceneError("--scheduler", f"{text!r} is neither local:N nor a scheduler's "
                                        "address (tcp://HOST:PORT)")
    return "address", text


def open_executor(scheduler=None, jobs=1):
    """The executor of a study: the local pool of ``jobs`` processes, or for ``scheduler``
    (``local:N`` or an address, :func:`parse_scheduler`) a Dask one; a context manager
    that leaves the cluster as it found it.

    Raises
    ------
    SceneError
        A bad ``--scheduler`` value, an unreachable scheduler, or dask not installed.
    """
    if scheduler is None:
        from .local import LocalPool
        return LocalPool(jobs)
    kind, value = parse_scheduler(scheduler)
    try:
        import distributed  # noqa: F401 - only to say it is missing, in one line
    except ImportError:
        raise SceneError("--scheduler", "needs dask.distributed: pip install "
                                        "'geodem[studies]' (or dask distributed)") from None
    from .dask_cluster import DaskExecutor
    return DaskExecutor.local(value) if kind == "local" else DaskExecutor.connect(value)


def run_study(executor, tasks, job, on_done, quiet=False, label=""):
    """Run ``tasks`` on ``executor`` with the study's progress (:class:`~.progress.Progress`:
    one line per finished run, done/total and the time left; retries said on stderr).

    ``on_done(Finished)`` is called for each run as it ends, before its progress line.
    """
    from .progress import Progress
    if not tasks:
        return
    progress = Progress(len(tasks), label, quiet)

    def done(run):
        on_done(run)
        progress.done(run)

    try:
        executor.run(tasks, job, done, progress.note)
    finally:
        progress.close()
