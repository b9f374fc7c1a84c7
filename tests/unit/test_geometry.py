"""Geometry classes against closed forms; dict round trips; the legacy reader; cutting."""
import json
from itertools import product

import numpy as np
import pytest

from geodem.construct.shapes import cut_geometry, to_disc
from geodem.errors import ParseError
from geodem.geometry import (SHAPES, Box, ConvexPolyhedron, Cylinder, Disc, from_legacy_dict, geometry_from_dict, lattice_sites)
from geodem.specimen import Bonds, Particles, Specimen

EPS = 1e-9
UNIT_AXES = np.eye(3)


def _cube_planes(lo, hi):
    """The box [lo, hi] as six half-spaces, with normals of different lengths."""
    normals, offsets = [], []
    for k in range(3):
        normals += [2.0 * UNIT_AXES[k], -0.5 * UNIT_AXES[k]]
        offsets += [2.0 * hi[k], -0.5 * lo[k]]
    return ConvexPolyhedron(normals=normals, offsets=offsets)


def _octahedron(a):
    """|x| + |y| + |z| <= a: volume 4/3 a^3, section at z = 0 a square of area 2 a^2."""
    normals = [s for s in product((1.0, -1.0), repeat=3)]
    return ConvexPolyhedron(normals=normals, offsets=[a] * 8)


def _tetrahedron():
    """x, y, z >= 0, x + y + z <= 1: volume 1/6."""
    return ConvexPolyhedron(normals=[(-1, 0, 0), (0, -1, 0), (0, 0, -1), (1, 1, 1)],
                            offsets=[0, 0, 0, 1])


EXAMPLES = [
    Box(lower_corner=(0.1, -0.2, 0.3), size=(1.0, 2.0, 3.0)),
    Cylinder(base_centre=(1.0, 2.0, 3.0), diameter=2.0, height=5.0, axis=0),
    Cylinder(base_centre=(0.0, 0.0, 0.0), diameter=1.0, height=2.0, axis=1),
    Cylinder(base_centre=(0.5, 0.5, 0.0), diameter=1.0, height=2.0, axis=2),
    Disc(centre=(0.0, 0.0, 0.0), diameter=2.0, thickness=0.5, axis=0, load_axis=2),
    _octahedron(1.5),
    _tetrahedron(),
]


def test_box_volume_and_cross_sections():
    b = EXAMPLES[0]
    assert b.volume() == pytest.approx(6.0, rel=1e-15)
    assert b.cross_section(0) == pytest.approx((6.0, 1.0, 2.0))
    assert b.cross_section(1) == pytest.approx((3.0, 2.0, 1.0))
    assert b.cross_section(2) == pytest.approx((2.0, 3.0, 1.0))
    assert b.extent(1) == pytest.approx((-0.2, 1.8))
    assert b.upper_corner == pytest.approx((1.1, 1.8, 3.3))


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_cylinder_along_any_axis(axis):
    c = Cylinder(base_centre=(1.0, -1.0, 2.0), diameter=2.0, height=3.0, axis=axis)
    assert c.volume() == pytest.approx(np.pi * 3.0)
    assert c.cross_section(axis) == pytest.approx((np.pi, 3.0, 2.0))
    for other in set(range(3)) - {axis}:
        with pytest.raises(ValueError, match="own axis"):
            c.cross_section(other)
        assert c.extent(other) == pytest.approx((c.base_centre[other] - 1.0,
                                                 c.base_centre[other] + 1.0))
    assert c.extent(axis) == pytest.approx((c.base_centre[axis], c.base_centre[axis] + 3.0))


def test_disc_volume_cross_section_and_extent():
    d = EXAMPLES[4]
    assert d.volume() == pytest.approx(np.pi * 0.5)
    assert d.cross_section(0) == pytest.approx((np.pi, 0.5, 2.0))
    with pytest.raises(ValueError, match="own axis"):
        d.cross_section(2)
    assert d.extent(0) == pytest.approx((-0.25, 0.25))
    assert d.extent(2) == pytest.approx((-1.0, 1.0))
    with pytest.raises(ValueError, match="load_axis"):
        Disc(centre=(0, 0, 0), diameter=1.0, thickness=1.0, axis=1, load_axis=1)


