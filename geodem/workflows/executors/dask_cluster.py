"""The Dask executor: a study's runs as tasks of a ``dask.distributed`` scheduler.

``--scheduler ADDRESS`` connects to a running scheduler (its workers on a cluster, started
by ``dask-jobqueue`` or by hand: docs/studies_on_dask.md); ``--scheduler local:N`` starts a
``LocalCluster`` of N worker processes on this machine, one thread each, every listener on
127.0.0.1 and no dashboard. The workers write the run directories themselves, so the
study's folder must be on a filesystem they share with the client.

Faults. A worker that dies while a run is given to it (the scheduler's ``remove-worker``
event, which every scheduler publishes) is heard here and said, and the scheduler gives the
run to another worker; after :data:`~geodem.workflows.executors.records.MAX_RETRIES` retries
the run is cancelled and recorded as failed (a LocalCluster's scheduler is told the same
bound: ``allowed-failures``). A run that fails for its own reasons returns its status and is
not retried. Ctrl-C cancels the study's tasks (queued ones never start; a running one stops
at its next history row, :func:`cancelled`) and closes a LocalCluster it started; an
external scheduler is left running.

dask is imported here only, and only when a study asks for it (``geodem --help`` stays fast).
"""
import queue
import sys

from .records import MAX_RETRIES, failed, finished

#: Seconds to reach a scheduler before ``--scheduler ADDRESS`` is refused.
CONNECT_TIMEOUT_S = 10
#: Seconds between two looks at the deaths heard and the runs finished.
POLL_S = 0.2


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
    with dask.config.set({"distributed.scheduler.allowed-failures": MAX_RETRIES,
                          # a one-thread worker holds one run, not a second one queued:
                          # a worker's death then concerns the run it was running only
                          "distributed.scheduler.worker-saturation": 1.0}):
        return LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                            host="127.0.0.1", dashboard_address=None,
                            # the scheduler's HTTP routes (no dashboard) on a free
                            # loopback port, not on 8787 of someone else's dashboard
                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"},
                            env={"NUMBA_NUM_THREADS": "1"},
                            preload=["geodem.workflows.executors.dask_cluster"],
                            silence_logs=logging.ERROR)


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

        On Ctrl-C (or SIGTERM) the study's tasks are cancelled before the interrupt goes on.
        """
        import time

        from distributed import as_completed
        deaths = queue.SimpleQueue()

        def heard(event):
            _, msg = event
            if isinstance(msg, dict) and msg.get("action") == "remove-worker" \
                    and not msg.get("expected"):
                deaths.put((msg.get("worker", "a worker"), set(msg.get("processing-tasks", ()))))

        self.client.subscribe_topic("all", heard)
        pending = self._submit(tasks, job)
        by_key = {fut.key: fut for fut in pending}
        died = dict.fromkeys(by_key, 0)
        # this client's loop, not a default client's (the study sets none)
        ready = as_completed(list(pending), loop=self.client.loop)
        try:
            while pending:
                self._hear(deaths, by_key, pending, died, notify)
                done = ready.next_batch(block=False)
                if not done:
                    time.sleep(POLL_S)
                for fut in done:
                    on_done(_finished(fut, pending.pop(fut), died[fut.key]))
        except BaseException:
            self.client.cancel(list(pending), force=True)
            raise
        finally:
            self.client.unsubscribe_topic("all")

    def _submit(self, tasks, job):
        """{future: task}, in the tasks' order (the scheduler runs the earlier first)."""
        pending = {}
        for task in tasks:
            self._submitted += 1
            key = f"geodem-{task.name}-{task.scene_hash}-{self._submitted}-{self.client.id}"
            pending[self.client.submit(run_on_worker, job, task, key=key, pure=False)] = task
        return pending

    def _hear(self, deaths, by_key, pending, died, notify):
        """Say each death of a worker that held a run of ours; cancel a run past its
        retries (its future then ends ``cancelled``)."""
        while True:
            try:
                worker, keys = deaths.get_nowait()
            except queue.Empty:
                return
            for key in keys & set(by_key):
                fut = by_key[key]
                if fut not in pending:
                    continue
                died[key] += 1
                name = pending[fut].name
                if died[key] <= MAX_RETRIES:
                    notify(f"{name}: the worker it was given to ({worker}) died mid-run; the "
                           f"scheduler runs it again (retry {died[key]} of {MAX_RETRIES})")
                else:
                    notify(f"{name}: its worker died {died[key]} times: not retried again")
                    self.client.cancel([fut], force=True)


def _finished(fut, task, deaths):
    """The :class:`Finished` of a future that is done (finished, erred or cancelled)."""
    retries = min(deaths, MAX_RETRIES)
    if fut.status == "finished":
        return finished(task, fut.result(), retries)
    if fut.status == "cancelled":
        why = (f"its worker died {deaths} times (retried {retries} times)" if deaths
               else "cancelled on the scheduler (by another client)")
        return failed(task, why, retries)
    exc = fut.exception()
    from distributed import KilledWorker
    if isinstance(exc, KilledWorker):
        n = max(deaths, retries + 1)
        return failed(task, f"its worker died {n} times (retried {n - 1} times; the "
                            "scheduler's allowed-failures)", min(n - 1, MAX_RETRIES))
    first = (str(exc).splitlines() or [""])[0]
    return failed(task, f"on the worker: {type(exc).__name__}: {first}", retries)
