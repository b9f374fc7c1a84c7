"""The test-kind registry, the paper's reference values and the report table built from both."""
import importlib
import math
import re
import subprocess
import sys
import types

import pytest

from geodem.scene import kinds
from geodem.analysis.kind_metrics import EXTRA_METRICS
from geodem.errors import GeodemError
from geodem.scene.kinds import KINDS, ReportRow, TestKind, get_kind
from geodem.scene.paper import PAPER_FILE, PaperTable, PaperValue, paper_entries, paper_table
from geodem.report.paper import format_table, paper_rows
from geodem.scene.schema import SECTIONS

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

CITATION = re.compile(r"\b(section \d|Table \d|Fig\. \d|Eq\. \d)")


def test_every_kind_declares_builder_sign_metrics_rows_and_labels():
    assert list(KINDS) == ["uniaxial_compression", "direct_tension", "brazilian", "crushing",
                           "triaxial_compression", "oedometer", "sleeper"]
    for name, k in KINDS.items():
        assert k.name == name and k.label
        module, func = k.builder.split(":")
        assert callable(getattr(importlib.import_module(module), func)), k.builder
        assert k.loading_sign in (1.0, -1.0)
        assert all(m in EXTRA_METRICS for m in k.metrics), k.metrics
        assert k.report_rows and all(isinstance(r, ReportRow) for r in k.report_rows)
        assert len(k.axis_labels) == 2 and all(k.axis_labels)
        for row in k.table_rows():
            assert row.paper is None or isinstance(paper_entries()[row.paper], PaperValue), row


def test_the_scene_offers_exactly_the_registered_kinds():
    kind = next(f for f in SECTIONS["test"].__dataclass_fields__.values() if f.name == "kind")
    assert set(kind.metadata["choices"]) == set(KINDS)
    assert kind.default in KINDS


def test_signs_and_metrics_of_the_kinds():
    assert [get_kind(k).loading_sign for k in KINDS] == [1.0, -1.0, 1.0, 1.0, 1.0, 1.0, 1.0]
    assert [get_kind(k).metrics for k in KINDS][:3] == [(), ("specimen_tensile_strength_Pa",),
                                                        ("specimen_tensile_strength_Pa",)]
    assert {"sigma_char_Pa", "p_min_Pa", "p_avg_Pa", "breakage_strain"} <= \
        set(get_kind("crushing").metrics)
    assert [get_kind(k).strain_is_material for k in KINDS] == [True, True, False, False, True,
                                                               False, False]
    # Martin's volumetric crack measures: the compression tests of a middle third
    assert [get_kind(k).volumetric for k in KINDS] == [True, False, False, False, True, False,
                                                       False]
    assert get_kind("oedometer").reads == get_kind("sleeper").reads == ("bed",)
    assert get_kind("triaxial_compression").reads == ("triaxial", "material")


def test_an_unknown_kind_names_the_known_ones():
    with pytest.raises(GeodemError, match="'shear'.*uniaxial_compression, direct_tension"):
        get_kind("shear")


def test_a_kind_is_registered_once(monkeypatch):
    monkeypatch.setattr(kinds, "KINDS", dict(KINDS))
    with pytest.raises(GeodemError, match="twice"):
        kinds.register(KINDS["brazilian"])


def test_a_builder_that_disagrees_with_the_registry_is_refused(monkeypatch):
    """loadcase_from_scene checks the kind and sign the builder writes."""
    from geodem.loadcases import loadcase_from_scene
    fake = types.ModuleType("fake_builders")
    fake.pull = lambda specimen, test: types.SimpleNamespace(kind="pull", sign=1.0)
    monkeypatch.setitem(sys.modules, "fake_builders", fake)
    spec = TestKind("pull", "pull", "fake_builders:pull", -1.0, True, (), (), ("e", "s"))
    monkeypatch.setitem(KINDS, "pull", spec)
    scene = types.SimpleNamespace(test=types.SimpleNamespace(kind="pull"))
    with pytest.raises(GeodemError, match="sign \\+1; geodem.scene.kinds says 'pull', -1"):
        loadcase_from_scene(scene, None)


def test_registry_paper_and_materials_import_no_numpy():
    code = ("import sys, geodem.scene.kinds, geodem.scene.paper, geodem.scene.materials, geodem.scene.schema; "
            "bad = [m for m in ('numpy', 'numba', 'geodem.engines') if m in sys.modules]; "
            "assert not bad, bad")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr


def test_the_paper_file_parses_and_every_value_is_cited():
    entries = paper_entries()
    assert len(entries) >= 20
    for key, e in entries.items():
        assert CITATION.search(e.cite), (key, e.cite)
        if isinstance(e, PaperValue):
            assert math.isfinite(e.value) and e.unit, key
        else:
            assert isinstance(e, PaperTable) and len(e.units) == len(e.columns)
            assert e.rows and all(len(r) == len(e.columns) for r in e.rows), key


