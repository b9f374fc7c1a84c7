"""What every engine shares: the run directory of docs/run_directory.md.

Inputs (``scene.toml``, ``specimen.npz``, ``loadcase.json``, ``params.json``)
are written by :func:`write_inputs`; outputs are appended while the engine
runs through :class:`CsvAppender` with :data:`HISTORY_COLUMNS` and
:data:`BREAKS_COLUMNS`; :func:`finish` computes the metrics from what was
recorded and writes ``result.json`` last (atomically), so a run directory
without ``result.json`` is an unfinished run. :func:`parse_run_dir` reads
any of them back into a :class:`Result`. Nothing here knows an engine.
"""
import csv
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..errors import ParseError
from ..runtime import signals

#: The columns of history.csv and breaks.csv (one definition for every engine).
HISTORY_COLUMNS = signals.HISTORY_COLUMNS
BREAKS_COLUMNS = signals.BREAKS_COLUMNS
INPUT_FILES = ("scene.toml", "specimen.npz", "loadcase.json", "params.json")
OUTPUT_FILES = ("history.csv", "breaks.csv", "result.json", "final_state.npz", "log.txt")
#: Optional final state an engine may leave: ``pos`` (N, 3) and ``intact`` (M,) bool.
FINAL_STATE = "final_state.npz"


@dataclass
class Result:
    """A run directory read back: inputs, recorded outputs and metrics."""
    run_dir: Path
    loadcase: dict
    params: dict
    history: "object"                # pandas DataFrame (HISTORY_COLUMNS)
    breaks: "object"                 # pandas DataFrame (BREAKS_COLUMNS)
    metrics: dict = None             # result.json, None for an unfinished run
    finished: bool = False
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


