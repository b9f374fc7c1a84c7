"""The force pass: each bond evaluated once, then every particle sums its bonds and contacts.

:func:`bond_forces` runs over the bonds and leaves each bond's force vector
and virial share in ``b.push``; :func:`particle_forces` runs over the
particles, each gathering its own bonds' rows (the per-particle bond CSR,
with the sign of the particle's end) and its contacts: no writes to another
particle's force, so no races and the same bits for any thread count. The
Verlet list holds the unbonded pairs only; a broken bond's pair is a contact
reached through the bond CSR, pushing from ``min(L, r_i + r_j)``
(``law.rest_contact``) or from the sphere surfaces. A pair's push is
:mod:`geodem.solver.pairs`'; two bodies' pairs are :mod:`geodem.solver.bodies`'.

Sign convention as :mod:`geodem.solver.forces`. The kernels take the
grouped state and read its arrays once, at the top: inline helpers that read
a named tuple's arrays inside the loop made it several times slower
(measured on the granite specimen), so the helpers take arrays.
"""
import math

import numba as nb

from .bodies import _body_list_contacts
from .forces import bond_elastic_force, outside
from .pairs import _accumulate, _apart, _index, contact_push, elastic_push
from .twins import serial_twin


def _bond_forces(p, b, law, check, virial):
    """:func:`bond_forces`' pass over the bonds."""
    pos, vel = p.pos, p.vel
    bi, bj, kb, rest, cb, intact, bond_f, push = b.i, b.j, b.k, b.rest, b.c, b.intact, \
        b.force, b.push
    limits = b.limits
    over = 0
    for q in nb.prange(bi.shape[0]):
        if not intact[q]:
            continue
        i = _index(bi, q)
        j = _index(bj, q)
        d0 = pos[j, 0] - pos[i, 0]
        d1 = pos[j, 1] - pos[i, 1]
        d2 = pos[j, 2] - pos[i, 2]
        d = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
        inv = 1.0 / d
        n0 = d0 * inv
        n1 = d1 * inv
        n2 = d2 * inv
        f = bond_elastic_force(kb[q], rest[q], d)
        if check:      # the same for every bond (predicted); the test has no branch
            over += 1 if outside(f, limits[q, 0], limits[q, 1]) else 0
        if cb[q] != 0.0:
            vn = (vel[j, 0] - vel[i, 0]) * n0 + (vel[j, 1] - vel[i, 1]) * n1 \
                + (vel[j, 2] - vel[i, 2]) * n2
            f -= cb[q] * vn
        bond_f[q] = f
        push[q, 0] = f * n0
        push[q, 1] = f * n1
        push[q, 2] = f * n2
        if virial:
            push[q, 3] = 0.5 * (f * d)
    return over


bond_pass = nb.njit(parallel=True, cache=True)(_bond_forces)
bond_pass_serial = serial_twin(_bond_forces, "bond_pass_serial")


@nb.njit(cache=True)
def bond_forces(p, b, law, check, virial, serial):
    """Eq. 1 and 5 for every intact bond: ``F = k (L - d) + c dd/dt``; count those over strength.

    Writes the scalar force (positive in compression, dashpot included) to
    ``b.force`` and, for the gather, ``b.push``: ``F n`` (the force on ``b.j``,
    ``n`` the unit normal from ``b.i`` to ``b.j``; on ``b.i`` it is the
    opposite) and, with ``virial``, half ``F d`` (its share of each
    particle's virial; left as it was without). A
    broken bond's row is zero (:func:`~geodem.solver.forces.break_bonds`
    zeroes it), so the gather adds it without a test. With ``check``, returns
    the number of intact bonds whose elastic force is at or over their
    strength (:func:`~geodem.solver.forces.outside` ``b.limits``, set by
    :func:`~geodem.solver.forces.damaged_strengths`: the test of
    :func:`~geodem.solver.forces.bond_breakage_check`), so that a
    step whose bonds all hold needs no second pass over them; 0 without.
    With ``serial`` (one thread), its serial twin (:mod:`geodem.solver.twins`).
    """
    if serial:
        return bond_pass_serial(p, b, law, check, virial)
    return bond_pass(p, b, law, check, virial)


@nb.njit(inline="always")
def _list_contacts(i, acc, nstart, nbr, pos, vel, omega, radius, mass, contact_law, elastic,
                   touched):
    """Add particle ``i``'s Verlet-list contacts to its sums ``acc`` (see :func:`_accumulate`).

    ``touched``: it had a contact the step before (``stats.contacts``, the
    force pass's own count from then).
    """
    if elastic:
        for q in range(nstart[i], nstart[i + 1]):
            j = _index(nbr, q)
            # Touched: a dense packing, where list pairs touch at random, takes
            # no test; else (a bonded specimen, whose list pairs are apart)
            # the test is predicted and skips the force. Either branch on
            # ``touched`` is the same for the whole loop.
            if not touched and _apart(i, j, radius[i] + radius[j], pos):
                continue
            acc = _accumulate(acc, elastic_push(i, j, radius[i] + radius[j], pos, radius,
                                                contact_law[0]))
    else:
        for q in range(nstart[i], nstart[i + 1]):
            j = _index(nbr, q)
            acc = _accumulate(acc, contact_push(i, j, radius[i] + radius[j], pos, vel, omega,
                                                radius, mass, contact_law))
    return acc


