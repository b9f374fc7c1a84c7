"""Fixtures and markers shared by every folder of tests (unit/, engines/, workflows/).

Test modules take what they share through fixtures from here (and from
engines/conftest.py); they import no other module of tests/.

Markers ``yade``, ``liggghts`` and ``mpirun`` skip a test where that engine
(or Open MPI's ``mpirun``) is not installed; mark such tests ``engine`` too.
"""
import os
import shutil
import subprocess
import sys
from functools import lru_cache
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

os.environ.setdefault("MPLBACKEND", "Agg")

#: marker -> (is it installed?, why a test is skipped where it is not)
NEEDS = {
    "yade": (lambda: __import__("geodem.engines.yade", fromlist=["available"]).available(),
             "YADE is not installed (apt-get install -y yade); libyade's yade-double/py was "
             "not found by dpkg -L"),
    "liggghts": (lambda: __import__("geodem.engines.liggghts", fromlist=["available"])
                 .available(),
                 "LIGGGHTS is not installed (apt-get install -y liggghts): libliggghts.so.3 "
                 "not found"),
    "mpirun": (lambda: shutil.which("mpirun") is not None,
               "mpirun (Open MPI) is not installed"),
}


def pytest_configure(config):
    for name, (_, why) in NEEDS.items():
        config.addinivalue_line("markers", f"{name}: needs {name}; skipped where {why}")


@lru_cache(maxsize=None)
def _installed(name):
    return bool(NEEDS[name][0]())


@pytest.hookimpl(tryfirst=True)
def pytest_runtest_setup(item):
    for name, (_, why) in NEEDS.items():
        if item.get_closest_marker(name) is not None and not _installed(name):
            pytest.skip(why)


@pytest.fixture(scope="session")
def repo_root():
    """The repository's root folder (where ``examples/``, ``docs/`` and ``geodem/`` are)."""
    return ROOT


@pytest.fixture(scope="session")
def examples_dir():
    """The repository's ``examples/`` folder."""
    return EXAMPLES


@pytest.fixture(scope="session")
def run_cli():
    """A function: run ``python -m geodem *args`` in a subprocess from the repository
    root; it returns the CompletedProcess (text output captured)."""
    def run(*args):
        return subprocess.run([sys.executable, "-m", "geodem", *map(str, args)],
                              capture_output=True, text=True, cwd=ROOT)
    return run


@pytest.fixture
def small_packing_scene():
    """A scene dict for a quick packing (a few hundred particles)."""
    return {
        "run": {"name": "small", "seed": 3},
        "material": {"preset": "granite", "youngs_modulus": "10 GPa"},
        "packing": {"n_particles": 300, "size": ["8 mm", "8 mm", "8 mm"],
                    "record_interval": 500, "max_steps": 200000},
    }


def _edited_example(name, edits):
    text = (EXAMPLES / f"{name}.toml").read_text()
    for a, b in edits:
        assert a in text, a
        text = text.replace(a, b)
    return text


@pytest.fixture(scope="session")
def edited_example():
    """A function ``(name, edits)``: the text of ``examples/<name>.toml`` with each
    ``(old, new)`` of ``edits`` replaced; each ``old`` must be there (an edited example
    would otherwise pass unshrunk)."""
    return _edited_example


def _small_rock_text():
    return _edited_example("granite_ucs", (
        ("n_particles = 1000", "n_particles = 150"),
        # the paper's raw granite: the faithful model stays tested, and these small
        # specimens' behaviour was measured with it
        ('preset = "granite_calibrated"', 'preset = "granite"'),
        ('size = ["10 mm", "10 mm", "20 mm"]', 'size = ["5 mm", "5 mm", "10 mm"]'),
        ("vtk_strains = [0.003, 0.006]", "vtk_strains = []"),
        ('accuracy = "balanced"', 'timestep_safety = 0.2'),
        ("[test]\n", '[test]\nstrain_rate = "50 1/s"\n'),
        # these tests want a result, not the post-peak curve
        ('stop = "max_strain"', 'stop = "stress_drop"')))


@pytest.fixture(scope="session")
def small_rock_text():
    """The granite UCS example shrunk to a few seconds per run (scene text)."""
    return _small_rock_text()


@pytest.fixture(scope="module")
def finished_small_run(tmp_path_factory, small_rock_text):
    """(scene file, run directory) of one finished run of the small rock (once per
    module): its specimen.npz is a source, its folder an earlier run's."""
    from geodem.cli.main import main
    d = tmp_path_factory.mktemp("finished")
    scene = d / "scene.toml"
    scene.write_text(small_rock_text)
    assert main(["run", str(scene), "-o", str(d / "run"), "--quiet"]) == 0
    return scene, d / "run"


