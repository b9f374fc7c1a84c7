"""The LIGGGHTS engine: its data file, its contact compensation, breaks, errors, MPI, agreement.

Every test that runs LIGGGHTS runs it for real (libliggghts.so.3 through the
driver) and skips with the reason where the library is missing.

A history row's force is, in LIGGGHTS (velocity Verlet), the force at that
row's positions; in the reference solver and YADE (leapfrog) the force that
moved the particles there, computed one step earlier. On a pair driven at
``v`` the two differ by ``k v dt``; the tests compare step ``n`` of LIGGGHTS
with step ``n + 1`` of the reference.
"""
import dataclasses
import shutil
from pathlib import Path

import numpy as np
import pytest

from geodem.workflows.execute import run_written
from geodem.analysis.compare import compare_results
from geodem.construct.lattice import E, disc_specimen, lattice_specimen
from geodem.engines import liggghts, liggghts_deck, reference
from geodem.errors import RunFailed
from geodem.runtime.laws import contact_stiffness
from geodem.runtime.loop import load_specimen

CRITERIA = {"youngs_modulus_Pa": 0.01, "peak_stress_Pa": 0.05}


def _both(tmp_path, sp, lc, params, engine=liggghts.ENGINE):
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, tmp_path / "reference"), vtk=False)
    b = run_written(engine, engine.write(sp, lc, params, tmp_path / "liggghts"))
    return a, b


def test_data_file_round_trips_the_specimen(tmp_path, params_for, loading_section):
    from geodem.loadcases import direct_tension
    sp = lattice_specimen((3, 3, 4), jitter=0.02, cluster_every=3)
    rng = np.random.default_rng(3)        # radii of every size, not only the lattice's
    sp.particles.radius = sp.particles.radius * (1 + 0.2 * rng.uniform(-1, 1, len(sp.particles)))
    case = direct_tension(sp, loading_section())
    params = params_for(sp)
    rd = liggghts.write(sp, case, params, tmp_path / "rd")
    spec = load_specimen(str(rd))
    back = liggghts_deck.read_data(rd / liggghts_deck.DATA_FILE)
    for key in ("pos", "radius", "bond_i", "bond_j", "bond_rest_length"):
        np.testing.assert_array_equal(back[key], spec[key], err_msg=key)
    # K = k/2 is written and read as k/2: 2 (k/2) is k to the bit.
    np.testing.assert_array_equal(back["bond_stiffness"], spec["bond_stiffness"])
    assert (back["density"] == float(spec["density"])).all()
    groups = {g.name: set(g.particles) for g in case.groups}
    for k, g in enumerate(case.groups):
        assert set(np.nonzero(back["molecule"] == k + 1)[0]) == groups[g.name]


