"""A bed of breakable stones: stones cut from a packing, graded, dropped into a container,
settled under gravity (docs/bed.md).

Each stone is drawn as today's single stone is (:mod:`geodem.construct.stones`: tangent
planes on a perturbed ellipsoid, the ``[stone]`` shape keys, its own draw), cut out of the
scene's packing at a random turn of the shape (so that no two stones share their
microstructure's orientation), scaled with its particles to an equivalent diameter
drawn from the grading, bonded (Eq. 2/5/6 at its own radii, with its own clusters) and
turned to rest on a flat floor (:func:`~geodem.construct.placement.place_on_platen`).

The stones are then deposited one by one, the largest first: each is lowered vertically,
at the lowest of 200 random places in the container's footprint, until one of its
particles touches the floor or a particle of a stone already there (a random sequential
deposition; sound because nothing overlaps and every stone rests on something). The heap
is then settled on the reference solver, with the bed's inter-stone law and every bond
held, first under ``bed.settle_gravity`` times gravity, then, the gravity brought down
(:func:`_release`), under gravity itself, until its unbalanced force ratio falls below
``bed.rest_ratio``: the specimen every engine starts from is a bed at rest.
"""
import math
import sys

import numpy as np

from ..errors import SceneError
from ..geometry.box import Box
from ..specimen import Bonds, Particles, Specimen
from .settling import settle

#: Random places tried per stone; the lowest is kept.
PLACES_PER_STONE = 200
#: Planes of a cylinder container (a regular prism circumscribing the circle: its area
#: is N tan(pi/N) / pi = 1.0057 of the circle's).
CYLINDER_PLANES = 24
#: The random streams of the bed (sub-streams of the scene's seed).
_BED_STREAM = 0xBED


def sample_sizes(sieves, passing, n, rng):
    """``n`` equivalent diameters whose mass is distributed as the grading.

    Between two sieves the mass fraction ``passing[k+1] - passing[k]`` is spread
    uniformly in log-size; a stone's chance to come from a sieve interval is its mass
    fraction over the cube of the interval's geometric mean size (mass ~ d^3), so that
    many stones reproduce the grading by mass.
    """
    sieves, passing = np.asarray(sieves, float), np.asarray(passing, float)
    w = np.diff(passing)
    mid = np.sqrt(sieves[1:] * sieves[:-1])
    p = w / mid ** 3
    p /= p.sum()
    k = rng.choice(len(w), size=n, p=p)
    u = rng.uniform(size=n)
    return np.exp(np.log(sieves[k]) + u * np.log(sieves[k + 1] / sieves[k]))


def container_walls(bed):
    """(name, point, inward normal) of the container's side planes and its footprint area.

    The floor is z = 0 (its plane is the load case's); a box spans ``[0, x] x [0, y]``, a
    cylinder's prism of :data:`CYLINDER_PLANES` planes is centred on ``(D/2, D/2)``.
    """
    if bed.container == "box":
        x, y = bed.size
        walls = [("wall_x0", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)),
                 ("wall_x1", (x, 0.0, 0.0), (-1.0, 0.0, 0.0)),
                 ("wall_y0", (0.0, 0.0, 0.0), (0.0, 1.0, 0.0)),
                 ("wall_y1", (0.0, y, 0.0), (0.0, -1.0, 0.0))]
        return walls, x * y
    d = bed.size[0]
    c = np.array([d / 2, d / 2, 0.0])
    walls = []
    for k in range(CYLINDER_PLANES):
        a = 2 * math.pi * k / CYLINDER_PLANES
        n = np.array([math.cos(a), math.sin(a), 0.0])
        walls.append((f"wall_{k:02d}", tuple(c + 0.5 * d * n), tuple(-n)))
    area = CYLINDER_PLANES * math.tan(math.pi / CYLINDER_PLANES) * (d / 2) ** 2
    return walls, area


def footprint_extent(bed):
    """(x, y) extent of the container's footprint [m]."""
    return (bed.size[0], bed.size[1]) if bed.container == "box" else (bed.size[0],) * 2


def _inside(pos, radius, walls):
    """Whether every sphere lies inside every side plane."""
    for _, point, normal in walls:
        if ((pos - np.asarray(point)) @ np.asarray(normal) < radius).any():
            return False
    return True