@nb.njit(inline="always")
def _any_broken(count, count0):
    """Whether any particle has lost a bond: one pass the compiler vectorises, so that
    until the first break the force pass reads no counts (~1 ns a particle on
    the granite example)."""
    out = False
    for i in range(count.shape[0]):
        out |= count[i] < count0[i]
    return out


@nb.njit(inline="always")
def _bond_gather(i, push, i_first, pb_start, pb_mid, pb_bond, by_i, virial):
    """Particle ``i``'s sum of its bonds' ``push`` rows: ``(fx, fy, fz, half virial)``.

    The bonds it is the i of give the force on their j reversed, then those
    it is the j of. ``by_i``: the bonds are in the order of their i
    (``b.i_first``), so that its i-bonds are the run of bonds
    ``i_first[i] .. i_first[i + 1]`` (the same bonds in the same order as
    the CSR's; read in sequence, no index loaded: 1 ns a particle-step on
    the granite example). ``virial``: sum the rows' fourth column (else 0).
    """
    fx = 0.0
    fy = 0.0
    fz = 0.0
    vir = 0.0
    if by_i:
        for bid in range(i_first[i], i_first[i + 1]):
            fx -= push[bid, 0]
            fy -= push[bid, 1]
            fz -= push[bid, 2]
            if virial:
                vir += push[bid, 3]
    else:
        for q in range(pb_start[i], pb_mid[i]):
            bid = _index(pb_bond, q)
            fx -= push[bid, 0]
            fy -= push[bid, 1]
            fz -= push[bid, 2]
            if virial:
                vir += push[bid, 3]
    for q in range(pb_mid[i], pb_start[i + 1]):
        bid = _index(pb_bond, q)
        fx += push[bid, 0]
        fy += push[bid, 1]
        fz += push[bid, 2]
        if virial:
            vir += push[bid, 3]
    return fx, fy, fz, vir


@nb.njit(inline="always")
def _broken_pairs(i, acc, pairs, motion, rest_contact, contact_law):
    """Add the contacts of particle ``i``'s broken bonds' pairs to its sums ``acc``.

    ``pairs`` is the bond CSR ``(p_start, p_partner, p_bond)`` with the bonds'
    ``intact`` and ``rest``; ``motion`` is ``(pos, vel, omega, radius, mass)``.
    A pair pushes from ``min(L, r_i + r_j)`` with ``rest_contact`` (an IL0
    pair stays as relaxed as its bond left it), else from the surfaces.
    """
    pb_start, pb_partner, pb_bond, intact, rest = pairs
    pos, vel, omega, radius, mass = motion
    for q in range(pb_start[i], pb_start[i + 1]):
        bid = _index(pb_bond, q)
        if not intact[bid]:
            j = _index(pb_partner, q)
            ref = radius[i] + radius[j]
            if rest_contact and rest[bid] < ref:
                ref = rest[bid]
            acc = _accumulate(acc, contact_push(i, j, ref, pos, vel, omega, radius, mass,
                                                contact_law))
    return acc


def _elastic_pass(p, b, nl, law, stats):
    """:func:`particle_forces` of a bonded specimen before its first break: bonds in the
    order of their i, elastic contacts (no damping, no friction), no rotations
    (no torque written), no virial.

    Its own loop, with every choice of the general one a constant: the
    general loop's code for broken pairs, damped or frictional contacts and
    torques, never run here, still cost the particles' loop 1-3 ns a
    particle-step; and a loop this small compiles as well without a
    parallel region (:data:`elastic_pass_serial`, ~1 us a step less).
    """
    pos, radius, force = p.pos, p.radius, p.force
    push, i_first, pb_start, pb_mid, pb_bond = b.push, b.i_first, b.p_start, b.p_mid, b.p_bond
    nstart, nbr = nl.start, nl.nbr
    contacts, max_overlap = stats.contacts, stats.max_overlap
    contact_law = (law.youngs_modulus, 0.0, 0.0)
    for i in nb.prange(radius.shape[0]):
        fx, fy, fz, vir = _bond_gather(i, push, i_first, pb_start, pb_mid, pb_bond, True, False)
        # the elastic law reads no velocities, spins or masses: pos and
        # radius stand in for them
        acc = _list_contacts(i, (fx, fy, fz, 0.0, 0.0, 0.0, 0.0, 0, 0.0), nstart, nbr, pos, pos,
                             pos, radius, radius, contact_law, True, contacts[i] > 0)
        force[i, 0] = acc[0]
        force[i, 1] = acc[1]
        force[i, 2] = acc[2]
        contacts[i] = acc[7]
        max_overlap[i] = acc[8]


