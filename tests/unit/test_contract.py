"""The typed run-directory contract: round trip, strict keys, schema version, its docs."""
import json
from pathlib import Path

import pytest

from geodem.runtime import contract as C

ROOT = Path(__file__).resolve().parents[2]


def test_round_trip_through_files(tmp_path, contract_loadcase, contract_params):
    lc, pa = contract_loadcase, contract_params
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
def test_missing_key_is_named(path, contract_loadcase):
    d = contract_loadcase.to_dict()
    del _nested(d, path)[path[-1]]
    with pytest.raises(C.ParseError, match=path[-1]):
        C.LoadCase.from_dict(d, "loadcase.json")


@pytest.mark.parametrize("path", [("peak_window",), ("stop", "max_strian"),
                                  ("groups", "1", "colour")])
def test_unknown_key_is_named(path, contract_loadcase):
    d = contract_loadcase.to_dict()
    _nested(d, path)[path[-1]] = 1.0
    with pytest.raises(C.ParseError, match=f"unknown key.*{path[-1]}"):
        C.LoadCase.from_dict(d, "loadcase.json")


def test_params_missing_and_unknown_keys(contract_params):
    d = contract_params.to_dict()
    del d["break_check"]["mode"]
    with pytest.raises(C.ParseError, match=r"break_check: missing key\(s\) mode"):
        C.Params.from_dict(d, "params.json")
    d = contract_params.to_dict()
    d["solver"]["threds"] = 2
    with pytest.raises(C.ParseError, match=r"solver: unknown key\(s\) threds"):
        C.Params.from_dict(d, "params.json")


@pytest.mark.parametrize("path,value,what", [
    (("axis",), "z", "integer"), (("stop", "require_breaks"), 1, "true or false"),
    (("groups", "0", "velocity"), [0.0, 1.0], "3 components"),
    (("plates", "0", "control"), "force", "one of"), (("measure", "area_m2"), None, "number"),
    (("measure", "name"), "middle", "no group 'middle'"),
    (("plates", "0", "mass_kg"), 0.0, "mass_kg > 0")])
def test_bad_values_are_refused(path, value, what, contract_loadcase):
    d = contract_loadcase.to_dict()
    _nested(d, path)[path[-1]] = value
    with pytest.raises(C.ParseError, match=what):
        C.LoadCase.from_dict(d, "loadcase.json")


def test_old_schema_is_refused_with_a_clear_message(tmp_path, contract_loadcase):
    d = contract_loadcase.to_dict()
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
    from geodem.runtime.contract_docs import markdown
    assert markdown() in text, ("docs/run_directory.md is out of date: run "
                                "`python -m geodem.runtime.contract_docs` and paste it")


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
