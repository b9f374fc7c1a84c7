"""The bond network of the rock model: Eq. 2 (stiffness), Eq. 5 (rest length), Eq. 6 (strength).

Bonds join the pairs that overlap at t = 0 (optionally those whose gap is
below ``tolerance * r_ij``). A bond is a normal-only spring between the
centres; it carries tension and compression until Eq. 6 (weakened by Eq. 7/8
in the solver) is exceeded, and then the pair becomes a repulsive contact.
:func:`scatter_strengths` is the option of Weibull-scattered strengths
(``bonds.strength_weibull_modulus``, docs/model_options.md).
"""
import math

import numpy as np

from ..specimen import Bonds
from ..runtime.laws import bond_area, contact_stiffness


def bonded_pairs(pos, radius, tolerance=0.0):
    """Pairs (i < j) with ``|x_i - x_j| < r_i + r_j + tolerance * r_ij``.

    Parameters
    ----------
    pos : (N, 3) array
    radius : (N,) array
    tolerance : float
        Largest bonded gap over the mean pair radius ``r_ij = (r_i + r_j)/2``;
        0 bonds only overlapping pairs (strictly, touching pairs are not bonded).

    Returns
    -------
    i, j : (M,) int32, sorted by (i, j) so that the network is deterministic.
    """
    from scipy.spatial import cKDTree

    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    if len(radius) < 2:
        return np.zeros(0, np.int32), np.zeros(0, np.int32)
    cut = 2.0 * radius.max() * (1.0 + 0.5 * tolerance)
    pairs = cKDTree(pos).query_pairs(cut, output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, np.int32), np.zeros(0, np.int32)
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(pos[j] - pos[i], axis=1)
    rs = radius[i] + radius[j]
    keep = d < rs * (1.0 + 0.5 * tolerance)
    i, j = i[keep], j[keep]
    order = np.lexsort((j, i))
    return i[order].astype(np.int32), j[order].astype(np.int32)


def make_bonds(pos, radius, youngs_modulus, tensile_strength, compressive_strength,
               rest_length="IL0", tolerance=0.0, cluster=None, cluster_stiffness_factor=5.0,
               cluster_breakable=False, pairs=None):
    """Build the bonds of a packing.

    Parameters
    ----------
    pos, radius : arrays
        Particles at t = 0.
    youngs_modulus : float
        E of Eq. 2: ``k_ij = pi/2 E r_ij``.
    tensile_strength, compressive_strength : float
        R_mT and R_mC of Eq. 6: ``F_max = R_m pi r_ij^2``.
    rest_length : {"IL0", "IL1"}
        Eq. 5: ``|x_i - x_j|`` (relaxed) or ``r_i + r_j`` (internal stress).
    tolerance : float
        See :func:`bonded_pairs`.
    cluster : (N,) int array, optional
        Cluster ids (-1 = none). A bond whose two particles share a cluster is
        ``cluster_stiffness_factor`` times stiffer and, unless
        ``cluster_breakable``, unbreakable.
    pairs : (i, j), optional
        Use these pairs instead of searching.

    Returns
    -------
    geodem.specimen.Bonds
    """
    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    if rest_length not in ("IL0", "IL1"):
        raise ValueError(f"rest_length must be IL0 or IL1, not {rest_length!r}")
    i, j = pairs if pairs is not None else bonded_pairs(pos, radius, tolerance)
    i = np.asarray(i, np.int32)
    j = np.asarray(j, np.int32)
    rij = 0.5 * (radius[i] + radius[j])
    d = np.linalg.norm(pos[j] - pos[i], axis=1)
    rest = d.copy() if rest_length == "IL0" else radius[i] + radius[j]
    k = contact_stiffness(youngs_modulus, rij)
    area = bond_area(rij)
    ft = tensile_strength * area
    fc = compressive_strength * area
    breakable = np.ones(len(i), bool)
    if cluster is not None and len(i):
        cluster = np.asarray(cluster)
        inside = (cluster[i] >= 0) & (cluster[i] == cluster[j])
        k = np.where(inside, k * cluster_stiffness_factor, k)
        if not cluster_breakable:
            breakable = ~inside
    return Bonds(i, j, rest, k, ft, fc, breakable)




def weibull_factors(modulus, n, rng):
    """``n`` strength factors of Weibull modulus ``modulus`` and mean 1.

    Weibull's distribution of shape ``m``, ``P(X <= x) = 1 - exp(-(x / s)^m)``, at
    the scale ``s = 1 / Gamma(1 + 1/m)`` that makes its mean 1: numpy's
    standard draw ``(-ln U)^(1/m)`` (``Generator.weibull``) times ``s``.
    """
    if not modulus > 0:
        raise ValueError(f"a Weibull modulus must be > 0, got {modulus!r}")
    return rng.weibull(modulus, n) / math.gamma(1.0 + 1.0 / modulus)


def scatter_strengths(bonds, modulus, rng):
    """The bonds with each breakable bond's two breaking forces times one Weibull factor.

    The option ``bonds.strength_weibull_modulus`` (0: off, the paper's model,
    which gives every bond Eq. 6's ``R_m pi r_ij^2``): after YADE's JCFpm,
    whose ``Ip2_JCFpmMat_JCFpmMat_JCFpmPhys.xSectionWeibullShapeParameter``
    (YADE 2023.02a; with ``xSectionWeibullScaleParameter`` and the cut-offs
    ``weibullCutOffMin``/``Max``) draws each interaction's radius from a Weibull
    distribution for its cross-section, "changing strength criteria only",
    and after Weibull's statistics of brittle strength (W. Weibull, "A
    statistical distribution function of wide applicability", J. Appl. Mech.
    18 (1951) 293-297). Here the strength factor itself is Weibull
    (:func:`weibull_factors`: mean 1, so the mean strength is Eq. 6's; no
    cut-off) and multiplies ``f_tension`` and ``f_compression`` alike; the
    stiffness (Eq. 2) stays, as in JCFpm.

    One factor is drawn per bond, in bond order, whether it is breakable or
    not (a cluster bond's factor is drawn and not used): a bond's factor does
    not depend on which bonds are cluster bonds. ``rng`` is a stream of its
    own (:data:`geodem.construct.specimen.STRENGTH_STREAM`), so the packing and
    the clusters are those of the run without scatter. Returns new Bonds;
    ``modulus = 0`` returns ``bonds`` itself.
    """
    if modulus == 0:
        return bonds
    w = weibull_factors(modulus, len(bonds), rng)
    w = np.where(bonds.breakable, w, 1.0)
    return Bonds(bonds.i, bonds.j, bonds.rest_length, bonds.stiffness, bonds.f_tension * w,
                 bonds.f_compression * w, bonds.breakable)
