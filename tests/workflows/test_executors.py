"""The study executors: the local pool and Dask run a study's runs the same way (the same
tables, resume by scene hash, a dead worker's run retried, Ctrl-C) -- Dask against a real
LocalCluster, and against real ``dask scheduler`` / ``dask worker`` processes on loopback."""
import csv
import importlib.util
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from geodem.workflows.executors import MAX_RETRIES, Outcome, Task, run_study
from geodem.workflows.executors.local import LocalPool

ROOT = Path(__file__).resolve().parents[2]
needs_dask = pytest.mark.skipif(
    importlib.util.find_spec("distributed") is None,
    reason="dask.distributed is not installed (pip install 'geodem[studies]'): the Dask "
           "executor is not tested here")
#: Columns and rows that are the clock's, not the model's (they differ between two runs of
#: one executor too).
TIMING = ("batch_wall_time_s", "wall_time_s")


# -- helpers: processes, listeners, tables --------------------------------------------------

def _alive(pid):
    try:
        with open(f"/proc/{pid}/stat") as fh:          # a zombie is gone for our purpose
            return fh.read().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _wait_gone(pids, timeout=10):
    t0 = time.time()
    while any(_alive(p) for p in pids) and time.time() - t0 < timeout:
        time.sleep(0.2)
    return [p for p in pids if _alive(p)]


def _holders(folder):
    """Processes that hold a file under ``folder`` open (a run's log.txt while it runs)."""
    found = set()
    for d in Path("/proc").iterdir():
        if not d.name.isdigit():
            continue
        try:
            if any(os.readlink(f).startswith(str(folder)) for f in (d / "fd").iterdir()):
                found.add(int(d.name))
        except OSError:
            pass
    return found


def _rows(path, drop=TIMING):
    """A CSV's rows without the clock's columns."""
    with open(path, newline="") as fh:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(fh)]


def _interruptible():
    """preexec_fn: the child takes SIGINT as a terminal's Ctrl-C, whatever pytest passed on."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _geodem(*args, **kw):
    return subprocess.Popen([sys.executable, "-m", "geodem", *map(str, args)], cwd=ROOT,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, **kw)


def _wait_for(pred, timeout=120, what="the condition"):
    t0 = time.time()
    while not pred():
        if time.time() - t0 > timeout:
            raise AssertionError(f"{what} did not happen within {timeout} s")
        time.sleep(0.1)


@pytest.fixture(scope="module")
def dask_executor():
    """One LocalCluster of 2 workers for the tests that only run on it."""
    pytest.importorskip("distributed", reason="dask.distributed is not installed")
    from geodem.workflows.executors.dask_cluster import DaskExecutor
    with DaskExecutor.local(2) as ex:
        yield ex


def _executor(kind):
    if kind == "local":
        return LocalPool(2)
    from geodem.workflows.executors.dask_cluster import DaskExecutor
    return DaskExecutor.local(2)


# -- jobs the workers run (module level: they travel to the workers by name) ----------------

def dying_job(task, stop):
    """``once``: its worker dies the first time (SIGKILL of its own process, mid-task), then
    it runs for real; ``always``: its worker dies every time; ``refused``: fails for its own
    reasons. Each start leaves a file ``start_N`` in ``<run dir>.starts`` beside the run
    directory (a run refuses a folder with files of someone else's)."""
    from geodem.workflows.batch import run_job
    starts = Path(task.run_dir + ".starts")
    starts.mkdir(parents=True, exist_ok=True)
    n = len(list(starts.glob("start_*")))
    (starts / f"start_{n}").touch()
    if task.name == "always" or (task.name == "once" and n == 0):
        os.kill(os.getpid(), signal.SIGKILL)
    if task.name == "refused":
        return Outcome("failed: SceneError: refused", {}, 0.0, task.scene_hash)
    return run_job(task, stop)


# -- the tests ------------------------------------------------------------------------------

def test_the_commands_load_no_dask_without_scheduler():
    """`geodem --help` stays fast: dask is imported by --scheduler alone."""
    code = ("import sys\n"
            "from geodem.cli.main import build_parser; build_parser()\n"
            "from geodem.cli import batch, series, stones, envelope, calibrate, sensitivity, common\n"
            "from geodem.workflows import batch, packings, measure, executors\n"
            "executors.open_executor(None, 2)\n"
            "print(sorted({m.split('.')[0] for m in sys.modules} & {'dask', 'distributed'}))")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          cwd=ROOT)
    assert done.returncode == 0, done.stderr
    assert done.stdout.strip() == "[]"


