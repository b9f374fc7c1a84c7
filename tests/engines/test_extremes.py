"""Stability and correctness at the extremes, as tests.

SPEC.md section 11: "Numerical stability at the extremes: very stiff or very
soft bonds, wide size ratios, high confinement, time steps near the critical
one. An unstable run is detected and reported, never returned as a result."
High confinement is the triaxial membrane at up to 200 MPa (section 6 below,
on a specimen of its own).

The runs go through the scene, as a user's do (``[clusters]
stiffness_factor``, ``[packing] half_width``, ``[material]
youngs_modulus``, ``[solver] timestep_safety``): one 150-particle granite
specimen (tests/conftest.py's ``small_rock_text``, seed 2: bond coordination
5.4, E 17.6 GPa, C0 107 MPa at 0.77 % strain) is packed once and reused as
a bonded ``specimen.source``, which takes the scene's bond properties. Where a
criterion is tighter than that floppy specimen's roundoff allows (see
"Roundoff" below), a bonded FCC lattice of geodem.construct.lattice (144
particles, bond coordination 8.6, rigid) stands in.

The critical time step is measured independently of the solver's rule: the
largest eigenvalue of ``M^-1/2 K M^-1/2`` of the bond network, the glued end
layers held, gives ``dt_c = 2 / omega_max`` of the leapfrog scheme
(:func:`_critical_safety` expresses it as the ``solver.timestep_safety`` it
corresponds to).

Roundoff: scaling lengths by 1000 is not exact in binary, and the model's
dynamics amplify a last-bit difference: Cundall's local damping switches
sign with ``F . v`` (a flip costs ``2 lambda |F|``) and failure is an
avalanche. On the 150-particle specimen at its 50 1/s, 1e3 x lengths moved
E by 1 % and 3 %; on a 384-particle lattice in compression, 1e-15 noise on
the positions alone moves C0 by 4 % (144 particles: 0.2 %) while E stays
within 1e-4. A scaling by a power of two is exact, so the scene's whole chain
must then give the same run bit for bit, which is the sharp test for a
hidden absolute length; the 1e3 scalings are judged where the peak is no
avalanche's knife edge (direct tension: 1e-15 noise moves it by 2e-5).
"""
import dataclasses
import math

import numpy as np
import pandas as pd
import pytest

from geodem.workflows.execute import run_written
from geodem.engines import liggghts, reference, yade
from geodem.scene import compile as scene_compile
from geodem.errors import SceneError, UnstableRun
from geodem.geometry import Box
from geodem.specimen import Particles, Specimen
from geodem.runtime import laws

from geodem.construct.lattice import lattice_specimen

#: the lattice of the engine and bond-modulus tests: 3 x 3 x 4 FCC cells, 144
#: particles, clusters in every third cell (as tests/engines/test_liggghts.py's)
LATTICE_CELLS = (3, 3, 4)


# -- helpers -------------------------------------------------------------------
@pytest.fixture(scope="module")
def work(tmp_path_factory, small_rock_text):
    """A folder with the small granite scene (scene.toml) and its bonded specimen
    (specimen.npz, packed and bonded once: ~10 s)."""
    from geodem.construct.specimen import build_specimen
    from geodem.scene.schema import load_scene, parse_set
    d = tmp_path_factory.mktemp("extremes")
    (d / "scene.toml").write_text(small_rock_text)
    sp = build_specimen(load_scene(d / "scene.toml", parse_set(["run.seed=2"])), d)
    sp.save(d / "specimen.npz")
    return d


#: These runs judge stability at 50 1/s, far from the accuracy of the scene default
#: (6e-5 passes only peaks within ~2 % of the converged one): the limit they check
#: "quasi-static" against is the one they were measured with.
STABILITY_QUASI_STATIC_LIMIT = "test.quasi_static_limit=5e-4"


def _scene(work, *sets, source=None):
    from geodem.scene.schema import load_scene, parse_set
    src = source or work / "specimen.npz"
    return load_scene(work / "scene.toml", parse_set([f'specimen.source="{src}"',
                                                      STABILITY_QUASI_STATIC_LIMIT, *sets]))


def _run(work, name, *sets, source=None):
    """run_scene of the small scene on a bonded source: (Result, metrics)."""
    from geodem.workflows.run import run_scene
    return run_scene(_scene(work, *sets, source=source), work, work / name, progress=False)


@pytest.fixture(scope="module")
def base_run(work):
    """The scene as it stands (stiffness factor 5, safety 0.2, 50 1/s): (Result, metrics)."""
    return _run(work, "base")


