"""geodem: bonded-particle DEM of rock and ballast -- pack, build, test, evaluate.

The command is thin: heavy modules (numba, engines) load lazily.
"""
import argparse
import json
import os
import sys
from pathlib import Path

from .. import __version__
from ..errors import GeodemError
from ..workflows.paths import output_dir, run_dir_arg, writable_dir, writable_file  # noqa: F401

#: Exit code of a run that finished but has no result (the specimen did not
#: fail, or failed before the loading); 2 is bad input, 130 an interrupt.
EXIT_NO_RESULT = 3


def _add_scene_args(p):
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene value (repeatable), e.g. --set packing.c_hat=6")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


def _load(args):
    from ..errors import SceneError
    from ..scene.schema import load_scene, parse_set
    if Path(args.scene).is_dir():
        raise SceneError("scene", f"{args.scene} is a directory: give a scene file (a run "
                         "directory keeps the scene it ran as scene.toml)")
    return load_scene(args.scene, parse_set(args.overrides))


def packing_outputs(out):
    """Paths of the files ``geodem pack -o OUT.npz`` writes beside OUT.npz."""
    out = Path(out)
    stem = out.with_suffix("")
    return {
        "specimen": out,
        "history": Path(f"{stem}_history.csv"),
        "sizes": Path(f"{stem}_sizes.csv"),
        "fig1a": Path(f"{stem}_fig1a.png"),
        "fig1b": Path(f"{stem}_fig1b.png"),
        "vtk": Path(f"{stem}.vtu"),
    }


def cmd_pack(args):
    import os

    import pandas as pd

    from ..construct.packing import pack
    from ..report.packing import plot_coordination, plot_size_distribution
    from ..report.vtk import write_spheres

    scene = _load(args)
    paths = packing_outputs(writable_file(args.output, "-o", ".npz"))
    paths["specimen"].parent.mkdir(parents=True, exist_ok=True)
    res = pack(scene, progress=not args.quiet, history_path=paths["history"])
    sp = res.specimen
    pd.DataFrame({"radius_before_m": res.radii_before,
                  "radius_after_m": sp.particles.radius}).to_csv(paths["sizes"], index=False)
    label = f"Eq. 4, c_hat = {scene.packing.c_hat:g}" if scene.packing.growth == "coordination" \
        else "Eq. 3"
    plot_size_distribution(paths["fig1a"], res.radii_before, sp.particles.radius,
                           f"{scene.run.name}: size distribution ({label})")
    plot_coordination(paths["fig1b"], {label: res.history}, f"{scene.run.name}: coordination")
    write_spheres(paths["vtk"], sp.particles.pos, sp.particles.radius,
                  coordination=res.coordination)
    # The specimen is written last and atomically: its presence means "finished".
    tmp = paths["specimen"].with_name(paths["specimen"].name + ".part.npz")
    sp.save(tmp)
    os.replace(tmp, paths["specimen"])
    summary = {k: v for k, v in res.statistics.items()}
    summary["wall_time_s"] = round(res.wall_time_s, 2)
    summary["steps"] = sp.info["steps"]
    _print_summary(summary, args.quiet)
    return 0


def _print_summary(d, quiet=False):
    width = max(len(k) for k in d)
    for k, v in d.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        print(f"{k:<{width}}  {v}")


def cmd_info(args):
    from ..construct.statistics import packing_statistics
    from ..specimen import Specimen

    sp = Specimen.load(args.file)
    E = sp.info.get("youngs_modulus_Pa")
    if E is None:
        raise GeodemError(f"{args.file}: the specimen does not record the contact modulus")
    stats = packing_statistics(sp.particles.pos, sp.particles.radius, sp.geometry, E)
    stats.pop("coordination_per_particle")
    stats["n_bonds"] = len(sp.bonds)
    if len(sp.bonds):
        stats["mean_bond_coordination"] = 2.0 * len(sp.bonds) / len(sp.particles)
    if args.json:
        print(json.dumps(stats, indent=2))
    else:
        _print_summary(stats)
    return 0


def cmd_scene(args):
    from ..scene.schema import dump_scene, scene_doc
    if args.doc:
        print(scene_doc())
        return 0
    scene = _load(args)
    print(dump_scene(scene))
    return 0


def cmd_materials(args):
    from ..scene.materials import materials_doc
    print("\n".join(materials_doc()))
    return 0


