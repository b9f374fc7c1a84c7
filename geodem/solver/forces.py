"""Force kernels, named by the interaction and law they compute.

Sign convention: for a pair (i, j) the unit normal ``n`` points from i to j;
the overlap ``delta`` is positive in compression; a positive normal force
pushes the particles apart (force on i is ``-F n``).
"""
import math

import numba as nb
import numpy as np

PI_HALF = 0.5 * math.pi

MODE_NONE = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2


@nb.njit(parallel=True, cache=True, fastmath=False)
def bond_spring_dashpot(pos, vel, bi, bj, rest, kb, cb, intact, f_out, n_out, fd_out):
    """Eq. 1 for bonds: F = k (L - d) + c d(delta)/dt, for every intact bond.

    Writes the scalar force (dashpot included), the unit normal and the product
    F d (for the virial) of each bond. Broken bonds get F = 0.
    """
    m = bi.shape[0]
    for b in nb.prange(m):
        if not intact[b]:
            f_out[b] = 0.0
            fd_out[b] = 0.0
            continue
        i = bi[b]
        j = bj[b]
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / d
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        f = kb[b] * (rest[b] - d)
        if cb[b] != 0.0:
            vn = (vel[j, 0] - vel[i, 0]) * n0 + (vel[j, 1] - vel[i, 1]) * n1 \
                + (vel[j, 2] - vel[i, 2]) * n2
            f -= cb[b] * vn
        f_out[b] = f
        fd_out[b] = f * d
        n_out[b, 0] = n0
        n_out[b, 1] = n1
        n_out[b, 2] = n2


@nb.njit(parallel=True, cache=True)
def bond_breakage_check(pos, bi, bj, rest, kb, ft, fc, breakable, intact, n_bonds, n_bonds0,
                        alpha, bmax, sum_variant, mode_out):
    """Flag bonds whose elastic force exceeds their strength (Eq. 6-8).

    The strength of a bond is its undamaged force times the progressive
    factor ``(n_i n_j / n_i0 n_j0)^a`` (or the sum variant) with
    ``a = min(alpha (nb_i + nb_j), b)``. With ``alpha == 0`` the factor is 1
    and no damage bookkeeping is read. Sets ``mode_out[b]`` to 1 (tension) or
    2 (compression); returns the number of flagged bonds.
    """
    m = bi.shape[0]
    count = 0
    for b in nb.prange(m):
        mode_out[b] = MODE_NONE
        if not intact[b] or not breakable[b]:
            continue
        i = bi[b]
        j = bj[b]
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        f = kb[b] * (rest[b] - d)
        factor = 1.0
        if alpha > 0.0:
            broken = (n_bonds0[i] - n_bonds[i]) + (n_bonds0[j] - n_bonds[j])
            if broken > 0:
                a = min(alpha * broken, bmax)
                if sum_variant:
                    ratio = (n_bonds[i] + n_bonds[j]) / (n_bonds0[i] + n_bonds0[j])
                else:
                    ratio = (n_bonds[i] * n_bonds[j]) / (n_bonds0[i] * n_bonds0[j])
                factor = ratio ** a
        if f < 0.0 and -f >= ft[b] * factor:
            mode_out[b] = MODE_TENSION
            count += 1
        elif f > 0.0 and f >= fc[b] * factor:
            mode_out[b] = MODE_COMPRESSION
            count += 1
    return count


