"""The one local process pool every study submits its runs to (batch, series, stone
series, envelope, the packings they share).

Workers are spawned processes that ignore Ctrl-C (the parent decides) and end
when the parent ends, however it ends.
"""
import multiprocessing
import time
from pathlib import Path


def _die_with_parent(parent_pid):
    """Make this worker end when the batch process ends, however it ends.

    Linux delivers SIGTERM at the parent's death (the engines' own
    :func:`geodem.engines.external.die_with_parent`); elsewhere, and as a
    backstop, a thread notices the parent is gone.
    """
    import os
    import threading

    from ..engines.external import die_with_parent
    die_with_parent()
    if os.getppid() != parent_pid:   # the parent died before prctl took effect
        os._exit(1)

    def watch():
        while os.getppid() == parent_pid:
            time.sleep(1.0)
        os._exit(1)

    threading.Thread(target=watch, daemon=True).start()


def _worker(queue, parent_pid, name, scene_path, overrides, run_dir, engine, job):
    """Process body of one job: the parent decides about interrupts, not the worker."""
    import os
    import signal
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    # the workers share the machine's cores: one thread each (numba reads this when
    # a job first loads it), or spinning OpenMP threads wait for each other's cores
    os.environ["NUMBA_NUM_THREADS"] = "1"
    _die_with_parent(parent_pid)
    queue.put((name,) + job(scene_path, overrides, run_dir, engine))


def run_parallel(jobs, out_dir, scene_path, engine, n_proc, on_done, job):
    """Run ``jobs`` [(name, overrides)] in at most ``n_proc`` worker processes.

    ``job(scene_path, overrides, run_dir, engine) -> (status, metrics, wall)``
    is what each worker does (a module-level function: the workers are
    spawned), e.g. :func:`geodem.workflows.batch.run_job`.

    ``on_done(name, status, metrics, wall)`` is called as each job ends. On
    Ctrl-C (SIGINT to the batch process or its process group) the running
    workers are terminated at once and queued jobs never start; their run
    directories keep what was written (no result.json), so a re-run redoes
    exactly them. A worker also ends when the batch process is killed.
    """
    import os
    import queue as queue_mod
    # spawn, not fork: a parent that has run numba's OpenMP kernels
    # cannot fork safely (the workers die with a broken pool).
    ctx = multiprocessing.get_context("spawn")
    results = ctx.Queue()
    pending = list(jobs)
    running = {}
    try:
        while pending or running:
            while pending and len(running) < max(1, int(n_proc)):
                name, ov = pending.pop(0)
                proc = ctx.Process(target=_worker, args=(results, os.getpid(), name,
                                                         str(scene_path), ov,
                                                         str(Path(out_dir) / name), engine,
                                                         job),
                                   daemon=True)
                proc.start()
                running[name] = proc
            try:
                name, status, metrics, wall = results.get(timeout=0.5)
            except queue_mod.Empty:
                for name, proc in list(running.items()):
                    if not proc.is_alive() and results.empty():
                        proc.join()
                        del running[name]
                        on_done(name, f"failed: worker exited with code {proc.exitcode}",
                                {}, None)
                continue
            running.pop(name).join()
            on_done(name, status, metrics, wall)
    finally:
        for proc in running.values():
            proc.terminate()
        for proc in running.values():
            proc.join(timeout=10)
            if proc.is_alive():
                proc.kill()
