"""Mohr-Coulomb failure envelopes from peak strengths at several confinements.

With compression positive, the Mohr-Coulomb criterion in principal stresses
is the line ``sigma_1 = sigma_c + q sigma_3`` with ``q = (1 + sin phi) /
(1 - sin phi)`` and ``sigma_c = 2 c sqrt(q)`` (``c`` the cohesion, ``phi``
the friction angle). The paper's Table 1 (section 3.2.2) gives the friction
angle between neighbouring confinements; :func:`mohr_coulomb` gives it for
every such pair and for a least-squares line over all of them.
"""
import math

import numpy as np


def from_line(intercept, slope):
    """(phi in degrees, cohesion) of the line ``sigma_1 = intercept + slope sigma_3``;
    (None, None) where ``slope < 1`` (no friction angle: strength falling with confinement)."""
    if not (math.isfinite(slope) and slope >= 1.0):
        return None, None
    phi = math.degrees(math.asin((slope - 1.0) / (slope + 1.0)))
    return phi, float(intercept / (2.0 * math.sqrt(slope)))


def mohr_coulomb(sigma_3, sigma_1):
    """Friction angle and cohesion of peak strengths ``sigma_1`` at confinements ``sigma_3``.

    Parameters
    ----------
    sigma_3, sigma_1 : sequences of float
        Confining stress and axial stress at failure [Pa], compression
        positive; at least two distinct confinements.

    Returns
    -------
    dict
        ``pairs``: for each pair of neighbouring confinements (sorted), a
        dict with ``sigma_3_lo_Pa``, ``sigma_3_hi_Pa``, ``slope`` (``q``),
        ``friction_angle_deg`` and ``cohesion_Pa`` (None where the slope is
        below 1); ``fit``: the same for a least-squares line through all
        points, with its ``intercept_Pa`` (the line's ``sigma_c``) and
        ``r_squared``. Several values at one confinement (seeds) enter the
        pairs by their mean and the fit one by one.

    Raises
    ------
    ValueError
        On arrays of different lengths, non-finite values or fewer than two
        distinct confinements.
    """
    s3 = np.asarray(sigma_3, float)
    s1 = np.asarray(sigma_1, float)
    if s3.shape != s1.shape or s3.ndim != 1:
        raise ValueError(f"sigma_3 and sigma_1 must be 1-d of one length (got {s3.shape}, "
                         f"{s1.shape})")
    if not (np.isfinite(s3).all() and np.isfinite(s1).all()):
        raise ValueError("sigma_3 and sigma_1 must be finite")
    if (s3 < 0).any() or (s1 <= s3).any():
        raise ValueError("compression is positive: sigma_3 >= 0 and sigma_1 > sigma_3 at "
                         "failure are needed")
    levels = np.unique(s3)
    if len(levels) < 2:
        raise ValueError(f"a failure envelope needs at least two confinements (got "
                         f"{levels.tolist()})")
    means = np.array([s1[s3 == v].mean() for v in levels])
    pairs = []
    for k in range(len(levels) - 1):
        q = (means[k + 1] - means[k]) / (levels[k + 1] - levels[k])
        phi, c = from_line(means[k] - q * levels[k], q)
        pairs.append({"sigma_3_lo_Pa": float(levels[k]), "sigma_3_hi_Pa": float(levels[k + 1]),
                      "slope": float(q), "friction_angle_deg": phi, "cohesion_Pa": c})
    q, a = np.polyfit(s3, s1, 1)
    resid = s1 - (a + q * s3)
    total = float(((s1 - s1.mean()) ** 2).sum())
    phi, c = from_line(float(a), float(q))
    fit = {"slope": float(q), "intercept_Pa": float(a), "friction_angle_deg": phi,
           "cohesion_Pa": c,
           "r_squared": 1.0 - float((resid ** 2).sum()) / total if total > 0 else 1.0}
    return {"pairs": pairs, "fit": fit}