@nb.njit(parallel=True, cache=True)
def particle_forces(pos, vel, omega, radius, mass, E, mu, zeta, nstart, nbr, nbond, intact,
                    pb_start, pb_bond, bi, bond_f, bond_n, bond_fd, force, torque, contacts,
                    max_overlap_ratio, virial):
    """Sum bond and unbonded-contact forces on every particle (gather, no races).

    Unbonded contacts (pairs without an intact bond) follow Eq. 1-2: repulsive
    linear spring ``k = pi/2 E r_ij`` with an optional dashpot of critical
    damping ratio ``zeta``; friction ``mu > 0`` adds a history-free viscously
    regularised Coulomb force (Haff & Werner 1986) and its torque.

    Also writes, per particle: the number of particle contacts (bonds are not
    contacts), the largest overlap / smaller radius, and half the virial trace
    ``sum F d`` of its contacts and bonds (for the mean pressure).
    """
    n = pos.shape[0]
    use_friction = mu > 0.0
    for i in nb.prange(n):
        fx = 0.0
        fy = 0.0
        fz = 0.0
        tx = 0.0
        ty = 0.0
        tz = 0.0
        vir = 0.0
        nc = 0
        mo = 0.0
        for q in range(pb_start[i], pb_start[i + 1]):
            b = pb_bond[q]
            if not intact[b]:
                continue
            f = bond_f[b]
            vir += 0.5 * bond_fd[b]
            s = -f if bi[b] == i else f
            fx += s * bond_n[b, 0]
            fy += s * bond_n[b, 1]
            fz += s * bond_n[b, 2]
        for q in range(nstart[i], nstart[i + 1]):
            bid = nbond[q]
            if bid >= 0 and intact[bid]:
                continue
            j = nbr[q]
            d0 = pos[j, 0] - pos[i, 0]
            d1 = pos[j, 1] - pos[i, 1]
            d2 = pos[j, 2] - pos[i, 2]
            rs = radius[i] + radius[j]
            dd = d0 * d0 + d1 * d1 + d2 * d2
            if dd >= rs * rs:
                continue
            d = math.sqrt(dd)
            inv = 1.0 / d
            n0 = d0 * inv
            n1 = d1 * inv
            n2 = d2 * inv
            delta = rs - d
            k = PI_HALF * E * 0.5 * rs
            f = k * delta
            vr0 = vel[j, 0] - vel[i, 0]
            vr1 = vel[j, 1] - vel[i, 1]
            vr2 = vel[j, 2] - vel[i, 2]
            vn = vr0 * n0 + vr1 * n1 + vr2 * n2
            meff = 0.0
            if zeta > 0.0 or use_friction:
                meff = mass[i] * mass[j] / (mass[i] + mass[j])
            if zeta > 0.0:
                f -= 2.0 * zeta * math.sqrt(k * meff) * vn
                if f < 0.0:
                    f = 0.0
            fx -= f * n0
            fy -= f * n1
            fz -= f * n2
            vir += 0.5 * f * d
            nc += 1
            ratio = delta / min(radius[i], radius[j])
            if ratio > mo:
                mo = ratio
            if use_friction and f > 0.0:
                # Surface velocity of j relative to i at the contact point.
                ri = radius[i]
                rj = radius[j]
                wx = ri * omega[i, 0] + rj * omega[j, 0]
                wy = ri * omega[i, 1] + rj * omega[j, 1]
                wz = ri * omega[i, 2] + rj * omega[j, 2]
                # -(w x n) is the rotational part for both spheres combined.
                vc0 = vr0 - (wy * n2 - wz * n1)
                vc1 = vr1 - (wz * n0 - wx * n2)
                vc2 = vr2 - (wx * n1 - wy * n0)
                vcn = vc0 * n0 + vc1 * n1 + vc2 * n2
                vt0 = vc0 - vcn * n0
                vt1 = vc1 - vcn * n1
                vt2 = vc2 - vcn * n2
                vt = math.sqrt(vt0 * vt0 + vt1 * vt1 + vt2 * vt2)
                if vt > 0.0:
                    ft = min(mu * f, 2.0 * math.sqrt(k * meff) * vt)
                    g0 = ft * vt0 / vt
                    g1 = ft * vt1 / vt
                    g2 = ft * vt2 / vt
                    fx += g0
                    fy += g1
                    fz += g2
                    # torque = (r_i n) x F_t
                    tx += ri * (n1 * g2 - n2 * g1)
                    ty += ri * (n2 * g0 - n0 * g2)
                    tz += ri * (n0 * g1 - n1 * g0)
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        if use_friction:
            torque[i, 0] = tx
            torque[i, 1] = ty
            torque[i, 2] = tz
        contacts[i] = nc
        max_overlap_ratio[i] = mo
        virial[i] = vir


