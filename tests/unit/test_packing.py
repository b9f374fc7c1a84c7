import json

import numpy as np
import pytest

from geodem.construct.packing import initial_state, pack
from geodem.errors import GeodemError, UnstableRun
from geodem.scene.schema import scene_from_dict
from geodem.solver import integrate


def _scene(base, **packing):
    d = {k: dict(v) for k, v in base.items()}
    d["packing"].update(packing)
    return scene_from_dict(d)


def test_start_lattice_is_dilute_and_inside(small_packing_scene):
    sc = _scene(small_packing_scene)
    geo, pos, rad = initial_state(sc, np.random.default_rng(0))
    d = np.linalg.norm(pos[:, None] - pos[None], axis=2) + np.eye(len(rad)) * 1e9
    assert (d > rad[:, None] + rad[None]).all()
    assert (pos - rad[:, None] > 0).all() and (pos + rad[:, None] < 0.008).all()


def test_same_seed_gives_bit_identical_packing(small_packing_scene):
    a = pack(_scene(small_packing_scene), progress=False).specimen.particles
    b = pack(_scene(small_packing_scene), progress=False).specimen.particles
    assert a.pos.tobytes() == b.pos.tobytes() and a.radius.tobytes() == b.radius.tobytes()
    base = dict(small_packing_scene, run={"name": "small", "seed": 4})
    c = pack(_scene(base), progress=False).specimen.particles
    assert c.pos.tobytes() != a.pos.tobytes()


def test_eq4_with_huge_c_hat_is_eq3(small_packing_scene):
    std = pack(_scene(small_packing_scene, growth="standard"), progress=False)
    big = pack(_scene(small_packing_scene, growth="coordination", c_hat=1e30), progress=False)
    assert np.array_equal(std.specimen.particles.radius, big.specimen.particles.radius)
    assert np.array_equal(std.specimen.particles.pos, big.specimen.particles.pos)
    eq4 = pack(_scene(small_packing_scene, growth="coordination", c_hat=8), progress=False)
    assert not np.array_equal(std.specimen.particles.radius, eq4.specimen.particles.radius)


def test_growth_law_never_shrinks_and_slows_with_contacts():
    r = np.ones(5)
    m = np.ones(5)
    contacts = np.array([0, 4, 8, 12, 20], np.int32)
    integrate.grow(r, m, 1.0 / m, 1.0, contacts, np.zeros(5, np.int32), False, 1.0, 8.0, 0.01,
                   r.copy())
    rate = (r - 1.0) / 0.01
    assert rate == pytest.approx([1.0, 0.5, 0.0, 0.0, 0.0])
    # wall contacts count only when asked
    r2 = np.ones(2)
    integrate.grow(r2, np.ones(2), np.ones(2), 1.0, np.zeros(2, np.int32),
                   np.array([4, 0], np.int32), True, 1.0, 8.0, 0.01, r2.copy())
    assert (r2 - 1) / 0.01 == pytest.approx([0.5, 1.0])


def test_packing_radii_only_grow_and_reach_target(small_packing_scene):
    sc = _scene(small_packing_scene, growth="coordination")
    _, _, r0 = initial_state(sc, np.random.default_rng(sc.run.seed))
    res = pack(sc, progress=False)
    assert (res.specimen.particles.radius >= r0).all()
    h = res.history
    grow = h[h.phase == "grow"]
    assert grow.mean_radius_m.is_monotonic_increasing
    assert grow.mean_overlap_over_radius.iloc[-1] >= sc.packing.target_overlap
    assert res.history.unbalanced_force_ratio.iloc[-1] < sc.packing.relax_tolerance
    st = res.statistics
    assert 4.0 < st["mean_coordination"] < st["mean_coordination_with_walls"]
    assert 5.5 < st["mean_coordination_interior"] < 7.5
    assert 0.3 < st["porosity"] < 0.5


@pytest.mark.parametrize("stop,key,value", [("pressure", "target_pressure", "5 MPa"),
                                            ("porosity", "target_porosity", 0.42)])
