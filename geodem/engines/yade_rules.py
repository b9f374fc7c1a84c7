"""What the YADE engine cannot reproduce, in one place for the host and the driver.

The host refuses such a scene before anything is packed
(:meth:`geodem.engines.yade.YadeEngine.check_scene`) and such a run
directory before writing it; the driver (``yade_scripts/geodem_yade.py``,
beside which this file is copied as ``yade_rules.py``) refuses a run
directory edited by hand. Stdlib only: YADE's Python imports it too.
"""


def unsupported_settings(friction, damping):
    """Why YADE cannot run a material of ``friction`` under ``damping`` (the damping kind),
    or None: what a scene says before anything is built."""
    if friction != 0.0:
        # YADE's Coulomb contact has an elastic shear spring; the reference's
        # is viscously regularised: they would not agree.
        return ("material.friction > 0 is not reproduced in YADE (the reference solver's "
                "friction is viscously regularised); use friction = 0")
    if damping not in ("local", "none"):
        return (f"solver.damping = {damping!r} (damping.kind): YADE's bonds have no "
                "dashpot; only 'local' (Cundall) or 'none' can be reproduced")
    return None


def unsupported_bed(container, kind, platen_friction):
    """Why YADE cannot run a bed in a ``container`` under the test ``kind`` with the
    platens' ``platen_friction``, or None."""
    if container != "box":
        return (f"bed.container = {container!r}: its planes are not normal to a coordinate "
                "axis, as YADE's walls must be; use 'box'")
    if kind == "sleeper" and platen_friction > 0.0:
        return ("test.platen_friction > 0 on a sleeper: a finite plate is a Python engine "
                "in YADE whose friction is history-free, where the reference's walls of a "
                "bed keep a tangential spring; use 0")
    return None


def unsupported(params, lc=None, bodies=False):
    """Why YADE cannot run with contract ``params`` (and load case ``lc``; a message), or
    None. A bed's gravity, friction between bodies, load cycles and stress limit are
    built (the backend's docstring); ``bodies``: whether particles of two bodies meet
    (:func:`geodem_runtime.laws.bodies_meet`)."""
    why = unsupported_settings(params.material.friction, params.damping.kind)
    if why or lc is None:
        return why
    for p in lc.plates:
        if bodies and p.finite and p.control == "velocity" and p.friction > 0.0:
            return unsupported_bed("box", "sleeper", p.friction)
    return None
