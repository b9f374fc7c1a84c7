"""Ballast stone shapes: tangent planes on a perturbed ellipsoid (the paper's section 4.1).

An ellipsoid of semi-axes ``a >= b >= c`` (a size and two aspect ratios,
each varied within stated bounds); the six points where its axes meet the
surface are moved along the surface (the direction to the point turned by
a random angle up to ``surface_move`` radians) and along the surface normal
(by up to ``normal_move`` times the point's distance from the centre,
either way); a tangent plane is laid at each moved point, with the
ellipsoid's normal there. Done ``sets`` times (the paper: twice), each set
after the first in a random orientation; the stone is the intersection of
the half-spaces, a :class:`~geodem.geometry.ConvexPolyhedron`.
"""
from dataclasses import dataclass

import numpy as np

from ..geometry.polyhedron import ConvexPolyhedron


@dataclass(frozen=True)
class StoneShape:
    """A stone, the points its planes touch, and its shape measures.

    Attributes
    ----------
    polyhedron : ConvexPolyhedron
    semi_axes : (3,) tuple
        The ellipsoid's semi-axes [m].
    points : (K, 3) array
        The moved tangent points (plane k touches point k).
    """
    polyhedron: ConvexPolyhedron
    semi_axes: tuple
    points: np.ndarray

    def mesh(self):
        """The polyhedron as a closed triangle mesh (trimesh), for STL/OBJ export."""
        import trimesh
        return trimesh.convex.convex_hull(self.polyhedron.vertices())

    def measures(self):
        """Volume, equivalent diameter, elongation, flatness, sphericity and faces.

        Elongation ``I / L`` and flatness ``S / I`` from the stone's extents
        along its principal axes of inertia (``L >= I >= S``); sphericity
        ``pi^(1/3) (6 V)^(2/3) / A`` (1 for a sphere); faces: the planes that
        bound a face of the stone (a plane cut away by others bounds none).
        """
        m = self.mesh()
        v = self.polyhedron.vertices()
        rel = v - v.mean(axis=0)
        _, vec = np.linalg.eigh(m.moment_inertia)
        dims = np.sort(np.ptp(rel @ vec, axis=0))[::-1]
        gaps = np.abs(self.polyhedron.wall_gaps(v))
        scale = float(np.ptp(v, axis=0).max())
        faces = int(((gaps < 1e-9 * scale).sum(axis=0) >= 3).sum())
        vol, area = float(m.volume), float(m.area)
        return {"volume_m3": vol, "equivalent_diameter_m": float((6 * vol / np.pi) ** (1 / 3)),
                "elongation": float(dims[1] / dims[0]), "flatness": float(dims[2] / dims[1]),
                "sphericity": float(np.pi ** (1 / 3) * (6 * vol) ** (2 / 3) / area),
                "faces": faces}


def _on_ellipsoid(u, semi):
    """The point of the ellipsoid of semi-axes ``semi`` in direction ``u`` from its centre."""
    return u / np.sqrt(((u / semi) ** 2).sum())


def _random_rotation(rng):
    from scipy.spatial.transform import Rotation
    return Rotation.random(random_state=rng).as_matrix()


def tangent_planes(semi, rng, surface_move, normal_move, rotation):
    """(normals (6, 3), offsets (6,), points (6, 3)) of one set of six tangent planes."""
    normals, offsets, points = [], [], []
    for axis in rotation.T:
        for sign in (1.0, -1.0):
            u = sign * axis
            # a random tangent direction, turned by up to surface_move radians
            t = np.cross(u, rng.normal(size=3))
            t /= np.linalg.norm(t)
            ang = surface_move * rng.uniform()
            p = _on_ellipsoid(np.cos(ang) * u + np.sin(ang) * t, semi)
            n = p / semi ** 2
            n /= np.linalg.norm(n)
            q = p + normal_move * rng.uniform(-1.0, 1.0) * np.linalg.norm(p) * n
            normals.append(n)
            offsets.append(float(n @ q))
            points.append(q)
    return np.array(normals), np.array(offsets), np.array(points)


