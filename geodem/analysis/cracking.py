"""When a compressed specimen starts to crack: four definitions side by side.

The stress-strain analysis (:mod:`geodem.analysis.stress_strain`) hands over
the deviator ``s`` (``sigma_1 - sigma_3``, loading sense), the quasi-static
rows, the peak row and the rows of its elastic window; these measures are
read on those rows only, so none reports a stress the specimen did not carry
in (near) equilibrium before its peak. A rock laboratory reads crack
initiation off the strains (Martin 1993, Lac du Bonnet granite; Martin &
Chandler 1994); a bonded-particle model can also count its broken bonds.
The two are different numbers: each result.json key names its definition.

How each number is measured
---------------------------
- **Crack initiation, bond count** (``crack_initiation_stress_Pa``): the
  stress of the first row where the number of bonds broken during the
  loading reaches ``crack_initiation_fraction`` (default 0.5 %) of the
  specimen's breakable bonds (at least one bond): the onset of sustained
  cracking rather than the first isolated break. Where that row is dynamic
  (cracking starts as the collapse), the stress of the last quasi-static row
  before it; where it comes after the peak, the peak (a falling-branch
  stress is no initiation).
- **First break** (``first_break_stress_Pa``): the same with one bond: the
  stress of the row where the first bond broke during the loading (bonds
  broken while the specimen settled, the first row's count, are not of the
  loading), the last quasi-static row up to it where it is dynamic.
- **Volumetric strain** of the middle third, compression positive:
  ``eps_v = eps_a,mid - 2 eps_l`` (history's ``axial_strain_mid`` is
  positive in compression, ``lateral_strain`` positive when the specimen
  widens: :data:`geodem.runtime.signals.SIGNALS`), from the first row (the
  settled or confined state).
- **Crack volumetric strain** (Martin 1993): ``eps_v`` less its elastic
  part ``(1 - 2 nu) / E_mid * s`` (deviatoric loading from the frame's start:
  the confinement of a triaxial test was applied before the first row), with
  the middle third's own ``youngs_modulus_mid_Pa`` and ``poisson_ratio``,
  fitted on the same particles' strains over the elastic window; then less
  its mean over that window, the linear stage, which is its zero (the first
  rows carry the frame's start-up jolt, a laboratory specimen its crack
  closure). Negative is dilatant (opening cracks add volume); its value at
  the peak is ``crack_volumetric_strain_at_peak``.
- **Crack initiation, crack volumetric strain**
  (``crack_initiation_volumetric_stress_Pa``, Martin's sigma_ci): where the
  crack volumetric strain departs from zero for good: among the
  quasi-static rows up to the peak, the last one inside the band
  ``CRACK_STRAIN_TOLERANCE`` (5 %) times its value at the peak, on the side
  of that value, and the next one beyond it; the stress where the strain
  crosses the band's edge, interpolated linearly between the two (so the
  number does not move with the history's row spacing). The band is never
  narrower than the linear stage's own scatter (the largest crack
  volumetric strain over the elastic window, where it is zero on average);
  withheld where the value at the peak lies within that scatter: no
  departure stands out before the peak.
- **Crack damage** (``crack_damage_stress_Pa``, sigma_cd): the stress where
  ``eps_v`` reverses, i.e. the row of its largest value (most compaction)
  among the quasi-static rows up to the peak; withheld where that is the peak
  row itself (still compacting at the peak: no reversal before it).

The volumetric measures exist for the kinds whose
:attr:`~geodem.scene.kinds.TestKind.volumetric` is set (uniaxial and
triaxial compression), for runs that failed, were quasi-static
(``quasi_static.ok``: in a dynamic loading the middle third's strains carry
inertia) and whose middle third has an elastic line (its modulus and a
Poisson's ratio in [-1, 0.5]: a sub-isostatic network widens faster than it
shortens, and its volumetric strain falls from the first rows). Every measure that is None has its reason in
``crack_measure_reasons``. The stresses are reported as sigma_1 (the
caller adds sigma_3 back); their ratios to the peak are in result.json's
``failure`` (:mod:`geodem.analysis.failure`).
"""
import math
from typing import NamedTuple

import numpy as np

