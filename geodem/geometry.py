"""Geometry of packing domains (box, cylinder): volume, wall gaps, lattice sites.

Specimen geometries (see :mod:`geodem.construct.shapes`) are read too: a prism
as a box, a cylinder or disc as a cylinder along its ``axis`` (a disc's
origin is its centre, a cylinder's its base). Pure numpy, so that analysis
can use it without the solver.
"""
import numpy as np


def domain_geometry(domain, size):
    """Geometry dict of a packing domain (lower corner / base centre at the origin)."""
    if domain == "box":
        return {"shape": "box", "size": [float(x) for x in size], "origin": [0.0, 0.0, 0.0]}
    d, h = size
    return {"shape": "cylinder", "size": [float(d), float(h)], "axis": 2,
            "origin": [0.5 * d, 0.5 * d, 0.0]}


BOXES = ("box", "prism")


def _cylinder_axial(geometry, rel):
    """Axial coordinate from the base of a cylinder or disc."""
    ax = geometry.get("axis", 2)
    z = rel[:, ax]
    if geometry["shape"] == "disc":
        z = z + 0.5 * geometry["size"][1]
    return z


def domain_volume(geometry):
    if geometry["shape"] in BOXES:
        return float(np.prod(geometry["size"]))
    d, h = geometry["size"]
    return float(np.pi * 0.25 * d * d * h)


def wall_gaps(geometry, pos):
    """(N, W) distances of centres from each wall (box: x-, x+, y-, y+, z-, z+;
    cylinder: mantle, bottom, top); positive inside."""
    o = np.asarray(geometry["origin"], float)
    rel = pos - o
    if geometry["shape"] in BOXES:
        size = np.asarray(geometry["size"], float)
        cols = []
        for k in range(3):
            cols += [rel[:, k], size[k] - rel[:, k]]
        return np.stack(cols, axis=1)
    d, h = geometry["size"]
    ax = geometry.get("axis", 2)
    z = _cylinder_axial(geometry, rel)
    rho = np.linalg.norm(np.delete(rel, ax, axis=1), axis=1)
    return np.stack([0.5 * d - rho, z, h - z], axis=1)


def distance_to_boundary(geometry, pos):
    """Distance of each centre from the nearest domain wall (positive inside)."""
    return wall_gaps(geometry, pos).min(axis=1)


def lattice_sites(geometry, n):
    """Centres of ``n`` or more cubic cells of equal spacing that lie inside the domain.

    Returns (sites, spacing). The spacing is the largest that still holds ``n``
    whole cells, so the dilute start fills the domain evenly.
    """
    vol = domain_volume(geometry)
    h = (vol / n) ** (1.0 / 3.0)
    for _ in range(200):
        sites = _sites(geometry, h)
        if len(sites) >= n:
            return sites, h
        h *= 0.99
    raise ValueError("cannot place the particles on a lattice in this domain")


def _sites(geometry, h):
    o = np.asarray(geometry["origin"], float)
    if geometry["shape"] == "box":
        size = np.asarray(geometry["size"], float)
        counts = np.floor(size / h).astype(int)
        offset = o + 0.5 * (size - counts * h)
        axes = [offset[k] + h * (0.5 + np.arange(counts[k])) for k in range(3)]
        g = np.stack(np.meshgrid(*axes, indexing="ij"), -1).reshape(-1, 3)
        return g
    d, height = geometry["size"]
    m = int(np.floor(d / h))
    nz = int(np.floor(height / h))
    xy = h * (np.arange(m) - 0.5 * (m - 1))
    zs = 0.5 * (height - nz * h) + h * (0.5 + np.arange(nz))
    gx, gy, gz = np.meshgrid(xy, xy, zs, indexing="ij")
    pts = np.stack([gx.ravel(), gy.ravel(), gz.ravel()], -1)
    # the whole cell must lie inside the circle: farthest corner within radius
    corner = np.sqrt((np.abs(pts[:, 0]) + 0.5 * h) ** 2 + (np.abs(pts[:, 1]) + 0.5 * h) ** 2)
    pts = pts[corner <= 0.5 * d]
    return pts + np.array([o[0], o[1], o[2]])
