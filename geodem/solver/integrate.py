"""Time integration (leapfrog, as YADE's NewtonIntegrator) and particle growth."""
import math

import numba as nb
import numpy as np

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


@nb.njit(parallel=True, cache=True)
def leapfrog(pos, vel, omega, force, torque, mass, radius, group, group_vel, damping, lam,
             use_rotation, dt, pos_ref):
    """Advance velocities and positions by one step; return max displacement^2 since rebuild.

    Cundall local damping (``damping == 1``) scales each force component by
    ``1 - lam sign(f (v + f/m dt/2))``, exactly as YADE does, so both engines
    dissipate alike. Particles of a group > 0 move with that group's
    prescribed velocity (the loading frame) and ignore their forces.
    """
    n = pos.shape[0]
    maxd2 = 0.0
    for i in nb.prange(n):
        g = group[i]
        if g > 0:
            for k in range(3):
                vel[i, k] = group_vel[g, k]
                if use_rotation:
                    omega[i, k] = 0.0
        else:
            im = 1.0 / mass[i]
            for k in range(3):
                f = force[i, k]
                if damping == 1:
                    v_mid = vel[i, k] + 0.5 * dt * f * im
                    s = f * v_mid
                    if s > 0.0:
                        f *= 1.0 - lam
                    elif s < 0.0:
                        f *= 1.0 + lam
                vel[i, k] += f * im * dt
            if use_rotation:
                iinv = 1.0 / (0.4 * mass[i] * radius[i] * radius[i])
                for k in range(3):
                    t = torque[i, k]
                    if damping == 1:
                        w_mid = omega[i, k] + 0.5 * dt * t * iinv
                        s = t * w_mid
                        if s > 0.0:
                            t *= 1.0 - lam
                        elif s < 0.0:
                            t *= 1.0 + lam
                    omega[i, k] += t * iinv * dt
        maxd2 = max(maxd2, drift_one(pos, vel, pos_ref, i, dt))
    return maxd2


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
def grow(radius, mass, density, contacts, wall_contacts, count_walls, rate, c_hat, dt,
         radius_ref):
    """Inflate radii by Eq. 4 (Eq. 3 when ``c_hat`` is inf); return max growth since rebuild.

    ``dr/dt / r = max(rate (1 - c_n / c_hat), 0)``: particles never shrink.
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
            mass[i] = density * (4.0 / 3.0) * math.pi * r * r * r
        maxdr = max(maxdr, radius[i] - radius_ref[i])
    return maxdr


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


def unbalanced_force_ratio(force, group, contact_force_scale):
    """Mean |net force| on free particles over the mean contact force (YADE's measure).

    Without contacts nothing balances the forces: inf, never "at rest".
    """
    free = group == 0
    if not np.any(free):
        return 0.0
    if contact_force_scale <= 0:
        return float("inf")
    return float(np.linalg.norm(force[free], axis=1).mean() / contact_force_scale)
