"""The small bed's oedometer on an engine against the reference solver (issue 33).

Over the first steps of loading an engine's curve follows the reference's closely (to
its own limit, or to 1.5 times what the ensemble below differs there: a stone may slip
at once). From then on a heap is chaotic: reference runs whose positions differ by 1e-15
alone spread by 5 % of the peak force by the first break (3 runs; 7-13 % on a heap
settled under 100 g), so the engine must look like one more member of that ensemble: its
curve within 1.5 times the ensemble's largest difference (as the seated platens' test of
YADE), and as many bonds broken to one.
"""
import numpy as np
import pandas as pd

from geodem.analysis.compare import compare_results
from geodem.engines import reference
from geodem.workflows.execute import run_written

#: Reference runs of the ensemble (1e-15 noise on the positions).
ENSEMBLE = 3
#: The first steps of loading, before the stones slip.
EARLY_STEPS = 1200


def _perturbed(tmp_path, base, k):
    sp, lc, params = reference.read_inputs(base)
    rng = np.random.default_rng(k)
    sp.particles.pos = sp.particles.pos * (1 + 1e-15 * rng.standard_normal(
        sp.particles.pos.shape))
    return run_written(reference.ENGINE, reference.write(sp, lc, params,
                                                         tmp_path / f"perturbed_{k}"),
                       vtk=False)


def check_small_bed(tmp_path, engine, case, early_limit):
    """Run ``case`` (specimen, load case, params) on the reference, its ensemble and
    ``engine`` (a module of geodem.engines); assert the agreement; return what it measured."""
    sp, lc, params = case
    ref = tmp_path / "reference"
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, ref), vtk=False)
    b = run_written(engine.ENGINE, engine.write(sp, lc, params, tmp_path / engine.ENGINE.name))
    cmp = compare_results(a, b)
    ha = pd.read_csv(ref / "history.csv")
    peak = float(ha["axial_force_N"].abs().max())
    start = int(ha.loc[ha["axial_force_N"].abs() > 0, "step"].min())
    early = (ha["step"] <= start + EARLY_STEPS).to_numpy()

    def early_diff(run_dir):
        h = pd.read_csv(run_dir / "history.csv")
        return float((np.abs(h["axial_force_N"].to_numpy() - ha["axial_force_N"].to_numpy())
                      / peak)[early].max())
    own, own_early = 0.0, 0.0
    for k in range(ENSEMBLE):
        c = _perturbed(tmp_path, ref, k)
        own = max(own, compare_results(a, c)["curve_max_diff_over_peak_smoothed"])
        own_early = max(own_early, early_diff(tmp_path / f"perturbed_{k}"))
    hb = pd.read_csv(tmp_path / engine.ENGINE.name / "history.csv")
    got = {"early": early_diff(tmp_path / engine.ENGINE.name), "ensemble_early": own_early,
           "curve": cmp["curve_max_diff_over_peak_smoothed"], "ensemble": own,
           "weight": abs(hb["floor_force_N"].iloc[0] / ha["floor_force_N"].iloc[0] - 1)}
    print(f"\nsmall bed, {engine.ENGINE.name} vs reference: {got}")
    # where a stone slips already in the first steps, the ensemble differs there too
    assert early.sum() >= 5 and got["early"] < max(early_limit, 1.5 * own_early)
    assert got["curve"] <= max(0.02, 1.5 * own)
    broken = [cmp["metrics"][f"bonds_broken_{m}"] for m in ("tension", "compression")]
    assert sum(r["a"] for r in broken) >= 1
    for r in broken:
        assert abs(r["b"] - r["a"]) <= 1
    assert got["weight"] < 2e-3          # the floor carries the weight before the load
    return got


#: The sleeper's two cycles between 100 and 800 N on the small bed (bed_case's overrides).
SLEEPER_CYCLES = ["test.kind=sleeper", "bed.sleeper=[\"60 mm\",\"60 mm\"]", "bed.cycles=2",
                  "bed.cycle_force=[\"100 N\",\"800 N\"]", "test.max_strain=0.05"]


def check_cycles(tmp_path, engine, case, rows_apart, rtol):
    """Run ``case`` (two load cycles) on the reference and ``engine``: both stop at the
    end of the cycles, end each cycle within ``rows_apart`` history rows of each other (the
    loop turns the platen every ``CYCLE_TURN_STEPS``, so two engines whose forces cross a
    bound on either side of a look turn that many steps apart) and reach the same high
    forces within ``rtol``."""
    sp, lc, params = case
    a = run_written(reference.ENGINE, reference.write(sp, lc, params, tmp_path / "reference"),
                    vtk=False)
    name = engine.ENGINE.name
    b = run_written(engine.ENGINE, engine.write(sp, lc, params, tmp_path / name))
    assert a.metrics["stop_reason"] == b.metrics["stop_reason"] == "cycles"
    ca = pd.read_csv(tmp_path / "reference" / "cycles.csv")
    cb = pd.read_csv(tmp_path / name / "cycles.csv")
    print(f"\ncycles, reference:\n{ca}\n{name}:\n{cb}")
    assert len(ca) == len(cb) == lc.cycles.count
    assert (np.abs(cb["step_end"] - ca["step_end"]) <= rows_apart * lc.record_interval).all()
    assert np.allclose(cb["force_high_N"], ca["force_high_N"], rtol=rtol)

