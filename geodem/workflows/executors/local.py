"""The local executor (the default): a process pool on this machine, one spawned process
per run.

Workers ignore Ctrl-C (the study decides: on Ctrl-C or SIGTERM it ends them at once and
queued runs never start) and end when the study's process ends, however it ends. A worker
that dies mid-run (killed, out of memory) has its run started again, at most
:data:`~geodem.workflows.executors.records.MAX_RETRIES` times.
"""
import multiprocessing
import time

from .records import MAX_RETRIES, failed, finished, never


def _die_with_parent(parent_pid):
    """Make this worker end when the study's process ends, however it ends.

    Linux delivers SIGTERM at the parent's death (the engines' own
    :func:`geodem.engines.external.die_with_parent`); elsewhere, and as a
    backstop, a thread notices the parent is gone.
    """
    import os
    import threading

    from ...engines.external import die_with_parent
    die_with_parent()
    if os.getppid() != parent_pid:   # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker(queue, parent_pid, job, task):
    """Process body of one run: the parent decides about interrupts, not the worker."""
    import os
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the workers share the machine's cores: one thread each (numba reads this when
    # a job first loads it), or spinning OpenMP threads wait for each other's cores
    os.environ["NUMBA_NUM_THREADS"] = "1"
    _die_with_parent(parent_pid)
    queue.put((task.name, job(task, never)))


def exit_reason(code):
    """How a worker process ended, in words (``code``: its exit code, -N for signal N)."""
    import signal
    if code is not None and code < 0:
        try:
            return f"was killed by {signal.Signals(-code).name}"
        except ValueError:
            return f"was killed by signal {-code}"
    return f"exited with code {code}"


class LocalPool:
    """At most ``processes`` spawned worker processes on this machine.

    Parameters
    ----------
    processes : int
        Runs at a time (``-j``).
    """
    name = "local"

    def __init__(self, processes=1):
        self.processes = max(1, int(processes))

    def describe(self):
        return f"{self.processes} process{'es' if self.processes > 1 else ''}"

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def close(self):
        """Nothing outlives :meth:`run`: its workers end with it."""

    def run(self, tasks, job, on_done, notify):
        """Run every task; ``on_done(Finished)`` as each ends, ``notify(line)`` of a retry.

        ``job(task, stop) -> Outcome`` is what each worker does (a module-level function:
        the workers are spawned), e.g. :func:`geodem.workflows.batch.run_job`. On Ctrl-C
        (SIGINT to the study's process or its process group) the running workers are
        terminated at once and queued runs never start; their run directories keep what
        was written (no result.json), so a rerun redoes exactly them.
        """
        import os
        import queue as queue_mod
        # spawn, not fork: a parent that has run numba's OpenMP kernels
        # cannot fork safely (the workers die with a broken pool).
        ctx = multiprocessing.get_context("spawn")
        results = ctx.Queue()
        pending = list(tasks)
        running, retries = {}, {}
        try:
            while pending or running:
                while pending and len(running) < self.processes:
                    task = pending.pop(0)
                    proc = ctx.Process(target=_worker, args=(results, os.getpid(), job, task),
                                       daemon=True)
                    proc.start()
                    running[task.name] = (proc, task)
                try:
                    name, outcome = results.get(timeout=0.5)
                except queue_mod.Empty:
                    for name, (proc, task) in list(running.items()):
                        if not proc.is_alive() and results.empty():
                            proc.join()
                            del running[name]
                            self._died(task, proc.exitcode, retries, pending, on_done, notify)
                    continue
                proc, task = running.pop(name)
                proc.join()
                on_done(finished(task, outcome, retries.get(name, 0)))
        finally:
            _end([proc for proc, _ in running.values()])

    @staticmethod
    def _died(task, code, retries, pending, on_done, notify):
        """The worker of ``task`` ended without a result: run it again first, or (after
        :data:`MAX_RETRIES`) record it as failed."""
        n = retries.get(task.name, 0)
        why = f"its worker process {exit_reason(code)}"
        if n < MAX_RETRIES:
            retries[task.name] = n + 1
            notify(f"{task.name}: {why} mid-run; running it again (retry {n + 1} of "
                   f"{MAX_RETRIES})")
            pending.insert(0, task)
            return
        on_done(failed(task, f"its worker process died {n + 1} times (the last "
                             f"{exit_reason(code)}; retried {n} times)", n))


def _end(procs):
    """Terminate worker processes, and kill those that do not end within 10 s."""
    for proc in procs:
        proc.terminate()
    for proc in procs:
        proc.join(timeout=10)
        if proc.is_alive():
            proc.kill()
