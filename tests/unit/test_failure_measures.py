"""Failure-process measures (geodem/analysis/failure.py) on synthetic data: the localisation
band, the post-peak arrest, the broken fractions and the break rate (no solver needed)."""
import numpy as np
import pandas as pd
import pytest

from geodem.analysis.failure import break_rate, failure_measures, first_arrest, nice_bin_width
from geodem.analysis.localisation import hemisphere_directions, localisation

D = 1e-3                                 # particle diameter [m]
FAST = dict(n_directions=400, chance_samples=1)   # where neither is read closely
LO, HI = np.array([-5e-3, -5e-3, -10e-3]), np.array([5e-3, 5e-3, 10e-3])   # the prism


def plane_points(normal, n=300, noise=0.05 * D, seed=1):
    """``n`` points of the prism near the plane through its centre with ``normal``."""
    rng = np.random.default_rng(seed)
    normal = np.asarray(normal, float) / np.linalg.norm(normal)
    u = np.cross(normal, [1.0, 0.0, 0.0] if abs(normal[0]) < 0.9 else [0.0, 1.0, 0.0])
    u /= np.linalg.norm(u)
    v = np.cross(normal, u)
    out = []
    while sum(len(o) for o in out) < n:
        a, b = rng.uniform(-25e-3, 25e-3, (2, 4 * n))
        p = np.outer(a, u) + np.outer(b, v) + np.outer(rng.normal(0, noise, 4 * n), normal)
        out.append(p[np.all((p >= LO) & (p <= HI), axis=1)])
    return np.concatenate(out)[:n]


def uniform_points(n, seed=2):
    return np.random.default_rng(seed).uniform(LO, HI, (n, 3))


# --- localisation ----------------------------------------------------------------------------

def test_directions_cover_the_hemisphere_evenly():
    d = hemisphere_directions(1000)
    assert np.allclose(np.linalg.norm(d, axis=1), 1.0) and (d[:, 2] > 0).all()
    # quasi-uniform: every direction of a fine random set has a lattice point within ~2 spacings
    probe = np.random.default_rng(0).normal(size=(500, 3))
    probe /= np.linalg.norm(probe, axis=1)[:, None]
    nearest = np.arccos(np.clip(np.abs(probe @ d.T).max(axis=1), -1, 1))
    assert nearest.max() < 2.0 * np.sqrt(2 * np.pi / 1000)


def test_inclined_plane_is_found_with_its_inclination():
    s45 = np.sqrt(0.5)
    pts = plane_points([s45, 0.0, s45])
    r = localisation(pts, D, axis=2)
    assert r["n_points"] == 300
    assert r["fraction"] > 0.98
    assert r["inclination_deg"] == pytest.approx(45.0, abs=2.0)
    assert abs(abs(np.dot(r["normal"], [s45, 0, s45])) - 1.0) < 2e-3
    assert r["normal"][2] >= 0
    # a uniform cloud in the same box has far fewer points in that band
    assert r["baseline_fraction"] < 0.15 and r["excess"] > 0.8
    assert r["chance_excess"] < 0.1
    # the band reported is the one counted: offset and normal give that fraction
    inside = np.abs(pts @ np.array(r["normal"]) - r["offset_m"]) <= 0.5 * D + 1e-12
    assert inside.mean() == pytest.approx(r["fraction"])
    # a band much wider than the plane's scatter: many normals hold every point, the
    # plane fitted to them is the one (the first found of the ties was 6 degrees off)
    wide = localisation(pts, 2 * D, axis=2, chance_samples=1)
    assert wide["inclination_deg"] == pytest.approx(45.0, abs=0.5)


def test_vertical_plane_is_axial_splitting_and_horizontal_plane_is_90_degrees():
    one = dict(chance_samples=1, n_directions=500)     # the chance excess is not read here
    vertical = localisation(plane_points([np.cos(0.5), np.sin(0.5), 0.0]), D, axis=2, **one)
    assert vertical["fraction"] > 0.98 and vertical["inclination_deg"] < 2.0
    horizontal = localisation(plane_points([0.0, 0.0, 1.0]), D, axis=2, **one)
    assert horizontal["inclination_deg"] > 88.0
    # the inclination is to the loading axis given: the same plane read along x
    along_x = localisation(plane_points([0.0, 0.0, 1.0]), D, axis=0, **one)
    assert along_x["inclination_deg"] < 2.0


