"""Metrics a test kind adds to the common ones (:attr:`geodem.scene.kinds.TestKind.metrics`).

Each is a function of the common metrics (:mod:`geodem.analysis.stress_strain`)
and of the history row at the peak (:func:`peak_row`; None without a peak):
the tensile strength under its name, the crushing test's force, contact
areas and contact pressures, the membrane's confinement at the peak.
"""
import numpy as np


def _peak_row_value(column):
    """The history's ``column`` at the peak row (None without a peak)."""
    return lambda m, row: None if row is None else float(row[column])


def _over_contact(which):
    """Peak force over the larger or the mean of the two platens' contact areas."""
    def metric(m, row):
        if row is None:
            return None
        a = (float(row["contact_area_lower_m2"]), float(row["contact_area_upper_m2"]))
        area = max(a) if which == "larger" else 0.5 * (a[0] + a[1])
        return float(row["axial_force_N"]) / area if area > 0 else None
    return metric


#: Metrics a test kind may add (``geodem.scene.kinds.TestKind.metrics``), each
#: from the common ones and the history row at the peak (None without one).
EXTRA_METRICS = {
    # The strength of a tension or Brazilian test is its peak, under its name.
    "specimen_tensile_strength_Pa": lambda m, row: m["peak_stress_Pa"],
    # Crushing (geodem.loadcases.crushing): stress = F / d0^2, strain = platen
    # travel / d0, so Eq. 10's F / d^2 at failure is the peak over (1 - e)^2.
    "peak_force_N": _peak_row_value("axial_force_N"),
    "sigma_char_Pa": lambda m, row: None if m["peak_stress_Pa"] is None else
    m["peak_stress_Pa"] / (1.0 - m["peak_strain"]) ** 2,
    "contact_area_lower_m2": _peak_row_value("contact_area_lower_m2"),
    "contact_area_upper_m2": _peak_row_value("contact_area_upper_m2"),
    "contact_area_mean_m2": lambda m, row: None if row is None else
    0.5 * (float(row["contact_area_lower_m2"]) + float(row["contact_area_upper_m2"])),
    "p_min_Pa": _over_contact("larger"),
    # the membrane's measured confinement where the specimen failed
    # (None where sigma_3 = 0: no membrane, no column)
    "confining_stress_at_peak_Pa": lambda m, row: None if row is None
    or "confining_stress_Pa" not in row.index else float(row["confining_stress_Pa"]),
    "p_avg_Pa": _over_contact("mean"),
    # The paper's breakage strain of a stone: the relative change of the platen
    # distance from the beginning of the loading (its upper platen was lowered
    # onto the stone with a small force first) to failure. Here the beginning
    # is the load onset: before it a stone of few particles may bounce between
    # the platens at no load (a 60-particle stone for 12 % of travel).
    "breakage_strain": lambda m, row: None if m["peak_strain"] is None else
    (m["peak_strain"] - m["load_onset_strain"]) / (1.0 - m["load_onset_strain"]),
}


#: Rows each side of the peak whose median is the contact areas' value there: a single
#: row's area flips with one particle at zero overlap (a crushed stone's 2-particle
#: contact halved from one row to the next).
AREA_WINDOW_ROWS = 2
AREA_COLUMNS = ("contact_area_lower_m2", "contact_area_upper_m2")


def peak_row(history, ip):
    """The history row at the peak, its contact areas the median of the rows around it."""
    row = history.iloc[ip].copy()
    window = history.iloc[max(0, ip - AREA_WINDOW_ROWS): ip + AREA_WINDOW_ROWS + 1]
    for col in AREA_COLUMNS:
        if col in history.columns:
            row[col] = float(np.median(window[col].to_numpy(float)))
    return row
