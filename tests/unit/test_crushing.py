"""Single-stone crushing: placement, the load case, its measures, a run."""
import math
from pathlib import Path

import numpy as np
import pytest

from geodem.analysis.kind_metrics import EXTRA_METRICS
from geodem.construct.placement import place_on_platen, rotated, rotation_onto, support, width
from geodem.construct.stones import ellipsoid_stone
from geodem.errors import SceneError
from geodem.specimen import Bonds, Particles, Specimen

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
#: A stone small enough for the suite: 100 particles cut from 350.
TINY = ["packing.n_particles=350", "stone.particles=100"]


def _lattice_stone(seed, spacing=1e-3):
    """Spheres on a jittered lattice inside a stone polyhedron (no packing, no bonds)."""
    shape = ellipsoid_stone(8e-3, seed=seed)
    rng = np.random.default_rng(seed)
    g = np.arange(-10, 11) * spacing
    pts = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    pts = pts + rng.normal(0, 0.05 * spacing, pts.shape)
    pts = pts[shape.polyhedron.contains(pts)]
    parts = Particles(pts, np.full(len(pts), 0.5 * spacing), 2650.0,
                      np.full(len(pts), -1, np.int32))
    sp = Specimen(parts, Bonds.empty(), shape.polyhedron, {})
    # start from a random orientation, not the cut one
    from scipy.spatial.transform import Rotation
    rot = Rotation.random(random_state=seed).as_matrix()
    return rotated(sp, rot, pts.mean(axis=0))


