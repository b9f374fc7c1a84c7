"""Where a command's outputs go: checked before any work, so a refused run leaves nothing."""
from pathlib import Path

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


def run_dir_arg(path, what):
    """:func:`writable_dir`, and refuse a folder that holds files but is no run directory.

    A run clears its folder of an earlier run's outputs, figures and VTK files
    (``*.png``, ``*.vtu``, ``*.stl``) and writes its own ``scene.toml``: in a
    folder of the user's own (``-o .`` beside the scene, ``-o ~/Desktop``)
    that would delete their files. A run directory is one that holds what
    every run writes first (``specimen.npz``, ``loadcase.json`` or
    ``params.json``); an empty or new folder is fine.
    """
    from ..engines.rundir import INPUT_FILES
    path = writable_dir(path, what)
    if path.is_dir() and any(path.iterdir()):
        markers = [n for n in INPUT_FILES if n != "scene.toml"]
        if not any((path / n).exists() for n in markers):
            raise GeodemError(f"{what}: {path} holds files but is no geodem run directory "
                              f"(none of {', '.join(markers)}); a run would delete its "
                              "*.png, *.vtu and *.stl files and write scene.toml there: "
                              "give a new or empty folder, or a run directory")
    return path


def output_dir(args, suffix):
    """The checked (:func:`writable_dir`) output folder of a many-run command: ``-o``, or
    ``runs/<scene stem><suffix>``."""
    return writable_dir(Path(args.output) if args.output
                        else Path("runs") / (Path(args.scene).stem + suffix), "-o")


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
