import pytest

from geodem.errors import SceneError
from geodem.scene.schema import dump_scene, load_scene, parse_set, scene_from_dict
from geodem.scene.units import parse_quantity

#: The [material] every scene needs (no material value has a default).
GRANITE = {"material": {"preset": "granite"}}


@pytest.mark.parametrize("section,key,value,fragment", [
    ("packing", "half_width", 0.5, "< 0.5"),
    ("packing", "half_width", -0.1, ">= 0.0"),
    ("packing", "c_hat", 0, "> 0"),
    ("packing", "c_hat", -3, "> 0"),
    ("packing", "n_particles", 1, ">= 2"),
    ("packing", "n_particles", 10.5, "integer"),
    ("packing", "size", ["-1 mm", "1 mm", "1 mm"], "size[0]"),
    ("packing", "size", ["1 mm", "1 mm"], "needs [x, y, z]"),
    ("packing", "growth", "fast", "must be one of"),
    ("packing", "growth_rate", 0, "> 0"),
    ("packing", "wall_stiffness", -1, "> 0"),
    ("packing", "target_overlap", 0.5, "<= 0.2"),
    ("packing", "count_wall_contacts", "yes", "true or false"),
    ("material", "youngs_modulus", "3 mm", "not a pressure unit"),
    ("material", "youngs_modulus", "lots GPa", "cannot read"),
    ("material", "density", 0, "> 0"),
    ("material", "friction", -0.1, ">= 0.0"),
    ("solver", "timestep_safety", 0, "> 0"),
    ("solver", "damping", "heavy", "must be one of"),
    ("solver", "local_damping", 1.0, "< 1.0"),
    ("packing", "nonsense", 1, "unknown key"),
])
def test_invalid_field_names_key_and_reason(section, key, value, fragment):
    with pytest.raises(SceneError) as err:
        scene_from_dict({section: {key: value}})
    assert f"{section}.{key}" in str(err.value)
    assert fragment in str(err.value)


def test_unreachable_porosity_target():
    with pytest.raises(SceneError, match="packing.target_porosity: cannot be met"):
        scene_from_dict({"packing": {"stop": "porosity", "target_porosity": 0.1}})
    with pytest.raises(SceneError, match="cannot be met"):
        scene_from_dict({"packing": {"stop": "porosity", "target_porosity": 0.8,
                                     "start_fraction": 0.3}})
    scene_from_dict({**GRANITE, "packing": {"stop": "porosity", "target_porosity": 0.38}})


def test_table_distribution_needs_a_valid_table():
    with pytest.raises(SceneError, match="packing.radius_table"):
        scene_from_dict({"packing": {"distribution": "table"}})
    with pytest.raises(SceneError, match=r"packing.radius_table\[1\]"):
        scene_from_dict({"packing": {"distribution": "table",
                                     "radius_table": [[1.0, 0.5], [-1.0, 0.5]]}})


def test_unknown_section():
    with pytest.raises(SceneError, match="unknown section"):
        scene_from_dict({"pakcing": {}})


def test_units_convert_once_to_si():
    s = scene_from_dict({"material": {"preset": "ballast", "youngs_modulus": "350 GPa",
                                      "density": "2.65 g/cm^3"},
                         "packing": {"size": ["20 mm", "2 cm", 0.04],
                                     "target_pressure": "10 MPa"}})
    assert s.material.youngs_modulus == pytest.approx(350e9)
    assert s.material.density == pytest.approx(2650)
    assert s.packing.size == pytest.approx((0.02, 0.02, 0.04))
    assert s.packing.target_pressure == pytest.approx(1e7)
    assert parse_quantity("2.5 mm", "length") == pytest.approx(2.5e-3)
    assert parse_quantity("1e-3", "dimensionless") == 1e-3


def test_set_overrides_any_value():
    o = parse_set(["packing.c_hat=6", "packing.growth=standard", "material.youngs_modulus=10 GPa",
                   'packing.size=["1 cm", "1 cm", "2 cm"]'])
    s = scene_from_dict({**GRANITE, "packing": {"c_hat": 8}}, o)
    assert s.packing.c_hat == 6
    assert s.packing.growth == "standard"
    assert s.material.youngs_modulus == 10e9
    assert s.packing.size == pytest.approx((0.01, 0.01, 0.02))
    with pytest.raises(SceneError, match="section.key=value"):
        parse_set(["packing.c_hat"])
    with pytest.raises(SceneError, match="packing.bogus"):
        scene_from_dict(GRANITE, parse_set(["packing.bogus=1"]))


def test_dump_and_load_round_trip(tmp_path):
    s = scene_from_dict({**GRANITE,
                         "packing": {"c_hat": 7.5, "growth": "standard",
                                     "size": ["10 mm", "10 mm", "20 mm"]},
                         "specimen": {"source": 'quote " and \\ backslash.npz'}})
    p = tmp_path / "s.toml"
    p.write_text(dump_scene(s))
    assert load_scene(p) == s


def test_missing_file_and_bad_toml(tmp_path):
    with pytest.raises(SceneError, match="not found"):
        load_scene(tmp_path / "none.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[packing\n")
    with pytest.raises(SceneError, match="not valid TOML"):
        load_scene(bad)
