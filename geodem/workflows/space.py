"""The parameters a study varies: scene keys with bounds, turned into ``--set`` text.

A parameter is a scene key (``progressive.alpha``), one element of a list key
(``clusters.stamp_radius[1]``), or one of the :data:`SCALINGS`, which move
several keys by one factor where the physics says how a response follows them.
Bounds are read as the key's own kind (``material.youngs_modulus=100GPa:400GPa``).
"""
import dataclasses
import re
from dataclasses import dataclass

from ..errors import SceneError

#: Factors that act on keys together, and which responses they scale exactly:
#: ``material.youngs_modulus`` is E of Eq. 2 for bonds and contacts (every force at
#: a given strain is proportional to it, so the specimen's modulus is);
#: ``material.strengths`` multiplies R_mT and R_mC at their scene ratio (every
#: breaking force by the same factor: at a fixed E every stress at failure follows).
SCALINGS = {
    "material.youngs_modulus": ("stiffness", ("material.youngs_modulus",)),
    "material.strengths": ("strength", ("material.tensile_strength",
                                        "material.compressive_strength")),
}
_KEY = re.compile(r"^([a-z_]+)\.([a-z_]+)(?:\[(\d+)\])?$")


@dataclass(frozen=True)
class Parameter:
    """One varied key.

    Attributes
    ----------
    name : str
        As written: ``section.key``, ``section.key[i]`` or a :data:`SCALINGS` name.
    low, high : float or None
        Bounds in SI (None: unbounded, only for a scaling, which a physics rule moves).
    integer : bool
        The key takes integers.
    base : tuple
        The scene's values of the keys a scaling multiplies (else ``()``).
    """
    name: str
    low: float
    high: float
    integer: bool = False
    base: tuple = ()

    @property
    def scaling(self):
        """``stiffness``, ``strength`` or None."""
        return SCALINGS[self.name][0] if self.name in SCALINGS else None

    def start(self):
        """Where a search starts: a scaling at the scene's own value (factor 1, or E),
        another key at the middle of its bounds."""
        if self.scaling == "stiffness":
            return self.base[0]
        if self.scaling == "strength":
            return 1.0
        x = 0.5 * (self.low + self.high)
        return float(round(x)) if self.integer else x

    def scene_value(self, scene):
        """The scene's own value of a searched key, or its bounds' middle where the
        scene's lies outside them."""
        section, key, index = _KEY.match(self.name).groups()
        v = getattr(getattr(scene, section), key)
        v = float(v[int(index)] if index is not None else v)
        return v if self.low <= v <= self.high else self.start()

    def clip(self, x):
        """``x`` held inside the bounds (unbounded: as it is)."""
        return x if self.low is None else min(max(x, self.low), self.high)

    def overrides(self, x, scene):
        """{section.key: text} of value ``x`` (a scaling's factor, a key's value)."""
        if self.scaling == "stiffness":
            return {"material.youngs_modulus": repr(float(x))}
        if self.scaling == "strength":
            keys = SCALINGS[self.name][1]
            return {k: repr(float(x * b)) for k, b in zip(keys, self.base)}
        section, key, index = _KEY.match(self.name).groups()
        value = int(round(x)) if self.integer else float(x)
        if index is None:
            return {f"{section}.{key}": repr(value)}
        items = list(getattr(getattr(scene, section), key))
        items[int(index)] = value
        return {f"{section}.{key}": "[" + ", ".join(repr(v) for v in items) + "]"}


def _field(scene, section, key, where):
    obj = getattr(scene, section, None)
    if obj is None or not dataclasses.is_dataclass(obj):
        raise SceneError(where, f"the scene has no [{section}] section")
    fields = {f.name: f for f in dataclasses.fields(obj)}
    if key not in fields:
        raise SceneError(where, f"[{section}] has no key {key!r}")
    return fields[key], getattr(obj, key)


def parse_parameter(text, scene, need_bounds=True):
    """A :class:`Parameter` of ``KEY`` or ``KEY=LO:HI`` against the resolved ``scene``."""
    from ..scene.units import parse_quantity
    name, _, bounds = text.partition("=")
    name = name.strip()
    if name in SCALINGS:
        base = tuple(getattr(getattr(scene, k.split(".")[0]), k.split(".")[1])
                     for k in SCALINGS[name][1])
        kind = "pressure" if SCALINGS[name][0] == "stiffness" else "dimensionless"
        lo, hi = _bounds(text, bounds, kind, need=False)
        return Parameter(name, lo, hi, False, base)
    m = _KEY.match(name)
    if not m:
        raise SceneError(text, "a parameter looks like section.key, section.key[i] or one of "
                               + ", ".join(SCALINGS))
    section, key, index = m.groups()
    f, value = _field(scene, section, key, name)
    meta = f.metadata
    if meta["choices"] is not None or meta["type"] in (bool, str):
        raise SceneError(name, "is not a number: a study varies numeric keys")
    if (index is not None) != isinstance(value, tuple):
        raise SceneError(name, f"is {'a list: name one element, ' + name + '[0]' if index is None else 'not a list'}")
    if index is not None and int(index) >= len(value):
        raise SceneError(name, f"has {len(value)} elements")
    lo, hi = _bounds(text, bounds, meta["kind"] or "dimensionless", need=need_bounds)
    for x in (lo, hi):
        if x is not None:
            from ..scene.fields import _check_bounds
            _check_bounds(name, float(x), meta)
    return Parameter(name, lo, hi, meta["type"] is int)


def _bounds(text, bounds, kind, need):
    from ..scene.units import parse_quantity
    if not bounds.strip():
        if need:
            raise SceneError(text, "give its range as KEY=LO:HI")
        return None, None
    if bounds.count(":") != 1:
        raise SceneError(text, "a range looks like LO:HI")
    lo, hi = (parse_quantity(v.strip(), kind, text) for v in bounds.split(":"))
    if not lo < hi:
        raise SceneError(text, f"LO must be below HI (got {lo:g}, {hi:g})")
    return lo, hi
