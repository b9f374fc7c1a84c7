import numpy as np
import pytest

from geodem.construct.sizes import eq9, relative_radii


def test_eq9_endpoints_and_symmetry():
    a = 0.25
    assert eq9(0.0, a) == pytest.approx(1 - a)
    assert eq9(1.0, a) == pytest.approx(1 + a)
    assert eq9(0.5, a) == pytest.approx(1.0)
    s = np.linspace(0, 1, 101)
    assert np.allclose(eq9(s, a) - 1, -(eq9(1 - s, a) - 1))
    assert np.all(np.diff(eq9(s, a)) > 0)  # monotone: a valid inverse CDF


def test_eq9_statistics():
    rng = np.random.default_rng(1)
    a = 0.25
    r = relative_radii(200_000, "eq9", a, (), rng)
    assert r.min() >= 1 - a and r.max() <= 1 + a
    assert r.mean() == pytest.approx(1.0, abs=2e-3)
    # density of x = r - 1: ds/dx = 1 / (4a (1 - 2|s - 0.5|)), larger at the ends
    hist, edges = np.histogram(r, bins=10, range=(1 - a, 1 + a))
    assert hist[0] > 1.5 * hist[4] and hist[-1] > 1.5 * hist[5]
    # exact variance: E[(4a u (1-|u|))^2] over u ~ U(-0.5, 0.5) = 16 a^2 * 0.0125 * ... check
    u = np.linspace(-0.5, 0.5, 2_000_001)
    var = np.mean((4 * a * u * (1 - np.abs(u))) ** 2)
    assert r.var() == pytest.approx(var, rel=0.01)


def test_uniform_and_table():
    rng = np.random.default_rng(2)
    r = relative_radii(100_000, "uniform", 0.2, (), rng)
    assert r.min() >= 0.8 and r.max() <= 1.2
    assert r.var() == pytest.approx(0.4 ** 2 / 12, rel=0.02)
    t = relative_radii(100_000, "table", 0, ((0.8, 1.0), (1.2, 3.0)), rng)
    assert set(np.unique(t)) == {0.8, 1.2}
    assert np.mean(t == 1.2) == pytest.approx(0.75, abs=0.01)
