"""What the engines that run in a process of their own (YADE, LIGGGHTS) share on the host.

Their scripts and templates (``yade_scripts/``, ``liggghts_inputs/``,
``templates/``) are found in the source tree or an
installed wheel (:func:`data_dir`), the shared runtime is copied into their
run directory as the package ``geodem_runtime/`` (:func:`copy_runtime`), and
what went wrong is read from the tail of ``log.txt`` (:func:`log_tail`,
:func:`unstable_step`).
"""
import shutil
import subprocess
from pathlib import Path

from ..errors import EngineNotFound, RunFailed, UnstableRun
from ..runtime.loop import EXIT_INPUT, EXIT_UNSTABLE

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


def install_driver(run_dir, folder, scripts, rules):
    """Copy an engine's driver ``scripts`` (from geodem's ``folder``), its host-side
    ``rules`` module (the driver imports it beside itself, to refuse a run directory
    edited by hand by the checks the host made) and the shared runtime into ``run_dir``."""
    copy_scripts(run_dir, folder, scripts)
    shutil.copyfile(rules.__file__, Path(run_dir) / Path(rules.__file__).name)
    copy_runtime(run_dir)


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


def run_driver(argv, run_dir, env, timeout, label, hint="", drop=None):
    """Run an engine's driver process in ``run_dir`` and map its exit code: the one runner
    of every engine that runs in a process of its own.

    Its output goes to ``run_dir/log.txt`` line by line (lines matching
    ``drop``, a compiled regex, are left out), so a killed run keeps its log.
    No shell, no standard input; the process is SIGTERMed when geodem dies
    (:func:`die_with_parent`) and stopped on any exception here (Ctrl-C).

    Raises
    ------
    EngineNotFound
        ``argv[0]`` cannot be started (``hint`` says how to install it).
    RunFailed
        The driver ran past ``timeout`` seconds, refused its input
        (``EXIT_INPUT``) or failed otherwise; the message carries the log's tail.
    UnstableRun
        The runtime found the run blown up (``EXIT_UNSTABLE``): no result.
    """
    import threading
    run_dir = Path(run_dir)
    with open(run_dir / "log.txt", "w") as log:
        try:
            proc = subprocess.Popen(argv, cwd=run_dir, env=env, stdin=subprocess.DEVNULL,
                                    stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                                    text=True, errors="replace", preexec_fn=die_with_parent)
        except OSError as exc:
            raise EngineNotFound(f"cannot start {argv[0]}: {exc}" + (f"; {hint}" if hint else "")) \
                from None
        fired = []
        timer = None
        if timeout is not None:
            timer = threading.Timer(timeout, lambda: (fired.append(True), stop(proc)))
            timer.start()
        try:
            for line in proc.stdout:
                if drop is None or not drop.match(line):
                    log.write(line)
                    log.flush()
            proc.wait()
        except BaseException:
            stop(proc)
            raise
        finally:
            if timer is not None:
                timer.cancel()
    tail = log_tail(run_dir)
    if fired:
        raise RunFailed(f"{label} did not finish within {timeout} s", None, run_dir, tail)
    if proc.returncode == EXIT_UNSTABLE:
        raise UnstableRun(unstable_step(tail), f"{label} run in {run_dir} blew up (the "
                                               f"UNSTABLE line below says how)\n{tail}")
    if proc.returncode != 0:
        what = "rejected its input" if proc.returncode == EXIT_INPUT else "failed"
        raise RunFailed(f"the {label} driver {what}", proc.returncode, run_dir, tail)


def stop(proc):
    """End a driver: SIGTERM first, so that mpirun can take its ranks down, then SIGKILL."""
    proc.terminate()
    try:
        proc.wait(timeout=10)
    except subprocess.TimeoutExpired:
        proc.kill()
        proc.wait()
