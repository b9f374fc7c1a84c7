"""The Dask executor: a study's runs as tasks of a ``dask.distributed`` scheduler.

``--scheduler ADDRESS`` connects to a running scheduler (its workers on a cluster, started
by ``dask-jobqueue`` or by hand: docs/studies_on_dask.md); ``--scheduler local:N`` starts a
``LocalCluster`` of N worker processes on this machine, one thread each, every listener on
127.0.0.1 and no dashboard. The workers write the run directories themselves, so the
study's folder must be on a filesystem they share with the client.

Faults. A worker that dies while it runs a run of the study is heard (the scheduler's
``remove-worker`` event, which every scheduler publishes, or the run's ``KilledWorker``
error) and said, and the run runs again on another worker, at most
:data:`~geodem.workflows.executors.records.MAX_RETRIES` times; then it is recorded as failed.
A LocalCluster's scheduler gives a run up at the first death (``allowed-failures = 0``) and
the study submits it anew when a worker is free; an external scheduler may reschedule it
itself (its own ``allowed-failures``), the study still counting. At most one run per worker
thread is on the scheduler at a time, so a death concerns the run that was running. A run
that fails for its own reasons returns its status and is not retried. Ctrl-C cancels the
study's tasks (a running one stops at its next history row, :func:`cancelled`) and closes a
LocalCluster it started; an external scheduler is left running.

dask is imported here only, and only when a study asks for it (``geodem --help`` stays fast).
"""
import queue
import sys

from .records import MAX_RETRIES, failed, finished

#: Seconds to reach a scheduler before ``--scheduler ADDRESS`` is refused.
CONNECT_TIMEOUT_S = 10
#: Longest wait for news of the runs before the study looks whether workers came or went
#: (a finished run or a death wakes it at once).
POLL_S = 1.0


def dask_setup(worker):
    """Worker preload of the LocalCluster: Ctrl-C in a terminal reaches the whole process
    group, and the study decides (it closes the cluster), not each worker."""
    import signal
    import threading
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)


def cancelled():
    """True in a task whose study cancelled it (the worker marks a running task it was told
    to forget ``cancelled``; it cannot stop the thread, so the run asks)."""
    try:
        from distributed import get_worker
        worker = get_worker()
        ts = worker.state.tasks.get(worker.get_current_task())
    except (ImportError, ValueError, AttributeError):
        return False
    return ts is None or ts.state in ("cancelled", "released", "forgotten")


def run_on_worker(job, task):
    """What a worker runs for one task: ``job(task, cancelled)``, on one numba thread
    unless the worker's environment says otherwise."""
    import os
    if "numba" not in sys.modules:
        os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    return job(task, cancelled)


def local_cluster(n_workers):
    """A LocalCluster of ``n_workers`` processes of one thread, on loopback, no dashboard."""
    import logging

    import dask
    from distributed import LocalCluster
    # the scheduler gives a run up at its worker's first death (KilledWorker): the study runs
    # it again when a worker is free, so that it never waits queued behind another run on a
    # worker (where that one's death would count as its own)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                               host="127.0.0.1", dashboard_address=None,
                               # the scheduler's HTTP routes (no dashboard) on a free
                               # loopback port, not on 8787 of someone else's dashboard
                               scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                               env={"NUMBA_NUM_THREADS": "1"},
                               preload=["geodem.workflows.executors.dask_cluster"],
                               silence_logs=logging.ERROR)
    # its scheduler (in this process) logs each death as a task "marked as failed": the
    # study says what happens instead (the run runs again)
    logging.getLogger("distributed.scheduler").setLevel(logging.CRITICAL)
    return cluster


