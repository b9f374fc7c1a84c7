"""A small bed of stones, built, settled and loaded on the reference solver: the physical
checks of issue 33 (a settled bed at rest, forces that balance gravity and the load,
fragments whose mass adds up to the stones')."""
import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from geodem.scene.schema import load_scene, parse_set
from geodem.workflows.run import run_scene

ROOT = Path(__file__).resolve().parents[2]
EXAMPLE = ROOT / "examples" / "ballast_bed.toml"
#: Two stones of 200 particles in a box where they lie side by side, two load cycles.
SMALL = ["bed.stones=2", "bed.size=[\"110 mm\",\"70 mm\"]", "bed.fill_height=\"120 mm\"",
         "bed.cycles=2", "bed.cycle_force=[\"50 N\",\"300 N\"]", "bed.stress=0",
         "test.record_interval=500", "test.max_strain=0.2"]


@pytest.fixture(scope="module")
def bed_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("bed") / "run"
    scene = load_scene(EXAMPLE, parse_set(SMALL))
    run_scene(scene, ROOT / "examples", out, progress=False)
    return out


@pytest.mark.slow
def test_a_settled_bed_is_at_rest(bed_run):
    from geodem.specimen import Specimen
    info = Specimen.load(bed_run / "specimen.npz").info["bed"]
    assert info["unbalanced_force_ratio"] < 0.01
    assert all(s["removed_mass_fraction"] < 0.2 for s in info["stones"])


@pytest.mark.slow
def test_the_floor_carries_the_weight_and_the_platen_force_at_rest(bed_run):
    from geodem.specimen import Specimen
    sp = Specimen.load(bed_run / "specimen.npz")
    weight = float(sp.particles.mass.sum()) * 9.81
    h = pd.read_csv(bed_run / "history.csv")
    first = h.iloc[0]          # the settled state, the platen just touching
    assert first["floor_force_N"] == pytest.approx(weight + first["axial_force_N"], rel=0.02)
    # slow rows (the platen turning) balance within the bed's inertia
    calm = h[h["kinetic_energy_J"] < 1e-6]
    err = (calm["floor_force_N"] - calm["axial_force_N"] - weight).abs() / weight
    assert len(calm) and float(err.median()) < 0.1


@pytest.mark.slow
def test_the_cycles_run_and_the_fragments_mass_adds_up(bed_run):
    m = json.loads((bed_run / "result.json").read_text())
    assert m["status"] == "ok" and m["stop_reason"] == "cycles" and m["load_cycles"] == 2
    assert m["bed"]["fragment_mass_kg"] == pytest.approx(m["bed"]["stone_mass_kg"], rel=1e-12)
    cyc = pd.read_csv(bed_run / "cycles.csv")
    assert len(cyc) == 3 and (cyc["force_high_N"] >= 300 * 0.95).all()
    frag = pd.read_csv(bed_run / "fragments.csv")
    assert np.isclose(frag["mass_kg"].sum(), m["bed"]["stone_mass_kg"])
    for name in ("settlement.png", "grading.png", "broken_bonds.png", "bed_final.vtu",
                 "bed_history.csv", "stones.csv"):
        assert (bed_run / name).exists(), name


def test_a_bed_without_its_friction_is_refused(tmp_path):
    from geodem.errors import SceneError
    scene = load_scene(EXAMPLE, parse_set(SMALL + ["bed.friction=-1"]))
    with pytest.raises(SceneError, match="bed.friction"):
        run_scene(scene, ROOT / "examples", tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()


def test_stones_that_fold_under_their_weight_are_refused(tmp_path):
    """At the 0.03 tolerance of the crushing examples a 200-particle stone is a mechanism
    (mean bond coordination below 6): the bed says so and names the key."""
    from geodem.errors import SceneError
    scene = load_scene(EXAMPLE, parse_set(SMALL + ["bonds.tolerance=0.03"]))
    with pytest.raises(SceneError, match="bonds.tolerance"):
        run_scene(scene, ROOT / "examples", tmp_path / "run", progress=False)


def test_yade_and_liggghts_refuse_a_bed_by_name(tmp_path):
    from geodem.errors import GeodemError
    from geodem.workflows.run import write_scene
    scene = load_scene(EXAMPLE, parse_set(SMALL))
    for engine in ("yade", "liggghts"):
        with pytest.raises(GeodemError, match="gravity"):
            write_scene(scene, ROOT / "examples", tmp_path / engine, engine=engine,
                        progress=False)
