"""geodem calibrate on synthetic responses: known parameters recovered, unreachable
targets explained, interrupted studies resumed (no engine runs)."""
from pathlib import Path

import pytest

from geodem.errors import SceneError
from geodem.scene.schema import scene_with
from geodem.workflows.calibrate import Calibration, parse_target
from geodem.workflows.measure import Stat, parse_response
from geodem.workflows.space import parse_parameter

SCENE = Path(__file__).resolve().parents[2] / "examples" / "granite_ucs.toml"
SEEDS = (1.03, 0.95, 1.01, 0.99, 1.02)     # each seed's fixed chance (common random numbers)


@pytest.fixture
def scene():
    return scene_with(SCENE, {})


def synthetic(calls=None, stop_at=None):
    """A model whose E is 0.2 E_b, C0 0.25 R_mT (R_mC/R_mT held), and whose crack
    initiation ratio falls with alpha from 0.9 to 0.6 (a bounded response)."""
    def measure(ov):
        if calls is not None:
            calls.append(dict(ov))
            if stop_at is not None and len(calls) == stop_at:
                raise KeyboardInterrupt
        eb = float(ov.get("material.youngs_modulus", 285e9))
        rt = float(ov.get("material.tensile_strength", 871.5e6))
        alpha = float(ov.get("progressive.alpha", 1.5))
        ci = 0.9 - 0.1 * alpha
        return {"E": Stat.of([0.2 * eb * s for s in SEEDS]),
                "C0": Stat.of([0.25 * rt * s for s in SEEDS]),
                "ci_over_peak": Stat.of([ci * s for s in SEEDS])}
    return measure


def _targets(*texts):
    return [parse_target(t, SCENE) for t in texts]


def test_exact_scalings_recover_known_parameters_in_two_evaluations(tmp_path, scene):
    params = [parse_parameter("material.youngs_modulus", scene),
              parse_parameter("material.strengths", scene)]
    cal = Calibration(scene, _targets("E=65GPa", "C0=200MPa"), params, synthetic(), tmp_path,
                      notify=lambda *_: None)
    out = cal.run()
    assert out.status == "reached" and out.n_evaluations == 2
    mean = sum(SEEDS) / len(SEEDS)
    assert out.best.values["material.youngs_modulus"] == pytest.approx(65e9 / 0.2 / mean)
    assert float(out.best.overrides["material.tensile_strength"]) == \
        pytest.approx(200e6 / 0.25 / mean)
    # the strength ratio is held
    ov = out.best.overrides
    assert float(ov["material.compressive_strength"]) / float(ov["material.tensile_strength"]) \
        == pytest.approx(scene.material.compressive_strength / scene.material.tensile_strength)


def test_a_searched_key_is_found_with_the_scalings_held_on_target(tmp_path, scene):
    params = [parse_parameter("material.youngs_modulus", scene),
              parse_parameter("progressive.alpha=0:3", scene)]
    cal = Calibration(scene, _targets("E=65GPa", "ci_over_peak=0.66"), params, synthetic(),
                      tmp_path, trials=30, notify=lambda *_: None)
    out = cal.run()
    assert out.status == "reached"
    # ci = (0.9 - 0.1 alpha) * mean seed factor = 0.66 -> alpha ~ 2.4
    assert out.best.values["progressive.alpha"] == pytest.approx(
        (0.9 - 0.66 / (sum(SEEDS) / len(SEEDS))) / 0.1, abs=0.2)
    assert (tmp_path / "calibration.db").exists()


def test_an_unreachable_target_ends_with_an_explanation_and_the_best_point(tmp_path, scene):
    params = [parse_parameter("progressive.alpha=0:3", scene)]
    cal = Calibration(scene, _targets("ci_over_peak=0.3"), params, synthetic(), tmp_path,
                      trials=6, notify=lambda *_: None)
    out = cal.run()
    assert out.status == "unreachable"
    assert out.n_evaluations <= 6
    assert "ci_over_peak: target 0.3" in out.explanation
    assert "outside that range" in out.explanation
    assert "progressive.alpha in [0, 3]" in out.explanation
    # the best point is the one nearest: the largest alpha tried
    tried = [e.values["progressive.alpha"] for e in cal.log.rows]
    assert out.best.values["progressive.alpha"] == max(tried)


def test_an_interrupted_calibration_resumes_from_its_storage(tmp_path, scene):
    def study(calls, stop_at=None):
        params = [parse_parameter("material.youngs_modulus", scene),
                  parse_parameter("progressive.alpha=0:3", scene)]
        return Calibration(scene, _targets("E=65GPa", "ci_over_peak=0.3"), params,
                           synthetic(calls, stop_at), tmp_path, trials=4,
                           notify=lambda *_: None)
    first = []
    with pytest.raises(KeyboardInterrupt):
        study(first, stop_at=5).run()
    measured = len(first) - 1                   # the fifth call was interrupted
    again = []
    out = study(again).run()
    # nothing measured before the stop is measured again
    assert not any(ov in first[:measured] for ov in again)
    import optuna
    st = optuna.load_study(study_name="calibration",
                           storage=f"sqlite:///{tmp_path / 'calibration.db'}")
    states = [t.state.name for t in st.get_trials()]
    assert states.count("COMPLETE") == 4 and states.count("FAIL") == 1
    assert out.status == "unreachable" and len(out.explanation) > 0
    assert len(Calibration(scene, _targets("E=65GPa"), [parse_parameter(
        "material.youngs_modulus", scene)], synthetic(), tmp_path / "other").log.rows) == 0


