"""Typed, documented parameters that reject unknown keys.

A scene section is a frozen dataclass whose fields are declared with
:func:`param`. :func:`build_section` turns a TOML table into that dataclass:
unknown keys, values of the wrong type, units of the wrong kind and values
outside their allowed range all raise :class:`~geodem.errors.SceneError`
naming the full key (``section.key``).
"""
import dataclasses
import math
import re

from ..errors import SceneError
from ..runtime.fields import declare
from .units import parse_quantity


#: A name that becomes a folder or file name (``run.name``, a batch job): a safe
#: alphabet, so that it can be neither a path (no separator, no ``..``) nor code.
SAFE_NAME = re.compile(r"^[A-Za-z0-9_.-]{1,100}$")


def safe_name(name):
    """Whether ``name`` may become a folder name (:data:`SAFE_NAME`, not ``.`` or ``..``)."""
    return bool(SAFE_NAME.match(name)) and name not in (".", "..")


def param(default, doc, kind=None, choices=None, low=None, high=None,
          low_open=False, high_open=False, type=None):
    """Declare a scene field.

    Parameters
    ----------
    default
        Default value (SI for quantities); ``dataclasses.MISSING`` if required.
    doc : str
        One line of documentation, shown by ``geodem scene --doc``.
    kind : str, optional
        Quantity kind for unit conversion ("length", "pressure", ...).
    choices : tuple of str, optional
        Allowed string values.
    low, high : float, optional
        Bounds of a numeric value (closed unless ``low_open``/``high_open``).
    type : type, optional
        Python type for non-quantity values (int, bool, str, list).
    """
    return declare(doc, kind, choices, default, low=low, high=high, low_open=low_open,
                   high_open=high_open, type=type)


def _check_bounds(full, x, m):
    if isinstance(x, float) and not math.isfinite(x):
        raise SceneError(full, f"must be finite, got {x}")
    lo, hi = m["low"], m["high"]
    if lo is not None and (x < lo or (m["low_open"] and x == lo)):
        op = ">" if m["low_open"] else ">="
        raise SceneError(full, f"must be {op} {lo}, got {x}")
    if hi is not None and (x > hi or (m["high_open"] and x == hi)):
        op = "<" if m["high_open"] else "<="
        raise SceneError(full, f"must be {op} {hi}, got {x}")


def convert_value(full, value, m):
    """Convert one raw TOML value following the field metadata ``m``."""
    kind, typ = m["kind"], m["type"]
    if kind is None and typ is None and m["choices"] is None:
        kind = "dimensionless"
    if m["choices"] is not None:
        if not isinstance(value, str) or value not in m["choices"]:
            raise SceneError(full, "must be one of " + ", ".join(repr(c) if c == "" else c
                                                                 for c in m["choices"])
                             + f"; got {value!r}")
        return value
    if kind is not None:
        if isinstance(value, (list, tuple)):
            out = tuple(parse_quantity(v, kind, f"{full}[{i}]") for i, v in enumerate(value))
            for i, x in enumerate(out):
                _check_bounds(f"{full}[{i}]", x, m)
            return out
        x = parse_quantity(value, kind, full)
        _check_bounds(full, x, m)
        return x
    if typ is bool:
        if not isinstance(value, bool):
            raise SceneError(full, f"must be true or false, got {value!r}")
        return value
    if typ is int:
        if isinstance(value, bool) or not isinstance(value, int):
            if isinstance(value, float) and value.is_integer():
                value = int(value)
            else:
                raise SceneError(full, f"must be an integer, got {value!r}")
        _check_bounds(full, value, m)
        return value
    if typ is str:
        if not isinstance(value, str):
            raise SceneError(full, f"must be a string, got {value!r}")
        return value
    if typ is list:
        if not isinstance(value, (list, tuple)):
            raise SceneError(full, f"must be a list, got {value!r}")
        return tuple(tuple(v) if isinstance(v, list) else v for v in value)
    return value


def _check_shape(full, value, f):
    """A list where the key holds a list (its default is one), one value where it holds one:
    ``packing.size = "10 mm"`` or ``triaxial.confinement = [1, 2]`` failed deep in a run."""
    if f.default is not dataclasses.MISSING:
        default = f.default
    elif f.default_factory is not dataclasses.MISSING:
        default = f.default_factory()
    else:
        default = 0.0          # the required keys (the material's) are single values
    if default is None:
        return
    listed = isinstance(value, (list, tuple))
    if isinstance(default, tuple) and not listed:
        example = list(default) if default else "[...]"
        raise SceneError(full, f"must be a list (like {example}), got {value!r}")
    if not isinstance(default, tuple) and listed:
        raise SceneError(full, f"must be a single value, got a list {list(value)!r}")


def build_section(cls, name, table):
    """Build the dataclass ``cls`` of section ``name`` from a TOML table.

    Optional hooks of ``cls``: ``prepare(name, table)`` returns the table to
    read (filled in from elsewhere, e.g. a material preset) before any check;
    ``explain_required(name)`` adds to the error of a missing required key;
    ``check(name)`` on the built section checks values against each other.
    """
    if table is None:
        table = {}
    if not isinstance(table, dict):
        raise SceneError(name, f"must be a table, got {type(table).__name__}")
    # A section may fill in values from elsewhere before they are checked
    # (the material presets: geodem.scene.schema.MaterialSection.prepare).
    prepare = getattr(cls, "prepare", None)
    if prepare is not None:
        table = prepare(name, table)
    fields = {f.name: f for f in dataclasses.fields(cls)}
    kwargs = {}
    for key, value in table.items():
        full = f"{name}.{key}"
        if key not in fields:
            known = ", ".join(sorted(fields))
            raise SceneError(full, f"unknown key (known keys of [{name}]: {known})")
        _check_shape(full, value, fields[key])
        kwargs[key] = convert_value(full, value, fields[key].metadata)
    missing = [f.name for f in fields.values() if f.name not in kwargs
               and f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING]
    if missing:
        # A section may say where a required value can come from.
        explain = getattr(cls, "explain_required", None)
        others = (f" (and {', '.join(f'{name}.{k}' for k in missing[1:])})"
                  if len(missing) > 1 else "")
        raise SceneError(f"{name}.{missing[0]}", f"is required{others}"
                         + (f": {explain(name)}" if explain is not None else ""))
    obj = cls(**kwargs)
    check = getattr(obj, "check", None)
    if check is not None:
        check(name)
    return obj


def section_to_dict(obj):
    """Plain TOML-ready dict of a section (SI numbers, tuples as lists)."""
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        if v is None:
            continue
        if isinstance(v, tuple):
            v = [list(x) if isinstance(x, tuple) else x for x in v]
        out[f.name] = v
    return out


def section_doc(cls, name):
    """Lines documenting every key of a section."""
    lines = [f"[{name}]"]
    for f in dataclasses.fields(cls):
        m = f.metadata
        extra = []
        if m.get("kind"):
            extra.append(f"unit: {m['kind']}")
        if m.get("choices"):
            extra.append("one of " + "/".join(repr(c) if c == "" else c for c in m["choices"]))
        if f.default is not dataclasses.MISSING:
            default = repr(f.default)
        elif f.default_factory is not dataclasses.MISSING:
            default = repr(f.default_factory())
        else:
            default = "(required)"
        lines.append(f"  {f.name} = {default}   # {m.get('doc', '')}"
                     + (f" ({'; '.join(extra)})" if extra else ""))
    return lines
