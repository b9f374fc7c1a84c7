"""Load cases, the run directory contract and the reference engine on a small specimen."""
import dataclasses
import json

import numpy as np
import pytest

from geodem.workflows.execute import read_result, run_written
from geodem.construct.specimen import build_specimen
from geodem.engines import reference
from geodem.scene import compile as scene_compile
from geodem.analysis import results
from geodem.engines import rundir
from geodem.errors import ParseError, SceneError, UnstableRun
from geodem.geometry import Cylinder, Disc
from geodem.loadcases import loadcase_from_scene
from geodem.runtime import contract
from geodem.scene.schema import dump_scene, scene_from_dict

SMALL = {
    "run": {"name": "small_rock", "seed": 2},
    "material": {"preset": "granite"},
    "solver": {"threads": 1},
    "packing": {"n_particles": 250, "size": ["6 mm", "6 mm", "12 mm"], "record_interval": 500,
                "relax_tolerance": 1e-3},
    "test": {"strain_rate": 50.0, "max_strain": 0.012, "record_interval": 100,
             "settle_steps": 500},
}


def _scene(**over):
    d = {k: dict(v) for k, v in SMALL.items()}
    for sec, vals in over.items():
        d.setdefault(sec, {}).update(vals)
    return scene_from_dict(d)


@pytest.fixture(scope="module")
def specimen():
    return build_specimen(_scene())


def _write(tmp_path, specimen, **over):
    sc = _scene(**over)
    lc = loadcase_from_scene(sc, specimen)
    pr = scene_compile.params_from_scene(sc, specimen, lc)
    reference.write(specimen, lc, pr, tmp_path, dump_scene(sc))
    return lc, pr


def test_specimen_reports_bonds_and_clusters(specimen):
    b = specimen.info["bonds"]
    assert b["n_bonds"] == len(specimen.bonds) > 0
    assert b["mean_bond_coordination"] == pytest.approx(2 * len(specimen.bonds) / 250)
    assert specimen.info["clusters"]["free_fraction"] == pytest.approx(0.25, abs=0.02)
    # cluster bonds are exactly the unbreakable ones
    cl = specimen.particles.cluster
    inside = (cl[specimen.bonds.i] >= 0) & (cl[specimen.bonds.i] == cl[specimen.bonds.j])
    assert np.array_equal(inside, ~specimen.bonds.breakable)


def test_uniaxial_loadcase_follows_the_contract(specimen):
    sc = _scene()
    lc = loadcase_from_scene(sc, specimen)
    assert lc.kind == "uniaxial_compression" and lc.axis == 2 and lc.sign == 1.0
    bottom, top = (np.array(g.particles) for g in lc.groups)
    z = specimen.particles.pos[:, 2]
    d = 2 * specimen.particles.radius.mean()
    assert z[bottom].max() < d and z[top].min() > 12e-3 - d
    v = lc.groups[1].velocity
    assert v[2] == pytest.approx(-50.0 * lc.measure.length_m)
    assert lc.measure.area_m2 == pytest.approx(36e-6)
    t = loadcase_from_scene(_scene(test={"kind": "direct_tension"}), specimen)
    assert t.groups[1].velocity[2] == pytest.approx(-v[2]) and t.sign == -1.0
    assert type(lc).from_dict(json.loads(json.dumps(lc.to_dict()))) == lc


def test_platens_frame_loads_between_seated_platens_at_the_box_faces(specimen):
    """frame = "platens": no glued layers; two seated platens at the packing box's faces
    (the packing's walls pressed the end particles: seating starts them at zero
    force, unseated they are pushed at once), strain over the box height."""
    lc = loadcase_from_scene(_scene(test={"frame": "platens", "platen_friction": 0.3}),
                             specimen)
    assert lc.groups == () and lc.measure.source == "plate"
    bottom, top = lc.plates
    assert bottom.point[2] == 0.0 and top.point[2] == pytest.approx(12e-3)
    assert (bottom.seated, top.seated, top.friction) == (True, True, 0.3)
    assert top.velocity[2] == pytest.approx(-50.0 * 12e-3) and lc.measure.length_m == 12e-3
    p = specimen.particles
    assert (p.pos[:, 2] - p.radius).min() < 0.0         # the ends do overlap the faces
    pr = scene_compile.params_from_scene(_scene(), specimen, lc)
    sim = reference.make_simulation(specimen, lc, pr)
    sim.advance(1)
    unseated = dataclasses.replace(lc, plates=tuple(dataclasses.replace(q, seated=False)
                                                    for q in lc.plates))
    pushed = reference.make_simulation(specimen, unseated, pr)
    pushed.advance(1)
    assert sim.wall_force[0, 2] == 0.0 and pushed.wall_force[0, 2] < -1.0
    with pytest.raises(SceneError, match="test.frame"):
        loadcase_from_scene(_scene(test={"kind": "direct_tension", "frame": "platens"}),
                            specimen)
    with pytest.raises(SceneError, match="test.frame"):
        _scene(test={"frame": "machine"})


