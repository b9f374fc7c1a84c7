"""Material presets: named, cited, overridable; no material value is a silent default."""
import dataclasses
import re
from pathlib import Path

import pytest

from geodem.cli.main import main
from geodem.errors import SceneError
from geodem.scene.materials import material_presets
from geodem.scene.schema import (MaterialSection, dump_scene, load_scene, parse_set, scene_from_dict)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
MATERIAL_KEYS = [f.name for f in dataclasses.fields(MaterialSection) if f.name != "preset"]
#: Every value of the paper must say where in it: a section, table, figure or equation.
CITATION = re.compile(r"\b(section \d|Table \d|Fig\. \d|Eq\. \d)")


def full_granite(**over):
    """Every material value given, without a preset."""
    return {"density": "2650 kg/m^3", "youngs_modulus": "350 GPa",
            "tensile_strength": "845 MPa", "compressive_strength": "2600 MPa",
            "friction": 0.0, **over}


@pytest.mark.parametrize("name,E,rmt,rmc", [("granite", 350e9, 845e6, 2600e6),
                                            ("ballast", 700e9, 1300e6, 4000e6)])
def test_presets_load_with_the_papers_values(name, E, rmt, rmc):
    m = scene_from_dict({"material": {"preset": name}}).material
    assert (m.preset, m.youngs_modulus, m.tensile_strength, m.compressive_strength) == \
        (name, E, rmt, rmc)
    assert m.density == 2650.0 and m.friction == 0.0


def test_every_preset_gives_every_material_value_and_cites_it():
    presets = material_presets()
    assert list(presets)[:2] == ["granite", "granite_calibrated"]
    for p in presets.values():
        assert sorted(p.values) == sorted(MATERIAL_KEYS), p.name
        assert p.description.strip()
        for key, pv in p.values.items():
            if pv.own_choice or pv.source == "calibrated":
                assert len(pv.cite) > 20, (p.name, key)   # says why
            else:
                assert CITATION.search(pv.cite), (p.name, key, pv.cite)


def test_no_material_value_has_a_schema_default():
    for f in dataclasses.fields(MaterialSection):
        if f.name != "preset":
            assert f.default is dataclasses.MISSING, f.name
            assert f.default_factory is dataclasses.MISSING, f.name


def test_a_scene_overrides_one_value_of_its_preset():
    m = scene_from_dict({"material": {"preset": "granite", "youngs_modulus": "300 GPa"}}).material
    assert m.youngs_modulus == 300e9
    assert (m.tensile_strength, m.compressive_strength, m.density) == (845e6, 2600e6, 2650.0)
    # --set the preset of a scene file: the new preset's values, the file's overrides kept
    s = load_scene(EXAMPLES / "granite_ucs.toml", parse_set(["material.preset=ballast",
                                                             "material.friction=0.2"]))
    assert (s.material.youngs_modulus, s.material.friction) == (700e9, 0.2)


def test_all_values_without_a_preset_are_accepted():
    m = scene_from_dict({"material": full_granite()}).material
    assert m.preset == "" and m.tensile_strength == 845e6


@pytest.mark.parametrize("missing", MATERIAL_KEYS)
def test_without_a_preset_a_missing_value_is_named_with_the_presets(missing):
    table = {k: v for k, v in full_granite().items() if k != missing}
    with pytest.raises(SceneError) as err:
        scene_from_dict({"material": table})
    assert err.value.key == f"material.{missing}"
    assert "is required" in str(err.value)
    assert "granite" in str(err.value) and "ballast" in str(err.value)


def test_a_scene_without_material_is_refused_not_granite():
    with pytest.raises(SceneError, match=r"material\.density: is required.*granite, granite_calibrated, ballast"):
        scene_from_dict({"packing": {"n_particles": 100}})


def test_an_unknown_preset_lists_the_presets():
    with pytest.raises(SceneError) as err:
        scene_from_dict({"material": {"preset": "basalt"}})
    assert err.value.key == "material.preset"
    assert "'basalt'" in str(err.value) and "granite, granite_calibrated, ballast" in str(err.value)


def test_a_bad_value_is_named_before_missing_ones():
    with pytest.raises(SceneError, match=r"material\.youngs_modulus: unit 'mm'"):
        scene_from_dict({"material": {"youngs_modulus": "3 mm"}})