class DaskExecutor:
    """A study's runs on a ``dask.distributed`` scheduler (:meth:`local` or :meth:`connect`).

    Parameters
    ----------
    client : distributed.Client
    cluster : distributed.LocalCluster, optional
        The cluster this executor started (closed with it); None for an external scheduler
        (left running).
    """
    name = "dask"

    def __init__(self, client, cluster=None):
        self.client, self.cluster = client, cluster
        self._submitted = 0

    @classmethod
    def local(cls, n_workers):
        """Start a LocalCluster of ``n_workers`` and connect to it."""
        from distributed import Client
        cluster = local_cluster(n_workers)
        try:
            return cls(Client(cluster, set_as_default=False), cluster)
        except BaseException:
            cluster.close()
            raise

    @classmethod
    def connect(cls, address):
        """Connect to the scheduler at ``address``; a :class:`~geodem.errors.SceneError`
        naming ``--scheduler`` where it cannot be reached."""
        from distributed import Client

        from ...errors import SceneError
        try:
            client = Client(address, timeout=CONNECT_TIMEOUT_S, set_as_default=False)
        except (OSError, ValueError, TypeError) as exc:
            # OSError covers the timeout of an address nobody listens on
            first = (str(exc).splitlines() or [type(exc).__name__])[0]
            raise SceneError("--scheduler", f"cannot reach a Dask scheduler at {address!r} "
                             f"within {CONNECT_TIMEOUT_S} s: {first}") from None
        return cls(client)

    def describe(self):
        n = len(self.client.scheduler_info(n_workers=-1).get("workers", {}))
        where = ("a LocalCluster on 127.0.0.1" if self.cluster is not None
                 else f"the scheduler {self.client.scheduler.address}")
        return f"{n} Dask worker{'s' if n != 1 else ''} of {where}"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Disconnect; close the LocalCluster this executor started (its workers end)."""
        try:
            self.client.close()
        finally:
            if self.cluster is not None:
                self.cluster.close()

    def run(self, tasks, job, on_done, notify):
        """Run every task; ``on_done(Finished)`` as each ends, ``notify(line)`` of a retry.

        At most one run per worker thread is on the scheduler at a time (the next goes as
        one ends), so that a worker holds only the run it is running and queued runs wait
        here. On Ctrl-C (or SIGTERM) the study's tasks are cancelled before the interrupt
        goes on.
        """
        import collections
        # what the client's threads hear, in order: ("done", future) as a run ends and
        # ("death", worker, keys) as a worker leaves unexpectedly; the loop below waits on it
        events = queue.SimpleQueue()

        def heard(event):
            _, msg = event
            if isinstance(msg, dict) and msg.get("action") == "remove-worker" \
                    and not msg.get("expected"):
                events.put(("death", msg.get("worker", "a worker"),
                            set(msg.get("processing-tasks", ()))))

        self.client.subscribe_topic("all", heard)
        waiting, pending = collections.deque(tasks), {}
        count = _Deaths(notify)
        try:
            while waiting or pending:
                self._top_up(waiting, pending, events, job)
                try:
                    event = events.get(timeout=POLL_S)
                except queue.Empty:
                    continue
                if event[0] == "death":
                    for fut in [f for f in pending if f.key in event[2]]:
                        if count.died(pending[fut].name, fut.key, event[1]) > MAX_RETRIES:
                            self.client.cancel([fut], force=True)   # ends "cancelled"
                    continue
                fut = event[1]
                task = pending.pop(fut, None)
                if task is None:
                    continue
                if count.again(task, fut):
                    waiting.appendleft(task)
                else:
                    on_done(_finished(fut, task, count.n.get(task.name, 0)))
        except BaseException:
            self.client.cancel(list(pending), force=True)
            raise
        finally:
            self.client.unsubscribe_topic("all")

    def _top_up(self, waiting, pending, events, job):
        """Submit waiting runs while the workers have more threads than runs of ours."""
        if not waiting:
            return
        free = max(1, sum(self.client.nthreads().values())) - len(pending)
        for _ in range(min(free, len(waiting))):
            task = waiting.popleft()
            self._submitted += 1
            key = f"geodem-{task.name}-{task.scene_hash}-{self._submitted}-{self.client.id}"
            fut = self.client.submit(run_on_worker, job, task, key=key, pure=False)
            pending[fut] = task
            fut.add_done_callback(lambda f: events.put(("done", f)))


class _Deaths:
    """How often the worker of each run died, each death counted once whether it is heard
    as the scheduler's event or as the run's KilledWorker error, and said."""

    def __init__(self, notify):
        self.notify = notify
        self.n = {}
        self.seen = set()

    def died(self, name, key, worker):
        """Count a death (once per attempt and worker); the run's deaths so far."""
        if (key, worker) not in self.seen:
            self.seen.add((key, worker))
            n = self.n[name] = self.n.get(name, 0) + 1
            self.notify(f"{name}: the worker running it ({worker}) died" + (
                f"; it runs again (retry {n} of {MAX_RETRIES})" if n <= MAX_RETRIES
                else f" {n} times: not run again"))
        return self.n.get(name, 0)

    def again(self, task, fut):
        """Whether ``fut`` ended with its worker's death (the scheduler gave up on it:
        KilledWorker) and may run again: it is then submitted anew."""
        if fut.status != "error":
            return False
        from distributed import KilledWorker
        exc = fut.exception()
        if not isinstance(exc, KilledWorker):
            return False
        worker = getattr(exc.last_worker, "address", "a worker")
        return self.died(task.name, fut.key, worker) <= MAX_RETRIES


def _finished(fut, task, deaths):
    """The :class:`Finished` of a future that is done (finished, erred or cancelled)."""
    retries = min(deaths, MAX_RETRIES)
    if fut.status == "finished":
        return finished(task, fut.result(), retries)
    if fut.status == "cancelled" or deaths > MAX_RETRIES:
        why = (f"its worker died {deaths} times (retried {retries} times)" if deaths
               else "cancelled on the scheduler (by another client)")
        return failed(task, why, retries)
    exc = fut.exception()
    first = (str(exc).splitlines() or [""])[0]
    return failed(task, f"on the worker: {type(exc).__name__}: {first}", retries)
