"""Shapes as classes: box, cylinder, disc and convex polyhedron.

Every shape answers ``contains``, ``volume``, ``cross_section(axis)``,
``wall_gaps``, ``distance_to_boundary``, ``extent(axis)`` and ``to_dict``;
nothing elsewhere branches on a shape's name. A box or cylinder can also
bound a packing (:class:`PackingDomain`: it seats the start lattice). Pure
numpy (scipy for a polyhedron's volume and checks), so that the analysis can
use it without the solver.

Dicts written by :meth:`Geometry.to_dict` are read back by
:func:`geometry_from_dict`; the dicts of specimen files of format 1 by
:func:`from_legacy_dict`.
"""
from .base import Geometry, PackingDomain
from .box import Box
from .cylinder import Cylinder, Disc
from .domain import DOMAINS, domain_geometry, lattice_sites
from .legacy import from_legacy_dict
from .polyhedron import ConvexPolyhedron
from .shapes import SHAPES, geometry_from_dict

__all__ = ["Geometry", "PackingDomain", "Box", "Cylinder", "Disc", "ConvexPolyhedron", "SHAPES",
           "DOMAINS", "geometry_from_dict", "from_legacy_dict", "domain_geometry",
           "lattice_sites"]
