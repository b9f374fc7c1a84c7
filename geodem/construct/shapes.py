"""Specimen shapes: prism, cylinder, disc.

A shape is either the packing domain itself (the packing was grown inside
the prism or cylinder, so its surface is shaped by the walls) or cut out of a
larger packing (particles whose centre lies inside are kept, so the surface
is rough, as in a sawn specimen).

Geometry dicts (stored in ``Specimen.geometry``):

- prism: ``{"shape": "prism", "size": [x, y, z], "origin": lower corner}``
- cylinder: ``{"shape": "cylinder", "size": [d, h], "axis": 2, "origin": base centre}``
- disc: ``{"shape": "disc", "size": [d, t], "axis": 0, "load_axis": 2,
  "origin": disc centre}`` -- a cylinder turned so that its axis is x and the
  Brazilian load acts along z.
"""
import numpy as np

from ..errors import SceneError


def domain_shape(geometry, shape="auto"):
    """Geometry of the specimen that is the packing domain itself."""
    dom = geometry["shape"]
    if shape == "auto":
        shape = "prism" if dom == "box" else "cylinder"
    if shape == "prism":
        if dom != "box":
            raise SceneError("specimen.shape", "a prism specimen needs a box packing "
                             "(or cut = true)")
        return {"shape": "prism", "size": list(geometry["size"]),
                "origin": list(geometry["origin"])}
    if dom != "cylinder":
        raise SceneError("specimen.shape", f"a {shape} specimen needs a cylinder packing "
                         "(or cut = true)")
    g = {"shape": "cylinder", "size": list(geometry["size"]), "axis": geometry.get("axis", 2),
         "origin": list(geometry["origin"])}
    return g


def inside(pos, geometry):
    """Mask of centres inside a prism or cylinder geometry (axis z for cylinders)."""
    o = np.asarray(geometry["origin"], float)
    rel = np.asarray(pos, float) - o
    if geometry["shape"] == "prism":
        size = np.asarray(geometry["size"], float)
        return np.all((rel >= 0) & (rel <= size), axis=1)
    d, h = geometry["size"]
    ax = geometry.get("axis", 2)
    rho = np.linalg.norm(np.delete(rel, ax, axis=1), axis=1)
    return (rho <= 0.5 * d) & (rel[:, ax] >= 0) & (rel[:, ax] <= h)


def cut_shape(pos, radius, shape, size, packing_geometry):
    """Mask and geometry of a shape cut out of the centre of a larger packing.

    Parameters
    ----------
    pos, radius : arrays
        The large packing.
    shape : {"prism", "cylinder", "disc"}
        A disc is cut as a cylinder of [diameter, thickness] (axis z) and
        turned by :func:`to_disc` afterwards.
    size : sequence
        prism [x, y, z]; cylinder/disc [d, h].
    packing_geometry : dict
        Geometry of the packing domain (its centre is the cut's centre).
    """
    pos = np.asarray(pos, float)
    lo = pos.min(axis=0) - 0.0
    hi = pos.max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = hi - lo
    size = [float(x) for x in size]
    if shape == "prism":
        need = np.asarray(size)
        g = {"shape": "prism", "size": size, "origin": list(centre - 0.5 * need)}
    else:
        d, h = size
        need = np.array([d, d, h])
        g = {"shape": "cylinder", "size": size, "axis": 2,
             "origin": [centre[0], centre[1], centre[2] - 0.5 * h]}
    if np.any(need > extent + 1e-12):
        raise SceneError("specimen.cut_size", f"the cut {size} does not fit in the packing "
                         f"(extent of its centres {extent.tolist()})")
    return inside(pos, g), g


def to_disc(pos, geometry):
    """Turn a cylinder (axis z) into a Brazilian disc: disc axis x, load along z.

    Returns the new positions (disc centre at the origin) and the disc geometry.
    """
    d, t = geometry["size"]
    o = np.asarray(geometry["origin"], float)
    rel = np.asarray(pos, float) - (o + np.array([0.0, 0.0, 0.5 * t]))
    # (x, y, z) -> (z, y, -x): a proper rotation about y by 90 degrees.
    new = np.stack([rel[:, 2], rel[:, 1], -rel[:, 0]], axis=1)
    g = {"shape": "disc", "size": [float(d), float(t)], "axis": 0, "load_axis": 2,
         "origin": [0.0, 0.0, 0.0]}
    return new, g


def cross_section(geometry, axis=2):
    """Area normal to ``axis`` and length along it of a prism or cylinder."""
    if geometry["shape"] == "prism":
        size = np.asarray(geometry["size"], float)
        others = [k for k in range(3) if k != axis]
        return float(size[others[0]] * size[others[1]]), float(size[axis]), \
            float(min(size[others[0]], size[others[1]]))
    d, h = geometry["size"]
    if axis != geometry.get("axis", 2):
        raise SceneError("test.axis", "a cylinder is loaded along its own axis")
    return float(np.pi * 0.25 * d * d), float(h), float(d)
