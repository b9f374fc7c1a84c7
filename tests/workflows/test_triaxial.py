"""Triaxial compression: pressure plates, the confining phase, the membrane's
signals, the envelope's inputs and outputs, and sigma_3 = 0 as the uniaxial test."""
import json
import math
import re

import numpy as np
import pandas as pd
import pytest

from geodem.workflows.envelope import friction_table, parse_confinements
from geodem.errors import SceneError
from geodem.loadcases.triaxial import plate_stiffness_scale
from geodem.runtime import contract as C
from geodem.solver.simulation import Simulation
from geodem.solver.settings import Settings
from geodem.solver.walls import Wall, PLANE, Walls


E = 350e9
RHO = 2650.0
R = 0.5e-3


def test_a_plate_on_a_rigid_block_carries_the_pressure_it_is_loaded_with():
    """A 3 x 3 layer of glued particles under one membrane plate: at rest the plate's
    contacts carry p A, each particle overlaps it by p A / (9 k), and k = pi p r /
    plate_overlap makes that overlap p-independent."""
    g = (np.arange(3) - 1) * 2 * R
    pos = np.array([(x, y, 0.0) for x in g for y in g])
    for p in (1e6, 10e6):
        side = 6 * R
        area, mass = side ** 2, 5 * RHO * 4 / 3 * math.pi * R ** 3
        scale = plate_stiffness_scale(p, 0.05, E)
        w = Walls()
        w.add(Wall("plate", PLANE, [0, 0, R], [0, 0, -1], scale, half=(side / 2, side / 2),
              tangent=(1, 0, 0), control="pressure", pressure=p, area=area, mass=mass))
        sim = Simulation(pos, np.full(9, R), Settings(density=RHO, youngs_modulus=E, damping="local", damping_coefficient=0.7), walls=w)
        sim.set_groups(np.ones(9, np.int32), np.zeros((2, 3)))
        sim.advance(20000)
        assert sim.wall_force[0, 2] == pytest.approx(p * area, rel=1e-4)
        assert sim.walls.velocity[0, :2].tolist() == [0.0, 0.0]
        overlap = R - sim.walls.point[0, 2]
        k = scale * math.pi / 2 * E * R
        assert overlap == pytest.approx(p * area / (9 * k), rel=1e-4)
        # pi p r^2 on each of 9 particles would give 0.05 r; they carry 36/(9 pi) of it
        assert overlap / R == pytest.approx(0.05 * 4 / math.pi, rel=1e-4)
        assert sim.pos.tolist() == pos.tolist()


def test_a_finite_plate_touches_only_the_centres_it_covers():
    """Two particles under a plate of half width 1.5 r: the one whose centre lies outside
    it is not pushed, whatever its overlap with the plane."""
    w = Walls()
    w.add(Wall("plate", PLANE, [0, 0, 0.9 * R], [0, 0, -1], 1.0, half=(1.5 * R, 1.5 * R),
          tangent=(1, 0, 0)))
    pos = np.array([(0.0, 0.0, 0.0), (4 * R, 0.0, 0.0)])
    sim = Simulation(pos, np.full(2, R), Settings(density=RHO, youngs_modulus=E, damping="none"), walls=w)
    sim.advance(1)
    assert sim.force[0, 2] < 0.0 and sim.force[1].tolist() == [0.0, 0.0, 0.0]


def test_the_contract_checks_finite_plates_and_the_confinement(contract_loadcase):
    lc = contract_loadcase
    d = lc.to_dict()
    d["plates"][0]["half_extents"] = [1e-3]
    with pytest.raises(C.ParseError, match="half_extents"):
        C.LoadCase.from_dict(d)
    d["plates"][0]["half_extents"] = [1e-3, 1e-3]
    d["plates"][0]["tangent"] = [0.0, 0.0, 1.0]       # along the normal
    with pytest.raises(C.ParseError, match="tangent"):
        C.LoadCase.from_dict(d)
    d = lc.to_dict()
    d["confinement"]["pressure_Pa"] = 1e6
    with pytest.raises(C.ParseError, match="confinement"):
        C.LoadCase.from_dict(d)
    del d["confinement"]
    with pytest.raises(C.ParseError, match="missing key.*confinement"):
        C.LoadCase.from_dict(d)


