"""Every shape by its ``shape`` tag, and reading one back from ``to_dict``."""
from ..errors import ParseError
from .box import Box
from .cylinder import Cylinder, Disc
from .polyhedron import ConvexPolyhedron

#: ``shape`` tag of a geometry dict -> its class.
SHAPES = {cls.shape: cls for cls in (Box, Cylinder, Disc, ConvexPolyhedron)}


def geometry_from_dict(d):
    """The shape of a dict written by ``to_dict``.

    Raises
    ------
    ParseError
        ``d`` misses ``shape`` or names an unknown one, or the shape's own
        reading fails (a missing or unknown key, named).
    """
    if not isinstance(d, dict):
        raise ParseError(f"geometry: expected a dict, got {type(d).__name__}")
    if "shape" not in d:
        raise ParseError("geometry: missing key 'shape'")
    if not isinstance(d["shape"], str) or d["shape"] not in SHAPES:
        raise ParseError(f"geometry: unknown shape {d['shape']!r} (known: "
                         f"{', '.join(SHAPES)})")
    return SHAPES[d["shape"]].from_dict(d)
