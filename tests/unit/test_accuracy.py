"""The accuracy presets of the scene (geodem/scene/accuracy.py, geodem/data/accuracy.toml)."""
import pytest

from geodem.scene.accuracy import accuracy_presets
from geodem.errors import SceneError
from geodem.scene.fields import section_to_dict
from geodem.scene.schema import SECTIONS, scene_doc
from geodem.scene.schema import scene_from_dict as _scene_from_dict


def scene_from_dict(data, overrides=None):
    """A scene of ``data`` on the granite preset (a scene must name its material)."""
    return _scene_from_dict({"material": {"preset": "granite"}, **data}, overrides)


def test_the_three_presets_exist_and_name_only_real_keys():
    presets = accuracy_presets()
    assert set(presets) == {"fast", "balanced", "accurate"}
    for p in presets.values():
        assert p.values and p.measured.strip() and p.description.strip()
        for section, key in p.values:
            assert section in SECTIONS, (p.name, section)
            assert key in section_to_dict(scene_from_dict({}).__getattr__(section)), (p.name, key)


@pytest.mark.parametrize("name", ["fast", "balanced", "accurate"])
def test_a_preset_fills_the_keys_the_scene_does_not_give(name):
    preset = accuracy_presets()[name]
    plain = scene_from_dict({})
    with_preset = scene_from_dict({"solver": {"accuracy": name}})
    # each value as the scene would read it given directly
    given = {}
    for (section, key), value in preset.values.items():
        given.setdefault(section, {})[key] = value
    direct = scene_from_dict(given)
    for section, key in preset.values:
        assert getattr(getattr(with_preset, section), key) == \
            getattr(getattr(direct, section), key)
    assert with_preset.solver.accuracy == name
    # a key the file gives another value is refused, naming it; a --set
    # override wins, and the scene then names no preset
    (section, key), value = next(iter(preset.values.items()))
    mine = 1.5 * getattr(getattr(direct, section), key)
    with pytest.raises(SceneError, match=f"{section}.{key}.*solver.accuracy"):
        scene_from_dict({"solver": {"accuracy": name}, section: {key: mine}})
    own = scene_from_dict({"solver": {"accuracy": name}}, {section: {key: mine}})
    assert getattr(getattr(own, section), key) == mine
    assert own.solver.accuracy == ""
    # ... also when the preset itself comes from --set, over a file's key
    with pytest.raises(SceneError, match=f"{section}.{key}"):
        scene_from_dict({section: {key: mine}}, {"solver": {"accuracy": name}})
    # the preset's own value, in SI or with its unit, is no conflict
    same = getattr(getattr(direct, section), key)
    for v in (same, value):
        again = scene_from_dict({"solver": {"accuracy": name}, section: {key: v}})
        assert getattr(getattr(again, section), key) == same and again.solver.accuracy == name
    assert scene_from_dict({"solver": {"accuracy": name}},
                           {section: {key: same}}).solver.accuracy == name


def test_the_presets_order_cost_and_accuracy_the_same_way():
    """fast takes the largest steps through the test, accurate the smallest."""
    scenes = {n: scene_from_dict({"solver": {"accuracy": n}}) for n in accuracy_presets()}
    # physical time per step x rate: the strain one step loads
    load = {n: s.test.strain_rate * s.solver.timestep_safety for n, s in scenes.items()}
    assert load["fast"] > load["balanced"] > load["accurate"]


def test_an_unknown_preset_is_refused_naming_the_key():
    with pytest.raises(SceneError, match="solver.accuracy") as err:
        scene_from_dict({"solver": {"accuracy": "ludicrous"}})
    assert "fast" in str(err.value)
    with pytest.raises(SceneError, match="solver.accuracy.*in quotes"):
        scene_from_dict({"solver": {"accuracy": 1}})


@pytest.mark.parametrize("example", ["granite_ucs.toml", "granite_brazilian.toml"])
@pytest.mark.parametrize("overrides", [[], ["solver.accuracy=fast"], ["test.strain_rate=7"]])
def test_a_resolved_scene_loads_again_as_the_same_scene(tmp_path, example, overrides):
    """What `geodem scene` prints and a run writes (scene.toml) is a scene file."""
    from pathlib import Path

    from geodem.scene.schema import dump_scene, load_scene, parse_set
    src = Path(__file__).resolve().parents[2] / "examples" / example
    first = load_scene(src, parse_set(overrides))
    path = tmp_path / "scene.toml"
    path.write_text(dump_scene(first))
    again = load_scene(path)
    assert dump_scene(again) == dump_scene(first)


def test_the_scene_doc_lists_the_presets_with_what_they_measured():
    doc = scene_doc()
    for p in accuracy_presets().values():
        assert f"  {p.name}: " in doc and p.measured in doc


def test_a_preset_changes_the_specimen_key_only_through_its_values():
    """The preset's name shapes no specimen; its solver values may (the packing's step)."""
    from geodem.workflows.run import build_key
    for name, p in accuracy_presets().items():
        given = {}
        for (section, key), value in p.values.items():
            given.setdefault(section, {})[key] = value
        named = scene_from_dict({"solver": {"accuracy": name}})
        assert build_key(named, ".") == build_key(scene_from_dict(given), ".")
