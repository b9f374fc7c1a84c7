"""Coordination, porosity, overlap and pressure of a packing, with stated conventions.

Conventions (also printed by ``geodem info --help``):

- ``mean_coordination``: 2 x (particle-particle contacts) / N, every particle counted.
- ``mean_coordination_with_walls``: as above plus wall contacts, over every particle.
- ``mean_coordination_interior``: particles whose centres lie more than 3 mean
  radii from every wall, excluding rattlers; rattlers are the particles left
  with fewer than 4 contacts (wall contacts count) when such particles are
  removed repeatedly from the whole packing; contacts counted are those with
  non-rattlers.
- ``rattler_fraction``: share of all particles that are rattlers.
- ``porosity``: 1 - (sum of sphere volumes) / (domain volume); overlaps are not
  subtracted (at overlaps of 1e-2 r they change it by < 1e-3).
- overlaps are ``r_i + r_j - d`` over the pair's mean radius (mean) and over
  the smaller radius (max), over particle-particle contacts.
- ``mean_pressure_Pa``: one third of the trace of the contact stress
  ``sum F d / V`` over particle-particle contacts, ``F = pi/2 E r_ij delta``.
"""
import numpy as np

from ..geometry.spheres import touching_pairs
from ..runtime.laws import contact_stiffness
from ..solver.measure import non_rattlers

INTERIOR_DEPTH = 3.0  # in mean radii
RATTLER_CONTACTS = 4


def wall_contact_counts(geometry, pos, radius):
    """Number of domain walls each particle overlaps."""
    return (geometry.wall_gaps(pos) < radius[:, None]).sum(axis=1)


def packing_statistics(pos, radius, geometry, youngs_modulus, pairs=None, wall_counts=None):
    """All packing measures of the module docstring, as a dict.

    Parameters
    ----------
    pos, radius : arrays
    geometry : geodem.geometry.Geometry
        The packing domain (or the specimen's shape, for a bonded specimen).
    youngs_modulus : float
        E of the contact law, for the pressure.
    pairs : (i, j), optional
        Touching pairs if already known (else found with a k-d tree).
    wall_counts : array, optional
        Wall contacts per particle (else computed from the geometry).
    """
    n = len(radius)
    i, j = pairs if pairs is not None else touching_pairs(pos, radius)
    if wall_counts is None:
        wall_counts = wall_contact_counts(geometry, pos, radius)
    nc = len(i)
    deg = np.bincount(i, minlength=n) + np.bincount(j, minlength=n)
    alive = non_rattlers(i, j, n, RATTLER_CONTACTS, extra=wall_counts)
    keep = alive[i] & alive[j]
    deg_alive = np.bincount(i[keep], minlength=n) + np.bincount(j[keep], minlength=n)
    rmean = float(radius.mean())
    interior = geometry.distance_to_boundary(pos) > INTERIOR_DEPTH * rmean
    sel = interior & alive
    d = np.linalg.norm(pos[j] - pos[i], axis=1)
    rs = radius[i] + radius[j]
    delta = rs - d
    vol = geometry.volume()
    force = contact_stiffness(youngs_modulus, 0.5 * rs) * delta
    return {
        "n_particles": int(n),
        "n_contacts": int(nc),
        "mean_coordination": 2.0 * nc / n,
        "mean_coordination_with_walls": (2.0 * nc + wall_counts.sum()) / n,
        "mean_coordination_interior": float(deg_alive[sel].mean()) if sel.any() else float("nan"),
        "n_interior_nonrattlers": int(sel.sum()),
        "rattler_fraction": float(1.0 - alive.mean()),
        "mean_coordination_all_nonrattlers": float((deg_alive[alive] + wall_counts[alive]).mean())
        if alive.any() else float("nan"),
        "porosity": float(1.0 - (4.0 / 3.0) * np.pi * np.sum(radius ** 3) / vol),
        "mean_overlap_over_radius": float((delta / (0.5 * rs)).mean()) if nc else 0.0,
        "max_overlap_over_radius": float((delta / np.minimum(radius[i], radius[j])).max())
        if nc else 0.0,
        "mean_pressure_Pa": float(np.sum(force * d) / (3.0 * vol)),
        "mean_radius_m": rmean,
        "coordination_per_particle": deg,
    }
