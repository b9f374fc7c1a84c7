"""Crack initiation as rock laboratories measure it (geodem.analysis.cracking): Martin's
crack volumetric strain, the reversal of the volumetric strain, the first break, on
synthetic histories with known answers, and their order on a real granite UCS run."""
import json

import numpy as np
import pandas as pd
import pytest

from geodem.analysis.cracking import CRACK_STRAIN_TOLERANCE, CRACK_STRESS_KEYS
from geodem.analysis.stress_strain import Analysis, stress_strain_metrics

E = 60e9
NU = 0.25
PEAK = E * 0.003
VOLUME = 2e-6
BREAKABLE = 1000
SETTINGS = Analysis((0.1, 0.5), 0.005, 1e-2, 1e-3, (), 0.5)
VOLUMETRIC = CRACK_STRESS_KEYS[:2]


def ucs(rows, dilation=None, breaks=None, quasi=1e-5, noise=0.0, sign=1.0):
    """A failed UCS history: linear to PEAK over ``rows`` rows, then a collapse.

    The middle third strains as the frame; its lateral strain (positive when the
    specimen widens) is Poisson's NU times the axial one plus half of
    ``dilation(s)``, so that the volumetric strain is the elastic one less
    ``dilation``. ``breaks``: bonds broken per pre-peak row (settling in row 0).
    ``sign = -1``: the same pulled (direct tension's history sense).
    """
    e = np.linspace(0.0, 0.003, rows)
    s = E * e
    d = np.zeros(rows) if dilation is None else dilation(s)
    lateral = NU * e + 0.5 * d
    if noise:
        lateral = lateral + noise * np.random.default_rng(7).standard_normal(rows)
    ke = quasi * VOLUME * 0.5 * E * e ** 2
    br = np.zeros(rows, int) if breaks is None else np.asarray(breaks)
    tail_e = 0.003 + 1e-5 * np.arange(1, 11)
    tail_s = PEAK * np.array([1.1, 3.0, 2.0, 1.0, 0.4, 0.2, 0.1, 0.1, 0.1, 0.1])
    tail_ke = VOLUME * 0.5 * PEAK * 0.003 * np.array([0.3, 0.9, 1.2, 1.0, 0.8, 0.7, 0.6,
                                                       0.5, 0.5, 0.5])
    e, s = sign * np.concatenate([e, tail_e]), sign * np.concatenate([s, tail_s])
    lateral = sign * np.concatenate([lateral, np.full(10, lateral[-1])])
    n = len(e)
    return pd.DataFrame({
        "step": np.arange(n) * 100, "time_s": np.arange(n) * 1e-6, "axial_strain": e,
        "axial_strain_mid": e, "lateral_strain": lateral,
        "axial_force_N": s * 1e-4, "axial_stress_Pa": s,
        "bonds_broken_tension": np.concatenate([br, np.full(10, br[-1] + 500)]),
        "bonds_broken_compression": np.zeros(n, int), "bonds_broken_cluster": np.zeros(n, int),
        "kinetic_energy_J": 2 * np.concatenate([ke, tail_ke]),
        "kinetic_energy_nonaffine_J": np.concatenate([ke, tail_ke])})


def metrics(h, kind="uniaxial_compression"):
    return stress_strain_metrics(h, kind, SETTINGS, BREAKABLE, VOLUME)


def reversing(onset=0.55 * PEAK, reversal=0.8 * PEAK):
    """A dilation growing with the square of the stress beyond ``onset``:
    eps_v = (1 - 2 nu) s / E - A ((s - onset) / (peak - onset))^2 is largest at
    onset + (1 - 2 nu) (peak - onset)^2 / (2 A E), set to ``reversal``."""
    amount = (1 - 2 * NU) * (PEAK - onset) ** 2 / (2 * E * (reversal - onset))
    return dilating(onset, amount, 2.0)