#: The crack volumetric strain has departed where it lies beyond this fraction
#: of its value at the peak (and stays there up to the peak). Martin reads the
#: departure by eye on a plot whose scale is set by the pre-peak curve; one
#: twentieth of that scale is a departure such a plot shows, and as a fraction
#: of the curve's own size the criterion holds whatever the specimen's strains
#: and however many rows record them (never inside the linear stage's own
#: scatter, though: volumetric_initiation).
CRACK_STRAIN_TOLERANCE = 0.05
#: A crack volumetric strain at the peak below this fraction of the middle
#: third's axial strain there is the float roundoff of the strains, not a
#: departure (an exactly elastic history leaves ~1e-16 of it).
STRAIN_RESOLUTION = 1e-6
#: The stresses of this module in result.json, and their ratios to the peak
#: in ``failure`` (the bond-count crack initiation's ratio is
#: ``crack_initiation_over_peak``, the same rule).
CRACK_STRESS_KEYS = ("crack_initiation_volumetric_stress_Pa", "crack_damage_stress_Pa",
                     "first_break_stress_Pa")
RATIO_KEYS = {k: k.replace("_stress_Pa", "_over_peak") for k in CRACK_STRESS_KEYS}
_VOLUMETRIC = CRACK_STRESS_KEYS[:2]


class Loading(NamedTuple):
    """The rows of a failed test that the crack measures read.

    ``s``: the deviator per row (loading sense); ``loading``: bonds broken
    during the loading (the settled state's count taken off); ``calm``: the
    quasi-static rows; ``ip``: the peak row; ``window``: the rows of the
    elastic window (E and Poisson's ratio were fitted on them).
    """
    s: np.ndarray
    loading: np.ndarray
    calm: np.ndarray
    ip: int
    window: np.ndarray


def breaks_reached(rows, need):
    """Stress where the bonds broken during the loading first reach ``need``, or nan.

    The stress of the last quasi-static row up to that row (the row itself
    where it is quasi-static); the peak where it comes after the peak.
    """
    if rows.loading[-1] < need:
        return math.nan
    # Cracking that reaches the threshold only after the peak started as
    # the collapse: crack initiation is the peak, never a falling-branch row.
    k = min(int(np.argmax(rows.loading >= need)), rows.ip)
    before = rows.calm[rows.calm <= k]
    return float(rows.s[before[-1]]) if len(before) else math.nan


def volumetric_strain(history):
    """The middle third's volumetric strain per row, compression positive (module doc)."""
    return (history["axial_strain_mid"].to_numpy(float)
            - 2.0 * history["lateral_strain"].to_numpy(float))


def crack_volumetric_strain(eps_v, s, youngs_modulus, poisson_ratio, window):
    """``eps_v`` less its elastic part, zero over the rows ``window`` (module doc)."""
    crack = eps_v - (1.0 - 2.0 * poisson_ratio) / youngs_modulus * s
    return crack - float(np.mean(crack[window]))


def volumetric_initiation(eps_v, rows, youngs_modulus, poisson_ratio):
    """Martin's sigma_ci: (stress, crack volumetric strain at the peak, reason).

    The stress is None where no departure stands out (the reason says why);
    see the module doc for the band and the interpolation.
    """
    if len(rows.window) < 2:
        return None, None, "fewer than two quasi-static rows in the elastic window"
    cv = crack_volumetric_strain(eps_v, rows.s, youngs_modulus, poisson_ratio, rows.window)
    at_peak = float(cv[rows.ip])
    # The linear stage's own scatter: a middle third of a few hundred
    # particles wanders by ~2e-5 with no bond broken (seed 2 of the granite
    # example); a band inside it would call that wander a departure.
    scatter = float(np.max(np.abs(cv[rows.window])))
    band = max(CRACK_STRAIN_TOLERANCE * abs(at_peak), scatter)
    floor = STRAIN_RESOLUTION * abs(float(eps_v[rows.ip]))
    if abs(at_peak) <= max(scatter, floor):
        return None, at_peak, (
            f"the crack volumetric strain at the peak ({at_peak:.3g}) is within the linear "
            f"stage's own scatter ({scatter:.3g}): no departure from zero stands out "
            "before the peak")
    pre = rows.calm[rows.calm <= rows.ip]
    y = np.sign(at_peak) * cv[pre]            # toward the peak's value positive
    inside = np.nonzero(y <= band)[0]         # the window's rows are among them
    k_in, k_out = pre[inside[-1]], pre[inside[-1] + 1]
    t = (band - y[inside[-1]]) / (y[inside[-1] + 1] - y[inside[-1]])
    return float(rows.s[k_in] + t * (rows.s[k_out] - rows.s[k_in])), at_peak, None