def _drop_height(pos, radius, placed, tree, rmax):
    """The lowest lift ``z`` at which the spheres ``pos + z e_z`` touch nothing placed and
    stay above the floor: the height at which a vertically lowered stone first touches."""
    lift = float(np.max(radius - pos[:, 2]))           # the floor, z = 0
    if tree is None:
        return lift
    qpos, qrad = placed
    for a, js in enumerate(tree.query_ball_point(pos[:, :2], radius.max() + rmax)):
        if not js:
            continue
        js = np.asarray(js)
        reach = radius[a] + qrad[js]
        dh2 = ((qpos[js, :2] - pos[a, :2]) ** 2).sum(axis=1)
        ok = dh2 < reach ** 2
        if ok.any():
            z = qpos[js[ok], 2] + np.sqrt(reach[ok] ** 2 - dh2[ok]) - pos[a, 2]
            lift = max(lift, float(z.max()))
    return lift


def deposit(stones, bed, rng):
    """Lower each stone (largest first) at the lowest of :data:`PLACES_PER_STONE` random
    places; return the stones moved into place, in their deposition order.

    Raises
    ------
    SceneError
        Where a stone does not fit the container's footprint or the heap reaches above
        ``bed.fill_height``.
    """
    from scipy.spatial import cKDTree
    walls, _ = container_walls(bed)
    ex, ey = footprint_extent(bed)
    placed_pos, placed_rad, out = [], [], []
    tree, rmax = None, 0.0
    for k, st in enumerate(stones):
        p = st.particles
        rel = p.pos - 0.5 * (p.pos.min(axis=0) + p.pos.max(axis=0))
        rel[:, 2] = p.pos[:, 2] - (p.pos[:, 2] - p.radius).min()
        best = None
        placed = (np.concatenate(placed_pos), np.concatenate(placed_rad)) if placed_pos \
            else (None, None)
        for _ in range(PLACES_PER_STONE):
            xy = rng.uniform((0.0, 0.0), (ex, ey))
            trial = rel + np.array([xy[0], xy[1], 0.0])
            if not _inside(trial, p.radius, walls):
                continue
            lift = _drop_height(trial, p.radius, placed, tree, rmax)
            if best is None or lift < best[0]:
                best = (lift, trial)
        if best is None:
            raise SceneError("bed.size", f"stone {st.info['stone']} "
                             f"({float(np.ptp(rel[:, 0])):.3g} m across) fits nowhere in the {bed.container}'s footprint "
                             f"{list(bed.size)} m: widen it or make the stones smaller "
                             "(bed.grading)")
        lift, trial = best
        pos = trial + np.array([0.0, 0.0, lift])
        top = float((pos[:, 2] + p.radius).max())
        if top > bed.fill_height:
            raise SceneError("bed.fill_height", f"the heap of {k + 1} of {len(stones)} stones "
                             f"reaches {top:.4g} m, above the fill height {bed.fill_height:.4g}"
                             " m: raise it, widen the container or take fewer stones")
        placed_pos.append(pos)
        placed_rad.append(p.radius)
        rmax = max(rmax, float(p.radius.max()))
        tree = cKDTree(np.concatenate(placed_pos)[:, :2])   # the next stone's ``placed``
        out.append(Specimen(Particles(pos, p.radius, p.density, p.cluster, p.body), st.bonds,
                            st.geometry, st.info))
    return out


def merge(stones, geometry):
    """One specimen of ``stones``: particles and bonds renumbered, clusters kept apart,
    stone ``k``'s particles of body ``k``."""
    pos, rad, cl, body, parts = [], [], [], [], []
    off, coff = 0, 0
    for k, st in enumerate(stones):
        p, b = st.particles, st.bonds
        pos.append(p.pos)
        rad.append(p.radius)
        c = p.cluster.copy()
        c[c >= 0] += coff
        coff = max(coff, int(c.max()) + 1) if len(c) else coff
        cl.append(c)
        body.append(np.full(len(p), k, np.int32))
        parts.append((b.i + off, b.j + off, b))
        off += len(p)
    bonds = Bonds(np.concatenate([x[0] for x in parts]), np.concatenate([x[1] for x in parts]),
                  *[np.concatenate([getattr(x[2], f) for x in parts]) for f in
                    ("rest_length", "stiffness", "f_tension", "f_compression", "breakable")])
    density = stones[0].particles.density
    return Specimen(Particles(np.concatenate(pos), np.concatenate(rad), density,
                              np.concatenate(cl), np.concatenate(body)), bonds, geometry)


