"""Stress-strain metrics on synthetic histories: the peak, the quasi-static check, the status,
Poisson's ratio, and the analysis settings contract (no solver needed)."""
import dataclasses

import numpy as np
import pandas as pd
import pytest

from geodem.analysis.stress_strain import (SETTLE_FAILURE_FRACTION, Analysis, dynamic_ratio, stress_strain_metrics)
from geodem.errors import ParseError
from geodem.scene.kinds import KINDS

E = 60e9
VOLUME = 2e-6
SETTINGS = Analysis((0.1, 0.5), 0.005, 1e-2, 1e-3, (), 0.5)


def history(strain, stress, kinetic, breaks=None, lateral=None, mid=None, sign=1.0):
    n = len(strain)
    breaks = np.zeros(n, int) if breaks is None else np.asarray(breaks)
    return pd.DataFrame({
        "step": np.arange(n) * 100, "time_s": np.arange(n) * 1e-6,
        "axial_strain": sign * np.asarray(strain),
        "axial_strain_mid": sign * np.asarray(strain if mid is None else mid),
        "lateral_strain": np.zeros(n) if lateral is None else np.asarray(lateral),
        "axial_force_N": sign * np.asarray(stress) * 1e-4,
        "axial_stress_Pa": sign * np.asarray(stress),
        "bonds_broken_tension": breaks, "bonds_broken_compression": np.zeros(n, int),
        "bonds_broken_cluster": np.zeros(n, int), "kinetic_energy_J": 2 * np.asarray(kinetic),
        "kinetic_energy_nonaffine_J": np.asarray(kinetic)})


def brittle(spike=3.0, quasi=1e-5):
    """Linear to 180 MPa at 0.3 %, then a collapse whose frame force spikes to ``spike`` x peak."""
    e = np.linspace(0, 0.003, 301)
    s = E * e
    w = VOLUME * 0.5 * E * e ** 2
    ke = quasi * w
    breaks = np.zeros(301, int)
    tail_e = 0.003 + 1e-5 * np.arange(1, 11)
    tail_s = E * 0.003 * np.array([1.1, spike, 2.0, 1.0, 0.4, 0.2, 0.1, 0.1, 0.1, 0.1])
    tail_ke = VOLUME * 0.5 * E * 0.003 ** 2 * np.array([0.3, 0.9, 1.2, 1.0, 0.8, 0.7, 0.6,
                                                         0.5, 0.5, 0.5])
    return (np.concatenate([e, tail_e]), np.concatenate([s, tail_s]),
            np.concatenate([ke, tail_ke]), np.concatenate([breaks, np.full(10, 500)]))


def test_dynamic_ratio_is_kinetic_over_the_frames_work():
    e = np.array([0.0, 1e-3, 2e-3])
    s = np.array([0.0, 1e8, 2e8])
    r = dynamic_ratio(e, s, np.array([1.0, 2.0, 3.0]), 1e-6)
    assert np.isinf(r[0])
    assert r[1] == pytest.approx(2.0 / (1e-6 * 0.5 * 1e8 * 1e-3))
    assert r[2] == pytest.approx(3.0 / (1e-6 * 2e8 * 2e-3 / 2))


@pytest.mark.parametrize("spike", [1.5, 3.0, 10.0])  # frame force over the strength
def test_the_peak_ignores_the_impact_spike_of_the_collapse(spike):
    e, s, ke, br = brittle(spike)
    m = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS, 1000,
                              VOLUME)
    assert m["status"] == "ok"
    assert m["peak_stress_Pa"] == pytest.approx(E * 0.003)
    assert m["peak_strain"] == pytest.approx(0.003)
    assert m["peak_stress_raw_Pa"] == pytest.approx(max(spike, 2.0) * E * 0.003)
    assert m["youngs_modulus_Pa"] == pytest.approx(E, rel=1e-9)
    assert m["quasi_static"]["ok"] is True
    # crack initiation falls in the collapse: the last quasi-static stress before it
    assert m["crack_initiation_stress_Pa"] == pytest.approx(E * 0.003)