def dilating(onset, amount, power):
    """Dilation from ``onset`` on, ``amount`` (a strain) at the peak, as a power of the
    stress beyond the onset."""
    return lambda s: amount * np.clip((s - onset) / (PEAK - onset), 0.0, None) ** power


@pytest.mark.parametrize("rows", [301, 61])
def test_crack_initiation_from_the_crack_volumetric_strain_finds_a_known_onset(rows):
    """Elastic (nu = 0.25) up to 0.6 of the peak, then dilating linearly in the stress:
    sigma_ci is where the crack volumetric strain leaves the band of
    CRACK_STRAIN_TOLERANCE times its value at the peak, i.e. the onset plus that
    fraction of the rest of the way to the peak, within 0.5 % of the peak, at either row
    spacing (the crossing is interpolated), with the lateral strain noisy."""
    onset = 0.6 * PEAK
    m = metrics(ucs(rows, dilating(onset, 2e-4, 1.0), noise=2e-7))
    assert m["status"] == "ok" and m["poisson_ratio"] == pytest.approx(NU, abs=1e-2)
    expected = onset + CRACK_STRAIN_TOLERANCE * (PEAK - onset)
    assert m["crack_initiation_volumetric_stress_Pa"] == pytest.approx(expected,
                                                                        abs=0.005 * PEAK)
    assert m["crack_initiation_volumetric_stress_Pa"] >= onset - 0.005 * PEAK
    # dilatant: Martin's sign; no warning of a compactive departure
    assert m["crack_volumetric_strain_at_peak"] == pytest.approx(-2e-4, rel=0.05)
    assert not any("compactive" in w for w in m["warnings"])
    assert "crack_initiation_volumetric_stress_Pa" not in m["crack_measure_reasons"]


def test_the_band_is_never_inside_the_linear_stages_own_wander():
    """The middle third's volumetric strain wanders in the linear stage (here two
    periods of a cosine, 0.2 of the dilation at the peak, over the elastic window: no
    bias of E or nu): the departure is where the dilation leaves that wander, not where
    it reaches 5 % of its value at the peak, and a dilation within it is none."""
    onset, amount, wander = 0.6 * PEAK, 2e-4, 0.2 * 2e-4

    def dilation(s):
        window = (s >= 0.1 * PEAK) & (s <= 0.5 * PEAK)
        cosine = wander * np.cos(2 * np.pi * (s - 0.1 * PEAK) / (0.2 * PEAK)) * window
        return dilating(onset, amount, 1.0)(s) + cosine
    m = metrics(ucs(301, dilation))
    assert m["crack_initiation_volumetric_stress_Pa"] == pytest.approx(
        onset + 0.2 * (PEAK - onset), abs=0.01 * PEAK)
    m = metrics(ucs(301, lambda s: dilation(s) - dilating(onset, 0.9 * amount, 1.0)(s)))
    assert m["crack_initiation_volumetric_stress_Pa"] is None
    assert "within the linear stage's own scatter" in m["crack_measure_reasons"][
        "crack_initiation_volumetric_stress_Pa"]


def test_the_onset_does_not_move_with_the_row_spacing():
    onset = 0.6 * PEAK
    got = [metrics(ucs(rows, dilating(onset, 2e-4, 1.0)))["crack_initiation_volumetric_stress_Pa"]
           for rows in (301, 61)]
    assert got[0] == pytest.approx(got[1], rel=1e-6)


@pytest.mark.parametrize("rows", [301, 61])
def test_crack_damage_is_the_reversal_of_the_volumetric_strain(rows):
    """A volumetric strain whose maximum is at 0.8 of the peak (:func:`reversing`):
    sigma_cd is there (within the row spacing), above sigma_ci (the onset plus the
    square root of the tolerance of the rest of the way: the dilation is quadratic),
    below the peak."""
    onset, reversal = 0.55 * PEAK, 0.8 * PEAK
    m = metrics(ucs(rows, reversing(onset, reversal)))
    step = PEAK / (rows - 1)
    assert m["crack_damage_stress_Pa"] == pytest.approx(reversal, abs=step)
    ci = m["crack_initiation_volumetric_stress_Pa"]
    assert ci == pytest.approx(onset + CRACK_STRAIN_TOLERANCE ** 0.5 * (PEAK - onset),
                               abs=0.005 * PEAK)
    assert ci < m["crack_damage_stress_Pa"] < m["peak_stress_Pa"]


