"""Time integration (leapfrog, as YADE's NewtonIntegrator) of particles and walls, and growth."""
import math

import numba as nb
import numpy as np

from ..runtime import laws
from .forces import law_kernel
from .twins import serial_twin
from .walls import PRESSURE

DAMP_NONE = 0
DAMP_LOCAL = 1
DAMP_VISCOUS = 2

#: Particles per block of a deterministic reduction: a float sum over a
#: ``prange`` is split among threads in a thread-count dependent way, and
#: float addition is not associative; partial sums over fixed blocks, added
#: serially in block order, give the same bits for any thread count.
BLOCK = 256


@nb.njit(inline="always", cache=True)
def sum_blocks(part):
    """Serial sum of per-block partial sums, in block order (see :data:`BLOCK`)."""
    total = 0.0
    for blk in range(part.shape[0]):
        total += part[blk]
    return total


#: Cundall's local damping, the one definition (:func:`geodem.runtime.laws.local_damping`,
#: the same bits as YADE's NewtonIntegrator; its docstring says why two selects).
local_damping = law_kernel(laws.local_damping)


def _leapfrog(p, nl, law, dt):
    """:func:`leapfrog`'s passes over the particles: velocities, then positions.

    Two loops, not one: a particle's velocity update is a chain of dependent
    operations, and without its positions' the loop holds enough particles
    in flight to hide it (2 ns a particle-step on the granite example, as
    much again from ``p.inv_mass`` instead of a division in the chain).
    """
    pos, vel, omega, force, torque, mass, inv_mass, radius, group, group_vel = (
        p.pos, p.vel, p.omega, p.force, p.torque, p.mass, p.inv_mass, p.radius, p.group,
        p.group_vel)
    damped = law.damping == DAMP_LOCAL
    lam, use_rotation, pos_ref = law.local_damping, law.rotation, nl.pos_ref
    gravity = law.gravity
    n = pos.shape[0]
    for i in nb.prange(n):
        g = group[i]
        if g > 0:
            for k in range(3):
                vel[i, k] = group_vel[g, k]
                if use_rotation:
                    omega[i, k] = 0.0
        else:
            im = inv_mass[i]
            for k in range(3):
                # the weight is damped with the rest, as YADE's NewtonIntegrator does
                # (a free fall under Cundall's lambda accelerates at (1 - lambda) g)
                f = force[i, k] + mass[i] * gravity[k]
                if damped:
                    f = local_damping(f, vel[i, k], im, dt, lam)
                vel[i, k] += f * im * dt
            if use_rotation:
                iinv = 1.0 / (0.4 * mass[i] * radius[i] * radius[i])
                for k in range(3):
                    t = torque[i, k]
                    if damped:
                        t = local_damping(t, omega[i, k], iinv, dt, lam)
                    omega[i, k] += t * iinv * dt
    maxd2 = 0.0
    for i in nb.prange(n):
        maxd2 = max(maxd2, drift_one(pos, vel, pos_ref, i, dt))
    return maxd2


leapfrog_pass = nb.njit(parallel=True, cache=True)(_leapfrog)
leapfrog_pass_serial = serial_twin(_leapfrog, "leapfrog_pass_serial")


@nb.njit(cache=True)
def leapfrog(p, nl, law, dt, serial):
    """Advance velocities and positions by one step; return max displacement^2 since rebuild.

    With ``DAMP_LOCAL`` every force and torque component is damped by
    :func:`local_damping`, so both engines dissipate alike. Particles of a
    group > 0 move with that group's prescribed velocity (the loading frame)
    and ignore their forces. Rotations are integrated when ``law.rotation``.
    With ``serial`` (one thread), its serial twin (:mod:`geodem.solver.twins`).
    """
    if serial:
        return leapfrog_pass_serial(p, nl, law, dt)
    return leapfrog_pass(p, nl, law, dt)


