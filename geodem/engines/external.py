"""What the engines that run in a process of their own (YADE, LIGGGHTS) share on the host.

Their scripts and templates (``yade_scripts/``, ``liggghts_inputs/``,
``templates/``, ``liggghts_inputs/``) are found in the source tree or an
installed wheel (:func:`data_dir`), the shared runtime is copied into their
run directory as the package ``geodem_runtime/`` (:func:`copy_runtime`), and
what went wrong is read from the tail of ``log.txt`` (:func:`log_tail`,
:func:`unstable_step`).
"""
import shutil
import subprocess
from pathlib import Path

from ..errors import EngineNotFound

#: The shared runtime (geodem/runtime/) is copied as this package.
RUNTIME_PACKAGE = "geodem_runtime"
LOG_TAIL_LINES = 30


def data_dir(name):
    """A data folder of geodem (``templates`` ...): in the source tree, or inside a wheel."""
    here = Path(__file__).resolve().parent.parent
    for cand in (here.parent / name, here / "_data" / name):
        if cand.is_dir():
            return cand
    raise EngineNotFound(f"geodem's {name}/ folder is missing (broken installation)")


def dpkg_version(package):
    """Debian's version of ``package``, or "unknown" (no dpkg, or not installed by it)."""
    dpkg = shutil.which("dpkg-query")
    if dpkg is None:
        return "unknown"
    proc = subprocess.run([dpkg, "-W", "-f=${Version}", package], capture_output=True,
                          text=True)
    return proc.stdout.strip() if proc.returncode == 0 and proc.stdout.strip() else "unknown"


def copy_runtime(run_dir):
    """The shared runtime as the package ``geodem_runtime/`` of a run directory."""
    src = Path(__file__).resolve().parent.parent / "runtime"
    dst = Path(run_dir) / RUNTIME_PACKAGE
    shutil.rmtree(dst, ignore_errors=True)
    dst.mkdir()
    for f in sorted(src.glob("*.py")):
        shutil.copyfile(f, dst / f.name)


def copy_scripts(run_dir, folder, names):
    """Copy the engine's scripts ``names`` from geodem's ``folder`` into the run directory."""
    src = data_dir(folder)
    for name in names:
        shutil.copyfile(src / name, Path(run_dir) / name)


def log_tail(run_dir, lines=LOG_TAIL_LINES):
    """The last ``lines`` lines of the run directory's log.txt ("" without one)."""
    path = Path(run_dir) / "log.txt"
    if not path.exists():
        return ""
    text = path.read_text(errors="replace").splitlines()
    return "\n".join(text[-lines:])


def unstable_step(tail):
    """The step of a runtime's ``UNSTABLE step=N:`` line in ``tail`` (-1 without one)."""
    for ln in tail.splitlines():
        if "UNSTABLE step=" in ln:
            try:
                return int(ln.split("UNSTABLE step=")[1].split(":")[0])
            except ValueError:
                pass
    return -1


def render(folder, template, **values):
    """A template of ``templates/<folder>`` with undefined variables refused."""
    import jinja2
    env = jinja2.Environment(loader=jinja2.FileSystemLoader(str(data_dir("templates") / folder)),
                             undefined=jinja2.StrictUndefined, keep_trailing_newline=True,
                             autoescape=False)
    return env.get_template(template).render(**values)


def die_with_parent():
    """``preexec_fn`` of an engine's process: SIGTERM it when geodem dies (Linux).

    geodem stops its engine process on Ctrl-C and SIGTERM; this covers the
    deaths it cannot handle (SIGKILL, a crash), where the process would run
    on, re-parented to init, and write into the run directory unattended.
    """
    import ctypes
    import signal
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(1, int(signal.SIGTERM))      # PR_SET_PDEATHSIG
    except (OSError, AttributeError):
        pass                                    # not Linux: geodem's handlers only
