"""A finished (or unfinished) run directory read back, checked and evaluated.

:func:`parse_run_dir` reads any run directory into a :class:`Result`;
:func:`check_outputs` refuses a truncated run; :func:`finish` computes the
metrics from what was recorded and writes ``result.json`` last (atomically),
so a run directory without it is an unfinished run. Every engine's run
directory is read the same way: nothing here knows an engine.
"""
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..engines.rundir import BREAKS_COLUMNS, contract_read, read_json, read_status, write_json
from ..errors import ParseError
from ..runtime import contract, signals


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
        from ..specimen import Specimen
        return Specimen.load(Path(self.run_dir) / "specimen.npz")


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
    lc, params = contract_read(contract.read_inputs, str(run_dir))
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
    from ..analysis.stress_strain import (STATUS_CONFINEMENT_NOT_REACHED, Analysis, empty_metrics, stress_strain_metrics)
    from ..specimen import bond_statistics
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
    _check_modulus_bound(m, sp, lc, res.params)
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
    if m["confinement_Pa"] is None:          # a run without a result: its sigma_3 still
        m["confinement_Pa"] = float(lc.confinement.pressure_Pa)
    m["kind"] = lc.kind
    m["accuracy_preset"] = _accuracy_preset(run_dir)
    m["loading_frame"] = loading_frame(lc)
    if lc.kind == "uniaxial_compression" and not lc.groups and m["youngs_modulus_Pa"]:
        mid = m["youngs_modulus_mid_Pa"]
        m["warnings"].append(
            f"E = {m['youngs_modulus_Pa'] / 1e9:.3g} GPa is read between the platens: it "
            "includes the compliance of the platen contacts and of the ends' seating"
            + ("" if mid is None else f" (the middle third's own modulus: {mid / 1e9:.3g} GPa)"))
    if "bed" in sp.info and lc.kind in ("oedometer", "sleeper"):
        from .bed import bed_measures, bed_status
        m.update(bed_measures(run_dir, res, sp))
        bed_status(m)
    m.update({"engine": status.engine, "wall_time_s": status.wall_time_s,
              "stop_reason": status.stop_reason, "timestep_s": status.timestep_s,
              "steps": status.steps, "break_checks": status.break_checks,
              "mean_bond_coordination": 2.0 * status.n_bonds / max(status.n_particles, 1)})
    m.update(extra or {})
    return m


def _accuracy_preset(run_dir):
    """The ``solver.accuracy`` preset the run's scene.toml names, or None (none, or a run
    directory written without a scene)."""
    from ..data import tomllib
    path = Path(run_dir) / "scene.toml"
    if not path.is_file():
        return None
    try:
        with open(path, "rb") as fh:
            name = tomllib.load(fh).get("solver", {}).get("accuracy", "")
    except (tomllib.TOMLDecodeError, OSError):
        return None
    return name or None


def _free_span(specimen, loadcase):
    """The slab between the glued groups along the axis and the length the frame's strain
    is read over (without glued groups: the whole specimen, read over itself)."""
    z = specimen.particles.pos[:, int(loadcase.axis)]
    if len(loadcase.groups) != 2:
        return float(z.min()), float(z.max()), float(z.max() - z.min())
    lo, hi = sorted((np.asarray(g.particles, np.int64) for g in loadcase.groups),
                    key=lambda idx: float(z[idx].mean()))
    return float(z[lo].max()), float(z[hi].min()), loadcase.measure.length_m


#: The affine bound holds for a uniform network; a region's own modulus may exceed the
#: bound of its springs by what its neighbours carry: judged with this margin.
BOUND_MARGIN = 1.1


def _check_modulus_bound(m, specimen, loadcase, params):
    """A modulus above the affine bound of the springs where it is measured is no result:
    the status says so (a packing pushed through its walls gave 475 GPa from bonds of
    E_b = 350)."""
    from .bounds import affine_modulus, springs
    from .stress_strain import STATUS_IMPOSSIBLE_MODULUS
    if m.get("youngs_modulus_mid_Pa") is None and m.get("youngs_modulus_Pa") is None:
        return
    axis, area, E = int(loadcase.axis), loadcase.measure.area_m2, params.material.youngs_modulus
    z = specimen.particles.pos[:, axis]
    z0, z1 = float(z.min()), float(z.max())
    third = (z0 + (z1 - z0) / 3.0, z1 - (z1 - z0) / 3.0)
    lo, hi, length = _free_span(specimen, loadcase)
    found = springs(specimen, E)
    # the frame's modulus is read over ``length``, of which only ``hi - lo`` deforms
    limits = {"youngs_modulus_mid_Pa": affine_modulus(specimen, axis, found, third, area),
              "youngs_modulus_Pa": affine_modulus(specimen, axis, found, (lo, hi), area)
              * max(length, hi - lo) / (hi - lo) if hi > lo else float("inf")}
    m["youngs_modulus_bound_Pa"] = limits["youngs_modulus_mid_Pa"]
    over = [(k, m[k], limits[k]) for k in limits
            if m.get(k) is not None and m[k] > BOUND_MARGIN * limits[k]]
    if over:
        m["status"] = STATUS_IMPOSSIBLE_MODULUS
        m["warnings"].append("; ".join(f"{k} = {v / 1e9:.4g} GPa exceeds {lim / 1e9:.4g} GPa"
                                       for k, v, lim in over)
                             + ", the most the springs where it is measured can give (their "
                             "affine bound): the run measured its frame or a broken packing, "
                             "not the rock")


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