@pytest.mark.parametrize("half_width", [0.0, 0.1, 0.45])
def test_radius_classes_keep_every_pair_within_tolerance(half_width):
    rng = np.random.default_rng(1)
    r = 1e-3 * (1 + half_width * rng.uniform(-1, 1, 2000))
    tol = 0.005
    t, cr = liggghts_deck.radius_classes(r, tol)
    kn = liggghts_deck.stiffness_table(cr, [1.0], E)
    i, j = rng.integers(0, len(r), (2, 5000))
    exact = contact_stiffness(E, 0.5 * (r[i] + r[j]))
    assert np.abs(kn[t[i] - 1, t[j] - 1] / exact - 1).max() <= tol * 1.0001
    wall = contact_stiffness(E, r)
    assert np.abs(kn[len(cr), t - 1] / wall - 1).max() <= tol * 1.0001
    if half_width == 0.0:
        assert len(cr) == 1


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.parametrize("v,mode", [(0.5, "tension"), (-0.5, "compression")])
def test_single_bond_breaks_at_same_force(tmp_path, v, mode, pair_case):
    sp, lc, params, k, L = pair_case(v)
    a, b = _both(tmp_path, sp, lc, params)
    assert len(a.breaks) == len(b.breaks) == 1
    assert a.breaks["mode"][0] == b.breaks["mode"][0] == mode
    assert a.breaks["step"][0] == b.breaks["step"][0]
    step = int(b.breaks["step"][0])
    f = k * (L - (L + v * step * params.timestep_s))
    strength = sp.bonds.f_tension[0] if mode == "tension" else sp.bonds.f_compression[0]
    assert strength <= abs(f) <= strength + k * abs(v) * params.timestep_s * 1.000001
    h = b.history[b.history["step"] < step]
    d = L + v * h["step"] * params.timestep_s
    np.testing.assert_allclose(h["axial_force_N"], k * (L - d), rtol=1e-9, atol=1e-9 * strength)


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.parametrize("broken_contact", ["surface", "rest_length"])
@pytest.mark.parametrize("v", [0.5, -0.5])
def test_overlapping_bonded_pair_gets_the_models_force(tmp_path, v, broken_contact, pair_case):
    """pair_case's bond (L = 2.05 mm < r_i + r_j = 2.1 mm) overlaps all along: LIGGGHTS alone
    would add k_n (r_i + r_j - d) to it. Before the break the force is k (L - d), after it
    the model's contact, with the exact k = pi/2 E r_ij, as in the reference, step by step."""
    sp, lc, params, k, L = pair_case(v)
    params = dataclasses.replace(params, broken_contact=broken_contact)
    # past the break by 200 steps (it breaks at about step 370 pulled, 1150 pushed)
    brk0 = 370 if v > 0 else 1150
    lc = dataclasses.replace(lc, record_interval=1, stop=dataclasses.replace(
        lc.stop, rule="max_strain", max_steps=brk0 + 200))
    a, b = _both(tmp_path, sp, lc, params)
    np.testing.assert_array_equal(a.history["step"], b.history["step"])
    brk = int(b.breaks["step"][0])
    assert b.history["step"].iloc[-1] > brk + 5
    strength = max(sp.bonds.f_tension[0], sp.bonds.f_compression[0])
    d = L + v * b.history["step"] * params.timestep_s
    pre = b.history["step"] <= brk
    np.testing.assert_allclose(b.history["axial_force_N"][pre], (k * (L - d))[pre], rtol=1e-9,
                               atol=1e-9 * strength)
    # After the break: the model's contact (the reference's force one step later), not the
    # radius class's.
    fa = a.history.set_index("step")["axial_force_N"]
    fb = b.history.set_index("step")["axial_force_N"]
    steps = fb.index[(fb.index > brk + 1) & (fb.index + 1 <= fa.index.max())]
    np.testing.assert_allclose(fb[steps].to_numpy(), fa[steps + 1].to_numpy(), rtol=1e-6,
                               atol=1e-9 * strength)
    rs = float(sp.particles.radius.sum())
    ref = min(L, rs) if broken_contact == "rest_length" else rs
    after = steps[steps > brk + 2]
    dd = L + v * after * params.timestep_s
    np.testing.assert_allclose(fb[after].to_numpy(),
                               contact_stiffness(E, 0.5 * rs) * np.maximum(0.0, ref - dd),
                               rtol=1e-9, atol=1e-9 * strength)


@pytest.mark.liggghts
@pytest.mark.engine
def test_failing_run_raises_run_failed_with_liggghts_error(tmp_path, pair_case):
    sp, lc, params, _, _ = pair_case(0.5)
    rd = liggghts.write(sp, lc, params, tmp_path / "rd")
    deck = rd / liggghts_deck.DECK_FILE
    deck.write_text(deck.read_text() + "fix broken all no_such_style\n")
    with pytest.raises(RunFailed) as info:
        run_written(liggghts.ENGINE, rd)
    assert "ERROR" in info.value.log_tail and "no_such_style" in info.value.log_tail \
        or "Invalid fix style" in info.value.log_tail, info.value.log_tail
    assert not (rd / "result.json").exists()


