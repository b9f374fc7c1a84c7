"""Specimen shapes: prism, cylinder, disc, taken as the packing domain or cut out.

A shape is either the packing domain itself (the packing was grown inside
the box or cylinder, so its surface is shaped by the walls) or cut out of a
larger packing (particles whose centre lies inside are kept, so the surface
is rough, as in a sawn specimen). The shapes are :mod:`geodem.geometry`
objects; a Brazilian disc is cut or taken as a cylinder and turned into its
loading frame by :func:`to_disc`.
"""
import numpy as np

from ..errors import SceneError
from ..geometry.box import Box
from ..geometry.cylinder import Cylinder, Disc
from ..geometry.polyhedron import ConvexPolyhedron
from ..specimen import Particles, Specimen

#: ``[specimen] shape`` -> the geometry class of that specimen.
SPECIMEN_SHAPES = {"prism": Box, "cylinder": Cylinder, "disc": Disc,
                   "stone": ConvexPolyhedron}
#: The shape each is cut or taken as before turning (a disc is a turned cylinder).
_TAKEN_AS = {"prism": Box, "cylinder": Cylinder, "disc": Cylinder}
#: The packing domain each class is, in the words of ``[packing] domain``.
_DOMAIN_WORD = {Box: "box", Cylinder: "cylinder"}


def shape_word(geometry):
    """The ``[specimen] shape`` word of a specimen geometry (its tag for other shapes)."""
    for word, cls in SPECIMEN_SHAPES.items():
        if type(geometry) is cls:
            return word
    return geometry.shape


def domain_shape(domain, shape="auto"):
    """The packing domain as the specimen shape ``shape`` ("auto" or a SPECIMEN_SHAPES key).

    A disc is taken as a cylinder (turned by :func:`to_disc` afterwards).

    Raises SceneError when the domain is not of that shape.
    """
    if shape == "auto" or type(domain) is _TAKEN_AS[shape]:
        return domain
    need = _DOMAIN_WORD[_TAKEN_AS[shape]]
    raise SceneError("specimen.shape", f"a {shape} specimen needs a {need} packing "
                     "(or cut = true)")


def cut_geometry(pos, shape, size, axis=2):
    """The ``shape`` of ``size`` centred in the bounding box of the centres ``pos``.

    Parameters
    ----------
    pos : (N, 3) array
        Centres of the large packing.
    shape : {"prism", "cylinder", "disc"}
        A disc is cut as a cylinder of [diameter, thickness] and turned by
        :func:`to_disc` afterwards.
    size : sequence
        prism [x, y, z]; cylinder/disc [d, h].
    axis : int
        The cylinder's axis.

    Raises
    ------
    SceneError
        If the shape does not fit within the centres' bounding box.
    """
    pos = np.asarray(pos, float)
    lo = pos.min(axis=0)
    hi = pos.max(axis=0)
    centre = 0.5 * (lo + hi)
    extent = hi - lo
    size = [float(x) for x in size]
    if _TAKEN_AS[shape] is Box:
        need = np.asarray(size)
        g = Box(lower_corner=centre - 0.5 * need, size=size)
    else:
        d, h = size
        need = np.full(3, d)
        need[axis] = h
        base = centre.copy()
        base[axis] = centre[axis] - 0.5 * h
        g = Cylinder(base_centre=base, diameter=d, height=h, axis=axis)
    # Slack for roundoff relative to the extent: an absolute 1e-12 m let a cut
    # 10 % too large pass in a packing 1e-11 m across and refused an exact fit
    # of one 1e4 m across (its roundoff is ~1e-12 m).
    if np.any(need > extent * (1.0 + 1e-12)):
        raise SceneError("specimen.cut_size", f"the cut {size} does not fit in the packing "
                         f"(extent of its centres {extent.tolist()})")
    return g


# A proper rotation for each cylinder axis that turns it onto x and leaves a
# lateral axis on z: new[:, k] = sign[k] * rel[:, source[k]].
_TO_DISC_FRAME = {
    0: ((0, 1, 2), (1, 1, 1)),
    1: ((1, 0, 2), (1, -1, 1)),     # (x, y, z) -> (y, -x, z): about z by -90 degrees
    2: ((2, 1, 0), (1, 1, -1)),     # (x, y, z) -> (z, y, -x): about y by 90 degrees
}


def to_disc(particles, cylinder):
    """Turn a cylinder into a Brazilian disc: disc axis x, load along z.

    Returns the turned Particles (disc centre at the origin) and the Disc.
    """
    t = cylinder.height
    shift = np.zeros(3)
    shift[cylinder.axis] = 0.5 * t
    rel = particles.pos - (np.asarray(cylinder.base_centre, float) + shift)
    source, sign = _TO_DISC_FRAME[cylinder.axis]
    new = np.stack([rel[:, k] if s > 0 else -rel[:, k] for k, s in zip(source, sign)], axis=1)
    disc = Disc(centre=(0.0, 0.0, 0.0), diameter=cylinder.diameter, thickness=t, axis=0,
                load_axis=2)
    return Particles(new, particles.radius, particles.density, particles.cluster), disc
