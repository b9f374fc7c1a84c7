"""The contact and bond laws and the time-step rule, written once for every engine.

Arithmetic only (standard library; :func:`stiffest_links` takes numpy
arrays): each law works on floats and, unless its docstring says scalars
only, element by element on numpy arrays, and the reference solver compiles
the same functions with numba (``numba.njit(inline="always")(contact_stiffness)``),
so that the reference solver, the packing, the bond network and the YADE
and LIGGGHTS runtimes (which get a copy of this file) cannot drift apart:
Eq. 2 (:func:`contact_stiffness`), Eq. 6 (:func:`breaks_in_tension`,
:func:`breaks_in_compression`, :func:`break_mode`, and as an interval
:func:`force_limits` / :func:`outside`; the section :func:`bond_area`), Eq. 7/8
(:func:`progressive_factor`), the option of a confinement-dependent strength
(:func:`particle_pressure`, :func:`confinement_strength`,
:func:`confined_strength`; docs/model_options.md), a sphere's mass
(:func:`sphere_mass`) and Cundall's local damping (:func:`local_damping`).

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


def sphere_mass(density, radius):
    """Mass of a sphere, ``rho 4/3 pi r^3`` [kg].

    Evaluated as ``((rho (4/3)) pi) r**3``. numpy evaluates ``r**3`` on an
    array with its own ``pow`` and numba compiles it as ``(r r) r``: the
    two may differ in the last bit, which is why the reference solver takes
    every particle's mass from this function in numpy (the packing's growth
    kernel, :func:`geodem.solver.integrate.grow`, multiplies ``r`` in one
    factor at a time, see there).

    Parameters
    ----------
    density : float
        [kg/m^3].
    radius : float or array
        [m].

    Returns
    -------
    float or array
        [kg].
    """
    return density * (4.0 / 3.0) * math.pi * radius ** 3


#: Eq. 6's modes, as the bond-breakage logs record them (0: the bond holds).
MODE_NONE = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2


def breaks_in_tension(f, strength_tension):
    """Eq. 6 in tension: the bond is pulled (``f < 0``) at or over its strength.

    ``f`` is the bond's elastic force, positive in compression;
    ``strength_tension`` its (damaged) tensile strength as a force,
    ``R_mT pi r_ij^2`` times :func:`progressive_factor`. ``&``, not ``and``:
    no branch, and element by element on numpy arrays. A zero force breaks
    nothing, whatever the strength.
    """
    return (f < 0.0) & (-f >= strength_tension)


def breaks_in_compression(f, strength_compression):
    """Eq. 6 in compression: the bond is pushed (``f > 0``) at or over its strength.

    As :func:`breaks_in_tension`, with ``R_mC pi r_ij^2`` times the factor.
    """
    return (f > 0.0) & (f >= strength_compression)


def break_mode(f, strength_tension, strength_compression):
    """Eq. 6: the mode in which a bond of elastic force ``f`` breaks, or MODE_NONE.

    Scalars only. Parameters as :func:`breaks_in_tension` and
    :func:`breaks_in_compression`; returns :data:`MODE_TENSION`,
    :data:`MODE_COMPRESSION` or :data:`MODE_NONE` where the bond holds.
    """
    if breaks_in_tension(f, strength_tension):
        return MODE_TENSION
    if breaks_in_compression(f, strength_compression):
        return MODE_COMPRESSION
    return MODE_NONE


def bond_area(r_ij):
    """Eq. 6's bond section ``pi r_ij^2`` [m^2], ``r_ij = (r_i + r_j) / 2``.

    Written ``pi (r_ij r_ij)``: the same bits in numpy (whose ``r**2`` is
    ``r r``) and numba. Eq. 6's breaking forces are ``R_m`` times it
    (:func:`geodem.construct.bonding.make_bonds`), and so is the confinement
    term of :func:`confinement_strength`.
    """
    return math.pi * (r_ij * r_ij)


def particle_pressure(virial, radius):
    """A particle's mean stress from its intact bonds, compression positive [Pa].

    ``p_i = (1 / (3 V_i)) sum_b f_b |d_b| / 2`` with ``V_i = 4/3 pi r_i^3``:
    the trace over three of the particle's Love-Weber stress
    ``(1 / V_i) sum_c x_c (x) f_c``, each bond's force ``f_b`` (elastic, ``k (L - d)``,
    positive in compression) acting at the midpoint of the branch ``d_b``
    between the two centres (so that a bond adds the same ``f_b |d_b| / 2`` to
    both particles: the share of the virial ``F d / 2`` the reference solver
    sums for the mean pressure). Over the particle's own volume, not a cell's:
    the stress in the grain, about ``1 / (1 - porosity)`` times the specimen's
    mean stress. Bonds only (no contacts), so that every engine can compute it
    from positions and bond data alone.

    Parameters
    ----------
    virial : float or array
        ``sum_b 0.5 (f_b |d_b|)`` over the particle's intact bonds [N m], summed in the
        order of its bonds (those it is the ``i`` of, then the ``j`` of, each in bond
        order).
    radius : float or array
        r_i [m]. ``3 V_i = 4 pi r^3``, evaluated as ``(4 pi) (r r r)`` (the same bits
        in numpy and numba).
    """
    return virial / (4.0 * math.pi * (radius * radius * radius))


def confinement_strength(friction, p_i, p_j, r_ij):
    """The confinement term of a bond's breaking forces: ``tan(phi_b) max(0, p_ij) pi r_ij^2`` [N].

    After Wang & Tonon (2009, IJRMMS 46:1124-1135), whose bond strength
    depends on the stress state in a Mohr-Coulomb way: here, for a
    normal-only bond, strength = cohesion (Eq. 6) + normal stress x friction
    coefficient, the normal stress being the compressive mean stress
    ``p_ij = (p_i + p_j) / 2`` of its two particles (:func:`particle_pressure`)
    and the coefficient ``tan(phi_b)`` (``friction``; 0: off, and the term is
    0). ``max(0, m)`` is written ``0.5 (m + |m|)``, exact for finite ``m``
    and element by element on arrays. docs/model_options.md.
    """
    m = 0.5 * (p_i + p_j)
    return friction * (0.5 * (m + abs(m))) * bond_area(r_ij)


def confined_strength(strength, factor, confinement):
    """A bond's breaking force with the options: ``w F + c``.

    ``strength`` is Eq. 6's force (``R_m pi r_ij^2``, with a scattered bond's
    factor already in it), ``factor`` Eq. 7/8's :func:`progressive_factor`
    ``w`` and ``confinement`` the :func:`confinement_strength` ``c``. The
    damage weakens the cohesive part only: in the cohesion-weakening
    friction-strengthening reading of Lac du Bonnet granite (Hajiabdolmajid,
    Kaiser & Martin 2002, IJRMMS 39:731-741) damage destroys cohesion while
    the frictional strength stays, and ``p_ij`` already falls as a particle
    loses its bonds. With ``c = 0`` (the paper's model) it is ``w F`` to the bit.
    """
    return strength * factor + confinement


#: The least positive double: a strength of zero (or less) is the limit
#: ``-+TINY``, so that ``f <= -TINY`` is ``f < 0`` (see :func:`force_limits`).
TINY = 5e-324


def force_limits(strength_tension, strength_compression):
    """Eq. 6 as an interval: ``(lo, hi)`` with :func:`break_mode` not MODE_NONE exactly
    where ``f <= lo`` or ``f >= hi`` (:func:`outside`).

    ``lo = -st``: a force at or below it is a pull (``f < 0``) at or over the
    strength, since ``st > 0``; a strength of zero or less is taken as
    :data:`TINY`, whose negative the least pull reaches and ``-0.0`` does not
    (a zero force breaks nothing, as in :func:`break_mode`). Scalars only;
    ``tests/unit/test_bonds.py`` checks the equivalence on the edge cases.
    """
    return -max(strength_tension, TINY), max(strength_compression, TINY)


def outside(f, lo, hi):
    """Whether ``f`` is outside the open interval ``(lo, hi)`` of :func:`force_limits`
    (false for NaN), without a branch: the bond breaks by Eq. 6.

    The reference solver's bond pass tests every bond in every step this
    way, with the limits taken once per break (two comparisons instead of
    four, and no branch on whether a bond is pulled or pushed, which
    changes from bond to bond and step to step).
    """
    return (f <= lo) | (f >= hi)


def progressive_factor(n_i, n_j, n_i0, n_j0, alpha, bmax, sum_variant):
    """Eq. 7/8: a bond's strength over its undamaged one, from its particles' intact bonds.

    ``(n_i n_j / (n_i0 n_j0))^a`` (or ``((n_i + n_j) / (n_i0 + n_j0))^a``
    with ``sum_variant``), ``a = min(alpha (nb_i + nb_j), b)``, ``nb`` the
    broken bonds ``n(0) - n``; exactly 1 while none broke (no power taken).
    Scalars only (the numpy engine calls it once per distinct set of counts,
    :class:`geodem.runtime.breakage.BreakageEngine`).

    Parameters
    ----------
    n_i, n_j : int
        Intact bonds of the two particles now (``progressive.count`` says which).
    n_i0, n_j0 : int
        The same at t = 0.
    alpha, bmax : float
        Eq. 8's ``alpha`` and ``b``.
    sum_variant : bool
        Eq. 7 with the sum in place of the product.

    Returns
    -------
    float
        The factor that Eq. 6's strengths are multiplied by.
    """
    broken = (n_i0 - n_i) + (n_j0 - n_j)
    if broken <= 0:
        return 1.0
    a = min(alpha * broken, bmax)
    if sum_variant:
        ratio = (n_i + n_j) / (n_i0 + n_j0)
    else:
        ratio = (n_i * n_j) / (n_i0 * n_j0)
    return ratio ** a


def local_damping_factors(lam):
    """Cundall's local damping factors ``(1 - lam, 1 + lam)``: what a force is multiplied by
    while it accelerates the motion and while it brakes it (:func:`local_damping`).

    ``lam`` is the damping coefficient in [0, 1). Also the numbers the
    LIGGGHTS deck is written with (:mod:`geodem.engines.liggghts_deck`).
    """
    return 1.0 - lam, 1.0 + lam


def local_damping(f, v, im, dt, lam):
    """Cundall's local damping of one force component, exactly as YADE's NewtonIntegrator.

    The force ``f`` on a degree of freedom of velocity ``v`` and inverse mass
    ``im`` is scaled by ``1 - lam sign(s)``, ``s = f (v + f im dt/2)``:
    reduced while it accelerates the motion, increased while it brakes it,
    unchanged where ``s = 0`` (``sign(0) = 0``, as YADE's ``math::sign``).
    Scalars only.

    ``f (1 - lam sign(s))`` is ``f (1 - lam)``, ``f (1 + lam)`` or ``f``, the
    same bits (``lam * +-1`` and ``1 - (-lam)`` are exact): two selects of
    loop-invariant factors instead of the sign as a float times lam
    (integration 12.6 -> 10.7 ns a particle on the granite example). Not
    branches: the sign flips from step to step and particle to particle.
    Written as one nested conditional, the selects compiled to branches,
    which a state at rest predicts and a moving one does not (the whole
    step 10 ns slower).
    """
    s = f * (v + 0.5 * dt * f * im)
    accelerating, braking = local_damping_factors(lam)
    up = accelerating if s > 0.0 else 1.0
    return f * (braking if s < 0.0 else up)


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


def wall_contact_velocity(ri, v, w, u, n):
    """Velocity of a particle's contact point on a wall, relative to the wall.

    ``v`` and ``w`` are the particle's velocity and angular velocity, ``u``
    the wall's velocity, ``n`` the wall's unit normal into the specimen (the
    contact point is at ``-r_i n``), each a 3-tuple: ``v + w x (-r_i n) - u``.
    The friction on the particle is minus :func:`regularised_coulomb` of it,
    with ``c = 2 sqrt(k m_i)``.
    """
    return (v[0] - ri * (w[1] * n[2] - w[2] * n[1]) - u[0],
            v[1] - ri * (w[2] * n[0] - w[0] * n[2]) - u[1],
            v[2] - ri * (w[0] * n[1] - w[1] * n[0]) - u[2])


def block_contact(r, n, t1, t2, half, ri):
    """A particle's overlap with a finite plate that is a solid rectangle (a sleeper) and
    the contact's unit normal into the specimen, ``(delta, n0, n1, n2)``; ``delta <= 0``:
    no contact.

    ``r`` is the centre relative to the plate's point, ``n`` its normal into the
    specimen, ``t1``, ``t2`` its in-plane axes and ``half`` its half extents along them
    (3-tuples, a 2-tuple), ``ri`` the radius. Where the centre projects inside the
    rectangle the contact is its face's (``ri - r.n`` along ``n``); beyond, its closest
    point on the rectangle's edge or corner, along the line from there to the centre,
    as LIGGGHTS' mesh contact. The face rule alone (a finite pressure plate's, which
    tile a membrane) let a particle slide under a sleeper's edge and appear at once
    overlapping by three radii: the run blew up.
    """
    a = r[0] * t1[0] + r[1] * t1[1] + r[2] * t1[2]
    b = r[0] * t2[0] + r[1] * t2[1] + r[2] * t2[2]
    h = r[0] * n[0] + r[1] * n[1] + r[2] * n[2]
    ca = min(max(a, -half[0]), half[0])
    cb = min(max(b, -half[1]), half[1])
    if ca == a and cb == b:
        return ri - h, n[0], n[1], n[2]
    d0 = (a - ca) * t1[0] + (b - cb) * t2[0] + h * n[0]
    d1 = (a - ca) * t1[1] + (b - cb) * t2[1] + h * n[1]
    d2 = (a - ca) * t1[2] + (b - cb) * t2[2] + h * n[2]
    dist = math.sqrt(d0 * d0 + d1 * d1 + d2 * d2)
    if dist == 0.0:
        return 0.0, n[0], n[1], n[2]
    return ri - dist, d0 / dist, d1 / dist, d2 / dist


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


def stable_timestep(radius, mass, youngs_modulus, wall_scale, bond_i, bond_j, bond_k, safety):
    """``safety * min sqrt(m / k)`` over particles, ``k`` their stiffest possible link
    (:func:`stiffest_links`): the time step every engine is given."""
    k = stiffest_links(radius, youngs_modulus, wall_scale, bond_i, bond_j, bond_k)
    return float(safety * oscillation_time(mass, k).min())


def bodies_meet(body):
    """Whether particles of two bodies may meet (``body`` (N,) ids, -1: none): then their
    contacts, and the frictional walls', take the tangential spring with history and the
    particles do not spin (the reference solver's ``Simulation``, YADE's backend)."""
    return len({int(b) for b in body if b >= 0}) > 1

