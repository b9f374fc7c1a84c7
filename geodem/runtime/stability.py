"""When a run has blown up: one rule for every engine.

numpy only (part of the runtime copied into every engine's run directory).
An explicit integrator whose time step is above the critical one of the
stiffest mode does not fail loudly: the mode's amplitude grows by a factor
per step, particles fly apart at speeds no test loads them at, and an engine
that only looks for non-finite numbers can run on for thousands of steps and
hand back a history of debris (YADE did, with ``status = "no_data"`` in a
result.json). The shared loop therefore judges every history row with
:func:`instability`, and the reference solver's kernels apply the same
:data:`~geodem.runtime.laws.MAX_STEP_TRAVEL` every ``solver.check_interval`` steps.
"""
import numpy as np

from .laws import MAX_STEP_TRAVEL


def instability(pos, vel, radius, dt):
    """Why the state ``pos``, ``vel`` (N, 3) integrated with step ``dt`` has blown up,
    or None.

    Non-finite positions or velocities, or a particle that moves more than
    :data:`MAX_STEP_TRAVEL` of its radius in one step (``|v| dt / r``).
    Relative to each particle's radius and the time step, so that the rule
    is the same at any scale and modulus.
    """
    if not np.isfinite(pos).all():
        return "non-finite positions"
    if not np.isfinite(vel).all():
        return "non-finite velocities"
    if len(radius) == 0:
        return None
    travel = float((np.sqrt((vel * vel).sum(axis=1)) * dt / radius).max())
    if travel > MAX_STEP_TRAVEL:
        return (f"a particle moved {travel:.3g} of its radius in one step (limit "
                f"{MAX_STEP_TRAVEL:g}; time step {dt:.3e} s): the time step is above the "
                "critical one or the loading too violent")
    return None
