"""What a bond network can give at most: the affine (Voigt) bound of its modulus.

Under a uniform strain every spring of stiffness ``k`` and length ``L`` along
``n`` stretches by ``L n.eps.n``; the network's true response relaxes from
that affine field, so its energy at a given strain is at most the affine one
and its stiffness tensor at most ``C = (1/V) sum k L^2 n n n n`` (a quadratic
form bound). Young's modulus along an axis is then at most ``1 / (C^-1)``
along it. The springs are the bonds and, in compression, the unbonded
contacts touching at the start (Eq. 2 with the material's E). A measured
modulus above this bound is not a property of the specimen: the run measured
something else (particles pushed through its walls, a rigid frame).
"""
import numpy as np

from ..runtime.laws import contact_stiffness

_VOIGT = ((0, 0), (1, 1), (2, 2), (1, 2), (0, 2), (0, 1))


def springs(specimen, youngs_modulus):
    """(i, j, k) of the specimen's springs: its bonds and the unbonded pairs touching at the
    start, these of Eq. 2's stiffness with the contacts' ``youngs_modulus``."""
    from ..geometry.spheres import touching_pairs
    p, b = specimen.particles, specimen.bonds
    ci, cj = touching_pairs(p.pos, p.radius)
    if len(b):
        # a pair as one integer key (i < j in both lists), so numpy finds the bonded ones
        n = len(p)
        key = np.minimum(b.i, b.j).astype(np.int64) * n + np.maximum(b.i, b.j)
        free = ~np.isin(ci.astype(np.int64) * n + cj, key)
        ci, cj = ci[free], cj[free]
    i = np.concatenate([b.i, ci]).astype(np.int64)
    j = np.concatenate([b.j, cj]).astype(np.int64)
    k = np.concatenate([b.stiffness,
                        contact_stiffness(youngs_modulus, 0.5 * (p.radius[ci] + p.radius[cj]))])
    return i, j, k


def affine_modulus(specimen, axis, spring_set, span=None, area=None):
    """The affine upper bound of the specimen's Young's modulus along ``axis`` [Pa].

    Parameters
    ----------
    specimen : geodem.specimen.Specimen
    axis : int
    spring_set : (i, j, k)
        The springs (:func:`springs`), found once for every slab asked.
    span, area : (float, float), float, optional
        A slab ``lo <= x_axis < hi`` of cross-section ``area`` (the springs whose
        midpoints lie in it, over its volume): the bound of what is measured
        there (the middle third, the free length between glued layers). Default
        the whole specimen.

    Returns
    -------
    float
        ``inf`` where the springs' tensor is singular (a network that is no solid).
    """
    p = specimen.particles
    i, j, k = spring_set
    d = p.pos[j] - p.pos[i]
    length = np.linalg.norm(d, axis=1)
    keep = length > 0
    volume = specimen.geometry.volume()
    if span is not None:
        mid = 0.5 * (p.pos[i, axis] + p.pos[j, axis])
        keep &= (mid >= span[0]) & (mid < span[1])
        volume = float(area) * float(span[1] - span[0])
    n = d[keep] / length[keep, None]
    w = k[keep] * length[keep] ** 2
    c = np.array([[np.sum(w * n[:, a] * n[:, bb] * n[:, cc] * n[:, dd]) for cc, dd in _VOIGT]
                  for a, bb in _VOIGT]) / volume
    try:
        s = np.linalg.inv(c)
    except np.linalg.LinAlgError:
        return float("inf")
    compliance = s[axis, axis]
    return float(1.0 / compliance) if compliance > 0 else float("inf")
