"""What every engine shares on the host: the run directory of docs/run_directory.md.

Inputs are written by :func:`write_inputs` (``specimen.npz``, the typed
``loadcase.json`` / ``params.json`` of :mod:`geodem.runtime.contract` and
``scene.toml``); every engine's runtime then writes the same outputs through
:mod:`geodem.runtime.loop` (history.csv, breaks.csv, final_state.npz,
status.json). :func:`check_outputs` refuses a truncated run, :func:`finish`
computes the metrics from what was recorded and writes ``result.json`` last
(atomically), so a run directory without it is an unfinished run.
:func:`parse_run_dir` reads any of them back into a :class:`Result`.
Nothing here knows an engine.
"""
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParseError
from ..runtime import contract, laws, signals
from ..runtime.loop import CONFINEMENT_FILE, FINAL_STATE, PEAK_STATE, PLATES_FILE

HISTORY_COLUMNS = signals.HISTORY_COLUMNS
BREAKS_COLUMNS = signals.BREAKS_COLUMNS
INPUT_FILES = ("scene.toml", "specimen.npz", "loadcase.json", "params.json")
OUTPUT_FILES = ("history.csv", "breaks.csv", "result.json", FINAL_STATE, PEAK_STATE, PLATES_FILE,
                CONFINEMENT_FILE,
                "log.txt", contract.STATUS_FILE)


@dataclass
class Result:
    """A run directory read back: inputs, recorded outputs and metrics."""
    run_dir: Path
    loadcase: contract.LoadCase
    params: contract.Params
    history: "object"                # pandas DataFrame (history_columns(loadcase.signals))
    breaks: "object"                 # pandas DataFrame (BREAKS_COLUMNS)
    metrics: dict = None             # result.json, None for an unfinished run
    finished: bool = False
    status: contract.RunStatus = None   # status.json, None while the engine runs
    extra: dict = field(default_factory=dict)

    def specimen(self):
        from ..model import Specimen
        return Specimen.load(Path(self.run_dir) / "specimen.npz")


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


def _contract(call, *args):
    """Run a contract read, raising geodem's ParseError (the runtime has its own class)."""
    try:
        return call(*args)
    except contract.ParseError as exc:
        raise ParseError(str(exc)) from None


def clear_old_outputs(run_dir):
    """Remove what an earlier run left in ``run_dir``: its outputs, figures, VTK and scene.toml.

    ``specimen.npz`` stays: it is a cache keyed by how it was built
    (:func:`geodem.run_job.get_specimen`), not a result. Called before a
    run builds its specimen too, so that a run interrupted while packing
    does not leave the earlier run's result.json looking like its own.
    """
    run_dir = Path(run_dir)
    for name in OUTPUT_FILES + ("scene.toml",):
        (run_dir / name).unlink(missing_ok=True)
    for old in [f for pattern in ("*.vtu", "*.png", "*.stl") for f in run_dir.glob(pattern)]:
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
    clear_old_outputs(run_dir)
    if scene_text is not None:
        (run_dir / "scene.toml").write_text(scene_text)
    tmp = run_dir / "specimen.part.npz"
    specimen.save(tmp)
    os.replace(tmp, run_dir / "specimen.npz")
    contract.write(str(run_dir), loadcase, params)
    return run_dir


def read_inputs(run_dir):
    """(Specimen, LoadCase, Params) of a run directory."""
    from ..model import Specimen
    run_dir = Path(run_dir)
    if not (run_dir / "specimen.npz").exists():
        raise ParseError(f"{run_dir}: no specimen.npz (not a run directory?)")
    lc, params = _contract(contract.read_inputs, str(run_dir))
    return Specimen.load(run_dir / "specimen.npz"), lc, params


def read_status(run_dir):
    """The RunStatus of status.json; ParseError when the engine has not finished."""
    path = Path(run_dir) / contract.STATUS_FILE
    if not Path(run_dir).is_dir():
        raise ParseError(f"{run_dir}: no such directory")
    if not path.exists():
        raise ParseError(f"{run_dir}: no {contract.STATUS_FILE}: the engine did not finish "
                         "(interrupted, refused its input or unstable: see log.txt)")
    return _contract(contract.read, str(run_dir), contract.STATUS_FILE)