@pytest.mark.parametrize("value, says", [
    ("local:0", "at least one worker"), ("local", "give local:N"), ("local:x", "give local:N"),
    ("nowhere", "neither local:N nor"), ("", "neither local:N nor")])
def test_a_bad_scheduler_is_one_line_and_leaves_no_folder(value, says, tmp_path, capsys,
                                                         small_rock_scene):
    from geodem.cli.main import main
    out = tmp_path / "s"
    assert main(["series", str(small_rock_scene), "--seeds", "1", "--scheduler", value,
                 "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler" in err and says in err, err
    assert not out.exists()


def test_j_and_scheduler_exclude_each_other(tmp_path, capsys, small_rock_scene):
    from geodem.cli.main import main
    assert main(["batch", str(small_rock_scene), "--table", str(tmp_path / "t.csv"),
                 "--scheduler", "local:2", "-j", "2", "-o", str(tmp_path / "b")]) == 2
    assert "-j: sets the local pool's processes" in capsys.readouterr().err


@needs_dask
def test_an_unreachable_scheduler_is_one_line_and_leaves_no_folder(tmp_path, capsys,
                                                                  small_rock_scene,
                                                                  monkeypatch):
    import socket

    from geodem.cli.main import main
    from geodem.workflows.executors import dask_cluster
    monkeypatch.setattr(dask_cluster, "CONNECT_TIMEOUT_S", 1)
    with socket.socket() as s:                        # a port nobody listens on
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    for command in (["series", str(small_rock_scene), "--seeds", "1"],
                    ["calibrate", str(small_rock_scene), "--target", "E=30GPa", "--free",
                     "material.youngs_modulus"]):
        out = tmp_path / command[0]
        assert main(command + ["--scheduler", f"tcp://127.0.0.1:{port}", "-o", str(out)]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "--scheduler: cannot reach" in err, err
        assert not out.exists()


@needs_dask
@pytest.mark.parametrize("kind", ["local", "dask"])
def test_a_worker_that_dies_mid_run_is_retried_and_the_study_says_so(kind, tmp_path,
                                                                    small_rock_scene, capsys):
    """A run whose worker process is killed mid-task runs again on another and finishes;
    one whose worker dies every time is failed after MAX_RETRIES retries (the others go
    on); one that fails for its own reasons is recorded once, not retried."""
    from geodem.workflows.batch import job_key
    tasks = [Task(n, str(small_rock_scene), {}, str(tmp_path / n), "reference",
                  job_key(small_rock_scene, {}, "reference")) for n in ("once", "always",
                                                                       "refused")]
    got = {}
    with _executor(kind) as ex:
        run_study(ex, tasks, dying_job, lambda run: got.update({run.name: run}))
    err = capsys.readouterr().err
    once, always, refused = got["once"], got["always"], got["refused"]
    assert once.status.startswith("done") and once.retries == 1, once
    assert (tmp_path / "once" / "result.json").exists() and once.metrics["n_particles"] > 0
    assert "once: " in err and "retry 1 of 2" in err
    assert always.failed and always.retries == MAX_RETRIES and "died 3 times" in always.status
    assert len(list((tmp_path / "always.starts").glob("start_*"))) == MAX_RETRIES + 1
    assert refused.status == "failed: SceneError: refused" and refused.retries == 0
    assert len(list((tmp_path / "refused.starts").glob("start_*"))) == 1


@needs_dask
def test_a_finished_run_is_skipped_by_either_executor_and_a_changed_override_reruns_it(
        tmp_path, small_rock_scene, dask_executor):
    from geodem.workflows.batch import run_batch
    table = tmp_path / "table.csv"
    table.write_text("name,progressive.alpha\na,0\nb,1.5\n")
    out = tmp_path / "b"
    first = run_batch(small_rock_scene, table, out, executor=LocalPool(2), quiet=True)
    assert [r.status[:4] for r in first] == ["done", "done"] and first[0].retries == 0
    stamps = {n: (out / n / "result.json").stat().st_mtime_ns for n in "ab"}
    again = run_batch(small_rock_scene, table, out, executor=dask_executor, quiet=True)
    assert [r.status for r in again] == ["done (skipped: finished)"] * 2
    # the skipped runs keep their values, scene hash and the cost they had
    assert [r.metrics for r in again] == [r.metrics for r in first]
    assert [r.scene_hash for r in again] == [r.scene_hash for r in first]
    assert [r.wall for r in again] == [pytest.approx(r.wall, abs=1e-3) for r in first]
    table.write_text("name,progressive.alpha\na,0\nb,1.0\n")
    third = run_batch(small_rock_scene, table, out, executor=dask_executor, quiet=True)
    assert third[0].status == "done (skipped: finished)"
    assert third[1].status.startswith("done") and "skipped" not in third[1].status
    assert third[1].scene_hash != first[1].scene_hash
    assert (out / "a" / "result.json").stat().st_mtime_ns == stamps["a"]
    assert (out / "b" / "result.json").stat().st_mtime_ns != stamps["b"]
    fourth = run_batch(small_rock_scene, table, out, executor=LocalPool(1), quiet=True)
    assert [r.status for r in fourth] == ["done (skipped: finished)"] * 2
    assert json.loads((out / "b" / "job.json").read_text())["key"] == third[1].scene_hash


@needs_dask
@pytest.mark.slow
def test_both_executors_give_the_same_tables(tmp_path, small_rock_scene):
    """A two-seed series with -j 2 and with --scheduler local:2: the same summary.csv and
    series_summary.csv but for the clock's columns, the same history.csv byte for byte."""
    from geodem.cli.main import main
    for name, how in (("local", ["-j", "2"]), ("dask", ["--scheduler", "local:2"])):
        assert main(["series", str(small_rock_scene), "--seeds", "2", "-o",
                     str(tmp_path / name), "--quiet", *how]) == 0
    a, b = tmp_path / "local", tmp_path / "dask"
    assert _rows(a / "summary.csv") == _rows(b / "summary.csv")
    assert len(_rows(a / "summary.csv")) == 2
    assert [r for r in _rows(a / "series_summary.csv") if r["metric"] not in TIMING] == \
        [r for r in _rows(b / "series_summary.csv") if r["metric"] not in TIMING]
    for k in (1, 2):
        assert (a / f"seed_{k}" / "history.csv").read_bytes() == \
            (b / f"seed_{k}" / "history.csv").read_bytes()


@needs_dask
@pytest.mark.skipif(shutil.which("ss") is None, reason="needs ss (iproute2)")
def test_a_local_cluster_listens_on_loopback_only_and_serves_no_dashboard(dask_executor,
                                                                         descendants,
                                                                         listeners):
    import urllib.error
    import urllib.request
    pids = {os.getpid()} | descendants(os.getpid())
    found = listeners(pids)
    assert any(pid == os.getpid() for _, pid in found), found       # its scheduler
    assert len({pid for _, pid in found}) >= 3, found                # and two workers
    assert [a for a, _ in found if not a.startswith(("127.", "[::1]"))] == []
    port = dask_executor.client.scheduler_info()["services"]["dashboard"]
    with pytest.raises(urllib.error.HTTPError) as no_page:
        urllib.request.urlopen(f"http://127.0.0.1:{port}/status", timeout=10)
    assert no_page.value.code == 404
    assert {str(w["nthreads"]) for w in dask_executor.client.scheduler_info(
        n_workers=-1)["workers"].values()} == {"1"}
    assert set(dask_executor.client.run(lambda: os.environ["NUMBA_NUM_THREADS"]).values()) \
        == {"1"}


@needs_dask
@pytest.mark.slow
@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_a_dask_series_and_a_rerun_does_the_rest(tmp_path, small_rock_scene,
                                                              descendants):
    out = tmp_path / "s"
    argv = ["series", small_rock_scene, "--seeds", "4", "--scheduler", "local:2", "-o", out]
    proc = _geodem(*argv, start_new_session=True, preexec_fn=_interruptible)
    _wait_for(lambda: any(out.glob("seed_*/result.json")), what="a finished run")
    kids = descendants(proc.pid)
    os.killpg(proc.pid, signal.SIGINT)                  # what Ctrl-C in a terminal does
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err, err
    assert kids and _wait_gone(kids | {proc.pid}) == []
    rows = _rows(out / "summary.csv")
    # a run whose result.json was written as the study stopped may not have reached it:
    # the rerun takes it as finished all the same
    done = [p.parent.name for p in out.glob("seed_*/result.json")]
    assert 1 <= len(done) < 4 and len(rows) == 4
    assert all(r["job_status"] == "not finished (interrupted)" for r in rows
               if r["job"] not in done)
    assert all(r["job_status"] in ("done", "not finished (interrupted)") for r in rows)
    again = subprocess.run([sys.executable, "-m", "geodem", *map(str, argv)], cwd=ROOT,
                           capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert f"4 jobs, {len(done)} finished, {4 - len(done)} to run" in again.stdout
    assert all(r["job_status"].startswith("done") for r in _rows(out / "summary.csv"))


def _start_cluster(folder, n_workers):
    """``dask scheduler`` and ``dask worker`` processes of our own, each in a session of its
    own (as on a cluster: not the study's children), every listener on loopback; returns
    (address, [Popen])."""
    env = dict(os.environ, NUMBA_NUM_THREADS="1",
               PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in os.environ.get(
                   "PYTHONPATH", "").split(os.pathsep) if p]))
    file = folder / "scheduler.json"
    loop = ["--host", "127.0.0.1", "--no-dashboard", "--dashboard-address", "127.0.0.1:0"]
    procs = [subprocess.Popen(["dask", "scheduler", "--port", "0", "--scheduler-file", str(file),
                               *loop], env=env, start_new_session=True,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    _wait_for(file.exists, 60, "the scheduler file")
    procs += [subprocess.Popen(["dask", "worker", "--scheduler-file", str(file), "--nthreads",
                                "1", *loop], env=env, start_new_session=True,
                               stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
              for _ in range(n_workers)]
    address = json.loads(file.read_text())["address"]
    from distributed import Client
    with Client(address, timeout=30, set_as_default=False) as c:
        c.wait_for_workers(n_workers, timeout=60)
    return address, procs


def _stop_cluster(procs):
    for p in procs:
        os.killpg(p.pid, signal.SIGTERM)
    for p in procs:
        try:
            p.wait(timeout=20)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()


@needs_dask
@pytest.mark.slow
@pytest.mark.skipif(shutil.which("dask") is None or not sys.platform.startswith("linux"),
                    reason="needs the dask command and /proc")
def test_a_real_scheduler_retries_a_killed_workers_run_and_ctrl_c_leaves_it_running(
        tmp_path, small_rock_scene, descendants):
    """A worker SIGKILLed while it runs seed_1: the study says so, the scheduler gives the
    run to the other worker and the table completes. Ctrl-C of a second study: it exits 130
    and leaves no process of its own, its running runs stop within seconds (the scheduler
    and workers go on), and a rerun does only the runs without a result."""
    address, procs = _start_cluster(tmp_path, 2)
    try:
        out = tmp_path / "killed"
        slow = ["--set", "test.strain_rate=20"]
        proc = _geodem("series", small_rock_scene, "--seeds", "3", "--scheduler", address,
                       "-o", out, *slow)
        _wait_for(lambda: (out / "seed_1" / "history.csv").exists(), what="seed_1 running")
        worker = _holders(out / "seed_1")
        assert len(worker) == 1
        os.kill(worker.pop(), signal.SIGKILL)
        stdout, err = proc.communicate(timeout=300)
        assert proc.returncode == 0, err
        assert "seed_1: the worker running it" in err and "retry 1 of 2" in err
        rows = {r["job"]: r for r in _rows(out / "summary.csv")}
        assert rows["seed_1"]["job_retries"] == "1"
        assert all(r["job_status"] == "done" for r in rows.values())

        out = tmp_path / "stopped"
        # runs of ~10 s (20 1/s ends them in under a second), so the Ctrl-C lands mid-run
        argv = ["series", small_rock_scene, "--seeds", "3", "--scheduler", address, "-o", out,
                "--set", "test.strain_rate=1"]
        proc = _geodem(*argv, preexec_fn=_interruptible)
        _wait_for(lambda: len(_holders(out)) == 2, what="two runs running")
        kids = descendants(proc.pid)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=60)
        assert proc.returncode == 130 and "Traceback" not in err, err
        assert _wait_gone(kids | {proc.pid}) == []
        _wait_for(lambda: not _holders(out), 15, "the cancelled runs stopping")
        assert all(p.poll() is None for p in procs)                # the cluster runs on
        # A run may finish in the moment before the Ctrl-C lands (CI's machine is faster):
        # what counts is that the cancelled ones say so and the rerun does exactly the rest.
        seeds = sorted(out.glob("seed_*"))
        done = [d for d in seeds if (d / "result.json").exists()]
        cancelled = [d for d in seeds if d not in done and (d / "log.txt").exists()]
        assert len(done) < 3 and cancelled
        assert all("cancelled this run" in (d / "log.txt").read_text() for d in cancelled), \
            {d.name: (d / "log.txt").read_text()[-300:] for d in cancelled}
        again = subprocess.run([sys.executable, "-m", "geodem", *map(str, argv)], cwd=ROOT,
                               capture_output=True, text=True, timeout=300)
        assert again.returncode == 0, again.stderr
        assert f"3 jobs, {len(done)} finished, {3 - len(done)} to run" in again.stdout
    finally:
        _stop_cluster(procs)
