"""Reference solver and YADE on identical specimens agree (to the acceptance criteria below).

Same packing, bonds, clusters, progressive failure, Cundall damping and time
step. Criteria: E within 1 %, curves within 2 % of the peak up to
80 % of the peak, peak within 5 %, bonds broken by mode at the peak within
10 % (or one bond, for counts below ten), counted in both runs at the
reference's peak strain.

Two kinds of specimen:

- lattice specimens (rigid, bond coordination ~12): the two engines agree to
  roundoff on the whole curve, and the criteria are asserted as they stand;
- the granite examples shrunk to ~500 particles (the Brazilian disc to
  300), at their own loading rate (the disc at twice it).
  Failure is an avalanche, so the answer is sensitive to roundoff: two
  engines that sum forces in a different order cannot agree better than the
  reference solver agrees with itself after a 1e-15 (relative) perturbation
  of the positions. The test runs three such perturbed reference runs; each
  criterion is asserted as ``max(criterion, 1.5 x the largest difference
  within that ensemble)``, and both numbers are printed (``pytest -s``). On
  the Brazilian disc the seating phase is chaotic: one bond near a platen
  broke 1800 steps earlier in YADE than in the reference once, which halved
  the platen force for a while (38 % of the peak on the curve criterion)
  with the peak itself equal to 2e-4. (With an earlier, sub-isostatic packing, bond
  coordination 5.4, the spread alone was 0.8 % on E and 3 % on the peak.)
  The curves are compared after the running median the peak is taken from
  (a break sets off an elastic transient of a few records).
"""
import dataclasses

import numpy as np
import pytest

from geodem.workflows.execute import run_written
from geodem.analysis.compare import compare_results
from geodem.construct.lattice import disc_specimen, lattice_specimen
from geodem.engines import reference, yade
from geodem.engines import rundir

pytestmark = [pytest.mark.engine, pytest.mark.slow, pytest.mark.yade]
CRITERIA = {"youngs_modulus_Pa": 0.01, "peak_stress_Pa": 0.05, "curve": 0.02}


def _summary(cmp):
    m = cmp["metrics"]
    out = {k: abs(m[k]["rel_diff"]) for k in ("youngs_modulus_Pa", "peak_stress_Pa")
           if m[k]["rel_diff"] is not None}
    out["curve"] = cmp["curve_max_diff_over_peak_smoothed"]
    for mode in ("tension", "compression"):
        row = m[f"bonds_broken_{mode}_at_peak_strain_of_a"]
        out[f"{mode}_at_peak"] = (row["a"], row["b"])
    return out


def _assert(cmp, spread=(), with_modulus=True):
    got = _summary(cmp)
    own = {}
    for sp in spread:              # the largest difference within the ensemble
        for k, v in _summary(sp).items():
            if k.endswith("_at_peak"):
                a, b = v
                if k not in own or abs(b - a) > abs(own[k][1] - own[k][0]):
                    own[k] = v
            else:
                own[k] = max(own.get(k, 0.0), v)
    print("\nYADE vs reference (breaks by mode at A's peak strain):", got,
          "\nlargest within the reference ensemble:", own)
    for k, tol in CRITERIA.items():
        if k == "youngs_modulus_Pa" and not with_modulus:
            continue
        limit = max(tol, 1.5 * own.get(k, 0.0))
        assert got[k] <= limit, (k, got, own)
    for mode in ("tension", "compression"):
        a, b = got[f"{mode}_at_peak"]
        slack = max(0.1 * a, 1)
        if own:
            pa, pb = own[f"{mode}_at_peak"]
            slack = max(slack, 1.5 * abs(pb - pa))
        assert abs(b - a) <= slack, (mode, got, own)