def crack_damage(eps_v, rows):
    """sigma_cd: (stress of the volumetric strain's reversal, reason); see the module doc."""
    pre = rows.calm[rows.calm <= rows.ip]
    k = int(pre[np.argmax(eps_v[pre])])
    if k == rows.ip:
        return None, ("the middle third's volumetric strain still grew (compacted) at the "
                      "peak: no reversal before it")
    return float(rows.s[k]), None


def _volumetric_gate(history, spec, elastic, quasi_ok):
    """Why the volumetric measures cannot be read on this run, or None."""
    if not spec.volumetric:
        return (f"the {spec.label} has no lateral strain of a compressed middle third "
                "(the volumetric measures are those of a compression test)")
    missing = [c for c in ("axial_strain_mid", "lateral_strain") if c not in history]
    if missing:
        return f"the history has no {' and no '.join(missing)} column"
    E, nu = elastic
    if E is None or nu is None or not E > 0:
        # A middle third without a Poisson's ratio in [-1, 0.5] does not deform
        # as one solid (a sub-isostatic network widens faster than it shortens):
        # its volumetric strain falls from the first rows, no reversal of a rock.
        return ("no elastic line of the middle third: its modulus or Poisson's ratio is "
                "not reported (see the warnings)")
    if not quasi_ok:
        return ("not quasi-static (quasi_static.ok is false): the middle third's strains "
                "carry the inertia of the loading")
    return None


def crack_measures(history, spec, rows, elastic, failed, quasi_ok):
    """The first-break and volumetric crack measures of one test (module doc).

    Parameters
    ----------
    history : DataFrame
        history.csv rows.
    spec : geodem.scene.kinds.TestKind
        The test's kind (is it one with volumetric measures?).
    rows : Loading or None
        The rows of the loading (None where the run did not fail).
    elastic : (float or None, float or None)
        The middle third's modulus and Poisson's ratio (None where not
        reported).
    failed, quasi_ok : bool
        Whether the specimen failed (status ok) and the quasi-static check.

    Returns
    -------
    dict
        :data:`CRACK_STRESS_KEYS` (deviator: the caller adds sigma_3),
        ``crack_volumetric_strain_at_peak``, ``crack_strain_tolerance`` and
        ``crack_measure_reasons`` ({key: why it is None}).
    """
    out = {k: None for k in CRACK_STRESS_KEYS}
    out.update(crack_volumetric_strain_at_peak=None,
               crack_strain_tolerance=CRACK_STRAIN_TOLERANCE)
    if not failed:
        out["crack_measure_reasons"] = dict.fromkeys(
            CRACK_STRESS_KEYS, "no failure: no peak to measure before")
        return out
    why = {}
    first = breaks_reached(rows, 1)
    if math.isfinite(first):
        out["first_break_stress_Pa"] = first
    else:
        why["first_break_stress_Pa"] = "no quasi-static row up to the first break"
    gate = _volumetric_gate(history, spec, elastic, quasi_ok)
    if gate is not None:
        why.update(dict.fromkeys(_VOLUMETRIC, gate))
    else:
        eps_v = volumetric_strain(history)
        out["crack_damage_stress_Pa"], why["crack_damage_stress_Pa"] = crack_damage(eps_v, rows)
        (out["crack_initiation_volumetric_stress_Pa"], out["crack_volumetric_strain_at_peak"],
         why["crack_initiation_volumetric_stress_Pa"]) = volumetric_initiation(
            eps_v, rows, *elastic)
    out["crack_measure_reasons"] = {k: v for k, v in why.items() if v is not None}
    return out


def compaction_warning(measures):
    """A warning where the crack volumetric strain at the peak is compactive, or None.

    Martin's cracks open and dilate the rock; a positive crack volumetric
    strain is the middle third shortening beyond its elastic line (bonds
    crushed in compression, a softening at an unchanged Poisson's ratio).
    """
    at_peak = measures["crack_volumetric_strain_at_peak"]
    if measures["crack_initiation_volumetric_stress_Pa"] is None or not at_peak > 0:
        return None
    return (f"the crack volumetric strain at the peak is compactive (+{at_peak:.3g}), not "
            "the dilatancy of opening cracks that Martin's sigma_ci marks: "
            "crack_initiation_volumetric_stress_Pa is where the middle third begins to "
            "compact beyond its elastic line")
