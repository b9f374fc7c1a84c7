"""When a test stops: one rule for every engine.

numpy-free and stdlib only: part of the runtime copied into every engine's
run directory (:mod:`geodem.runtime.loop` uses it).
"""
import math


#: A specimen that loses more than this fraction of its breakable bonds while
#: it settles, before the frame moves, has failed before the test: the run
#: stops there and reports no figures.
SETTLE_FAILURE_FRACTION = 0.05


def settle_failed(broken, n_breakable):
    """True when ``broken`` bonds lost while settling mean the specimen failed before loading."""
    return broken > SETTLE_FAILURE_FRACTION * max(n_breakable, 1)


def settled_kinetic(first_strain, first_kinetic):
    """Kinetic energy the loading did not put in: that of the settled first row (strain 0).

    Particles freed by bonds that broke while settling fly undamped (local
    damping acts on forces) and keep their energy for the whole test; it is
    no inertia of the loading, so the dynamic ratio counts the kinetic
    energy above it. Without a settled row (``settle_steps = 0``): none.
    """
    return float(first_kinetic) if first_strain == 0.0 else 0.0


def breaks_needed(crack_initiation_fraction, n_breakable):
    """Bonds that must break during the loading for cracking (and failure) to count."""
    return max(1, int(math.ceil(crack_initiation_fraction * n_breakable)))


class StopRule:
    """The stop rule of ``loadcase.json``'s ``stop``, fed one history row at a time.

    Strain and stress are in the loading sense (tension negated). The peak it
    tracks is the analysis's: the largest stress among rows whose kinetic
    energy is at most ``dynamic_ratio`` of the frame's work so far, so that
    the impact spike of a collapse (up to three times the strength) neither
    counts as the peak nor lets the run stop while the specimen still
    carries more than its strength.

    Parameters
    ----------
    stop : geodem.runtime.contract.Stop
    dynamic_ratio : float
        ``analysis.dynamic_ratio``.
    volume : float
        ``area_m2 * length_m``: the frame's work is ``volume * integral(s de)``.
    min_breaks : int
        With ``require_breaks``, a stress drop counts only once this many bonds
        broke after the first row (:func:`breaks_needed`, as the analysis).
    """

    def __init__(self, stop, dynamic_ratio, volume, min_breaks):
        self.max_strain = stop.max_strain
        self.max_stress = stop.max_stress_Pa
        # "max_strain": the post-peak curve is wanted, the drop ends nothing.
        self.stops_at_drop = stop.rule == "stress_drop"
        self.drop = stop.drop_fraction
        self.after = stop.min_strain_after_peak
        self.max_steps = stop.max_steps
        self.require_breaks = stop.require_breaks
        self.dynamic_ratio = float(dynamic_ratio)
        self.volume = float(volume)
        self.work = 0.0
        self.last = None
        self.peak = float("-inf")
        self.peak_strain = 0.0
        self.min_breaks = int(min_breaks) if self.require_breaks else 0
        self.broken0 = None
        self.kinetic0 = 0.0

    def update(self, strain, stress, kinetic, broken):
        """Take one row; return the stop reason (``max_strain``, ``max_stress``,
        ``stress_drop``) or None.

        With ``stop.rule = "max_strain"`` only the strain (and the step
        budget, the loop's) ends the run.
        """
        if self.last is not None:
            e0, s0 = self.last
            self.work += self.volume * 0.5 * (stress + s0) * (strain - e0)
        self.last = (strain, stress)
        if self.broken0 is None:
            self.broken0 = broken        # bonds lost while settling are no failure
            self.kinetic0 = settled_kinetic(strain, kinetic)
        kinetic = max(kinetic - self.kinetic0, 0.0)
        if self.work > 0 and kinetic <= self.dynamic_ratio * self.work and stress > self.peak:
            self.peak, self.peak_strain = stress, strain
        if strain > self.max_strain:
            return "max_strain"
        if self.max_stress > 0 and stress >= self.max_stress:
            return "max_stress"
        if (self.stops_at_drop and self.peak > 0 and broken - self.broken0 >= self.min_breaks
                and strain - self.peak_strain >= self.after and stress < self.drop * self.peak):
            return "stress_drop"
        return None
