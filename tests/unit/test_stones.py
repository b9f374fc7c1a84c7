"""Ballast stone shapes (geodem.construct.stones): tangent planes on ellipsoids."""
import numpy as np
import pytest

from geodem.construct.stones import ellipsoid_stone


def test_unperturbed_planes_give_the_ellipsoids_box():
    """No variation and no moves, one set: the six tangent planes at the axis points
    bound the box 2a x 2b x 2c, with its closed-form measures."""
    st = ellipsoid_stone(0.025, aspect=(0.8, 0.5), variation=0.0, surface_move=0.0,
                         normal_move=0.0, sets=1)
    a, b, c = st.semi_axes
    assert (a, b, c) == pytest.approx((0.025, 0.02, 0.0125))
    m = st.measures()
    assert m["volume_m3"] == pytest.approx(8 * a * b * c, rel=1e-12)
    assert m["faces"] == 6
    assert m["elongation"] == pytest.approx(b / a) and m["flatness"] == pytest.approx(c / b)
    area = 8 * (a * b + b * c + a * c)
    assert m["sphericity"] == pytest.approx(np.pi ** (1 / 3) * (6 * 8 * a * b * c) ** (2 / 3)
                                            / area)


@pytest.mark.parametrize("seed", range(6))
def test_the_tangent_points_lie_on_the_stones_faces(seed):
    """Moved along the surface only (normal_move = 0), every plane is tangent to the
    ellipsoid, which lies inside all of them: each moved point is on its own plane and
    inside every other one, i.e. on the stone's face; the whole ellipsoid is inside."""
    st = ellipsoid_stone(0.025, normal_move=0.0, seed=seed)
    gaps = st.polyhedron.wall_gaps(st.points)          # (K points, K planes)
    tol = 1e-9 * 0.025
    assert np.abs(np.diag(gaps)).max() < tol and gaps.min() > -tol
    rng = np.random.default_rng(seed)
    u = rng.normal(size=(500, 3))
    semi = np.array(st.semi_axes)
    surface = u / np.sqrt(((u / semi) ** 2).sum(axis=1))[:, None]
    assert st.polyhedron.contains(surface * (1 - 1e-9)).all()


@pytest.mark.parametrize("seed", range(6))
def test_a_stone_holds_nothing_outside_its_planes(seed):
    """With the default moves: every plane passes through its moved point, the stone's
    vertices satisfy every plane, and points of its box are inside exactly where the
    hull of its vertices says so; 6-12 faces, shape measures within their ranges."""
    st = ellipsoid_stone(0.025, seed=seed)
    poly = st.polyhedron
    assert np.abs(np.diag(poly.wall_gaps(st.points))).max() < 1e-9 * 0.025
    v = poly.vertices()
    assert poly.wall_gaps(v).min() > -1e-9 * 0.025
    m = st.measures()
    assert 6 <= m["faces"] <= 12 and 0 < m["sphericity"] <= 1
    assert 0 < m["flatness"] <= 1 and 0 < m["elongation"] <= 1
    rng = np.random.default_rng(seed)
    pts = rng.uniform(v.min(axis=0) * 1.1, v.max(axis=0) * 1.1, (2000, 3))
    inside = poly.contains(pts)
    assert 0 < inside.sum() < len(pts)
    from scipy.spatial import Delaunay
    hull = Delaunay(v).find_simplex(pts) >= 0         # from the vertices, not the planes
    assert (inside == hull).mean() > 0.999
    assert m["volume_m3"] == pytest.approx(poly.volume(), rel=1e-9)


def test_bad_bounds_are_named():
    with pytest.raises(ValueError, match="normal_move"):
        ellipsoid_stone(0.025, normal_move=0.7)
    with pytest.raises(ValueError, match="surface_move"):
        ellipsoid_stone(0.025, surface_move=-0.1)
    with pytest.raises(ValueError, match="aspect"):
        ellipsoid_stone(0.025, aspect=(1.2, 0.5))


def test_a_stone_cut_from_a_bonded_packing_holds_the_chosen_particles():
    """Scaled to hold exactly N centres inside its planes, with their bonds and clusters;
    too large a stone for the packing is refused."""
    from geodem.construct.lattice import lattice_specimen
    from geodem.construct.stones import stone_from_packing
    sp = lattice_specimen((6, 6, 6), jitter=0.01, cluster_every=3)
    st = ellipsoid_stone(1.0, seed=3)
    stone, shape = stone_from_packing(sp, st, 120)
    assert len(stone.particles) == 120
    inside = shape.polyhedron.contains(sp.particles.pos)
    assert inside.sum() == 120
    assert np.allclose(np.sort(stone.particles.pos, axis=0),
                       np.sort(sp.particles.pos[inside], axis=0))
    kept = inside[sp.bonds.i] & inside[sp.bonds.j]
    assert len(stone.bonds) == kept.sum() > 0
    assert sorted(stone.particles.cluster.tolist()) == \
        sorted(sp.particles.cluster[inside].tolist())
    with pytest.raises(ValueError, match="too small"):
        stone_from_packing(sp, st, 800)


def test_the_stone_figure_is_written(tmp_path):
    from geodem.construct.lattice import lattice_specimen
    from geodem.construct.stones import stone_from_packing
    from geodem.report.stones import stone_figure
    stone, _ = stone_from_packing(lattice_specimen((5, 5, 5), jitter=0.01),
                                  ellipsoid_stone(1.0, seed=1), 60)
    stone_figure(stone, tmp_path / "stone.png")
    assert (tmp_path / "stone.png").stat().st_size > 10_000


def test_stone_arguments_are_checked_by_name():
    for kw, word in ((dict(sets=1.7), "sets"), (dict(aspect=(0.8,)), "aspect"),
                     (dict(aspect=0.8), "aspect")):
        with pytest.raises(ValueError, match=word):
            ellipsoid_stone(0.025, **kw)
    with pytest.raises(ValueError, match="size"):
        ellipsoid_stone(float("inf"))
    a, b, c = ellipsoid_stone(0.025, aspect=(0.5, 0.9), seed=1).semi_axes
    assert a >= b >= c
    from geodem.construct.lattice import lattice_specimen
    from geodem.construct.stones import stone_from_packing
    with pytest.raises(ValueError, match="n_particles"):
        stone_from_packing(lattice_specimen((4, 4, 4)), ellipsoid_stone(1.0), 2.7)