def test_a_uniform_cloud_is_no_better_than_chance():
    r = localisation(uniform_points(400), D, axis=2, chance_samples=2)
    assert 0.05 < r["fraction"] < 0.4
    assert r["fraction"] - r["baseline_fraction"] == pytest.approx(r["excess"])
    # the best of many bands is a little denser than the box by chance, no more
    assert 0 < r["excess"] < 0.1 and abs(r["excess"] - r["chance_excess"]) < 0.03
    # chance from reference points (breaks at random among "bonds"): the same verdict
    ref = uniform_points(3000, seed=5)
    r2 = localisation(ref[:400], 2 * D, axis=2, reference=ref, chance_samples=2)
    assert abs(r2["excess"] - r2["chance_excess"]) < 0.03


def test_a_weak_transverse_zone_beats_the_prisms_long_chords():
    # 1200 breaks all over the prism, 180 more in a thin horizontal zone: a vertical
    # band along the diagonal holds more breaks (28 % of the prism against 10 %),
    # the horizontal one holds them densest
    rng = np.random.default_rng(4)
    zone = np.column_stack([rng.uniform(LO[0], HI[0], 180), rng.uniform(LO[1], HI[1], 180),
                            rng.normal(0.0, 0.1 * D, 180)])
    pts = np.concatenate([uniform_points(1200), zone])
    r = localisation(pts, 2 * D, axis=2, box=(LO, HI))
    assert r["inclination_deg"] > 85.0
    assert r["excess"] > r["chance_excess"] + 0.05
    diagonal = np.abs(pts @ np.array([np.sqrt(0.5), -np.sqrt(0.5), 0.0])) <= D
    assert diagonal.mean() > r["fraction"] + 0.03


def test_the_baseline_is_seeded():
    pts = uniform_points(200)
    kw = dict(chance_samples=2, n_directions=400)
    a, b = localisation(pts, D, seed=3, **kw), localisation(pts, D, seed=3, **kw)
    assert a == b
    assert localisation(pts, D, seed=4, **kw)["chance_excess"] != a["chance_excess"]


def test_too_few_points_define_no_band():
    r = localisation(uniform_points(5), D)
    assert r["n_points"] == 5 and r["fraction"] is None and r["inclination_deg"] is None
    assert localisation(np.empty((0, 3)), D)["excess"] is None


# --- arrest, fractions -----------------------------------------------------------------------

def curve(points, n=401):
    """Piecewise-linear stress [Pa] through (strain, MPa) ``points`` on ``n`` rows."""
    e = np.linspace(points[0][0], points[-1][0], n)
    return e, 1e6 * np.interp(e, *zip(*points))


ARREST = [(0.0, 0.0), (0.003, 100.0), (0.0032, 80.0), (0.0036, 95.0), (0.004, 10.0)]


def test_arrest_after_a_20_percent_drop_and_recovery():
    e, s = curve(ARREST)
    ip = int(np.argmax(s))
    row, s_a, e_a = first_arrest(e, s, ip, s[ip])
    assert s_a == pytest.approx(80e6, rel=1e-3) and e_a == pytest.approx(0.0032, abs=2e-5)
    assert row > ip


def test_no_arrest_without_recovery():
    e, s = curve([(0.0, 0.0), (0.003, 100.0), (0.0032, 80.0), (0.0036, 60.0), (0.004, 10.0)])
    # wiggles smaller than the tolerance (2 % of the peak) are no recovery
    s = s + 1e6 * np.sin(np.arange(len(s)))
    ip = int(np.argmax(s))
    assert first_arrest(e, s, ip, s[ip]) is None
    # a larger tolerance-free reading would call them one
    assert first_arrest(e, s, ip, s[ip], tolerance=0.0) is not None


def test_arrest_is_the_minimum_before_the_recovery_not_a_shallow_dip():
    # 100 -> 85, up 1 % (below the tolerance), on down to 70, then back to 90, collapse
    e, s = curve([(0.0, 0.0), (0.003, 100.0), (0.0031, 85.0), (0.00315, 86.0), (0.0033, 70.0),
                  (0.0036, 90.0), (0.004, 5.0)])
    ip = int(np.argmax(s))
    assert first_arrest(e, s, ip, s[ip])[1] == pytest.approx(70e6, rel=1e-3)


