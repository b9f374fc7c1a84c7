"""What every shape answers, and the strict reading of its fields.

A shape is a frozen dataclass whose field names say what each point is
(``lower_corner``, ``base_centre``, ``centre``): no field's meaning depends on
the shape. Vectors are tuples of floats, so that shapes compare, hash and
round-trip through JSON exactly.
"""
import dataclasses
import math
import numbers
from abc import ABC, abstractmethod

import numpy as np

from ..errors import ParseError


class Geometry(ABC):
    """A closed region of space: a specimen's shape or a packing's domain.

    Subclasses are frozen dataclasses with a class attribute ``shape``, the
    tag that :meth:`to_dict` writes and :func:`geodem.geometry.geometry_from_dict`
    dispatches on.
    """
    shape = None

    @abstractmethod
    def contains(self, points):
        """(N,) bool: which of the (N, 3) ``points`` lie inside or on the boundary."""

    @abstractmethod
    def volume(self):
        """Volume [m^3]."""

    @abstractmethod
    def cross_section(self, axis):
        """(area normal to ``axis``, length along it, lateral width) [m^2, m, m]."""

    @abstractmethod
    def wall_gaps(self, points):
        """(N, W) signed distances of ``points`` from each bounding surface (positive inside)."""

    @abstractmethod
    def extent(self, axis):
        """(lowest, highest) coordinate of the shape along ``axis``."""

    def distance_to_boundary(self, points):
        """(N,) distance of each point from the nearest bounding surface (positive inside).

        Exact inside (the shapes are convex or bounded by a convex mantle and
        planes); outside it is a lower bound of the distance, negated.
        """
        return self.wall_gaps(points).min(axis=1)

    def to_dict(self):
        """JSON-able dict: ``shape`` and every field; :meth:`from_dict` reads it back exactly."""
        d = {"shape": self.shape}
        for f in dataclasses.fields(self):
            d[f.name] = _plain(getattr(self, f.name))
        return d

    @classmethod
    def from_dict(cls, d):
        """The shape written by :meth:`to_dict`.

        Raises
        ------
        ParseError
            ``d`` is no dict, is of another shape, misses a key or has one
            this shape does not know (named), or a value is invalid.
        """
        if not isinstance(d, dict):
            raise ParseError(f"geometry: expected a dict, got {type(d).__name__}")
        if "shape" not in d:
            raise ParseError("geometry: missing key 'shape'")
        if d["shape"] != cls.shape:
            raise ParseError(f"geometry: shape {d['shape']!r} is not {cls.shape!r}")
        names = [f.name for f in dataclasses.fields(cls)]
        where = f"geometry ({cls.shape})"
        for key in names:
            if key not in d:
                raise ParseError(f"{where}: missing key {key!r}")
        for key in d:
            if key != "shape" and key not in names:
                raise ParseError(f"{where}: unknown key {key!r}")
        try:
            return cls(**{key: d[key] for key in names})
        except (TypeError, ValueError) as exc:
            raise ParseError(f"{where}: {exc}") from None


class PackingDomain(Geometry):
    """A shape that can bound a packing: it can seat a start lattice."""

    @abstractmethod
    def cell_centres(self, spacing):
        """(M, 3) centres of the cubic cells of edge ``spacing`` that lie wholly inside."""


def _plain(value):
    """A field value as JSON: tuples as lists, recursively."""
    if isinstance(value, tuple):
        return [_plain(v) for v in value]
    return value


def vector(name, value, n=3):
    """``value`` as a tuple of ``n`` finite floats; ValueError naming ``name`` otherwise."""
    try:
        out = tuple(float(v) for v in value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be {n} numbers, got {value!r}") from None
    if len(out) != n or not all(math.isfinite(v) for v in out):
        raise ValueError(f"{name} must be {n} finite numbers, got {value!r}")
    return out


def positive(name, value):
    """``value`` as a finite float > 0; ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{name} must be a number, got {value!r}")
    out = float(value)
    if not (math.isfinite(out) and out > 0.0):
        raise ValueError(f"{name} must be finite and positive, got {value!r}")
    return out


def axis_index(name, value):
    """``value`` as an axis 0, 1 or 2 (x, y, z); ValueError naming ``name`` otherwise."""
    if isinstance(value, bool) or not isinstance(value, numbers.Integral) or \
            int(value) not in (0, 1, 2):
        raise ValueError(f"{name} must be 0, 1 or 2 (x, y, z), got {value!r}")
    return int(value)


def set_fields(obj, **values):
    """Store normalised field values on a frozen dataclass (from ``__post_init__``)."""
    for key, value in values.items():
        object.__setattr__(obj, key, value)


def lateral_axes(axis):
    """The two axes normal to ``axis``, in increasing order."""
    return [k for k in range(3) if k != axis]


def as_points(points):
    """(N, 3) float array of ``points``."""
    return np.asarray(points, float).reshape(-1, 3)
