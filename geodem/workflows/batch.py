"""``geodem batch``: one run per row of a parameter table, resumable, in parallel.

The table is a CSV file whose columns are ``--set`` keys (``section.key``);
an optional ``name`` column names the jobs (else ``job_000``, ...). Each job
is a run directory ``OUT/<name>``; a job is finished when its ``result.json``
exists (every engine writes it last), so a re-run after an interruption
skips finished jobs and redoes the rest. ``summary.csv`` has one row per job:
its parameters, status, every scalar of result.json and the wall time.

``--export-yade-table`` writes, instead of running, every job's YADE run
directory and the equivalent ``yade-batch`` table (see :func:`export_yade_table`).
"""
import csv
import math
import time
from pathlib import Path

from ..errors import GeodemError, SceneError
from ..scene.fields import safe_name
from .tables import write_csv
from .paths import STUDY_MARKER, check_run_dir, claim
from ..scene.schema import scene_with

SUMMARY = "summary.csv"


def read_table(path):
    """(keys, jobs) of a table: ``jobs`` is a list of (name, {key: text})."""
    path = Path(path)
    try:
        with open(path, newline="") as fh:
            rows = list(csv.DictReader(fh))
    except FileNotFoundError:
        raise SceneError("--table", f"file not found: {path}") from None
    if not rows:
        raise SceneError("--table", f"{path}: no rows")
    keys = [k for k in rows[0] if k != "name"]
    for k in keys:
        if k is None or k.count(".") != 1:
            raise SceneError("--table", f"{path}: column {k!r} is not a section.key")
    jobs, seen = [], set()
    for n, row in enumerate(rows):
        name = (row.get("name") or f"job_{n:03d}").strip()
        # Names become directory names and yade-batch table entries: keep
        # them to a safe alphabet, so they can be neither paths nor code.
        if not safe_name(name):
            raise SceneError("--table", f"row {n + 1}: job name {name!r} must match "
                             "[A-Za-z0-9_.-]+")
        if name in seen:
            raise SceneError("--table", f"row {n + 1}: duplicate job name {name!r}")
        seen.add(name)
        jobs.append((name, {k: row[k].strip() for k in keys if row[k] not in (None, "")}))
    return keys, jobs


#: What a finished job ran: its resolved scene's hash and its engine. A job
#: whose scene file or overrides changed since is run again, not skipped.
JOB_FILE = "job.json"


def job_key(scene_path, overrides, engine):
    """Hash of the job's resolved scene (scene file and overrides) and engine."""
    import hashlib

    from ..scene.schema import dump_scene
    text = dump_scene(scene_with(scene_path, overrides)) + f"\nengine={engine}"
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def finished_as_asked(run_dir, key):
    """True when ``run_dir`` holds a result of the job ``key`` (see :data:`JOB_FILE`)."""
    import json
    rd = Path(run_dir)
    try:
        return (rd / "result.json").exists() and \
            json.loads((rd / JOB_FILE).read_text()).get("key") == key
    except (OSError, ValueError):
        return False


#: Seconds between two looks of a running job at whether its study cancelled it.
STOP_CHECK_S = 1.0


def _stop_check(stop):
    """An ``on_row`` callback that raises :class:`~geodem.workflows.executors.Cancelled`
    once ``stop()`` says so (asked at most every :data:`STOP_CHECK_S`)."""
    from .executors import Cancelled
    last = [time.monotonic()]

    def on_row(row, strain):
        now = time.monotonic()
        if now - last[0] >= STOP_CHECK_S:
            last[0] = now
            if stop():
                raise Cancelled("the study cancelled this run")
    return on_row


def result_values(result):
    """What a study keeps of a result.json dict: its scalars, and its sections (``failure``,
    ``specimen``, ...) with their scalars; lists are left out. The same for a run that
    just finished (sent back by the worker) and one skipped as finished (read here)."""
    out = {}
    for k, v in result.items():
        if _scalar(v):
            out[k] = v
        elif isinstance(v, dict):
            out[k] = result_values(v)
    return out