def test_a_dynamic_loading_is_flagged():
    e, s, ke, br = brittle(quasi=5e-3)
    m = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS, 1000,
                              VOLUME)
    q = m["quasi_static"]
    assert q["ok"] is False and q["kinetic_over_work_before_peak"] == pytest.approx(5e-3)


def test_a_specimen_that_never_fails_has_no_peak():
    e = np.linspace(0, 0.003, 301)
    s = E * e
    m = stress_strain_metrics(history(e, s, 1e-5 * VOLUME * 0.5 * E * e ** 2),
                              "uniaxial_compression", SETTINGS, 1000, VOLUME)
    assert m["status"] == "no_failure"
    assert m["peak_stress_Pa"] is None and m["breakage_strain"] is None
    assert m["crack_initiation_stress_Pa"] is None
    assert m["max_stress_Pa"] == pytest.approx(E * 0.003)
    assert m["youngs_modulus_Pa"] == pytest.approx(E, rel=1e-9)


def test_a_specimen_broken_before_loading_has_no_figures():
    e, s, ke, br = brittle()
    br = br + int(SETTLE_FAILURE_FRACTION * 1000) + 1
    m = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS, 1000,
                              VOLUME)
    assert m["status"] == "failed_before_loading"
    assert m["peak_stress_Pa"] is None and m["youngs_modulus_Pa"] is None
    assert m["bonds_broken_before_loading"] == br[0]


@pytest.mark.parametrize("kind,sign", [("uniaxial_compression", 1.0), ("direct_tension", -1.0)])
def test_poisson_ratio_is_positive_in_compression_and_tension(kind, sign):
    """nu = 0.2: the specimen widens when compressed and narrows when pulled."""
    e, s, ke, br = brittle()
    mid = 1.3 * e   # the middle strains more than the frame says (glued ends)
    lateral = sign * 0.2 * mid   # expansion in compression, contraction in tension
    h = history(e, s, ke, br, lateral=lateral, mid=mid, sign=sign)
    m = stress_strain_metrics(h, kind, SETTINGS, 1000, VOLUME)
    assert m["poisson_ratio"] == pytest.approx(0.2, rel=1e-9)
    if kind == "direct_tension":
        assert m["specimen_tensile_strength_Pa"] == pytest.approx(E * 0.003)


@pytest.mark.parametrize("kind", [k for k in KINDS if k not in ("crushing",
                                                                 "triaxial_compression")])
def test_each_kind_gets_the_metrics_it_declares(kind):
    """Extra metrics (the tensile strength) and the material strain follow geodem.scene.kinds.
    (Crushing reads its contact-area columns: tests/unit/test_crushing.py.)"""
    spec = KINDS[kind]
    e, s, ke, br = brittle()
    h = history(e, s, ke, br, lateral=0.2 * e * spec.loading_sign, sign=spec.loading_sign)
    m = stress_strain_metrics(h, kind, SETTINGS, 1000, VOLUME)
    assert m["peak_stress_Pa"] == pytest.approx(E * 0.003)
    # the keys of the same curve in the compression sense (this history's own sign
    # read as compression peaks at zero stress: a failure at the onset, no metrics)
    plain = history(e, s, ke, br, lateral=0.2 * e)
    extra = set(m) - set(stress_strain_metrics(plain, "uniaxial_compression", SETTINGS, 1000,
                                               VOLUME))
    assert extra == set(spec.metrics)
    for name in spec.metrics:
        assert m[name] == m["peak_stress_Pa"]
    if spec.strain_is_material:
        assert m["youngs_modulus_Pa"] == pytest.approx(E, rel=1e-6)
        assert m["poisson_ratio"] == pytest.approx(0.2, rel=1e-6)
    else:   # platen travel: no modulus, Poisson's ratio or breakage strain
        assert m["youngs_modulus_Pa"] is None and m["poisson_ratio"] is None
        assert m["breakage_strain"] is None and m["initial_stress_Pa"] is None


