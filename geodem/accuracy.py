"""Accuracy presets (``geodem/data/accuracy.toml``): speed against accuracy, measured and named.

``[solver] accuracy = "fast" | "balanced" | "accurate"`` gives the keys of
its preset (e.g. ``test.strain_rate``, ``solver.timestep_safety``) to every
section that does not give them itself: a key the scene sets wins. The
presets' values and their measured error and cost come from
``benchmarks/tradeoff.py`` (``benchmarks/results/tradeoff.json``); each
preset says what it was measured on. ``""`` (the default) applies none.
Stdlib only.
"""
import functools
from dataclasses import dataclass

from .data import DATA_DIR, read_toml
from .errors import GeodemError, SceneError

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


def apply_accuracy(data):
    """The raw scene ``data`` (section -> table) with its accuracy preset's values filled in.

    A key the scene gives stays; a preset key of a section the scene leaves
    out creates that section's table. Raises :class:`SceneError` naming
    ``solver.accuracy`` for an unknown preset (listing the known ones).
    """
    solver = data.get("solver")
    name = solver.get("accuracy", "") if isinstance(solver, dict) else ""
    if name == "":
        return data
    presets = accuracy_presets()
    if name not in presets:
        raise SceneError("solver.accuracy", f"unknown preset {name!r} (known: "
                                            f"{', '.join(presets)}, or '' for none)")
    out = {k: dict(v) if isinstance(v, dict) else v for k, v in data.items()}
    for (section, key), value in presets[name].values.items():
        table = out.setdefault(section, {})
        if isinstance(table, dict):   # a non-table section is the section check's error
            table.setdefault(key, value)
    return out


def accuracy_doc():
    """Lines for ``geodem scene --doc``: each preset, its values and what it measured."""
    lines = ["accuracy presets ([solver] accuracy = NAME; a key the scene gives wins):"]
    for p in accuracy_presets().values():
        vals = ", ".join(f"{s}.{k} = {v}" for (s, k), v in p.values.items())
        lines += [f"  {p.name}: {p.description}", f"      {vals}", f"      measured: {p.measured}"]
    return lines