def test_keys_the_test_does_not_read_are_warned_about():
    from geodem.loadcases import ignored_settings
    assert ignored_settings(_scene().test) == []
    assert ignored_settings(_scene(test={"platen_friction": 0.5}).test) == [
        "test.platen_friction = 0.5 is not read with test.frame = 'glued' (ignored)"]
    assert ignored_settings(_scene(test={"frame": "platens", "end_layer": 2.0}).test) == [
        "test.end_layer = 2.0 is not read with test.frame = 'platens' (ignored)"]
    assert ignored_settings(_scene(test={"frame": "platens", "platen_friction": 0.5}).test) \
        == []
    assert ignored_settings(_scene(test={"kind": "brazilian", "end_layer": 2.0}).test) == [
        "test.end_layer = 2.0 is not read with test.kind = 'brazilian' (ignored)"]
    assert ignored_settings(_scene(test={"kind": "crushing", "frame": "platens"}).test) == [
        "test.frame = 'platens' is not read with test.kind = 'crushing' (ignored)"]
    from geodem.loadcases import ignored_stone_settings
    assert ignored_stone_settings(_scene(stone={"particles": 300})) == [
        "stone.particles = 300 is not read with specimen.shape = 'auto' (ignored)"]
    assert ignored_stone_settings(_scene(specimen={"shape": "stone"},
                                         stone={"particles": 300})) == []


def test_brazilian_needs_a_disc_and_sets_tb_area():
    sc = _scene(packing={"domain": "cylinder", "size": ["10 mm", "4 mm"]},
                specimen={"shape": "disc"}, test={"kind": "brazilian"})
    sp = build_specimen(sc)
    assert isinstance(sp.geometry, Disc)
    # turned: the disc axis is x, so the x extent is the thickness
    assert np.ptp(sp.particles.pos[:, 0]) < 4e-3 < np.ptp(sp.particles.pos[:, 2])
    lc = loadcase_from_scene(sc, sp)
    assert lc.measure.area_m2 == pytest.approx(np.pi * 10e-3 * 4e-3 / 2)
    lo, hi = lc.plates
    assert lo.normal == (0, 0, 1.0) and hi.normal == (0, 0, -1.0)
    assert hi.velocity[2] < 0 and lc.measure.lateral_axes == (1,)
    with pytest.raises(SceneError, match="specimen.shape"):
        loadcase_from_scene(_scene(test={"kind": "brazilian"}), build_specimen(_scene()))


def test_cut_from_a_larger_packing():
    sc = _scene(specimen={"shape": "cylinder", "cut": True, "cut_size": ["5 mm", "10 mm"]})
    sp = build_specimen(sc)
    g = sp.geometry
    assert isinstance(g, Cylinder) and g.axis == 2
    rel = sp.particles.pos - np.asarray(g.base_centre)
    assert np.all(np.hypot(rel[:, 0], rel[:, 1]) <= 2.5e-3 + 1e-12)
    assert 0 < len(sp.particles) < 250
    with pytest.raises(SceneError, match="specimen.cut_size"):
        build_specimen(_scene(specimen={"shape": "prism", "cut": True,
                                        "cut_size": ["9 mm", "9 mm", "9 mm"]}))