def test_bad_targets_and_keys_are_refused_by_name(scene):
    with pytest.raises(SceneError, match="looks like NAME=VALUE"):
        parse_target("C0", SCENE)
    with pytest.raises(SceneError, match="unit"):
        parse_target("C0=200", SCENE)
    with pytest.raises(SceneError, match="scene file not found"):
        parse_target("T_B@nowhere.toml=20MPa", SCENE)
    with pytest.raises(SceneError, match="LO:HI"):
        parse_parameter("progressive.alpha", scene)
    with pytest.raises(SceneError, match="no key"):
        parse_parameter("progressive.alpah=0:3", scene)
    with pytest.raises(SceneError, match="must be >= 0"):
        parse_parameter("progressive.alpha=-1:3", scene)
    with pytest.raises(SceneError, match="a list"):
        parse_parameter("clusters.stamp_radius=1:3", scene)
    p = parse_parameter("clusters.stamp_radius[1]=3:6", scene)
    assert p.overrides(4.5, scene) == {"clusters.stamp_radius": "[1.5, 4.5]"}
    tri = SCENE.with_name("granite_triaxial.toml")
    r = parse_response("phi[0,1MPa]", tri)
    assert r.confinements == (0.0, 1e6) and r.kind == "other"
    # HI's unit applies to a bare LO, as envelope's --confinement
    assert parse_response("phi[1,10MPa]", tri).confinements == (1e6, 1e7)
    with pytest.raises(SceneError, match="0 <= LO < HI"):
        parse_response("phi[10,1MPa]", tri)
    with pytest.raises(SceneError, match="steers strength"):
        Calibration(scene, _targets("E=65GPa"), [parse_parameter("material.strengths", scene)],
                    synthetic(), "/nonexistent")


def test_a_seed_whose_peak_fell_with_the_confinement_keeps_its_negative_angle():
    """Dropping it (slope below 1: no angle) pushed the mean angle up; a peak that fell
    outright (slope <= 0) has no Mohr-Coulomb angle at all and is left out, the count of
    seeds with a value says so."""
    from geodem.workflows.measure import friction_angle
    assert friction_angle(200e6, 200.5e6, 0.0, 1e6) == pytest.approx(-19.4712, abs=1e-3)
    assert friction_angle(205.99e6, 204.99e6, 0.0, 1e6) is None
    assert friction_angle(200e6, 230e6, 0.0, 10e6) == pytest.approx(30.0)   # q = 3
    assert friction_angle(None, 1.0, 0.0, 1.0) is None


def test_a_point_whose_runs_all_failed_or_a_misspelt_metric_is_an_error():
    from geodem.errors import GeodemError
    from geodem.workflows.measure import _check_results
    r = parse_response("peak_stres_Pa", SCENE)
    with pytest.raises(GeodemError, match="every run .* failed.*EngineNotFound"):
        _check_results([r], {r.scene: {"seed_1": {}}},
                       {r.scene: {"seed_1": "failed: EngineNotFound: unknown engine"}})
    with pytest.raises(SceneError, match="peak_stres_Pa: is no metric"):
        _check_results([r], {r.scene: {"seed_1": {"peak_stress_Pa": 1.0, "status": "ok"}}},
                       {r.scene: {"seed_1": "done"}})
    ok = parse_response("C0", SCENE)
    _check_results([ok], {ok.scene: {"seed_1": {"peak_stress_Pa": None, "status": "ok"}}},
                   {ok.scene: {"seed_1": "done"}})


def test_a_friction_angle_needs_a_triaxial_scene():
    with pytest.raises(SceneError, match="needs a triaxial scene"):
        parse_response("phi[0,1MPa]", SCENE)
    tri = SCENE.with_name("granite_triaxial.toml")
    assert parse_response(f"phi[0,1MPa]@{tri}", SCENE).confinements == (0.0, 1e6)


def test_a_shared_storage_holds_the_study_under_its_name_and_each_folder_its_own_log(
        tmp_path, scene):
    """--storage URL: the trials go to that database under the study's name; a second
    folder on the same study takes the first one's trials as samples only (its log has no
    such evaluation: an index into its own log was the wrong point) and closes none of the
    first's running trials."""
    import optuna

    from geodem.workflows.calibrate import check_storage, study_name
    url = f"sqlite:///{tmp_path / 'shared.db'}"
    check_storage(url)
    name = study_name({"scene": "granite", "targets": ["ci_over_peak=0.3"]})
    assert name.startswith("calibration-") and name == study_name(
        {"targets": ["ci_over_peak=0.3"], "scene": "granite"})

    def study(folder, trials):
        return Calibration(scene, _targets("ci_over_peak=0.3"),
                           [parse_parameter("progressive.alpha=0:3", scene)], synthetic(),
                           tmp_path / folder, trials=trials, notify=lambda *_: None,
                           storage=url, study_name=name)
    study("a", 3).run()
    assert not (tmp_path / "a" / "calibration.db").exists()
    st = optuna.load_study(study_name=name, storage=url)
    running = st.ask()                              # another machine's trial in flight
    running.set_user_attr("origin", "elsewhere:/x")
    b = study("b", 5)
    out = b.run()
    # b measured its own points (none were in its log) and counted a's trials in the budget
    assert 1 <= len(b.log.rows) <= 2 and out.best in b.log.rows
    states = {t.number: t.state.name for t in optuna.load_study(
        study_name=name, storage=url).get_trials()}
    assert states[running.number] == "RUNNING"
    with pytest.raises(SceneError, match="--storage"):
        check_storage("nosuchdb://here")