def _run_all(tmp_path, sp, lc, params, perturb=0):
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, tmp_path / "reference"), vtk=False)
    b = run_written(yade.ENGINE, yade.write(sp, lc, params, tmp_path / "yade"))
    spread = []
    for k in range(perturb):
        # An ensemble of reference runs that differ only by roundoff-sized
        # position noise: YADE should look like one more member of it.
        sp2 = reference.read_inputs(tmp_path / "reference")[0]
        rng = np.random.default_rng(k)
        sp2.particles.pos = sp2.particles.pos * (1 + 1e-15 * rng.standard_normal(
            sp2.particles.pos.shape))
        c = run_written(reference.ENGINE, reference.write(sp2, lc, params, tmp_path / f"perturbed_{k}"),
                          vtk=False)
        spread.append(compare_results(a, c))
    return compare_results(a, b), spread


def test_lattice_brazilian_agrees(tmp_path, params_for, loading_section):
    from geodem.loadcases.brazilian import brazilian
    sp = disc_specimen((2, 8, 8), cluster_every=3)
    lc = brazilian(sp, loading_section(max_strain=0.03, strain_rate=20.0))
    cmp, _ = _run_all(tmp_path, sp, lc, params_for(sp), perturb=0)
    _assert(cmp, with_modulus=False)


def test_lattice_tension_agrees(tmp_path, params_for, loading_section):
    from geodem.loadcases import direct_tension
    sp = lattice_specimen((4, 4, 6), jitter=0.01, cluster_every=3)
    lc = direct_tension(sp, loading_section(strain_rate=20.0))
    cmp, _ = _run_all(tmp_path, sp, lc, params_for(sp), perturb=0)
    _assert(cmp)


def test_granite_ucs_agrees(tmp_path, example_case):
    # The example at its own loading rate, shrunk to ~500 particles.
    sp, lc, params = example_case("granite_ucs.toml", ["packing.n_particles=500",
                                                       "test.stop=stress_drop"])
    assert 400 <= len(sp.particles) <= 600
    cmp, spread = _run_all(tmp_path, sp, lc, params, perturb=3)
    _assert(cmp, spread)


def test_granite_brazilian_agrees(tmp_path, example_case):
    # 300 particles: the disc seats for ~1.5 % of platen travel before it
    # cracks, and YADE takes ~1 ms a step at 500; at twice the example's rate
    # (20 1/s, half the steps) the test takes 410 s instead of about 660 s,
    # and the engines still agree as the reference agrees with itself (peak
    # 1.1e-4, curve 4.6 % against 4.9 % within the perturbed ensemble).
    sp, lc, params = example_case("granite_brazilian.toml", ["packing.n_particles=300",
                                                         "test.strain_rate=20"])
    assert 250 <= len(sp.particles) <= 350
    cmp, spread = _run_all(tmp_path, sp, lc, params, perturb=3)
    _assert(cmp, spread, with_modulus=False)     # no E for the Brazilian test