def test_other_stop_criteria(small_packing_scene, stop, key, value):
    sc = _scene(small_packing_scene, stop=stop, **{key: value})
    res = pack(sc, progress=False)
    h = res.history
    k = h.phase.tolist().index("relax")  # growth first stops at row k - 1
    last, before = h.iloc[k - 1], h.iloc[k - 2]
    if stop == "pressure":
        assert last.mean_pressure_Pa >= 5e6 > before.mean_pressure_Pa
        assert res.statistics["mean_pressure_Pa"] >= 0.1 * 5e6  # jammed at rest
    else:
        assert last.porosity <= 0.42 < before.porosity


def test_cylinder_domain(small_packing_scene):
    sc = _scene(small_packing_scene, domain="cylinder", size=["9 mm", "9 mm"])
    res = pack(sc, progress=False)
    p = res.specimen.particles
    rho = np.hypot(p.pos[:, 0] - 0.0045, p.pos[:, 1] - 0.0045)
    assert (rho < 0.0045).all() and (p.pos[:, 2] > 0).all() and (p.pos[:, 2] < 0.009).all()
    assert res.statistics["mean_coordination_interior"] > 5.0


def test_step_budget_exhausted_is_an_error_not_a_result(small_packing_scene):
    with pytest.raises(GeodemError, match="packing.max_steps"):
        pack(_scene(small_packing_scene, max_steps=1000), progress=False)


def test_unstable_time_step_raises(small_packing_scene):
    d = dict(small_packing_scene, solver={"timestep_safety": 6.0, "check_interval": 10})
    with pytest.raises(UnstableRun):
        pack(scene_from_dict(d), progress=False)


def test_cli_pack_and_info(tmp_path, small_packing_scene, run_cli):
    scene = tmp_path / "s.toml"
    scene.write_text('[material]\npreset = "granite"\nyoungs_modulus = "10 GPa"\n'
                     '[packing]\nn_particles = 300\n'
                     'size = ["8 mm", "8 mm", "8 mm"]\nrecord_interval = 500\n')
    out = tmp_path / "out" / "p.npz"
    r = run_cli("pack", scene, "-o", out, "--quiet", "--set", "packing.growth=standard")
    assert r.returncode == 0, r.stderr
    for suffix in ("_history.csv", "_sizes.csv", "_fig1a.png", "_fig1b.png", ".vtu"):
        assert (tmp_path / "out" / f"p{suffix}").stat().st_size > 0
    r = run_cli("info", out, "--json")
    assert r.returncode == 0, r.stderr
    info = json.loads(r.stdout)
    for key in ("n_particles", "mean_coordination", "mean_coordination_with_walls",
                "mean_coordination_interior", "rattler_fraction", "porosity",
                "mean_overlap_over_radius", "max_overlap_over_radius", "mean_pressure_Pa"):
        assert key in info
    assert info["n_particles"] == 300
    # pack printed the solver's virial of the step before (7.0978e8 against info's
    # 7.0976e8 on the packing example): both now measure the saved positions
    from geodem.specimen import Specimen
    saved = Specimen.load(out).info["statistics"]
    assert saved["mean_pressure_Pa"] == pytest.approx(info["mean_pressure_Pa"], rel=1e-12)


def test_cli_bad_scene_gives_clear_error_and_no_output(tmp_path, run_cli):
    scene = tmp_path / "s.toml"
    scene.write_text("[packing]\nhalf_width = 0.7\n")
    out = tmp_path / "p.npz"
    r = run_cli("pack", scene, "-o", out, "--quiet")
    assert r.returncode == 2
    assert "packing.half_width" in r.stderr
    assert not list(tmp_path.glob("p*"))


def test_help_is_fast_and_does_not_import_numba():
    import subprocess
    import sys
    code = "import sys, geodem.cli.main; geodem.cli.main.build_parser(); print('numba' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert out.stdout.strip() == "False"