@pytest.mark.parametrize("text, want", [("0,1,10,50MPa", [0, 1e6, 10e6, 50e6]),
                                        ("10 MPa, 500 kPa", [5e5, 10e6])])
def test_confinements_are_read_with_one_unit(text, want):
    assert parse_confinements(text) == pytest.approx(want)


@pytest.mark.parametrize("text, match", [("10MPa", "at least two"), ("0,1,10", "unit"),
                                         ("-1,1MPa", ">= 0"), ("1,1MPa", "twice"),
                                         ("1,2 m", "pressure")])
def test_bad_confinements_are_refused(text, match):
    with pytest.raises(SceneError, match=match):
        parse_confinements(text)


def test_the_envelope_table_recovers_a_known_friction_angle_per_pair_and_per_seed():
    """Synthetic peaks on phi = 40 deg below 10 MPa and 30 deg above, three seeds whose
    strengths differ by a seed offset (paired specimens): each pair's angle, the per-seed
    angles (all equal) and the fit."""
    def s1(s3, phi, c):
        q = (1 + math.sin(math.radians(phi))) / (1 - math.sin(math.radians(phi)))
        return 2 * c * math.sqrt(q) + q * s3
    q40 = s1(1.0, 40, 0) - s1(0.0, 40, 0)
    results = {}
    for seed, off in ((1, 0.0), (2, 8e6), (3, -5e6)):
        base = 200e6 + off
        at10 = base + q40 * 10e6
        q30 = s1(1.0, 30, 0) - s1(0.0, 30, 0)
        for s3, v in ((0.0, base), (10e6, at10), (50e6, at10 + q30 * 40e6)):
            results[(s3, seed)] = {"status": "ok", "peak_stress_Pa": v}
    mc = friction_table(results, [0.0, 10e6, 50e6], "peak_stress_Pa")
    assert [p["friction_angle_deg"] for p in mc["pairs"]] == pytest.approx([40, 30], abs=1e-9)
    assert [p["seed_angle_mean_deg"] for p in mc["pairs"]] == pytest.approx([40, 30])
    assert [p["seed_angle_sd_deg"] for p in mc["pairs"]] == pytest.approx([0, 0], abs=1e-9)
    assert 30 < mc["fit"]["friction_angle_deg"] < 40
    # a failed run is left out, one confinement alone has no envelope
    results[(10e6, 2)] = {"status": "no_failure", "peak_stress_Pa": None}
    assert friction_table(results, [0.0, 10e6, 50e6], "peak_stress_Pa")["pairs"][0][
        "seed_pairs"] == 2
    assert friction_table({(0.0, 1): {"status": "ok", "peak_stress_Pa": 1e8}}, [0.0],
                          "peak_stress_Pa") is None


# -- runs ---------------------------------------------------------------------------
@pytest.fixture(scope="session")
def scene_text(edited_example):
    """A function ``(confinement, **test)``: the triaxial example shrunk to 150 particles,
    loaded only a little (``test``: ``[test]`` keys set or added)."""
    def text_of(confinement, **test):
        text = edited_example("granite_triaxial", (
            ("n_particles = 1000", "n_particles = 150"),
            ('size = ["10 mm", "10 mm", "20 mm"]', 'size = ["5 mm", "5 mm", "10 mm"]'),
            ('accuracy = "balanced"', 'timestep_safety = 0.2'),
            ("[test]\n", '[test]\nstrain_rate = "50 1/s"\n'),
            ('confinement = "10 MPa"', f'confinement = "{confinement}"'),
            # a rigid bond network at 150 particles (bond coordination above 6):
            # at 3 % a floppy one creeps under sigma_3 and confines slowly
            ("tolerance = 0.03 ", "tolerance = 0.06 ")))
        for k, v in test.items():
            line = re.compile(rf"^{k} = .*$", re.M)
            text = line.sub(f"{k} = {v}", text) if line.search(text) else \
                text.replace("[test]\n", f"[test]\n{k} = {v}\n")
        return text
    return text_of


