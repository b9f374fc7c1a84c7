"""Geometry dicts of specimen files of format 1 (before the geometry classes).

Those dicts were keyed on a shape string, with an ``origin`` whose meaning
depended on the shape (box and prism: lower corner; cylinder: base centre;
disc: centre) and ``size`` = [x, y, z] or [diameter, height or thickness].
They are read here and nowhere else, so that old specimen files and
``specimen.source`` files still load.
"""
from ..errors import ParseError
from .box import Box
from .cylinder import Cylinder, Disc

# Keys each old shape had. ``axis`` and ``load_axis`` were read with these
# defaults by the old readers, so a file without them meant these values.
_KEYS = {
    "box": ({"origin", "size"}, {}),
    "prism": ({"origin", "size"}, {}),
    "cylinder": ({"origin", "size"}, {"axis": 2}),
    "disc": ({"origin", "size"}, {"axis": 0, "load_axis": 2}),
}


def from_legacy_dict(d):
    """The geometry object of an old geometry dict.

    Raises
    ------
    ParseError
        The dict misses a key, has an unknown one or an unknown shape (named).
    """
    if not isinstance(d, dict):
        raise ParseError(f"geometry: expected a dict, got {type(d).__name__}")
    if "shape" not in d:
        raise ParseError("geometry: missing key 'shape'")
    shape = d["shape"]
    if shape not in _KEYS:
        raise ParseError(f"geometry: unknown shape {shape!r} (known in format 1: "
                         f"{', '.join(_KEYS)})")
    required, optional = _KEYS[shape]
    where = f"geometry ({shape}, format 1)"
    missing = sorted(required - set(d))
    if missing:
        raise ParseError(f"{where}: missing key {missing[0]!r}")
    for key in d:
        if key != "shape" and key not in required and key not in optional:
            raise ParseError(f"{where}: unknown key {key!r}")
    v = {**optional, **{k: d[k] for k in d if k != "shape"}}
    try:
        return _convert(shape, v)
    except (TypeError, ValueError) as exc:
        raise ParseError(f"{where}: {exc}") from None


def _convert(shape, v):
    if shape in ("box", "prism"):
        return Box(lower_corner=v["origin"], size=v["size"])
    if len(v["size"]) != 2:
        raise ValueError(f"size must be [diameter, length], got {v['size']!r}")
    d, h = v["size"]
    if shape == "cylinder":
        return Cylinder(base_centre=v["origin"], diameter=d, height=h, axis=v["axis"])
    return Disc(centre=v["origin"], diameter=d, thickness=h, axis=v["axis"],
                load_axis=v["load_axis"])