def test_first_break_leaves_out_the_bonds_broken_while_settling():
    """Three bonds broke while the specimen settled (the first row): the first break of
    the loading is the one recorded at row 200, at its stress; the bond-count crack
    initiation (5 bonds of the loading) comes with the collapse, at the peak."""
    rows = 301
    breaks = np.full(rows, 3)
    breaks[200:] = 4
    m = metrics(ucs(rows, breaks=breaks))
    e = np.linspace(0.0, 0.003, rows)
    assert m["bonds_broken_before_loading"] == 3
    assert m["first_break_stress_Pa"] == pytest.approx(E * e[200])
    assert m["crack_initiation_stress_Pa"] == pytest.approx(PEAK)
    assert "first_break_stress_Pa" not in m["crack_measure_reasons"]


def test_the_failure_block_gives_each_crack_stress_over_the_peak():
    from geodem.analysis.failure import failure_measures
    rows = 301
    breaks = np.full(rows, 3)
    breaks[200:] = 4
    h = ucs(rows, reversing(), breaks=breaks)
    m = metrics(h)
    assert None not in [m[k] for k in CRACK_STRESS_KEYS], m["crack_measure_reasons"]
    f = failure_measures(h, np.zeros((0, 3)), m, 2, 1e-3, BREAKABLE)
    for key, ratio in (("first_break_stress_Pa", "first_break_over_peak"),
                       ("crack_damage_stress_Pa", "crack_damage_over_peak"),
                       ("crack_initiation_volumetric_stress_Pa",
                        "crack_initiation_volumetric_over_peak"),
                       ("crack_initiation_stress_Pa", "crack_initiation_over_peak")):
        assert f[ratio] == pytest.approx(m[key] / m["peak_stress_Pa"]), ratio
    assert f["first_break_over_peak"] == pytest.approx(200 / 300)


def test_under_confinement_the_elastic_part_is_of_the_deviator_and_the_stresses_sigma_1():
    """A triaxial history is the same curves shifted by sigma_3 = 10 MPa (the strains
    count from the confined state): the elastic volumetric strain is of sigma_1 -
    sigma_3, so each crack stress is the unconfined one plus sigma_3."""
    import dataclasses
    breaks = np.full(301, 3)
    breaks[200:] = 4
    h = ucs(301, reversing(), breaks=breaks)
    base = metrics(h)
    confined = h.assign(axial_stress_Pa=h["axial_stress_Pa"] + 10e6)
    m = stress_strain_metrics(confined, "triaxial_compression",
                              dataclasses.replace(SETTINGS, confinement_Pa=10e6), BREAKABLE,
                              VOLUME)
    for key in CRACK_STRESS_KEYS:
        assert m[key] == pytest.approx(base[key] + 10e6, rel=1e-9), key


@pytest.mark.parametrize("kind", ["brazilian", "direct_tension"])
def test_no_volumetric_measures_where_the_test_is_no_compression(kind):
    m = metrics(ucs(301, dilating(0.6 * PEAK, 2e-4, 1.0),
                    sign=-1.0 if kind == "direct_tension" else 1.0), kind)
    assert m["status"] == "ok"
    for key in VOLUMETRIC:
        assert m[key] is None
        assert "compression test" in m["crack_measure_reasons"][key]


def test_no_volumetric_measures_without_the_middle_thirds_strains():
    h = ucs(301, dilating(0.6 * PEAK, 2e-4, 1.0)).drop(columns=["axial_strain_mid",
                                                                 "lateral_strain"])
    m = metrics(h)
    assert m["status"] == "ok"
    for key in VOLUMETRIC:
        assert m[key] is None and "lateral_strain" in m["crack_measure_reasons"][key]