@pytest.fixture(scope="module")
def specimen_file(tmp_path_factory, scene_text, run_cli):
    """One bonded 150-particle prism shared by the runs below (specimen.source)."""
    d = tmp_path_factory.mktemp("triaxial")
    (d / "scene.toml").write_text(scene_text("0 MPa", max_strain=1e-4))
    r = run_cli("run", d / "scene.toml", "-o", d / "first")
    # loaded too little to fail: "no result", but the bonded specimen is written
    assert r.returncode == 3 and "no result" in r.stderr, r.stderr
    return d / "first" / "specimen.npz"


@pytest.fixture
def run_triaxial(scene_text, run_cli):
    """A function ``(tmp, name, confinement, source, membrane="plates", result=True,
    **test)``: ``geodem run`` of the shrunk scene on the bonded ``source`` in
    ``tmp/name``, exit 0 asserted (``result=False``: exit 3, no result); the run dir."""
    def run(tmp, name, confinement, source, membrane="plates", result=True, **test):
        text = scene_text(confinement, **test).replace(
            "[specimen]\n", f"[specimen]\nsource = \"{source}\"\n").replace(
            'membrane = "plates"', f'membrane = "{membrane}"')
        (tmp / f"{name}.toml").write_text(text)
        r = run_cli("run", tmp / f"{name}.toml", "-o", tmp / name)
        if result:
            assert r.returncode == 0, r.stdout + r.stderr
        else:   # loaded too little to fail: the history is what is checked
            assert r.returncode == 3 and "no result" in r.stderr, r.stdout + r.stderr
        return tmp / name
    return run


@pytest.mark.parametrize("membrane", ["plates", "walls"])
def test_the_confining_phase_reaches_sigma_3_and_the_overlap_does_not_depend_on_it(
        tmp_path, specimen_file, membrane, run_triaxial):
    """Before the axial loading (history row 0) the confining stress measured on the
    plates and the axial stress are within 1 % of sigma_3 (the tolerance); the mean
    overlap of the particles touching the plates is the same at 2 and 20 MPa."""
    overlaps = {}
    for p in (2, 20):
        rd = run_triaxial(tmp_path, f"{membrane}_{p}", f"{p} MPa", specimen_file,
                  membrane=membrane, result=False, max_strain=2e-5, record_interval=20)
        h = pd.read_csv(rd / "history.csv")
        first = h.iloc[0]
        assert first["axial_strain"] == 0.0
        # still elastic: no bond broke while it was confined
        assert first["bonds_broken_tension"] == first["bonds_broken_compression"] == 0
        assert first["confining_stress_Pa"] == pytest.approx(p * 1e6, rel=0.01)
        assert first["axial_stress_Pa"] == pytest.approx(p * 1e6, rel=0.01)
        status = json.loads((rd / "status.json").read_text())
        assert status["confinement_steps"] > 0
        # the confining phase's record: the hydrostatic path to sigma_3
        conf = pd.read_csv(rd / "confinement.csv")
        assert conf["step"].iloc[-1] == first["step"]
        assert conf["target_Pa"].iloc[-1] == p * 1e6 and conf["target_Pa"].iloc[0] < p * 1e5
        assert conf["axial_stress_Pa"].iloc[-1] == pytest.approx(first["axial_stress_Pa"])
        assert conf["volumetric_strain"].iloc[-1] > 0      # compacted
        lc = C.read(str(rd), "loadcase.json")
        assert lc.confinement.pressure_Pa == p * 1e6
        plates = pd.read_csv(rd / "plates.csv")
        assert list(plates.columns[:3]) == ["step", "time_s", "axial_strain"]
        assert list(plates.columns[3:]) == [q.name for q in lc.pressure_plates]
        overlaps[p] = _mean_overlap(rd, lc)
    assert overlaps[20] == pytest.approx(overlaps[2], rel=0.1)
    if membrane == "walls":
        assert len(lc.pressure_plates) == 4