def write_inputs(specimen, loadcase, params, run_dir, scene_text=None):
    """Write the input files of a run directory and clear old outputs.

    Old outputs are removed so that a re-used directory never mixes a new
    specimen with an old history or a stale result.json.
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    for name in OUTPUT_FILES:
        (run_dir / name).unlink(missing_ok=True)
    for old in list(run_dir.glob("*.vtu")) + list(run_dir.glob("*.png")):
        old.unlink()
    if scene_text is not None:
        (run_dir / "scene.toml").write_text(scene_text)
    tmp = run_dir / "specimen.part.npz"
    specimen.save(tmp)
    os.replace(tmp, run_dir / "specimen.npz")
    write_json(run_dir / "loadcase.json", loadcase)
    write_json(run_dir / "params.json", params)
    return run_dir


def read_inputs(run_dir):
    """(Specimen, loadcase, params) of a run directory."""
    from ..model import Specimen
    run_dir = Path(run_dir)
    if not (run_dir / "specimen.npz").exists():
        raise ParseError(f"{run_dir}: no specimen.npz (not a run directory?)")
    return (Specimen.load(run_dir / "specimen.npz"), read_json(run_dir / "loadcase.json"),
            read_json(run_dir / "params.json"))


class CsvAppender:
    """Append rows to a CSV file, header first, flushed row by row.

    Flushing each row is what lets an interrupted run keep a readable file.
    """

    def __init__(self, path, columns):
        self.path = Path(path)
        self.columns = list(columns)
        new = not self.path.exists() or self.path.stat().st_size == 0
        self._fh = open(self.path, "a", newline="")
        self._w = csv.writer(self._fh)
        if new:
            self._w.writerow(self.columns)
            self._fh.flush()

    def write(self, rows):
        """Write one row (dict or sequence) or a list of them."""
        if isinstance(rows, dict) or (rows and not isinstance(rows[0], (list, tuple, dict))):
            rows = [rows]
        for r in rows:
            if isinstance(r, dict):
                r = [r[c] for c in self.columns]
            self._w.writerow(r)
        self._fh.flush()

    def close(self):
        self._fh.close()

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()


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
    loadcase = read_json(run_dir / "loadcase.json")
    params = read_json(run_dir / "params.json")
    history = _read_csv(run_dir / "history.csv", HISTORY_COLUMNS)
    breaks = _read_csv(run_dir / "breaks.csv", BREAKS_COLUMNS)
    metrics = None
    if (run_dir / "result.json").exists():
        metrics = read_json(run_dir / "result.json")
    return Result(run_dir, loadcase, params, history, breaks, metrics, metrics is not None)


def compute_metrics(run_dir, extra=None):
    """Metrics of a run directory from its recorded history and specimen.

    ``extra`` (wall time, steps, engine name, stop reason) is merged in.
    """
    from ..analysis.stress_strain import Analysis, stress_strain_metrics
    from ..construct.bonding import bond_statistics
    res = parse_run_dir(run_dir)
    lc = res.loadcase
    sp = res.specimen()
    ms = lc["measure"]
    m = stress_strain_metrics(res.history, lc["kind"], Analysis.from_loadcase(lc, run_dir),
                              int(sp.bonds.breakable.sum()),
                              float(ms["area_m2"]) * float(ms["length_m"]))
    st = bond_statistics(sp.bonds, len(sp.particles), sp.particles.cluster)
    m.update({k: st[k] for k in ("n_particles", "n_bonds", "mean_bond_coordination",
                                 "n_breakable_bonds", "n_cluster_bonds", "n_clusters",
                                 "free_fraction")})
    m["rest_length"] = sp.info.get("rest_length")
    m["specimen"] = {k: sp.info[k] for k in ("reused", "source", "build_key") if k in sp.info}
    m["warnings"] = list(sp.info.get("warnings", [])) + m["warnings"]
    m["kind"] = lc["kind"]
    m["steps"] = int(res.history["step"].iloc[-1]) if len(res.history) else 0
    m.update(extra or {})
    return m


def finish(run_dir, extra=None, before_result=None):
    """Compute the metrics and write ``result.json`` -- the last file of a run.

    Parameters
    ----------
    before_result : callable(run_dir, metrics), optional
        Called first (e.g. to draw figures), so that result.json really is last.
    """
    m = compute_metrics(run_dir, extra)
    if before_result is not None:
        before_result(Path(run_dir), m)
    write_json(Path(run_dir) / "result.json", m)
    return m


def stable_timestep(specimen, youngs_modulus, platen_scale=0.0, safety=0.2):
    """``safety * min sqrt(m / k)`` over particles, k their stiffest possible link.

    Same rule as the reference solver (contacts with the largest particle,
    platens, bonds with their cluster factor), in numpy, so any engine can
    write the same ``timestep_s``.
    """
    p, b = specimen.particles, specimen.bonds
    r = p.radius
    m = p.mass
    k = 0.5 * np.pi * youngs_modulus * 0.5 * (r + r.max())
    if platen_scale > 0:
        k = np.maximum(k, platen_scale * 0.5 * np.pi * youngs_modulus * r)
    if len(b):
        kb = np.zeros(len(r))
        np.maximum.at(kb, b.i, b.stiffness)
        np.maximum.at(kb, b.j, b.stiffness)
        k = np.maximum(k, kb)
    return float(safety * np.sqrt(m / k).min())


def params_from_scene(scene, specimen, loadcase):
    """The ``params.json`` dict of a scene."""
    s, mat, pr, t = scene.solver, scene.material, scene.progressive, scene.test
    scale = max([pl.get("stiffness_scale", 1.0) for pl in loadcase.get("platens", [])],
                default=0.0)
    coeff = s.local_damping if s.damping == "local" else (
        s.viscous_damping if s.damping == "viscous" else 0.0)
    return {
        "material": {"density": mat.density, "youngs_modulus": mat.youngs_modulus,
                     "friction": mat.friction},
        "damping": {"kind": s.damping, "coefficient": coeff},
        "timestep_s": stable_timestep(specimen, mat.youngs_modulus, scale, s.timestep_safety),
        "progressive": {"alpha": pr.alpha, "b": pr.b, "variant": pr.variant},
        "break_check": {"mode": "every", "interval": int(t.break_check_interval),
                        "near_fraction": 0.9},
        "solver": {"timestep_safety": s.timestep_safety, "skin": s.skin,
                   "check_interval": s.check_interval, "max_overlap": s.max_overlap,
                   "threads": s.threads},
    }