def _critical_safety(specimen, loadcase, youngs_modulus):
    """The ``solver.timestep_safety`` at which leapfrog becomes unstable, undamped.

    ``dt_c = 2 / omega_max`` with ``omega_max^2`` the largest eigenvalue of
    ``M^-1/2 K M^-1/2`` of the bonds (normal springs ``k n n^T``; the bonds
    are relaxed, IL0, so there is no geometric stiffness), the particles of
    the loading groups held; divided by the rule's ``min sqrt(m / k_link)``
    (:func:`geodem.engines.base.stable_timestep` at safety 1).
    """
    p, b = specimen.particles, specimen.bonds
    n = len(p.radius)
    d = p.pos[b.j] - p.pos[b.i]
    nrm = d / np.linalg.norm(d, axis=1)[:, None]
    blocks = b.stiffness[:, None, None] * nrm[:, :, None] * nrm[:, None, :]
    K = np.zeros((n, 3, n, 3))
    np.add.at(K, (b.i, slice(None), b.i), blocks)
    np.add.at(K, (b.j, slice(None), b.j), blocks)
    np.add.at(K, (b.i, slice(None), b.j), -blocks)
    np.add.at(K, (b.j, slice(None), b.i), -blocks)
    held = np.zeros(n, bool)
    for g in loadcase.groups:
        held[np.asarray(g.particles, np.int64)] = True
    free = np.nonzero(~held)[0]
    A = K[free][:, :, free].reshape(3 * len(free), 3 * len(free))
    w = np.repeat(1.0 / np.sqrt(p.mass[free]), 3)
    omega2 = np.linalg.eigvalsh(w[:, None] * A * w[None, :])[-1]
    return 2.0 / math.sqrt(omega2) / scene_compile.stable_timestep(specimen, youngs_modulus, 0.0, 1.0)


def _scaled(specimen, s):
    """``specimen`` with every length times ``s`` (a bonded source: the scene rebonds it)."""
    p, g = specimen.particles, specimen.geometry
    assert isinstance(g, Box)
    return Specimen(Particles(p.pos * s, p.radius * s, p.density, p.cluster), specimen.bonds,
                    Box(lower_corner=np.asarray(g.lower_corner) * s,
                        size=np.asarray(g.size) * s), dict(specimen.info))


def _finite_result(m):
    """A finished run with a failure and finite E and peak."""
    assert m["status"] == "ok", m["status"]
    for k in ("youngs_modulus_Pa", "peak_stress_Pa", "peak_strain"):
        assert m[k] is not None and math.isfinite(m[k]) and m[k] > 0, (k, m[k])


# -- 1. stiff clusters -----------------------------------------------------------
def test_stiff_clusters_get_a_time_step_that_follows_the_factor(work, base_run):
    """Intra-cluster bonds 5 and 100 times stiffer than Eq. 2 (``clusters.stiffness_factor``).

    The rule's ``k_link`` is each particle's stiffest bond, cluster bonds
    included, so the step falls as ``factor^-1/2``: measured dt(100) / dt(5)
    = 0.22361 (sqrt(5/100) = 0.22361). Against the network's critical step
    the default safety 0.2 keeps its margin: critical safety 1.248 (factor 5)
    and 1.267 (factor 100). Both runs are stable and fail quasi-statically:
    E 17.6 / 18.2 GPa, C0 107.5 / 104.1 MPa, kinetic over work before the
    peak 3.8e-4 / 2.8e-4 (limit 5e-4). Had the rule taken Eq. 2 for the
    cluster bonds, the factor-100 step would be 9.8 times larger, 1.55 times
    the critical one: that run raises UnstableRun (step 5100, the loading's
    start: overlap 1.65 of a radius) and writes no result.json.
    """
    from geodem.workflows.run import run_scene
    _, m5 = base_run
    res100, m100 = _run(work, "factor_100", "clusters.stiffness_factor=100")
    for m in (m5, m100):
        _finite_result(m)
        assert m["quasi_static"]["ok"], m["quasi_static"]
    sp5 = base_run[0].specimen()
    sp100 = res100.specimen()
    E = _scene(work).material.youngs_modulus
    # the same network: only the cluster bonds are 20 times stiffer
    inside = ~sp5.bonds.breakable
    assert inside.sum() > 100
    np.testing.assert_allclose(sp100.bonds.stiffness[inside], 20 * sp5.bonds.stiffness[inside],
                               rtol=1e-12)
    ratio = m100["timestep_s"] / m5["timestep_s"]
    assert ratio == pytest.approx(math.sqrt(5 / 100), rel=0.05), ratio
    lc = base_run[0].loadcase
    for sp in (sp5, sp100):
        crit = _critical_safety(sp, lc, E)
        assert crit > 5 * 0.2, crit               # measured 1.248 (5), 1.267 (100)
    # The step the rule would give with plain Eq. 2 cluster bonds is unstable.
    b = sp100.bonds
    plain = np.where(b.breakable, b.stiffness, b.stiffness / 100.0)
    p = sp100.particles
    unit_plain = float(laws.oscillation_time(
        p.mass, laws.stiffest_links(p.radius, E, 0.0, b.i, b.j, plain)).min())
    unit = scene_compile.stable_timestep(sp100, E, 0.0, 1.0)
    assert unit_plain / unit > 5.0                # measured 9.81
    sc = _scene(work, "clusters.stiffness_factor=100",
                f"solver.timestep_safety={0.2 * unit_plain / unit!r}")
    with pytest.raises(UnstableRun):
        run_scene(sc, work, work / "factor_100_plain_step", progress=False)
    assert not (work / "factor_100_plain_step" / "result.json").exists()


