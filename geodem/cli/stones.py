"""``geodem series SCENE --stones M [--particles N,...]``: the crushing strength of M stones
per particle count, with Weibull fits (Table 2)."""
import math
import time
from pathlib import Path

from ..errors import GeodemError, SceneError
from ..workflows.packings import without_packing
from ..workflows.stones import (MIN_PACKING_RATIO, TABLE2_MD, _fmt, make_packings, parse_counts,
                                table2, weibull_figures, write_stones_table, write_table2)


def main(args):
    """``geodem series SCENE --stones M [--particles N,...] [--set] [--engine] [-j] [-o]``."""
    from ..workflows.batch import run_batch
    from ..scene.schema import scene_with
    from ..workflows.paths import output_dir
    from ..workflows.batch import parse_overrides
    if args.stones < 2:
        raise SceneError("--stones", f"a Weibull fit needs at least 2 stones (got {args.stones})")
    # stone.particles may be set: with --particles it is the count packing.n_particles
    # is meant for (the series scales the packing from it to its largest count)
    overrides = parse_overrides(args.set, varied=("run.seed", "specimen.source"))
    scene = scene_with(args.scene, overrides)
    if scene.specimen.shape != "stone" or scene.test.kind != "crushing":
        raise SceneError("--stones", "needs a crushing scene: specimen.shape = 'stone' and "
                         f"test.kind = 'crushing' (this one: {scene.specimen.shape!r}, "
                         f"{scene.test.kind!r})")
    if scene.specimen.source:
        raise SceneError("specimen.source", "a stone series packs for every seed itself: "
                         "leave specimen.source empty")
    counts = parse_counts(args.particles, scene.stone.particles)
    ratio = scene.packing.n_particles / scene.stone.particles
    if ratio < MIN_PACKING_RATIO:
        n_max = max(counts)
        raise SceneError("packing.n_particles", f"{scene.packing.n_particles} packing particles "
                         f"for stone.particles = {scene.stone.particles}: a series packs "
                         f"{ratio:.3g} per stone particle, {math.ceil(ratio * n_max)} for its "
                         f"largest stones of {n_max}, and a stone needs about 4 (at least "
                         f"{MIN_PACKING_RATIO}); raise packing.n_particles, or set "
                         "stone.particles to the count packing.n_particles is meant for "
                         f"(--set stone.particles={n_max})")
    out = output_dir(args, "_stones")
    seeds = list(range(1, args.stones + 1))
    t0 = time.perf_counter()
    from .common import study_executor
    with study_executor(args) as executor:
        out.mkdir(parents=True, exist_ok=True)
        packings = make_packings(args.scene, scene, overrides, seeds, max(counts), out,
                                 executor, args.quiet)
        stone_overrides = {k: v for k, v in without_packing(overrides).items()
                           if k != "stone.particles"}      # each job's count is set per row
        table = write_stones_table(out, seeds, counts, stone_overrides, packings)
        rows = run_batch(args.scene, table, out, args.engine, executor, args.quiet)
    t2 = table2(rows, counts)
    if not any(r["n_stones"] for r in t2):
        raise GeodemError(f"no stone gave a result; why each failed is in {out / 'summary.csv'} "
                          "(job_status)")
    path = write_table2(out, t2)
    figs = weibull_figures(out, rows, counts)
    print(f"{sum(r['n_stones'] for r in t2)} of {len(rows)} stones crushed with a result in "
          f"{time.perf_counter() - t0:.0f} s; Weibull fits (least squares, Eq. 11):")
    for r in t2:
        survivors = (f", {r['n_survivors']} did not fail: left out, the fit favours the "
                     "weaker" if r["n_survivors"] else "")
        print(f"  N = {r['n_particles']:5d} ({r['n_stones']} stones{survivors}): sigma_0 = "
              f"{_fmt(r['sigma_0_MPa'])} MPa, m = {_fmt(r['m_sigma'])}, R^2 = "
              f"{_fmt(r['r2_sigma'])}; p_min,0 = {_fmt(r['p_min_0_MPa'])}, p_avg,0 = "
              f"{_fmt(r['p_avg_0_MPa'])} MPa; contact area {_fmt(r['contact_area_mean_mm2'])}"
              f" mm^2, breakage strain {_fmt(r['breakage_strain_pct'])} %")
    print(f"table: {path} and {Path(out) / TABLE2_MD}; plots: "
          + ", ".join(str(p) for p in figs))
    return 0 if all(r["n_stones"] for r in t2) else 1
