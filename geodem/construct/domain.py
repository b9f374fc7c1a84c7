"""Walls that bound a packing domain during inflation."""
import numpy as np

from ..solver.walls import box_walls, cylinder_walls


def domain_walls(geometry, stiffness_scale=1.0):
    """Inward-facing walls of a box or cylinder domain geometry."""
    if geometry["shape"] == "box":
        lo = np.asarray(geometry["origin"], float)
        return box_walls(lo, lo + np.asarray(geometry["size"]), stiffness_scale)
    d, h = geometry["size"]
    return cylinder_walls(geometry["origin"], d, h, geometry.get("axis", 2), stiffness_scale)