# -- 2. wide size distribution ----------------------------------------------------
def test_a_size_ratio_of_2_6_packs_bonds_and_fails_stably(work, base_run):
    """Eq. 9 at ``packing.half_width = 0.45`` (r from 0.55 to 1.45 r0, ratio 2.64).

    Measured: radii ratio 2.60 in the 150 packed particles, the relaxed
    packing at a mean overlap of 4.77e-3 (target 5e-3 held at rest within its
    5 %), largest overlap 2.8e-2 of a radius; the time step 3.29e-9 s against
    5.08e-9 s at half width 0.25 (the lightest particle against a contact
    with the largest), and the network's critical safety 1.49, 7.4 times
    the 0.2 used. The bonded UCS run at 20 1/s is stable and quasi-static: E
    27.2 GPa, C0 147.5 MPa, kinetic over work before the peak 2.2e-4 (limit
    5e-4; at the scene's 50 1/s this stiffer specimen is not: 1.3e-3).
    """
    from geodem.workflows.run import run_scene
    from geodem.scene.schema import load_scene, parse_set
    sc = load_scene(work / "scene.toml", parse_set(["run.seed=2", "packing.half_width=0.45",
                                                    STABILITY_QUASI_STATIC_LIMIT,
                                                    "test.strain_rate=20"]))
    res, m = run_scene(sc, work, work / "half_width_045", progress=False)
    sp = res.specimen()
    r = sp.particles.radius
    assert r.max() / r.min() > 2.5
    st = sp.info["packing"]["statistics"]
    p = sc.packing
    assert st["mean_overlap_over_radius"] >= (1 - p.target_tolerance) * p.target_overlap
    assert st["max_overlap_over_radius"] < 0.05
    assert sp.geometry.contains(sp.particles.pos).all()
    _finite_result(m)
    assert m["quasi_static"]["ok"], m["quasi_static"]
    E = sc.material.youngs_modulus
    assert m["timestep_s"] == scene_compile.stable_timestep(sp, E, 0.0, sc.solver.timestep_safety)
    assert m["timestep_s"] < 0.8 * base_run[1]["timestep_s"]
    assert _critical_safety(sp, res.loadcase, E) > 5 * sc.solver.timestep_safety


# -- 3. soft and stiff bonds ------------------------------------------------------
@pytest.fixture(scope="module")
def lattice_source(work):
    """The 144-particle lattice as a bonded ``specimen.source`` (rigid: E is no avalanche's)."""
    path = work / "lattice.npz"
    lattice_specimen(LATTICE_CELLS, jitter=0.01, cluster_every=3).save(path)
    return path


def _bond_modulus_run(work, source, youngs_modulus, rate):
    """The lattice in UCS with ``material.youngs_modulus`` and the granite's strengths
    scaled with it (so that the bonds fail at the same strain)."""
    f = youngs_modulus / 350e9
    return _run(work, f"bond_modulus_{youngs_modulus:g}_{rate:g}",
                f"material.youngs_modulus={youngs_modulus!r}",
                f"material.tensile_strength={845e6 * f!r}",
                f"material.compressive_strength={2600e6 * f!r}",
                f"test.strain_rate={rate!r}", source=source)[1]


def test_specimen_modulus_is_linear_in_the_bond_modulus(work, lattice_source):
    """E_b = 1 GPa, 350 GPa, 5 TPa with R_mT, R_mC scaled alike and the strain rate as
    sqrt(E_b) (40 1/s at 350 GPa): the same loading in units of the time step
    (dt ~ E_b^-1/2), so the network's E / E_b must not move.

    Measured E / E_b = 0.673249, 0.673271, 0.673274 (spread 3.7e-5), all
    13 700 or 14 000 steps, kinetic over work 2.2e-6. C0 / E_b = 2.591e-3,
    2.591e-3, 2.617e-3 (1 %: the compressive peak of this lattice moves by
    0.2 % already under 1e-15 position noise, see the module docstring),
    so C0 is held to 2 %. The 1 GPa bonds at the 350 GPa run's 40 1/s
    instead see a loading 18.7 times faster in wave transits: kinetic over
    work 1.5e-3 against the limit 5e-4, and the run says it is not
    quasi-static (a fixed strain rate cannot give E ~ E_b across the range:
    the inertial share grows as 1/E_b).
    """
    got = {}
    for Eb in (1e9, 350e9, 5e12):
        m = _bond_modulus_run(work, lattice_source, Eb, 40.0 * math.sqrt(Eb / 350e9))
        _finite_result(m)
        assert m["quasi_static"]["ok"], (Eb, m["quasi_static"])
        got[Eb] = m
    e = np.array([m["youngs_modulus_Pa"] / Eb for Eb, m in got.items()])
    c = np.array([m["peak_stress_Pa"] / Eb for Eb, m in got.items()])
    assert np.ptp(e) / e.mean() < 1e-3, e
    assert np.ptp(c) / c.mean() < 2e-2, c
    soft = _bond_modulus_run(work, lattice_source, 1e9, 40.0)
    assert not soft["quasi_static"]["ok"], soft["quasi_static"]
    assert any("not quasi-static" in w for w in soft["warnings"])