@pytest.mark.parametrize("key", ["tensile_strength", "compressive_strength"])
def test_bond_strengths_under_bonds_point_to_material(key):
    with pytest.raises(SceneError) as err:
        scene_from_dict({"material": {"preset": "granite"}, "bonds": {key: "1 MPa"}})
    assert err.value.key == f"bonds.{key}" and f"material.{key}" in str(err.value)


def test_dumped_scene_reloads_to_the_same_material(tmp_path):
    s = scene_from_dict({"material": {"preset": "ballast", "tensile_strength": "1 GPa"}})
    p = tmp_path / "s.toml"
    p.write_text(dump_scene(s))
    assert load_scene(p) == s and "preset = \"ballast\"" in p.read_text()


def test_every_example_names_the_calibrated_material_of_its_test():
    """Granite for the rock tests, the ballast stones' solid for crushing (section 4.2),
    each as calibrated to the paper's targets (the bed's at its own bond tolerance); the
    IL1 example (a network the calibration did not see) and the packing examples keep the
    paper's raw values."""
    from geodem.scene.kinds import get_kind
    raw = ("granite_ucs_il1.toml", "packing_coordination.toml", "packing_standard.toml")
    for path in sorted(EXAMPLES.glob("*.toml")):
        scene = load_scene(path)
        preset = get_kind(scene.test.kind).paper_material
        if path.name == "ballast_ucs.toml":      # the stones' solid, on its own sample
            preset = "ballast"
        if path.name.startswith("ballast_bed"):  # calibrated at bonds.tolerance = 0.15
            assert scene.bonds.tolerance == 0.15
            preset = "ballast_bed"
        if path.name not in raw:
            preset += "_calibrated"
        want = scene_from_dict({"material": {"preset": preset}}).material
        assert scene.material == want, path.name


def test_cli_lists_the_presets(capsys):
    assert main(["materials"]) == 0
    out = capsys.readouterr().out
    assert "granite:" in out and "ballast:" in out and '"700 GPa"' in out
    assert "section 4.2" in out and "geodem's own choice" in out
    assert main(["scene", "--doc"]) == 0
    doc = capsys.readouterr().out
    assert "Material presets" in doc and '"1300 MPa"' in doc
    assert "density = (required)" in doc and "uniaxial_compression" in doc


def test_the_paper_column_is_shown_for_the_papers_granite_only():
    """A ballast (or modified granite) run is never printed beside the granite's numbers."""
    from geodem.scene.kinds import get_kind
    from geodem.report.paper import format_table, is_paper_material
    from geodem.scene.schema import scene_from_dict
    assert is_paper_material(scene_from_dict({"material": {"preset": "granite"}}).material)
    for table in ({"preset": "ballast"}, {"preset": "granite", "youngs_modulus": "300 GPa"}):
        assert not is_paper_material(scene_from_dict({"material": table}).material)
    m = {"kind": "uniaxial_compression", "crack_initiation_fraction": 0.005}   # a label names it
    m.update({row.metric: 1.0 for row in get_kind("uniaxial_compression").table_rows()})
    shown = format_table(m, paper_material=True).splitlines()
    hidden = format_table(m, paper_material=False).splitlines()
    assert any(line.split()[-1] == "200" for line in shown)           # C0 of the paper
    assert all(line.split()[-1] == "-" for line in hidden[1:-1])
    assert "differs" in hidden[-1]


def test_a_calibrated_preset_records_its_study_and_warns_at_another_resolution():
    from geodem.scene.materials import resolution_warning
    cal = material_presets()["granite_calibrated"]
    assert cal.stands_for == "granite" and cal.calibration["particles"] == 1000
    assert "geodem calibrate" in cal.calibration["command"]
    assert any(v.source == "calibrated" for v in cal.values.values())
    m = scene_from_dict({"material": {"preset": "granite_calibrated"}}).material
    assert resolution_warning(m, 1000) is None and resolution_warning(m, 1150) is None
    assert "calibrated at 1000 particles" in resolution_warning(m, 4000)
    paper = scene_from_dict({"material": {"preset": "granite"}}).material
    assert resolution_warning(paper, 4000) is None
    # a run with it is read against the paper's granite values
    from geodem.report.paper import is_paper_material
    assert is_paper_material(m) and is_paper_material(paper)
    changed = scene_from_dict({"material": {"preset": "granite_calibrated",
                                            "youngs_modulus": "300 GPa"}}).material
    assert not is_paper_material(changed)
