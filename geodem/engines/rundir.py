"""A run directory's files on the host (docs/run_directory.md): the inputs every engine
reads, the status its runtime writes last, and the JSON helpers.

Inputs are written by :func:`write_inputs` (``specimen.npz``, the typed
``loadcase.json`` / ``params.json`` of :mod:`geodem.runtime.contract` and
``scene.toml``); every engine's runtime then writes the same outputs through
:mod:`geodem.runtime.loop` (history.csv, breaks.csv, final_state.npz,
status.json). Reading them back and judging them is :mod:`geodem.analysis.results`.
Nothing here knows an engine.
"""
import json
import math
import os
from pathlib import Path
from typing import NamedTuple

import numpy as np

from ..errors import ParseError
from ..runtime import contract, signals
from ..runtime.loop import (CONFINEMENT_FILE, FINAL_STATE, PEAK_STATE, PLATES_FILE,
                            SNAPSHOT_PREFIX)

HISTORY_COLUMNS = signals.HISTORY_COLUMNS
BREAKS_COLUMNS = signals.BREAKS_COLUMNS
#: Written first into every run directory: only a folder that holds it (or is new or
#: empty) is geodem's to clear (geodem.workflows.paths.check_run_dir).
RUN_MARKER = ".geodem-run"
INPUT_FILES = ("scene.toml", "specimen.npz", "loadcase.json", "params.json")
OUTPUT_FILES = ("history.csv", "breaks.csv", "result.json", FINAL_STATE, PEAK_STATE, PLATES_FILE,
                CONFINEMENT_FILE,
                "log.txt", contract.STATUS_FILE)


class BedFiles(NamedTuple):
    """The names of the bed's files: its tables (geodem.analysis.bed, computed with
    result.json), figures and VTK files (geodem.report.bed)."""
    history: str = "bed_history.csv"
    stones: str = "stones.csv"
    fragments: str = "fragments.csv"
    grading: str = "grading.csv"
    cycles: str = "cycles.csv"
    force_chains: str = "force_chains.csv"
    settlement_figure: str = "settlement.png"
    grading_figure: str = "grading.png"
    broken_bonds_figure: str = "broken_bonds.png"
    force_chains_figure: str = "force_chains.png"
    initial_vtk: str = "bed_initial.vtu"
    final_vtk: str = "bed_final.vtu"
    force_chains_vtk: str = "force_chains_final.vtu"


BED = BedFiles()
BED_TABLES = (BED.history, BED.stones, BED.fragments, BED.grading, BED.cycles,
              BED.force_chains)
#: The figures a run writes (workflows/run.py, report/), and the patterns of its VTK,
#: stone and snapshot files: what a rerun clears. A user's own files beside them (a
#: plot, an export) are not geodem's to delete.
FIGURES = ("stress_strain.png", "failure.png", "contact_areas.png", "stone.png",
           "lateral_strain.png", "compare_stress_strain.png", BED.settlement_figure,
           BED.grading_figure, BED.broken_bonds_figure, BED.force_chains_figure)
WRITTEN_PATTERNS = ("particles_*.vtu", "bonds_*.vtu", "stone.stl", "stone.obj",
                    BED.initial_vtk, BED.final_vtk, BED.force_chains_vtk,
                    SNAPSHOT_PREFIX + "*.npz") + BED_TABLES


def _json_default(o):
    if isinstance(o, (np.integer,)):
        return int(o)
    if isinstance(o, (np.floating,)):
        return float(o) if math.isfinite(o) else None
    if isinstance(o, np.ndarray):
        return o.tolist()
    if isinstance(o, Path):
        return str(o)
    raise TypeError(f"not JSON-serialisable: {type(o).__name__}")


def write_json(path, data):
    """Write JSON atomically (temporary file + rename)."""
    path = Path(path)
    tmp = path.with_name(path.name + ".part")
    with open(tmp, "w") as fh:
        json.dump(data, fh, indent=2, default=_json_default)
        fh.write("\n")
    os.replace(tmp, path)


def read_json(path):
    try:
        with open(path) as fh:
            return json.load(fh)
    except FileNotFoundError:
        raise ParseError(f"{path}: missing") from None
    except json.JSONDecodeError as exc:
        raise ParseError(f"{path}: not valid JSON ({exc})") from None


def contract_read(call, *args):
    """Run a contract read, raising geodem's ParseError (the runtime has its own class)."""
    try:
        return call(*args)
    except contract.ParseError as exc:
        raise ParseError(str(exc)) from None


def clear_old_outputs(run_dir):
    """Remove what an earlier run left in ``run_dir``: its outputs, figures, VTK and scene.toml.

    ``specimen.npz`` stays: it is a cache keyed by how it was built
    (:func:`geodem.workflows.run.get_specimen`), not a result. Called when a run
    writes its inputs, after its scene, specimen and load case were accepted: a
    refused run leaves the earlier run's results as they were.
    """
    run_dir = Path(run_dir)
    for name in OUTPUT_FILES + FIGURES + ("scene.toml",):
        (run_dir / name).unlink(missing_ok=True)
    for old in [f for pattern in WRITTEN_PATTERNS for f in run_dir.glob(pattern)]:
        old.unlink()


def write_inputs(specimen, loadcase, params, run_dir, scene_text=None):
    """Write the input files of a run directory and clear old outputs.

    Old outputs are removed so that a re-used directory never mixes a new
    specimen with an old history or a stale result.json.
    """
    if not isinstance(loadcase, contract.LoadCase) or not isinstance(params, contract.Params):
        raise TypeError("write_inputs takes a contract.LoadCase and a contract.Params")
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / RUN_MARKER).touch()
    clear_old_outputs(run_dir)
    if scene_text is not None:
        (run_dir / "scene.toml").write_text(scene_text)
    tmp = run_dir / "specimen.part.npz"
    specimen.save(tmp)
    os.replace(tmp, run_dir / "specimen.npz")
    contract.write(str(run_dir), loadcase, params)
    return run_dir


def read_status(run_dir):
    """The RunStatus of status.json; ParseError when the engine has not finished."""
    path = Path(run_dir) / contract.STATUS_FILE
    if not Path(run_dir).is_dir():
        raise ParseError(f"{run_dir}: no such directory")
    if not path.exists():
        raise ParseError(f"{run_dir}: no {contract.STATUS_FILE}: the engine did not finish "
                         "(interrupted, refused its input or unstable: see log.txt)")
    return contract_read(contract.read, str(run_dir), contract.STATUS_FILE)