def test_a_confined_test_is_judged_on_its_deviator_and_reports_sigma_1():
    """sigma_3 = 200 MPa under the brittle curve: the same failure, peak + sigma_3, and the
    measured confinement at the peak. Read as sigma_1 alone, the collapse to 218 MPa of a
    380 MPa peak would not count as failure (drop_fraction 0.5)."""
    e, s, ke, br = brittle()
    base = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS,
                                 1000, VOLUME)
    h = history(e, s + 200e6, ke, br)
    h["confining_stress_Pa"] = 199.9e6
    conf = dataclasses.replace(SETTINGS, confinement_Pa=200e6)
    m = stress_strain_metrics(h, "triaxial_compression", conf, 1000, VOLUME)
    assert m["status"] == "ok"
    assert m["peak_stress_Pa"] == pytest.approx(base["peak_stress_Pa"] + 200e6)
    assert m["deviator_peak_Pa"] == pytest.approx(base["peak_stress_Pa"])
    assert m["youngs_modulus_Pa"] == pytest.approx(base["youngs_modulus_Pa"])
    assert m["crack_initiation_stress_Pa"] == pytest.approx(
        base["crack_initiation_stress_Pa"] + 200e6)
    assert m["residual_stress_Pa"] == pytest.approx(base["residual_stress_Pa"] + 200e6)
    assert m["confining_stress_at_peak_Pa"] == 199.9e6 and m["confinement_Pa"] == 200e6
    plain = stress_strain_metrics(h, "triaxial_compression", SETTINGS, 1000, VOLUME)
    assert plain["status"] == "no_failure" and plain["peak_stress_Pa"] is None


def test_a_residual_strength_that_has_not_levelled_off_is_warned_about():
    """The brittle curve's tail is flat at 0.1 x peak: no warning. The same tail rising
    back to the peak at the end of the run: the residual is given, with a warning."""
    e, s, ke, br = brittle()
    flat = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS,
                                 1000, VOLUME)
    assert flat["residual_stress_Pa"] == pytest.approx(0.1 * E * 0.003)
    assert not any("levelled" in w for w in flat["warnings"])
    rising = s.copy()
    rising[-4:] = E * 0.003 * np.array([0.2, 0.4, 0.7, 1.0])
    m = stress_strain_metrics(history(e, rising, ke, br), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["residual_stress_Pa"] is not None
    assert any("not levelled off" in w for w in m["warnings"])


def test_analysis_settings_come_from_the_typed_load_case(contract_loadcase):
    lc = contract_loadcase
    lc = dataclasses.replace(lc, analysis=dataclasses.replace(lc.analysis,
                                                              quasi_static_limit=1e-3))
    assert Analysis.from_loadcase(lc) == SETTINGS


def test_the_run_directory_doc_lists_the_history_columns(repo_root):
    from geodem.engines.rundir import HISTORY_COLUMNS
    doc = (repo_root / "docs" / "run_directory.md").read_text()
    assert all(f"`{c}" in doc for c in HISTORY_COLUMNS)


def test_the_stop_rule_ignores_the_impact_spike():
    """It stops once the stress falls below drop x the quasi-static peak, not the spike's."""
    from geodem.runtime.stop import StopRule
    e, s, ke, br = brittle(spike=3.0)
    from geodem.runtime.contract import Stop
    rule = StopRule(stop_section("stress_drop"), 1e-2, VOLUME, 5)
    reasons = [rule.update(*row) for row in zip(e, s, ke, br)]
    k = next(i for i, r in enumerate(reasons) if r)
    assert reasons[k] == "stress_drop" and rule.peak == pytest.approx(E * 0.003)
    assert s[k] < 0.5 * E * 0.003 and s[k - 1] >= 0.5 * E * 0.003


def stop_section(rule, max_strain=0.01):
    from geodem.runtime.contract import Stop
    return Stop(rule=rule, max_strain=max_strain, drop_fraction=0.5, min_strain_after_peak=0.0,
                max_steps=10 ** 6, require_breaks=True)


def test_the_max_strain_rule_loads_past_the_failure_to_the_stated_strain():
    """stop.rule = max_strain: the post-peak curve is recorded up to max_strain, and the
    analysis still finds the failure (the drop) in it."""
    from geodem.runtime.stop import StopRule
    e, s, ke, br = brittle()
    limit = e[-2]                  # 4e-5 past the drop below half the peak
    rule = StopRule(stop_section("max_strain", limit), 1e-2, VOLUME, 5)
    reasons = [rule.update(*row) for row in zip(e, s, ke, br)]
    k = next(i for i, r in enumerate(reasons) if r)
    assert reasons[k] == "max_strain" and e[k] > limit >= e[k - 1]
    assert min(s[:k]) < 0.5 * rule.peak          # it went through the drop without stopping
    m = stress_strain_metrics(history(e[:k + 1], s[:k + 1], ke[:k + 1], br[:k + 1]),
                              "uniaxial_compression", SETTINGS, 1000, VOLUME)
    assert m["status"] == "ok" and m["peak_stress_Pa"] == pytest.approx(E * 0.003)


def test_the_frames_start_jolt_shifts_neither_e_nor_the_breakage_strain():
    """The first rows carry the frame's start (a stress growing with the rate): left out."""
    e, s, ke, br = brittle()
    s = s.copy()
    ke = ke.copy()
    s[1:4] += 30e6
    ke[1:4] = 1.0          # dynamic rows
    m = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS, 1000,
                              VOLUME)
    assert m["youngs_modulus_Pa"] == pytest.approx(E, rel=1e-9)
    assert m["initial_stress_Pa"] == pytest.approx(0.0, abs=1e-6 * E * 0.003)
    assert m["breakage_strain"] == pytest.approx(m["peak_strain"], rel=1e-9)


