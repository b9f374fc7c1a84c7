"""Contact area of a stone on a platen (the paper's section 4.2, Fig. 8a).

Every particle touching the platen counts with its whole projected circle
(radius ``r_i``), as the paper discretises "every particle touching the
platen" so that it lies inside the area; the contact area is that of the
smallest convex polygon around all of them. The polygon itself is
:func:`geodem.runtime.contact_area.disc_hull` (the runtime records it in every
row of a crushing test); this module checks a caller's input and names what
is wrong with it.
"""
import numpy as np

from ..runtime.contact_area import DIRECTIONS, disc_hull, plane_basis, plate_contact

__all__ = ["DIRECTIONS", "contact_polygon", "plane_basis", "platen_contact_area"]


def contact_polygon(centres, radii, directions=DIRECTIONS):
    """The convex polygon around the discs ``(centres (M, 2), radii (M,))``.

    Returns
    -------
    (vertices (K, 2), area)
        Counter-clockwise corners and area of the polygon circumscribed about
        the hull of the discs with ``directions`` edge normals: it holds every
        disc and exceeds the exact hull's area by at most the factor
        ``(K / pi) tan(pi / K)`` (5e-5 for K = 256).

    Raises
    ------
    ValueError
        Without any disc, on fewer than 3 directions.
    """
    return disc_hull(centres, radii, directions)


def platen_contact_area(pos, radius, touching, point, normal, directions=DIRECTIONS):
    """Contact polygon and area of the particles ``touching`` a platen (plane ``point``,
    ``normal``), in the platen's plane; ``(None, 0.0)`` where none touches.

    Which particles touch is the caller's (the contact list of the run).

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
    return plate_contact(pos, radius, touching, point, normal, directions)