def _read_csv(path, columns):
    import pandas as pd
    if not Path(path).exists():
        return pd.DataFrame(columns=columns)
    try:
        df = pd.read_csv(path)
    except pd.errors.EmptyDataError:
        return pd.DataFrame(columns=columns)
    missing = [c for c in columns if c not in df.columns]
    if missing:
        raise ParseError(f"{path}: missing columns {missing}")
    return df


def parse_run_dir(run_dir):
    """Read a run directory (finished or not) into a :class:`Result`."""
    run_dir = Path(run_dir)
    if not (run_dir / "loadcase.json").is_file():
        raise ParseError(f"{run_dir}: not a run directory (no loadcase.json)")
    lc, params = _contract(contract.read_inputs, str(run_dir))
    history = _read_csv(run_dir / "history.csv", signals.history_columns(lc.signals))
    breaks = _read_csv(run_dir / "breaks.csv", BREAKS_COLUMNS)
    metrics = None
    if (run_dir / "result.json").exists():
        metrics = read_json(run_dir / "result.json")
    status = read_status(run_dir) if (run_dir / contract.STATUS_FILE).exists() else None
    return Result(run_dir, lc, params, history, breaks, metrics, metrics is not None, status)


def check_outputs(run_dir, status):
    """Raise ParseError unless history.csv and breaks.csv are whole and agree with ``status``."""
    import pandas as pd
    res = parse_run_dir(run_dir)
    h, b = res.history, res.breaks
    if len(h) == 0:
        raise ParseError(f"{run_dir}/history.csv: no rows")
    num = h.apply(pd.to_numeric, errors="coerce")
    if not np.isfinite(num.to_numpy(dtype=float)).all():
        raise ParseError(f"{run_dir}/history.csv: truncated or non-numeric rows")
    if int(h["step"].iloc[-1]) != status.steps:
        raise ParseError(f"{run_dir}/history.csv ends at step {int(h['step'].iloc[-1])}, "
                         f"the run at step {status.steps} (truncated)")
    if b[["step", "bond", "i", "j"]].isna().any().any() or not b["mode"].isin(
            ["tension", "compression"]).all():
        raise ParseError(f"{run_dir}/breaks.csv: truncated or malformed rows")
    for mode in ("tension", "compression"):
        n_log = int((b["mode"] == mode).sum())
        n_hist = int(h[f"bonds_broken_{mode}"].iloc[-1])
        if n_log != n_hist or n_log != getattr(status, f"bonds_broken_{mode}"):
            raise ParseError(f"{run_dir}: {n_log} {mode} breaks in breaks.csv, {n_hist} in "
                             "history.csv (truncated output)")


