"""Where a command's outputs go: checked before any work, so a refused run leaves nothing."""
from pathlib import Path

from ..engines.rundir import RUN_MARKER
from ..errors import GeodemError


def writable_dir(path, what):
    """Check, before any work, that files can be written in folder ``path``.

    The folder is not created here (a refused run leaves nothing behind); a
    probe file is written in it or in its nearest existing parent, so that
    permissions and a read-only file system show up now rather than after a
    long packing.
    """
    import tempfile
    path = Path(path)
    if path.exists() and not path.is_dir():
        raise GeodemError(f"{what}: {path} is a file, not a folder")
    probe = path
    while not probe.exists():
        probe = probe.parent
    if not probe.is_dir():
        raise GeodemError(f"{what}: cannot create {path}: {probe} is a file")
    try:
        with tempfile.TemporaryFile(dir=probe):
            pass
    except OSError as exc:
        raise GeodemError(f"{what}: cannot write in {probe}: {exc.strerror or exc}") from None
    return path


#: Written first into a study's output folder (as :data:`RUN_MARKER` into a run
#: directory): only a folder that holds it, or is new or empty, is geodem's to write.
STUDY_MARKER = ".geodem-study"


def _claimable(path, marker, legacy):
    """Whether geodem may write into (and clear files of) folder ``path``: new, empty, marked
    by ``marker``, or holding one of the ``legacy`` files an older geodem wrote first."""
    path = Path(path)
    if not path.is_dir() or not any(path.iterdir()):
        return True
    return (path / marker).exists() or any((path / n).is_file() for n in legacy)


def claim(path, marker=RUN_MARKER):
    """Make ``path`` and mark it geodem's (before anything else is written there)."""
    path = Path(path)
    path.mkdir(parents=True, exist_ok=True)
    (path / marker).touch()
    return path


def check_run_dir(path, what):
    """Refuse a folder that holds files but is no run directory of geodem's.

    A run clears its folder of an earlier run's outputs, figures and VTK files
    (``*.png``, ``*.vtu``, ``*.stl``) and writes its own ``scene.toml`` and
    ``specimen.npz``: in a folder of the user's own (``-o .`` beside the scene,
    ``-o ~/Desktop``, a folder with a packing copied in as ``specimen.npz``) that
    would delete their files. A run directory holds :data:`RUN_MARKER` (or, from
    an older geodem, the contract's ``loadcase.json`` / ``params.json``, or a
    batch job's ``job.json``).
    """
    if not _claimable(path, RUN_MARKER, ("loadcase.json", "params.json", "job.json")):
        raise GeodemError(f"{what}: {path} holds files but is no geodem run directory (no "
                          f"{RUN_MARKER}); a run would delete its *.png, *.vtu and *.stl "
                          "files and overwrite specimen.npz and scene.toml there: give a "
                          "new or empty folder, or a run directory")
    return Path(path)


def run_dir_arg(path, what):
    """:func:`writable_dir` and :func:`check_run_dir`, before any work."""
    return check_run_dir(writable_dir(path, what), what)


def output_dir(args, suffix):
    """The checked (:func:`writable_dir`) output folder of a many-run command: ``-o``, or
    ``runs/<scene stem><suffix>``; a folder of the user's own is refused, as a run's is
    (a study writes summary.csv and its tables there)."""
    path = writable_dir(Path(args.output) if args.output
                        else Path("runs") / (Path(args.scene).stem + suffix), "-o")
    # an older geodem's study folder: its batch table, or job folders with job.json
    legacy = ("series_table.csv", "envelope_table.csv", "stones_table.csv")
    if not (_claimable(path, STUDY_MARKER, legacy) or any(path.glob("*/job.json"))):
        raise GeodemError(f"-o: {path} holds files but is no geodem study folder (no "
                          f"{STUDY_MARKER}); a study would overwrite summary.csv and its "
                          "tables there: give a new or empty folder, or a study's folder")
    return path


def writable_file(path, what, suffix):
    """Check that ``path`` names a file (not a folder) with ``suffix`` in a writable folder."""
    path = Path(path)
    if path.is_dir():
        raise GeodemError(f"{what}: {path} is a folder; name the {suffix} file to write, "
                          f"e.g. {path / ('packing' + suffix)}")
    if path.suffix != suffix:
        raise GeodemError(f"{what}: {path} must end in {suffix}")
    writable_dir(path.parent, what)
    return path