@nb.njit(cache=True)
def integrate_walls(w, law, dt):
    """Move the walls by one step; return the largest wall speed.

    A ``VELOCITY`` wall keeps its prescribed velocity. A ``PRESSURE`` plate is
    a point mass: ``m dv/dt = F_contacts + F_ext`` with ``F_ext`` its
    pressure x area along the inward normal, in the particles' semi-implicit
    (leapfrog) form and with their Cundall damping under ``DAMP_LOCAL``: the
    paper gives the plate a mass "for numerical reasons" and says nothing of
    damping; YADE's NewtonIntegrator damps every dynamic body alike, an
    undamped plate would ring on a damped specimen, and at rest the damping
    acts on a zero net force, so the confining pressure is not biased. Under
    viscous damping the plate's only damping is its contacts' dashpots.
    A pressure plate moves along its normal only: a membrane plate follows
    the specimen's surface where it is, and in-plane drift (from a frictional
    contact) would open gaps between neighbouring plates.
    """
    damped = law.damping == DAMP_LOCAL
    lam = law.local_damping
    vmax = 0.0
    for q in range(w.kind.shape[0]):
        if w.control[q] == PRESSURE:
            im = 1.0 / w.mass[q]
            for k in range(3):
                f = w.force[q, k] + w.force_ext[q, k]
                if damped:
                    f = local_damping(f, w.velocity[q, k], im, dt, lam)
                w.velocity[q, k] += f * im * dt
            vn = 0.0
            for k in range(3):
                vn += w.velocity[q, k] * w.normal[q, k]
            for k in range(3):
                w.velocity[q, k] = vn * w.normal[q, k]
        sp = 0.0
        for k in range(3):
            w.point[q, k] += w.velocity[q, k] * dt
            sp += w.velocity[q, k] * w.velocity[q, k]
        vmax = max(vmax, math.sqrt(sp))
    return vmax


@nb.njit(inline="always", cache=True)
def drift_one(pos, vel, pos_ref, i, dt):
    """Move particle ``i`` by ``vel dt``; return its displacement^2 since the rebuild."""
    d2 = 0.0
    for k in range(3):
        pos[i, k] += vel[i, k] * dt
        e = pos[i, k] - pos_ref[i, k]
        d2 += e * e
    return d2


@nb.njit(parallel=True, cache=True)
def grow(radius, mass, inv_mass, density, contacts, wall_contacts, count_walls, rate, c_hat, dt,
         radius_ref):
    """Inflate radii by Eq. 4 (Eq. 3 when ``c_hat`` is inf); return max growth since rebuild.

    ``dr/dt / r = max(rate (1 - c_n / c_hat), 0)``: particles never shrink.
    The masses follow the radii, and their inverses the masses.
    """
    n = radius.shape[0]
    maxdr = 0.0
    for i in nb.prange(n):
        c = contacts[i]
        if count_walls:
            c += wall_contacts[i]
        g = rate * (1.0 - c / c_hat)
        if g > 0.0:
            radius[i] *= 1.0 + g * dt
            r = radius[i]
            # laws.sphere_mass multiplied out one factor of r at a time, the
            # order the packings were recorded with: the law's ``r ** 3`` is
            # ``(r r) r`` here, which differs in the last bit for ~40 % of the
            # radii and changes every packing (tests/unit/test_laws.py bounds the gap).
            mass[i] = density * (4.0 / 3.0) * math.pi * r * r * r
            inv_mass[i] = 1.0 / mass[i]
        maxdr = max(maxdr, radius[i] - radius_ref[i])
    return maxdr


@nb.njit(parallel=True, cache=True)
def inverse_masses(p):
    """Set ``p.inv_mass`` to ``1 / p.mass``, the factor the integrator multiplies by."""
    for i in nb.prange(p.mass.shape[0]):
        p.inv_mass[i] = 1.0 / p.mass[i]


@nb.njit(parallel=True, cache=True)
def moved_since_rebuild(pos, pos_ref, radius, radius_ref):
    """(max displacement^2, max radius growth) since the last neighbour rebuild."""
    maxd2 = 0.0
    maxdr = 0.0
    for i in nb.prange(pos.shape[0]):
        d2 = 0.0
        for k in range(3):
            e = pos[i, k] - pos_ref[i, k]
            d2 += e * e
        maxd2 = max(maxd2, d2)
        maxdr = max(maxdr, radius[i] - radius_ref[i])
    return maxd2, maxdr


@nb.njit(parallel=True, cache=True)
def kinetic_energy(vel, mass, group):
    """Translational kinetic energy of the free particles, summed in fixed blocks."""
    n = vel.shape[0]
    nblk = (n + BLOCK - 1) // BLOCK
    part = np.zeros(nblk)
    for blk in nb.prange(nblk):
        e = 0.0
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            if group[i] == 0:
                e += 0.5 * mass[i] * (vel[i, 0] ** 2 + vel[i, 1] ** 2 + vel[i, 2] ** 2)
        part[blk] = e
    return sum_blocks(part)


@nb.njit(parallel=True, cache=True)
def stability_scan(pos, vel, radius, max_overlap_ratio, dt):
    """Return (any non-finite, max overlap/radius, max |v| dt / r)."""
    bad = 0
    mo = 0.0
    mv = 0.0
    for i in nb.prange(pos.shape[0]):
        s = 0.0
        for k in range(3):
            if not (math.isfinite(pos[i, k]) and math.isfinite(vel[i, k])):
                bad += 1
            s += vel[i, k] * vel[i, k]
        mv = max(mv, math.sqrt(s) * dt / radius[i])
        mo = max(mo, max_overlap_ratio[i])
    return bad, mo, mv

