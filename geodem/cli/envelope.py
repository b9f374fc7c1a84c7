"""``geodem envelope SCENE --confinement ...``: a triaxial scene over confinements and seeds:
peak and residual strength, crack initiation, Mohr-Coulomb friction angles."""
import time

from ..errors import GeodemError, SceneError
from ..workflows.envelope import (ENVELOPE_CSV, ENVELOPE_MD, FRICTION_CSV, envelope_rows,
                                  friction_table, job_name, parse_confinements, write_outputs,
                                  write_table)


def main(args):
    """``geodem envelope SCENE --confinement LIST [--seeds N] [--set] [--engine] [-j] [-o]``."""
    from ..workflows.batch import run_batch
    from ..scene.schema import scene_with
    from ..workflows.paths import output_dir
    from ..report.triaxial import envelope_figures
    from ..workflows.batch import parse_overrides
    from ..workflows.packings import make_seed_packings, without_packing
    confinements = parse_confinements(args.confinement)
    if args.seeds < 1:
        raise SceneError("--seeds", f"at least one seed is needed (got {args.seeds})")
    overrides = parse_overrides(args.set, varied=("run.seed", "triaxial.confinement",
                                                  "specimen.source"))
    scene = scene_with(args.scene, overrides)
    if scene.test.kind != "triaxial_compression":
        raise SceneError("test.kind", f"an envelope needs a triaxial scene (test.kind = "
                         f"'triaxial_compression'; this one: {scene.test.kind!r})")
    if scene.specimen.source:
        raise SceneError("specimen.source", "an envelope packs one specimen per seed itself: "
                         "leave specimen.source empty")
    out = output_dir(args, "_envelope")
    seeds = list(range(1, args.seeds + 1))
    t0 = time.perf_counter()
    from .common import study_executor
    with study_executor(args) as executor:
        out.mkdir(parents=True, exist_ok=True)
        packings = make_seed_packings(
            args.scene, {k: {**overrides, "run.seed": str(k)} for k in seeds}, out, executor,
            args.quiet, f"envelope: one packing per seed ({len(seeds)}), shared by the "
                        f"{len(confinements)} confinements")
        run_overrides = without_packing(overrides)
        table = write_table(out, confinements, seeds, run_overrides, packings)
        rows = run_batch(args.scene, table, out, args.engine, executor, args.quiet)
    by_name = {r.name: r.metrics for r in rows}
    results = {(s3, k): by_name.get(job_name(s3, k), {}) for s3 in confinements for k in seeds}
    env = envelope_rows(results, confinements)
    if not any(r["n_ok"] for r in env):
        raise GeodemError(f"no run gave a result; why each failed is in {out / 'summary.csv'}")
    friction = {"peak": friction_table(results, confinements, "peak_stress_Pa"),
                "residual": friction_table(results, confinements, "residual_stress_Pa")}
    md = write_outputs(out, env, friction)
    figs = envelope_figures(out, {(s3, k): out / job_name(s3, k) for s3 in confinements
                                  for k in seeds}, env, friction)
    print(f"envelope over {len(confinements)} confinements x {len(seeds)} seeds in "
          f"{time.perf_counter() - t0:.0f} s:")
    print(md.read_text())
    print("tables: " + ", ".join(str(out / f) for f in (ENVELOPE_CSV, FRICTION_CSV, ENVELOPE_MD))
          + "; plots: " + ", ".join(str(p) for p in figs))
    return 0 if all(r["n_ok"] == r["n_runs"] for r in env) else 1