def test_polyhedron_cube_matches_the_box():
    lo, hi = np.array([0.1, -0.2, 0.3]), np.array([1.1, 1.8, 3.3])
    cube, box = _cube_planes(lo, hi), EXAMPLES[0]
    assert cube.volume() == pytest.approx(box.volume(), rel=1e-12)
    for axis in range(3):
        assert cube.cross_section(axis) == pytest.approx(box.cross_section(axis), rel=1e-12)
        assert cube.extent(axis) == pytest.approx(box.extent(axis), rel=1e-12)
    corners = np.array(list(product(*zip(lo, hi))))
    v = cube.vertices()
    assert len(v) == 8
    assert np.abs(np.sort(v, axis=0) - np.sort(corners, axis=0)).max() < 1e-12
    pts = np.random.default_rng(1).uniform(lo - 0.5, hi + 0.5, (2000, 3))
    assert np.array_equal(cube.contains(pts), box.contains(pts))
    inside = box.contains(pts)
    assert np.allclose(cube.distance_to_boundary(pts[inside]),
                       box.distance_to_boundary(pts[inside]), atol=1e-12)


def test_polyhedron_octahedron_and_tetrahedron():
    o = _octahedron(1.5)
    assert o.volume() == pytest.approx(4.0 / 3.0 * 1.5 ** 3)
    area, length, width = o.cross_section(2)
    assert (area, length, width) == pytest.approx((2.0 * 1.5 ** 2, 3.0, 3.0))
    assert len(o.vertices()) == 6           # four planes meet at each corner
    t = _tetrahedron()
    assert t.volume() == pytest.approx(1.0 / 6.0)
    # section at z = 1/2: the triangle x, y >= 0, x + y <= 1/2
    assert t.cross_section(2) == pytest.approx((0.125, 1.0, 0.5))
    assert t.distance_to_boundary([[0.1, 0.2, 0.3]]) == pytest.approx(
        [min(0.1, 0.2, 0.3, (1 - 0.6) / np.sqrt(3))])
    with pytest.raises(ValueError, match="misses"):
        t.section(2, 1.5)


def test_polyhedron_distance_is_the_nearest_plane():
    o = _octahedron(1.0)
    # inside, the nearest face plane is at (1 - |x|_1) / sqrt(3)
    pts = np.array([[0.0, 0.0, 0.0], [0.2, -0.1, 0.3], [0.9, 0.0, 0.0]])
    expect = (1.0 - np.abs(pts).sum(axis=1)) / np.sqrt(3.0)
    assert np.allclose(o.distance_to_boundary(pts), expect, rtol=0, atol=1e-15)
    assert o.distance_to_boundary([[2.0, 0.0, 0.0]])[0] < 0


def test_unbounded_or_empty_polyhedra_are_refused():
    with pytest.raises(ValueError, match="bounded"):   # a slab: no x bounds
        ConvexPolyhedron(normals=[(0, 1, 0), (0, -1, 0), (0, 0, 1), (0, 0, -1)],
                         offsets=[1, 1, 1, 1])
    with pytest.raises(ValueError, match="bounded"):   # an open corner
        ConvexPolyhedron(normals=[(-1, 0, 0), (0, -1, 0), (0, 0, -1), (1, 0, 0)],
                         offsets=[0, 0, 0, 1])
    with pytest.raises(ValueError, match="no volume"):  # x <= -1 and x >= 1
        ConvexPolyhedron(normals=[(1, 0, 0), (-1, 0, 0), (0, 1, 0), (0, -1, 0),
                                  (0, 0, 1), (0, 0, -1)], offsets=[-1, -1, 1, 1, 1, 1])
    with pytest.raises(ValueError, match="zero"):
        ConvexPolyhedron(normals=[(0, 0, 0)] + [(1, 0, 0)] * 3, offsets=[1] * 4)