# -- 4. the time step near and above the critical one ------------------------------
def test_time_step_near_the_critical_one_is_stable_and_above_it_unstable(work, base_run,
                                                                         tmp_path,
                                                                         small_rock_text):
    """``solver.timestep_safety`` against the network's critical safety s_c.

    s_c = 1.248 on this specimen (the rule's default 0.2 is 6.2 times below).
    Undamped, the eigenvalue is the whole story: 0.97 s_c runs to its
    failure (C0 103 MPa; undamped, the loading is far from quasi-static),
    1.03 s_c raises UnstableRun at the loading's start (measured: stable at
    0.99 s_c, unstable from 1.01 s_c). Cundall's local damping (lambda = 0.7)
    scales a braking force by 1 + lambda, which lowers the limit towards
    s_c / sqrt(1 + lambda) = 0.957: at 0.95 of that (0.910) the run is stable
    and quasi-static (kinetic over work before the peak 3.6e-4, limit 5e-4;
    E 18.7 GPa, C0 106.7 MPa against 17.6 GPa, 107.5 MPa at 0.2: this floppy
    specimen's E moves by 1-3 % under roundoff alone). Measured beyond it:
    at 1.05 (0.84 s_c) a parasitic oscillation breaks bonds at 4 % of the
    strength (the run is flagged not quasi-static, 0.063), at 1.1 it is
    unstable. At 1.03 s_c both raise UnstableRun (step 5100), write no
    result.json, and ``geodem run`` exits 2 with the reason.
    """
    from geodem.cli.main import main
    res0, _ = base_run
    E = _scene(work).material.youngs_modulus
    crit = _critical_safety(res0.specimen(), res0.loadcase, E)
    assert 5 * 0.2 < crit < 2.0, crit
    damping = res0.params.damping.coefficient
    cases = {"undamped_near": (0.97 * crit, ["solver.damping=none"]),
             "damped_near": (0.95 * crit / math.sqrt(1 + damping), [])}
    for name, (safety, sets) in cases.items():
        res, m = _run(work, name, f"solver.timestep_safety={safety!r}", *sets)
        assert (res.run_dir / "result.json").exists()
        assert np.isfinite(res.history.to_numpy(float)).all()
        _finite_result(m)
        if name == "damped_near":
            # no parasitic oscillation of the stiffest mode (which shows as
            # kinetic energy before the peak, as from 0.84 s_c)
            assert m["quasi_static"]["ok"], m["quasi_static"]
    for name, sets in (("undamped_above", ["solver.damping=none"]), ("damped_above", [])):
        with pytest.raises(UnstableRun) as err:
            _run(work, name, f"solver.timestep_safety={1.03 * crit!r}", *sets)
        assert err.value.step > 0
        assert not (work / name / "result.json").exists()
        assert "UNSTABLE" in (work / name / "log.txt").read_text()
    scene = tmp_path / "scene.toml"
    scene.write_text(small_rock_text)
    code = main(["run", str(scene), "-o", str(tmp_path / "cli"), "--quiet",
                 "--set", f'specimen.source="{work / "specimen.npz"}"',
                 "--set", f"solver.timestep_safety={1.03 * crit!r}"])
    assert code == 2
    assert not (tmp_path / "cli" / "result.json").exists()