def _turn(u, angle, rng):
    axis = np.cross(u, rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    return u * math.cos(angle) + np.cross(axis, u) * math.sin(angle)


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_a_placed_stone_rests_between_the_platens(seed):
    """After the placement no small turn brings the platens closer (a local minimum of the
    platens' distance: nothing tips under a squeeze), the lowest particle touches z = min,
    and the turned stone is the same stone (distances, polyhedron around its centres)."""
    sp = _lattice_stone(seed)
    placed, how = place_on_platen(sp)
    p = placed.particles
    c = np.average(p.pos, axis=0, weights=p.mass)
    q, r = p.pos - c, p.radius
    down = np.array([0.0, 0.0, -1.0])
    w0 = width(q, r, down)[0]
    rng = np.random.default_rng(seed)
    for angle in np.radians([0.2, 1.0, 3.0]):
        for _ in range(100):
            assert width(q, r, _turn(down, angle, rng))[0] >= w0 - 2e-3 * r.mean()
    assert how["lower_supports"] >= 1 and how["upper_supports"] >= 1
    i, j = 0, len(p.pos) - 1
    assert np.linalg.norm(p.pos[i] - p.pos[j]) == pytest.approx(
        np.linalg.norm(sp.particles.pos[i] - sp.particles.pos[j]), rel=1e-12)
    assert placed.geometry.contains(p.pos).all()
    assert support(q, r, down)[0] == pytest.approx(c[2] - (p.pos[:, 2] - r).min(), rel=1e-12)


def test_rotation_onto_turns_one_vector_onto_another():
    rng = np.random.default_rng(0)
    for _ in range(20):
        u, v = rng.normal(size=3), rng.normal(size=3)
        u, v = u / np.linalg.norm(u), v / np.linalg.norm(v)
        R = rotation_onto(u, v)
        np.testing.assert_allclose(R @ u, v, atol=1e-12)
        np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
        assert np.linalg.det(R) == pytest.approx(1.0)
    R = rotation_onto(np.array([0, 0, 1.0]), np.array([0, 0, -1.0]))    # half a turn
    np.testing.assert_allclose(R @ [0, 0, 1.0], [0, 0, -1.0], atol=1e-12)
    assert np.linalg.det(R) == pytest.approx(1.0)


def test_crushing_measures_from_the_peak_row():
    """sigma_char = F / d^2 at failure (Eq. 10) with d = d0 (1 - e): the contract's stress
    F / d0^2 over (1 - e)^2; p_min over the larger, p_avg over the mean contact area."""
    m = {"peak_stress_Pa": 80e6, "peak_strain": 0.04, "load_onset_strain": 0.0}
    row = {"axial_force_N": 2e5, "contact_area_lower_m2": 6e-4, "contact_area_upper_m2": 2e-4}
    assert EXTRA_METRICS["sigma_char_Pa"](m, row) == pytest.approx(80e6 / 0.96 ** 2)
    assert EXTRA_METRICS["p_min_Pa"](m, row) == pytest.approx(2e5 / 6e-4)
    assert EXTRA_METRICS["p_avg_Pa"](m, row) == pytest.approx(2e5 / 4e-4)
    assert EXTRA_METRICS["breakage_strain"](m, row) == 0.04
    # travel before the load onset (a stone bouncing between the platens) is no strain
    m2 = {**m, "load_onset_strain": 0.01}
    assert EXTRA_METRICS["breakage_strain"](m2, row) == pytest.approx(0.03 / 0.99)
    assert EXTRA_METRICS["peak_force_N"](m, None) is None


@pytest.fixture(scope="module")
def tiny_stone():
    from geodem.construct.specimen import build_specimen
    from geodem.scene.schema import load_scene, parse_set
    scene = load_scene(EXAMPLES / "ballast_crushing.toml", parse_set(TINY))
    return scene, build_specimen(scene, EXAMPLES)


def test_the_stone_scene_builds_a_placed_stone_of_the_asked_size(tiny_stone):
    scene, sp = tiny_stone
    info = sp.info["stone"]
    assert len(sp.particles) == 100
    assert info["equivalent_diameter_m"] == pytest.approx(0.05, rel=1e-9)
    assert sp.geometry.contains(sp.particles.pos).all()
    assert info["placement"]["lower_supports"] >= 1
    assert len(sp.bonds) > 0 and (sp.particles.cluster >= 0).any()


def test_the_crushing_load_case_lays_the_platens_on_the_stone(tiny_stone):
    from geodem.loadcases import loadcase_from_scene
    from geodem.runtime.signals import CRUSHING_SIGNALS
    scene, sp = tiny_stone
    lc = loadcase_from_scene(scene, sp)
    p = sp.particles
    lo, hi = (p.pos[:, 2] - p.radius).min(), (p.pos[:, 2] + p.radius).max()
    bottom, top = lc.plate("bottom"), lc.plate("top")
    assert bottom.point[2] == pytest.approx(lo) and top.point[2] == pytest.approx(hi)
    assert lc.measure.area_m2 == pytest.approx((hi - lo) ** 2)
    assert top.velocity[2] == pytest.approx(-scene.test.strain_rate * (hi - lo))
    assert lc.signals == CRUSHING_SIGNALS and not (bottom.seated or top.seated)


def test_crushing_needs_a_stone_and_a_stone_is_not_cut_again():
    from geodem.construct.specimen import build_specimen
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene.schema import load_scene, parse_set
    scene = load_scene(EXAMPLES / "granite_ucs.toml",
                       parse_set(["test.kind=crushing", "packing.n_particles=60"]))
    with pytest.raises(SceneError, match="specimen.shape.*stone"):
        loadcase_from_scene(scene, build_specimen(scene, EXAMPLES))
    with pytest.raises(SceneError, match="specimen.cut"):
        load_scene(EXAMPLES / "ballast_crushing.toml", parse_set(["specimen.cut=true"]))
    scene = load_scene(EXAMPLES / "ballast_crushing.toml",
                       parse_set(["packing.n_particles=100", "stone.particles=200"]))
    with pytest.raises(SceneError, match="stone.particles"):
        build_specimen(scene, EXAMPLES)


def test_a_placed_stone_tilted_a_little_comes_back_to_the_same_rest(tiny_stone):
    """The rest is stable: tilted by 2 degrees either way, the placed stone is laid back
    into the same orientation (up to a turn about the vertical, which the platens do not
    feel). A squeeze of the reference solver cannot show this: Cundall damping slows a
    rigid turn so much that a stone tilted 25 degrees turned 0.08 degrees over 1 % of
    platen travel, as the placed one did (0.16)."""
    from geodem.construct.placement import rest_direction
    _, sp = tiny_stone
    p = sp.particles
    for tilt in (2.0, -2.0):
        a = math.radians(tilt)
        rot = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
        s2 = rotated(sp, rot, p.pos.mean(axis=0))
        _, u, _ = rest_direction(s2.particles.pos, p.radius, p.mass)
        # the rest of the tilted stone is the original's vertical, tilted with it
        back = rot @ np.array([0.0, 0.0, -1.0])
        assert math.degrees(math.acos(np.clip(u @ back, -1, 1))) < 0.05


def test_a_crushing_run_writes_its_measures_and_figures(tiny_stone, tmp_path):
    from geodem.workflows.run import run_scene
    scene, _ = tiny_stone
    res, m = run_scene(scene, EXAMPLES, tmp_path / "run", progress=False)
    assert m["status"] == "ok", m
    assert m["kind"] == "crushing"
    assert m["sigma_char_Pa"] == pytest.approx(
        m["peak_stress_Pa"] / (1 - m["peak_strain"]) ** 2)
    assert 0 < m["p_min_Pa"] <= m["p_avg_Pa"]
    assert m["contact_area_lower_m2"] > 0 and m["contact_area_upper_m2"] > 0
    onset = m["load_onset_strain"]
    assert m["breakage_strain"] == pytest.approx((m["peak_strain"] - onset) / (1 - onset))
    assert 0 <= onset < m["peak_strain"]
    for name in ("stone.png", "stone.stl", "contact_areas.png", "peak_state.npz",
                 "stress_strain.png"):
        assert (tmp_path / "run" / name).exists(), name
    import trimesh
    mesh = trimesh.load(tmp_path / "run" / "stone.stl")
    assert mesh.is_watertight and mesh.volume == pytest.approx(
        math.pi / 6 * 0.05 ** 3, rel=1e-6)


def test_the_contact_areas_at_the_peak_are_a_median_of_the_rows_around_it():
    """One history row's area flipped with one particle at zero overlap (a 2-particle
    contact halved from one row to the next): the metric takes the median of the rows
    around the peak, not the peak row alone."""
    import pandas as pd

    from geodem.analysis.kind_metrics import peak_row
    n = 11
    h = pd.DataFrame({"axial_force_N": np.linspace(0, 1e5, n),
                      "contact_area_lower_m2": np.full(n, 1.2e-4),
                      "contact_area_upper_m2": np.full(n, 1.25e-4)})
    h.loc[8, "contact_area_lower_m2"] = 0.6e-4            # the peak row's flip
    row = peak_row(h, 8)
    assert row["contact_area_lower_m2"] == pytest.approx(1.2e-4)
    assert row["contact_area_upper_m2"] == pytest.approx(1.25e-4)
    assert row["axial_force_N"] == h.loc[8, "axial_force_N"]
    assert h.loc[8, "contact_area_lower_m2"] == 0.6e-4    # the history itself untouched
