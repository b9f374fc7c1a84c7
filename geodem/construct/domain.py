"""Walls that bound a packing domain during inflation.

Kept out of :mod:`geodem.geometry`, which must not import the solver; one
function per domain class, so that a new domain registers its walls here.
"""
from functools import singledispatch

import numpy as np

from ..geometry.box import Box
from ..geometry.cylinder import Cylinder
from ..solver.walls import box_walls, cylinder_walls


@singledispatch
def domain_walls(domain, stiffness_scale=1.0):
    """Inward-facing solver walls of a packing domain (a Box or Cylinder)."""
    raise TypeError(f"a {domain.shape} has no walls to bound a packing")


@domain_walls.register
def _box(domain: Box, stiffness_scale=1.0):
    lo = np.asarray(domain.lower_corner, float)
    return box_walls(lo, lo + np.asarray(domain.size), stiffness_scale)


@domain_walls.register
def _cylinder(domain: Cylinder, stiffness_scale=1.0):
    return cylinder_walls(domain.base_centre, domain.diameter, domain.height, domain.axis,
                          stiffness_scale)