def run_job(task, stop):
    """Run one job (on a worker); its :class:`~geodem.workflows.executors.Outcome`.

    ``task`` is a :class:`~geodem.workflows.executors.Task`; ``stop()`` says whether the
    study cancelled it (asked between history rows: the run then ends as interrupted).
    """
    import json

    from .executors import Cancelled, Outcome
    from .run import run_scene
    t0 = time.perf_counter()
    key = ""
    try:
        key = job_key(task.scene_path, task.overrides, task.engine)
        run_dir = Path(task.run_dir)
        claim(check_run_dir(run_dir, f"job {run_dir.name}"))
        (run_dir / JOB_FILE).write_text(json.dumps({"key": key, "overrides": task.overrides,
                                                    "engine": task.engine}) + "\n")
        scene = scene_with(task.scene_path, task.overrides)
        _, metrics = run_scene(scene, Path(task.scene_path).resolve().parent, run_dir,
                               task.engine, progress=False, on_row=_stop_check(stop))
        st = metrics["status"]
        return Outcome("done" if st == "ok" else f"done ({st})", result_values(metrics),
                       time.perf_counter() - t0, key)
    except Exception as exc:  # noqa: BLE001 - one failed job must not stop the batch
        if isinstance(exc, Cancelled):
            # as geodem run ends the log of a Ctrl-C'd run: the log says why it is unfinished
            with open(Path(task.run_dir) / "log.txt", "a") as fh:
                fh.write("interrupted (the study was stopped and cancelled this run): "
                         "unfinished, no result.json\n")
        kind = type(exc).__name__ if isinstance(exc, GeodemError) else f"bug {type(exc).__name__}"
        first = (str(exc).splitlines() or [""])[0]
        return Outcome(f"failed: {kind}: {first}", {}, time.perf_counter() - t0, key)


def _scalar(v):
    return v is None or isinstance(v, (bool, int, float, str))


def write_summary(out_dir, keys, rows):
    """summary.csv: parameters, status, wall time, retries and every scalar metric
    (``rows``: :class:`~geodem.workflows.executors.Finished`)."""
    metric_keys = []
    for r in rows:
        for k, v in r.metrics.items():
            if _scalar(v) and k not in metric_keys:
                metric_keys.append(k)

    def cell(v):
        return "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v
    # "job_status" (done, failed, not run) beside result.json's own "status".
    cols = ["job"] + keys + ["job_status", "batch_wall_time_s", "job_retries"] + metric_keys
    return write_csv(Path(out_dir) / SUMMARY, cols, (
        [r.name] + [r.overrides.get(k, "") for k in keys]
        + [r.status, "" if r.wall is None else f"{r.wall:.3f}", cell(r.retries)]
        + [cell(r.metrics.get(k)) for k in metric_keys]
        for r in rows))


def _previous(summary):
    """{job: (batch_wall_time_s, job_retries)} of an earlier summary.csv: a resumed batch
    keeps what the jobs it skips cost (their cost is part of the study's)."""
    import csv

    def number(text, kind):
        return kind(text) if text not in (None, "") else None
    try:
        with open(summary, newline="", encoding="utf-8") as f:
            return {r["job"]: (number(r["batch_wall_time_s"], float),
                               number(r.get("job_retries"), int))
                    for r in csv.DictReader(f)}
    except (OSError, KeyError, ValueError):
        return {}


def read_jobs(table, overrides=None):
    """(keys, jobs) of ``table`` with the ``overrides`` {section.key: text} every job takes
    (``--set``); a key set both ways is refused, so no job's value is silently replaced."""
    keys, table_jobs = read_table(table)
    overrides = dict(overrides or {})
    both = sorted(set(overrides) & set(keys))
    if both:
        raise SceneError("--set", f"{', '.join(both)} is a column of the table too: give it "
                         "in one place")
    return list(overrides) + keys, [(name, {**overrides, **ov}) for name, ov in table_jobs]


def _skipped(name, ov, key, run_dir, previous):
    """The :class:`~geodem.workflows.executors.Finished` of a job finished as asked."""
    from ..engines.rundir import read_json
    from .executors import Finished
    wall, retries = previous.get(name, (None, None))
    return Finished(name, ov, "done (skipped: finished)",
                    result_values(read_json(run_dir / "result.json")), wall, key, retries)


