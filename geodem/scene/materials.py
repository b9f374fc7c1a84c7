"""Named materials (``geodem/data/materials.toml``) that a scene's ``[material]`` names.

``[material] preset = "granite"`` fills every key of the section that the
scene does not give itself; without a preset the scene must give them all
(:func:`resolve_material`). Each preset value carries its citation or says
that it is geodem's own choice. Stdlib only.
"""
import functools
import json
from dataclasses import dataclass

from ..data import DATA_DIR, read_toml
from ..errors import GeodemError, SceneError

MATERIALS_FILE = DATA_DIR / "materials.toml"


@dataclass(frozen=True)
class PresetValue:
    """A preset's raw value (SI number or quantity string) and where it comes from."""
    value: object
    cite: str          # "section 3.1: ..." or "geodem's own choice: ..."
    own_choice: bool   # True where the paper gives no value


@dataclass(frozen=True)
class Material:
    """A named preset: ``values`` maps each [material] key to a PresetValue."""
    name: str
    description: str
    values: dict


def _value(where, d):
    if not isinstance(d, dict) or "value" not in d or len(set(d) & {"cite", "own_choice"}) != 1 \
            or set(d) - {"value", "cite", "own_choice"}:
        raise GeodemError(f"{where}: a preset value is a table with 'value' and either "
                          "'cite' (the paper) or 'own_choice' (why geodem picked it)")
    own = "own_choice" in d
    text = d["own_choice"] if own else d["cite"]
    if not isinstance(text, str) or not text.strip():
        raise GeodemError(f"{where}: empty citation")
    return PresetValue(d["value"], text, own)


@functools.lru_cache(maxsize=None)
def material_presets():
    """{name: Material} of materials.toml, in file order."""
    data = read_toml(MATERIALS_FILE)
    out = {}
    for name, table in data.items():
        where = f"{MATERIALS_FILE.name}: [{name}]"
        if not isinstance(table, dict) or not isinstance(table.get("description"), str):
            raise GeodemError(f"{where}: a preset needs a description")
        values = {k: _value(f"{where} {k}", v) for k, v in table.items() if k != "description"}
        out[name] = Material(name, table["description"], values)
    return out


def resolve_material(section, table):
    """The ``[material]`` table with its preset's values for the keys it does not give.

    Parameters
    ----------
    section : str
        Section name, for error messages ("material").
    table : dict
        The scene's raw table (``preset`` optional). A key neither it nor its
        preset gives stays missing: the section's check names it, with
        :func:`required_material_hint`.

    Raises
    ------
    SceneError
        An unknown preset (the error lists the presets).
    """
    presets = material_presets()
    name = table.get("preset", "")
    if name == "":
        return dict(table)
    if name not in presets:
        raise SceneError(f"{section}.preset", f"unknown material {name!r} (presets: "
                         f"{', '.join(presets)}; geodem materials lists their values)")
    out = {key: pv.value for key, pv in presets[name].values.items()}
    out.update(table)
    return out


#: A material value further than this many decades from every preset's is likely
#: given without its unit (``tensile_strength = 845``: 845 Pa, not 845 MPa;
#: ``density = 2.65``: kg/m^3, not g/cm^3).
UNIT_SLIP_DECADES = 2.5
_UNIT_NAMES = {"pressure": {1e3: "kPa", 1e6: "MPa", 1e9: "GPa"},
               "density": {1e3: "g/cm^3"}}


def unit_warnings(material, kinds):
    """Warnings for ``material`` values (a built ``[material]`` section) orders of magnitude
    from every preset's, with the unit that brings them among the presets.

    ``kinds``: {key: quantity kind} of the section's numeric keys that have units.
    """
    import math

    from .units import parse_quantity
    out = []
    for key, kind in kinds.items():
        v = getattr(material, key)
        known = [parse_quantity(m.values[key].value, kind, key)
                 for m in material_presets().values() if key in m.values]
        known = [x for x in known if x > 0]
        if not known or not v > 0:
            continue
        decades = min(abs(math.log10(v / x)) for x in known)
        if decades <= UNIT_SLIP_DECADES:
            continue
        names = _UNIT_NAMES.get(kind, {})
        # a bare number in the unit people say (845 for 845 MPa) reads as SI
        fit = [(f, u) for f, u in names.items()
               if v < 1e4 and min(abs(math.log10(v * f / x)) for x in known) < 1.0]
        hint = f": did you mean {v:g} {fit[0][1]}?" if fit else ""
        presets = ", ".join(f"{m.name} {m.values[key].value}" for m in material_presets().values()
                            if key in m.values)
        out.append(f"material.{key} = {v:g} in SI is {decades:.0f} orders of magnitude from "
                   f"every preset's ({presets}){hint}")
    return out


def required_material_hint(section):
    """What to do about a material value that neither the scene nor a preset gives."""
    return (f"give it, or name a preset that gives every material value ({section}.preset "
            f"= one of {', '.join(material_presets())}; geodem materials lists them)")


def materials_doc():
    """Lines listing every preset with its values and their sources."""
    lines = [f"# Material presets ({MATERIALS_FILE.name}): [material] preset = \"NAME\"; "
             "keys given in the scene override the preset's"]
    for m in material_presets().values():
        lines.append(f"{m.name}: {m.description}")
        width = max(len(k) for k in m.values)
        for key, pv in m.values.items():
            src = f"geodem's own choice: {pv.cite}" if pv.own_choice else f"paper, {pv.cite}"
            lines.append(f"  {key:<{width}} = {json.dumps(pv.value):<16}  # {src}")
    return lines
