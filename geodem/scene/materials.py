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


#: Where a preset value comes from: the paper (``cite``), geodem's pick where the paper
#: gives none (``own_choice``), or a ``geodem calibrate`` study (``calibrated``).
SOURCES = ("cite", "own_choice", "calibrated")
#: What a calibrated preset's ``[NAME.calibration]`` table records (its provenance).
CALIBRATION_KEYS = ("targets", "scene", "particles", "seeds", "result", "command", "date")


@dataclass(frozen=True)
class PresetValue:
    """A preset's raw value (SI number or quantity string) and where it comes from."""
    value: object
    cite: str          # "section 3.1: ...", "geodem's own choice: ..." or the study's target
    own_choice: bool   # True where the paper gives no value
    source: str = "cite"


@dataclass(frozen=True)
class Material:
    """A named preset: ``values`` maps each [material] key to a PresetValue.

    A calibrated preset also names the preset whose paper values it is calibrated to meet
    (``stands_for``: a run with it is read against the paper's numbers) and its
    ``calibration`` record (:data:`CALIBRATION_KEYS`)."""
    name: str
    description: str
    values: dict
    stands_for: str = ""
    calibration: dict = None


def _value(where, d):
    if not isinstance(d, dict) or "value" not in d or len(set(d) & set(SOURCES)) != 1 \
            or set(d) - {"value", *SOURCES}:
        raise GeodemError(f"{where}: a preset value is a table with 'value' and one of "
                          "'cite' (the paper), 'own_choice' (why geodem picked it) or "
                          "'calibrated' (what a geodem calibrate study fitted it to)")
    source = next(k for k in SOURCES if k in d)
    text = d[source]
    if not isinstance(text, str) or not text.strip():
        raise GeodemError(f"{where}: empty citation")
    return PresetValue(d["value"], text, source == "own_choice", source)


def _calibration(where, table, values):
    """The checked calibration record of a preset (None for a preset of the paper's)."""
    cal = table.get("calibration")
    calibrated = any(v.source == "calibrated" for v in values.values())
    if cal is None:
        if calibrated:
            raise GeodemError(f"{where}: calibrated values need a [calibration] table")
        return None
    if not isinstance(cal, dict) or sorted(cal) != sorted(CALIBRATION_KEYS):
        raise GeodemError(f"{where}.calibration: needs exactly {', '.join(CALIBRATION_KEYS)}")
    if not isinstance(cal["particles"], int) or cal["particles"] < 1:
        raise GeodemError(f"{where}.calibration.particles: a particle count")
    return dict(cal)


@functools.lru_cache(maxsize=None)
def material_presets():
    """{name: Material} of materials.toml, in file order."""
    data = read_toml(MATERIALS_FILE)
    out = {}
    meta = ("description", "stands_for", "calibration")
    for name, table in data.items():
        where = f"{MATERIALS_FILE.name}: [{name}]"
        if not isinstance(table, dict) or not isinstance(table.get("description"), str):
            raise GeodemError(f"{where}: a preset needs a description")
        values = {k: _value(f"{where} {k}", v) for k, v in table.items() if k not in meta}
        stands = table.get("stands_for", "")
        if stands and stands not in data:
            raise GeodemError(f"{where}.stands_for: no preset {stands!r}")
        out[name] = Material(name, table["description"], values, stands,
                             _calibration(where, table, values))
    return out


#: A calibrated preset used at a particle count further than this fraction from the
#: one it was calibrated at is warned about: E and C0 move with the resolution.
RESOLUTION_SLACK = 0.2


def resolution_warning(material, n_particles):
    """A warning where ``material`` (a built section) names a calibrated preset and the
    scene packs ``n_particles`` far from the count it was calibrated at; else None."""
    preset = material_presets().get(material.preset)
    if preset is None or preset.calibration is None or n_particles is None:
        return None
    from .units import parse_quantity
    kinds = {"youngs_modulus": "pressure", "tensile_strength": "pressure",
             "compressive_strength": "pressure"}
    if any(getattr(material, k) != parse_quantity(preset.values[k].value, kind, k)
           for k, kind in kinds.items()):
        return None     # the preset's values overridden (a calibrated.toml): another material
    n0 = preset.calibration["particles"]
    if abs(n_particles - n0) <= RESOLUTION_SLACK * n0:
        return None
    return (f"material.preset = {preset.name!r} was calibrated at {n0} particles "
            f"({preset.calibration['scene']}); at {n_particles} the specimen's E and C0 differ "
            "(they grow with the particle count at a fixed size: docs/calibration.md): "
            "calibrate again at this resolution (geodem calibrate)")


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
    if not isinstance(name, str):
        raise SceneError(f"{section}.preset", f"must be a preset's name (one of "
                         f"{', '.join(presets)}), got {name!r}")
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
        if m.calibration:
            c = m.calibration
            lines.append(f"  calibrated to {c['targets']} on {c['scene']} at {c['particles']} "
                         f"particles, seeds {c['seeds']}, {c['date']}: {c['result']}")
        for key, pv in m.values.items():
            src = {"own_choice": f"geodem's own choice: {pv.cite}",
                   "calibrated": f"calibrated: {pv.cite}"}.get(pv.source, f"paper, {pv.cite}")
            lines.append(f"  {key:<{width}} = {json.dumps(pv.value):<16}  # {src}")
    return lines
