"""The YADE engine: a run directory that YADE alone can run, and its read-back.

Recipe, machine, directory (see DESIGN.md):

- :func:`write` puts the inputs of docs/run_directory.md in the run directory
  (via :func:`geodem.engines.base.write_inputs`), renders ``driver.py`` from
  ``templates/yade/driver.py.j2`` and copies the runtime from
  ``yade_scripts/``. The driver holds no scene value: the runtime reads the
  JSON/npz data, so text in a scene can never run as code.
- :func:`profile` finds YADE on this machine: Debian's ``python3`` and the
  folder of YADE's Python modules (``dpkg -L libyade``).
- :func:`run` starts ``python3 driver.py`` with YADE imported as a module --
  no shell, and no ``yade`` executable, whose TCP prompt and XMLRPC server
  listen on every interface -- then computes ``result.json`` with the same
  code as the reference engine (:func:`geodem.engines.base.finish`).
- :func:`parse` reads a finished run directory into a
  :class:`~geodem.engines.base.Result` and refuses anything incomplete.
"""
import os
import shutil
import subprocess
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import EngineNotFound, ParseError, RunFailed, UnstableRun
from . import base

NAME = "yade"
INSTALL_HINT = "install it with `apt-get update && apt-get install -y yade`"
RUNTIME_FILES = ("geodem_yade.py", "geodem_yade_breakage.py")
#: Modules of :mod:`geodem.runtime` the YADE runtime imports, copied as geodem_<name>.py.
SHARED_MODULES = ("signals", "stop")
STATUS_FILE = "yade_status.json"
EXIT_UNSTABLE = 3
EXIT_INPUT = 4
LOG_TAIL_LINES = 30


@dataclass(frozen=True)
class Profile:
    """Where YADE lives on this machine."""
    python: str          # Debian's interpreter, the one YADE was built for
    yade_py: str         # folder holding YADE's ``yade`` package

    def env(self):
        """Environment of a YADE process: one thread (2-core machines), YADE on the path."""
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        env["PYTHONPATH"] = self.yade_py
        env["OMP_NUM_THREADS"] = os.environ.get("GEODEM_YADE_THREADS", "1")
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        return env


def _data_dir(name):
    """``templates`` / ``yade_scripts``: in the source tree, or inside an installed wheel."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here.parent / name, here / "_data" / name):
        if cand.is_dir():
            return cand
    raise EngineNotFound(f"geodem's {name}/ folder is missing (broken installation)")


def profile():
    """Find YADE; raise :class:`EngineNotFound` with the install hint.

    ``GEODEM_YADE_PY`` (folder of the ``yade`` package) and
    ``GEODEM_YADE_PYTHON`` (interpreter) override the search.
    """
    python = os.environ.get("GEODEM_YADE_PYTHON", "/usr/bin/python3")
    yade_py = os.environ.get("GEODEM_YADE_PY")
    if not yade_py:
        dpkg = shutil.which("dpkg")
        if dpkg is None:
            raise EngineNotFound(f"YADE not found (no dpkg to locate libyade); {INSTALL_HINT}")
        proc = subprocess.run([dpkg, "-L", "libyade"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise EngineNotFound(f"YADE is not installed (package libyade); {INSTALL_HINT}")
        hits = [ln.strip() for ln in proc.stdout.splitlines()
                if ln.strip().endswith("yade-double/py")]
        if not hits:
            raise EngineNotFound(f"libyade has no yade-double/py folder; {INSTALL_HINT}")
        yade_py = hits[0]
    if not (Path(yade_py) / "yade").is_dir():
        raise EngineNotFound(f"{yade_py} holds no yade package; {INSTALL_HINT}")
    if not Path(python).exists():
        raise EngineNotFound(f"{python} (the system Python YADE needs) is missing; "
                             f"{INSTALL_HINT}")
    return Profile(python, yade_py)


def available():
    """True when :func:`profile` finds YADE (for tests that skip)."""
    try:
        profile()
        return True
    except EngineNotFound:
        return False


def render_driver():
    """Text of ``driver.py``. Its only variable is geodem's version, JSON-quoted."""
    import jinja2
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(_data_dir("templates") / "yade")),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             autoescape=False)
    return env.get_template("driver.py.j2").render(geodem_version=__version__)


def write(specimen, loadcase, params, run_dir, scene_text=None):
    """Write a self-contained YADE run directory; return its path."""
    run_dir = base.write_inputs(specimen, loadcase, params, run_dir, scene_text)
    (run_dir / STATUS_FILE).unlink(missing_ok=True)
    (run_dir / "driver.py").write_text(render_driver())
    src = _data_dir("yade_scripts")
    for name in RUNTIME_FILES:
        shutil.copyfile(src / name, run_dir / name)
    shared = Path(__file__).resolve().parent.parent / "runtime"
    for name in SHARED_MODULES:
        shutil.copyfile(shared / f"{name}.py", run_dir / f"geodem_{name}.py")
    return run_dir


def command(run_dir, prof=None):
    """argv of the YADE process (for the README and tests)."""
    prof = prof or profile()
    return [prof.python, str(Path(run_dir) / "driver.py")]


def log_tail(run_dir, lines=LOG_TAIL_LINES):
    path = Path(run_dir) / "log.txt"
    if not path.exists():
        return ""
    text = path.read_text(errors="replace").splitlines()
    return "\n".join(text[-lines:])