# -- 5. scale invariance -------------------------------------------------------------
@pytest.mark.parametrize("k", [10, -10])
def test_a_specimen_scaled_by_a_power_of_two_is_the_same_run_bit_for_bit(work, base_run, k):
    """Every length of the bonded specimen times 2^k, the strain rate times 2^-k.

    The scene rebonds the source (k ~ r, strengths R pi r^2 ~ r^2, IL0 rest
    lengths), the rule's step follows (sqrt(m/k) ~ r), and every product of
    the chain is then exact in binary: any absolute length, time, force or
    energy hidden in the scene, the solver, the runtime (neighbour skin,
    stop rule, stability checks) or the analysis would show as a difference.
    Measured: none. Strain, stress and break counts of every history row
    equal, time x 2^k, force x 2^2k, kinetic energy x 2^3k, so E (17.6 GPa)
    and C0 (107.5 MPa) equal to the bit.
    """
    s = 2.0 ** k
    res0, m0 = base_run
    src = work / f"scaled_2^{k}.npz"
    _scaled(Specimen.load(work / "specimen.npz"), s).save(src)
    rate = _scene(work).test.strain_rate / s
    res, m = _run(work, f"scaled_2^{k}", f"test.strain_rate={rate!r}", source=src)
    assert m["timestep_s"] == m0["timestep_s"] * s
    h0, h = res0.history, res.history
    assert len(h) == len(h0) > 100
    for col, power in (("axial_strain", 0), ("axial_strain_mid", 0), ("lateral_strain", 0),
                       ("axial_stress_Pa", 0), ("bonds_broken_tension", 0),
                       ("bonds_broken_compression", 0), ("step", 0), ("time_s", 1),
                       ("axial_force_N", 2), ("kinetic_energy_nonaffine_J", 3)):
        np.testing.assert_array_equal(h[col].to_numpy(), h0[col].to_numpy() * s ** power,
                                      err_msg=col)
    for key in ("youngs_modulus_Pa", "peak_stress_Pa", "peak_strain",
                "crack_initiation_stress_Pa"):
        assert m[key] == m0[key], key


def _engine_param(name, *marks):
    return pytest.param(name, marks=list(marks), id=name)


ENGINES = [_engine_param("reference"),
           _engine_param("yade", pytest.mark.yade, pytest.mark.engine, pytest.mark.slow),
           _engine_param("liggghts", pytest.mark.liggghts, pytest.mark.engine, pytest.mark.slow)]


def _engine(name):
    return {"reference": reference, "yade": yade, "liggghts": liggghts}[name].ENGINE


@pytest.mark.parametrize("engine", ENGINES)
def test_lengths_times_1000_and_1e_3_give_the_same_modulus_and_strength(tmp_path, engine,
                                                                       loading_section,
                                                                       params_for):
    """The 144-particle lattice pulled apart at 40 1/s, r = 1 mm, 1 m and 1 um (strain
    rate 40, 0.04 and 40 000 1/s), each engine against itself.

    Measured relative differences at 1e3 x / 1e-3 x: E 2.3e-5 / 6.7e-5, peak
    1.3e-5 / 4.4e-5 (reference); E 1.2e-4 / 4.8e-6, peak 6.3e-5 / 4.9e-5
    (YADE, 33 s); E 9.8e-5 / 1.4e-5, peak 1.5e-4 / 2.5e-5 (LIGGGHTS, 9 s);
    held to 1e-3. They are roundoff amplified by the damping switch, not a
    scale effect: 1e-15 position noise alone moves E by 1e-4 on this lattice,
    and the reference and LIGGGHTS give the same run bit for bit at 2^10 x.
    """
    from geodem.loadcases import direct_tension
    eng = _engine(engine)
    got = {}
    for s in (1.0, 1e3, 1e-3):
        sp = lattice_specimen(LATTICE_CELLS, r=1e-3 * s, jitter=0.01, cluster_every=3)
        lc = direct_tension(sp, loading_section(strain_rate=40.0 / s))
        kw = {"vtk": False}
        m = run_written(eng, eng.write(sp, lc, params_for(sp), tmp_path / f"{s:g}"), **kw).metrics
        _finite_result(m)
        got[s] = m
    for s in (1e3, 1e-3):
        for key in ("youngs_modulus_Pa", "peak_stress_Pa"):
            assert got[s][key] == pytest.approx(got[1.0][key], rel=1e-3), (s, key)


def test_a_cut_that_does_not_fit_is_refused_at_every_scale():
    """``specimen.cut_size`` against the packing's extent: an exact fit is accepted and a
    cut 10 % too large refused from 1e-11 m to 1e4 m across. The check used an
    absolute 1e-12 m of slack, which at 1e-11 m let the 10 % too large cut pass."""
    from geodem.construct.shapes import cut_geometry
    pos = np.random.default_rng(0).random((50, 3))
    extent = np.ptp(pos, axis=0)
    for s in (1e-11, 1e-3, 1.0, 1e4):
        assert isinstance(cut_geometry(pos * s, "prism", extent * s), Box)
        with pytest.raises(SceneError, match="specimen.cut_size"):
            cut_geometry(pos * s, "prism", extent * s * 1.1)


# -- an unstable run is reported, never returned ---------------------------------
def test_the_stability_rule_is_relative():
    """:func:`geodem.runtime.stability.instability`: a particle moving 0.11 of its radius
    per step is a blow-up at any scale (r 1 mm and 1 km, the step and speed
    alike), 0.09 is not, and NaN is."""
    from geodem.runtime.stability import instability
    for s in (1.0, 1e6):
        r = np.array([1e-3, 2e-3]) * s
        dt = 1e-8 * s
        pos = np.zeros((2, 3))
        slow = np.array([[0.09 * 1e-3 / 1e-8, 0, 0], [0, 0, 0]])
        assert instability(pos, slow, r, dt) is None
        why = instability(pos, slow * 0.11 / 0.09, r, dt)
        assert why is not None and "0.11 of its radius" in why
    assert "non-finite" in instability(np.full((2, 3), np.nan), np.zeros((2, 3)), r, dt)