def cmd_engines(args):
    import json as _json

    from ..engines import engine_table
    rows = engine_table()
    if args.json:
        print(_json.dumps(rows, indent=2))
        return 0
    for r in rows:
        state = f"available, {r['version']}" if r["available"] else "not available"
        print(f"{r['engine']:10s} {state}")
        print(f"{'':10s} {r['details']}" + (f" ({r['executable']})" if r["executable"] else ""))
    return 0


def cmd_finish(args):
    from ..workflows.execute import finish_executed
    from ..report.figures import write_figures
    res = finish_executed(args.run_dir, before_result=write_figures)
    print(f"result: {Path(args.run_dir) / 'result.json'} ({res.metrics['status']})")
    return 0


INFO_HELP = """Conventions: mean_coordination = 2 x particle-particle contacts / N;
mean_coordination_with_walls adds wall contacts; mean_coordination_interior
counts particles more than 3 mean radii from every wall that are not rattlers
(rattlers: fewer than 4 contacts, removed iteratively, wall contacts counting);
overlaps are over the pair's mean radius (mean) and the smaller radius (max);
mean_pressure_Pa = sum F d / (3 V) over particle contacts."""


def _notify(message):
    print(f"geodem: {message}", file=sys.stderr)


def _log_interrupt(run_dir):
    """End log.txt with the interrupt, so that the log says why the run is unfinished."""
    log = Path(run_dir) / "log.txt"
    if log.is_file():
        sep = "" if log.read_bytes().endswith(b"\n") else "\n"
        with open(log, "a") as fh:
            fh.write(f"{sep}interrupted (Ctrl-C / SIGINT or SIGTERM): unfinished, no "
                     "result.json\n")


def cmd_run(args):
    import json as _json

    from ..report.paper import SINGLE_SEED_CAVEAT, format_table, is_paper_material, paper_rows
    from ..loadcases.registry import get_kind
    from ..workflows.run import run_scene, status_message

    scene = _load(args)
    engine = engine_from_args(args)
    out = run_dir_arg(args.output or Path("runs") / scene.run.name, "-o")
    told = []

    def notify(message):
        told.append(message)
        _notify(message)

    if args.write_only:
        from ..workflows.run import write_scene
        run_dir = write_scene(scene, Path(args.scene).resolve().parent, out, engine,
                              progress=not args.quiet, notify=notify)
        print(f"run directory written (not run): {run_dir}")
        return 0
    try:
        res, m = run_scene(scene, Path(args.scene).resolve().parent, out, engine,
                           progress=not args.quiet, notify=notify)
    except KeyboardInterrupt as exc:
        _log_interrupt(out)
        if Path(out).is_dir():
            print(f"geodem: interrupted; {out} keeps what was written so far (unfinished: no "
                  "result.json)", file=sys.stderr)
        else:
            print(f"geodem: interrupted before anything was written to {out}", file=sys.stderr)
        return _interrupt_code(exc)
    # The specimen's warnings were told before the run; the analysis's come now.
    for w in m["warnings"]:
        if f"warning: {w}" not in told:
            _notify(f"warning: {w}")
    problem = status_message(m)
    if args.json:
        # stdout holds the JSON alone, so that it can be piped into a parser.
        print(_json.dumps(m, indent=2))
    else:
        print(f"run directory: {res.run_dir}")
        if m.get("loading_frame"):
            print(f"loading frame: {m['loading_frame']}")
        if not problem:
            paper = is_paper_material(scene.material, get_kind(scene.test.kind).paper_material)
            print(format_table(m, paper_material=paper))
            if paper and any(ref is not None for _, _, ref in paper_rows(m)):
                print(SINGLE_SEED_CAVEAT)
    if problem:
        # A finished run without the asked-for quantity: no table of numbers
        # that could be read as a result.
        _notify(f"no result: {problem}")
        return EXIT_NO_RESULT
    return 0


ENGINE_HELP = ("reference (default), yade or liggghts; `geodem engines` says which are "
               "available")


def engine_from_args(args):
    """The engine of ``--engine`` with ``--mpi``/``--chunk`` (LIGGGHTS' driver settings)."""
    from ..engines import get_engine
    eng = get_engine(args.engine)
    changes = {k: v for k, v in (("ranks", args.mpi), ("chunk_steps", args.chunk))
               if v is not None}
    if changes:
        if args.engine != "liggghts":
            raise GeodemError(f"--mpi and --chunk are LIGGGHTS' options, not {args.engine}'s "
                              "(use --engine liggghts)")
        bad = [f"--{'mpi' if k == 'ranks' else k.split('_')[0]} {v}" for k, v in changes.items()
               if v < 1]
        if bad:
            raise GeodemError(f"{', '.join(bad)}: must be at least 1")
        eng = eng.configured(**changes)
    return eng


