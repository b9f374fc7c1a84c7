"""The typed run-directory contract: round trip, strict keys, schema version, its docs."""
import json
from pathlib import Path

import pytest

from geodem.runtime import contract as C

ROOT = Path(__file__).resolve().parent.parent


def _plate(name, z, nz, control="velocity"):
    extra = dict(pressure_Pa=1e6, area_m2=1e-4, mass_kg=1e-3) if control == "pressure" \
        else dict(pressure_Pa=0.0, area_m2=0.0, mass_kg=0.0)
    return C.Plate(name=name, point=(0.0, 0.0, z), normal=(0.0, 0.0, nz),
                   velocity=(0.0, 0.0, -0.1 * (nz < 0)), stiffness_scale=1.0,
                   control=control, friction=0.0, seated=False, **extra)


def loadcase():
    return C.LoadCase(
        schema=C.SCHEMA_VERSION, kind="uniaxial_compression", axis=2, sign=1.0,
        groups=(C.Group(name="bottom", particles=(0, 1, 2), velocity=(0.0, 0.0, 0.0)),
                C.Group(name="top", particles=(7, 8), velocity=(0.0, 0.0, -0.05))),
        plates=(_plate("side", 0.0, 1.0, "pressure"),),
        measure=C.Measure(source="group", name="top", opposite="bottom", area_m2=4e-4,
                          length_m=0.04, lateral_axes=(0, 1)),
        signals=("axial_strain", "axial_strain_mid", "lateral_strain", "axial_force_N",
                 "axial_stress_Pa"),
        stop=C.Stop(rule="stress_drop", max_strain=0.01, drop_fraction=0.5, min_strain_after_peak=5e-4,
                    max_steps=1000, require_breaks=True),
        analysis=C.AnalysisSettings(modulus_window=(0.1, 0.5), crack_initiation_fraction=5e-3,
                                    dynamic_ratio=1e-2, quasi_static_limit=5e-4,
                                    vtk_strains=()),
        record_interval=100, settle_steps=0, strain_rate_per_s=10.0)


def params():
    return C.Params(
        schema=C.SCHEMA_VERSION,
        material=C.Material(density=2650.0, youngs_modulus=3.5e11, friction=0.0),
        damping=C.Damping(kind="local", coefficient=0.7), timestep_s=1e-8,
        progressive=C.Progressive(alpha=1.5, b=4.0, variant="product", count="all"),
        break_check=C.BreakCheck(mode="every", interval=1, near_fraction=0.9,
                                 resolution="all"),
        broken_contact="surface",
        solver=C.SolverSettings(timestep_safety=0.2, skin=0.3, check_interval=100,
                                max_overlap=0.5, threads=0))


def test_round_trip_through_files(tmp_path):
    lc, pa = loadcase(), params()
    C.write(str(tmp_path), lc, pa)
    lc2, pa2 = C.read_inputs(str(tmp_path))
    assert lc2 == lc and pa2 == pa
    assert lc2.group("top").particles == (7, 8)


def _nested(d, path):
    for k in path[:-1]:
        d = d[k] if not isinstance(d, list) else d[int(k)]
    return d


@pytest.mark.parametrize("path", [("kind",), ("stop", "max_strain"), ("measure", "opposite"),
                                  ("groups", "0", "velocity"), ("plates", "0", "mass_kg"),
                                  ("analysis", "dynamic_ratio"), ("settle_steps",)])
def test_missing_key_is_named(path):
    d = loadcase().to_dict()
    del _nested(d, path)[path[-1]]
    with pytest.raises(C.ParseError, match=path[-1]):
        C.LoadCase.from_dict(d, "loadcase.json")


@pytest.mark.parametrize("path", [("peak_window",), ("stop", "max_strian"),
                                  ("groups", "1", "colour")])
def test_unknown_key_is_named(path):
    d = loadcase().to_dict()
    _nested(d, path)[path[-1]] = 1.0
    with pytest.raises(C.ParseError, match=f"unknown key.*{path[-1]}"):
        C.LoadCase.from_dict(d, "loadcase.json")


def test_params_missing_and_unknown_keys():
    d = params().to_dict()
    del d["break_check"]["mode"]
    with pytest.raises(C.ParseError, match=r"break_check: missing key\(s\) mode"):
        C.Params.from_dict(d, "params.json")
    d = params().to_dict()
    d["solver"]["threds"] = 2
    with pytest.raises(C.ParseError, match=r"solver: unknown key\(s\) threds"):
        C.Params.from_dict(d, "params.json")


@pytest.mark.parametrize("path,value,what", [
    (("axis",), "z", "integer"), (("stop", "require_breaks"), 1, "true or false"),
    (("groups", "0", "velocity"), [0.0, 1.0], "3 components"),
    (("plates", "0", "control"), "force", "one of"), (("measure", "area_m2"), None, "number"),
    (("measure", "name"), "middle", "no group 'middle'"),
    (("plates", "0", "mass_kg"), 0.0, "mass_kg > 0")])
def test_bad_values_are_refused(path, value, what):
    d = loadcase().to_dict()
    _nested(d, path)[path[-1]] = value
    with pytest.raises(C.ParseError, match=what):
        C.LoadCase.from_dict(d, "loadcase.json")


def test_old_schema_is_refused_with_a_clear_message(tmp_path):
    d = loadcase().to_dict()
    del d["schema"]                       # geodem 0.1 wrote no version
    (tmp_path / "loadcase.json").write_text(json.dumps(d))
    with pytest.raises(C.ParseError, match="schema 1.*write the run directory again"):
        C.read(str(tmp_path), "loadcase.json")
    d["schema"] = C.SCHEMA_VERSION + 1
    (tmp_path / "loadcase.json").write_text(json.dumps(d))
    with pytest.raises(C.ParseError, match=f"schema {C.SCHEMA_VERSION + 1}"):
        C.read(str(tmp_path), "loadcase.json")


def test_recorded_old_run_directory_is_refused():
    from geodem.analysis.results import parse_run_dir
    from geodem.errors import ParseError
    old = ROOT / "tests" / "data" / "schema1_run"
    with pytest.raises(ParseError, match="schema 1"):
        parse_run_dir(old)


def test_docs_are_generated_from_the_contract():
    text = (ROOT / "docs" / "run_directory.md").read_text()
    assert C.markdown() in text, ("docs/run_directory.md is out of date: run "
                                  "`python -m geodem.runtime.contract --docs` and paste it")


def test_runtime_imports_nothing_outside_stdlib_and_numpy():
    import ast
    allowed = {"abc", "csv", "dataclasses", "json", "math", "os", "time", "numpy"}
    for f in sorted((ROOT / "geodem" / "runtime").glob("*.py")):
        tree = ast.parse(f.read_text())
        for node in ast.walk(tree):
            if isinstance(node, ast.Import):
                names = [a.name.split(".")[0] for a in node.names]
            elif isinstance(node, ast.ImportFrom):
                if node.level:               # relative: within the runtime
                    continue
                names = [node.module.split(".")[0]]
            else:
                continue
            assert set(names) <= allowed, f"{f.name} imports {names}"