def test_the_shared_loop_reports_a_blow_up_the_solver_did_not_check(tmp_path, loading_section,
                                                                   params_for):
    """The reference solver with its own stability scan switched off
    (``check_interval`` beyond the run) at five times the stable step: the
    shared loop's row check stops it with UnstableRun (measured: at step 450,
    a particle moving 0.48 of its radius per step) and no result.json. This
    is what guards the engines whose own checks look only for NaN."""
    from geodem.loadcases import direct_tension
    sp = lattice_specimen(LATTICE_CELLS, jitter=0.01, cluster_every=3)
    lc = direct_tension(sp, loading_section(strain_rate=40.0))
    params = params_for(sp)
    params = dataclasses.replace(params, timestep_s=5.0 * params.timestep_s,
                                 solver=dataclasses.replace(params.solver,
                                                            check_interval=10 ** 9))
    rd = reference.write(sp, lc, params, tmp_path / "rd")
    with pytest.raises(UnstableRun, match="of its radius in one step"):
        run_written(reference.ENGINE, rd, vtk=False)
    assert not (rd / "result.json").exists()


@pytest.mark.parametrize("engine", ENGINES)
def test_an_unstable_engine_run_writes_no_result(tmp_path, engine, loading_section, params_for):
    """The 144-particle lattice at five times the stable step, on every engine.

    Before the shared loop judged every row, YADE ran this to its end with
    particles flying 60 m apart and wrote result.json (``status =
    "no_data"``), LIGGGHTS died 88 s later with "Too many neighbor bins";
    measured now: UnstableRun at step 600 (reference: overlap 0.94 of a
    radius), 450 (YADE, LIGGGHTS: a particle moving 0.48 of its radius per
    step), no result.json and no status.json.
    """
    from geodem.loadcases import direct_tension
    eng = _engine(engine)
    sp = lattice_specimen(LATTICE_CELLS, jitter=0.01, cluster_every=3)
    lc = direct_tension(sp, loading_section(strain_rate=40.0))
    params = params_for(sp)
    params = dataclasses.replace(params, timestep_s=5.0 * params.timestep_s)
    rd = eng.write(sp, lc, params, tmp_path / "rd")
    with pytest.raises(UnstableRun) as err:
        run_written(eng, rd)
    assert 0 < err.value.step < 2000
    assert not (rd / "result.json").exists()
    assert not (rd / "status.json").exists()


# -- 6. high confinement -----------------------------------------------------------
def _triaxial_text(edited_example):
    """The triaxial example shrunk to 200 particles in a 5 x 5 x 10 mm prism (32 plates).

    The bonds at 6 % tolerance, as tests/workflows/test_triaxial.py's (a rigid network:
    mean bond coordination above 6), the settle phase cut to 1000 steps; the
    pressure ramp keeps its 50 wave transits (what a user runs).
    """
    return edited_example("granite_triaxial", (
        ("n_particles = 1000", "n_particles = 200"),
        ('size = ["10 mm", "10 mm", "20 mm"]', 'size = ["5 mm", "5 mm", "10 mm"]'),
        ('accuracy = "balanced"', 'timestep_safety = 0.2'),
        ("[test]\n", '[test]\nstrain_rate = "50 1/s"\n'),
        ("tolerance = 0.03 ", "tolerance = 0.06 "),
        ('stop = "max_strain"', 'stop = "stress_drop"'),
        ("record_interval = 100", "record_interval = 50\nsettle_steps = 1000")))


@pytest.fixture(scope="module")
def triaxial_work(tmp_path_factory, edited_example):
    """A folder with the shrunk triaxial scene (scene.toml) and its bonded specimen
    (specimen.npz, packed and bonded once: ~5 s)."""
    from geodem.construct.specimen import build_specimen
    from geodem.scene.schema import load_scene, parse_set
    d = tmp_path_factory.mktemp("confined")
    (d / "scene.toml").write_text(_triaxial_text(edited_example))
    sp = build_specimen(load_scene(d / "scene.toml", parse_set([])), d)
    sp.save(d / "specimen.npz")
    return d


def _plate_cover(pos, q, point):
    """(which centres project inside plate ``q`` placed at ``point``, the kernels' rule;
    each centre's distance from its plane, positive inside the membrane)."""
    n, t1 = np.asarray(q.normal, float), np.asarray(q.tangent, float)
    rel = pos - np.asarray(point, float)
    covered = (np.abs(rel @ t1) <= q.half_extents[0]) & \
        (np.abs(rel @ np.cross(n, t1)) <= q.half_extents[1])
    return covered, rel @ n


