"""Typed records that fail loudly: the machinery of the run-directory contract.

A record is a frozen dataclass whose fields are declared with :func:`_field`
(kind, documentation, choices); :meth:`Record.from_dict` raises
:class:`ParseError` naming every missing or unknown key and every value of
the wrong type. Stdlib only, copied into every run directory with the rest of
:mod:`geodem.runtime`; :mod:`geodem.runtime.contract` holds the records
themselves (and re-exports these names).
"""
import dataclasses
import math

from .fields import declare


class ParseError(ValueError):
    """A run-directory file does not follow the contract (the host maps it to its own)."""


def _field(kind, doc, choices=None):
    """A contract field (required): ``kind`` is float/int/bool/str/vec3/floats/ints, a class
    or (class,)."""
    return declare(doc, kind, choices)


def _convert(value, kind, where, choices):
    if isinstance(kind, tuple):                       # a list of nested records
        if not isinstance(value, list):
            raise ParseError(f"{where}: must be a list, got {type(value).__name__}")
        return tuple(kind[0].from_dict(v, f"{where}[{i}]") for i, v in enumerate(value))
    if isinstance(kind, type):
        return kind.from_dict(value, where)
    if kind == "bool":
        if not isinstance(value, bool):
            raise ParseError(f"{where}: must be true or false, got {value!r}")
        return value
    if kind == "str":
        if not isinstance(value, str):
            raise ParseError(f"{where}: must be a string, got {value!r}")
        if choices is not None and value not in choices:
            raise ParseError(f"{where}: must be one of {', '.join(choices)}; got {value!r}")
        return value
    if kind == "int":
        if isinstance(value, bool) or not isinstance(value, int):
            raise ParseError(f"{where}: must be an integer, got {value!r}")
        return value
    if kind == "float":
        if isinstance(value, bool) or not isinstance(value, (int, float)) or value is None:
            raise ParseError(f"{where}: must be a number, got {value!r}")
        x = float(value)
        if math.isnan(x):
            raise ParseError(f"{where}: must be a number, got NaN")
        return x
    item = {"vec3": "float", "floats": "float", "ints": "int", "strs": "str"}[kind]
    if not isinstance(value, list):
        raise ParseError(f"{where}: must be a list, got {value!r}")
    if kind == "vec3" and len(value) != 3:
        raise ParseError(f"{where}: must have 3 components, got {len(value)}")
    return tuple(_convert(v, item, f"{where}[{i}]", None) for i, v in enumerate(value))


class Record:
    """Base of the contract's records: strict ``from_dict`` and a plain ``to_dict``."""

    @classmethod
    def from_dict(cls, data, where=None):
        """The record of ``data``; :class:`ParseError` names missing, unknown and bad keys."""
        where = where or cls.__name__
        if not isinstance(data, dict):
            raise ParseError(f"{where}: must be a table/object, got {type(data).__name__}")
        fields = {f.name: f for f in dataclasses.fields(cls)}
        missing = [k for k in fields if k not in data]
        unknown = sorted(k for k in data if k not in fields)
        if missing or unknown:
            parts = [f"missing key(s) {', '.join(missing)}"] if missing else []
            parts += [f"unknown key(s) {', '.join(unknown)}"] if unknown else []
            raise ParseError(f"{where}: " + "; ".join(parts))
        kw = {k: _convert(data[k], f.metadata["kind"], f"{where}.{k}", f.metadata["choices"])
              for k, f in fields.items()}
        obj = cls(**kw)
        obj.check(where)
        return obj

    def check(self, where):
        """Cross-field consistency (overridden where a record has some)."""

    def to_dict(self):
        """JSON-ready dict (tuples become lists when dumped)."""
        out = {}
        for f in dataclasses.fields(self):
            v = getattr(self, f.name)
            if isinstance(v, Record):
                v = v.to_dict()
            elif isinstance(v, tuple) and v and isinstance(v[0], Record):
                v = [x.to_dict() for x in v]
            elif isinstance(v, tuple):
                v = list(v)
            out[f.name] = v
        return out


def record(cls):
    """Decorator: a frozen dataclass that is a :class:`Record`."""
    return dataclasses.dataclass(frozen=True)(cls)
