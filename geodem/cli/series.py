"""``geodem series SCENE --seeds N``: one scene over seeds 1..N (resumable)."""
from pathlib import Path

from ..errors import SceneError
from ..workflows.series import HEADLINE, SUMMARY_MD, write_statistics, write_table
from ..workflows.tables import metric_statistics


def main(args):
    """``geodem series SCENE --seeds N [--set K=V] [--engine] [-j N] [-o OUT]`` (with
    ``--stones M``, the CLI runs :mod:`geodem.workflows.stones` instead)."""
    from ..workflows.batch import parse_overrides, run_batch
    from ..scene.schema import scene_with
    from ..workflows.paths import output_dir
    if args.particles is not None:
        raise SceneError("--particles", "is a setting of a stone series (--stones)")
    if args.seeds < 1:
        raise SceneError("--seeds", f"at least one seed is needed (got {args.seeds})")
    overrides = parse_overrides(args.set)
    out = output_dir(args, "_series")
    # a bad scene or override is refused before the folder exists
    scene = scene_with(args.scene, {**overrides, "run.seed": "1"})
    from .common import study_executor
    with study_executor(args) as executor:
        out.mkdir(parents=True, exist_ok=True)
        table = write_table(out, range(1, args.seeds + 1), overrides)
        rows = run_batch(args.scene, table, out, args.engine, executor, args.quiet)
    from ..report.paper import flat_failure
    ok = [r.metrics for r in rows if r.ok]
    stats = metric_statistics([flat_failure(m) for m in ok])
    path = write_statistics(out, stats, len(rows), len(ok))
    print(f"{len(ok)} of {len(rows)} runs with a result; mean, 95 % interval of the mean "
          "and the seeds' range (n: how many runs gave a row's value, where fewer):")
    shown = set()
    if ok:
        from ..report.paper import format_series_table, is_paper_material
        from ..scene.kinds import get_kind
        kind = get_kind(scene.test.kind)
        print(format_series_table(stats, kind.name, is_paper_material(
            scene.material, kind.paper_material), n_runs=len(ok)))
        shown = {r.metric for r in kind.table_rows()}
    for k in (k for k in HEADLINE if k not in shown):
        s = stats.get(k)
        if s:
            spread = "" if s["std"] is None else (f" +- {s['std']:.4g}  [{s['ci_low']:.4g}, "
                                                  f"{s['ci_high']:.4g}]")
            print(f"  {k:30s} {s['mean']:.4g}{spread}  (n = {s['n']})")
    print(f"summary: {path} and {Path(out) / SUMMARY_MD}")
    return 0 if ok else 1