@pytest.fixture
def small_rock_scene(tmp_path):
    """:func:`small_rock_text` as a scene file."""
    p = tmp_path / "scene.toml"
    p.write_text(_small_rock_text())
    return p


# A typed load case and Params of the run-directory contract (no specimen behind them),
# for the contract's own tests and those that read or compare contract objects.

def _contract_plate(name, z, nz, control="velocity"):
    from geodem.runtime import contract as C
    extra = dict(pressure_Pa=1e6, area_m2=1e-4, mass_kg=1e-3) if control == "pressure" \
        else dict(pressure_Pa=0.0, area_m2=0.0, mass_kg=0.0)
    return C.Plate(name=name, point=(0.0, 0.0, z), normal=(0.0, 0.0, nz),
                   velocity=(0.0, 0.0, -0.1 * (nz < 0)), stiffness_scale=1.0,
                   control=control, friction=0.0, seated=False, **extra)


@pytest.fixture(scope="session")
def contract_plate():
    """A function ``(name, z, nz, control="velocity")``: a contract Plate at height ``z``
    facing ``nz`` (+1 up, -1 down), moving down at 0.1 m/s where it faces down."""
    return _contract_plate


@pytest.fixture
def contract_loadcase():
    """A uniaxial LoadCase: two groups, one pressure plate, stress-drop stop."""
    from geodem.runtime import contract as C
    return C.LoadCase(
        schema=C.SCHEMA_VERSION, kind="uniaxial_compression", axis=2, sign=1.0,
        groups=(C.Group(name="bottom", particles=(0, 1, 2), velocity=(0.0, 0.0, 0.0)),
                C.Group(name="top", particles=(7, 8), velocity=(0.0, 0.0, -0.05))),
        plates=(_contract_plate("side", 0.0, 1.0, "pressure"),),
        measure=C.Measure(source="group", name="top", opposite="bottom", area_m2=4e-4,
                          length_m=0.04, lateral_axes=(0, 1)),
        signals=("axial_strain", "axial_strain_mid", "lateral_strain", "axial_force_N",
                 "axial_stress_Pa"),
        stop=C.Stop(rule="stress_drop", max_strain=0.01, drop_fraction=0.5,
                    min_strain_after_peak=5e-4, max_steps=1000, require_breaks=True),
        analysis=C.AnalysisSettings(modulus_window=(0.1, 0.5), crack_initiation_fraction=5e-3,
                                    dynamic_ratio=1e-2, quasi_static_limit=5e-4,
                                    vtk_strains=()),
        record_interval=100, settle_steps=0, strain_rate_per_s=10.0)


@pytest.fixture
def contract_params():
    """Params: granite-like material, local damping, progressive failure, every-step check."""
    from geodem.runtime import contract as C
    return C.Params(
        schema=C.SCHEMA_VERSION,
        material=C.Material(density=2650.0, youngs_modulus=3.5e11, friction=0.0),
        damping=C.Damping(kind="local", coefficient=0.7), timestep_s=1e-8,
        progressive=C.Progressive(alpha=1.5, b=4.0, variant="product", count="all"),
        break_check=C.BreakCheck(mode="every", interval=1, near_fraction=0.9,
                                 resolution="all"),
        broken_contact="surface",
        solver=C.SolverSettings(timestep_safety=0.2, skin=0.3, check_interval=100,
                                max_overlap=0.5, threads=0))


# -- processes of a run: the tests that watch a run's children and their sockets --------

def _descendants(pid):
    """PIDs of ``pid``'s descendant processes (Linux /proc)."""
    parent = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
            parent[int(stat.parent.name)] = int(fields[1])
        except (OSError, ValueError, IndexError):
            pass
    out, todo = set(), [pid]
    while todo:
        p = todo.pop()
        kids = [c for c, pp in parent.items() if pp == p]
        out.update(kids)
        todo.extend(kids)
    return out


def _listeners(pids):
    """(local address, pid) of the TCP listeners of ``pids`` (``ss -ltnpH``)."""
    import re
    out = subprocess.run(["ss", "-ltnpH"], capture_output=True, text=True).stdout
    return [(line.split()[3], int(p)) for line in out.splitlines()
            for p in re.findall(r"pid=(\d+)", line) if int(p) in pids]


@pytest.fixture(scope="session")
def descendants():
    """A function ``(pid)``: the PIDs of its descendant processes."""
    return _descendants


@pytest.fixture(scope="session")
def listeners():
    """A function ``(pids)``: (local address, pid) of their TCP listeners."""
    return _listeners
