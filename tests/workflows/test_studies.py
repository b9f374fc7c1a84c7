"""geodem calibrate and geodem sensitivity end to end on the shrunk granite (reference)."""
import json

import pytest


@pytest.mark.slow
def test_calibrate_meets_a_modulus_target_and_writes_its_scene(tmp_path, small_rock_scene,
                                                              run_cli):
    """The shrunk granite's E over two seeds, steered to 1.2 times its own value by the
    exact scaling of material.youngs_modulus (the packings shared: one or two steps)."""
    out = tmp_path / "cal"
    first = run_cli("calibrate", small_rock_scene, "--target", "E=30GPa", "--free",
                    "material.youngs_modulus", "--seeds", "2", "-o", out, "--quiet")
    summary = json.loads((out / "calibration.json").read_text())
    assert first.returncode in (0, 1), first.stderr
    e0 = summary["best"]["stats"]["E"][0]
    assert e0 > 0
    assert (out / "convergence.png").stat().st_size > 0
    text = (out / "calibrated.toml").read_text()
    assert "# command: geodem calibrate" in text and "# target E = 3e+10" in text
    if summary["status"] == "reached":
        assert abs(e0 / 30e9 - 1) <= 0.02
    assert summary["evaluations"] <= 4
    # the calibrated scene loads and runs as a scene
    r = run_cli("scene", out / "calibrated.toml")
    assert r.returncode == 0, r.stderr
    # a second call finds every point measured and measures none again
    again = run_cli("calibrate", small_rock_scene, "--target", "E=30GPa", "--free",
                    "material.youngs_modulus", "--seeds", "2", "-o", out)
    assert f"{summary['evaluations']} evaluation(s) already" in again.stdout
    assert "evaluation " + str(summary["evaluations"] + 1) not in again.stdout


def test_calibrate_refuses_bad_input_before_any_run(tmp_path, small_rock_scene, run_cli):
    out = tmp_path / "cal"
    for args, msg in ((["--target", "E=65", "--free", "material.youngs_modulus"], "unit"),
                      (["--target", "E=65GPa", "--free", "progressive.alpha"], "LO:HI"),
                      (["--target", "E=65GPa", "--free", "material.strengths"],
                       "steers strength"),
                      (["--target", "E=65GPa", "--free", "material.youngs_modulus",
                        "--seeds", "0"], "--seeds"),
                      (["--target", "E=65GPa", "--free", "material.youngs_modulus",
                        "--engine", "nosuch"], "unknown engine"),
                      (["--target", "E=-65GPa", "--free", "material.youngs_modulus"], "> 0"),
                      (["--target", "phi[0,1MPa]=40", "--free",
                        "breakage.confinement_friction_angle=0:60"], "triaxial scene"),
                      (["--target", "C0=200MPa", "--free", "material.strengths",
                        "--free", "bonds.strength_weibull_modulus=0.1:3"], "at least 0.5")):
        r = run_cli("calibrate", small_rock_scene, *args, "-o", out)
        assert r.returncode == 2, (args, r.stderr)
        assert msg in r.stderr and "Traceback" not in r.stderr
        assert not out.exists()


@pytest.mark.slow
def test_sensitivity_screens_two_keys_end_to_end(tmp_path, small_rock_scene, run_cli):
    """Two keys, two trajectories (six points, one seed each) on the shrunk granite: the
    table names both keys for every response, and a second call measures nothing again."""
    import csv
    out = tmp_path / "sens"
    args = ["sensitivity", small_rock_scene, "--vary", "progressive.alpha=0:3",
            "--vary", "clusters.stiffness_factor=2:10", "--response", "C0", "--response", "E",
            "--seeds", "1", "--trajectories", "2", "-o", out, "--quiet"]
    first = run_cli(*args)
    assert first.returncode == 0, first.stderr
    rows = list(csv.DictReader(open(out / "sensitivity.csv")))
    assert {(r["response"], r["parameter"]) for r in rows} == {
        (r, k) for r in ("C0", "E") for k in ("progressive.alpha", "clusters.stiffness_factor")}
    assert len(list((out / "points").iterdir())) == 6
    stamp = {p: p.stat().st_mtime_ns for p in (out / "points").glob("*/*/seed_1/result.json")}
    again = run_cli(*args)
    assert again.returncode == 0, again.stderr
    assert stamp and all(p.stat().st_mtime_ns == t for p, t in stamp.items())
    assert (out / "morris.png").stat().st_size > 0


def test_sensitivity_refuses_a_design_with_refused_points_before_any_run(tmp_path,
                                                                       small_rock_scene, run_cli):
    out = tmp_path / "s"
    for args, msg in ((["--vary", "bonds.strength_weibull_modulus=0:0.4"], "at least 0.5"),
                      (["--vary", "progressive.alpha=0:1", "--response", "E", "--response",
                        "youngs_modulus_Pa"], "named twice"),
                      (["--vary", "progressive.alpha=0:1", "--engine", "nosuch"],
                       "unknown engine")):
        r = run_cli("sensitivity", small_rock_scene, *args, "-o", out)
        assert r.returncode == 2, (args, r.stderr)
        assert msg in r.stderr and "Traceback" not in r.stderr
        assert not out.exists()


def test_a_calibration_folder_refuses_other_targets(tmp_path, small_rock_scene, run_cli):
    """A second call with other targets silently continued the first study's trials."""
    from geodem.cli.calibrate import _same_study
    from geodem.errors import GeodemError
    from geodem.scene.schema import scene_with
    from geodem.workflows.calibrate import parse_target
    from geodem.workflows.space import parse_parameter
    scene = scene_with(small_rock_scene, {})
    p = [parse_parameter("material.youngs_modulus", scene)]
    _same_study(tmp_path, [parse_target("E=65GPa", small_rock_scene)], p, [1, 2], {}, 0.02)
    _same_study(tmp_path, [parse_target("E=65GPa", small_rock_scene)], p, [1, 2], {}, 0.02)
    with pytest.raises(GeodemError, match="other targets"):
        _same_study(tmp_path, [parse_target("E=70GPa", small_rock_scene)], p, [1, 2], {}, 0.02)