def test_lattice_rest_length_contacts_agree(tmp_path, params_for, loading_section):
    """broken_contact = "rest_length" on an IL0 lattice pulled apart fast (76 % of its
    bonds have L < r_i + r_j): YADE keeps those broken bonds as contacts whose kn it
    switches on (d < L) and off every step. Same breaks (step, bond, mode) as the
    reference, and the same force history to 1e-5 of the peak (the two engines'
    roundoff grows through Cundall damping's sign(v) to ~1e-6 here); the pairs
    switched after the step they broke in (they came back into contact or left it),
    and the surface contact would have given another curve."""
    import re
    from geodem.loadcases import direct_tension
    sp = lattice_specimen((2, 2, 3), jitter=0.01, cluster_every=3)
    lc = direct_tension(sp, loading_section(strain_rate=200.0))
    params = params_for(sp, broken_contact="rest_length")
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, tmp_path / "reference"), vtk=False)
    b = run_written(yade.ENGINE, yade.write(sp, lc, params, tmp_path / "yade"))
    cols = ["step", "bond", "mode"]
    assert len(a.breaks) > 50
    assert b.breaks[cols].values.tolist() == a.breaks[cols].values.tolist()
    np.testing.assert_array_equal(b.history["step"], a.history["step"])
    fa, fb = a.history["axial_force_N"].to_numpy(), b.history["axial_force_N"].to_numpy()
    peak = np.abs(fa).max()
    diff = np.abs(fb - fa).max() / peak
    print(f"\nrest_length lattice: max |F_yade - F_ref| / peak = {diff:.2e}")
    assert diff < 1e-5
    log = (tmp_path / "yade" / "log.txt").read_text()
    kept, switches = map(int, re.search(r"(\d+) broken bonds push from their rest length; "
                                        r"(\d+) switches", log).groups())
    r, bd = sp.particles.radius, sp.bonds
    rest = bd.rest_length < r[bd.i] + r[bd.j]
    broken = a.breaks["bond"].to_numpy()
    assert kept == rest[broken].sum() > 0
    # a pair broken in compression starts on (one switch), in tension off (none)
    on_at_break = (rest[broken] & (a.breaks["mode"].to_numpy() == "compression")).sum()
    print(f"{kept} rest-length contacts, {on_at_break} on when they broke, {switches} kn switches")
    assert switches > on_at_break
    surface = dataclasses.replace(params, broken_contact="surface")
    c = run_written(reference.ENGINE, reference.write(sp, lc, surface, tmp_path / "surface"), vtk=False)
    n = min(len(c.history), len(a.history))
    assert np.abs(c.history["axial_force_N"].to_numpy()[:n] - fa[:n]).max() > 1e-2 * peak


def test_lattice_between_seated_frictional_platens_agrees(tmp_path, params_for, loading_section):
    """frame = "platens": YADE's seated, frictional platens are a Python engine with the
    reference's law (geodem_yade_platens). The box is cut 0.05 r into the end layers,
    so the seated platens start on overlapping particles at zero force; friction 0.5
    holds the end faces as the lattice bulges (torques, rotations). Same curves.
    (Zero force at the start on a seated plane: tests/unit/test_plates.py.)"""
    from geodem.geometry import Box
    from geodem.loadcases import uniaxial_compression
    sp = lattice_specimen((3, 3, 5), jitter=0.01, cluster_every=3)
    g, r = sp.geometry, float(sp.particles.radius.mean())
    cut = np.array([0.0, 0.0, 0.05 * r])
    sp.geometry = Box(lower_corner=np.asarray(g.lower_corner) + cut,
                      size=np.asarray(g.size) - 2 * cut)
    lc = uniaxial_compression(sp, loading_section(strain_rate=50.0, frame="platens",
                                                  platen_friction=0.5))
    assert [p.seated for p in lc.plates] == [True, True] and lc.groups == ()
    cmp, _ = _run_all(tmp_path, sp, lc, params_for(sp), perturb=0)
    _assert(cmp)


def test_small_stone_crushing_agrees(tmp_path, example_case):
    """The crushing example shrunk to a stone of 100 particles (packing of 350), at its
    own rate: peak force within 10 %, and the contact areas at the peak
    within 5 %. Measured: peak force 1.3e-2, areas 1e-3, curve 4 % of the peak (the
    stone chatters between the platens while it seats, where the engines' roundoff
    differs first)."""
    sp, lc, params = example_case("ballast_crushing.toml", ["packing.n_particles=350",
                                                        "stone.particles=100"])
    assert len(sp.particles) == 100
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, tmp_path / "reference"), vtk=False)
    b = run_written(yade.ENGINE, yade.write(sp, lc, params, tmp_path / "yade"))
    ma, mb = a.metrics, b.metrics
    assert ma["status"] == mb["status"] == "ok"
    diff = {k: abs(mb[k] / ma[k] - 1) for k in ("peak_force_N", "contact_area_lower_m2",
                                                 "contact_area_upper_m2")}
    print("\nstone crushing, YADE vs reference:", diff)
    assert diff["peak_force_N"] < 0.10
    assert diff["contact_area_lower_m2"] < 0.05 and diff["contact_area_upper_m2"] < 0.05