def test_an_il1_preload_is_the_intercept_and_counts_in_the_breakage_strain():
    e, s, ke, br = brittle()
    pre = 50e6
    m = stress_strain_metrics(history(e, s + pre, ke, br), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["initial_stress_Pa"] == pytest.approx(pre, rel=1e-6)
    assert m["breakage_strain"] == pytest.approx(0.003 + pre / E, rel=1e-6)


def test_an_impossible_poisson_ratio_is_not_reported():
    e, s, ke, br = brittle()
    h = history(e, s, ke, br, lateral=2.0 * e, mid=e)
    m = stress_strain_metrics(h, "uniaxial_compression", SETTINGS, 1000, VOLUME)
    assert m["poisson_ratio"] is None
    assert any("Poisson" in w for w in m["warnings"])


def test_a_drop_with_fewer_breaks_than_crack_initiation_is_no_failure():
    e, s, ke, br = brittle()
    m = stress_strain_metrics(history(e, s, ke, np.minimum(br, 2)), "uniaxial_compression",
                              SETTINGS, 1000, VOLUME)   # 0.5 % of 1000 = 5 bonds needed
    assert m["status"] == "no_failure"


def test_compare_warns_about_other_specimens_and_runs_without_a_result():
    from types import SimpleNamespace as NS
    from geodem.analysis.compare import comparison_warnings
    a = NS(metrics={"n_particles": 300, "specimen": {"build_key": "k1"}, "status": "ok"})
    same = NS(metrics={"n_particles": 300, "specimen": {"build_key": "k1"}, "status": "ok"})
    other = NS(metrics={"n_particles": 200, "specimen": {"build_key": "k2"},
                        "status": "no_failure"})
    assert comparison_warnings(a, same) == []
    w = comparison_warnings(a, other)
    assert len(w) == 2 and "different specimens" in w[0] and "B has no result" in w[1]
    # the content decides where both runs have it: the same specimen through
    # specimen.source has another build key
    fa = NS(metrics={"n_particles": 300, "specimen": {"build_key": "k1", "fingerprint": "f" * 40},
                     "status": "ok"})
    fb = NS(metrics={"n_particles": 300, "specimen": {"build_key": "k9", "fingerprint": "f" * 40},
                     "status": "ok"})
    assert comparison_warnings(fa, fb) == []
    fc = NS(metrics={"n_particles": 300, "specimen": {"build_key": "k1", "fingerprint": "e" * 40},
                     "status": "ok"})
    assert "fingerprints" in comparison_warnings(fa, fc)[0]


def test_a_specimens_fingerprint_is_its_content():
    from geodem.construct.lattice import lattice_specimen
    a = lattice_specimen((2, 2, 2))
    b = lattice_specimen((2, 2, 2))
    b.info = {"something": "else"}
    assert a.fingerprint() == b.fingerprint()
    b.particles.pos[0, 0] += 1e-12
    assert a.fingerprint() != b.fingerprint()


def test_crack_initiation_reached_after_the_peak_is_the_peak():
    """Bonds that reach the crack-initiation count only on the (quasi-static) falling branch
    started cracking as the failure: crack initiation is the peak, not a lower post-peak row."""
    e = np.linspace(0, 0.004, 401)
    s = np.where(e <= 0.003, E * e, E * 0.003 * (1.0 - 40.0 * (e - 0.003)))
    s[-20:] = 0.1 * E * 0.003                  # the drop that makes it a failure
    ke = 1e-5 * VOLUME * 0.5 * E * np.minimum(e, 0.003) ** 2
    br = np.where(e > 0.0032, 50, 0)           # 5 % of 1000 bonds, 0.02 % past the peak
    m = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS, 1000,
                              VOLUME)
    assert m["status"] == "ok" and m["peak_stress_Pa"] == pytest.approx(E * 0.003)
    assert m["crack_initiation_stress_Pa"] == m["peak_stress_Pa"]


