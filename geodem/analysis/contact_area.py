"""Contact area of a stone on a platen (the paper's section 4.2, Fig. 8a).

Every particle touching the platen is projected onto the platen's plane and
discretised by points so that it lies inside the area: the corners of a
regular polygon circumscribed about its projected circle (radius ``r_i``).
The contact area is the area of the smallest convex polygon around all of
those points (their convex hull).
"""
import math

import numpy as np


def plane_basis(normal):
    """Two unit vectors spanning the plane of unit ``normal`` (a right-handed frame)."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def contact_polygon(centres, radii, corners=64):
    """Convex hull of the discs ``(centres (M, 2), radii (M,))`` discretised from outside.

    Returns
    -------
    (vertices (V, 2), area)
        The hull's vertices in counter-clockwise order and its area. A disc
        is replaced by the ``corners`` corners of the regular polygon around
        it, so the hull contains every disc and overestimates the exact area
        by at most ``1/cos(pi/corners)^2 - 1`` (0.24 % for 64).

    Raises
    ------
    ValueError
        Without any disc, or on fewer than 3 corners.
    """
    from scipy.spatial import ConvexHull
    c = np.asarray(centres, float).reshape(-1, 2)
    r = np.asarray(radii, float).ravel()
    if len(c) == 0 or len(c) != len(r):
        raise ValueError(f"contact_polygon needs one radius per centre, at least one "
                         f"(got {len(c)} centres, {len(r)} radii)")
    if corners < 3:
        raise ValueError(f"corners must be at least 3 (got {corners})")
    a = 2.0 * math.pi * np.arange(corners) / corners
    ring = np.column_stack([np.cos(a), np.sin(a)]) / math.cos(math.pi / corners)
    pts = (c[:, None, :] + r[:, None, None] * ring[None]).reshape(-1, 2)
    hull = ConvexHull(pts)
    return pts[hull.vertices], float(hull.volume)


def platen_contact_area(pos, radius, touching, point, normal, corners=64):
    """Contact polygon and area of the particles ``touching`` a platen (plane ``point``,
    ``normal``), in the platen's plane; ``(None, 0.0)`` where none touches.

    Which particles touch is the caller's (the contact list of the run);
    each counts with its whole projected circle, as the paper discretises
    "every particle touching the platen", not its overlap patch.

    Returns
    -------
    (vertices (V, 2) in the plane's basis :func:`plane_basis`, area [m^2])
    """
    pos = np.asarray(pos, float).reshape(-1, 3)
    radius = np.broadcast_to(np.asarray(radius, float), (len(pos),))
    touching = np.asarray(touching, bool)
    if touching.shape != (len(pos),):
        raise ValueError(f"touching must say for each of the {len(pos)} particles whether "
                         f"it touches (got shape {touching.shape})")
    if not (radius > 0).all():
        raise ValueError("radii must be positive")
    if not np.linalg.norm(normal) > 0:
        raise ValueError(f"the platen's normal must not be zero (got {normal!r})")
    idx = np.nonzero(touching)[0]
    if len(idx) == 0:
        return None, 0.0
    t1, t2 = plane_basis(normal)
    rel = pos[idx] - np.asarray(point, float)
    return contact_polygon(np.column_stack([rel @ t1, rel @ t2]), radius[idx], corners)