def _mean_overlap(rd, lc):
    """Mean overlap over r_i of the particles touching the confining plates at the end."""
    with np.load(rd / "final_state.npz") as d:
        pos, names, points = d["pos"], list(d["plate_name"]), d["plate_point"]
    with np.load(rd / "specimen.npz") as d:
        r = d["radius"]
    out = []
    for q in lc.pressure_plates:
        n, t1 = np.asarray(q.normal, float), np.asarray(q.tangent, float)
        rel = pos - points[names.index(q.name)]
        inside = (np.abs(rel @ t1) <= q.half_extents[0]) & \
            (np.abs(rel @ np.cross(n, t1)) <= q.half_extents[1])
        d = r - rel @ n
        touch = inside & (d > 0)
        out.extend((d[touch] / r[touch]).tolist())
    return float(np.mean(out))


def test_zero_confinement_is_the_uniaxial_test(tmp_path, specimen_file, run_triaxial, scene_text,
                                               run_cli):
    """sigma_3 = 0: no plate, no confining phase, the uniaxial history bit for bit."""
    tri = run_triaxial(tmp_path, "tri0", "0 MPa", specimen_file, result=False, max_strain=1e-3)
    ucs_text = scene_text("0 MPa", max_strain=1e-3).replace(
        'kind = "triaxial_compression"', 'kind = "uniaxial_compression"').replace(
        "[specimen]\n", f"[specimen]\nsource = \"{specimen_file}\"\n")
    ucs_text = ucs_text[:ucs_text.index("[triaxial]")]
    (tmp_path / "ucs.toml").write_text(ucs_text)
    r = run_cli("run", tmp_path / "ucs.toml", "-o", tmp_path / "ucs")
    assert r.returncode == 3, r.stderr
    a = pd.read_csv(tri / "history.csv")
    b = pd.read_csv(tmp_path / "ucs" / "history.csv")
    assert list(a.columns) == list(b.columns)
    assert a.drop(columns=["time_s"]).equals(b.drop(columns=["time_s"]))
    assert not (tri / "plates.csv").exists()
    lc = C.read(str(tri), "loadcase.json")
    assert lc.kind == "triaxial_compression" and lc.plates == ()


def test_a_confined_run_to_strain_gives_sigma_1_metrics_and_the_figure(tmp_path,
                                                                       specimen_file, run_triaxial):
    """10 MPa through the peak: sigma_1 = deviator + sigma_3, the residual strength, the
    measured confinement at the peak, lateral_strain.png, and the membrane's lateral
    strain growing with the axial strain."""
    rd = run_triaxial(tmp_path, "tri10", "10 MPa", specimen_file, max_strain=0.006)
    m = json.loads((rd / "result.json").read_text())
    assert m["status"] == "ok", m.get("warnings")
    assert m["peak_stress_Pa"] == pytest.approx(m["deviator_peak_Pa"] + 10e6)
    assert m["confining_stress_at_peak_Pa"] == pytest.approx(10e6, rel=0.05)
    assert m["residual_stress_Pa"] is not None and m["residual_stress_Pa"] > 10e6
    assert (rd / "lateral_strain.png").exists()
    h = pd.read_csv(rd / "history.csv")
    assert h["lateral_strain_plates"].iloc[-1] > h["lateral_strain_plates"].iloc[1]
    assert (h["confining_stress_Pa"].iloc[1:] > 0).all()


def test_the_envelope_refuses_a_scene_that_is_not_triaxial(tmp_path, run_cli, examples_dir):
    r = run_cli("envelope", examples_dir / "granite_ucs.toml", "--confinement", "0,1MPa",
                "-o", tmp_path / "env")
    assert r.returncode == 2
    assert "an envelope needs a triaxial scene" in r.stderr and "Traceback" not in r.stderr
    assert not (tmp_path / "env").exists()
