"""The LIGGGHTS engine: a deck, its data and a driver that runs it through LIGGGHTS' library.

Recipe, machine, directory (DESIGN.md):

- ``write`` puts the inputs of docs/run_directory.md in the run directory,
  then what LIGGGHTS reads (:mod:`geodem.engines.liggghts_deck`: data.lmp,
  properties.in, the plates' STL files, deck.in rendered from
  ``templates/liggghts/`` and ``liggghts_inputs/``; plain.in, the deck of a
  whole run without the driver) and the driver: ``driver.py``,
  ``geodem_liggghts.py`` and ``liggghts_lib.py`` from ``liggghts_inputs/``
  and the shared runtime (``geodem_runtime/``). ``liggghts.json`` holds the
  driver's settings (:class:`~geodem.runtime.contract.LiggghtsRun`).
- ``profile`` finds ``libliggghts.so.3`` (and ``mpirun`` for ``ranks > 1``).
- ``execute`` starts ``python driver.py`` (``mpirun -np N python driver.py``
  for ``ranks = N``) with this interpreter: no shell. LIGGGHTS' own screen
  output (unbuffered in the driver, so that an abort loses no ERROR line) is
  read from a pipe into ``log.txt``, without the few lines every chunk's
  ``run`` prints. Afterwards the driver's snapshots become VTK files
  (meshio). The host computes ``result.json`` with the same code as for
  every engine.
"""
import ctypes.util
import dataclasses
import os
import re
import shutil
import sys
from pathlib import Path

from ..errors import EngineNotFound, GeodemError, ParseError
from ..runtime import contract
from ..runtime.laws import bodies_meet
from ..runtime.loop import load_specimen
from . import external, liggghts_deck, liggghts_rules, netns, rundir
from .liggghts_rules import unsupported, unsupported_settings
from .interface import Engine, Profile

INSTALL_HINT = "install it with `apt-get update && apt-get install -y liggghts`"
SCRIPTS = ("geodem_liggghts.py", "liggghts_lib.py")
#: geodem/engines/liggghts_rules.py, as the driver imports it beside itself.
RULES = Path(liggghts_rules.__file__).name
LIBRARY = "libliggghts.so.3"
#: The driver's settings unless a caller gives others (``liggghts.json``).
#: chunk_steps: the driver checks bonds every chunk_steps steps (docs/liggghts_engine.md).
DEFAULTS = contract.LiggghtsRun(schema=contract.SCHEMA_VERSION, chunk_steps=20,
                                stiffness_tolerance=0.005, purge_steps=200, ranks=1)
#: Lines LIGGGHTS prints for every chunk's ``run`` and ``delete_bonds``: not kept in log.txt.
CHATTER = re.compile(r"^(\s*Step\s*(Atoms)?\s*$|\s*\d+(\s+\d+)?\s*$|Loop time of |Setting up run"
                     r"|Memory usage per processor|System init for delete_bonds|Deleting bonds"
                     r"|\s+\d+ total (bonds|angles|dihedrals|impropers)|\s*$)")


def find_library():
    """Path of ``libliggghts.so.3``; :class:`EngineNotFound` with the install hint."""
    path = os.environ.get("GEODEM_LIGGGHTS_LIB")
    if path:
        if not Path(path).exists():
            raise EngineNotFound(f"GEODEM_LIGGGHTS_LIB={path} does not exist")
        return path
    for d in ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib",
              "/usr/local/lib"):
        if (Path(d) / LIBRARY).exists():
            return str(Path(d) / LIBRARY)
    if ctypes.util.find_library("liggghts"):
        return ctypes.util.find_library("liggghts")
    raise EngineNotFound(f"LIGGGHTS' library {LIBRARY} not found; {INSTALL_HINT}")


def liggghts_version():
    """Debian's version of the LIGGGHTS library, or "unknown"."""
    return external.dpkg_version("libliggghts3")


def check_ranks(ranks):
    """GeodemError where ``ranks`` exceeds this machine's cores.

    geodem starts mpirun on this machine alone (no hostfile), where ranks
    beyond its cores only take turns on them.
    """
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    if ranks > cores:
        raise GeodemError(f"--mpi {ranks} (liggghts.ranks): this machine has {cores} cores, and "
                          "geodem runs mpirun on this machine only; use at most "
                          f"{cores}, or write the run directory (--write-only) and start "
                          "driver.py with your own mpirun and hostfile")


def command(run_dir, ranks=1):
    """argv of the driver process (``mpirun`` for ``ranks > 1``)."""
    argv = [sys.executable, str(Path(run_dir) / "driver.py")]
    if ranks == 1:
        return argv
    check_ranks(ranks)
    mpirun = shutil.which("mpirun")
    if mpirun is None:
        raise EngineNotFound("--mpi needs mpirun (Open MPI); install it with "
                             "`apt-get install -y openmpi-bin`")
    extra = ["--allow-run-as-root"] if hasattr(os, "geteuid") and os.geteuid() == 0 else []
    launch = [mpirun, "-np", str(ranks), "--oversubscribe", "--bind-to", "none"] + extra + argv
    # mpirun's PMIx server listens on every interface, whatever its settings: a private
    # network namespace is the one way to keep it off the network (engines/netns.py).
    return netns.isolated(launch) if netns.available() else launch