def test_lattice_triaxial_membrane_agrees(tmp_path, params_for, triaxial_lattice):
    """Triaxial compression at 10 MPa in a membrane of 32 pressure plates (finite,
    frictionless, soft, each a point mass free along its normal): in YADE each plate is
    a body that NewtonIntegrator moves with the particles' Cundall damping, its contacts
    a Python engine with the reference's law (geodem_yade_platens.MembranePlates). The
    settle phase (plates at the full pressure, frame at rest), the confining phase
    (pressure ramp, axial servo) and the loading through the collapse of the lattice.
    Same confinement steps and rows; up to the first break (the lattice then collapses
    at once) the axial stress within 1e-3 of the peak, the confining stress within 1e-4
    of sigma_3 and the plates' displacements within 2e-2 of the largest; the peak
    within 5 %. Measured, with the plates starting at the lattice's surface:
    confinement 5902 steps in both; axial 4.3e-4, confining 1.0e-5, plates 1.5e-3,
    peak 1.4e-4 (with the plates at the box's faces: axial 2.9e-4, confining 1.2e-5,
    plates 7.3e-3, peak 6.0e-4 -- as the reference then agreed with itself after a
    1e-15 position perturbation, 2.2e-4, 2.4e-5, 6.0e-3, 3.2e-4: the engines'
    roundoff grows through Cundall damping's sign(v)). ~50 s of YADE, 2 ms a step."""
    import json
    import time
    import pandas as pd

    p3 = 10e6
    sp, lc = triaxial_lattice(p3)
    assert len(lc.pressure_plates) == len(lc.plates) == 32
    assert all(p.finite and p.friction == 0 for p in lc.plates)
    params = params_for(sp)
    t0 = time.perf_counter()
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, tmp_path / "reference"), vtk=False)
    t1 = time.perf_counter()
    b = run_written(yade.ENGINE, yade.write(sp, lc, params, tmp_path / "yade"))
    t2 = time.perf_counter()
    sa, sb = a.status, b.status
    assert sa.confinement_steps == sb.confinement_steps > 0
    assert sa.stop_reason == sb.stop_reason == "max_strain"
    ha, hb = a.history, b.history
    np.testing.assert_array_equal(hb["step"], ha["step"])
    peak = a.metrics["peak_stress_Pa"]
    broken = (ha["bonds_broken_tension"] + ha["bonds_broken_compression"]).to_numpy()
    first = int(np.argmax(broken > 0))
    assert 0 < first < len(ha) - 1          # the run breaks bonds, after some loading
    pre = slice(0, first)
    axial = np.abs(hb["axial_stress_Pa"] - ha["axial_stress_Pa"]).to_numpy()[pre].max() / peak
    conf = np.abs(hb["confining_stress_Pa"] - ha["confining_stress_Pa"]).to_numpy()[pre].max()
    pa, pb = (pd.read_csv(tmp_path / e / "plates.csv") for e in ("reference", "yade"))
    names = [p.name for p in lc.pressure_plates]
    np.testing.assert_array_equal(pb["step"], pa["step"])
    da, db = pa[names].to_numpy()[pre], pb[names].to_numpy()[pre]
    plates = np.abs(db - da).max() / np.abs(da).max()
    peak_diff = abs(b.metrics["peak_stress_Pa"] / peak - 1)
    loop = [json.loads((tmp_path / e / "status.json").read_text())["loop_wall_time_s"]
            for e in ("reference", "yade")]
    print(f"\ntriaxial lattice ({len(sp.particles)} particles, {len(names)} plates): "
          f"confinement {sa.confinement_steps} / {sb.confinement_steps} steps; up to the "
          f"first break (row {first} of {len(ha)}): axial {axial:.2e} of the peak, "
          f"confining {conf / p3:.2e} of sigma_3, plates {plates:.2e}; peak {peak_diff:.2e}; "
          f"loop {loop[0]:.1f} s reference, {loop[1]:.1f} s YADE (runs {t1 - t0:.1f} s, "
          f"{t2 - t1:.1f} s)")
    assert axial < 1e-3
    assert conf < 1e-4 * p3
    assert plates < 2e-2
    assert peak_diff < 0.05