def run_batch(scene_path, table, out_dir, engine="reference", executor=None, quiet=False,
              overrides=None):
    """Run every unfinished job of ``table`` (each with ``overrides``); write summary.csv.

    Parameters
    ----------
    scene_path, table, out_dir : path
    engine : str
    executor : executor, optional
        Where the jobs run (:func:`geodem.workflows.executors.open_executor`; default: the
        local pool of one process).
    quiet : bool
    overrides : dict, optional
        ``{section.key: text}`` every job takes.

    Returns
    -------
    list of Finished
        One per job, in the table's order. A job is skipped when its run directory holds a
        result of the same scene hash (:func:`job_key`), so a rerun after an interruption
        runs exactly the jobs without one.
    """
    from .executors import Finished, Task, open_executor, run_study
    executor = open_executor() if executor is None else executor
    keys, table_jobs = read_jobs(table, overrides)
    for _, ov in table_jobs:       # reject a bad table before anything runs
        scene_with(scene_path, ov)
    out_dir = claim(out_dir, STUDY_MARKER)
    rows, todo, changed = {}, [], 0
    previous = _previous(out_dir / SUMMARY)
    for name, ov in table_jobs:
        rd = out_dir / name
        key = job_key(scene_path, ov, engine)
        if finished_as_asked(rd, key):
            rows[name] = _skipped(name, ov, key, rd, previous)
        else:
            changed += (rd / "result.json").exists()
            todo.append(Task(name, str(scene_path), ov, str(rd), engine, key))
    if not quiet:
        print(f"batch: {len(table_jobs)} jobs, {len(rows)} finished, {len(todo)} to run "
              f"on {engine} with {executor.describe()}" + (
                  f" ({changed} finished with another scene, settings or engine: run again)"
                  if changed else ""))
    try:
        run_study(executor, todo, run_job, lambda f: rows.__setitem__(f.name, f), quiet)
    except KeyboardInterrupt:
        # Ctrl-C, or SIGTERM through the command's handler (geodem.cli.signals: exit
        # 143, not 130): what finished is in the summary; the rest reruns next time.
        for t in todo:
            rows.setdefault(t.name, Finished(t.name, t.overrides, "not finished (interrupted)",
                                             {}, None, t.scene_hash, None))
        write_summary(out_dir, keys, [rows[name] for name, _ in table_jobs])
        raise
    ordered = [rows[name] for name, _ in table_jobs]
    write_summary(out_dir, keys, ordered)
    return ordered


def export_yade_table(scene_path, table, out_dir, overrides=None):
    """Write every job's YADE run directory and a yade-batch table over them.

    Returns the path of ``yade_batch_table.txt``. The table has the columns
    ``description`` and ``runDir`` (a repr()-quoted string: yade-batch
    evals table values); ``yade_batch_driver.py`` beside it runs one row.
    A directory run this way ends with ``status.json``; ``geodem finish
    RUN_DIR`` (:func:`geodem.workflows.execute.finish_executed`) then writes
    its result.json.
    """
    from ..engines import yade
    from ..scene.compile import compile_run
    from .run import get_specimen
    from ..scene.schema import dump_scene
    keys, table_jobs = read_jobs(table, overrides)
    out_dir = claim(Path(out_dir).resolve(), STUDY_MARKER)
    lines = ["description runDir"]
    for name, ov in table_jobs:
        scene = scene_with(scene_path, ov)
        rd = out_dir / name
        sp, _ = get_specimen(scene, Path(scene_path).resolve().parent, rd, progress=False)
        lc, params = compile_run(scene, sp)
        yade.write(sp, lc, params, rd, scene_text=dump_scene(scene))
        lines.append(f"{name} {str(rd)!r}")
    (out_dir / "yade_batch_driver.py").write_text(yade.render_batch_driver())
    path = out_dir / "yade_batch_table.txt"
    path.write_text("\n".join(lines) + "\n")
    return path


def parse_overrides(items, varied=("run.seed",)):
    """``--set section.key=value`` items as {key: text}; a key the series varies itself
    (``varied``) is refused."""
    overrides = {}
    for item in items or []:
        key, sep, value = item.partition("=")
        if not sep or key.count(".") != 1:
            raise SceneError("--set", f"{item!r} is not section.key=value")
        overrides[key.strip()] = value.strip()
    hint = {"run.seed": "--seeds or --stones", "stone.particles": "--particles",
            "specimen.source": "a stone series packs each seed itself"}
    for key in varied:
        if key in overrides:
            raise SceneError("--set", f"{key} is what a series varies ({hint.get(key, key)})")
    return overrides
