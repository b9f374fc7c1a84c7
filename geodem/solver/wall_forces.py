"""Particle-wall contacts: planes, finite plates, seated planes and cylinders, with friction.

Walls are :class:`geodem.solver.walls.Walls`, handed to the kernels as one
:data:`~geodem.solver.walls.WallState`; the laws are the particle contacts'
(:mod:`geodem.solver.forces`, :mod:`geodem.runtime.laws`).

:func:`wall_contacts` unpacks the wall columns once and writes the plane's
geometry out in the pair loop; its helpers take scalars and 3-tuples only: a
helper taking the arrays cost numba a reference count per array and call even
inlined (130 ns a pair: 230 us a step for the 543 plate contacts of the
triaxial membrane against 10 us now).
"""
import math

import numba as nb
import numpy as np

from ..runtime import laws
from .bodies import cundall_strack
from .forces import contact_stiffness, regularised_coulomb, repulsive_force
from .walls import PLANE, UNBOUNDED, VELOCITY

wall_contact_velocity = nb.njit(inline="always")(laws.wall_contact_velocity)
block_contact = nb.njit(inline="always")(laws.block_contact)


@nb.njit(inline="always")
def _wall_friction(mu, f, k, m, ri, v, w, u, n):
    """The Coulomb force of a wall contact (scalars and 3-tuples only: see the module doc)."""
    vc0, vc1, vc2 = wall_contact_velocity(ri, v, w, u, n)
    # the particle's friction opposes its contact point's sliding
    g0, g1, g2, _ = regularised_coulomb(mu * f, 2.0 * math.sqrt(k * m), -vc0, -vc1, -vc2,
                                        n[0], n[1], n[2])
    return g0, g1, g2


@nb.njit(inline="always")
def _wall_spring(shear, w, i, mu, f, kt_dt, ri, v, om, u, n):
    """The tangential spring force of a wall contact with history (``shear[w, i]``):
    :func:`~geodem.solver.bodies.cundall_strack` of the contact point's sliding."""
    vc0, vc1, vc2 = wall_contact_velocity(ri, v, om, u, n)
    # the particle's friction opposes its contact point's sliding on the wall
    s0, s1, s2 = cundall_strack((shear[w, i, 0], shear[w, i, 1], shear[w, i, 2]), n,
                                (-vc0, -vc1, -vc2), kt_dt, mu * f)
    shear[w, i, 0] = s0
    shear[w, i, 1] = s1
    shear[w, i, 2] = s2
    return s0, s1, s2


@nb.njit(inline="always")
def _tangential(springs, shear, w, i, contact, v, om, u, n):
    """A frictional wall contact's tangential force: where the walls keep ``shear``
    (:meth:`~geodem.solver.walls.Walls.keep_shear`, bodies meeting) the spring of
    :func:`_wall_spring`, else the history-free :func:`_wall_friction`. ``contact`` is
    ``(mu, F_n, k, m_i, k_t dt, r_i)``, ``k_t = law.tangential_ratio k``."""
    mu, f, k, m, kt_dt, ri = contact
    if springs:
        return _wall_spring(shear, w, i, mu, f, kt_dt, ri, v, om, u, n)
    return _wall_friction(mu, f, k, m, ri, v, om, u, n)


@nb.njit(inline="always")
def _plane_overlap(r, n, gap, t1, t2, half):
    """Overlap with a plane whose contact starts at ``gap`` from it (``r_i``, or a seated
    plane's seat), 0 where a finite plate's ``half`` extents along ``t1``, ``t2`` do not
    cover the centre (``r`` from the plate's point)."""
    delta = gap - (r[0] * n[0] + r[1] * n[1] + r[2] * n[2])
    if delta > 0.0 and half[0] < UNBOUNDED:
        if abs(r[0] * t1[0] + r[1] * t1[1] + r[2] * t1[2]) > half[0] or \
                abs(r[0] * t2[0] + r[1] * t2[1] + r[2] * t2[2]) > half[1]:
            return 0.0
    return delta


@nb.njit(inline="always")
def _overlap(kind, control, r, n, gap, t1, t2, half, ri, wrad):
    """A wall contact's overlap and unit normal into the specimen: a plane's (from ``gap``),
    a finite pressure plate's face where the centre projects inside it, a finite
    velocity-controlled plate's (a sleeper) as a solid rectangle
    (:func:`~geodem.runtime.laws.block_contact`), a cylinder's."""
    if kind == PLANE:
        if half[0] < UNBOUNDED and control == VELOCITY:
            return block_contact(r, n, t1, t2, half, ri)
        return _plane_overlap(r, n, gap, t1, t2, half), n[0], n[1], n[2]
    return _cylinder_overlap(r[0], r[1], r[2], n[0], n[1], n[2], ri, wrad)


@nb.njit(inline="always")
def _cylinder_overlap(r0, r1, r2, a0, a1, a2, ri, wrad):
    """Overlap with a cylinder (axis a through the point, radius wrad) and its inward normal."""
    ax = r0 * a0 + r1 * a1 + r2 * a2
    p0 = r0 - ax * a0
    p1 = r1 - ax * a1
    p2 = r2 - ax * a2
    rho = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
    delta = ri - (wrad - rho)
    if delta <= 0.0 or rho == 0.0:
        return 0.0, a0, a1, a2
    return delta, -p0 / rho, -p1 / rho, -p2 / rho


