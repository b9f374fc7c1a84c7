"""The engine interface: every registered engine implements it, and runs through run_engine."""
import inspect
import json
import subprocess
import sys

import pytest

from geodem.engines import ENGINES, PLANNED, engine_table, get_engine
from geodem.engines.interface import Engine, Profile, run_engine
from geodem.errors import EngineNotFound

from .engine_cases import pair_case

SIGNATURES = {"profile": [], "write": ["specimen", "loadcase", "params", "run_dir", "scene_text"],
              "execute": ["run_dir", "progress", "timeout", "on_row"], "read": ["run_dir"]}


@pytest.mark.parametrize("name", list(ENGINES))
def test_every_engine_implements_the_interface(name):
    eng = get_engine(name)
    assert isinstance(eng, Engine) and eng.name == name
    for method, params in SIGNATURES.items():
        sig = list(inspect.signature(getattr(eng, method)).parameters)
        assert sig[:len(params)] == params, f"{name}.{method}{sig}"
    ok, info = eng.available()
    if ok:
        assert isinstance(info, Profile) and info.name == name and info.version
    else:
        assert isinstance(info, str) and len(info) > 10     # says why not


@pytest.mark.parametrize("name", list(ENGINES))
def test_run_engine_runs_every_available_engine(tmp_path, name):
    eng = get_engine(name)
    ok, why = eng.available()
    if not ok:
        pytest.skip(f"{name} is not available here: {why}")
    sp, lc, params, k, L = pair_case(0.5)
    res = run_engine(eng, sp, lc, params, tmp_path / name)
    assert res.finished and res.status.engine == name and res.metrics["engine"] == name
    assert res.metrics["bonds_broken_tension"] == 1
    assert (tmp_path / name / "status.json").exists()
    assert eng.parse(tmp_path / name).metrics == res.metrics


def test_unknown_and_planned_engines_say_so():
    with pytest.raises(EngineNotFound, match="unknown engine"):
        get_engine("pfc3d")
    for name in PLANNED:
        with pytest.raises(EngineNotFound, match="not built yet"):
            get_engine(name)


def test_geodem_engines_lists_every_engine():
    out = subprocess.run([sys.executable, "-m", "geodem", "engines", "--json"],
                         capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rows = json.loads(out.stdout)
    assert [r["engine"] for r in rows] == list(ENGINES) + list(PLANNED)
    assert rows == engine_table()
    for r in rows:
        assert r["available"] == (r["version"] is not None)
        assert r["details"]
