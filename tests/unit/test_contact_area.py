"""Contact area on a platen (geodem.analysis.contact_area) against closed forms."""
import math

import numpy as np
import pytest

from geodem.analysis.contact_area import contact_polygon, platen_contact_area


@pytest.mark.parametrize("n", [1, 2, 5])
def test_a_square_grid_of_equal_spheres_gives_the_rounded_square(n):
    """n x n spheres of radius r at spacing 2r touching a platen: the hull of their
    discs is a square of side L = 2r(n-1) with rounded corners, L^2 + 4 L r + pi r^2.
    The circumscribed polygon is never smaller, and within (K/pi) tan(pi/K) - 1."""
    r = 1.5e-3
    g = np.arange(n) * 2 * r
    xy = np.array([(x, y) for x in g for y in g])
    pos = np.column_stack([xy, np.full(len(xy), r)])     # resting on the plane z = 0
    L = 2 * r * (n - 1)
    exact = L * L + 4 * L * r + math.pi * r * r
    for corners, tol in ((64, 64 / math.pi * math.tan(math.pi / 64) - 1), (4096, 1e-6)):
        _, area = platen_contact_area(pos, np.full(len(pos), r), np.ones(len(pos), bool),
                                      (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), corners)
        assert exact * (1 - 1e-12) <= area <= exact * (1 + tol) * (1 + 1e-9)


def test_only_touching_particles_count_and_none_gives_zero():
    r = 1e-3
    pos = np.array([[0.0, 0.0, r], [10 * r, 0.0, r]])
    _, one = platen_contact_area(pos, [r, r], [True, False], (0, 0, 0), (0, 0, 1), 4096)
    assert one == pytest.approx(math.pi * r * r, rel=1e-6)
    assert platen_contact_area(pos, [r, r], [False, False], (0, 0, 0), (0, 0, 1)) == \
        (None, 0.0)
    with pytest.raises(ValueError, match="one radius per centre"):
        contact_polygon(np.zeros((2, 2)), [r])


def test_the_platen_may_face_any_way():
    """The same grid on a platen with normal (1, 1, 0)/sqrt(2): the same area."""
    r = 1e-3
    n = np.array([1.0, 1.0, 0.0]) / math.sqrt(2)
    t = np.array([1.0, -1.0, 0.0]) / math.sqrt(2)
    z = np.array([0.0, 0.0, 1.0])
    pos = np.array([a * 2 * r * t + b * 2 * r * z + r * n for a in range(3) for b in range(3)])
    _, area = platen_contact_area(pos, np.full(9, r), np.ones(9, bool), (0, 0, 0), n, 4096)
    L = 4 * r
    assert area == pytest.approx(L * L + 4 * L * r + math.pi * r * r, rel=1e-6)


def test_inconsistent_input_is_refused():
    pos = np.zeros((3, 3))
    with pytest.raises(ValueError, match="each of the 3 particles"):
        platen_contact_area(pos, 1e-3, [True, False], (0, 0, 0), (0, 0, 1))
    with pytest.raises(ValueError, match="positive"):
        platen_contact_area(pos, -1e-3, [True] * 3, (0, 0, 0), (0, 0, 1))
    with pytest.raises(ValueError, match="normal"):
        platen_contact_area(pos, 1e-3, [True] * 3, (0, 0, 0), (0, 0, 0))
    _, area = platen_contact_area(pos, 1e-3, [True] * 3, (0, 0, 0), (0, 0, 1), 4096)
    assert area == pytest.approx(math.pi * 1e-6, rel=1e-6)     # a scalar radius