def test_ucs_run_writes_the_run_directory(tmp_path, specimen):
    _write(tmp_path, specimen)
    res = run_written(reference.ENGINE, tmp_path)
    for f in rundir.INPUT_FILES + ("history.csv", "breaks.csv", "result.json",
                                 "particles_final.vtu", "bonds_final.vtu"):
        assert (tmp_path / f).exists(), f
    m = json.loads((tmp_path / "result.json").read_text())
    for k in ("youngs_modulus_Pa", "peak_stress_Pa", "peak_strain", "crack_initiation_stress_Pa",
              "breakage_strain", "bonds_broken_tension", "bonds_broken_compression",
              "compression_break_fraction", "wall_time_s", "steps", "mean_bond_coordination",
              "n_particles", "n_bonds"):
        assert k in m, k
    assert m["peak_stress_Pa"] > 0 and m["youngs_modulus_Pa"] > 0
    assert list(res.history.columns) == rundir.HISTORY_COLUMNS
    br = res.breaks
    assert list(br.columns) == rundir.BREAKS_COLUMNS
    assert len(br) == m["bonds_broken_tension"] + m["bonds_broken_compression"] > 0
    assert set(br["mode"]) <= {"tension", "compression"}
    assert br["cluster_bond"].sum() == 0  # cluster bonds never break
    # every logged bond is a breakable bond between the logged particles
    b = specimen.bonds
    assert np.array_equal(b.i[br["bond"]], br["i"]) and np.array_equal(b.j[br["bond"]], br["j"])
    assert b.breakable[br["bond"]].all()
    assert res.finished


def test_interrupted_run_leaves_history_and_no_result(tmp_path, specimen):
    _write(tmp_path, specimen)
    rows = []

    def stop_after_three(row, strain):
        rows.append(row)
        if len(rows) == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        run_written(reference.ENGINE, tmp_path, on_row=stop_after_three)
    assert not (tmp_path / "result.json").exists()
    with pytest.raises(ParseError, match="did not finish"):
        read_result(reference.ENGINE, tmp_path)
    res = results.parse_run_dir(tmp_path)
    assert not res.finished and res.metrics is None
    assert len(res.history) == 3
    assert res.history["step"].tolist() == [r["step"] for r in rows]


def test_unstable_run_raises_and_writes_no_result(tmp_path, specimen):
    lc, pr = _write(tmp_path, specimen)
    contract.write(str(tmp_path), dataclasses.replace(pr, timestep_s=pr.timestep_s * 30.0))
    with pytest.raises(UnstableRun):
        run_written(reference.ENGINE, tmp_path, vtk=False)
    assert not (tmp_path / "result.json").exists()
    assert "UNSTABLE" in (tmp_path / "log.txt").read_text()


def test_direct_tension_breaks_mostly_in_tension(tmp_path, specimen):
    _write(tmp_path, specimen, test={"kind": "direct_tension", "max_strain": 0.012})
    m = run_written(reference.ENGINE, tmp_path, vtk=False).metrics
    assert m["specimen_tensile_strength_Pa"] == m["peak_stress_Pa"] > 0
    assert m["bonds_broken_tension"] > m["bonds_broken_compression"]


def test_scene_errors_name_the_key():
    with pytest.raises(SceneError, match="test.kind"):
        _scene(test={"kind": "shear"})
    with pytest.raises(SceneError, match="bonds.rest_length"):
        _scene(bonds={"rest_length": "IL2"})
    with pytest.raises(SceneError, match="clusters.stamp_radius"):
        _scene(clusters={"stamp_radius": [3.0, 1.0]})
    with pytest.raises(SceneError, match="specimen.cut_size"):
        _scene(specimen={"shape": "prism", "cut": True, "cut_size": ["1 mm"]})


def test_end_layers_that_glue_nearly_the_whole_specimen_are_refused(specimen):
    """test.end_layer = 4 on a 300-particle 20 mm prism left ~2 diameters free and gave
    E 358 GPa, C0 743 MPa, status ok: the test measured its glued frame."""
    d = 2.0 * float(specimen.particles.radius.mean())
    lo, hi = specimen.geometry.extent(2)
    free = lambda layer: float(hi - lo) - 2.0 * layer * d  # noqa: E731
    fine = 1.0
    assert free(fine) > 3.0 * d
    loadcase_from_scene(_scene(test={"end_layer": fine}), specimen)
    too_thick = (float(hi - lo) / d - 2.9) / 2.0       # leaves 2.9 diameters
    with pytest.raises(SceneError, match="test.end_layer.*mean particle diameters"):
        loadcase_from_scene(_scene(test={"end_layer": too_thick}), specimen)