def _face_points(g):
    """(points just inside, points just outside) every bounding surface of ``g``."""
    if isinstance(g, ConvexPolyhedron):
        v = g.vertices()
        length = np.linalg.norm(g.normals, axis=1)
        inner, outer = [], []
        for n, d in zip(np.array(g.normals) / length[:, None], np.array(g.offsets) / length):
            on = v[np.abs(v @ n - d) < 1e-9]
            centre = on.mean(axis=0)            # the face's centre lies on the face
            inner.append(centre - EPS * n)
            outer.append(centre + EPS * n)
        return np.array(inner), np.array(outer)
    if isinstance(g, Box):
        c = np.asarray(g.lower_corner) + 0.5 * np.asarray(g.size)
        inner, outer = [], []
        for k in range(3):
            for sign in (-1, 1):
                p = c.copy()
                p[k] = c[k] + sign * 0.5 * g.size[k]
                inner.append(p - sign * EPS * UNIT_AXES[k])
                outer.append(p + sign * EPS * UNIT_AXES[k])
        return np.array(inner), np.array(outer)
    ax = g.axis
    length = g.height if isinstance(g, Cylinder) else g.thickness
    lo, _ = g.extent(ax)
    mid = np.array([0.5 * sum(g.extent(k)) for k in range(3)])
    inner, outer = [], []
    for z, sign in ((lo, -1), (lo + length, 1)):     # both ends, at the axis and near the rim
        for radial in (0.0, 0.45 * g.diameter):
            p = mid.copy()
            p[ax] = z
            p[(ax + 1) % 3] += radial
            inner.append(p - sign * EPS * UNIT_AXES[ax])
            outer.append(p + sign * EPS * UNIT_AXES[ax])
    for k in set(range(3)) - {ax}:                  # the mantle, in both lateral directions
        for sign in (-1, 1):
            p = mid.copy()
            p[k] += sign * 0.5 * g.diameter
            inner.append(p - sign * EPS * UNIT_AXES[k])
            outer.append(p + sign * EPS * UNIT_AXES[k])
    return np.array(inner), np.array(outer)


@pytest.mark.parametrize("g", EXAMPLES + [_cube_planes([0, 0, 0], [1, 2, 3])],
                         ids=lambda g: g.shape)
def test_contains_just_inside_and_just_outside_every_face(g):
    inner, outer = _face_points(g)
    assert g.contains(inner).all()
    assert not g.contains(outer).any()
    d_in, d_out = g.distance_to_boundary(inner), g.distance_to_boundary(outer)
    assert (d_in > 0).all() and (d_in < 2 * EPS).all()
    assert (d_out < 0).all()


def test_distance_to_boundary_of_box_cylinder_and_disc():
    b = Box(lower_corner=(0, 0, 0), size=(2, 4, 6))
    assert b.distance_to_boundary([[1, 2, 3], [0.5, 2, 3], [1, 2, 5.9]]) == pytest.approx(
        [1.0, 0.5, 0.1])
    c = Cylinder(base_centre=(0, 0, 0), diameter=4.0, height=10.0, axis=1)
    assert c.distance_to_boundary([[0, 5, 0], [1.5, 5, 0], [0, 0.25, 0]]) == pytest.approx(
        [2.0, 0.5, 0.25])
    d = EXAMPLES[4]
    assert d.distance_to_boundary([[0, 0, 0], [0.2, 0, 0], [0, 0, 0.9]]) == pytest.approx(
        [0.25, 0.05, 0.1])
    assert c.wall_gaps([[0, 5, 0]]).shape == (1, 3) and b.wall_gaps([[1, 1, 1]]).shape == (1, 6)


@pytest.mark.parametrize("g", EXAMPLES, ids=lambda g: g.shape)
def test_to_dict_round_trips_exactly(g):
    d = g.to_dict()
    back = geometry_from_dict(json.loads(json.dumps(d)))
    assert back == g and type(back) is type(g) and back.to_dict() == d
    assert SHAPES[d["shape"]] is type(g)