elastic_pass = nb.njit(parallel=True, cache=True)(_elastic_pass)
elastic_pass_serial = serial_twin(_elastic_pass, "elastic_pass_serial")


@nb.njit(parallel=True, cache=True)
def general_pass(p, b, nl, law, stats, virial, broken, dt=0.0):
    """:func:`particle_forces` in general: any bond order, contact law, broken bonds,
    bodies (``dt`` [s]: the step, which the bodies' tangential springs integrate over)."""
    pos, vel, omega, radius, mass, force, torque = (p.pos, p.vel, p.omega, p.radius, p.mass,
                                                    p.force, p.torque)
    rest, intact, push, count, count0 = b.rest, b.intact, b.push, b.count, b.count0
    pb_start, pb_mid, pb_partner, pb_bond = b.p_start, b.p_mid, b.p_partner, b.p_bond
    i_first, by_i = b.i_first, b.i_first.shape[0] > 0
    nstart, nbr = nl.start, nl.nbr
    contacts, max_overlap, vir_out = stats.contacts, stats.max_overlap, stats.virial
    rest_contact, rotation = law.rest_contact, law.rotation
    contact_law = (law.youngs_modulus, law.zeta, law.friction)
    elastic = law.zeta == 0.0 and law.friction == 0.0
    bodies, body = law.bodies, p.body
    body_law = (law.youngs_modulus, law.zeta, law.body_friction, law.tangential_ratio)
    motion = (pos, vel, omega, radius, mass)
    for i in nb.prange(radius.shape[0]):
        fx, fy, fz, vir = _bond_gather(i, push, i_first, pb_start, pb_mid, pb_bond, by_i,
                                       virial)
        # the broken bonds' pairs (count0 - count is a particle's broken
        # bonds), then the Verlet list's: two loops, so that the hot one,
        # over the list, has no test of where its pair comes from
        acc = (fx, fy, fz, 0.0, 0.0, 0.0, vir, 0, 0.0)
        if broken and count[i] < count0[i]:
            acc = _broken_pairs(i, acc, (pb_start, pb_partner, pb_bond, intact, rest),
                                (pos, vel, omega, radius, mass), rest_contact, contact_law)
        if bodies:
            acc = _body_list_contacts(i, acc, nl, motion, body, contact_law, body_law, dt)
        else:
            acc = _list_contacts(i, acc, nstart, nbr, pos, vel, omega, radius, mass,
                                 contact_law, elastic, contacts[i] > 0)
        fx, fy, fz, tx, ty, tz, vir, nc, mo = acc
        force[i, 0] = fx
        force[i, 1] = fy
        force[i, 2] = fz
        if rotation:
            torque[i, 0] = tx
            torque[i, 1] = ty
            torque[i, 2] = tz
        contacts[i] = nc
        max_overlap[i] = mo
        if virial:
            vir_out[i] = vir


@nb.njit(cache=True)
def particle_forces(p, b, nl, law, stats, virial, serial, dt=0.0):
    """Sum bond and unbonded-contact forces on every particle.

    Each particle gathers its bonds' ``b.push`` rows (:func:`bond_forces`),
    then the pairs of its broken bonds and then the Verlet list's unbonded
    pairs (:func:`contact_push`; a broken bond's pair pushes from
    ``min(L, r_i + r_j)`` with ``law.rest_contact``). Writes ``p.force``
    (and ``p.torque`` when ``law.rotation``) and, per particle (``stats``):
    the number of particle contacts (bonds are not contacts), the largest
    overlap / smaller radius and, with ``virial``, half the virial trace
    ``sum F d`` of its contacts and bonds (for the mean pressure; left as it
    was without).

    A bonded specimen of elastic contacts whose bonds are in the order of
    their i and all intact, no rotations and no virial asked for, takes
    :func:`_elastic_pass` (its serial twin with ``serial``); everything else
    :func:`general_pass`. Both add the same terms in the same order: the
    same bits.
    """
    broken = _any_broken(b.count, b.count0)
    # not with rotations (frictional walls): the general pass zeroes the
    # torques that wall_contacts then adds to
    if (law.zeta == 0.0 and law.friction == 0.0 and not law.rotation and not broken
            and not virial and not law.bodies and b.i_first.shape[0] > 0):
        if serial:
            elastic_pass_serial(p, b, nl, law, stats)
        else:
            elastic_pass(p, b, nl, law, stats)
    else:
        general_pass(p, b, nl, law, stats, virial, broken, dt)