@nb.njit(cache=True)
def wall_contacts(p, walls, nl, law, stats, dt):
    """Repulsive particle-wall contacts for the (particle, wall) pairs near walls.

    Geometry: a ``PLANE`` pushes along its normal (into the specimen) from
    ``r_i``, or for a seated plane from its ``seat`` gap
    (:meth:`~geodem.solver.walls.Walls.seat_on`); a finite plate (half
    extents along ``t1``/``t2`` below ``UNBOUNDED``) only where the centre
    projects inside it; a ``CYLINDER`` (axis ``normal`` through ``point``)
    inward. The law is Eq. 1-2 with ``r_ij = r_i`` scaled by the wall's
    ``stiffness_scale``, the dashpot with the particle's mass; a wall with
    ``friction`` adds :func:`_tangential`'s force and its torque (into ``p.torque``,
    which :func:`~geodem.solver.forces.particle_forces` zeroed; ``dt`` the step). Adds
    to ``p.force``, writes the push on each wall (``walls.force``) and the wall contacts
    of each particle.
    """
    pos, vel, radius, mass, force = p.pos, p.vel, p.radius, p.mass, p.force
    omega, torque = p.omega, p.torque
    wfric = walls.friction
    E, zeta = law.youngs_modulus, law.zeta
    wvel, wkscale, wall_force = walls.velocity, walls.stiffness_scale, walls.force
    pw_i, pw_w = nl.wall_i, nl.wall_w
    wall_contacts_count, max_overlap_ratio = stats.wall_contacts, stats.max_overlap
    kind, point, normal, wrad, half = walls.kind, walls.point, walls.normal, walls.radius, \
        walls.half
    t1, t2, seated, seat, control = walls.t1, walls.t2, walls.seated, walls.seat, walls.control
    shear = walls.shear
    springs = shear.shape[1] > 0
    wall_force[:, :] = 0.0
    # Only particles on the wall list can touch a wall; the rest were zeroed
    # at the last rebuild.
    for q in range(pw_i.shape[0]):
        wall_contacts_count[pw_i[q]] = 0
    for q in range(pw_i.shape[0]):
        i = pw_i[q]
        w = pw_w[q]
        r0 = pos[i, 0] - point[w, 0]
        r1 = pos[i, 1] - point[w, 1]
        r2 = pos[i, 2] - point[w, 2]
        delta, n0, n1, n2 = _overlap(kind[w], control[w], (r0, r1, r2),
                                     (normal[w, 0], normal[w, 1], normal[w, 2]),
                                     seat[w, i] if seated[w] else radius[i],
                                     (t1[w, 0], t1[w, 1], t1[w, 2]), (t2[w, 0], t2[w, 1], t2[w, 2]),
                                     (half[w, 0], half[w, 1]), radius[i], wrad[w])
        if delta <= 0.0:
            if springs:         # apart: the spring forgets
                shear[w, i, :] = 0.0
            continue
        k = contact_stiffness(E, radius[i], wkscale[w])
        vn = 0.0
        if zeta > 0.0:
            vn = (vel[i, 0] - wvel[w, 0]) * n0 + (vel[i, 1] - wvel[w, 1]) * n1 \
                + (vel[i, 2] - wvel[w, 2]) * n2
        f = repulsive_force(k, delta, zeta, mass[i], vn)
        g0 = g1 = g2 = 0.0
        if wfric[w] > 0.0 and f > 0.0:
            ri = radius[i]
            g0, g1, g2 = _tangential(springs, shear, w, i, (wfric[w], f, k, mass[i],
                                                            law.tangential_ratio * k * dt, ri),
                                     (vel[i, 0], vel[i, 1], vel[i, 2]),
                                     (omega[i, 0], omega[i, 1], omega[i, 2]),
                                     (wvel[w, 0], wvel[w, 1], wvel[w, 2]), (n0, n1, n2))
            # torque = (-r_i n) x F_t
            torque[i, 0] -= ri * (n1 * g2 - n2 * g1)
            torque[i, 1] -= ri * (n2 * g0 - n0 * g2)
            torque[i, 2] -= ri * (n0 * g1 - n1 * g0)
        force[i, 0] += f * n0 + g0
        force[i, 1] += f * n1 + g1
        force[i, 2] += f * n2 + g2
        wall_force[w, 0] -= f * n0 + g0
        wall_force[w, 1] -= f * n1 + g1
        wall_force[w, 2] -= f * n2 + g2
        wall_contacts_count[i] += 1
        # Soft walls legitimately allow deep overlaps: judge stability by the
        # overlap a wall of particle stiffness would have under this force.
        ratio = delta * min(1.0, wkscale[w]) / radius[i]
        if ratio > max_overlap_ratio[i]:
            max_overlap_ratio[i] = ratio


def wall_pairs(pos, radius, skin, walls):
    """(particle, wall) pairs within ``skin`` of contact (numpy; at each rebuild)."""
    pi_list, pw_list = [], []
    for w in range(len(walls.kind)):
        r = pos - walls.point[w]
        a = walls.normal[w]
        if walls.kind[w] == PLANE:
            gap = r @ a - radius
            if walls.half[w, 0] < UNBOUNDED:
                # a finite plate: only the centres that may come to project
                # inside it within the skin (a block's edges reach a radius further)
                reach = skin + (radius if walls.control[w] == VELOCITY else 0.0)
                out = (np.abs(r @ walls.t1[w]) > walls.half[w, 0] + reach) \
                    | (np.abs(r @ walls.t2[w]) > walls.half[w, 1] + reach)
                gap = np.where(out, np.inf, gap)
        else:
            ax = r @ a
            rho = np.linalg.norm(r - ax[:, None] * a, axis=1)
            gap = walls.radius[w] - rho - radius
        idx = np.nonzero(gap < skin)[0]
        pi_list.append(idx)
        pw_list.append(np.full(len(idx), w))
    if not pi_list:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(pi_list).astype(np.int64), np.concatenate(pw_list).astype(np.int64)
