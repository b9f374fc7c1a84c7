"""An axis-aligned box: a packing domain or a prism specimen."""
from dataclasses import dataclass

import numpy as np

from .base import (PackingDomain, as_points, axis_index, lateral_axes, positive, set_fields, vector)


@dataclass(frozen=True)
class Box(PackingDomain):
    """The box ``[lower_corner, lower_corner + size]``.

    Attributes
    ----------
    lower_corner : (3,) tuple of float
        The corner with the smallest coordinates [m].
    size : (3,) tuple of float
        Edge lengths along x, y, z [m].
    """
    lower_corner: tuple
    size: tuple
    shape = "box"

    def __post_init__(self):
        size = vector("size", self.size)
        for k, s in enumerate(size):
            positive(f"size[{k}]", s)
        set_fields(self, lower_corner=vector("lower_corner", self.lower_corner), size=size)

    @property
    def upper_corner(self):
        return tuple(float(a + s) for a, s in zip(self.lower_corner, self.size))

    def contains(self, points):
        rel = as_points(points) - np.asarray(self.lower_corner, float)
        return np.all((rel >= 0) & (rel <= np.asarray(self.size, float)), axis=1)

    def volume(self):
        return float(np.prod(self.size))

    def cross_section(self, axis):
        """Area normal to ``axis``, edge along it, and the shorter lateral edge."""
        axis = axis_index("axis", axis)
        size = np.asarray(self.size, float)
        a, b = lateral_axes(axis)
        return float(size[a] * size[b]), float(size[axis]), float(min(size[a], size[b]))

    def wall_gaps(self, points):
        """(N, 6) gaps from the faces x-, x+, y-, y+, z-, z+ (positive inside)."""
        rel = as_points(points) - np.asarray(self.lower_corner, float)
        size = np.asarray(self.size, float)
        cols = []
        for k in range(3):
            cols += [rel[:, k], size[k] - rel[:, k]]
        return np.stack(cols, axis=1)

    def extent(self, axis):
        axis = axis_index("axis", axis)
        lo = self.lower_corner[axis]
        return lo, lo + self.size[axis]

    def cell_centres(self, spacing):
        """Whole cells of edge ``spacing``, the lattice centred in the box."""
        size = np.asarray(self.size, float)
        counts = np.floor(size / spacing).astype(int)
        offset = np.asarray(self.lower_corner, float) + 0.5 * (size - counts * spacing)
        axes = [offset[k] + spacing * (0.5 + np.arange(counts[k])) for k in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