def _lazy(module):
    """A subcommand's function ``module.main``, imported only when it runs."""
    return lambda a: __import__(module, fromlist=["main"]).main(a)


def set_option(p):
    """``--set SECTION.KEY=VALUE`` of the commands that run a scene many times."""
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override a scene value in every run (repeatable)")


def _add_many_run_parsers(sub):
    """``batch`` and ``series``: many runs of a scene, resumable, in parallel."""
    def common(p, folder):
        p.add_argument("--engine", default="reference", help=ENGINE_HELP)
        p.add_argument("-j", "--jobs", type=int, default=1, help="parallel processes")
        p.add_argument("-o", "--output", default=None,
                       help=f"{folder} folder (default: runs/<scene>_{folder}"
                            + (", runs/<scene>_stones with --stones)" if folder == "series"
                               else ")"))

    p = sub.add_parser("batch", help="one run per row of a parameter table (resumable)")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--table", required=True, help="CSV: columns are --set keys, optional 'name'")
    common(p, "batch")
    p.add_argument("--export-yade-table", action="store_true",
                   help="write YADE run directories and a yade-batch table instead of running")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_lazy("geodem.workflows.batch"))

    p = sub.add_parser("series", help="one scene over seeds 1..N (resumable): mean, sd and "
                                      "95 %% interval of every metric; or --stones: crushing "
                                      "strength statistics (the paper's Table 2)")
    p.add_argument("scene", help="scene file (TOML)")
    how = p.add_mutually_exclusive_group(required=True)
    how.add_argument("--seeds", type=int, help="number of seeds (run.seed = 1..N)")
    how.add_argument("--stones", type=int, help="stones per particle count (a crushing "
                     "scene): one seed each, Weibull statistics per count")
    p.add_argument("--particles", default=None, metavar="N,N,...",
                   help="with --stones: particle counts of the stones (default: the "
                        "scene's stone.particles)")
    set_option(p)
    common(p, "series")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=lambda a: _lazy("geodem.workflows.stones" if a.stones is not None
                                        else "geodem.workflows.series")(a))

    p = sub.add_parser("envelope", help="a triaxial scene over confinements and seeds: peak "
                                        "and residual strength, crack initiation, Mohr-Coulomb "
                                        "friction angles (the paper's Table 1, Fig. 5)")
    p.add_argument("scene", help="scene file (TOML) with test.kind = 'triaxial_compression'")
    p.add_argument("--confinement", required=True, metavar="S3,S3,...UNIT",
                   help="confining pressures, e.g. 0,1,10,50MPa (a unit on the last applies "
                        "to all without one)")
    p.add_argument("--seeds", type=int, default=3, help="seeds per confinement (default 3; "
                                                         "each seed's specimen is shared by "
                                                         "the confinements)")
    set_option(p)
    common(p, "envelope")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=_lazy("geodem.workflows.envelope"))


def _add_analysis_parsers(sub):
    """``compare`` and ``weibull``: reading finished results."""
    p = sub.add_parser("compare", help="two run directories side by side (+ PNG overlay)")
    p.add_argument("run_a")
    p.add_argument("run_b")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--png", default=None, help="overlay PNG (default: RUN_B/compare_stress_strain.png)")
    p.set_defaults(func=_lazy("geodem.analysis.compare"))

    p = sub.add_parser("weibull", help="Weibull modulus and scale of a column of strengths "
                                       "(Eq. 11), with a plot")
    p.add_argument("table", help="CSV table (e.g. a series' results)")
    p.add_argument("--column", required=True, help="the strengths' column, e.g. sigma_char_Pa")
    p.add_argument("--confidence", type=float, default=0.95,
                   help="level of the maximum-likelihood intervals (default 0.95)")
    p.add_argument("--png", help="plot path (default: beside the table)")
    p.add_argument("--json", action="store_true", help="print the fits as JSON")
    p.set_defaults(func=_lazy("geodem.report.weibull"))