def compute_metrics(run_dir, status, extra=None):
    """Metrics of a run directory from its recorded history, specimen and ``status``.

    ``extra`` (e.g. the host's wall time) is merged in last.
    """
    from ..analysis.failure import run_failure_measures
    from ..analysis.stress_strain import (STATUS_CONFINEMENT_NOT_REACHED, Analysis,
                                          empty_metrics, stress_strain_metrics)
    from ..construct.bonding import bond_statistics
    from ..loadcases.common import loading_frame
    res = parse_run_dir(run_dir)
    lc = res.loadcase
    sp = res.specimen()
    ms = lc.measure
    if status.stop_reason == "confinement_not_reached":
        m = empty_metrics(STATUS_CONFINEMENT_NOT_REACHED)
    else:
        m = stress_strain_metrics(res.history, lc.kind, Analysis.from_loadcase(lc),
                                  int(sp.bonds.breakable.sum()), ms.area_m2 * ms.length_m)
    st = bond_statistics(sp.bonds, len(sp.particles), sp.particles.cluster)
    m.update({k: st[k] for k in ("n_particles", "n_bonds", "mean_bond_coordination",
                                 "n_breakable_bonds", "n_cluster_bonds", "n_clusters",
                                 "free_fraction")})
    m["rest_length"] = sp.info.get("rest_length")
    m["specimen"] = {k: sp.info[k] for k in ("reused", "source", "build_key") if k in sp.info}
    m["specimen"]["fingerprint"] = sp.fingerprint()
    m["warnings"] = list(sp.info.get("warnings", [])) + m["warnings"]
    try:   # how it failed (geodem/analysis/failure.py); None values where it did not
        m["failure"] = run_failure_measures(res, sp, m)
    except Exception as exc:  # noqa: BLE001 - a measure's bug must not cost the result
        m["failure"] = None
        m["warnings"].append(f"failure measures not computed ({type(exc).__name__}: {exc})")
    m["kind"] = lc.kind
    m["loading_frame"] = loading_frame(lc)
    if lc.kind == "uniaxial_compression" and not lc.groups and m["youngs_modulus_Pa"]:
        mid = m["youngs_modulus_mid_Pa"]
        m["warnings"].append(
            f"E = {m['youngs_modulus_Pa'] / 1e9:.3g} GPa is read between the platens: it "
            "includes the compliance of the platen contacts and of the ends' seating"
            + ("" if mid is None else f" (the middle third's own modulus: {mid / 1e9:.3g} GPa)"))
    m.update({"engine": status.engine, "wall_time_s": status.wall_time_s,
              "stop_reason": status.stop_reason, "timestep_s": status.timestep_s,
              "steps": status.steps, "break_checks": status.break_checks,
              "mean_bond_coordination": 2.0 * status.n_bonds / max(status.n_particles, 1)})
    m.update(extra or {})
    return m


def finish(run_dir, status, before_result=None, extra=None):
    """Check the outputs, compute the metrics and write ``result.json`` -- the last file.

    Parameters
    ----------
    status : contract.RunStatus
        What the engine reported (status.json).
    before_result : callable(run_dir, metrics), optional
        Called first (e.g. to draw figures), so that result.json really is last.
    """
    check_outputs(run_dir, status)
    m = compute_metrics(run_dir, status, extra)
    if before_result is not None:
        before_result(Path(run_dir), m)
    write_json(Path(run_dir) / "result.json", m)
    return m


def stable_timestep(specimen, youngs_modulus, platen_scale=0.0, safety=0.2):
    """``safety * min sqrt(m / k)`` over particles, k their stiffest possible link.

    The reference solver's rule (:func:`geodem.runtime.laws.stiffest_links`),
    so that every engine is given the same ``timestep_s``.
    """
    p, b = specimen.particles, specimen.bonds
    k = laws.stiffest_links(p.radius, youngs_modulus, platen_scale, b.i, b.j, b.stiffness)
    return float(safety * laws.oscillation_time(p.mass, k).min())


def params_from_scene(scene, specimen, loadcase):
    """The :class:`~geodem.runtime.contract.Params` of a scene."""
    s, mat, pr, t, bo = scene.solver, scene.material, scene.progressive, scene.test, scene.breakage
    scale = max([pl.stiffness_scale for pl in loadcase.plates], default=0.0)
    coeff = s.local_damping if s.damping == "local" else (
        s.viscous_damping if s.damping == "viscous" else 0.0)
    C = contract
    return C.Params(
        schema=C.SCHEMA_VERSION,
        material=C.Material(density=mat.density, youngs_modulus=mat.youngs_modulus,
                            friction=mat.friction),
        damping=C.Damping(kind=s.damping, coefficient=coeff),
        timestep_s=stable_timestep(specimen, mat.youngs_modulus, scale, s.timestep_safety),
        progressive=C.Progressive(alpha=pr.alpha, b=pr.b, variant=pr.variant, count=pr.count),
        break_check=C.BreakCheck(mode="every", interval=int(t.break_check_interval),
                                 near_fraction=0.9, resolution=bo.resolution),
        broken_contact=bo.broken_contact,
        solver=C.SolverSettings(timestep_safety=s.timestep_safety, skin=s.skin,
                                check_interval=s.check_interval, max_overlap=s.max_overlap,
                                threads=s.threads))
