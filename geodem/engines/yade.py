"""The YADE engine: a run directory that YADE alone can run.

Recipe, machine, directory (see DESIGN.md):

- ``write`` puts the inputs of docs/run_directory.md in the run directory
  (via :func:`geodem.engines.base.write_inputs`), renders ``driver.py`` from
  ``templates/yade/driver.py.j2``, copies the YADE backend
  ``yade_scripts/geodem_yade.py`` and the shared runtime
  (:mod:`geodem.runtime`, as the package ``geodem_runtime/``). The driver
  holds no scene value: the runtime reads the JSON/npz data through the
  typed contract, so text in a scene can never run as code.
- ``profile`` finds YADE on this machine: Debian's ``python3``, the folder
  of YADE's Python modules (``dpkg -L libyade``) and its version.
- ``execute`` starts ``python3 driver.py`` with YADE imported as a module --
  no shell, and no ``yade`` executable, whose TCP prompt and XMLRPC server
  listen on every interface. The runtime writes the same outputs as every
  engine's; the host then computes ``result.json`` with the same code
  (:func:`geodem.workflows.execute.run_written`).
"""
import os
import shutil
import subprocess
from dataclasses import dataclass
from pathlib import Path

from .. import __version__
from ..errors import EngineNotFound, GeodemError, ParseError
from ..runtime.laws import bodies_meet
from . import external, rundir, yade_rules
from .interface import Engine, Profile

INSTALL_HINT = "install it with `apt-get update && apt-get install -y yade`"
#: The YADE backend, copied beside driver.py.
RUNTIME_FILES = ("geodem_yade.py", "geodem_yade_platens.py")
#: geodem/engines/yade_rules.py, as the driver imports it beside itself.
RULES = Path(yade_rules.__file__).name
RUNTIME_PACKAGE = external.RUNTIME_PACKAGE


@dataclass(frozen=True)
class YadeSetup:
    """Where YADE lives on this machine."""
    python: str          # Debian's interpreter, the one YADE was built for
    yade_py: str         # folder holding YADE's ``yade`` package

    def env(self):
        """Environment of a YADE process: one thread (2-core machines), YADE on the path."""
        env = {k: v for k, v in os.environ.items()
               if k not in ("PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
        env["PYTHONPATH"] = self.yade_py
        env["OMP_NUM_THREADS"] = os.environ.get("GEODEM_YADE_THREADS", "1")
        env["PYTHONDONTWRITEBYTECODE"] = "1"
        return env


def find_yade():
    """Find YADE; raise :class:`EngineNotFound` with the install hint.

    ``GEODEM_YADE_PY`` (folder of the ``yade`` package) and
    ``GEODEM_YADE_PYTHON`` (interpreter) override the search.
    """
    python = os.environ.get("GEODEM_YADE_PYTHON", "/usr/bin/python3")
    yade_py = os.environ.get("GEODEM_YADE_PY")
    if not yade_py:
        dpkg = shutil.which("dpkg")
        if dpkg is None:
            raise EngineNotFound(f"YADE not found (no dpkg to locate libyade); {INSTALL_HINT}")
        proc = subprocess.run([dpkg, "-L", "libyade"], capture_output=True, text=True)
        if proc.returncode != 0:
            raise EngineNotFound(f"YADE is not installed (package libyade); {INSTALL_HINT}")
        hits = [ln.strip() for ln in proc.stdout.splitlines()
                if ln.strip().endswith("yade-double/py")]
        if not hits:
            raise EngineNotFound(f"libyade has no yade-double/py folder; {INSTALL_HINT}")
        yade_py = hits[0]
    if not (Path(yade_py) / "yade").is_dir():
        raise EngineNotFound(f"{yade_py} holds no yade package; {INSTALL_HINT}")
    if not Path(python).exists():
        raise EngineNotFound(f"{python} (the system Python YADE needs) is missing; "
                             f"{INSTALL_HINT}")
    return YadeSetup(python, yade_py)


def yade_version():
    """Debian's version of libyade, or "unknown" (YADE found by GEODEM_YADE_PY)."""
    return external.dpkg_version("libyade")


def render_driver():
    """Text of ``driver.py``. Its only variable is geodem's version, JSON-quoted."""
    return external.render("yade", "driver.py.j2", geodem_version=__version__)


def render_batch_driver():
    """``yade_batch_driver.py``: runs the run directory of one row of a yade-batch table."""
    return external.render("yade", "batch_driver.py.j2", geodem_version=__version__)


def command(run_dir, setup=None):
    """argv of the YADE process (for the README and tests)."""
    setup = setup or find_yade()
    return [setup.python, str(Path(run_dir) / "driver.py")]


class YadeEngine(Engine):
    """YADE, as Debian packages it, driven through its Python modules in a subprocess."""

    name = "yade"

    def profile(self):
        setup = find_yade()
        return Profile(self.name, yade_version(), setup.python,
                       f"YADE modules in {setup.yade_py}")

    def check_scene(self, scene, running=True):
        why = yade_rules.unsupported_settings(scene.material.friction, scene.solver.damping)
        if why:
            raise GeodemError(f"--engine yade: {why}")
        if scene.specimen.shape == "bed":
            why = yade_rules.unsupported_bed(scene.bed.container, scene.test.kind,
                                             scene.test.platen_friction)
            if why:
                raise GeodemError(f"--engine yade: {why}")

    def write(self, specimen, loadcase, params, run_dir, scene_text=None):
        """Write a self-contained YADE run directory; return its path.

        Raises GeodemError, before writing anything, for what YADE cannot
        reproduce (:func:`geodem.engines.yade_rules.unsupported`).
        """
        why = yade_rules.unsupported(params, loadcase,
                                     bodies_meet(specimen.particles.body))
        if why:
            raise GeodemError(f"--engine yade: {why}")
        run_dir = rundir.write_inputs(specimen, loadcase, params, run_dir, scene_text)
        (run_dir / "driver.py").write_text(render_driver())
        external.install_driver(run_dir, "yade_scripts", RUNTIME_FILES, yade_rules)
        return run_dir

    def execute(self, run_dir, progress=False, timeout=None, on_row=None):
        """Run ``python3 driver.py`` (``progress``/``on_row``: YADE's rows are in log.txt).

        Raises
        ------
        EngineNotFound
            YADE is not installed.
        RunFailed
            YADE exited with an error or ran past ``timeout`` seconds.
        UnstableRun
            The runtime found the run blown up (geodem.runtime.stability: non-finite
            values or a particle moving more than a tenth of its radius per step);
            no result.json is written.
        """
        run_dir = Path(run_dir).resolve()
        setup = find_yade()
        for name in ("driver.py", RULES) + RUNTIME_FILES + (f"{RUNTIME_PACKAGE}/loop.py",):
            if not (run_dir / name).exists():
                raise ParseError(f"{run_dir}: no {name}; write the run directory with the "
                                 "YADE engine first")
        external.run_driver(command(run_dir, setup), run_dir, setup.env(), timeout, "YADE",
                            hint=INSTALL_HINT)

ENGINE = YadeEngine()
#: Module-level shortcuts (scripts, tests): the engine's own methods.
write = ENGINE.write


def available():
    """True when YADE is found here (for tests that skip)."""
    return ENGINE.available()[0]
