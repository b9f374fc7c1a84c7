"""Bad files and paths give one line and exit 2, never a traceback; killed runs keep their log."""
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from geodem.cli.main import main
from geodem.geometry import Box

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"


@pytest.fixture
def specimen_file(tmp_path):
    from geodem.specimen import Particles, Specimen
    p = tmp_path / "good.npz"
    Specimen(Particles(np.zeros((2, 3)) + [[0, 0, 0], [1, 0, 0]], np.ones(2), 2650.0),
             geometry=Box(lower_corner=(0, 0, 0), size=(2, 1, 1)),
             info={"youngs_modulus_Pa": 1e9}).save(p)
    return p


def _one_line_error(capsys, code, rc=2):
    assert code == rc
    err = capsys.readouterr().err
    assert err.startswith("geodem: error:") and "Traceback" not in err
    return err


def test_damaged_specimen_files_are_one_line_errors(tmp_path, specimen_file, capsys):
    data = specimen_file.read_bytes()
    (tmp_path / "truncated.npz").write_bytes(data[: len(data) // 2])
    (tmp_path / "garbage.npz").write_bytes(b"not a zip\n" * 10)
    np.savez(tmp_path / "partial.npz", format_version=1, pos=np.zeros((2, 3)))
    for name, what in (("truncated.npz", "not a readable"), ("garbage.npz", "not"),
                       ("partial.npz", "missing radius"), ("absent.npz", "not found")):
        err = _one_line_error(capsys, main(["info", str(tmp_path / name)]))
        assert what in err and name in err
    _one_line_error(capsys, main(["info", str(tmp_path)]))
    assert main(["info", str(specimen_file)]) == 0


@pytest.mark.parametrize("damage,reason", [
    ("bond_index", "bond particle indices"), ("nan_radius", "radii must be finite")])
def test_inconsistent_specimen_files_are_refused(tmp_path, damage, reason, capsys):
    from geodem.specimen import Bonds, Particles, Specimen
    pos = np.array([[0.0, 0, 0], [1.9e-3, 0, 0], [0, 1.9e-3, 0]])
    r = np.full(3, 1e-3)
    if damage == "nan_radius":
        r[1] = np.nan
    i = np.array([0, 0]) if damage != "bond_index" else np.array([0, 99999])
    b = Bonds(i, np.array([1, 2]), np.ones(2), np.ones(2), np.ones(2), np.ones(2),
              np.ones(2, bool))
    Specimen(Particles(pos, r, 2650.0), b, Box(lower_corner=(0, 0, 0), size=(1, 1, 1)),
             {}).save(tmp_path / "s.npz")
    err = _one_line_error(capsys, main(["info", str(tmp_path / "s.npz")]))
    assert reason in err


def test_a_damaged_source_names_the_key(tmp_path, specimen_file, capsys):
    data = specimen_file.read_bytes()
    (tmp_path / "t.npz").write_bytes(data[:100])
    err = _one_line_error(capsys, main(["run", str(EXAMPLES / "granite_ucs.toml"), "-o",
                                        str(tmp_path / "run"), "--quiet", "--set",
                                        f'specimen.source="{tmp_path / "t.npz"}"']))
    assert "specimen.source" in err


def test_output_paths_are_checked_before_any_work(tmp_path, capsys):
    scene = str(EXAMPLES / "packing_standard.toml")
    (tmp_path / "afile").write_text("x")
    t0 = time.perf_counter()
    err = _one_line_error(capsys, main(["pack", scene, "-o", str(tmp_path), "--quiet"]))
    assert "is a folder" in err
    _one_line_error(capsys, main(["pack", scene, "-o", str(tmp_path / "x.txt"), "--quiet"]))
    err = _one_line_error(capsys, main(["run", str(EXAMPLES / "granite_ucs.toml"), "-o",
                                        str(tmp_path / "afile"), "--quiet"]))
    assert "is a file" in err
    # a folder nobody can write in (a read-only file system also for root)
    _one_line_error(capsys, main(["run", str(EXAMPLES / "granite_ucs.toml"), "-o",
                                  "/proc/geodem_test_run", "--quiet"]))
    # a refused run leaves no empty run directory behind
    _one_line_error(capsys, main(["run", str(EXAMPLES / "granite_ucs.toml"), "-o",
                                  str(tmp_path / "new"), "--quiet", "--engine", "nosuch"]))
    assert time.perf_counter() - t0 < 30      # nothing was packed
    assert sorted(p.name for p in tmp_path.iterdir()) == ["afile"]


def test_liggghts_options_need_liggghts(tmp_path, capsys):
    for extra, says in ((["--mpi", "2"], "LIGGGHTS' options"),
                        (["--engine", "liggghts", "--mpi", "0"], "--mpi 0: must be at least 1"),
                        (["--engine", "liggghts", "--chunk", "0"], "--chunk 0: must be at least 1"),
                        (["--stiffness-tolerance", "0.02"], "--stiffness-tolerance: LIGGGHTS'"),
                        (["--engine", "liggghts", "--stiffness-tolerance", "0.5"],
                         "--stiffness-tolerance 0.5: must be in (0, 0.5)"),
                        # mpirun on this machine only: more ranks than cores only take turns
                        (["--engine", "liggghts", "--mpi", "100000"], "use at most"),
                        # refused before the packing, not after it
                        (["--engine", "liggghts", "--set", "material.friction=0.3"],
                         "material.friction > 0 is not reproduced in LIGGGHTS")):
        err = _one_line_error(capsys, main(["run", str(EXAMPLES / "granite_ucs.toml"), "-o",
                                            str(tmp_path / "r"), "--quiet"] + extra))
        assert says in err
    assert not (tmp_path / "r").exists()


def _wait_for(path, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and path.read_text().count("\n") >= 3:
            return
        time.sleep(0.2)
    raise AssertionError(f"{path} did not fill within {timeout} s")


def test_a_killed_run_keeps_its_log(tmp_path, small_rock_scene):
    rd = tmp_path / "run"
    proc = subprocess.Popen([sys.executable, "-m", "geodem", "run", str(small_rock_scene),
                             "-o", str(rd), "--quiet", "--set", "test.strain_rate=1"],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    try:
        _wait_for(rd / "history.csv")
    finally:
        proc.kill()
        proc.wait()
    assert "reference engine:" in (rd / "log.txt").read_text()
    assert not (rd / "result.json").exists()


def _interruptible():
    """preexec_fn: the child takes SIGINT as a terminal's Ctrl-C, whatever this process
    inherited (a parent that ignores or blocks SIGINT passes that on through exec)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT})


def _deaf():
    """preexec_fn: SIGINT ignored and blocked, as a parent may pass them on through exec."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGINT})


def _signalled_run(scene, rd, sig, extra=(), wait=120, preexec_fn=None, ready=None):
    """``geodem run scene -o rd`` (slowly loaded), sent ``sig`` once its history has
    rows (or once ``ready()`` is true): (exit code, stderr)."""
    proc = subprocess.Popen([sys.executable, "-m", "geodem", "run", str(scene), "-o", str(rd),
                             "--quiet", "--set", "test.strain_rate=1", *extra],
                            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            text=True, preexec_fn=preexec_fn)
    try:
        if ready is None:
            _wait_for(rd / "history.csv", timeout=wait)
        else:
            t0 = time.time()
            while not ready():
                if time.time() - t0 > wait:
                    raise AssertionError(f"the run was not ready within {wait} s")
                time.sleep(0.1)
        proc.send_signal(sig)
        _, err = proc.communicate(timeout=60)
    finally:
        proc.kill()
        proc.wait()
    return proc.returncode, err


def test_ctrl_c_ends_the_log_with_the_interrupt(tmp_path, small_rock_scene):
    """A Ctrl-C'd run exits with 130, keeps its history and says so at the end of log.txt
    -- even started with SIGINT ignored and blocked (geodem listens to it itself)."""
    rd = tmp_path / "run"
    code, err = _signalled_run(small_rock_scene, rd, signal.SIGINT, preexec_fn=_deaf)
    assert code == 130 and "interrupted" in err
    assert (rd / "log.txt").read_text().splitlines()[-1].startswith("interrupted")
    assert (rd / "history.csv").exists() and not (rd / "result.json").exists()


def test_a_rerun_interrupted_while_packing_keeps_the_earlier_run_whole(tmp_path,
                                                                       small_rock_scene):
    """A finished run's directory, run again and Ctrl-C'd while the new specimen packs:
    nothing of the new run was written, so the earlier run stays as it was, its
    result.json with its own scene.toml. (It used to be cleared at the start, and so was
    an earlier run's result by a new run refused with exit 2 - the new user's lost
    results.)"""
    rd = tmp_path / "run"
    rd.mkdir()
    names = ("result.json", "history.csv", "stress_strain.png", "scene.toml",
             "loadcase.json", "params.json")
    for name in names:
        (rd / name).write_text("from an earlier run\n")
    started = []

    def packing():
        if not started:
            started.append(time.time())
        return time.time() - started[0] > 4.0

    code, err = _signalled_run(small_rock_scene, rd, signal.SIGINT,
                               ["--set", "packing.n_particles=5000"], preexec_fn=_interruptible,
                               ready=packing)
    assert code == 130 and "interrupted" in err
    assert not (rd / "specimen.npz").exists(), "the packing was not under way: test too slow"
    for name in names:
        assert (rd / name).read_text() == "from an earlier run\n", name


def test_a_run_into_a_folder_of_ones_own_files_is_refused_before_any_work(tmp_path,
                                                                          small_rock_scene):
    """-o naming a folder with files that is no run directory: refused, nothing touched
    (a run would delete its pictures and write scene.toml there)."""
    own = tmp_path / "mine"
    own.mkdir()
    (own / "holiday.png").write_text("a picture")
    proc = subprocess.run([sys.executable, "-m", "geodem", "run", str(small_rock_scene),
                           "-o", str(own), "--quiet"], cwd=ROOT, capture_output=True,
                          text=True, timeout=120)
    assert proc.returncode == 2 and "-o" in proc.stderr and "no geodem run directory" in \
        proc.stderr
    assert sorted(p.name for p in own.iterdir()) == ["holiday.png"]


def _children(pid):
    try:
        with open(f"/proc/{pid}/task/{pid}/children") as fh:
            return [int(x) for x in fh.read().split()]
    except OSError:
        return []


def _alive(pid):
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    with open(f"/proc/{pid}/stat") as fh:   # a zombie is gone for our purpose
        return fh.read().split(")")[-1].split()[0] != "Z"


def _batch(tmp_path, scene, jobs=3):
    table = tmp_path / "table.csv"
    table.write_text("name,test.strain_rate\n" + "".join(f"j{k},1\n" for k in range(jobs)))
    return subprocess.Popen([sys.executable, "-m", "geodem", "batch", str(scene), "--table",
                             str(table), "-o", str(tmp_path / "b"), "-j", "1", "--quiet"],
                            cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True, start_new_session=True, preexec_fn=_interruptible)


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_ctrl_c_stops_a_batch_within_seconds(tmp_path, small_rock_scene):
    proc = _batch(tmp_path, small_rock_scene)
    _wait_for(tmp_path / "b" / "j0" / "history.csv")
    workers = [c for c in _children(proc.pid)]
    os.killpg(proc.pid, signal.SIGINT)       # what Ctrl-C in a terminal does
    t0 = time.time()
    out, err = proc.communicate(timeout=30)
    assert time.time() - t0 < 15
    assert proc.returncode == 130 and "interrupted" in err and "Traceback" not in err
    time.sleep(0.5)
    assert workers and not any(_alive(w) for w in workers)
    assert not any((tmp_path / "b" / f"j{k}" / "result.json").exists() for k in range(3))
    assert not (tmp_path / "b" / "j2").exists()          # queued jobs never started
    assert "interrupted" in (tmp_path / "b" / "summary.csv").read_text()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_sigterm_stops_a_batch_with_143_and_its_summary(tmp_path, small_rock_scene):
    """``kill PID`` ends a batch as Ctrl-C does, with 128 + SIGTERM (it exited 130: the batch
    raised a plain KeyboardInterrupt of its own)."""
    proc = _batch(tmp_path, small_rock_scene)
    _wait_for(tmp_path / "b" / "j0" / "history.csv")
    workers = [c for c in _children(proc.pid)]
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 143 and "interrupted" in err and "Traceback" not in err
    time.sleep(0.5)
    assert workers and not any(_alive(w) for w in workers)
    assert "interrupted" in (tmp_path / "b" / "summary.csv").read_text()


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="reads /proc")
def test_a_killed_batch_leaves_no_worker(tmp_path, small_rock_scene):
    proc = _batch(tmp_path, small_rock_scene, jobs=1)
    _wait_for(tmp_path / "b" / "j0" / "history.csv")
    workers = _children(proc.pid)
    proc.kill()
    proc.communicate()
    t0 = time.time()
    while any(_alive(w) for w in workers) and time.time() - t0 < 10:
        time.sleep(0.2)
    assert workers and not any(_alive(w) for w in workers)


def test_help_of_every_command_prints(capsys):
    """argparse formats help strings with %: a bare "95 %" broke `geodem --help` once."""
    from geodem.cli.main import build_parser, main
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for argv in [["--help"]] + [[name, "--help"] for name in sub.choices]:
        with pytest.raises(SystemExit) as exc:
            main(argv)
        assert exc.value.code == 0, argv
    assert "95 % interval" in " ".join(capsys.readouterr().out.split())


def _processes_in(rd):
    """PIDs of the processes whose command line names ``rd`` (an engine left behind)."""
    found = []
    for cmd in Path("/proc").glob("[0-9]*/cmdline"):
        try:
            if str(rd).encode() in cmd.read_bytes():
                found.append(int(cmd.parent.name))
        except OSError:
            pass
    return found


@pytest.mark.engine
@pytest.mark.parametrize("ranks", ["1", "2"])
def test_sigterm_takes_the_liggghts_driver_down(tmp_path, small_rock_scene, ranks):
    """``kill`` (SIGTERM) stops a LIGGGHTS run as Ctrl-C does: the driver (and mpirun with
    its ranks) is stopped, the run exits 143, keeps its history and writes no result."""
    from geodem.engines import liggghts
    if not liggghts.available():
        pytest.skip("LIGGGHTS is not installed (apt-get install -y liggghts)")
    if ranks == "2" and shutil.which("mpirun") is None:
        pytest.skip("mpirun (Open MPI) is not installed")
    rd = tmp_path / "run"
    # packs, writes, starts mpirun: a longer wait for the first rows
    code, err = _signalled_run(small_rock_scene, rd, signal.SIGTERM,
                               ["--engine", "liggghts", "--mpi", ranks], wait=300)
    assert code == 143 and "interrupted" in err
    t0 = time.time()
    while _processes_in(rd) and time.time() - t0 < 15:
        time.sleep(0.2)
    assert _processes_in(rd) == []
    assert (rd / "history.csv").exists() and not (rd / "result.json").exists()


@pytest.mark.parametrize("name", ["../../escape", "a/b", "a\nb", ".", "..", ""])
def test_a_run_name_that_is_a_path_is_refused(tmp_path, name, capsys, monkeypatch):
    """``run.name`` names runs/<name>: a separator or '..' wrote outside runs/, a newline a
    scene.toml that could not be read back."""
    monkeypatch.chdir(tmp_path)
    code = main(["run", str(EXAMPLES / "granite_ucs.toml"), "--set", f"run.name={name}"])
    err = _one_line_error(capsys, code)
    assert "run.name" in err
    assert not any(tmp_path.rglob("*")), "a refused run leaves nothing behind"


def test_a_utf16_scene_is_one_line_naming_the_file(tmp_path, capsys):
    scene = tmp_path / "utf16.toml"
    scene.write_bytes((EXAMPLES / "granite_ucs.toml").read_text().encode("utf-16"))
    for command in (["scene", str(scene)], ["run", str(scene), "-o", str(tmp_path / "r")]):
        err = _one_line_error(capsys, main(command))
        assert str(scene) in err and "UTF-16" in err
    assert not (tmp_path / "r").exists()


def _numba_style_interrupt(interrupt):
    """What Ctrl-C inside a numba dispatch raises: a SystemError, the interrupt its context."""
    try:
        try:
            raise interrupt
        except KeyboardInterrupt:
            raise SystemError("CPUDispatcher(<function build_neighbors>) returned a result "
                              "with an exception set")
    except SystemError as exc:
        return exc


@pytest.mark.parametrize("interrupt, code", [("int", 130), ("term", 143)])
def test_an_interrupt_inside_a_numba_dispatch_exits_as_an_interrupt(monkeypatch, capsys,
                                                                    interrupt, code):
    """2 of ~20 Ctrl-C / SIGTERM during a run ended with a SystemError traceback, exit 1."""
    from geodem.cli import inspect
    from geodem.cli.signals import Terminated
    exc = _numba_style_interrupt(KeyboardInterrupt() if interrupt == "int" else Terminated())

    def interrupted(args):
        raise exc
    monkeypatch.setattr(inspect, "cmd_materials", interrupted)
    assert main(["materials"]) == code
    err = capsys.readouterr().err
    assert "interrupted" in err and "Traceback" not in err


def test_another_system_error_is_not_taken_for_an_interrupt():
    from geodem.cli.signals import interrupt_of
    assert interrupt_of(SystemError("a real bug")) is None
    try:                 # a compiler's error raised from the interrupt (a cold numba cache)
        try:
            raise KeyboardInterrupt
        except KeyboardInterrupt as intr:
            raise RuntimeError("Failed in nopython mode pipeline") from intr
    except RuntimeError as exc:
        assert isinstance(interrupt_of(exc), KeyboardInterrupt)


def test_scene_without_a_file_is_one_line(capsys):
    err = _one_line_error(capsys, main(["scene"]))
    assert "--doc" in err


def test_a_full_disk_names_the_run_directory(tmp_path, small_rock_scene, capsys,
                                             monkeypatch):
    """'No space left on device' came without a path: the write that failed carries none."""
    import errno

    from geodem.workflows import run as run_workflow

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")
    monkeypatch.setattr(run_workflow, "run_scene", full)
    out = tmp_path / "run"
    err = _one_line_error(capsys, main(["run", str(small_rock_scene), "-o", str(out),
                                        "--quiet"]))
    assert str(out) in err and "No space left on device" in err