#: Open MPI's settings for the driver and its ranks: shared memory between the
#: ranks of this machine, and what must use TCP (the runtime's out-of-band
#: channel, a TCP transport if ever picked) bound to the loopback interface, so
#: that no process of a run listens on a network interface (by default the
#: driver listened on 0.0.0.0:1024 and orted on ephemeral ports of every
#: interface, with or without --mpi).
MPI_LOOPBACK_ONLY = {
    "OMPI_MCA_btl": "self,vader",
    "OMPI_MCA_btl_tcp_if_include": "lo",
    "OMPI_MCA_oob_tcp_if_include": "lo",
    "OMPI_MCA_btl_vader_single_copy_mechanism": "none",
}
#: One process (no --mpi): the library's MPI_Init starts no orted (Open MPI's
#: singleton otherwise forks one, listening on every interface).
MPI_SINGLETON = {"OMPI_MCA_ess_singleton_isolated": "1"}


def _env(ranks=1):
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    env["OMP_NUM_THREADS"] = "1"
    env["PYTHONDONTWRITEBYTECODE"] = "1"
    env["PYTHONUNBUFFERED"] = "1"
    env.update(MPI_LOOPBACK_ONLY)
    if ranks == 1:
        env.update(MPI_SINGLETON)
    elif netns.available():
        env.update(netns.NAMESPACE_ENV)
    return env


class LiggghtsEngine(Engine):
    """LIGGGHTS-PUBLIC through its C library, driven from a Python process of its own."""

    name = "liggghts"

    def __init__(self, options=DEFAULTS):
        self.options = options

    def configured(self, **changes):
        """The engine with other driver settings (``ranks``, ``chunk_steps`` ...)."""
        opts = dataclasses.replace(self.options, **changes)
        opts.check("liggghts options")
        return LiggghtsEngine(opts)

    def profile(self):
        lib = find_library()
        if self.options.ranks > 1:
            command("", self.options.ranks)
        mpirun = shutil.which("mpirun")
        return Profile(self.name, liggghts_version(), sys.executable,
                       f"library {lib}; driver under this Python; --mpi: "
                       + (f"mpirun {mpirun}" if mpirun else "mpirun not found (apt-get install "
                                                              "-y openmpi-bin)"))

    def check_scene(self, scene, running=True):
        why = unsupported_settings(scene.material.friction, scene.solver.damping)
        if why:
            raise GeodemError(f"--engine liggghts: {why}")
        if running:                 # a run directory for a cluster may ask for more
            check_ranks(self.options.ranks)

    def write(self, specimen, loadcase, params, run_dir, scene_text=None):
        """Write a self-contained LIGGGHTS run directory; return its path.

        Raises GeodemError, before writing anything, for what LIGGGHTS cannot
        reproduce (:func:`geodem.engines.liggghts_rules.unsupported`).
        """
        why = unsupported(loadcase, params, bodies_meet(specimen.particles.body))
        if why:
            raise GeodemError(f"--engine liggghts: {why}")
        run_dir = rundir.write_inputs(specimen, loadcase, params, run_dir, scene_text)
        spec = load_specimen(str(run_dir))
        liggghts_deck.write_deck(run_dir, spec, loadcase, params, self.options)
        (run_dir / "driver.py").write_text(liggghts_deck.render("driver.py.j2"))
        external.install_driver(run_dir, "liggghts_inputs", SCRIPTS, liggghts_rules)
        return run_dir

    def execute(self, run_dir, progress=False, timeout=None, on_row=None):
        """Run ``python driver.py`` (under mpirun for ``ranks > 1``).

        Raises
        ------
        EngineNotFound
            LIGGGHTS' library (or mpirun) is missing.
        RunFailed
            LIGGGHTS or the driver exited with an error (LIGGGHTS' ERROR line
            is in the message's log tail) or ran past ``timeout`` seconds.
        UnstableRun
            The runtime found the run blown up (geodem.runtime.stability); no
            result.json is written.
        """
        run_dir = Path(run_dir).resolve()
        find_library()
        for name in ("driver.py", "deck.in", "data.lmp", "liggghts.json", RULES) + SCRIPTS:
            if not (run_dir / name).exists():
                raise ParseError(f"{run_dir}: no {name}; write the run directory with the "
                                 "LIGGGHTS engine first")
        try:
            ranks = contract.read(str(run_dir), "liggghts.json").ranks
        except contract.ParseError as exc:
            raise ParseError(str(exc)) from None
        argv = command(run_dir, ranks)
        if ranks > 1 and not netns.available():
            print(f"warning: {netns.fallback_warning()}", file=sys.stderr)
        external.run_driver(argv, run_dir, _env(ranks), timeout, "LIGGGHTS", drop=CHATTER)

ENGINE = LiggghtsEngine()
#: Module-level shortcut (scripts, tests): the engine's own method.
write = ENGINE.write


def available():
    """True when LIGGGHTS' library is found here (for tests that skip)."""
    return ENGINE.available()[0]