# -- the model options (issue 31 item 4; docs/model_options.md) ----------------------------
def test_lattice_compression_with_both_options_agrees(tmp_path, options_lattice):
    """Both model options on the tension lattice, compressed: strengths Weibull-scattered
    (m = 6; in specimen.npz, so YADE reads them as any strength) and the confinement-
    dependent strength at phi_b = 30 deg (YADE's PyRunner runs the numpy
    BreakageEngine, which adds tan(phi_b) p_ij pi r_ij^2 from its particles' mean
    stresses). The option raises the reference's peak by 58 % (868 -> 1370 MPa);
    YADE against the reference, measured: E 1.8e-5, peak 4.2e-4, curve 3.3e-4, bonds
    broken in tension at the reference's peak strain 11 and 10 (none in compression),
    1546 breaks in both by the stop."""
    sp, lc, on, off = options_lattice()
    cmp, _ = _run_all(tmp_path, sp, lc, on, perturb=0)
    _assert(cmp)
    plain = run_written(reference.ENGINE, reference.write(sp, lc, off, tmp_path / "off"),
                        vtk=False)
    with_option = cmp["metrics"]["peak_stress_Pa"]["a"]
    assert with_option > 1.3 * plain.metrics["peak_stress_Pa"]


def test_granite_ucs_with_both_options_agrees(tmp_path, example_case):
    """The granite example shrunk to ~500 particles with both options: scattered
    strengths (m = 6) and the confinement-dependent strength (phi_b = 20 deg), against
    the perturbed reference ensemble as in test_granite_ucs_agrees. At this mean stress
    (~100 MPa in the grains at the peak, against R_mT = 845 MPa) the confinement adds
    a few per cent to a bond's strength: the reference's peak is 207.0 MPa with both,
    210.4 without either, and the bonds broken at the stop are 152 against 495.
    Measured: E 2.4e-5, peak 6.1e-5, curve 1.9e-4, breaks at the peak 7 in tension
    and 3 in compression in both (within the perturbed ensemble: E 1.2e-4, peak
    3.6e-4, curve 2.3e-4)."""
    sp, lc, params = example_case("granite_ucs.toml", [
        "packing.n_particles=500", "test.stop=stress_drop", "bonds.strength_weibull_modulus=6",
        "breakage.confinement_friction_angle=20"])
    assert params.bond_strength.confinement_friction == pytest.approx(0.36397, rel=1e-4)
    cmp, spread = _run_all(tmp_path, sp, lc, params, perturb=3)
    _assert(cmp, spread)


def test_small_bed_oedometer_agrees(tmp_path, bed_case):
    """A bed's oedometer on YADE (gravity in its NewtonIntegrator, the stones' and the
    floor's Cundall-Strack springs, no spin) and the reference solver
    (tests/engines/bed_agreement.py). Measured: 2.2e-5 of the peak over the first 1200
    steps of loading (the ensemble 1.9e-5: a stone slips), then the curve within 0.036
    against the reference ensemble's 0.052; one tension break each."""
    from .bed_agreement import check_small_bed
    case = bed_case()
    assert case[0].particles.n_bodies == 8 and case[2].gravity[2] < 0
    check_small_bed(tmp_path, yade, case, early_limit=1e-4)


def test_small_bed_sleeper_cycles_agree(tmp_path, bed_case):
    """The sleeper (a finite plate: YADE's Python plates) cycled twice between 100 and 800
    N on the same bed: both engines turn at the same steps, with the same peak forces."""
    from .bed_agreement import SLEEPER_CYCLES, check_cycles
    case = bed_case(SLEEPER_CYCLES)
    assert case[1].cycles.count == 2 and any(p.finite for p in case[1].plates)
    check_cycles(tmp_path, yade, case, rows_apart=0, rtol=2e-3)
