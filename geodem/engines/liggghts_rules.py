"""What the LIGGGHTS deck (written by the host) and its driver must agree on, in one place.

What the LIGGGHTS engine cannot reproduce (:func:`unsupported`): the host
refuses such a run before writing anything
(:meth:`geodem.engines.liggghts.LiggghtsEngine.write`), and the driver
refuses a run directory edited by hand (``geodem_liggghts.py``, beside which
this file is copied as ``liggghts_rules.py``); messages
name the scene key, with the contract field behind it. And the deck's names
of the load case's groups and plates (:func:`group_id`, :func:`plate_id`),
and the pressure plates' servo settings (:func:`servo_kp`).
"""
import math

import numpy as np

try:
    from ..runtime.laws import contact_stiffness
except ImportError:   # a copy beside the LIGGGHTS driver, in a run directory
    from geodem_runtime.laws import contact_stiffness

#: A servo plate's speed limit as a fraction of LIGGGHTS' bound ``skin / (2 dt)``.
SERVO_SPEED_MARGIN = 0.9
#: An unloaded servo plate's target force, as a fraction of its full load.
SERVO_IDLE = 1e-9


def group_id(k):
    """The deck's group of the load case's ``k``-th glued group (molecule ID ``k + 1``)."""
    return f"g{k + 1}"


def plate_id(w):
    """The deck's mesh of the load case's ``w``-th plate (its STL file ``{id}.stl``)."""
    return f"p{w + 1}"


def skin(params, radius):
    """The deck's neighbour skin [m]: ``solver.skin`` mean radii, as the reference's."""
    return params.solver.skin * float(np.mean(radius))


def servo_speed_limit(params, radius):
    """A servo plate's ``vel_max``: LIGGGHTS requires ``vel_max < skin / (2 dt)``."""
    return SERVO_SPEED_MARGIN * skin(params, radius) / (2.0 * params.timestep_s)


def servo_target(force, full):
    """The servo's ``target_val`` for a plate pushed by ``force`` [N]: LIGGGHTS refuses 0,
    so an unloaded plate gets ``SERVO_IDLE`` of its full load ``full`` (a free mass)."""
    return max(float(force), SERVO_IDLE * float(full))


def servo_mobility(plate, pos, radius, youngs_modulus):
    """A pressure plate's servo mobility ``G`` [m/(N s)]: its speed per newton of net force.

    LIGGGHTS' servo is a controller, not a body: with ``kp`` alone (the
    reference's plate is a point mass, which its integral term could be,
    but LIGGGHTS resets that integral at every change of the target, so a
    ramped pressure would restart the plate from rest each time) the plate
    moves along its normal at ``v = G (pA + F.n)``. ``G = 1 / sqrt(m K)``
    gives it the point mass's response time ``sqrt(m / K)`` on ``K``, the
    summed contact stiffness of the particles the plate covers at the start
    (centres within a mean diameter of its plane and over its rectangle; at
    least the largest particle's). Stable while ``G K dt < 1``: the plate's
    ``K`` over its mass is far below a particle's (it is soft and heavier).
    """
    pos = np.asarray(pos, float)
    radius = np.asarray(radius, float)
    n = np.asarray(plate.normal, float)
    rel = pos - np.asarray(plate.point, float)
    near = np.abs(rel @ n) < 2.0 * float(radius.mean())
    if plate.finite:
        t1 = np.asarray(plate.tangent, float)
        t2 = np.cross(n, t1)
        h1, h2 = plate.half_extents
        near &= (np.abs(rel @ t1) <= h1) & (np.abs(rel @ t2) <= h2)
    k = contact_stiffness(youngs_modulus, radius, plate.stiffness_scale)
    stiffness = max(float(k[near].sum()), float(k.max()))
    return 1.0 / math.sqrt(float(plate.mass_kg) * stiffness)


def servo_kp(target, vel_max, mobility):
    """The servo's proportional gain for a plate of ``mobility`` pushed by ``target`` [N].

    LIGGGHTS' servo sets the plate's speed along its axis to ``-vel_max (kp
    e + ki sum(e dt) + kd de/dt) / |sp|`` with ``e = sp - F.n`` and ``sp =
    -target``: with ``ki = kd = 0`` and ``kp = G target / vel_max`` that is
    ``v = G (target + F.n)``, whatever the target (set with it).
    """
    return float(mobility) * float(target) / float(vel_max)


def unsupported_settings(friction, damping):
    """Why LIGGGHTS cannot run a material of ``friction`` under ``damping`` (the damping
    kind), or None: what a scene says before anything is built."""
    if friction != 0.0:
        return ("material.friction > 0 is not reproduced in LIGGGHTS (the reference solver's "
                "friction is viscously regularised); use friction = 0")
    if damping not in ("local", "none"):
        return (f"solver.damping = {damping!r} (damping.kind): LIGGGHTS' harmonic "
                "bonds have no dashpot; only 'local' (Cundall) or 'none' can be reproduced")
    return None


def unsupported(lc, params, bodies=False):
    """Why LIGGGHTS cannot run ``lc`` with ``params`` (a message), or None.

    ``bodies``: whether particles of two bodies meet (a bed;
    :func:`geodem_runtime.laws.bodies_meet` of the specimen's ``body``). Then gravity,
    the bodies' and the frictional walls' tangential springs (LIGGGHTS' ``tangential
    history``, the reference's spring there), load cycles and the stress limit are built.
    """
    why = unsupported_settings(params.material.friction, params.damping.kind)
    if why:
        return why
    for p in lc.plates:
        if p.seated or (p.friction > 0.0 and not bodies):
            return (f"plate {p.name!r}: seated or frictional platens are not built for LIGGGHTS "
                    "(use test.frame = 'glued', or test.platen_friction = 0 on unseated platens)")
    return None