def test_from_dict_names_what_is_wrong():
    d = EXAMPLES[1].to_dict()
    with pytest.raises(ParseError, match="missing key 'shape'"):
        geometry_from_dict({k: v for k, v in d.items() if k != "shape"})
    with pytest.raises(ParseError, match="unknown shape 'sphere'"):
        geometry_from_dict({**d, "shape": "sphere"})
    with pytest.raises(ParseError, match="missing key 'height'"):
        geometry_from_dict({k: v for k, v in d.items() if k != "height"})
    with pytest.raises(ParseError, match="unknown key 'origin'"):
        geometry_from_dict({**d, "origin": [0, 0, 0]})
    with pytest.raises(ParseError, match="axis must be 0, 1 or 2"):
        geometry_from_dict({**d, "axis": 3})
    with pytest.raises(ParseError, match="diameter must be finite and positive"):
        geometry_from_dict({**d, "diameter": -1.0})
    with pytest.raises(ParseError, match="normals"):
        geometry_from_dict({"shape": "convex_polyhedron", "normals": [[1, 0]], "offsets": [1]})


def test_legacy_dicts_are_read_by_their_meaning():
    assert from_legacy_dict({"shape": "box", "size": [1, 2, 3], "origin": [0, 0, 0]}) == \
        Box(lower_corner=(0, 0, 0), size=(1, 2, 3))
    assert from_legacy_dict({"shape": "prism", "size": [1, 2, 3], "origin": [1, 1, 1]}) == \
        Box(lower_corner=(1, 1, 1), size=(1, 2, 3))
    assert from_legacy_dict({"shape": "cylinder", "size": [2, 3], "axis": 1,
                             "origin": [1, 0, 1]}) == \
        Cylinder(base_centre=(1, 0, 1), diameter=2, height=3, axis=1)
    # the old readers took a missing axis as z (cylinder) and x, load z (disc)
    assert from_legacy_dict({"shape": "cylinder", "size": [2, 3], "origin": [1, 1, 0]}).axis == 2
    disc = from_legacy_dict({"shape": "disc", "size": [2, 0.5], "origin": [0, 0, 0]})
    assert disc == Disc(centre=(0, 0, 0), diameter=2, thickness=0.5, axis=0, load_axis=2)
    with pytest.raises(ParseError, match="missing key 'origin'"):
        from_legacy_dict({"shape": "prism", "size": [1, 1, 1]})
    with pytest.raises(ParseError, match="unknown key 'colour'"):
        from_legacy_dict({"shape": "box", "size": [1, 1, 1], "origin": [0, 0, 0], "colour": 1})
    with pytest.raises(ParseError, match="unknown shape 'cone'"):
        from_legacy_dict({"shape": "cone"})
    with pytest.raises(ParseError, match="missing key 'shape'"):
        from_legacy_dict({})


def _bonded_grid():
    """A 5 x 5 x 5 grid of unit spacing with bonds between neighbours along x."""
    g = np.stack(np.meshgrid(*[np.arange(5.0)] * 3, indexing="ij"), -1).reshape(-1, 3)
    i = np.arange(len(g))
    i = i[g[:, 0] < 4]
    j = i + 25                                   # the neighbour at x + 1
    m = len(i)
    bonds = Bonds(i, j, np.ones(m), np.arange(1.0, m + 1), np.ones(m), np.ones(m),
                  np.ones(m, bool))
    sp = Specimen(Particles(g, np.full(len(g), 0.4), 2650.0, np.arange(len(g))), bonds,
                  Box(lower_corner=(-0.5, -0.5, -0.5), size=(5, 5, 5)), {"note": "grid"})
    return sp


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_cut_keeps_the_particles_inside_and_their_bonds(axis):
    sp = _bonded_grid()
    cyl = cut_geometry(sp.particles.pos, "cylinder", [3.0, 3.0], axis=axis)
    assert cyl.axis == axis and cyl.base_centre[axis] == pytest.approx(0.5)
    part = sp.cut(cyl)
    keep = cyl.contains(sp.particles.pos)
    assert len(part.particles) == keep.sum() == 9 * 3   # 3 x 3 (corners at 1.41 < 1.5), 3 layers
    assert np.array_equal(part.particles.pos, sp.particles.pos[keep])
    assert np.array_equal(part.particles.cluster, sp.particles.cluster[keep])
    # every bond between two kept particles survives, renumbered, with its own values
    old = np.nonzero(keep)[0]
    b = part.bonds
    both = keep[sp.bonds.i] & keep[sp.bonds.j]
    assert len(b) == both.sum() > 0
    assert np.array_equal(old[b.i], sp.bonds.i[both]) and np.array_equal(old[b.j],
                                                                          sp.bonds.j[both])
    assert np.array_equal(b.stiffness, sp.bonds.stiffness[both])
    assert part.geometry == cyl and part.info == sp.info and part.info is not sp.info