@pytest.mark.liggghts
@pytest.mark.engine
def test_input_error_is_refused(tmp_path, pair_case):
    """Refused before anything is written; a run directory edited by hand, by the driver."""
    from geodem.errors import GeodemError
    sp, lc, params, _, _ = pair_case(0.5)
    viscous = dataclasses.replace(params, damping=dataclasses.replace(params.damping,
                                                                      kind="viscous"))
    with pytest.raises(GeodemError, match="solver.damping = 'viscous'"):
        liggghts.write(sp, lc, viscous, tmp_path / "no")
    assert not (tmp_path / "no").exists()
    rd = liggghts.write(sp, lc, params, tmp_path / "rd")
    text = (rd / "params.json").read_text().replace('"kind": "local"', '"kind": "viscous"')
    (rd / "params.json").write_text(text)
    with pytest.raises(RunFailed) as info:
        run_written(liggghts.ENGINE, rd)
    assert "driver rejected its input" in str(info.value) and "dashpot" in info.value.log_tail


def _agree(a, b, with_modulus=True, curve=0.02):
    cmp = compare_results(a, b)
    m = cmp["metrics"]
    got = {k: abs(m[k]["rel_diff"]) for k in CRITERIA if m[k]["rel_diff"] is not None}
    got["curve"] = cmp["curve_max_diff_over_peak_smoothed"]
    print("\nLIGGGHTS vs reference:", got)
    for k, tol in CRITERIA.items():
        if k == "youngs_modulus_Pa" and not with_modulus:
            continue
        assert got[k] <= tol, (k, got)
    assert got["curve"] <= curve, got
    return got


@pytest.fixture
def tension_lattice(loading_section, params_for):
    """A 384-particle IL0 lattice with clusters pulled apart: (specimen, load case, params)."""
    from geodem.loadcases import direct_tension
    sp = lattice_specimen((4, 4, 6), jitter=0.01, cluster_every=3)
    lc = direct_tension(sp, loading_section(strain_rate=20.0))
    return sp, lc, params_for(sp)


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_lattice_tension_agrees(tmp_path, tension_lattice):
    sp, lc, params = tension_lattice
    a, b = _both(tmp_path, sp, lc, params)
    got = _agree(a, b)
    assert got["curve"] < 1e-3          # measured 2.2e-4 (E 1.3e-5, peak 1.6e-6)
    import meshio                       # the final state, for ParaView
    mesh = meshio.read(tmp_path / "liggghts" / "particles_final.vtu")
    np.testing.assert_array_equal(mesh.points, np.load(tmp_path / "liggghts" /
                                                       "final_state.npz")["pos"])
    assert (tmp_path / "liggghts" / "bonds_final.vtu").exists()
    assert not list((tmp_path / "liggghts").glob("snapshot_*.npz"))


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_lattice_brazilian_agrees(tmp_path, params_for, loading_section):
    """The disc between two mesh platens (fix mesh/surface/stress moved by move/mesh)."""
    from geodem.loadcases.brazilian import brazilian
    sp = disc_specimen((2, 8, 8), cluster_every=3)
    lc = brazilian(sp, loading_section(max_strain=0.03, strain_rate=20.0))
    a, b = _both(tmp_path, sp, lc, params_for(sp))
    got = _agree(a, b, with_modulus=False)
    assert got["curve"] < 1e-3          # measured 2.1e-4 (peak 3.5e-5)


@pytest.mark.liggghts
@pytest.mark.mpirun
@pytest.mark.engine
@pytest.mark.slow
def test_mpi_two_ranks_give_the_one_process_result(tmp_path, tension_lattice):
    sp, lc, params = tension_lattice
    one = run_written(liggghts.ENGINE, liggghts.write(sp, lc, params, tmp_path / "one"))
    two_eng = liggghts.ENGINE.configured(ranks=2)
    two = run_written(two_eng, two_eng.write(sp, lc, params, tmp_path / "two"))
    assert "1 by 1 by 2 MPI processor grid" in (tmp_path / "two" / "log.txt").read_text()
    _agree(one, two)
    assert len(one.breaks) > 100 and len(two.breaks) > 100


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_granite_ucs_agrees(tmp_path, example_case):
    """The granite example shrunk to ~500 particles (IL0 bonds that overlap, two radius
    classes, clusters, progressive failure), at its own loading rate."""
    sp, lc, params = example_case("granite_ucs.toml", ["packing.n_particles=500",
                                                       "test.stop=stress_drop"])
    a, b = _both(tmp_path, sp, lc, params)
    _agree(a, b)                       # measured: E 2.2e-6, peak 1.9e-3, curve 3.3e-4


