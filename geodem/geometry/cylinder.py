"""Circular cylinders: a packing domain or UCS specimen, and the Brazilian disc.

Both have an axis along x, y or z. They differ in the point they are placed
by (a cylinder stands on its base, a disc is placed by its centre, as the
Brazilian test is set up about it) and in the disc's load axis, so they are
two classes.
"""
from dataclasses import dataclass

import numpy as np

from .base import (Geometry, PackingDomain, as_points, axis_index, lateral_axes, positive, set_fields, vector)


def _radial(rel, axis):
    """Distance of each relative position from the axis through the origin."""
    return np.linalg.norm(np.delete(rel, axis, axis=1), axis=1)


def _round_extent(centre, own_axis, axis, diameter, length):
    """Extent along ``axis`` of a round shape whose axial midpoint is ``centre``."""
    axis = axis_index("axis", axis)
    half = 0.5 * (length if axis == own_axis else diameter)
    return centre[axis] - half, centre[axis] + half


class _Round:
    """What a cylinder and a disc share, given ``_frame`` and ``_length``.

    ``_frame(points)`` is (distance from the axis, axial coordinate from the
    end face of lower coordinate); ``_length`` the extent along the axis.
    """

    def contains(self, points):
        rho, z = self._frame(points)
        return (rho <= 0.5 * self.diameter) & (z >= 0) & (z <= self._length)

    def volume(self):
        d = self.diameter
        return float(np.pi * 0.25 * d * d * self._length)

    def cross_section(self, axis):
        """Circle area, length and diameter; ValueError for an axis other than its own."""
        if axis_index("axis", axis) != self.axis:
            raise ValueError(f"a {self.shape} has a cross-section along its own axis "
                             f"({self.axis}) only, not {axis}")
        d = self.diameter
        return float(np.pi * 0.25 * d * d), float(self._length), float(d)

    def wall_gaps(self, points):
        """(N, 3) gaps from the mantle and the two end faces (positive inside)."""
        rho, z = self._frame(points)
        return np.stack([0.5 * self.diameter - rho, z, self._length - z], axis=1)


@dataclass(frozen=True)
class Cylinder(_Round, PackingDomain):
    """A circular cylinder standing on its base.

    Attributes
    ----------
    base_centre : (3,) tuple of float
        Centre of the base (the end face with the lower coordinate along ``axis``) [m].
    diameter, height : float
        [m]; the height is measured along ``axis``.
    axis : int
        0, 1 or 2 (x, y, z).
    """
    base_centre: tuple
    diameter: float
    height: float
    axis: int
    shape = "cylinder"

    def __post_init__(self):
        set_fields(self, base_centre=vector("base_centre", self.base_centre),
                   diameter=positive("diameter", self.diameter),
                   height=positive("height", self.height), axis=axis_index("axis", self.axis))

    @property
    def _length(self):
        return self.height

    def _frame(self, points):
        rel = as_points(points) - np.asarray(self.base_centre, float)
        return _radial(rel, self.axis), rel[:, self.axis]

    def extent(self, axis):
        if axis_index("axis", axis) == self.axis:
            lo = self.base_centre[axis]
            return lo, lo + self.height
        return _round_extent(self.base_centre, self.axis, axis, self.diameter, self.height)

    def cell_centres(self, spacing):
        """Whole cells of edge ``spacing`` inside the circle, centred on the axis and in height."""
        h, d = spacing, self.diameter
        m = int(np.floor(d / h))
        nz = int(np.floor(self.height / h))
        lateral = h * (np.arange(m) - 0.5 * (m - 1))
        axial = 0.5 * (self.height - nz * h) + h * (0.5 + np.arange(nz))
        grids = np.meshgrid(*[axial if k == self.axis else lateral for k in range(3)],
                            indexing="ij")
        pts = np.stack([g.ravel() for g in grids], -1)
        a, b = lateral_axes(self.axis)
        # the whole cell must lie inside the circle: farthest corner within radius
        corner = np.sqrt((np.abs(pts[:, a]) + 0.5 * h) ** 2 + (np.abs(pts[:, b]) + 0.5 * h) ** 2)
        pts = pts[corner <= 0.5 * d]
        return pts + np.asarray(self.base_centre, float)


@dataclass(frozen=True)
class Disc(_Round, Geometry):
    """A Brazilian disc: a short cylinder placed by its centre, loaded along a diameter.

    Attributes
    ----------
    centre : (3,) tuple of float
        Centre of the disc [m].
    diameter, thickness : float
        [m]; the thickness is measured along ``axis``.
    axis : int
        The disc's own axis, 0, 1 or 2.
    load_axis : int
        The diameter the platens load along (another axis than ``axis``).
    """
    centre: tuple
    diameter: float
    thickness: float
    axis: int
    load_axis: int
    shape = "disc"

    def __post_init__(self):
        set_fields(self, centre=vector("centre", self.centre),
                   diameter=positive("diameter", self.diameter),
                   thickness=positive("thickness", self.thickness),
                   axis=axis_index("axis", self.axis),
                   load_axis=axis_index("load_axis", self.load_axis))
        if self.load_axis == self.axis:
            raise ValueError(f"load_axis must differ from the disc's axis {self.axis}")

    @property
    def _length(self):
        return self.thickness

    def _frame(self, points):
        rel = as_points(points) - np.asarray(self.centre, float)
        return _radial(rel, self.axis), rel[:, self.axis] + 0.5 * self.thickness

    def extent(self, axis):
        return _round_extent(self.centre, self.axis, axis, self.diameter, self.thickness)