def build_parser():
    parser = argparse.ArgumentParser(prog="geodem", description=__doc__.splitlines()[0] if __doc__ else "")
    parser.add_argument("--version", action="version", version=f"geodem {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("pack", help="build a dense packing by inflation")
    _add_scene_args(p)
    p.add_argument("-o", "--output", required=True, help="output specimen file (.npz)")
    p.set_defaults(func=cmd_pack)

    p = sub.add_parser("run", help="build the bonded specimen and run the scene's test")
    _add_scene_args(p)
    p.add_argument("-o", "--output", default=None, metavar="RUN_DIR",
                   help="run directory (default: runs/<scene name>)")
    p.add_argument("--engine", default="reference", help=ENGINE_HELP)
    p.add_argument("--mpi", type=int, default=None, metavar="N",
                   help="LIGGGHTS: run the driver under mpirun -np N")
    p.add_argument("--chunk", type=int, default=None, metavar="STEPS",
                   help="LIGGGHTS: most steps between two reads by the driver (default 20)")
    p.add_argument("--write-only", action="store_true",
                   help="write the run directory and stop (LIGGGHTS: deck.in, data.lmp and "
                        "plain.in, a deck for a LIGGGHTS of your own, without the driver)")
    p.add_argument("--json", action="store_true",
                   help="print result.json alone on stdout (no table)")
    p.set_defaults(func=cmd_run)

    p = sub.add_parser("stone", help="the scene's ballast stone: STL/OBJ mesh, shape "
                                     "measures and, unless --shape-only, its bonded particles")
    _add_scene_args(p)
    p.add_argument("-o", "--output", default=None, metavar="DIR",
                   help="output folder (default: runs/<scene name>_stone)")
    p.add_argument("--shape-only", action="store_true",
                   help="the polyhedron alone, at stone.size (no packing)")
    p.add_argument("--json", action="store_true", help="print the measures as JSON")
    p.set_defaults(func=_lazy("geodem.cli.stone"))

    _add_many_run_parsers(sub)
    _add_analysis_parsers(sub)

    p = sub.add_parser("info", help="statistics of a specimen file",
                       description=INFO_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", help="specimen .npz")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.set_defaults(func=cmd_info)

    p = sub.add_parser("scene", help="validate a scene and print it resolved, or --doc")
    p.add_argument("scene", nargs="?", help="scene file")
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--doc", action="store_true",
                   help="document every scene key, the material presets and the test kinds")
    p.set_defaults(func=cmd_scene)

    p = sub.add_parser("materials", help="the material presets a scene can name, with sources")
    p.set_defaults(func=cmd_materials)

    p = sub.add_parser("finish", help="write result.json of a run directory an engine ran by "
                                      "hand (python3 driver.py)")
    p.add_argument("run_dir", type=Path)
    p.set_defaults(func=cmd_finish)

    p = sub.add_parser("engines", help="each engine: available here, its version, or why not")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.set_defaults(func=cmd_engines)
    return parser


def _listen_to_ctrl_c():
    """Take SIGINT as Ctrl-C even where the parent blocked or ignored it.

    A process inherits its signal mask and ignored signals through exec
    (a whole pytest session blocked SIGINT for its children, so that
    ``geodem`` never saw it); Ctrl-C must stop a run wherever it started.
    """
    import signal
    import threading
    if threading.current_thread() is not threading.main_thread():
        return              # main() called from a thread: signals are the caller's
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_UNBLOCK, {signal.SIGINT, signal.SIGTERM})
    signal.signal(signal.SIGINT, signal.default_int_handler)
    signal.signal(signal.SIGTERM, _terminated)


class Terminated(KeyboardInterrupt):
    """SIGTERM (``kill``, ``timeout``, a batch scheduler): stopped as Ctrl-C is, so that an
    engine's process is taken down and the run directory keeps what was written."""


def _terminated(signum, frame):
    raise Terminated()


def _interrupt_code(exc):
    """The exit status of an interrupted command: 128 + the signal's number."""
    return 143 if isinstance(exc, Terminated) else 130


def main(argv=None):
    _listen_to_ctrl_c()
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except GeodemError as exc:
        print(f"geodem: error: {exc}", file=sys.stderr)
        return 2
    except BrokenPipeError:
        # The reader went away (geodem scene --doc | head): not an error.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
    except OSError as exc:
        # A file the run needs could not be written or read (disk full, a
        # folder removed under it): one line, not a traceback.
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"geodem: error: {where}{exc.strerror or exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt as exc:
        print("geodem: interrupted; files written so far are kept", file=sys.stderr)
        return _interrupt_code(exc)


if __name__ == "__main__":
    sys.exit(main())