def _membrane_hold(run_dir, loadcase, radius):
    """Per lateral face, the particles whose centre no plate of the face covers at the
    end, and the largest overlap over r_i of a particle with the plate covering it."""
    with np.load(run_dir / "final_state.npz") as d:
        pos, names, points = d["pos"], list(d["plate_name"]), d["plate_point"]
    covered, overlap = {}, {}
    for q in loadcase.pressure_plates:
        face = q.name.split("_")[1]
        cov, dist = _plate_cover(pos, q, points[names.index(q.name)])
        covered[face] = covered.get(face, np.zeros(len(pos), bool)) | cov
        ov = np.where(cov, (radius - dist) / radius, -np.inf)
        overlap[face] = np.maximum(overlap.get(face, ov), ov)
    return ({f: int((~c).sum()) for f, c in covered.items()},
            {f: float(o.max()) for f, o in overlap.items()})


def _plate_critical_step(loadcase, specimen, youngs_modulus):
    """The smallest ``2 sqrt(m / (n k))`` of the pressure plates: a plate of mass m on
    the n particles it covers at the start, each at the stiffest contact k the plate
    has (the largest radius)."""
    p = specimen.particles
    steps = []
    for q in loadcase.pressure_plates:
        n = max(int(_plate_cover(p.pos, q, q.point)[0].sum()), 1)
        k = laws.contact_stiffness(youngs_modulus, float(p.radius.max()), q.stiffness_scale)
        steps.append(2.0 * math.sqrt(q.mass_kg / (n * k)))
    return min(steps)


#: (engine, sigma_3, max_strain): None loads through the peak to the stress drop
CONFINED = [
    pytest.param("reference", 50e6, None, id="reference-50MPa"),
    pytest.param("reference", 200e6, None, id="reference-200MPa"),
    pytest.param("yade", 200e6, 1e-3, id="yade-200MPa",
                 marks=[pytest.mark.yade, pytest.mark.engine, pytest.mark.slow]),
    pytest.param("liggghts", 200e6, 1e-3, id="liggghts-200MPa",
                 marks=[pytest.mark.liggghts, pytest.mark.engine, pytest.mark.slow]),
]


def _assert_confined_hydrostatically(rd, h, sigma_3, tol):
    """The confining phase: hydrostatic all the way, elastic, the plates at rest before it,
    and sigma_3 reached, hydrostatic, in the history's first row; returns the ramp's lag."""
    conf = pd.read_csv(rd / "confinement.csv")
    # (LIGGGHTS 1.2e-3: its tiles' edges touch the next tile's outermost particles;
    # plates started at the box's faces: 0.076)
    assert abs(conf["lateral_strain_plates"].iloc[0]) < 1e-2
    ramp = conf[conf["target_Pa"] > 0]
    lag = {col: float((ramp[col] - ramp["target_Pa"]).abs().max()) / sigma_3
           for col in ("confining_stress_Pa", "axial_stress_Pa")}
    assert all(v < 0.15 for v in lag.values()), lag
    first = h.iloc[0]
    assert first["axial_strain"] == 0.0
    assert first["bonds_broken_tension"] == first["bonds_broken_compression"] == 0
    # the state the loading starts from: sigma_3 reached and hydrostatic
    assert first["confining_stress_Pa"] == pytest.approx(sigma_3, rel=tol)
    assert first["axial_stress_Pa"] == pytest.approx(sigma_3, rel=tol)
    return lag


def _assert_held_in_the_membrane(rd, loadcase, radius):
    """Nothing squeezed out of the membrane; returns each plate's largest overlap / r."""
    uncovered, overlap = _membrane_hold(rd, loadcase, radius)
    assert len(uncovered) == 4
    assert all(v == 0 for v in uncovered.values()), uncovered
    assert all(v < 0.5 for v in overlap.values()), overlap
    return overlap


def _assert_loaded_with_sigma_3_held(h, m, sigma_3):
    """The loading: a finite, positive deviator, with sigma_3 held up to its peak (the
    brittle failure after it shakes the plates' masses by a few per cent); returns it."""
    deviator = h["axial_stress_Pa"].to_numpy() - h["confining_stress_Pa"].to_numpy()
    assert h["axial_strain"].iloc[-1] > 5e-4
    assert 0 < deviator[-1] < 10 * sigma_3
    to_peak = h["confining_stress_Pa"].to_numpy()[:int(np.argmax(deviator)) + 1]
    np.testing.assert_allclose(to_peak, sigma_3, rtol=0.02)
    if m["status"] == "ok":
        assert 0 < m["deviator_peak_Pa"] < 10 * sigma_3
        assert m["peak_stress_Pa"] == pytest.approx(m["deviator_peak_Pa"] + sigma_3)
        assert m["confining_stress_at_peak_Pa"] == pytest.approx(sigma_3, rel=0.02)
    return deviator