def test_compare_names_the_failure_readings_that_differ_and_compares_the_failure_block(
        contract_loadcase, contract_params, contract_plate):
    from types import SimpleNamespace as NS
    from geodem.analysis.compare import comparison_warnings, failure_value, model_differences
    pa = contract_params
    pb = dataclasses.replace(pa, broken_contact="rest_length",
                             progressive=dataclasses.replace(pa.progressive, count="breakable"))
    assert model_differences(pa, pa) == []
    assert model_differences(pa, pb) == ["broken_contact: surface vs rest_length",
                                         "progressive.count: all vs breakable"]
    m = {"n_particles": 300, "specimen": {"build_key": "k"}, "status": "ok"}
    w = comparison_warnings(NS(metrics=m, params=pa), NS(metrics=m, params=pb))
    assert len(w) == 1 and "different models" in w[0] and "broken_contact" in w[0]
    la = contract_loadcase
    lb = dataclasses.replace(la, groups=(), plates=tuple(
        dataclasses.replace(contract_plate(n, z, nz), seated=True, friction=0.5)
        for n, z, nz in (("bottom", 0.0, 1.0), ("top", 0.04, -1.0))))
    w = comparison_warnings(NS(metrics=m, params=pa, loadcase=la),
                            NS(metrics=m, params=pa, loadcase=lb))
    assert len(w) == 1 and "loading frame: glued end layers vs seated platens, friction 0.5" \
        in w[0]
    f = {"failure": {"localisation": {"final": {"band_2d": {"excess": 0.2}}}}}
    assert failure_value(f, ("localisation", "final", "band_2d", "excess")) == 0.2
    assert failure_value({"failure": None}, ("localisation", "final")) is None


def test_the_middle_thirds_modulus_leaves_out_the_ends_compliance():
    """youngs_modulus_mid_Pa: stress against the middle third's strain. Ends that take
    half of the frame's strain (soft platen contacts) halve E, not E of the middle."""
    e, s, ke, br = brittle()
    m = stress_strain_metrics(history(e, s, ke, br, mid=0.5 * e), "uniaxial_compression",
                              SETTINGS, 1000, VOLUME)
    assert m["youngs_modulus_Pa"] == pytest.approx(E, rel=1e-9)
    assert m["youngs_modulus_mid_Pa"] == pytest.approx(2 * E, rel=1e-9)
    b = stress_strain_metrics(history(e, s, ke, br), "brazilian", SETTINGS, 1000, VOLUME)
    assert b["youngs_modulus_mid_Pa"] is None


