"""geodem batch: one job per table row, resumable, summary.csv (reference engine)."""
import csv
import os
from pathlib import Path

import pytest

from geodem.workflows.batch import read_table, run_batch
from geodem.workflows.executors.local import LocalPool
from geodem.errors import SceneError


@pytest.fixture
def scene(small_rock_scene):
    """The shrunk granite UCS (tests/conftest.py)."""
    return small_rock_scene


def test_interrupted_batch_does_not_repeat_finished_jobs(tmp_path, scene):
    table = tmp_path / "table.csv"
    table.write_text("name,material.tensile_strength,progressive.alpha\n"
                     "weak,600 MPa,0\nstrong,900 MPa,1.5\n")
    out = tmp_path / "batch"
    rows = run_batch(scene, table, out, "reference", LocalPool(2), quiet=True)
    # "done" or "done (no_failure)": finished either way (150 floppy particles)
    assert all(r.status.startswith("done") for r in rows)
    first = {n: (out / n / "result.json").stat().st_mtime_ns for n in ("weak", "strong")}
    with open(out / "summary.csv") as fh:
        weak_wall = next(csv.DictReader(fh))["batch_wall_time_s"]
    # Interrupt "strong": an unfinished job has no result.json.
    (out / "strong" / "result.json").unlink()
    rows = run_batch(scene, table, out, "reference", LocalPool(1), quiet=True)
    assert rows[0].status.startswith("done (skipped")
    assert rows[1].status.startswith("done") and "skipped" not in rows[1].status
    assert (out / "weak" / "result.json").stat().st_mtime_ns == first["weak"]
    assert (out / "strong" / "result.json").exists()
    with open(out / "summary.csv") as fh:
        summary = list(csv.DictReader(fh))
    assert [s["job"] for s in summary] == ["weak", "strong"]
    # the skipped job keeps its wall time (it was blank)
    assert summary[0]["batch_wall_time_s"] == weak_wall and float(weak_wall) > 0
    assert summary[0]["material.tensile_strength"] == "600 MPa"
    for s in summary:
        assert float(s["max_stress_Pa"]) > 0 and s["engine"] == "reference"
        assert s["job_status"].startswith("done") and s["status"] in ("ok", "no_failure")
        assert "wall_time_s" in s and "batch_wall_time_s" in s


def test_table_names_are_checked(tmp_path):
    t = tmp_path / "t.csv"
    t.write_text("name,material.tensile_strength\n../evil,1 MPa\n")
    with pytest.raises(SceneError):
        read_table(t)
    t.write_text("bad_column\n1\n")
    with pytest.raises(SceneError):
        read_table(t)


def test_export_yade_table(tmp_path, scene):
    from geodem.workflows.batch import export_yade_table
    table = tmp_path / "table.csv"
    table.write_text("name,material.tensile_strength\na,600 MPa\n")
    path = export_yade_table(scene, table, tmp_path / "yb")
    lines = path.read_text().splitlines()
    assert lines[0] == "description runDir"
    assert lines[1] == f"a {str((tmp_path / 'yb' / 'a').resolve())!r}"
    for f in ("driver.py", "geodem_yade.py", "specimen.npz", "params.json"):
        assert (tmp_path / "yb" / "a" / f).exists()
    assert (tmp_path / "yb" / "yade_batch_driver.py").exists()
    assert not os.path.exists(tmp_path / "yb" / "a" / "result.json")


def test_a_batch_takes_set_for_every_job_and_refuses_a_key_set_twice(tmp_path, scene, capsys):
    """`geodem batch ... --set K=V` was an unrecognised argument, though every other command
    that reads a scene takes it."""
    import json

    from geodem.cli.main import main
    table = tmp_path / "table.csv"
    table.write_text("name,progressive.alpha\na,0\n")
    out = tmp_path / "b"
    assert main(["batch", str(scene), "--table", str(table), "-o", str(out), "--quiet",
                 "--set", "material.tensile_strength=700 MPa"]) == 0
    job = json.loads((out / "a" / "job.json").read_text())
    assert job["overrides"] == {"material.tensile_strength": "700 MPa",
                                "progressive.alpha": "0"}
    assert "tensile_strength = 700000000.0" in (out / "a" / "scene.toml").read_text()
    with open(out / "summary.csv") as fh:
        assert next(csv.DictReader(fh))["material.tensile_strength"] == "700 MPa"
    code = main(["batch", str(scene), "--table", str(table), "-o", str(out), "--quiet",
                 "--set", "progressive.alpha=1"])
    assert code == 2 and "progressive.alpha is a column of the table" in capsys.readouterr().err


def report_threads(task, stop):
    """A worker job (module level: the pool spawns its workers) reporting its thread limit."""
    import os

    from geodem.workflows.executors import Outcome
    return Outcome("done", {"NUMBA_NUM_THREADS": os.environ.get("NUMBA_NUM_THREADS")}, 0.0,
                   task.scene_hash)


def test_a_studys_workers_step_on_one_thread_each(tmp_path, scene):
    """`batch -j 2` of a scene without a threads key took 106 s against 11.7: each worker's
    numba spun two threads on a machine of two cores."""
    from geodem.workflows.executors import Task
    got = {}
    tasks = [Task(n, str(scene), {}, str(tmp_path / n), "reference", "h") for n in "ab"]
    LocalPool(2).run(tasks, report_threads, lambda run: got.update({run.name: run.metrics}),
                     print)
    assert got == {"a": {"NUMBA_NUM_THREADS": "1"}, "b": {"NUMBA_NUM_THREADS": "1"}}
