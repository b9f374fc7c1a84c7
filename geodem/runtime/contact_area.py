"""Contact area of a stone on a platen: the convex hull of the touching particles' discs.

numpy only (part of the runtime copied into every engine's run directory):
the crushing test records the area of each platen in every history row
(the signals ``contact_area_lower_m2`` and ``contact_area_upper_m2``).

The paper (section 4.2, Fig. 8a) discretises every particle touching a
platen by points so that the particle lies inside the area, and takes the
smallest convex polygon around all of them. Here the polygon is the one
circumscribed about the convex hull of the particles' projected circles:
the hull's support distance is ``h(e) = max_i (c_i . e + r_i)``, and the
``K`` supporting lines at equally spaced normals ``e_k`` bound a polygon that
holds every disc and whose corners lie on the lines. Its area exceeds the
hull's by at most the factor ``(K / pi) tan(pi / K)`` of a single disc
(5e-5 for the default K = 256), without a hull algorithm.
"""
import numpy as np

#: Normals of the circumscribed polygon.
DIRECTIONS = 256


def disc_hull(centres, radii, directions=DIRECTIONS):
    """The polygon around the discs ``(centres (M, 2), radii (M,))``.

    Returns
    -------
    (vertices (K, 2), area [m^2])
        Counter-clockwise corners of the circumscribed polygon and its area.

    Raises
    ------
    ValueError
        Without any disc, on one radius per centre missing, a negative radius
        or fewer than 3 directions.
    """
    c = np.asarray(centres, float).reshape(-1, 2)
    r = np.asarray(radii, float).ravel()
    if len(c) == 0 or len(c) != len(r):
        raise ValueError(f"disc_hull needs one radius per centre, at least one (got "
                         f"{len(c)} centres, {len(r)} radii)")
    if (r < 0).any():
        raise ValueError("radii must not be negative")
    if directions < 3:
        raise ValueError(f"directions must be at least 3 (got {directions})")
    theta = 2.0 * np.pi * np.arange(directions) / directions
    e = np.column_stack([np.cos(theta), np.sin(theta)])
    h = (c @ e.T + r[:, None]).max(axis=0)
    # corner k: where supporting lines k and k + 1 meet
    h1, e1 = np.roll(h, -1), np.roll(e, -1, axis=0)
    det = np.sin(2.0 * np.pi / directions)
    v = np.column_stack([h * e1[:, 1] - h1 * e[:, 1], h1 * e[:, 0] - h * e1[:, 0]]) / det
    x, y = v[:, 0], v[:, 1]
    area = 0.5 * float(np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y))
    return v, area


def plane_basis(normal):
    """Two unit vectors spanning the plane of unit ``normal`` (a right-handed frame)."""
    n = np.asarray(normal, float)
    n = n / np.linalg.norm(n)
    helper = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    t1 = np.cross(n, helper)
    t1 /= np.linalg.norm(t1)
    return t1, np.cross(n, t1)


def touching(pos, radius, point, normal):
    """(N,) bool: the particles that touch (overlap) the plane ``point``, unit ``normal``."""
    gap = (np.asarray(pos, float) - np.asarray(point, float)) @ np.asarray(normal, float)
    return gap < radius


def plate_contact(pos, radius, touch, point, normal, directions=DIRECTIONS):
    """Polygon (in the plane's basis, :func:`plane_basis`) and area of the particles
    ``touch`` on the plane ``point``, ``normal``; ``(None, 0.0)`` where none touches."""
    idx = np.nonzero(touch)[0]
    if len(idx) == 0:
        return None, 0.0
    t1, t2 = plane_basis(normal)
    rel = np.asarray(pos, float)[idx] - np.asarray(point, float)
    return disc_hull(np.column_stack([rel @ t1, rel @ t2]), np.asarray(radius)[idx],
                     directions)