def test_a_run_without_peak_is_compared_over_the_whole_curves():
    """A that did not fail: the curves' difference over all rows, over A's largest
    stress -- not over the rows before 80 % of a 'peak' that may be a start jolt."""
    from types import SimpleNamespace as NS

    from geodem.analysis.compare import curve_difference
    e = np.linspace(0, 0.01, 101)
    sa = 1e9 * e
    sb = sa.copy()
    sb[60:] *= 0.5                       # B drops half way
    lc = NS(kind="uniaxial_compression")
    a = NS(history=history(e, sa, 0 * e), loadcase=lc,
           metrics={"peak_strain": None, "max_stress_Pa": float(sa.max())})
    b = NS(history=history(e, sb, 0 * e), loadcase=lc, metrics={"peak_strain": None})
    assert curve_difference(a, b) == pytest.approx(0.5, rel=1e-12)


def test_bonds_that_give_way_as_the_loading_begins_are_a_failure_at_onset():
    """Half the breakable bonds broken within the first rows is no rock's failure (845 Pa
    strengths broke 81 % of them at 2e-5 strain): no modulus, no strength."""
    e, s, ke, br = brittle()
    early = br.copy()
    early[3:] = 600                          # 600 of 1000 broken by the fourth row
    m = stress_strain_metrics(history(e, s, ke, early), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["status"] == "failed_at_onset"
    assert m["youngs_modulus_Pa"] is None and m["peak_stress_Pa"] is None
    late = br.copy()
    late[150:] = 600                         # the same breaks half way up: not at the onset
    m = stress_strain_metrics(history(e, s, ke, late), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["status"] != "failed_at_onset"


def test_metrics_withheld_for_a_fast_loading_say_why():
    """test.strain_rate = 200: E, crack initiation and the breakage strain were withheld
    with no reason given (the rows they are read on were dynamic)."""
    e, s, ke, br = brittle()
    br = br.copy()
    br[100:] = 100                             # cracking from a third of the peak on
    dyn = ke.copy()
    dyn[:160] *= 1e4                           # every row up to half the peak dynamic
    m = stress_strain_metrics(history(e, s, dyn, br), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["status"] == "ok" and m["crack_initiation_stress_Pa"] is None
    assert any("crack initiation is not reported" in w for w in m["warnings"])
    dyn = ke.copy()
    dyn[:299] *= 1e4                           # only the peak's rows quasi-static
    m = stress_strain_metrics(history(e, s, dyn, br), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["youngs_modulus_Pa"] is None and m["breakage_strain"] is None
    assert any("E and the breakage strain are not reported" in w and "strain_rate" in w
               for w in m["warnings"])


def test_a_history_with_every_row_dynamic_says_the_specimen_carries_no_load():
    """A 50-particle UCS said 'no usable history (fewer than two rows, or every row
    dynamic)' with 839 rows: the cause, a specimen that carries no load, is named."""
    from geodem.workflows.run import status_message
    e, s, ke, br = brittle(quasi=1.0)
    m = stress_strain_metrics(history(e, s, ke, br), "uniaxial_compression", SETTINGS,
                              1000, VOLUME)
    assert m["status"] == "no_data"
    assert "every one of the 311 rows is dynamic" in m["no_data_reason"]
    assert "carries no load" in status_message(m)


def test_the_quasi_static_limit_passes_only_peaks_within_the_balanced_presets_error():
    """40 1/s was 'quasi-static' (2.7e-4 against 5e-4) at C0 +8 % of 5 1/s. Measured on the
    granite UCS example (1000 particles, seeds 1 and 2; kinetic over work before the peak,
    C0 against 5 1/s): 10 1/s 1.2e-5 / 5.6e-5 (+1.8 / +2.3 %), 20 1/s 6.1e-5 / 1.5e-4
    (+3.6 / +7.1 %), 40 1/s 2.7e-4 / 4.4e-4 (+8.0 / +12.7 %). The balanced preset states
    C0 within 2.2 %: the limit passes the 10 1/s runs and none of the others."""
    from geodem.scene.sections import LabTestSection
    limit = LabTestSection().quasi_static_limit
    within = [1.2e-5, 5.6e-5]
    beyond = [6.1e-5, 1.5e-4, 2.7e-4, 4.4e-4]
    assert all(r <= limit for r in within) and all(r > limit for r in beyond)