def ellipsoid_stone(size, aspect=(0.8, 0.6), variation=0.1, surface_move=0.3,
                    normal_move=0.05, sets=2, seed=0):
    """A stone: the intersection of ``6 sets`` tangent planes on a perturbed ellipsoid.

    Parameters
    ----------
    size : float
        Largest semi-axis ``a`` before its variation [m].
    aspect : (float, float)
        ``b / a`` and ``c / a`` before their variation.
    variation : float
        Each of ``a``, ``b/a``, ``c/a`` is scaled by a uniform factor in
        ``[1 - variation, 1 + variation]``.
    surface_move : float
        Largest turn of a tangent point along the surface [rad].
    normal_move : float
        Largest move of a tangent point along the normal, over its distance
        from the centre (either way).
    sets : int
        Sets of six planes (the paper: 2); each after the first is rotated
        randomly.
    seed : int

    Returns
    -------
    StoneShape

    Raises
    ------
    ValueError
        On a bad bound (named) or planes that enclose no volume.
    """
    for name, v, hi in (("variation", variation, 1.0), ("surface_move", surface_move,
                                                        np.pi / 4),
                        ("normal_move", normal_move, 0.5)):
        if not 0.0 <= v < hi:
            raise ValueError(f"{name} must be in [0, {hi:.4g}), got {v}")
    if not (np.isfinite(size) and size > 0):
        raise ValueError(f"size must be a positive length [m], got {size}")
    if np.ndim(aspect) != 1 or len(aspect) != 2 or not all(0 < x <= 1 for x in aspect):
        raise ValueError(f"aspect must be two ratios (b/a, c/a) in (0, 1], got {aspect!r}")
    if int(sets) != sets or sets < 1:
        raise ValueError(f"sets must be a whole number >= 1, got {sets}")
    rng = np.random.default_rng(seed)
    f = rng.uniform(1.0 - variation, 1.0 + variation, 3)
    a = size * f[0]
    # a >= b >= c whatever the ratios and their variation
    semi = np.sort([a, a * min(1.0, aspect[0] * f[1]), a * min(1.0, aspect[1] * f[2])])[::-1]
    parts = [tangent_planes(semi, rng, surface_move, normal_move,
                            np.eye(3) if k == 0 else _random_rotation(rng))
             for k in range(int(sets))]
    normals = np.concatenate([p[0] for p in parts])
    offsets = np.concatenate([p[1] for p in parts])
    points = np.concatenate([p[2] for p in parts])
    poly = ConvexPolyhedron(normals=tuple(map(tuple, normals)), offsets=tuple(offsets))
    return StoneShape(poly, tuple(float(x) for x in semi), points)


def scaled_stone(stone, factor, centre):
    """``stone`` scaled by ``factor`` about ``centre`` (planes, points and semi-axes)."""
    c = np.asarray(centre, float)
    n = np.array(stone.polyhedron.normals, float)
    d = np.array(stone.polyhedron.offsets, float)
    nc = n @ c
    poly = ConvexPolyhedron(normals=stone.polyhedron.normals,
                            offsets=tuple(float(x) for x in nc + factor * (d - nc)))
    return StoneShape(poly, tuple(factor * x for x in stone.semi_axes),
                      c + factor * (stone.points - c))


def scaled_specimen(specimen, stone, factor):
    """An unbonded stone specimen and its shape scaled by ``factor`` about the particles'
    centre: positions and radii (a packing is a packing at any scale).

    Returns (Specimen, StoneShape).
    """
    from ..specimen import Particles, Specimen
    if len(specimen.bonds):
        raise ValueError("scale the stone before bonding it: bond stiffness and strength "
                         "depend on the radii (Eq. 2/6)")
    p = specimen.particles
    c = p.pos.mean(axis=0)
    shape = scaled_stone(stone, factor, c)
    parts = Particles(c + factor * (p.pos - c), factor * p.radius, p.density, p.cluster)
    return Specimen(parts, specimen.bonds, shape.polyhedron, dict(specimen.info)), shape


def stone_from_packing(specimen, stone, n_particles, centre=None):
    """The stone cut out of a bonded packing, scaled to hold ``n_particles``.

    The stone is centred on ``centre`` (default: the middle of the
    particles' extent) and scaled about it by the smallest factor at which
    ``n_particles`` particle centres lie inside its planes (the inside
    criterion of :meth:`geodem.specimen.Specimen.cut`); their bonds and
    clusters come with them.

    Returns
    -------
    (Specimen, StoneShape)
        The stone's specimen (its geometry the scaled polyhedron) and the
        scaled shape.

    Raises
    ------
    ValueError
        Where ``n_particles`` is not positive, or the packing is too small:
        the scaled stone would reach beyond the particles' extent.
    """
    pos = specimen.particles.pos
    if isinstance(n_particles, bool) or not isinstance(n_particles, (int, np.integer)) \
            or not 0 < n_particles <= len(pos):
        raise ValueError(f"n_particles must be in [1, {len(pos)}] (the packing's size), "
                         f"got {n_particles}")
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    c = 0.5 * (lo + hi) if centre is None else np.asarray(centre, float)
    v = stone.polyhedron.vertices()
    shift = c - 0.5 * (v.min(axis=0) + v.max(axis=0))
    base = StoneShape(ConvexPolyhedron(
        normals=stone.polyhedron.normals,
        offsets=tuple(float(x) for x in np.array(stone.polyhedron.offsets)
                      + np.array(stone.polyhedron.normals) @ shift)),
        stone.semi_axes, stone.points + shift)

    def count(f):
        return int(scaled_stone(base, f, c).polyhedron.contains(pos).sum())

    f_lo, f_hi = 0.0, 1.0
    while count(f_hi) < n_particles:
        f_hi *= 2.0
        if f_hi > 1e6:
            raise ValueError("the packing is too small for the stone")
    for _ in range(60):
        mid = 0.5 * (f_lo + f_hi)
        f_lo, f_hi = (mid, f_hi) if count(mid) < n_particles else (f_lo, mid)
    shape = scaled_stone(base, f_hi, c)
    sv = shape.polyhedron.vertices()
    if (sv < lo).any() or (sv > hi).any():
        raise ValueError(f"the packing is too small for a stone of {n_particles} particles: "
                         "the scaled stone reaches beyond the particles' extent (use a "
                         "larger packing)")
    return specimen.cut(shape.polyhedron), shape
