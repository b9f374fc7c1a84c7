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
#: Two stones of 200 particles in a box where both lie on the floor (a stone dropped on
#: another's flank slides for a simulated second: docs/bed.md), two load cycles.
SMALL = ["bed.stones=2", "bed.size=[\"200 mm\",\"100 mm\"]", "bed.fill_height=\"120 mm\"",
         "bed.cycles=2", "bed.cycle_force=[\"50 N\",\"300 N\"]", "bed.stress=0",
         "test.record_interval=50", "test.strain_rate=0.02", "test.max_strain=0.2"]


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
    # loaded and calm (the quieter half of the rows with the platen pushing): the floor
    # carries the platen's force and the weight, the frictionless walls nothing
    loaded = h[h["axial_force_N"] > 10 * weight]
    calm = loaded[loaded["kinetic_energy_J"] <= loaded["kinetic_energy_J"].median()]
    err = (calm["floor_force_N"] - calm["axial_force_N"] - weight).abs() / calm["axial_force_N"]
    assert len(calm) > 10 and float(err.median()) < 0.02
    assert (h["wall_force_N"].abs() < 1e-9).all() or (h["wall_force_N"] >= 0).all()


@pytest.mark.slow
def test_the_cycles_run_and_the_fragments_mass_adds_up(bed_run):
    m = json.loads((bed_run / "result.json").read_text())
    assert m["status"] == "ok" and m["stop_reason"] == "cycles" and m["load_cycles"] == 2
    assert m["bed"]["fragment_mass_kg"] == pytest.approx(m["bed"]["stone_mass_kg"], rel=1e-12)
    cyc = pd.read_csv(bed_run / "cycles.csv")
    assert len(cyc) == 2 and (cyc["force_high_N"] >= 300 * 0.95).all()
    frag = pd.read_csv(bed_run / "fragments.csv")
    assert np.isclose(frag["mass_kg"].sum(), m["bed"]["stone_mass_kg"])
    for name in ("settlement.png", "grading.png", "broken_bonds.png", "bed_final.vtu",
                 "bed_history.csv", "stones.csv", "force_chains.csv", "force_chains.png"):
        assert (bed_run / name).exists(), name
    chains = pd.read_csv(bed_run / "force_chains.csv")
    assert set(chains["state"]) <= {"settled", "final"}
    assert set(m["bed"]["force_chains"]) == {"settled", "final"}
    # the VTK file of the chains where two stones touch at the end (it reads back), none
    # where they do not (a file of no cells does not)
    vtu = bed_run / "force_chains_final.vtu"
    assert vtu.exists() == (m["bed"]["force_chains"]["final"]["stone_pairs"] > 0)
    if vtu.exists():
        import meshio
        assert len(meshio.read(vtu).cells[0].data) >= 1


@pytest.mark.slow
def test_cycles_turn_at_their_forces_whatever_the_record_interval(bed_run, tmp_path):
    """The platen turns where its force passes a cycle's force, looked for every
    CYCLE_TURN_STEPS, not at the next history row: the same bed cycled with rows 40 times
    as far apart runs the same steps, so the rows both write are the same rows. (Turned at
    the rows, the example's sleeper turned a 0.2-1.5 kN cycle at 69 N and 1.6 kN with rows
    of 1000 steps, and its settlement moved by 17 % with record_interval.)"""
    from geodem.runtime.loop import CYCLE_TURN_STEPS
    runs = {}
    for every in (50, 2000):
        assert every % CYCLE_TURN_STEPS == 0
        out = tmp_path / f"rows_{every}"
        scene = load_scene(EXAMPLE, parse_set(SMALL + [
            f"test.record_interval={every}", f"specimen.source={bed_run / 'specimen.npz'}"]))
        run_scene(scene, ROOT / "examples", out, progress=False)
        runs[every] = pd.read_csv(out / "history.csv")
    both = runs[2000].merge(runs[50], on="step", suffixes=("", "_fine"))
    assert len(both) >= 0.9 * len(runs[2000]) and both["load_cycle"].max() == 1
    for col in ("settlement_m", "axial_force_N", "load_cycle"):
        assert np.allclose(both[col], both[col + "_fine"], rtol=1e-9, atol=0), col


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


def test_yade_refuses_a_cylinder_by_name(tmp_path):
    from geodem.errors import GeodemError
    from geodem.workflows.run import write_scene
    scene = load_scene(EXAMPLE, parse_set(SMALL + ["bed.container=cylinder",
                                                   "bed.size=[\"200 mm\"]"]))
    with pytest.raises(GeodemError, match="bed.container"):
        write_scene(scene, ROOT / "examples", tmp_path / "yade", engine="yade",
                    progress=False)
    assert not (tmp_path / "yade").exists()


