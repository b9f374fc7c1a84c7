"""FIRE energy minimisation: relaxing a packing to rest in few steps.

Cundall's local damping removes energy mode by mode; the softest modes of a
large frictionless packing decay slowly and it creeps on in avalanches for
tens of thousands of steps. FIRE (Bitzek et al., Phys. Rev. Lett. 97, 170201,
2006), in the FIRE 2.0 form of Guénolé et al. (Comput. Mater. Sci. 175,
109584, 2020), steers the velocity towards the force and stops the system
whenever it starts to climb (power ``F . v < 0``), with an adaptive time
step. It reaches the nearest minimum of the elastic energy, which is what a
packing "at rest" means; the path is not physical, so it is used only to
relax, never while a test is loaded.

The state of the minimiser lives in a float array so that it survives the
chunks of steps run inside :func:`geodem.solver.simulation._advance`:
``[dt, alpha, n_positive, dt_max, dt_min]``.
"""
import numba as nb
import numpy as np

from .integrate import BLOCK, drift_one, sum_blocks

# FIRE 2.0 parameters (Guénolé et al. 2020, Table 1)
N_DELAY = 20
F_INC = 1.1
F_DEC = 0.5
ALPHA_START = 0.25
F_ALPHA = 0.99

DT, ALPHA, NPOS, DT_MAX, DT_MIN = range(5)


def fire_state(dt, dt_max):
    """A fresh minimiser state starting at ``dt``, growing to at most ``dt_max``."""
    return np.array([dt, ALPHA_START, 0.0, dt_max, 0.02 * dt])


@nb.njit(parallel=True, cache=True)
def power(vel, force, group):
    """(F . v, |F|^2) over the free particles' translations.

    |v| is not needed here: the mixing uses the velocities after the kick.
    Summed in fixed blocks (:data:`~geodem.solver.integrate.BLOCK`), so the
    result, and with it FIRE's path, is the same for any thread count.
    """
    n = vel.shape[0]
    nblk = (n + BLOCK - 1) // BLOCK
    part_p = np.zeros(nblk)
    part_f2 = np.zeros(nblk)
    for blk in nb.prange(nblk):
        p = 0.0
        f2 = 0.0
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            if group[i] == 0:
                p += force[i, 0] * vel[i, 0] + force[i, 1] * vel[i, 1] + force[i, 2] * vel[i, 2]
                f2 += force[i, 0] * force[i, 0] + force[i, 1] * force[i, 1] + \
                    force[i, 2] * force[i, 2]
        part_p[blk] = p
        part_f2[blk] = f2
    return sum_blocks(part_p), sum_blocks(part_f2)


@nb.njit(cache=True)
def adapt(state, p):
    """Update the step and mixing after measuring the power; True: stop (zero velocities)."""
    if p > 0.0:
        state[NPOS] += 1.0
        if state[NPOS] > N_DELAY:
            state[DT] = min(state[DT] * F_INC, state[DT_MAX])
            state[ALPHA] *= F_ALPHA
        return False
    state[NPOS] = 0.0
    state[DT] = max(state[DT] * F_DEC, state[DT_MIN])
    state[ALPHA] = ALPHA_START
    return True


@nb.njit(parallel=True, cache=True)
def kick(pos, vel, force, mass, group, dt, stop):
    """Velocity half of a semi-implicit Euler step; return |v|^2 of the new velocities.

    On ``stop`` the positions first go back half a step (FIRE 2.0's
    correction, so that the system does not keep the overshoot past the point
    where it started to climb) and the velocities are zeroed. |v|^2 is summed
    in fixed blocks, as in :func:`power`.
    """
    n = pos.shape[0]
    nblk = (n + BLOCK - 1) // BLOCK
    part = np.zeros(nblk)
    for blk in nb.prange(nblk):
        v2 = 0.0
        for i in range(blk * BLOCK, min(n, (blk + 1) * BLOCK)):
            if group[i] == 0:
                im = 1.0 / mass[i]
                if stop:
                    for k in range(3):
                        pos[i, k] -= 0.5 * dt * vel[i, k]
                        vel[i, k] = 0.0
                for k in range(3):
                    vel[i, k] += dt * force[i, k] * im
                v2 += vel[i, 0] * vel[i, 0] + vel[i, 1] * vel[i, 1] + vel[i, 2] * vel[i, 2]
        part[blk] = v2
    return sum_blocks(part)


@nb.njit(parallel=True, cache=True)
def drift(pos, vel, force, group, group_vel, dt, alpha, v_norm, f_norm, pos_ref):
    """Mix the velocity towards the force, move; return max displacement^2 since rebuild."""
    mix = alpha * v_norm / f_norm if f_norm > 0.0 else 0.0
    maxd2 = 0.0
    for i in nb.prange(pos.shape[0]):
        g = group[i]
        for k in range(3):
            if g > 0:
                vel[i, k] = group_vel[g, k]
            else:
                vel[i, k] = (1.0 - alpha) * vel[i, k] + mix * force[i, k]
        maxd2 = max(maxd2, drift_one(pos, vel, pos_ref, i, dt))
    return maxd2


@nb.njit(cache=True)
def step(p, state, nl):
    """One FIRE step of the particles ``p`` from the forces at their positions.

    Returns (dt used, max displacement^2 since the neighbour rebuild ``nl``).
    """
    pos, vel, force, mass, group = p.pos, p.vel, p.force, p.mass, p.group
    pw, f2 = power(vel, force, group)
    stop = adapt(state, pw)
    dt = state[DT]
    v2 = kick(pos, vel, force, mass, group, dt, stop)
    maxd2 = drift(pos, vel, force, group, p.group_vel, dt, state[ALPHA], np.sqrt(v2),
                  np.sqrt(f2), nl.pos_ref)
    return dt, maxd2