@pytest.mark.parametrize("engine, sigma_3, max_strain", CONFINED)
def test_the_membrane_holds_a_confinement_far_above_the_strength(triaxial_work, engine,
                                                                 sigma_3, max_strain):
    """Triaxial compression in a membrane of 32 plates at 50 and 200 MPa: granite's
    C0 is ~150-200 MPa, so 200 MPa is far above the uniaxial strength.

    Checked, with what was measured on this 200-particle specimen at 200 MPa
    (reference / YADE / LIGGGHTS; the reference at 50 MPa in brackets):

    - no UnstableRun, and result.json is written: the reference loads through
      the peak (deviator 364 MPa [290 MPa], stop at the stress drop), YADE and
      LIGGGHTS load elastically to 0.1 % strain;
    - the plates stay where they start through the settle phase (the plates'
      lateral strain when the ramp begins: 0 / 0 / 1.2e-3, LIGGGHTS' tiles
      touching the next tile's outermost particles with their edges), and
      the confining phase is hydrostatic: at every confinement.csv row the
      confining and the axial stress are within 0.15 sigma_3 of the ramp's
      target (0.048 / 0.048 / 0.049 [0.094]); no bond breaks while it is
      confined;
    - sigma_3 reached, hydrostatic, in the history's first row: confining
      stress 1.0073 / 1.0079 / 0.9949 [0.9930] sigma_3 and axial stress
      0.9944 / 0.9948 / 0.9980 [1.0026] sigma_3, both within the 1 %
      tolerance; then sigma_3 held within 2 % up to the peak;
    - nothing has left the membrane at the end: every centre lies under a
      plate of each of the four faces, and no particle overlaps its plate by
      half a radius (at most 0.239 / 0.234 / 0.233 [0.268] of r: a few
      particles of the rough surface carry several times the pressure on
      their own pi r^2, where 0.05 r is the overlap of one that carries just
      that);
    - the deviator at the end of the loading is finite and positive, and so
      is its peak where the run reached one;
    - the time step is far below the plates' own critical step ``2 sqrt(m /
      (n k))``, for a plate of mass m on the n particles it covers at the
      start, each at its stiffest contact k at sigma_3 (76 times [153]): the
      time-step rule need not count the plates at these pressures.

    Before the plates started at the specimen's surface
    (:func:`geodem.loadcases.triaxial.touching_the_surface`), every case here
    failed: the plates were kicked out of the packed particles' overlap with
    the box's faces in the settle phase (lateral strain 0.076 [0.033] when
    the ramp began) and came back in it as a blow (confining stress 0.224
    [0.277] sigma_3 off its target).

    Time on one shared core: reference 7-11 s, YADE 23-47 s, LIGGGHTS 21-37
    s, nearly all of it its 32 plates' meshes (~50 us a plate and step: ~20 s).
    """
    from geodem.workflows.run import run_scene
    from geodem.scene.schema import load_scene, parse_set
    sets = [f'specimen.source="{triaxial_work / "specimen.npz"}"',
            f"triaxial.confinement={sigma_3!r}", "solver.threads=1"]
    if max_strain is not None:
        sets.append(f"test.max_strain={max_strain!r}")
    sc = load_scene(triaxial_work / "scene.toml", parse_set(sets))
    rd = triaxial_work / f"{engine}_{sigma_3 / 1e6:g}MPa"
    res, m = run_scene(sc, triaxial_work, rd, engine=engine, progress=False)
    tol = sc.triaxial.tolerance
    assert (rd / "result.json").exists()
    # through the peak to its failure, or (elastic) loaded too little to fail
    assert m["status"] == ("ok" if max_strain is None else "no_failure"), m["status"]
    assert res.status.confinement_steps > 0
    h = res.history
    assert np.isfinite(h.to_numpy(float)).all()
    lag = _assert_confined_hydrostatically(rd, h, sigma_3, tol)
    first = h.iloc[0]
    assert m["confinement_Pa"] == sigma_3
    sp = res.specimen()
    overlap = _assert_held_in_the_membrane(rd, res.loadcase, sp.particles.radius)
    deviator = _assert_loaded_with_sigma_3_held(h, m, sigma_3)
    # the plates' own oscillation is far slower than the step
    margin = _plate_critical_step(res.loadcase, sp, sc.material.youngs_modulus) \
        / m["timestep_s"]
    print(f"\n{engine} at {sigma_3 / 1e6:g} MPa: confined in {res.status.confinement_steps} "
          f"steps, first row confining {first['confining_stress_Pa'] / sigma_3:.4f}, axial "
          f"{first['axial_stress_Pa'] / sigma_3:.4f} sigma_3; ramp lag {lag}; overlap "
          f"{max(overlap.values()):.3f} r; deviator peak {m['deviator_peak_Pa']}, last "
          f"{deviator[-1]:.4g}; plate step margin {margin:.3g}")
    assert margin > 10
