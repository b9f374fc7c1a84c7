"""Weibull statistics of strengths (the paper's Eq. 11, section 4.2).

The survival probability of the k-th smallest of M strengths is ``P_s = 1 -
k / (M + 1)`` (Eq. 11). A two-parameter Weibull law ``P_s = exp(-(sigma /
sigma_0)^m)`` is a straight line ``ln ln(1/P_s) = m ln sigma - m ln
sigma_0``: :func:`weibull_least_squares` fits it as the paper does,
:func:`weibull_max_likelihood` estimates the same two parameters by maximum
likelihood with asymptotic confidence intervals (less biased for the 20
stones of a series). ``sigma_0`` is the stress at 37 % (``1/e``) survival.
"""
import math

import numpy as np


def _strengths(values):
    x = np.asarray(values, float).ravel()
    if len(x) < 2:
        raise ValueError(f"a Weibull fit needs at least two values (got {len(x)})")
    if not (np.isfinite(x).all() and (x > 0).all()):
        raise ValueError("Weibull strengths must be finite and positive")
    if np.ptp(x) == 0:
        raise ValueError("all values are equal (nearly): no Weibull spread to fit")
    return x


def survival_probabilities(values):
    """(sorted values, ``P_s``) by Eq. 11: the k-th smallest survives with ``1 - k/(M+1)``."""
    x = np.sort(_strengths(values))
    k = np.arange(1, len(x) + 1)
    return x, 1.0 - k / (len(x) + 1.0)


def weibull_least_squares(values):
    """Least-squares line of ``ln ln(1/P_s)`` against ``ln sigma`` (the paper's Fig. 8b).

    Returns
    -------
    dict
        ``modulus`` (m), ``sigma_0`` (the stress at 37 % survival, in the
        values' unit), ``r_squared``, ``n``.
    """
    x, ps = survival_probabilities(values)
    lx, ly = np.log(x), np.log(np.log(1.0 / ps))
    m, b = np.polyfit(lx, ly, 1)
    resid = ly - (m * lx + b)
    r2 = 1.0 - float((resid ** 2).sum()) / float(((ly - ly.mean()) ** 2).sum())
    return {"modulus": float(m), "sigma_0": float(math.exp(-b / m)), "r_squared": r2,
            "n": int(len(x))}


def _ml_modulus(lx):
    """m solving the likelihood equation ``sum(x^m ln x)/sum(x^m) - 1/m - mean(ln x) = 0``."""
    from scipy.optimize import brentq
    lx = lx - lx.mean()       # the equation is invariant to a scale: better conditioned

    def g(m):
        w = np.exp(m * (lx - lx.max()))
        return float((w * lx).sum() / w.sum()) - 1.0 / m

    lo, hi = 1e-3, 1.0
    while g(hi) < 0.0:
        hi *= 2.0
        if hi > 1e4:
            raise ValueError("no Weibull modulus below 1e4: all values are equal (nearly)")
    return brentq(g, lo, hi, xtol=1e-14, rtol=1e-14)


def weibull_max_likelihood(values, confidence=0.95):
    """Maximum-likelihood Weibull modulus and scale, with confidence intervals.

    The intervals are the asymptotic normal ones of the logarithms of the
    maximum-likelihood estimates (so that both stay positive for a few
    values), from the Fisher information of the two-parameter law:
    ``var(ln m) = 0.608 / n`` and ``var(ln sigma_0) = 1.109 / (n m^2)``
    (Cohen 1965; the constants are ``6 / pi^2`` and ``1 + 6 (1 - gamma)^2 /
    pi^2``). For the 20 values of a series they are approximate.

    Returns
    -------
    dict
        ``modulus``, ``sigma_0``, ``modulus_ci``, ``sigma_0_ci`` ([lo, hi]),
        ``confidence``, ``n``.
    """
    from scipy.stats import norm
    x = _strengths(values)
    n = len(x)
    lx = np.log(x)
    m = _ml_modulus(lx)
    s0 = float(np.exp(lx.max()) * np.mean(np.exp(m * (lx - lx.max()))) ** (1.0 / m))
    z = float(norm.ppf(0.5 + 0.5 * confidence))
    euler = 0.5772156649015329
    if not 0.0 < confidence < 1.0:
        raise ValueError(f"confidence must lie between 0 and 1 (got {confidence})")
    sd_m = math.sqrt(6.0 / math.pi ** 2 / n)
    sd_s = math.sqrt((1.0 + 6.0 * (1.0 - euler) ** 2 / math.pi ** 2) / n) / m
    return {"modulus": float(m), "sigma_0": s0,
            "modulus_ci": [float(m * math.exp(-z * sd_m)), float(m * math.exp(z * sd_m))],
            "sigma_0_ci": [s0 * math.exp(-z * sd_s), s0 * math.exp(z * sd_s)],
            "confidence": float(confidence), "n": int(n)}
