"""The bonded specimen (geodem/specimen.py): its npz file, its checks, its geometry."""
import json

import numpy as np
import pytest

from geodem.errors import ParseError
from geodem.geometry import Box
from geodem.specimen import Bonds, Particles, Specimen


def test_specimen_npz_round_trip_is_lossless(tmp_path):
    rng = np.random.default_rng(0)
    n, m = 50, 120
    p = Particles(rng.random((n, 3)), rng.random(n) + 0.1, 2650.0,
                  rng.integers(-1, 5, n).astype(np.int32))
    i = rng.integers(0, n, m)
    j = (i + rng.integers(1, n, m)) % n        # never a particle with itself
    b = Bonds(i, j, rng.random(m) + 0.1, rng.random(m) * 1e9 + 1.0, rng.random(m) + 0.1,
              rng.random(m) + 0.1, rng.random(m) > 0.5)
    sp = Specimen(p, b, Box(lower_corner=(0, 0, 0), size=(1.0, 2.0, 3.0)),
                  {"seed": 4, "note": "x"})
    path = tmp_path / "s.npz"
    sp.save(path)
    q = Specimen.load(path)
    for name in ("pos", "radius", "cluster"):
        a, c = getattr(sp.particles, name), getattr(q.particles, name)
        assert a.dtype == c.dtype and np.array_equal(a, c)
    assert q.particles.density == sp.particles.density
    for name in ("i", "j", "rest_length", "stiffness", "f_tension", "f_compression", "breakable"):
        a, c = getattr(sp.bonds, name), getattr(q.bonds, name)
        assert a.dtype == c.dtype and np.array_equal(a, c)
    assert q.geometry == sp.geometry and q.info == sp.info


def test_load_rejects_other_files(tmp_path):
    bad = tmp_path / "x.npz"
    np.savez(bad, a=np.zeros(3))
    with pytest.raises(ParseError):
        Specimen.load(bad)
    txt = tmp_path / "y.npz"
    txt.write_text("hello")
    with pytest.raises(ParseError):
        Specimen.load(txt)


def test_inconsistent_arrays_are_rejected():
    with pytest.raises(ValueError, match="differ in length"):
        Particles(np.zeros((3, 3)), np.ones(2), 1.0)
    with pytest.raises(ValueError, match="rest_length"):
        Bonds([0], [1], [1.0, 2.0], [1.0], [1.0], [1.0], [True])


def test_wall_gaps_read_specimen_geometries():
    # `geodem info` on a bonded specimen measured its walls from the
    # packing's shapes only and failed on a prism or disc.
    from geodem.construct.statistics import packing_statistics
    from geodem.construct.lattice import disc_specimen, lattice_specimen
    for sp in (lattice_specimen((3, 3, 6), 1e-3, 0.005, 1), disc_specimen()):
        g = sp.geometry
        gaps = g.wall_gaps(sp.particles.pos)
        assert gaps.shape[1] == (6 if g.shape == "box" else 3)
        assert (gaps > 0).all(), g.shape
        st = packing_statistics(sp.particles.pos, sp.particles.radius, g, 1e9)
        assert 0.0 < st["porosity"] < 1.0 and g.volume() > 0


def test_a_specimen_needs_a_geometry_object():
    with pytest.raises(TypeError, match="geometry"):
        Specimen(Particles(np.zeros((1, 3)), np.ones(1), 1.0), Bonds.empty(),
                 {"shape": "box", "size": [1, 1, 1], "origin": [0, 0, 0]})


def _save_format_1(path, geometry):
    """A specimen file as written before the geometry classes (format 1)."""
    # a point inside all three shapes of the test below
    p, b = Particles(np.array([[0.15, 0.25, 0.35]]), np.full(1, 0.05), 2650.0), Bonds.empty()
    np.savez_compressed(
        path, format_version=1, pos=p.pos, radius=p.radius, density=p.density,
        cluster=p.cluster, bond_i=b.i, bond_j=b.j, bond_rest_length=b.rest_length,
        bond_stiffness=b.stiffness, bond_f_tension=b.f_tension,
        bond_f_compression=b.f_compression, bond_breakable=b.breakable,
        geometry=json.dumps(geometry), info=json.dumps({}))


