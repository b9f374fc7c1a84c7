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
from .signals import interrupt_code, interrupt_of, listen_to_ctrl_c


def _add_scene_args(p):
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--set", dest="overrides", action="append", default=[], metavar="SECTION.KEY=VALUE",
                   help="override a scene value (repeatable), e.g. --set packing.c_hat=6")
    p.add_argument("--quiet", action="store_true", help="no progress bar")


INFO_HELP = """Conventions: mean_coordination = 2 x particle-particle contacts / N;
mean_coordination_with_walls adds wall contacts; mean_coordination_interior
counts particles more than 3 mean radii from every wall that are not rattlers
(rattlers: fewer than 4 contacts, removed iteratively, wall contacts counting);
overlaps are over the pair's mean radius (mean) and the smaller radius (max);
mean_pressure_Pa = sum F d / (3 V) over particle contacts."""


ENGINE_HELP = ("reference (default), yade or liggghts; `geodem engines` says which are "
               "available")


def _lazy(module, function="main"):
    """A subcommand's function ``geodem.cli.<module>.<function>``, imported only when it runs
    (``geodem --help`` stays fast: numba and the engines load with the command)."""
    def call(args):
        import importlib
        return getattr(importlib.import_module(f"geodem.cli.{module}"), function)(args)
    return call


def _positive_int(text):
    """An argparse type: an integer of at least 1 (``-j 0`` ran with "0 processes")."""
    try:
        n = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"an integer, got {text!r}") from None
    if n < 1:
        raise argparse.ArgumentTypeError(f"at least 1, got {n}")
    return n


def set_option(p):
    """``--set SECTION.KEY=VALUE`` of the commands that run a scene many times."""
    p.add_argument("--set", action="append", metavar="SECTION.KEY=VALUE",
                   help="override a scene value in every run (repeatable)")


def _add_many_run_parsers(sub):
    """``batch`` and ``series``: many runs of a scene, resumable, in parallel."""
    def common(p, folder):
        """What every many-run command takes: --set, the engine, the executor, -o, --quiet."""
        set_option(p)
        p.add_argument("--engine", default="reference", help=ENGINE_HELP)
        p.add_argument("-j", "--jobs", type=_positive_int, default=None,
                       help="parallel processes of the local pool (at least 1; default 1)")
        p.add_argument("--scheduler", default=None, metavar="ADDRESS|local:N",
                       help="run on Dask instead of the local pool: a running scheduler's "
                            "address (tcp://HOST:8786; the study folder must be on a "
                            "filesystem the workers share), or local:N for a LocalCluster "
                            "of N worker processes here (loopback only); "
                            "docs/studies_on_dask.md")
        p.add_argument("-o", "--output", default=None,
                       help=f"{folder} folder (default: runs/<scene>_{folder}"
                            + (", runs/<scene>_stones with --stones)" if folder == "series"
                               else ")"))
        p.add_argument("--quiet", action="store_true")

    p = sub.add_parser("batch", help="one run per row of a parameter table (resumable)")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--table", required=True, help="CSV: columns are --set keys, optional 'name'")
    common(p, "batch")
    p.add_argument("--export-yade-table", action="store_true",
                   help="write YADE run directories and a yade-batch table instead of running")
    p.set_defaults(func=_lazy("batch"))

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
    common(p, "series")
    p.set_defaults(func=lambda a: _lazy("stones" if a.stones is not None else "series")(a))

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
    common(p, "envelope")
    p.set_defaults(func=_lazy("envelope"))
    _add_study_parsers(sub, common)


RESPONSE_HELP = ("a result.json metric (peak_stress_Pa, failure.crack_initiation_over_peak, "
                 "or E, C0, T_B, nu, ci_over_peak, ...), optionally @SCENE for another "
                 "test's scene, or phi[LO,HI]@TRIAXIAL_SCENE: the friction angle between two "
                 "confinements")