@nb.njit(cache=True)
def wall_contacts(pos, vel, radius, mass, E, zeta, pw_i, pw_w, wtype, wpoint, wnormal, wvel,
                  wkscale, wradius, wt1, wt2, whalf, force, wall_force, wall_contacts_count,
                  max_overlap_ratio):
    """Repulsive particle-wall contacts for the (particle, wall) pairs near walls.

    Plane walls (type 0) push along their inward normal; a finite plate (half
    extents ``whalf`` along ``wt1``/``wt2`` finite) only touches particles whose
    centre projects inside it. Cylinder walls (type 1, axis ``wnormal`` through
    ``wpoint``, radius ``wradius``) push inward. Stiffness is
    ``wkscale * pi/2 E r_i``. Accumulates the reaction on each wall.
    """
    for w in range(wall_force.shape[0]):
        wall_force[w, 0] = 0.0
        wall_force[w, 1] = 0.0
        wall_force[w, 2] = 0.0
    # Only particles on the wall list can touch a wall; the rest were zeroed
    # at the last rebuild.
    for q in range(pw_i.shape[0]):
        wall_contacts_count[pw_i[q]] = 0
    for q in range(pw_i.shape[0]):
        i = pw_i[q]
        w = pw_w[q]
        r0 = pos[i, 0] - wpoint[w, 0]
        r1 = pos[i, 1] - wpoint[w, 1]
        r2 = pos[i, 2] - wpoint[w, 2]
        a0 = wnormal[w, 0]
        a1 = wnormal[w, 1]
        a2 = wnormal[w, 2]
        if wtype[w] == 0:
            gap = r0 * a0 + r1 * a1 + r2 * a2
            delta = radius[i] - gap
            if delta <= 0.0:
                continue
            if whalf[w, 0] < 1e300:
                s = r0 * wt1[w, 0] + r1 * wt1[w, 1] + r2 * wt1[w, 2]
                t = r0 * wt2[w, 0] + r1 * wt2[w, 1] + r2 * wt2[w, 2]
                if abs(s) > whalf[w, 0] or abs(t) > whalf[w, 1]:
                    continue
            n0 = a0
            n1 = a1
            n2 = a2
        else:
            ax = r0 * a0 + r1 * a1 + r2 * a2
            p0 = r0 - ax * a0
            p1 = r1 - ax * a1
            p2 = r2 - ax * a2
            rho = math.sqrt(p0 * p0 + p1 * p1 + p2 * p2)
            delta = radius[i] - (wradius[w] - rho)
            if delta <= 0.0 or rho == 0.0:
                continue
            n0 = -p0 / rho
            n1 = -p1 / rho
            n2 = -p2 / rho
        k = wkscale[w] * PI_HALF * E * radius[i]
        f = k * delta
        if zeta > 0.0:
            vn = (vel[i, 0] - wvel[w, 0]) * n0 + (vel[i, 1] - wvel[w, 1]) * n1 \
                + (vel[i, 2] - wvel[w, 2]) * n2
            f -= 2.0 * zeta * math.sqrt(k * mass[i]) * vn
            if f < 0.0:
                f = 0.0
        force[i, 0] += f * n0
        force[i, 1] += f * n1
        force[i, 2] += f * n2
        wall_force[w, 0] -= f * n0
        wall_force[w, 1] -= f * n1
        wall_force[w, 2] -= f * n2
        wall_contacts_count[i] += 1
        # Soft walls legitimately allow deep overlaps: judge stability by the
        # overlap a wall of particle stiffness would have under this force.
        ratio = delta * min(1.0, wkscale[w]) / radius[i]
        if ratio > max_overlap_ratio[i]:
            max_overlap_ratio[i] = ratio


def wall_pairs(pos, radius, skin, wtype, wpoint, wnormal, wradius):
    """(particle, wall) pairs within ``skin`` of contact (numpy; at each rebuild)."""
    pi_list, pw_list = [], []
    for w in range(len(wtype)):
        r = pos - wpoint[w]
        a = wnormal[w]
        if wtype[w] == 0:
            gap = r @ a - radius
        else:
            ax = r @ a
            rho = np.linalg.norm(r - ax[:, None] * a, axis=1)
            gap = wradius[w] - rho - radius
        idx = np.nonzero(gap < skin)[0]
        pi_list.append(idx)
        pw_list.append(np.full(len(idx), w))
    if not pi_list:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    return np.concatenate(pi_list).astype(np.int64), np.concatenate(pw_list).astype(np.int64)