def test_cut_prism_is_centred_and_refuses_what_does_not_fit():
    from geodem.errors import SceneError
    sp = _bonded_grid()
    box = cut_geometry(sp.particles.pos, "prism", [2.0, 2.0, 4.0])
    assert box.lower_corner == (1.0, 1.0, 0.0) and box.size == (2.0, 2.0, 4.0)
    assert len(sp.cut(box).particles) == 3 * 3 * 5
    with pytest.raises(SceneError, match="specimen.cut_size"):
        cut_geometry(sp.particles.pos, "prism", [5.0, 1.0, 1.0])


@pytest.mark.parametrize("axis", [0, 1, 2])
def test_to_disc_turns_any_cylinder_onto_x(axis):
    sp = _bonded_grid()
    cyl = cut_geometry(sp.particles.pos, "disc", [3.0, 1.0], axis=axis)
    part = sp.cut(cyl)
    turned, disc = to_disc(part.particles, cyl)
    assert (disc.axis, disc.load_axis, disc.centre) == (0, 2, (0.0, 0.0, 0.0))
    assert disc.contains(turned.pos).all()
    # distances between particles are kept (a proper rotation and a shift)
    p, q = part.particles.pos, turned.pos
    assert np.allclose(np.linalg.norm(p - p[0], axis=1), np.linalg.norm(q - q[0], axis=1))
    assert np.allclose(q[:, 0], p[:, axis] - p[:, axis].mean())


def test_lattice_sites_fill_box_and_cylinder():
    for dom in (Box(lower_corner=(0, 0, 0), size=(1, 2, 3)),
                Cylinder(base_centre=(0, 0, 0), diameter=2, height=3, axis=0)):
        sites, h = lattice_sites(dom, 200)
        assert len(sites) >= 200 and h > 0
        assert (dom.distance_to_boundary(sites) >= 0.5 * h - 1e-12).all()
    with pytest.raises(TypeError, match="disc"):
        lattice_sites(EXAMPLES[4], 10)


def test_a_bonded_source_is_cut_with_its_bonds(tmp_path):
    # A cut of a bonded source keeps the source's network among the kept
    # particles (before, the cut of a bonded source was silently ignored).
    from geodem.construct.lattice import lattice_specimen
    from geodem.construct.specimen import build_specimen
    from geodem.scene.schema import scene_from_dict
    src = lattice_specimen((4, 4, 4))
    src.save(tmp_path / "src.npz")
    scene = scene_from_dict({"material": {"preset": "granite"},
                             "specimen": {"source": str(tmp_path / "src.npz"), "shape": "prism",
                                          "cut": True, "cut_size": ["5 mm", "5 mm", "5 mm"]}})
    sp = build_specimen(scene)
    box = cut_geometry(src.particles.pos, "prism", [5e-3] * 3)
    keep = box.contains(src.particles.pos)
    assert sp.geometry == box and 0 < len(sp.particles) == keep.sum() < len(keep)
    old = np.nonzero(keep)[0]
    both = keep[src.bonds.i] & keep[src.bonds.j]
    assert len(sp.bonds) == both.sum() > 0
    assert set(zip(old[sp.bonds.i], old[sp.bonds.j])) == \
        set(zip(src.bonds.i[both], src.bonds.j[both]))