def run(run_dir, progress=False, before_result=None, timeout=None):
    """Run a written run directory in YADE, write result.json, return the Result.

    Parameters
    ----------
    run_dir : path
        Written by :func:`write`.
    progress : bool
        Accepted for the engine interface; YADE's progress is in log.txt.
    before_result : callable(run_dir, metrics), optional
        Called before result.json is written (figures), as for the reference.
    timeout : float, optional
        Seconds before the YADE process is killed (RunFailed).

    Raises
    ------
    EngineNotFound
        YADE is not installed.
    RunFailed
        YADE exited with an error (exit code, run directory and log tail).
    UnstableRun
        The runtime detected non-finite positions; no result.json is written.
    ParseError
        YADE exited cleanly but left incomplete outputs.
    """
    run_dir = Path(run_dir).resolve()
    prof = profile()
    for name in ("driver.py",) + RUNTIME_FILES + tuple(f"geodem_{m}.py" for m in SHARED_MODULES):
        if not (run_dir / name).exists():
            raise ParseError(f"{run_dir}: no {name}; write the run directory with "
                             "geodem.engines.yade.write first")
    (run_dir / "result.json").unlink(missing_ok=True)
    t0 = time.perf_counter()
    with open(run_dir / "log.txt", "w") as log:
        try:
            proc = subprocess.run(command(run_dir, prof), cwd=run_dir, env=prof.env(),
                                  stdin=subprocess.DEVNULL, stdout=log,
                                  stderr=subprocess.STDOUT, timeout=timeout)
        except subprocess.TimeoutExpired:
            raise RunFailed(f"YADE did not finish within {timeout} s", None, run_dir,
                            log_tail(run_dir)) from None
        except OSError as exc:
            raise EngineNotFound(f"cannot start {prof.python}: {exc}; {INSTALL_HINT}") from None
    wall = time.perf_counter() - t0
    tail = log_tail(run_dir)
    if proc.returncode == EXIT_UNSTABLE:
        step = -1
        for ln in tail.splitlines():
            if "UNSTABLE step=" in ln:
                try:
                    step = int(ln.split("UNSTABLE step=")[1].split(":")[0])
                except ValueError:
                    pass
        raise UnstableRun(step, f"YADE run in {run_dir}: non-finite positions\n{tail}")
    if proc.returncode != 0:
        what = "rejected its input" if proc.returncode == EXIT_INPUT else "failed"
        raise RunFailed(f"YADE {what}", proc.returncode, run_dir, tail)
    status = base.read_json(run_dir / STATUS_FILE)
    _check_outputs(run_dir, status)
    extra = {"engine": NAME, "wall_time_s": wall, "stop_reason": status["stop_reason"],
             "timestep_s": status["timestep_s"], "steps": int(status["steps"]),
             "mean_bond_coordination": 2.0 * status["n_bonds"] / max(status["n_particles"], 1),
             "yade_wall_time_s": status["wall_time_s"],
             "break_checks": status["break_checks"],
             "break_check_mode": status["break_check_mode"],
             "break_check_interval": status["break_check_interval"]}
    base.finish(run_dir, extra, before_result)
    return parse(run_dir)


def _check_outputs(run_dir, status):
    """Raise ParseError unless history.csv and breaks.csv are whole and agree with the status."""
    res = base.parse_run_dir(run_dir)
    h, b = res.history, res.breaks
    if len(h) == 0:
        raise ParseError(f"{run_dir}/history.csv: no rows")
    import pandas as pd
    num = h[base.HISTORY_COLUMNS].drop(columns=[]).apply(pd.to_numeric, errors="coerce")
    if not np.isfinite(num.to_numpy(dtype=float)).all():
        raise ParseError(f"{run_dir}/history.csv: truncated or non-numeric rows")
    if int(h["step"].iloc[-1]) != int(status["steps"]):
        raise ParseError(f"{run_dir}/history.csv ends at step {int(h['step'].iloc[-1])}, "
                         f"the run at step {status['steps']} (truncated)")
    if b[["step", "bond", "i", "j"]].isna().any().any() or not b["mode"].isin(
            ["tension", "compression"]).all():
        raise ParseError(f"{run_dir}/breaks.csv: truncated or malformed rows")
    for mode in ("tension", "compression"):
        n_log = int((b["mode"] == mode).sum())
        n_hist = int(h[f"bonds_broken_{mode}"].iloc[-1])
        if n_log != n_hist or n_log != int(status[f"bonds_broken_{mode}"]):
            raise ParseError(f"{run_dir}: {n_log} {mode} breaks in breaks.csv, {n_hist} in "
                             "history.csv (truncated output)")


def parse(run_dir):
    """The Result of a finished YADE run directory.

    Raises
    ------
    ParseError
        result.json or yade_status.json missing (unfinished run), or
        history/breaks truncated. Nothing half-parsed is returned.
    """
    run_dir = Path(run_dir)
    for name in (STATUS_FILE, "result.json", "history.csv", "breaks.csv"):
        if not (run_dir / name).exists():
            raise ParseError(f"{run_dir}: no {name} (the YADE run did not finish)")
    status = base.read_json(run_dir / STATUS_FILE)
    try:
        _check_outputs(run_dir, status)
    except (ValueError, KeyError) as exc:
        raise ParseError(f"{run_dir}: malformed output ({exc})") from None
    res = base.parse_run_dir(run_dir)
    if not res.finished:
        raise ParseError(f"{run_dir}: no result.json")
    res.extra["engine"] = NAME
    res.extra["status"] = status
    return res


def finish(run_dir):
    """Write result.json for a run directory that was run by hand (``python3 driver.py``)."""
    run_dir = Path(run_dir)
    status = base.read_json(run_dir / STATUS_FILE)
    _check_outputs(run_dir, status)
    extra = {"engine": NAME, "wall_time_s": status["wall_time_s"],
             "stop_reason": status["stop_reason"], "timestep_s": status["timestep_s"],
             "steps": int(status["steps"]),
             "mean_bond_coordination": 2.0 * status["n_bonds"] / max(status["n_particles"], 1)}
    base.finish(run_dir, extra)
    return parse(run_dir)