@pytest.mark.liggghts
@pytest.mark.engine
def test_timeout_stops_the_driver(tmp_path, tension_lattice, loading_section, params_for):
    """A run of ~20 s (the tension lattice at a tenth of its rate: the whole run took 2.1 s
    at 20 1/s, so a 3 s limit no longer expired) stopped at 3 s."""
    import time
    from geodem.loadcases import direct_tension
    sp = tension_lattice[0]
    lc = direct_tension(sp, loading_section(strain_rate=2.0))
    rd = liggghts.write(sp, lc, params_for(sp), tmp_path / "rd")
    t0 = time.perf_counter()
    with pytest.raises(RunFailed, match="did not finish within 3 s"):
        run_written(liggghts.ENGINE, rd, timeout=3)
    assert time.perf_counter() - t0 < 10.0
    assert not (rd / "result.json").exists()


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_lattice_triaxial_membrane_agrees(tmp_path, params_for, triaxial_lattice):
    """Triaxial compression at 10 MPa in a membrane of 32 pressure plates, each a
    ``fix mesh/surface/stress/servo`` mesh: the settle phase, the confining ramp with
    the axial servo and the loading through the lattice's collapse.

    LIGGGHTS' servo is a controller, not a body: the plate moves at a speed
    proportional to its net force (liggghts_rules.servo_mobility), where the
    reference's is a damped point mass that rings about the pressure. Up to the
    first break the axial stress within 2e-3 of the peak, the confining stress
    within 3e-2 of sigma_3 (the reference's plates ring by 1.7e-2) and, on average
    over the loading, within 1e-2 of it; the peak within 5 %. Measured: confinement
    5902 / 6032 steps, axial 6.7e-4, confining 1.9e-2 (mean +2.3e-3), peak 5.2e-4;
    ~25 s (with the plates at the box's faces: 5928 / 6032, 7.3e-4, 1.7e-2, 7.6e-4)."""
    p3 = 10e6
    sp, lc = triaxial_lattice(p3)
    assert len(lc.pressure_plates) == len(lc.plates) == 32
    a, b = _both(tmp_path, sp, lc, params_for(sp))
    assert "mesh/surface/stress/servo" in (tmp_path / "liggghts" / "deck.in").read_text()
    sa, sb = a.status, b.status
    assert sa.stop_reason == sb.stop_reason == "max_strain"
    assert sb.confinement_steps > 0
    assert abs(sb.confinement_steps / sa.confinement_steps - 1) < 0.2
    ha, hb = a.history, b.history
    assert len(ha) == len(hb)
    peak = a.metrics["peak_stress_Pa"]
    broken = (ha["bonds_broken_tension"] + ha["bonds_broken_compression"]).to_numpy()
    first = int(np.argmax(broken > 0))
    assert 0 < first < len(ha) - 1
    pre = slice(0, first)
    axial = np.abs(hb["axial_stress_Pa"] - ha["axial_stress_Pa"]).to_numpy()[pre].max() / peak
    conf = np.abs(hb["confining_stress_Pa"] - ha["confining_stress_Pa"]).to_numpy()[pre].max()
    mean_conf = hb["confining_stress_Pa"].to_numpy()[pre].mean()
    peak_diff = abs(b.metrics["peak_stress_Pa"] / peak - 1)
    print(f"\nLIGGGHTS triaxial lattice: confinement {sa.confinement_steps} / "
          f"{sb.confinement_steps} steps; up to the first break (row {first}): axial "
          f"{axial:.2e} of the peak, confining {conf / p3:.2e} of sigma_3 (mean "
          f"{mean_conf / p3 - 1:+.2e}); peak {peak_diff:.2e}")
    assert axial < 2e-3
    assert conf < 3e-2 * p3
    assert abs(mean_conf / p3 - 1) < 1e-2
    assert peak_diff < 0.05


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_small_stone_crushing_agrees(tmp_path, example_case):
    """The crushing example shrunk to a stone of 100 particles between two mesh platens
    (fix mesh/surface/stress moved by move/mesh), at its own rate: peak force within 10 %
    (as for YADE) and the contact areas about the peak within 5 %.

    The area of a single row is a coin flip on this stone: one particle rattles at
    zero overlap on the lower platen, and the row-to-row area switches between 8.05e-4
    and 1.012e-3 m^2 in both engines (at the peak row the reference has the one,
    LIGGGHTS the other). So the areas compared are the medians over the 21 rows
    about the peak. Measured: peak force 1.6e-2; median areas lower 3.8e-4,
    upper 1.3e-3 (at the peak row alone: 0.20 and 1.8e-3)."""
    sp, lc, params = example_case("ballast_crushing.toml", ["packing.n_particles=350",
                                                        "stone.particles=100"])
    assert len(sp.particles) == 100
    a, b = _both(tmp_path, sp, lc, params)
    ma, mb = a.metrics, b.metrics
    assert ma["status"] == mb["status"] == "ok"
    diff = {"peak_force_N": abs(mb["peak_force_N"] / ma["peak_force_N"] - 1)}
    for side in ("lower", "upper"):
        col = f"contact_area_{side}_m2"
        about = [float(np.median(r.history[col].to_numpy()[max(0, i - 10):i + 11]))
                 for r in (a, b) for i in [int(np.argmax(r.history["axial_force_N"]))]]
        diff[col] = abs(about[1] / about[0] - 1)
    print("\nstone crushing, LIGGGHTS vs reference:", diff)
    assert diff["peak_force_N"] < 0.10
    assert diff["contact_area_lower_m2"] < 0.05 and diff["contact_area_upper_m2"] < 0.05


