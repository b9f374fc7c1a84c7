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
