"""``geodem batch SCENE --table T``: one run per row of a parameter table (resumable)."""
import shlex

from ..workflows.batch import SUMMARY, export_yade_table, parse_overrides, run_batch


def main(args):
    """``geodem batch`` (called by cli.py)."""
    from ..workflows.paths import output_dir
    overrides = parse_overrides(args.set, varied=())
    out = output_dir(args, "_batch")
    if args.export_yade_table:
        path = export_yade_table(args.scene, args.table, out, overrides)
        driver = path.parent / "yade_batch_driver.py"
        print(f"yade-batch table: {path}\n  yade-batch {shlex.quote(str(path))} "
              f"{shlex.quote(str(driver))}\n"
              "  (yade-batch opens ports 9080 (HTTP), 9000+ and 21000+ per job)")
        return 0
    from .common import study_executor
    with study_executor(args) as executor:
        rows = run_batch(args.scene, args.table, out, args.engine, executor, args.quiet,
                         overrides)
    failed = [r for r in rows if r.failed]
    print(f"summary: {out / SUMMARY} ({len(rows) - len(failed)} done, {len(failed)} failed)")
    return 1 if failed else 0
