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
from .pool import run_parallel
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


def run_job(scene_path, overrides, run_dir, engine):
    """Run one job (in a worker process); return (status, metrics, wall time)."""
    import json

    from .run import run_scene
    t0 = time.perf_counter()
    try:
        key = job_key(scene_path, overrides, engine)
        claim(check_run_dir(run_dir, f"job {Path(run_dir).name}"))
        (Path(run_dir) / JOB_FILE).write_text(json.dumps({"key": key, "overrides": overrides,
                                                           "engine": engine}) + "\n")
        scene = scene_with(scene_path, overrides)
        _, metrics = run_scene(scene, Path(scene_path).resolve().parent, run_dir, engine,
                               progress=False)
        st = metrics["status"]
        return ("done" if st == "ok" else f"done ({st})"), metrics, time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - one failed job must not stop the batch
        kind = type(exc).__name__ if isinstance(exc, GeodemError) else f"bug {type(exc).__name__}"
        first = (str(exc).splitlines() or [""])[0]
        return f"failed: {kind}: {first}", {}, time.perf_counter() - t0


def _scalar(v):
    return v is None or isinstance(v, (bool, int, float, str))


def write_summary(out_dir, keys, rows):
    """summary.csv: parameters, status, wall time and every scalar metric."""
    metric_keys = []
    for r in rows:
        for k, v in r["metrics"].items():
            if _scalar(v) and k not in metric_keys:
                metric_keys.append(k)
    # "job_status" (done, failed, not run) beside result.json's own "status".
    cols = ["job"] + keys + ["job_status", "batch_wall_time_s"] + metric_keys
    return write_csv(Path(out_dir) / SUMMARY, cols, (
        [r["job"]] + [r["params"].get(k, "") for k in keys]
        + [r["status"], "" if r["wall"] is None else f"{r['wall']:.3f}"]
        + ["" if r["metrics"].get(k) is None or (isinstance(r["metrics"].get(k), float)
                                                  and not math.isfinite(r["metrics"][k]))
           else r["metrics"][k] for k in metric_keys]
        for r in rows))


def _previous_walls(summary):
    """{job: batch_wall_time_s} of an earlier summary.csv: a resumed batch keeps the wall
    times of the jobs it skips (their cost is part of the study's)."""
    import csv
    try:
        with open(summary, newline="", encoding="utf-8") as f:
            return {r["job"]: float(r["batch_wall_time_s"]) for r in csv.DictReader(f)
                    if r.get("batch_wall_time_s")}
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


def run_batch(scene_path, table, out_dir, engine="reference", jobs=1, quiet=False,
              overrides=None):
    """Run every unfinished job of ``table`` (each with ``overrides``); write summary.csv;
    return its rows."""
    from ..engines.rundir import read_json
    keys, table_jobs = read_jobs(table, overrides)
    for _, ov in table_jobs:       # reject a bad table before anything runs
        scene_with(scene_path, ov)
    out_dir = claim(out_dir, STUDY_MARKER)
    rows = {}
    todo = []
    changed = 0
    walls = _previous_walls(out_dir / SUMMARY)
    for name, ov in table_jobs:
        rd = out_dir / name
        if finished_as_asked(rd, job_key(scene_path, ov, engine)):
            rows[name] = {"job": name, "params": ov, "status": "done (skipped: finished)",
                          "metrics": read_json(rd / "result.json"), "wall": walls.get(name)}
        else:
            changed += (rd / "result.json").exists()
            todo.append((name, ov))
    if not quiet:
        print(f"batch: {len(table_jobs)} jobs, {len(rows)} finished, {len(todo)} to run "
              f"on {engine} with {jobs} processes" + (
                  f" ({changed} finished with another scene, settings or engine: run again)"
                  if changed else ""))
    params = dict(todo)

    def done(name, status, metrics, wall):
        rows[name] = {"job": name, "params": params[name], "status": status,
                      "metrics": metrics, "wall": wall}
        if not quiet:
            print(f"  {name}: {status}" + ("" if wall is None else f" ({wall:.1f} s)"),
                  flush=True)

    try:
        run_parallel(todo, out_dir, scene_path, engine, jobs, done, job=run_job)
    except KeyboardInterrupt:
        # Ctrl-C, or SIGTERM through the command's handler (geodem.cli.signals: exit
        # 143, not 130): what finished is in the summary; the rest reruns next time.
        for name, ov in table_jobs:
            rows.setdefault(name, {"job": name, "params": ov,
                                   "status": "not finished (interrupted)",
                                   "metrics": {}, "wall": None})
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
