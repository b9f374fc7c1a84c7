"""The bond network of the rock model: Eq. 2 (stiffness), Eq. 5 (rest length), Eq. 6 (strength).

Bonds join the pairs that overlap at t = 0 (optionally those whose gap is
below ``tolerance * r_ij``). A bond is a normal-only spring between the
centres; it carries tension and compression until Eq. 6 (weakened by Eq. 7/8
in the solver) is exceeded, and then the pair becomes a repulsive contact.
"""
import numpy as np

from ..specimen import Bonds
from ..runtime.laws import contact_stiffness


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
    area = np.pi * rij ** 2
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