@pytest.mark.parametrize("name", ["packing_coordination", "packing_standard"])
def test_example_packing_scenes_run_shortened(name, examples_dir):
    from geodem.scene.schema import load_scene, parse_set
    sc = load_scene(examples_dir / f"{name}.toml",
                    parse_set(["packing.n_particles=300", 'packing.size=["8 mm","8 mm","8 mm"]']))
    res = pack(sc, progress=False)
    assert res.statistics["n_particles"] == 300
    assert res.statistics["mean_coordination_interior"] > 5.5
    assert res.specimen.info["growth"] == sc.packing.growth


def test_fast_growth_still_ends_jammed(small_packing_scene):
    # At this rate the overlap target is met in collisions long before the
    # packing jams; relaxed, it would be a gas without the jamming check.
    res = pack(_scene(small_packing_scene, growth="standard", growth_rate=2e-3,
                      target_overlap=1e-2), progress=False)
    assert res.statistics["rattler_fraction"] < 0.5
    assert res.statistics["mean_coordination"] > 4.0
    phases = res.history.phase.tolist()
    assert phases.index("relax") < len(phases) - 1 - phases[::-1].index("grow")


def test_target_holds_at_rest(small_packing_scene):
    # Relaxing takes back a large part of the overlap reached while growing;
    # by default quasi-static increments bring the packing at rest back to
    # its target.
    sc = _scene(small_packing_scene, target_overlap=5e-3)
    res = pack(sc, progress=False)
    ov = res.statistics["mean_overlap_over_radius"]
    assert ov >= (1.0 - sc.packing.target_tolerance) * 5e-3
    assert ov < 2.0 * 5e-3
    assert res.history.unbalanced_force_ratio.iloc[-1] < sc.packing.relax_tolerance
    loose = pack(_scene(small_packing_scene, target_overlap=5e-3, target_at_rest=False),
                 progress=False)
    assert loose.specimen.info["quasi_static_increments"] == 0
    assert loose.statistics["mean_overlap_over_radius"] < 0.9 * 5e-3
    assert res.specimen.info["quasi_static_increments"] > 0


def test_fast_growth_stops_near_the_target(small_packing_scene):
    # Checking the target only at history rows let a fast growth overshoot it
    # several times over; the check now comes before a quarter of the
    # remaining room can be used up.
    sc = _scene(small_packing_scene, growth_rate=1e-3, target_overlap=5e-3,
                target_at_rest=False, record_interval=2000)
    h = pack(sc, progress=False).history
    k = h.phase.tolist().index("relax")
    assert 5e-3 <= h.mean_overlap_over_radius.iloc[k - 1] < 6.5e-3


def test_damped_relaxation_reaches_rest_too(small_packing_scene):
    sc = _scene(small_packing_scene, relax_method="damped")
    res = pack(sc, progress=False)
    assert res.history.unbalanced_force_ratio.iloc[-1] < sc.packing.relax_tolerance
    assert res.statistics["mean_overlap_over_radius"] >= 0.95 * sc.packing.target_overlap


@pytest.mark.parametrize("sets", [["packing.growth_rate=1"],
                                  ["packing.distribution=table",
                                   "packing.radius_table=[[0.2,0.5],[3.0,0.5]]"]])
def test_a_packing_that_overshoots_its_target_is_refused(examples_dir, sets):
    """growth_rate = 1, or a 15:1 bimodal table, pushed 16 (6) of 300 centres through the
    walls at 6-7 times the target overlap; the specimen made of it gave E 266 GPa (its
    middle third 475 GPa, above E_b = 350) and 'status ok'."""
    from geodem.scene.schema import load_scene, parse_set
    sc = load_scene(examples_dir / "packing_coordination.toml",
                    parse_set(["packing.n_particles=300"] + sets))
    with pytest.raises(GeodemError, match="outside the domain|overshot"):
        pack(sc, progress=False)


def test_the_examples_packing_is_not_refused(examples_dir):
    from geodem.construct.packing import overshoot
    from geodem.scene.schema import load_scene, parse_set
    sc = load_scene(examples_dir / "packing_coordination.toml",
                    parse_set(["packing.n_particles=300"]))
    res = pack(sc, progress=False)
    assert overshoot(res.specimen, res.statistics, sc.packing) is None
    assert res.statistics["mean_overlap_over_radius"] < 1.1 * sc.packing.target_overlap
