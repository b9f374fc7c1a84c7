"""The package keeps the shape DESIGN.md gives it (measured by benchmarks/architecture.py)."""
import importlib.util
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def shape():
    spec = importlib.util.spec_from_file_location("architecture",
                                                  ROOT / "benchmarks" / "architecture.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod.measure(ROOT / "geodem")


def test_no_import_circles_and_no_import_up_the_layers(shape):
    assert shape["circles"] == []
    assert shape["upward_imports"] == []


def test_the_top_level_holds_only_the_error_tree_and_the_specimen(shape):
    assert shape["top_level_files"] == ["__init__.py", "__main__.py", "errors.py",
                                        "specimen.py"]


def test_what_importing_a_module_runs_stands_on_at_most_ten_floors(shape):
    assert shape["eager_imports_only"]["floors"] <= 10, shape["eager_imports_only"]


def test_every_function_fits_on_a_screen_with_few_parameters(shape):
    assert shape["longest_function"]["lines"] <= 80, shape["longest_function"]
    assert shape["most_parameters"]["parameters"] <= 12, shape["most_parameters"]


def test_the_measure_sees_a_circle_and_an_upward_import(tmp_path):
    """The checks above can fail: a made-up package with both is measured as having them."""
    spec = importlib.util.spec_from_file_location("architecture",
                                                  ROOT / "benchmarks" / "architecture.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    pkg = tmp_path / "geodem"
    for sub in ("runtime", "cli"):
        (pkg / sub).mkdir(parents=True)
        (pkg / sub / "__init__.py").write_text("")
    (pkg / "__init__.py").write_text("")
    (pkg / "runtime" / "a.py").write_text("from ..cli import b\n")
    (pkg / "cli" / "b.py").write_text("from ..runtime import a\n")
    got = mod.measure(pkg)
    assert got["circles"] == [["geodem.cli.b", "geodem.runtime.a"]]
    assert "geodem.runtime.a -> geodem.cli.b" in got["upward_imports"]


#: What runs many things at once: only the study executors may use it.
POOLS = ("multiprocessing", "concurrent.futures", "dask", "distributed")
EXECUTORS = "workflows/executors/"


def _pool_uses(path):
    """(line, what) of every import of a pool library and every class or function named
    like a pool in one file."""
    import ast
    found = []
    for node in ast.walk(ast.parse(path.read_text(), filename=str(path))):
        names, pools = [], []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            names = [node.module or ""] + [a.name for a in node.names]
            if node.level:                      # a module of geodem: only its name counts
                pools, names = [n for n in names if n.split(".")[-1] == "pool"], []
        found += [(node.lineno, n) for n in names
                  if n.split(".")[0] in POOLS or "pool" in n.lower()] + \
            [(node.lineno, n) for n in pools]
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)) and "pool" in node.name.lower():
            found.append((node.lineno, f"defines {node.name}"))
    return found


def test_only_the_executors_run_things_in_parallel():
    """Every study submits its runs through geodem.workflows.executors: no other module
    imports multiprocessing, concurrent.futures or dask, or defines a pool of its own (the
    batch, the series, the packings had one each before one pool, then one executor)."""
    pkg = ROOT / "geodem"
    found = [f"{f.relative_to(pkg)}:{line}: {what}" for f in sorted(pkg.rglob("*.py"))
             if EXECUTORS not in f.relative_to(pkg).as_posix()
             for line, what in _pool_uses(f)]
    assert found == []
    # the check sees them where they are
    assert _pool_uses(pkg / "workflows" / "executors" / "local.py")


def test_every_many_run_command_runs_through_the_executor():
    """batch, series, --stones, envelope, calibrate and sensitivity open the executor of
    --scheduler / -j (cli.common.study_executor), and the workflows hand their runs to it
    (executors.run_study)."""
    cli = ROOT / "geodem" / "cli"
    for name in ("batch", "series", "stones", "envelope", "calibrate", "sensitivity"):
        assert "study_executor(args)" in (cli / f"{name}.py").read_text(), name
    wf = ROOT / "geodem" / "workflows"
    for name in ("batch", "packings"):
        assert "run_study(" in (wf / f"{name}.py").read_text(), name
    for name in ("series", "stones", "envelope", "measure", "calibrate", "sensitivity"):
        text = (wf / f"{name}.py").read_text()
        assert "run_job" not in text and "pack_job" not in text, name