def container_geometry(bed):
    """The bed's geometry: its container up to the fill height (a Box or a Cylinder)."""
    if bed.container == "box":
        x, y = bed.size
        return Box((0.0, 0.0, 0.0), (x, y, bed.fill_height))
    from ..geometry.cylinder import Cylinder
    d = bed.size[0]
    return Cylinder((d / 2, d / 2, 0.0), d, bed.fill_height)


def _turned_shape(shape, rng, centre):
    """``shape`` turned by a random rotation about ``centre`` (its planes and points)."""
    from ..geometry.polyhedron import ConvexPolyhedron
    from .stones import StoneShape, _random_rotation
    rot = _random_rotation(rng)
    c = np.asarray(centre, float)
    n = np.array(shape.polyhedron.normals, float)
    d = np.array(shape.polyhedron.offsets, float)
    n2 = n @ rot.T
    d2 = d - n @ c + n2 @ c
    poly = ConvexPolyhedron(normals=tuple(map(tuple, n2)), offsets=tuple(float(x) for x in d2))
    return StoneShape(poly, shape.semi_axes, (shape.points - c) @ rot.T + c)


def rest_on_floor(specimen):
    """The stone turned to rest on a floor below it under gravity: the first stage of
    :func:`~geodem.construct.placement.place_on_platen` only (its second turns the stone
    to rest between two platens, a state that tips over on a floor alone: a 50-particle
    stone so placed rocked 0.5 mm in 20 ms on the bed's floor)."""
    from .placement import rest_direction, rotated, rotation_onto
    p = specimen.particles
    lower, _, c = rest_direction(p.pos, p.radius, p.mass)
    down = np.array([0.0, 0.0, -1.0])
    placed = rotated(specimen, rotation_onto(lower, down), c)
    z = placed.particles.pos[:, 2] - placed.particles.radius
    tol = 0.01 * float(p.radius.mean())
    return placed, {"supports": int(np.sum(z < z.min() + tol))}


def _rigidity_matrix(pos, bi, bj):
    """A row a bond: the unit vector along it on its two particles' three columns."""
    n = len(pos)
    u = pos[bj] - pos[bi]
    u /= np.linalg.norm(u, axis=1)[:, None]
    r = np.zeros((len(bi), 3 * n))
    rows = np.arange(len(bi))
    for k in range(3):
        r[rows, 3 * bi + k] = -u[:, k]
        r[rows, 3 * bj + k] = u[:, k]
    return r


def floppy_basis(pos, bond_i, bond_j):
    """An orthonormal basis (3 N, F) of the network's floppy modes: the motions no bond
    resists to first order, the six rigid motions of the whole taken out. F = 0: the
    stone is rigid on its bonds alone."""
    n = len(pos)
    bi, bj = np.asarray(bond_i, np.int64), np.asarray(bond_j, np.int64)
    if n < 3:
        return np.zeros((3 * n, 0))
    _, sv, vt = np.linalg.svd(_rigidity_matrix(pos, bi, bj), full_matrices=True)
    rank = int((sv > 1e-9 * sv.max()).sum()) if len(sv) else 0
    null = vt[rank:]
    c = pos - pos.mean(axis=0)
    rigid = []
    for k in range(3):
        t = np.zeros((n, 3))
        t[:, k] = 1.0
        rigid.append(t.ravel())
        e = np.zeros(3)
        e[k] = 1.0
        rigid.append(np.cross(e, c).ravel())
    q, _ = np.linalg.qr(np.array(rigid).T)
    flop = null - (null @ q) @ q.T
    if not len(flop):
        return np.zeros((3 * n, 0))
    u, ss, _ = np.linalg.svd(flop.T, full_matrices=False)
    return u[:, ss > 1e-6]


