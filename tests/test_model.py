import numpy as np
import pytest

from geodem.errors import ParseError
from geodem.model import Bonds, Particles, Specimen


def test_specimen_npz_round_trip_is_lossless(tmp_path):
    rng = np.random.default_rng(0)
    n, m = 50, 120
    p = Particles(rng.random((n, 3)), rng.random(n) + 0.1, 2650.0,
                  rng.integers(-1, 5, n).astype(np.int32))
    i = rng.integers(0, n, m)
    j = (i + rng.integers(1, n, m)) % n        # never a particle with itself
    b = Bonds(i, j, rng.random(m) + 0.1, rng.random(m) * 1e9 + 1.0, rng.random(m) + 0.1,
              rng.random(m) + 0.1, rng.random(m) > 0.5)
    sp = Specimen(p, b, {"shape": "box", "size": [1.0, 2.0, 3.0], "origin": [0, 0, 0]},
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
    from geodem.analysis.packing import packing_statistics
    from geodem.construct.lattice import disc_specimen, lattice_specimen
    from geodem.geometry import domain_volume, wall_gaps
    for sp in (lattice_specimen((3, 3, 6), 1e-3, 0.005, 1), disc_specimen()):
        g = sp.geometry
        gaps = wall_gaps(g, sp.particles.pos)
        assert gaps.shape[1] == (6 if g["shape"] == "prism" else 3)
        assert (gaps > 0).all(), g["shape"]
        st = packing_statistics(sp.particles.pos, sp.particles.radius, g, 1e9)
        assert 0.0 < st["porosity"] < 1.0 and domain_volume(g) > 0