@pytest.mark.slow
def test_a_bed_of_one_stone_crushes_as_the_single_stone(tmp_path):
    """One stone on a frictionless floor under the oedometer's platen is the crushing test
    of the same placed stone, but for gravity: their forces agree to the first drop."""
    from scipy.spatial import ConvexHull

    from geodem.engines import reference
    from geodem.geometry.polyhedron import ConvexPolyhedron
    from geodem.loadcases.crushing import crushing
    from geodem.scene.compile import params_from_scene
    from geodem.specimen import Particles, Specimen
    from geodem.workflows.execute import run_written
    one = ["bed.stones=1", "bed.size=[\"150 mm\",\"150 mm\"]", "bed.fill_height=\"120 mm\"",
           "bed.stress=0", "bed.floor_friction=0", "test.record_interval=200",
           "test.max_strain=0.06", "test.strain_rate=5"]
    scene = load_scene(EXAMPLE, parse_set(one))
    run_scene(scene, ROOT / "examples", tmp_path / "bed", progress=False)
    bed = Specimen.load(tmp_path / "bed" / "specimen.npz")
    p = bed.particles
    hull = ConvexHull(p.pos)
    n, d = hull.equations[:, :3], -hull.equations[:, 3]
    stone = Specimen(Particles(p.pos, p.radius, p.density, p.cluster), bed.bonds,
                     ConvexPolyhedron(normals=tuple(map(tuple, n)), offsets=tuple(d + 1e-3)))
    lc = crushing(stone, scene.test)
    params = params_from_scene(load_scene(EXAMPLE, parse_set(
        one + ["specimen.shape=stone", "test.kind=crushing"])), stone, lc)
    rd = Path(reference.ENGINE.write(stone, lc, params, tmp_path / "crush"))
    run_written(reference.ENGINE, rd)
    hb = pd.read_csv(tmp_path / "bed" / "history.csv")
    hc = pd.read_csv(rd / "history.csv")
    peak = float(hc["axial_force_N"].max())
    e_peak = float(hc.loc[hc["axial_force_N"].idxmax(), "axial_strain"])
    upto = hb[hb["axial_strain"] <= e_peak]
    # measured: 44.72 kN crushing, 44.75 kN in the bed (0.05 %), 146 bonds broken
    assert float(upto["axial_force_N"].max()) == pytest.approx(peak, rel=0.01)
    assert hc["bonds_broken_compression"].iloc[-1] + hc["bonds_broken_tension"].iloc[-1] > 0


@pytest.mark.slow
def test_the_sleeper_starts_on_the_stones_under_it(bed_run):
    """Not on the bed's highest particle: a sleeper over a lower stone would travel to it
    through the air and report that travel as settlement."""
    from geodem.loadcases.bed import sleeper
    from geodem.specimen import Specimen
    sp = Specimen.load(bed_run / "specimen.npz")
    scene = load_scene(EXAMPLE, parse_set(SMALL + ["test.kind=sleeper",
                                                   "bed.sleeper=[\"40 mm\",\"40 mm\"]"]))
    lc = sleeper(sp, scene.test, scene.bed)
    p = sp.particles
    # the sleeper is a solid rectangle: the particles under it and those beyond its edges
    # by less than their radius
    e = np.linalg.norm(np.maximum(np.abs(p.pos[:, :2] - [0.1, 0.05]) - 0.02, 0.0), axis=1)
    near = e < p.radius
    start = float((p.pos[near, 2] + np.sqrt(p.radius[near] ** 2 - e[near] ** 2)).max())
    assert lc.plate("platen").point[2] == pytest.approx(start)
    assert start < float((p.pos[:, 2] + p.radius).max())
    assert lc.measure.area_m2 == pytest.approx(0.04 * 0.04)


@pytest.mark.parametrize("grading", ["[[31.5,10],[63,100]]", "[[40,0],[31.5,100]]",
                                     "[[31.5,0],[63,90]]"])
def test_a_grading_must_run_from_0_to_100_percent_over_rising_sieves(grading):
    from geodem.errors import SceneError
    with pytest.raises(SceneError, match="bed.grading"):
        load_scene(EXAMPLE, parse_set([f"bed.grading={grading}"]))


def test_a_sleeper_wider_than_its_container_is_refused_at_once():
    from geodem.errors import SceneError
    with pytest.raises(SceneError, match="bed.sleeper"):
        load_scene(EXAMPLE, parse_set(["bed.sleeper=[\"500 mm\",\"50 mm\"]"]))


@pytest.mark.slow
def test_a_reused_bed_keeps_its_container_and_the_table_has_no_rock_failure_rows(bed_run,
                                                                                  tmp_path):
    """A settled bed reused in a container of another size would stand inside the wrong
    walls: refused naming the key, no folder left. The bed's table prints its own rows,
    not the rock's crack initiation and damage band (a dynamic sleeper run crashed there)."""
    from geodem.errors import SceneError
    from geodem.report.paper import format_table
    src = f"specimen.source={bed_run / 'specimen.npz'}"
    scene = load_scene(EXAMPLE, parse_set(SMALL + [src, "bed.size=[\"300 mm\",\"160 mm\"]"]))
    with pytest.raises(SceneError, match="bed.size"):
        run_scene(scene, ROOT / "examples", tmp_path / "run", progress=False)
    assert not (tmp_path / "run").exists()
    # nor may it name other stones (a new user's 5 stones of a finer grading ran the
    # source's 3 without a word)
    for other, key in (("bed.stones=5", "bed.stones"),
                       ("bed.grading=[[10,0],[20,100]]", "bed.grading"),
                       ("stone.aspect=[0.5,0.5]", "stone.aspect")):
        scene = load_scene(EXAMPLE, parse_set(SMALL + [src, other]))
        with pytest.raises(SceneError, match=key.replace(".", r"\.")):
            run_scene(scene, ROOT / "examples", tmp_path / "run", progress=False)
        assert not (tmp_path / "run").exists()
    m = json.loads((bed_run / "result.json").read_text())
    table = format_table(m)
    assert "Marsal" in table and "crack initiation" not in table