def rigid_part(pos, bond_i, bond_j, max_rounds=50):
    """(N,) mask of a stone's rigid part on its normal-only bonds.

    A sphere held by fewer than three bonds swings freely, and a network of normal
    springs below a mean coordination of 6 folds without stretching any (Maxwell): under
    gravity such parts of a stone fall off or fold (a 300-particle stone cut at bond
    tolerance 0.15 with 6 floppy modes sagged 0.2 mm in 16 ms on a floor and went on).
    Removed, in rounds: the particles of fewer than three bonds to the rest (the 3-core),
    then those that move most in the floppy modes left (at least half the largest
    amplitude), until no floppy mode is left.
    """
    n = len(pos)
    bi, bj = np.asarray(bond_i, np.int64), np.asarray(bond_j, np.int64)
    keep = np.ones(n, bool)
    for _ in range(max_rounds):
        while True:
            m = keep[bi] & keep[bj]
            deg = np.bincount(bi[m], minlength=n) + np.bincount(bj[m], minlength=n)
            drop = keep & (deg < 3)
            if not drop.any():
                break
            keep &= ~drop
        idx = np.nonzero(keep)[0]
        if len(idx) < 4:
            return np.zeros(n, bool)
        index = np.full(n, -1, np.int64)
        index[idx] = np.arange(len(idx))
        m = keep[bi] & keep[bj]
        basis = floppy_basis(pos[idx], index[bi[m]], index[bj[m]])
        if basis.shape[1] == 0:
            return keep
        amp = np.sqrt((basis.reshape(len(idx), 3, -1) ** 2).sum(axis=(1, 2)))
        keep[idx[amp >= 0.5 * amp.max()]] = False
    return np.zeros(n, bool)


#: A stone whose rigid part keeps less of its mass than this is refused.
MIN_RIGID_MASS = 0.8


def cut_stone(scene, packing, k, size, rng, bond, stream):
    """Stone ``k`` of the bed: drawn, cut, scaled to the equivalent diameter ``size``,
    bonded by ``bond(scene, particles, geometry)`` (the scene's bonding,
    :func:`geodem.construct.specimen.bond_specimen`; ``stream`` the single stone's random
    sub-stream, so that stone 0 is the single stone of ``stone.size = size``), kept to its
    rigid part (:func:`rigid_part`) and laid at rest on a floor (:func:`rest_on_floor`)."""
    from .stones import ellipsoid_stone, scaled_specimen, stone_from_packing
    st, n = scene.stone, scene.bed.particles
    shape = ellipsoid_stone(1.0, aspect=st.aspect, variation=st.variation,
                            surface_move=st.surface_move, normal_move=st.normal_move,
                            sets=st.sets, seed=[scene.run.seed, stream] + ([k] if k else []))
    pos = packing.particles.pos
    centre = 0.5 * (pos.min(axis=0) + pos.max(axis=0))
    tries = [shape] if k == 0 else [_turned_shape(shape, rng, centre) for _ in range(8)] + [shape]
    for trial in tries:
        try:
            stone, cut = stone_from_packing(packing, trial, n)
            break
        except ValueError as exc:
            why = exc
    else:
        raise SceneError("bed.particles", f"stone {k}: {why} (packing.n_particles = "
                         f"{len(pos)}; about 4 per stone particle)")
    stone, cut = scaled_specimen(stone, cut, size / cut.measures()["equivalent_diameter_m"])
    bonded = bond(scene, stone.particles, stone.geometry)
    p, b = bonded.particles, bonded.bonds
    keep = rigid_part(p.pos, b.i, b.j)
    lost = float(p.mass[~keep].sum() / p.mass.sum())
    if lost > 1.0 - MIN_RIGID_MASS:
        raise SceneError("bonds.tolerance", f"stone {k}: only {1 - lost:.0%} of its mass is "
                         f"rigid on its bonds (mean bond coordination "
                         f"{2 * len(b) / len(p):.2f}, below the 6 a network of normal springs "
                         "needs): a stone that folds under its own weight is no stone. Bond "
                         f"more neighbours (bonds.tolerance = {scene.bonds.tolerance:g} now; "
                         "0.15 gave rigid 300-particle stones keeping 95-100 % of their mass) "
                         "or use more particles a stone (bed.particles)")
    if not keep.all():
        index = np.full(len(p), -1, np.int64)
        index[keep] = np.arange(int(keep.sum()))
        bonded = Specimen(p.subset(keep), b.subset(keep[b.i] & keep[b.j], particle_map=index),
                          bonded.geometry, bonded.info)
    if not scene.bed.breakable:
        bonded.bonds.breakable[:] = False
    placed, how = rest_on_floor(bonded)
    q = placed.particles
    placed.info = {"stone": k, "equivalent_diameter_m": float(size),
                   "mass_kg": float(q.mass.sum()),
                   "volume_m3": float(cut.measures()["volume_m3"]) * (1.0 - lost),
                   "particles": int(len(q)), "particles_removed": int((~keep).sum()),
                   "removed_mass_fraction": lost, "bonds": int(len(placed.bonds)),
                   "mean_bond_coordination": 2.0 * len(placed.bonds) / max(len(q), 1),
                   "placement": how}
    return placed