def _add_study_parsers(sub, common):
    """``calibrate`` and ``sensitivity``: many points of a parameter space over seeds."""
    p = sub.add_parser("calibrate", help="fit free scene keys so that the mean over seeds "
                                         "meets target metrics (resumable)")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--target", action="append", required=True, metavar="NAME[@SCENE]=VALUE",
                   help="a target (repeatable): " + RESPONSE_HELP + "; e.g. E=65GPa C0=200MPa")
    p.add_argument("--free", action="append", required=True, metavar="KEY[=LO:HI]",
                   help="a key to calibrate (repeatable): material.youngs_modulus and "
                        "material.strengths (R_mT and R_mC at their ratio) scale exactly "
                        "and need no range; any other numeric key needs LO:HI")
    p.add_argument("--seeds", type=int, default=5, help="seeds per point (default 5)")
    p.add_argument("--tolerance", type=float, default=0.02,
                   help="relative tolerance of every target (default 0.02)")
    p.add_argument("--trials", type=int, default=20,
                   help="optuna trials over the keys without a scaling (default 20)")
    p.add_argument("--storage", default=None, metavar="URL",
                   help="optuna RDB storage of the study (default: SQLite calibration.db "
                        "in the study folder), e.g. postgresql://HOST/DB for a database "
                        "several machines share")
    common(p, "calibration")
    p.set_defaults(func=_lazy("calibrate"))

    p = sub.add_parser("sensitivity", help="Morris elementary effects of scene keys on failure "
                                           "responses (SALib; resumable)")
    p.add_argument("scene", help="scene file (TOML)")
    p.add_argument("--vary", action="append", required=True, metavar="KEY=LO:HI",
                   help="a key and its range (repeatable), e.g. progressive.alpha=0:3")
    p.add_argument("--response", action="append", default=None, metavar="NAME[@SCENE]",
                   help="a response (repeatable; default: the failure responses of the "
                        "scene's test): " + RESPONSE_HELP)
    p.add_argument("--seeds", type=int, default=2, help="seeds per point (default 2)")
    p.add_argument("--trajectories", type=int, default=4,
                   help="Morris trajectories (default 4: (keys + 1) x 4 points)")
    p.add_argument("--levels", type=int, default=4, help="Morris grid levels (default 4)")
    common(p, "sensitivity")
    p.set_defaults(func=_lazy("sensitivity"))


def _add_analysis_parsers(sub):
    """``compare`` and ``weibull``: reading finished results."""
    p = sub.add_parser("compare", help="two run directories side by side (+ PNG overlay)")
    p.add_argument("run_a")
    p.add_argument("run_b")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.add_argument("--png", default=None, help="overlay PNG (default: RUN_B/compare_stress_strain.png)")
    p.set_defaults(func=_lazy("compare"))

    p = sub.add_parser("weibull", help="Weibull modulus and scale of a column of strengths "
                                       "(Eq. 11), with a plot")
    p.add_argument("table", help="CSV table (e.g. a series' results)")
    p.add_argument("--column", required=True, help="the strengths' column, e.g. sigma_char_Pa")
    p.add_argument("--confidence", type=float, default=0.95,
                   help="level of the maximum-likelihood intervals (default 0.95)")
    p.add_argument("--png", help="plot path (default: beside the table)")
    p.add_argument("--json", action="store_true", help="print the fits as JSON")
    p.add_argument("--where", action="append", metavar="COLUMN=VALUE",
                   help="fit only the rows with this value (repeatable), e.g. "
                        "--where stone.particles=700 in a stone series' summary.csv")
    p.add_argument("--drop-survivors", action="store_true",
                   help="fit the rows that have a strength and leave out those that have "
                        "none (runs that did not fail: the fit is then biased to the weaker)")
    p.set_defaults(func=_lazy("weibull"))


