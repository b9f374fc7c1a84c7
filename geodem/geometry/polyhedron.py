"""A convex polyhedron as the intersection of half-spaces ``n_k . x <= d_k``.

The shape of a ballast stone (SPEC section 8: the volume inside tangent
planes of an ellipsoid). Its vertices are found by intersecting every three
planes and keeping the intersections that satisfy all planes; a stone has a
dozen planes, so the few hundred triples cost nothing.
"""
from dataclasses import dataclass
from itertools import combinations

import numpy as np

from .base import Geometry, as_points, axis_index, lateral_axes, set_fields, vector

# Relative tolerance (of the polyhedron's coordinate scale) within which a
# plane intersection counts as satisfying a plane, and two vertices as one.
_TOLERANCE = 1e-9


@dataclass(frozen=True)
class ConvexPolyhedron(Geometry):
    """The bounded intersection of the half-spaces ``normals[k] . x <= offsets[k]``.

    Attributes
    ----------
    normals : tuple of (3,) tuples of float
        Outward normals of the planes (any length, not zero).
    offsets : tuple of float
        ``d_k`` [m times the normal's length]: the plane k is ``n_k . x = d_k``.
    """
    normals: tuple
    offsets: tuple
    shape = "convex_polyhedron"

    def __post_init__(self):
        try:
            k = len(self.normals)
        except TypeError:
            raise ValueError(f"normals must be a list of 3-vectors, got {self.normals!r}") \
                from None
        normals = tuple(vector(f"normals[{i}]", n) for i, n in enumerate(self.normals))
        try:
            offsets = vector("offsets", self.offsets, k)
        except ValueError:
            raise ValueError(f"offsets must be {k} finite numbers (one per normal), got "
                             f"{self.offsets!r}") from None
        if k < 4:
            raise ValueError(f"a polyhedron needs at least 4 planes, got {k}")
        n = np.array(normals, float)
        length = np.linalg.norm(n, axis=1)
        if (length == 0).any():
            raise ValueError(f"normals[{int(np.argmin(length))}] is zero")
        set_fields(self, normals=normals, offsets=offsets)
        unit, dist = n / length[:, None], np.array(offsets) / length
        _check_bounded(unit)
        vertices = _vertices(unit, dist)
        if len(vertices) < 4 or np.linalg.matrix_rank(vertices[1:] - vertices[0],
                                                     tol=_TOLERANCE * _scale(dist)) < 3:
            raise ValueError("the planes enclose no volume")
        for name, value in (("_unit", unit), ("_dist", dist), ("_vertices", vertices)):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def vertices(self):
        """(V, 3) corners of the polyhedron."""
        return self._vertices.copy()

    def contains(self, points):
        p = as_points(points)
        return np.all(p @ np.array(self.normals).T <= np.array(self.offsets), axis=1)

    def wall_gaps(self, points):
        """(N, K) signed distances from each plane (positive inside)."""
        return self._dist - as_points(points) @ self._unit.T

    def volume(self):
        from scipy.spatial import ConvexHull
        return float(ConvexHull(self._vertices).volume)

    def extent(self, axis):
        c = self._vertices[:, axis_index("axis", axis)]
        return float(c.min()), float(c.max())

    def cross_section(self, axis):
        """Section through the middle of the extent along ``axis``.

        Returns the section's area, the extent along ``axis`` and the
        smaller of the section's extents along the two other axes.
        """
        axis = axis_index("axis", axis)
        lo, hi = self.extent(axis)
        corners = self.section(axis, 0.5 * (lo + hi))
        width = min(np.ptp(corners[:, 0]), np.ptp(corners[:, 1]))
        return _polygon_area(corners), float(hi - lo), float(width)

    def section(self, axis, level):
        """(M, 2) corners of the section at ``x[axis] = level``, in the two other axes' order.

        Raises ValueError if the plane misses the polyhedron.
        """
        axis = axis_index("axis", axis)
        lat = self._unit[:, lateral_axes(axis)]
        rhs = self._dist - self._unit[:, axis] * level
        # planes normal to the axis do not bound the section; they only say
        # whether the level lies within the polyhedron
        cut = np.linalg.norm(lat, axis=1) > _TOLERANCE
        if (rhs[~cut] < -_TOLERANCE * _scale(self._dist)).any():
            raise ValueError(f"the plane x[{axis}] = {level} misses the polyhedron")
        corners = _vertices(lat[cut], rhs[cut], scale=_scale(self._dist))
        if len(corners) < 3:
            raise ValueError(f"the plane x[{axis}] = {level} misses the polyhedron")
        return corners


def _scale(dist):
    """The coordinate scale tolerances are relative to."""
    return max(float(np.abs(dist).max()), float(np.ptp(dist)), 1e-300)


def _check_bounded(unit):
    """ValueError unless the half-spaces bound every direction.

    They do if no direction ``u`` has ``n_k . u <= 0`` for all k, i.e. if the
    origin lies strictly inside the hull of the unit normals.
    """
    from scipy.spatial import ConvexHull, QhullError
    try:
        hull = ConvexHull(unit)
    except QhullError:
        raise ValueError("the planes do not enclose a bounded volume (their normals "
                         "do not span all directions)") from None
    if not (hull.equations[:, -1] < -_TOLERANCE).all():
        raise ValueError("the planes do not enclose a bounded volume (some direction "
                         "leaves through none of them)")


def _vertices(unit, dist, scale=None):
    """Points where ``dim`` planes meet and that satisfy every plane, without repeats.

    Works in any dimension ``dim = unit.shape[1]`` (3 for the polyhedron, 2
    for its sections).
    """
    dim = unit.shape[1]
    tol = _TOLERANCE * (scale if scale is not None else _scale(dist))
    combos = np.array(list(combinations(range(len(unit)), dim)), dtype=np.intp)
    if len(combos) == 0:
        return np.zeros((0, dim))
    a = unit[combos]
    regular = np.abs(np.linalg.det(a)) > _TOLERANCE
    pts = np.linalg.solve(a[regular], dist[combos[regular]][..., None])[..., 0]
    pts = pts[np.all(pts @ unit.T <= dist + tol, axis=1)]
    keep = []
    for p in pts:
        if all(np.abs(p - q).max() > tol for q in keep):
            keep.append(p)
    return np.array(keep).reshape(-1, dim)


def _polygon_area(corners):
    """Area of the convex polygon with these (unordered) corners."""
    rel = corners - corners.mean(axis=0)
    order = np.argsort(np.arctan2(rel[:, 1], rel[:, 0]))
    x, y = rel[order, 0], rel[order, 1]
    return float(0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
