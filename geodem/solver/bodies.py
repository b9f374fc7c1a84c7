"""Contacts between bodies (the stones of a bed): Cundall and Strack's tangential spring with
history, kept per Verlet-list entry and carried over at every rebuild."""
import math

import numba as nb

from .forces import repulsive_force
from .pairs import _accumulate, _apart, _index, _pair_normal, contact_push


@nb.njit(inline="always")
def cundall_strack(s, n, u, kt_dt, cap):
    """One step of Cundall and Strack's tangential spring: the force ``s`` turned into the
    tangent plane of the normal ``n`` (its length kept), grown by ``kt_dt`` times the
    tangential part of ``u`` (the sliding velocity the force opposes, of the other side
    relative to this one) and capped at ``cap`` (Coulomb's ``mu F_n``); 3-tuples in and
    out. The stones' contacts (:func:`body_push`) and a bed's frictional walls
    (:func:`~geodem.solver.wall_forces.wall_contacts`) take it."""
    s0, s1, s2 = s
    n0, n1, n2 = n
    old = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    if old > 0.0:
        sn = s0 * n0 + s1 * n1 + s2 * n2
        s0 -= sn * n0
        s1 -= sn * n1
        s2 -= sn * n2
        now = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
        if now > 0.0:
            s0 *= old / now
            s1 *= old / now
            s2 *= old / now
    u0, u1, u2 = u
    un = u0 * n0 + u1 * n1 + u2 * n2
    s0 += kt_dt * (u0 - un * n0)
    s1 += kt_dt * (u1 - un * n1)
    s2 += kt_dt * (u2 - un * n2)
    mag = math.sqrt(s0 * s0 + s1 * s1 + s2 * s2)
    if mag > cap:
        scale = cap / mag
        s0 *= scale
        s1 *= scale
        s2 *= scale
    return s0, s1, s2


@nb.njit(inline="always")
def body_push(i, j, q, motion, shear, body_law, dt):
    """Particle ``i``'s contact with ``j`` of another body (two stones of a bed).

    Normal: Eq. 1-2 as :func:`contact_push`. Tangential: Cundall and Strack's
    spring with history, as YADE's ``Law2_ScGeom_FrictPhys_CundallStrack`` and
    LIGGGHTS' ``tangential history``: the list entry ``q``'s force ``shear[q]``
    is turned into the new tangent plane (its length kept), grows by ``k_t v_t
    dt`` with ``v_t`` the sliding velocity of j relative to i at the contact and
    ``k_t = ratio k``, and is capped at ``mu F_n`` (Coulomb). A history-free law
    (:func:`~geodem.solver.forces.sliding_friction`) cannot hold a bed at rest:
    its force vanishes with the sliding velocity, so a loaded heap creeps.
    ``motion`` is ``(pos, vel, omega, radius, mass)`` (``omega`` unread: a bed's
    particles do not spin), ``body_law`` ``(E, zeta,
    mu, ratio)``. Returns as :func:`contact_push`; the entry's history is zeroed
    once the pair is apart.
    """
    pos, vel, _, radius, mass = motion
    E, zeta, mu, ratio = body_law
    ri, rj = radius[i], radius[j]
    if _apart(i, j, ri + rj, pos):
        shear[q, 0] = 0.0
        shear[q, 1] = 0.0
        shear[q, 2] = 0.0
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, False, 0.0
    d, delta, n0, n1, n2, k = _pair_normal(i, j, ri + rj, pos, radius, E)
    vr0 = vel[j, 0] - vel[i, 0]
    vr1 = vel[j, 1] - vel[i, 1]
    vr2 = vel[j, 2] - vel[i, 2]
    meff = mass[i] * mass[j] / (mass[i] + mass[j])
    f = repulsive_force(k, delta, zeta, meff, vr0 * n0 + vr1 * n1 + vr2 * n2)
    # a bed's particles do not spin (Simulation.law): the contact points move with
    # the centres, so the sliding velocity is the relative velocity's tangential part
    s0, s1, s2 = cundall_strack((shear[q, 0], shear[q, 1], shear[q, 2]), (n0, n1, n2),
                                (vr0, vr1, vr2), ratio * k * dt, mu * max(f, 0.0))
    shear[q, 0] = s0
    shear[q, 1] = s1
    shear[q, 2] = s2
    # torque on i = (r_i n) x F_t
    return (-f * n0 + s0, -f * n1 + s1, -f * n2 + s2, ri * (n1 * s2 - n2 * s1),
            ri * (n2 * s0 - n0 * s2), ri * (n0 * s1 - n1 * s0), 0.5 * f * d, True,
            delta / min(ri, rj))


@nb.njit(inline="always")
def _body_list_contacts(i, acc, nl, motion, body, contact_law, body_law, dt):
    """:func:`_list_contacts` where bodies meet: a pair of two bodies takes
    :func:`body_push`, any other :func:`contact_push`."""
    pos, vel, omega, radius, mass = motion
    nstart, nbr, shear = nl.start, nl.nbr, nl.shear
    bi = body[i]
    for q in range(nstart[i], nstart[i + 1]):
        j = _index(nbr, q)
        if bi >= 0 and body[j] >= 0 and body[j] != bi:
            acc = _accumulate(acc, body_push(i, j, q, motion, shear, body_law, dt))
        else:
            acc = _accumulate(acc, contact_push(i, j, radius[i] + radius[j], pos, vel, omega,
                                                radius, mass, contact_law))
    return acc


@nb.njit(parallel=True, cache=True)
def carry_shear(old_start, old_nbr, old_shear, start, nbr, shear):
    """Copy each contact's tangential history from the old Verlet list to the new one
    (a particle lists a few tens of neighbours: a scan of its old row finds each)."""
    n = start.shape[0] - 1
    for i in nb.prange(n):
        for q in range(start[i], start[i + 1]):
            j = nbr[q]
            for r in range(old_start[i], old_start[i + 1]):
                if old_nbr[r] == j:
                    shear[q, 0] = old_shear[r, 0]
                    shear[q, 1] = old_shear[r, 1]
                    shear[q, 2] = old_shear[r, 2]
                    break