def test_arrest_reads_only_the_quasi_static_rows():
    e, s = curve([(0.0, 0.0), (0.003, 100.0), (0.0034, 50.0), (0.004, 5.0)])
    ip = int(np.argmax(s))
    s[ip + 30] += 30e6          # an impact on the frame during the collapse
    assert first_arrest(e, s, ip, s[ip]) is not None
    calm = np.setdiff1d(np.arange(len(s)), [ip + 30])
    assert first_arrest(e, s, ip, s[ip], rows=calm) is None


def history(e, s, broken, sign=1.0):
    n = len(e)
    return pd.DataFrame({"step": np.arange(n) * 100, "axial_strain": sign * e,
                         "axial_stress_Pa": sign * s, "bonds_broken_tension": broken,
                         "bonds_broken_compression": np.zeros(n, int)})


def synthetic_run(sign=1.0):
    """The ARREST curve, 200 breakable bonds: 10 broken at the peak, 60 at the 80 % row, 150."""
    e, s = curve(ARREST)
    ip = int(np.argmax(s))
    k80 = ip + 1 + int(np.argmax(s[ip + 1:] < 80e6))
    broken = np.zeros(len(e), int)
    broken[ip - 20:] = 10
    broken[k80:] = 60
    broken[-10:] = 150
    # the first 60 breaks in a 45-degree band, the later 90 all over the prism
    pts = np.concatenate([plane_points([1.0, 0.0, 1.0], 60), uniform_points(90)])
    metrics = {"peak_stress_Pa": float(s[ip]), "peak_strain": float(e[ip]),
               "crack_initiation_stress_Pa": 40e6}
    return history(e, s, broken, sign), pts, metrics, (e, s, ip, k80)


@pytest.mark.parametrize("kind,sign", [("uniaxial_compression", 1.0), ("direct_tension", -1.0)])
def test_fractions_arrest_and_localisation_of_a_synthetic_run(kind, sign):
    h, pts, metrics, (e, s, ip, k80) = synthetic_run(sign)
    f = failure_measures(h, pts, metrics, axis=2, mean_diameter=D, n_breakable=200, kind=kind,
                         **FAST)
    assert f["crack_initiation_over_peak"] == pytest.approx(0.4)
    assert f["broken_fraction_at_peak"] == pytest.approx(10 / 200)
    assert f["broken_fraction_at_80_post_peak"] == pytest.approx(60 / 200)
    assert f["strain_at_80_post_peak"] == pytest.approx(e[k80])
    assert f["broken_fraction_final"] == pytest.approx(150 / 200)
    assert f["arrest_stress_Pa"] == pytest.approx(80e6, rel=1e-3)
    assert f["stress_drop_at_arrest"] == pytest.approx(0.2, abs=2e-3)
    # up to the 80 % row only the band had broken: localised; at the end, diluted
    at80, final = f["localisation"]["at_80_post_peak"], f["localisation"]["final"]
    assert at80["band_1d"]["n_points"] == 60 and final["band_1d"]["n_points"] == 150
    assert at80["band_1d"]["fraction"] > 0.95
    assert at80["band_1d"]["inclination_deg"] == pytest.approx(45.0, abs=3.0)
    assert final["band_1d"]["fraction"] < 0.7
    assert final["band_2d"]["fraction"] >= final["band_1d"]["fraction"]
    assert at80["band_1d"]["excess"] > final["band_1d"]["excess"] > 0


def test_the_first_tenth_is_the_process_zone_before_the_debris():
    """localisation["first"]: the first 10 % of the breakable bonds to break (here 20 of 200,
    all in the band), localised where the whole set is diluted by the later uniform breaks."""
    h, pts, metrics, _ = synthetic_run()
    f = failure_measures(h, pts, metrics, 2, D, 200, **FAST)
    first, final = f["localisation"]["first"]["band_2d"], f["localisation"]["final"]["band_2d"]
    assert first["n_points"] == 20 and first["fraction"] == 1.0
    assert first["inclination_deg"] == pytest.approx(45.0, abs=5.0)
    assert first["excess"] > final["excess"] + 0.2
    # fewer breaks than a tenth of the bonds: no first set
    assert failure_measures(h, pts[:15], metrics, 2, D, 200, **FAST)["localisation"][
        "first"] is None


