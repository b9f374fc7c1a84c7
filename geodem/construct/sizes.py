"""Particle size distributions (radii relative to the mean radius r0)."""
import numpy as np


def eq9(s, a):
    """Eq. 9 of the paper: ``r/r0 = 1 + 4a(s - 0.5)(1 - |s - 0.5|)``.

    Parameters
    ----------
    s : array_like
        Uniform samples in [0, 1].
    a : float
        Half width, 0 <= a < 0.5: radii span [r0 (1 - a), r0 (1 + a)], with more
        particles near the ends than near r0.
    """
    s = np.asarray(s, float)
    return 1.0 + 4.0 * a * (s - 0.5) * (1.0 - np.abs(s - 0.5))


def relative_radii(n, distribution, half_width, table, rng):
    """Draw ``n`` radii relative to r0.

    Parameters
    ----------
    n : int
    distribution : {"eq9", "uniform", "table"}
    half_width : float
        a of Eq. 9, or the half width of the uniform distribution on
        [1 - a, 1 + a].
    table : sequence of (radius/r0, fraction)
        For "table": discrete radii drawn with the given number fractions.
    rng : numpy.random.Generator
    """
    if distribution == "eq9":
        return eq9(rng.random(n), half_width)
    if distribution == "uniform":
        return 1.0 + half_width * (2.0 * rng.random(n) - 1.0)
    if distribution == "table":
        radii = np.array([row[0] for row in table], float)
        frac = np.array([row[1] for row in table], float)
        return rng.choice(radii, size=n, p=frac / frac.sum())
    raise ValueError(f"unknown distribution {distribution!r}")
