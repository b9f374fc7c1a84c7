"""What the YADE engine cannot reproduce, in one place for the host and the driver.

The host refuses such a scene before anything is packed
(:meth:`geodem.engines.yade.YadeEngine.check_scene`) and such a run
directory before writing it; the driver (``yade_scripts/geodem_yade.py``,
beside which this file is copied as ``yade_rules.py``) refuses a run
directory edited by hand. Stdlib only: YADE's Python imports it too.
"""


try:
    from ..runtime.contract import bed_parts, not_built
except ImportError:          # in a run directory, beside the runtime's copy
    from geodem_runtime.contract import bed_parts, not_built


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


def unsupported(params, lc=None):
    """Why YADE cannot run with contract ``params`` (and load case ``lc``; a message), or
    None."""
    return unsupported_settings(params.material.friction, params.damping.kind) \
        or not_built("YADE", bed_parts(params, lc))