def test_break_steps_select_the_breaks_up_to_the_80_percent_row():
    h, pts, metrics, (e, s, ip, k80) = synthetic_run()
    steps = np.r_[np.full(60, h["step"][k80]), np.full(90, h["step"].iloc[-1])]
    f = failure_measures(h, pts, metrics, 2, D, 200, break_steps=steps, **FAST)
    assert f["localisation"]["at_80_post_peak"]["band_2d"]["n_points"] == 60
    steps[:] = h["step"][k80]             # all broke by the 80 % row: one set
    f = failure_measures(h, pts, metrics, 2, D, 200, break_steps=steps, **FAST)
    assert f["localisation"]["at_80_post_peak"] == f["localisation"]["final"]


def test_runs_without_failure_or_breaks_give_none():
    h, pts, metrics, _ = synthetic_run()
    none = {"peak_stress_Pa": None, "peak_strain": None, "crack_initiation_stress_Pa": None}
    f = failure_measures(h, pts, none, 2, D, 200, **FAST)
    for k in ("crack_initiation_over_peak", "broken_fraction_at_peak",
              "broken_fraction_at_80_post_peak", "arrest_stress_Pa", "arrest_strain",
              "stress_drop_at_arrest"):
        assert f[k] is None
    assert f["broken_fraction_final"] == pytest.approx(0.75)
    assert f["localisation"]["final"]["band_1d"]["fraction"] is not None
    assert f["localisation"]["at_80_post_peak"] is None
    # no breaks at all, no breakable bonds: no band, no fraction
    f = failure_measures(h, np.empty((0, 3)), metrics, 2, D, 0, **FAST)
    assert f["broken_fraction_at_peak"] is None and f["arrest_stress_Pa"] is not None
    assert f["localisation"]["final"]["band_1d"]["fraction"] is None
    # no crack initiation: no ratio; a run that never fell to 80 %: no 80 % row
    e, s = curve([(0.0, 0.0), (0.003, 100.0), (0.004, 90.0)])
    f = failure_measures(history(e, s, np.zeros(len(e), int)), pts, {
        "peak_stress_Pa": 100e6, "peak_strain": 0.003, "crack_initiation_stress_Pa": None},
        2, D, 200, **FAST)
    assert f["crack_initiation_over_peak"] is None
    assert f["broken_fraction_at_80_post_peak"] is None and f["broken_fraction_at_peak"] == 0
    assert failure_measures(h.iloc[:0], pts, metrics, 2, D, 200)["broken_fraction_final"] is None


# --- break rate ------------------------------------------------------------------------------

def test_break_rate_counts_every_break_of_the_loading_once():
    h, *_ = synthetic_run(sign=-1.0)
    h.loc[:, "bonds_broken_tension"] += 3            # broken while settling: not counted
    r = break_rate(h, "direct_tension")
    assert r["bin_width"] == nice_bin_width(0.004) == pytest.approx(5e-5)
    assert r["counts"].sum() == 150
    assert np.allclose(r["rate"], r["counts"] / r["bin_width"])
    assert r["edges"][0] <= 0 and r["edges"][-1] >= 0.004       # loading sense
    assert np.all(np.diff(r["edges"]) > 0)
    # the 90 last breaks all came in one row, i.e. that row's bin
    e = -h["axial_strain"].to_numpy()
    assert r["counts"][np.searchsorted(r["edges"], e[-10], side="right") - 1] == 90
    assert break_rate(h.iloc[:1]) is None


def test_a_point_far_outside_bounds_the_search_instead_of_exhausting_memory():
    """One particle at x = 1000 m in a 10 mm specimen made the band search allocate 24 GB."""
    from geodem.analysis.localisation import localisation
    rng = np.random.default_rng(0)
    pts = rng.uniform(0, 0.01, (200, 3))
    ref = rng.uniform(0, 0.01, (500, 3))
    ref[5, 0] = 1000.0
    with pytest.raises(ValueError, match="far outside the specimen"):
        localisation(pts, 1e-3, reference=ref)


def test_a_specimen_with_a_particle_far_outside_its_shape_is_refused(tmp_path):
    from geodem.errors import GeodemError
    from geodem.geometry import Box
    from geodem.specimen import Particles, Specimen
    pos = np.array([[0.001, 0.001, 0.001], [0.002, 0.001, 0.001], [1000.0, 0.001, 0.001]])
    sp = Specimen(Particles(pos, np.full(3, 5e-4), 2650.0),
                  geometry=Box(lower_corner=(0, 0, 0), size=(0.01, 0.01, 0.01)))
    sp.save(tmp_path / "far.npz")
    with pytest.raises(GeodemError, match="outside the specimen's box by more than a diameter"):
        Specimen.load(tmp_path / "far.npz")
