"""The contact law and the time-step rule, written once for every engine.

Arithmetic only (standard library; :func:`stiffest_links` takes numpy
arrays): each law works on floats and, element by element, on numpy
arrays, and the reference solver compiles the same functions with numba
(``numba.njit(inline="always")(contact_stiffness)``), so that the reference
solver, the packing, the bond network and the YADE runtime (which gets a
copy of this file) cannot drift apart.

The order of the operations is part of the law: the solver's results are
compared bit for bit between versions, and ``(s pi / 2) E r`` and
``s (pi / 2 E r)`` may differ in the last bit.
"""
import math


def contact_stiffness(youngs_modulus, r_ij, scale=1.0):
    """Normal stiffness of a contact or bond, Eq. 2: ``k = scale pi/2 E r_ij``.

    Eq. 2 of the paper (SPEC.md section 2): an elastic rod of section
    ``pi r_ij^2`` and length ``2 r_ij`` has ``k_ij = pi/2 E r_ij``.

    Parameters
    ----------
    youngs_modulus : float
        E of the contact (or E_b of a bond) [Pa].
    r_ij : float or array
        The mean of the two radii, ``(r_i + r_j) / 2`` [m]; for a particle
        against a wall, the particle's radius (the wall is a sphere of the
        same radius). k is linear in r_ij, so a sum of ``r_ij delta`` over
        contacts gives the sum of ``k delta / (pi/2 E)`` as well.
    scale : float or array
        Stiffness of a wall relative to Eq. 2 (soft walls while packing,
        membrane plates); 1 for particle pairs. Multiplied first:
        ``((scale * 0.5) * pi) * E * r_ij``, which for ``scale = 1`` is the
        plain ``0.5 * pi * E * r_ij`` bit for bit.

    Returns
    -------
    float or array
        [N/m].
    """
    return scale * 0.5 * math.pi * youngs_modulus * r_ij


def seated_gap(radius, gap):
    """Where a seated plane's contact with a particle starts: ``min(r_i, gap_i)``.

    ``gap`` is the distance of the particle's centre from the plane when the
    plane is seated. A particle that the plane overlaps then starts at zero
    force (a ground-flat end face, as relaxed as the IL0 bonds), one clear of
    it touches at its surface; the contact pushes with ``k (seat - gap)``.
    Scalars only.
    """
    return radius if radius < gap else gap


def regularised_coulomb(f_max, c, vc0, vc1, vc2, n0, n1, n2):
    """Coulomb friction viscously regularised (Haff & Werner 1986), along a sliding velocity.

    ``vc`` is the velocity of the contact point relative to the other body,
    ``n`` the contact normal. Returns the force ``min(f_max, c |v_t|)`` along
    the tangential part ``v_t`` of ``vc`` (``f_max = mu F_n``, ``c`` the
    contact's critical dashpot) and ``|v_t|``; no force when ``|v_t| = 0``.
    """
    vcn = vc0 * n0 + vc1 * n1 + vc2 * n2
    vt0 = vc0 - vcn * n0
    vt1 = vc1 - vcn * n1
    vt2 = vc2 - vcn * n2
    vt = math.sqrt(vt0 * vt0 + vt1 * vt1 + vt2 * vt2)
    if vt <= 0.0:
        return 0.0, 0.0, 0.0, vt
    ft = min(f_max, c * vt)
    return ft * vt0 / vt, ft * vt1 / vt, ft * vt2 / vt, vt


def wall_contact_velocity(ri, v0, v1, v2, w0, w1, w2, u0, u1, u2, n0, n1, n2):
    """Velocity of a particle's contact point on a wall, relative to the wall.

    ``v`` and ``w`` are the particle's velocity and angular velocity, ``u``
    the wall's velocity, ``n`` the wall's unit normal into the specimen (the
    contact point is at ``-r_i n``): ``v + w x (-r_i n) - u``. The friction
    on the particle is minus :func:`regularised_coulomb` of it, with
    ``c = 2 sqrt(k m_i)``.
    """
    return (v0 - ri * (w1 * n2 - w2 * n1) - u0, v1 - ri * (w2 * n0 - w0 * n2) - u1,
            v2 - ri * (w0 * n1 - w1 * n0) - u2)


#: The stability rule that goes with the time-step rule: a particle that moves
#: more than this fraction of its radius in one step is the sign of a blow-up,
#: never of a test (a brittle collapse throws particles at a few m/s, ~1e-4 of a
#: 0.3 mm radius per 5 ns step; the Verlet skin and the contact law assume much
#: less than a radius per step). Applied by :func:`geodem.runtime.stability.instability`
#: to every engine's history rows and by the reference solver's kernels (which
#: compile it in: this file is part of their cache key).
MAX_STEP_TRAVEL = 0.1


def oscillation_time(mass, stiffness):
    """``sqrt(m / k)``: the time scale of a mass on a spring [s].

    A stable explicit step is a fraction of it (``safety sqrt(m / k)``) for
    the lightest particle against its stiffest possible link. Written as
    ``** 0.5``, which numpy evaluates as ``sqrt`` on arrays, so that the
    result matches ``np.sqrt`` bit for bit there (on a Python float ``** 0.5``
    is ``pow``, within one unit in the last place of ``math.sqrt``).
    """
    return (mass / stiffness) ** 0.5


def stiffest_links(radius, youngs_modulus, wall_scale, bond_i, bond_j, bond_k):
    """Per particle, the stiffest link it may have: the rule behind every stable time step.

    A contact with the largest particle (Eq. 2), a wall of stiffness scale
    ``wall_scale`` (0: no walls), and its stiffest bond (cluster bonds
    included). ``safety * min(oscillation_time(m, k))`` is the time step of
    the reference solver and of the ``timestep_s`` every engine is given.
    numpy arrays in and out (numpy imported here: the rest of this module
    is arithmetic that numba compiles too).
    """
    import numpy as np
    k = contact_stiffness(youngs_modulus, 0.5 * (radius + radius.max()))
    if wall_scale > 0:
        k = np.maximum(k, contact_stiffness(youngs_modulus, radius, wall_scale))
    if len(bond_k):
        kb = np.zeros(len(radius))
        np.maximum.at(kb, bond_i, bond_k)
        np.maximum.at(kb, bond_j, bond_k)
        k = np.maximum(k, kb)
    return k