def deposited_bed(scene, packing, bond, stream, progress=False):
    """The stones of ``scene.bed`` drawn, graded and deposited, not yet settled.

    ``bond`` and ``stream``: as :func:`cut_stone` takes them. Returns (the heap as one
    Specimen, its particles' ``body`` the stone of each; the stones, each a Specimen
    with its ``info``).
    """
    bed = scene.bed
    if bed.friction < 0:
        raise SceneError("bed.friction", "a bed names its inter-stone friction: a Coulomb "
                         "coefficient >= 0 (e.g. 0.6, tan 31 deg; 0 only to study a bed "
                         "without it)")
    if bed.particles > len(packing.particles) / 2:
        raise SceneError("bed.particles", f"{bed.particles} particles a stone need a packing "
                         f"of about {4 * bed.particles} (4 per stone particle), not "
                         f"{len(packing.particles)}: raise packing.n_particles")
    rng = np.random.default_rng([scene.run.seed, _BED_STREAM])
    sizes = sample_sizes(bed.sieves_m, bed.passing, bed.stones, rng)
    order = np.argsort(-sizes, kind="stable")
    stones = []
    for n, k in enumerate(order):
        # a stone's number is its place in the bed (the largest first), as every table and
        # file numbers it; its draw (k) seeds its shape
        if progress:
            print(f"  stone {n} of {bed.stones}: equivalent diameter "
                  f"{1e3 * sizes[k]:.1f} mm", file=sys.stderr, flush=True)
        stone = cut_stone(scene, packing, int(k), float(sizes[k]), rng, bond, stream)
        stone.info["stone"], stone.info["draw"] = n, int(k)
        stones.append(stone)
    placed = deposit(stones, bed, rng)
    return merge(placed, container_geometry(bed)), stones


def bed_specimen(scene, packing, bond, stream, progress=False):
    """The bed of ``scene.bed`` from ``packing``: stones drawn, graded, deposited
    (:func:`deposited_bed`), settled (:func:`~geodem.construct.settling.settle`).

    ``bond`` and ``stream``: as :func:`cut_stone` takes them.

    Returns
    -------
    Specimen
        Its particles' ``body`` the stone of each, its geometry the container up to the
        fill height, ``info["bed"]`` the stones (size, mass, particles, bonds), the
        grading drawn and the settling.
    """
    bed = scene.bed
    merged, stones = deposited_bed(scene, packing, bond, stream, progress)
    geometry = merged.geometry
    pos, how = settle(merged, scene, container_walls(bed)[0], progress)
    p = merged.particles
    from ..scene.fields import section_to_dict
    from ..specimen import bond_statistics
    info = {"kind": "bonded_specimen", "rest_length": scene.bonds.rest_length,
            "bond_tolerance": scene.bonds.tolerance,
            "youngs_modulus_Pa": scene.material.youngs_modulus,
            "bonds": bond_statistics(merged.bonds, len(p), p.cluster),
            "scene_sections": {k: section_to_dict(getattr(scene, k))
                               for k in ("bonds", "clusters", "material", "stone", "bed")},
            "bed": {"stones": [s.info for s in stones], "n_stones": len(stones),
                    "container": bed.container, "size_m": list(bed.size),
                    "fill_height_m": bed.fill_height,
                    "sieves_m": list(bed.sieves_m), "passing": list(bed.passing),
                    "height_m": float((pos[:, 2] + p.radius).max()),
                    "apparent_density_kg_m3": float(
                        sum(s.info["mass_kg"] for s in stones)
                        / sum(s.info["volume_m3"] for s in stones)),
                    "deposited_height_m": float((p.pos[:, 2] + p.radius).max()), **how}}
    return Specimen(Particles(pos, p.radius, p.density, p.cluster, p.body), merged.bonds,
                    geometry, info)
