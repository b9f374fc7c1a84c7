"""Accuracy presets (``geodem/data/accuracy.toml``): speed against accuracy, measured and named.

``[solver] accuracy = "fast" | "balanced" | "accurate"`` gives the keys of
its preset (e.g. ``test.strain_rate``, ``solver.timestep_safety``) to their
sections; the scene file may not give them other values (an error: one
would be ignored), a ``--set`` override of one wins. The
presets' values and their measured error and cost come from
``benchmarks/tradeoff.py`` (``benchmarks/results/tradeoff.json``); each
preset says what it was measured on. ``""`` (the default) applies none.
Stdlib only.
"""
import functools
from dataclasses import dataclass

from ..data import DATA_DIR, read_toml
from ..errors import GeodemError, SceneError

ACCURACY_FILE = DATA_DIR / "accuracy.toml"


@dataclass(frozen=True)
class AccuracyPreset:
    """A named preset: ``values`` maps ``(section, key)`` to its raw scene value."""
    name: str
    description: str
    measured: str
    values: dict


@functools.lru_cache(maxsize=None)
def accuracy_presets():
    """{name: AccuracyPreset} of accuracy.toml, in file order."""
    out = {}
    for name, table in read_toml(ACCURACY_FILE).items():
        where = f"{ACCURACY_FILE.name}: [{name}]"
        if not isinstance(table, dict) or set(table) != {"description", "measured", "values"}:
            raise GeodemError(f"{where}: a preset is a table of 'description', 'measured' "
                              "and 'values'")
        values = {}
        for full, value in table["values"].items():
            if full.count(".") != 1:
                raise GeodemError(f"{where}: a value's key looks like 'section.key', not {full!r}")
            values[tuple(full.split("."))] = value
        out[name] = AccuracyPreset(name, table["description"], table["measured"], values)
    return out


def apply_accuracy(data, overrides=None):
    """The raw scene (section -> table) with its accuracy preset's values filled in.

    ``data`` is the scene file's tables, ``overrides`` the command line's
    (``--set``), not yet merged. The preset is ``solver.accuracy`` of the
    overrides, else of the file. A key the overrides give wins over the
    preset; a key the file gives beside a preset that sets it to another
    value is an error: one of them would be silently ignored (an example's
    own strain rate under ``--set solver.accuracy=fast``). The same value
    (in SI) is no conflict, so that a resolved scene, which writes the
    preset's values out beside its name, loads again. Where an override
    changes one of the preset's values, the result names no preset
    (``accuracy = ""``): its values are all written out, and it is not that
    preset any more. Raises :class:`SceneError` naming the key, or
    ``solver.accuracy`` for an unknown preset. Returns the file's tables
    merged with the preset's values and the overrides.
    """
    overrides = overrides or {}
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in (data or {}).items()}
    name = ""
    for source in (out, overrides):
        solver = source.get("solver")
        if isinstance(solver, dict) and "accuracy" in solver:
            name = solver["accuracy"]
    if not isinstance(name, str):
        raise SceneError("solver.accuracy", f"a preset's name in quotes (known: "
                                            f"{', '.join(accuracy_presets())}, or '' for "
                                            f"none), not {name!r}")
    changed = False
    if name != "":
        presets = accuracy_presets()
        if name not in presets:
            raise SceneError("solver.accuracy", f"unknown preset {name!r} (known: "
                                                f"{', '.join(presets)}, or '' for none)")
        for (section, key), value in presets[name].values.items():
            if key in overrides.get(section, {}):
                changed |= not _same_value(overrides[section][key], value)
                continue
            table = out.setdefault(section, {})
            if not isinstance(table, dict):   # the section check's error
                continue
            if key in table and not _same_value(table[key], value):
                raise SceneError(f"{section}.{key}", f"given ({table[key]!r}) and set by "
                                 f"solver.accuracy = {name!r} ({value!r}): remove one of them "
                                 "(or give it with --set, which wins)")
            table[key] = value
    for section, values in overrides.items():
        out.setdefault(section, {}).update(values)
    if changed:
        out["solver"]["accuracy"] = ""
    return out


def _si(value):
    """A scene value in SI where it reads as a quantity of any kind; else itself."""
    from .units import UNIT_KINDS, parse_quantity
    if isinstance(value, bool) or not isinstance(value, (int, float, str)):
        return value
    for kind in UNIT_KINDS:
        try:
            return parse_quantity(value, kind)
        except SceneError:
            continue
    return value


def _same_value(a, b):
    """Whether two scene values are the same setting (``"10 1/s"`` and ``10.0`` are)."""
    return _si(a) == _si(b)


def accuracy_doc():
    """Lines for ``geodem scene --doc``: each preset, its values and what it measured."""
    lines = ["accuracy presets ([solver] accuracy = NAME; a scene file that gives one of its "
             "keys another value is refused, --set wins):"]
    for p in accuracy_presets().values():
        vals = ", ".join(f"{s}.{k} = {v}" for (s, k), v in p.values.items())
        lines += [f"  {p.name}: {p.description}", f"      {vals}", f"      measured: {p.measured}"]
    return lines