def build_parser():
    parser = argparse.ArgumentParser(prog="geodem", description=__doc__.splitlines()[0] if __doc__ else "")
    parser.add_argument("--version", action="version", version=f"geodem {__version__}")
    sub = parser.add_subparsers(dest="command", required=True)

    p = sub.add_parser("pack", help="build a dense packing by inflation")
    _add_scene_args(p)
    p.add_argument("-o", "--output", required=True, help="output specimen file (.npz)")
    p.set_defaults(func=_lazy("pack", "cmd_pack"))

    p = sub.add_parser("run", help="build the bonded specimen and run the scene's test")
    _add_scene_args(p)
    p.add_argument("-o", "--output", default=None, metavar="RUN_DIR",
                   help="run directory (default: runs/<scene name>)")
    p.add_argument("--engine", default="reference", help=ENGINE_HELP)
    p.add_argument("--mpi", type=int, default=None, metavar="N",
                   help="LIGGGHTS: run the driver under mpirun -np N")
    p.add_argument("--chunk", type=int, default=None, metavar="STEPS",
                   help="LIGGGHTS: most steps between two reads by the driver (default 20)")
    p.add_argument("--stiffness-tolerance", type=float, default=None, metavar="FRACTION",
                   help="LIGGGHTS: each pair's contact k_n within this fraction of pi/2 E "
                        "r_ij (default 0.005); a bed of many stones needs a coarser one "
                        "(docs/liggghts_engine.md)")
    p.add_argument("--write-only", action="store_true",
                   help="write the run directory and stop (LIGGGHTS: deck.in, data.lmp and "
                        "plain.in, a deck for a LIGGGHTS of your own, without the driver)")
    p.add_argument("--json", action="store_true",
                   help="print result.json alone on stdout (no table)")
    p.set_defaults(func=_lazy("run", "cmd_run"))

    p = sub.add_parser("stone", help="the scene's ballast stone: STL/OBJ mesh, shape "
                                     "measures and, unless --shape-only, its bonded particles")
    _add_scene_args(p)
    p.add_argument("-o", "--output", default=None, metavar="DIR",
                   help="output folder (default: runs/<scene name>_stone)")
    p.add_argument("--shape-only", action="store_true",
                   help="the polyhedron alone, at stone.size (no packing)")
    p.add_argument("--json", action="store_true", help="print the measures as JSON")
    p.set_defaults(func=_lazy("stone"))

    _add_many_run_parsers(sub)
    _add_analysis_parsers(sub)

    p = sub.add_parser("info", help="statistics of a specimen file",
                       description=INFO_HELP, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("file", help="specimen .npz")
    p.add_argument("--json", action="store_true", help="print a JSON object")
    p.set_defaults(func=_lazy("inspect", "cmd_info"))

    p = sub.add_parser("scene", help="validate a scene and print it resolved, or --doc")
    p.add_argument("scene", nargs="?", help="scene file")
    p.add_argument("--set", dest="overrides", action="append", default=[])
    p.add_argument("--doc", action="store_true",
                   help="document every scene key, the material presets and the test kinds")
    p.set_defaults(func=_lazy("inspect", "cmd_scene"))

    p = sub.add_parser("materials", help="the material presets a scene can name, with sources")
    p.set_defaults(func=_lazy("inspect", "cmd_materials"))

    p = sub.add_parser("finish", help="write result.json of a run directory an engine ran by "
                                      "hand (python3 driver.py)")
    p.add_argument("run_dir", type=Path)
    p.set_defaults(func=_lazy("run", "cmd_finish"))

    p = sub.add_parser("engines", help="each engine: available here, its version, or why not")
    p.add_argument("--json", action="store_true", help="print the table as JSON")
    p.set_defaults(func=_lazy("inspect", "cmd_engines"))
    return parser


def main(argv=None):
    listen_to_ctrl_c()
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
    except (KeyboardInterrupt, Exception) as exc:
        intr = interrupt_of(exc)
        if intr is None:
            raise
        print("geodem: interrupted; files written so far are kept", file=sys.stderr)
        return interrupt_code(intr)


if __name__ == "__main__":
    sys.exit(main())