@pytest.mark.liggghts
@pytest.mark.engine
def test_plain_deck_runs_in_liggghts_alone(tmp_path, params_for, triaxial_lattice):
    """``plain.in`` (the write-only mode's deck, no driver) runs in the ``liggghts``
    executable, with the servo membrane plates too, and dumps the particles every
    record interval from the end of the settle steps."""
    import subprocess
    exe = shutil.which("liggghts")
    if exe is None:
        pytest.skip("the liggghts executable is not installed (apt-get install -y liggghts)")
    sp, lc = triaxial_lattice(10e6, settle_steps=100, max_steps=400)
    rd = liggghts.write(sp, lc, params_for(sp), tmp_path / "rd")
    (rd / "vtk").mkdir()
    done = subprocess.run([exe, "-in", liggghts_deck.PLAIN_DECK_FILE, "-log", "none"],
                          cwd=rd, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout[-2000:] + done.stderr[-2000:]
    assert "ERROR" not in done.stdout
    dumps = sorted((rd / "vtk").glob("particles_[0-9]*.vtk"))
    assert len(dumps) == 400 // 50 + 1
    assert not (rd / "result.json").exists()       # a deck, not a geodem run
    # Without the stop rule, the deck loads to max_strain, not through the whole budget.
    import math
    big = dataclasses.replace(lc, stop=dataclasses.replace(lc.stop, max_steps=10 ** 9))
    dt = params_for(sp).timestep_s
    assert liggghts_deck.plain_steps(big, dt) == math.ceil(0.005 / (50.0 * dt))
    assert liggghts_deck.plain_steps(lc, dt) == 400


def _watch_run(engine, rd, timeout, descendants, listeners):
    """Run ``rd`` in a thread; poll its processes: (listeners beyond loopback, polls,
    whether a process ran in another network namespace, the run's error)."""
    import os
    import threading
    import time
    errors = []

    def run():
        try:
            run_written(engine, rd, timeout=timeout)
        except RunFailed as exc:
            errors.append(exc)
    own_ns = os.readlink("/proc/self/ns/net")
    t = threading.Thread(target=run)
    t.start()
    seen, polls, other_ns = [], 0, False
    while t.is_alive():
        kids = descendants(os.getpid())
        if kids:
            polls += 1
            seen += [(a, p) for a, p in listeners(kids)
                     if not a.startswith(("127.", "[::1]"))]
            for k in kids:
                try:
                    other_ns |= os.readlink(f"/proc/{k}/ns/net") != own_ns
                except OSError:
                    pass
        time.sleep(0.3)
    t.join()
    return seen, polls, other_ns, errors


@pytest.mark.liggghts
@pytest.mark.skipif(shutil.which("ss") is None, reason="needs ss (iproute2)")
def test_a_liggghts_run_listens_on_no_network_interface(tmp_path, tension_lattice,
                                                        loading_section, params_for,
                                                        descendants, listeners):
    """Without --mpi the driver listened on 0.0.0.0:1024 and [::]:1024 and its orted on
    ephemeral ports of every interface: now no process of the run listens at all beyond
    loopback (Open MPI's TCP transport off, the singleton without an orted)."""
    from geodem.loadcases import direct_tension
    sp = tension_lattice[0]
    lc = direct_tension(sp, loading_section(strain_rate=2.0))
    rd = liggghts.write(sp, lc, params_for(sp), tmp_path / "rd")
    seen, polls, _, errors = _watch_run(liggghts.ENGINE, rd, 6, descendants, listeners)
    assert polls >= 3, "the driver was never seen running"
    assert errors and "did not finish within 6 s" in str(errors[0])
    assert seen == [], seen


@pytest.mark.liggghts
@pytest.mark.mpirun
@pytest.mark.skipif(shutil.which("ss") is None, reason="needs ss (iproute2)")
def test_an_mpi_run_listens_on_no_network_interface(tmp_path, tension_lattice,
                                                    loading_section, params_for,
                                                    descendants, listeners):
    """With --mpi 2, mpirun's PMIx server listened on 0.0.0.0 and [::] (Open MPI 4.1.4
    binds it to the wildcard whatever its settings): mpirun now runs in a network
    namespace of its own, so nothing of the run listens on this host's interfaces."""
    from geodem.engines import netns
    from geodem.loadcases import direct_tension
    if not netns.available():
        pytest.skip("unprivileged user namespaces are off here (`unshare -rn` refused)")
    sp = tension_lattice[0]
    lc = direct_tension(sp, loading_section(strain_rate=2.0))
    two = liggghts.ENGINE.configured(ranks=2)
    rd = two.write(sp, lc, params_for(sp), tmp_path / "rd")
    seen, polls, other_ns, errors = _watch_run(two, rd, 8, descendants, listeners)
    assert polls >= 3, "the driver was never seen running"
    assert errors and "did not finish within 8 s" in str(errors[0])
    assert other_ns, "mpirun ran in this host's network namespace"
    assert seen == [], seen
    assert "1 by 1 by 2 MPI processor grid" in (rd / "log.txt").read_text()


def test_without_a_namespace_mpirun_runs_plain_and_says_why(monkeypatch):
    """Where user namespaces are refused, --mpi still runs (mpirun unwrapped) and the
    warning names the open listener."""
    import os
    from geodem.engines import netns
    if shutil.which("mpirun") is None or (os.cpu_count() or 1) < 2:
        pytest.skip("needs mpirun (Open MPI) and two cores")
    monkeypatch.setattr(netns, "available", lambda: False)
    argv = liggghts.command("/x", 2)
    assert Path(argv[0]).name == "mpirun"
    assert liggghts._env(2).get("OMPI_ALLOW_RUN_AS_ROOT") == os.environ.get("OMPI_ALLOW_RUN_AS_ROOT")
    assert "every interface" in netns.fallback_warning()
    monkeypatch.setattr(netns, "available", lambda: True)
    argv = liggghts.command("/x", 2)
    assert Path(argv[0]).name == "unshare" and "-rn" in argv and "mpirun" in argv[5]


@pytest.mark.liggghts
def test_an_unstable_time_step_is_found_between_chunks(tmp_path, tension_lattice,
                                                       loading_section, params_for):
    """solver.timestep_safety = 1.2 ran 600 s without a history row (the driver at 6.3 GB),
    where the reference and YADE raise UnstableRun in seconds: the settle phase has no
    rows, and the rows were the only place the driver looked."""
    import time

    from geodem.errors import UnstableRun
    from geodem.loadcases import direct_tension
    sp = tension_lattice[0]
    lc = direct_tension(sp, loading_section(settle_steps=20000))
    rd = liggghts.write(sp, lc, params_for(sp, timestep_safety=1.2), tmp_path / "rd")
    t0 = time.perf_counter()
    with pytest.raises(UnstableRun, match="moved .* of its radius in one step|non-finite"):
        run_written(liggghts.ENGINE, rd, timeout=120)
    assert time.perf_counter() - t0 < 30.0
    assert not (rd / "history.csv").exists() or len((rd / "history.csv").read_text()
                                                     .splitlines()) <= 1


# -- the model options (issue 31 item 4; docs/model_options.md) ----------------------------
@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_lattice_compression_with_both_options_agrees(tmp_path, options_lattice):
    """Both model options on the tension lattice, compressed: Weibull-scattered strengths
    (m = 6, in the data file's specimen.npz) and the confinement-dependent strength at
    phi_b = 30 deg (the driver's numpy BreakageEngine between chunks, one step a chunk
    while a bond is near its confined strength). The option raises the reference's
    peak by 58 % (868 -> 1370 MPa). Measured: E 9.5e-5, peak 9.4e-5, curve 1.2e-3."""
    sp, lc, on, off = options_lattice()
    a, b = _both(tmp_path, sp, lc, on)
    got = _agree(a, b)
    assert got["peak_stress_Pa"] < 2e-3
    plain = run_written(reference.ENGINE, reference.write(sp, lc, off, tmp_path / "off"),
                        vtk=False)
    assert a.metrics["peak_stress_Pa"] > 1.3 * plain.metrics["peak_stress_Pa"]


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_granite_ucs_with_both_options_agrees(tmp_path, example_case):
    """The granite example shrunk to ~500 particles with scattered strengths (m = 6) and
    the confinement-dependent strength (phi_b = 20 deg), at its own loading rate
    (reference: peak 207.0 MPa, 210.4 without the options; 152 bonds broken at the stop
    against 495). Measured: E 9.4e-5, peak 4.8e-4, curve 2.1e-4, breaks at the peak 7
    in tension and 3 in compression in both."""
    sp, lc, params = example_case("granite_ucs.toml", [
        "packing.n_particles=500", "test.stop=stress_drop", "bonds.strength_weibull_modulus=6",
        "breakage.confinement_friction_angle=20"])
    a, b = _both(tmp_path, sp, lc, params)
    _agree(a, b)


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_small_bed_oedometer_agrees(tmp_path, bed_case):
    """A bed's oedometer on LIGGGHTS (a stone's own atom types, tangential history with
    friction between stones and none within one, fix gravity before the damping, fix
    nve) and the reference solver (tests/engines/bed_agreement.py). Over the first 1200
    steps of loading the radius classes' stiffness (within stiffness_tolerance 0.005 of
    each pair's) bound the difference; measured 3.5e-4 of the peak, then the curve within
    0.032 against the reference ensemble's 0.052; one tension break each."""
    from .bed_agreement import check_small_bed
    case = bed_case()
    check_small_bed(tmp_path, liggghts, case,
                    early_limit=liggghts.DEFAULTS.stiffness_tolerance)
    model = np.load(tmp_path / "liggghts" / liggghts_deck.MODEL_FILE)
    assert len(np.unique(model["type_body"][model["type_body"] >= 0])) == 8


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_small_bed_load_cycles_agree(tmp_path, bed_case):
    """The oedometer's platen cycled twice between 1 and 3 kN on the small bed: LIGGGHTS
    turns it (its move/mesh velocity variables) at the reference's steps, to its forces."""
    from .bed_agreement import check_cycles
    case = bed_case(["bed.cycles=2", "bed.cycle_force=[\"1 kN\",\"3 kN\"]",
                     "test.max_strain=0.05"])
    check_cycles(tmp_path, liggghts, case, rows_apart=1, rtol=0.05)


@pytest.mark.liggghts
@pytest.mark.engine
@pytest.mark.slow
def test_small_bed_sleeper_agrees(tmp_path, bed_case):
    """The sleeper (a finite plate: a solid rectangle in the reference, LIGGGHTS' mesh)
    cycled twice between 100 and 800 N on the small bed: the same turns, to one history
    row, and forces."""
    from .bed_agreement import SLEEPER_CYCLES, check_cycles
    check_cycles(tmp_path, liggghts, bed_case(SLEEPER_CYCLES), rows_apart=1, rtol=0.05)