def test_no_crack_measures_without_failure_and_none_from_a_dynamic_loading():
    h = ucs(301, dilating(0.6 * PEAK, 2e-4, 1.0)).iloc[:301]      # never collapses
    m = metrics(h)
    assert m["status"] == "no_failure"
    for key in CRACK_STRESS_KEYS:
        assert m[key] is None and "no failure" in m["crack_measure_reasons"][key]
    m = metrics(ucs(301, dilating(0.6 * PEAK, 2e-4, 1.0), quasi=5e-3))
    assert m["status"] == "ok" and m["quasi_static"]["ok"] is False
    for key in VOLUMETRIC:
        assert m[key] is None and "not quasi-static" in m["crack_measure_reasons"][key]


def test_no_departure_and_no_reversal_in_an_elastic_middle_third():
    """Elastic to the peak: the crack volumetric strain never leaves zero and the
    volumetric strain still grows at the peak: both None, each with its reason."""
    m = metrics(ucs(301))
    assert m["status"] == "ok"
    assert m["crack_initiation_volumetric_stress_Pa"] is None
    assert "no departure" in m["crack_measure_reasons"]["crack_initiation_volumetric_stress_Pa"]
    assert m["crack_damage_stress_Pa"] is None
    assert "no reversal" in m["crack_measure_reasons"]["crack_damage_stress_Pa"]


def test_a_compactive_departure_is_reported_with_a_warning():
    """The middle third shortening beyond its elastic line (compaction, as the bonds
    crushed in compression give): sigma_ci is where it begins, and a warning says
    it is no dilatancy."""
    m = metrics(ucs(301, lambda s: -dilating(0.6 * PEAK, 2e-4, 1.0)(s)))
    assert m["crack_volumetric_strain_at_peak"] == pytest.approx(2e-4, rel=0.05)
    assert m["crack_initiation_volumetric_stress_Pa"] == pytest.approx(
        0.6 * PEAK + CRACK_STRAIN_TOLERANCE * 0.4 * PEAK, abs=0.005 * PEAK)
    assert any("compactive" in w for w in m["warnings"])


def test_the_bond_count_label_gives_the_runs_fraction():
    from geodem.report.paper import paper_rows
    from geodem.scene.kinds import get_kind
    m = {"kind": "uniaxial_compression", "crack_initiation_fraction": 0.05}
    m.update({row.metric: 1.0 for row in get_kind("uniaxial_compression").table_rows()})
    labels = [label for label, _, _ in paper_rows(m)]
    assert "crack initiation (5.00% bonds) [MPa]" in labels
    assert {"crack initiation (crack vol. strain) [MPa]",
            "crack damage (vol. strain reversal) [MPa]", "first break [MPa]"} <= set(labels)


def test_a_granite_ucs_run_orders_its_crack_stresses(examples_dir, tmp_path):
    """The granite UCS example (1000 particles: smaller prisms are sub-isostatic, with no
    Poisson's ratio) loaded to the stress drop: first break and Martin's crack
    initiation and damage exist and are ordered below the peak."""
    from geodem.cli.main import main
    out = tmp_path / "ucs"
    assert main(["run", str(examples_dir / "granite_ucs.toml"), "-o", str(out), "--quiet",
                 "--set", "test.stop=stress_drop", "--set", "test.vtk_strains=[]"]) == 0
    m = json.loads((out / "result.json").read_text())
    assert m["status"] == "ok", m["warnings"]
    peak = m["peak_stress_Pa"]
    ci, cd, first = (m[k] for k in CRACK_STRESS_KEYS)
    assert None not in (ci, cd, first), m["crack_measure_reasons"]
    assert 0 < first <= peak and 0 < ci <= cd <= peak
    assert m["crack_initiation_stress_Pa"] <= peak
    assert m["failure"]["first_break_over_peak"] == pytest.approx(first / peak)