def test_the_papers_tables_are_there():
    t1 = paper_table("triaxial.friction_angle")
    assert t1.column("confinement") == (1e6, 10e6) and t1.column("paper_dem") == (49.0, 31.0)
    t2 = paper_table("crushing.strength_statistics")
    assert t2.column("n_particles") == (300.0, 500.0, 700.0, 1000.0)
    assert t2.column("sigma_0")[0] == 81.45e6 and t2.column("r2_p_avg")[-1] == 0.91


def _raw(key):
    """A paper.toml value read straight from the file, not through geodem.scene.paper."""
    with open(PAPER_FILE, "rb") as fh:
        node = tomllib.load(fh)
    for part in key.split("."):
        node = node[part]
    return node["value"]


def _metrics(kind):
    """result.json-like metrics with a number for every row of ``kind``."""
    m = {"kind": kind, "crack_initiation_fraction": 0.005}
    for n, row in enumerate(get_kind(kind).table_rows()):
        m[row.metric] = 0.001 * (n + 1)
    return m


@pytest.mark.parametrize("kind", list(KINDS))
def test_the_report_shows_the_papers_values_from_the_data_file(kind):
    m = _metrics(kind)
    rows = paper_rows(m)
    spec = get_kind(kind).table_rows()
    assert [r[0] for r in rows] == [s.text(m) for s in spec]
    for (label, ours, ref), s in zip(rows, spec):
        assert ours == pytest.approx(0.001 * (spec.index(s) + 1) * s.scale)
        if s.paper is None:
            assert ref is None, label
        else:
            assert ref == pytest.approx(_raw(s.paper) * s.scale), label


@pytest.mark.parametrize("kind,expected", [
    ("uniaxial_compression", {"E [GPa]": "65", "C0 [MPa]": "200", "breakage strain [%]": "0.3",
                              "crack initiation (0.50% bonds) [MPa]": "-",
                              "crack initiation (crack vol. strain) [MPa]": "-",
                              "crack damage (vol. strain reversal) [MPa]": "-",
                              "first break [MPa]": "-", "compression breaks [%]": "40",
                              "mean bond coordination": "6.6"}),
    ("direct_tension", {"tensile strength [MPa]": "-", "E [GPa]": "65",
                        "compression breaks [%]": "20", "mean bond coordination": "6.6"}),
    ("brazilian", {"T_B [MPa]": "20", "compression breaks [%]": "-",
                   "mean bond coordination": "6.6"}),
])
def test_the_table_text_per_kind(kind, expected):
    lines = format_table(_metrics(kind)).splitlines()[1:]
    paper = {label: ref for label, _, ref in (line.rsplit(None, 2) for line in lines)}
    assert {k: paper[k] for k in expected} == expected
    assert list(paper)[-2:] == ["peak strain [%]", "wall time [s]"]


def test_a_missing_metric_is_an_error_not_a_blank():
    m = _metrics("brazilian")
    del m["specimen_tensile_strength_Pa"]
    with pytest.raises(KeyError):
        paper_rows(m)


def test_the_table_says_how_the_specimen_failed():
    """The failure block's crack initiation over the peak (beside the paper's 0.4 for a UCS),
    the broken fraction and the band excess end the table; a run without it has no such rows."""
    from geodem.report.paper import failure_rows
    band = {"band_2d": {"excess": 0.21}}
    m = {"kind": "uniaxial_compression", "crack_initiation_fraction": 0.005, "failure": {
        "crack_initiation_over_peak": 0.9, "crack_initiation_volumetric_over_peak": 0.6,
        "broken_fraction_final": 0.43, "localisation": {"final": band}}}
    rows = {label: (ours, ref) for label, ours, ref in failure_rows(m)}
    assert rows["crack initiation (0.50% bonds) / peak"] == (0.9, 0.4)
    assert rows["crack initiation (crack vol. strain) / peak"] == (0.6, 0.4)
    assert rows["bonds broken at the end [%]"] == (43.0, None)
    assert rows["damage band excess"] == (0.21, None)
    m["kind"] = "direct_tension"      # no paper value; no volumetric strain in tension
    assert failure_rows(m)[0][2] is None
    assert not any("vol. strain" in label for label, _, _ in failure_rows(m))
    assert failure_rows({"kind": "uniaxial_compression", "failure": None}) == []


@pytest.mark.parametrize("kind", ["oedometer", "sleeper"])
def test_a_beds_table_has_no_rock_rows_and_no_papers_values(kind):
    # A bed is loaded, not failed: the paper's packing coordination and a peak strain
    # are numbers of a rock specimen, not of a heap of stones.
    rows = paper_rows(_metrics(kind))
    labels = [r[0] for r in rows]
    assert "mean bond coordination" not in labels and "peak strain [%]" not in labels
    assert labels[-1] == "wall time [s]" and "settlement [mm]" in labels
    assert all(ref is None for _, _, ref in rows)
    assert "peak strain [%]" in [r[0] for r in paper_rows(_metrics("uniaxial_compression"))]
