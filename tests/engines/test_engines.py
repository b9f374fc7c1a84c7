"""The engine interface: every registered engine implements it, and runs through run_engine."""
import inspect
import json
import subprocess
import sys

import pytest

from geodem import engines
from geodem.engines import ENGINES, PLANNED, engine_table, get_engine
from geodem.engines.interface import Engine, Profile
from geodem.workflows.execute import read_result, run_engine
from geodem.errors import EngineNotFound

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
def test_run_engine_runs_every_available_engine(tmp_path, pair_case, name):
    eng = get_engine(name)
    ok, why = eng.available()
    if not ok:
        pytest.skip(f"{name} is not available here: {why}")
    sp, lc, params, k, L = pair_case(0.5)
    res = run_engine(eng, sp, lc, params, tmp_path / name)
    assert res.finished and res.status.engine == name and res.metrics["engine"] == name
    assert res.metrics["bonds_broken_tension"] == 1
    assert (tmp_path / name / "status.json").exists()
    assert read_result(eng, tmp_path / name).metrics == res.metrics


def test_an_unknown_engine_is_refused_with_the_known_ones():
    known = ", ".join(ENGINES)
    with pytest.raises(EngineNotFound, match=rf"^unknown engine 'pfc3d' \(known: {known}\)$"):
        get_engine("pfc3d")


def test_a_planned_engine_is_refused_with_its_message_and_listed_as_unavailable(monkeypatch):
    """No engine is planned today (PLANNED is empty), so one is planned here: get_engine
    refuses it with PLANNED's message, not as unknown, and the engine table lists it
    after the registered engines, unavailable, with that message as its details."""
    why = "pfc3d: planned, not built yet"
    monkeypatch.setitem(engines.PLANNED, "pfc3d", why)
    with pytest.raises(EngineNotFound) as info:
        get_engine("pfc3d")
    assert str(info.value) == why
    rows = engine_table()
    assert [r["engine"] for r in rows] == list(ENGINES) + ["pfc3d"]
    assert rows[-1] == {"engine": "pfc3d", "available": False, "version": None,
                        "executable": None, "details": why}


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


def test_reference_engine_drives_a_pressure_plate_from_the_contract(tmp_path, pair_case):
    """A plate under pressure control, written in loadcase.json, settles on a sphere
    that rests on a fixed plate: the force it reads is the pressure times its area."""
    import dataclasses

    import numpy as np

    from geodem.geometry import Box
    from geodem.specimen import Bonds, Particles, Specimen
    from geodem.runtime import contract as C
    r = 1e-3
    sp = Specimen(Particles(np.zeros((1, 3)), np.array([r]), 2650.0), Bonds.empty(),
                  Box(lower_corner=(-r, -r, -r), size=(2 * r, 2 * r, 2 * r)), {})
    _, lc, params, _, _ = pair_case(0.5)
    p, area = 2e6, 1e-6
    mass = 5 * 2650.0 * 4 / 3 * np.pi * r ** 3
    plates = (C.Plate(name="bottom", point=(0.0, 0.0, -r), normal=(0.0, 0.0, 1.0),
                      velocity=(0.0, 0.0, 0.0), stiffness_scale=1.0, control="velocity",
                      pressure_Pa=0.0, area_m2=0.0, mass_kg=0.0, friction=0.0, seated=False),
              C.Plate(name="top", point=(0.0, 0.0, r), normal=(0.0, 0.0, -1.0),
                      velocity=(0.0, 0.0, 0.0), stiffness_scale=1.0, control="pressure",
                      pressure_Pa=p, area_m2=area, mass_kg=mass, friction=0.0, seated=False))
    lc = dataclasses.replace(
        lc, kind="uniaxial_compression", sign=1.0, groups=(), plates=plates,
        measure=C.Measure(source="plate", name="top", opposite="bottom", area_m2=area,
                          length_m=2 * r, lateral_axes=(0, 1)),
        stop=dataclasses.replace(lc.stop, max_steps=20000), record_interval=200)
    res = run_engine(get_engine("reference"), sp, lc, params, tmp_path / "run")
    late = res.history["axial_force_N"].to_numpy()[-20:]
    assert np.mean(late) == pytest.approx(p * area, rel=1e-2)
    # compressed by the plate: the strain is the two overlaps over the height
    k = 0.5 * np.pi * params.material.youngs_modulus * r
    assert res.history["axial_strain"].iloc[-1] == pytest.approx(2 * p * area / k / (2 * r),
                                                                 rel=0.05)


@pytest.mark.parametrize("name", list(ENGINES))
def test_every_engine_runs_without_a_break_check(tmp_path, pair_case, name):
    """break_check.mode = "none": an elastic run, no bond broken, 0 checks in status.json
    (the reference engine used to divide by its interval, 0, after the loop)."""
    import dataclasses
    eng = get_engine(name)
    ok, why = eng.available()
    if not ok:
        pytest.skip(f"{name} is not available here: {why}")
    sp, lc, params, k, L = pair_case(0.5)
    params = dataclasses.replace(params, break_check=dataclasses.replace(
        params.break_check, mode="none", interval=0))
    res = run_engine(eng, sp, lc, params, tmp_path / name)
    assert res.finished and res.status.break_checks == 0
    assert res.metrics["bonds_broken_tension"] == 0
