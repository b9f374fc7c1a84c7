"""Run an engine on a run directory and evaluate it: the one way every engine is run.

write -> execute -> read (the engine, :mod:`geodem.engines.interface`) ->
finish (the metrics and result.json, :mod:`geodem.analysis.results`).
"""
from pathlib import Path

from ..analysis import results
from ..engines import rundir
from ..errors import ParseError
from ..report.vtk import convert_snapshots


def read_result(engine, run_dir):
    """The :class:`~geodem.analysis.results.Result` of a run directory ``engine`` finished.

    Raises ParseError when status.json or result.json is missing (an
    unfinished run) or the recorded files are truncated: nothing
    half-parsed is returned.
    """
    run_dir = Path(run_dir)
    status = engine.read(run_dir)
    results.check_outputs(run_dir, status)
    res = results.parse_run_dir(run_dir)
    if not res.finished:
        raise ParseError(f"{run_dir}: no result.json (the run did not finish)")
    if res.status.engine != engine.name:
        raise ParseError(f"{run_dir}: run by the {res.status.engine} engine, not "
                         f"{engine.name}")
    return res


def run_written(engine, run_dir, progress=False, timeout=None, before_result=None,
                on_row=None, vtk=True):
    """execute -> read -> VTK -> finish on a written run directory; return its Result.

    ``vtk``: turn the run's snapshots and final state into VTK files (the
    same for every engine, :func:`geodem.report.vtk.convert_snapshots`).
    """
    engine.execute(run_dir, progress=progress, timeout=timeout, on_row=on_row)
    status = engine.read(run_dir)
    if vtk:
        convert_snapshots(run_dir)
    results.finish(run_dir, status, before_result)
    return results.parse_run_dir(run_dir)


def run_engine(engine, specimen, loadcase, params, run_dir, scene_text=None, progress=False,
               timeout=None, before_result=None, on_row=None):
    """write -> execute -> read -> finish: the one way every engine is run.

    Parameters
    ----------
    engine : Engine
    specimen : geodem.specimen.Specimen
    loadcase, params : contract.LoadCase, contract.Params
    run_dir : path
    before_result : callable(run_dir, metrics), optional
        Figures, drawn before result.json (the last file) is written.
    on_row : callable(row, loading_strain), optional
        In-process engines call it after each history row.

    Returns
    -------
    Result
    """
    run_dir = Path(engine.write(specimen, loadcase, params, run_dir, scene_text))
    return run_written(engine, run_dir, progress, timeout, before_result, on_row)


def finish_executed(run_dir, before_result=None):
    """result.json for a run directory an engine ran by hand (``python3 driver.py``).

    The engine is the one status.json names; returns the Result.
    """
    from ..engines import get_engine
    # An older geodem's run directory: say its schema, not "no status.json".
    rundir.contract_read(rundir.contract.read_inputs, str(run_dir))
    status = rundir.read_status(run_dir)
    engine = get_engine(status.engine)
    convert_snapshots(run_dir)
    results.finish(run_dir, status, before_result)
    return read_result(engine, run_dir)