def test_format_1_files_still_load(tmp_path):
    from geodem.geometry import Cylinder, Disc
    cases = [({"shape": "prism", "size": [1.0, 2.0, 3.0], "origin": [0.1, 0.2, 0.3]},
              Box(lower_corner=(0.1, 0.2, 0.3), size=(1.0, 2.0, 3.0))),
             ({"shape": "cylinder", "size": [1.0, 2.0], "axis": 2, "origin": [0.5, 0.5, 0.0]},
              Cylinder(base_centre=(0.5, 0.5, 0.0), diameter=1.0, height=2.0, axis=2)),
             ({"shape": "disc", "size": [1.0, 0.4], "axis": 0, "load_axis": 2,
               "origin": [0.0, 0.0, 0.0]},
              Disc(centre=(0.0, 0.0, 0.0), diameter=1.0, thickness=0.4, axis=0, load_axis=2))]
    for k, (old, new) in enumerate(cases):
        _save_format_1(tmp_path / f"{k}.npz", old)
        assert Specimen.load(tmp_path / f"{k}.npz").geometry == new
    _save_format_1(tmp_path / "bad.npz", {"shape": "prism", "size": [1, 1, 1]})
    with pytest.raises(ParseError, match="bad.npz.*missing key 'origin'"):
        Specimen.load(tmp_path / "bad.npz")


def test_a_damaged_geometry_is_a_parse_error(tmp_path):
    sp = Specimen(Particles(np.zeros((1, 3)), np.ones(1), 1.0), Bonds.empty(),
                  Box(lower_corner=(0, 0, 0), size=(1, 1, 1)))
    sp.save(tmp_path / "s.npz")
    with np.load(tmp_path / "s.npz") as d:
        arrays = {k: d[k] for k in d.files}
    arrays["geometry"] = json.dumps({"shape": "box", "size": [1, 1, 1]})
    np.savez(tmp_path / "t.npz", **arrays)
    with pytest.raises(ParseError, match="t.npz.*missing key 'lower_corner'"):
        Specimen.load(tmp_path / "t.npz")


def test_the_failure_figure_leaves_out_far_fragments_and_counts_them(tmp_path):
    """The main job's failure.png spanned 50 mm for a 10 mm specimen (ejected fragments)."""
    from geodem.report.figures import plot_failure
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 0.01, (200, 3))
    before = (pos.min(axis=0), pos.max(axis=0))
    pos[7] = [0.05, 0.0, 0.0]                    # thrown 40 mm off
    n_out = plot_failure(tmp_path / "f.png", pos, np.full(200, 2e-4), np.zeros(200),
                         bounds=before)
    assert n_out == 1 and (tmp_path / "f.png").stat().st_size > 0
    assert plot_failure(tmp_path / "g.png", pos, np.full(200, 2e-4), np.zeros(200)) == 0


def test_a_slab_draws_particles_to_scale_with_few_ticks():
    """failure.png's and stone.png's slabs drew markers sized in points (not to scale), and
    a narrow slab's ticks overlapped: circles now take the particles' own diameters in
    data units, and each axis keeps at most six ticks."""
    from geodem.report.style import pyplot, section_circles
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(3, 6))
    x, y, r = np.array([0.0, 3.0, 9.0]), np.array([0.0, 10.0, 20.0]), np.array([0.5, 1.0, 2.0])
    coll = section_circles(ax, x, y, r, np.array([0.0, 0.5, 1.0]), "viridis", 0.0, 1.0)
    fig.canvas.draw()
    # the collection's widths are the diameters in data units, whatever the figure size
    np.testing.assert_allclose(coll.get_widths(), 2.0 * r)
    assert ax.get_xlim() == (-0.5, 11.0) and ax.get_ylim() == (-0.5, 22.0)
    for axis in (ax.xaxis, ax.yaxis):
        inside = [t for t in axis.get_majorticklocs()
                  if axis.get_view_interval()[0] <= t <= axis.get_view_interval()[1]]
        assert len(inside) <= 6
    plt.close(fig)
