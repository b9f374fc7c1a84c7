"""``geodem calibrate``: fit free scene keys so that means over seeds meet target metrics.

Physics first. Two responses follow a key exactly (:data:`geodem.workflows.space.SCALINGS`):
the specimen's modulus is proportional to E of Eq. 2 (``material.youngs_modulus``: every
bond and contact force at a given strain is), and at a fixed E every stress at failure is
proportional to the bond strengths moved together at their ratio (``material.strengths``:
every breaking force is, and the network is linear up to its breaks). Such a pair of key
and target is steered by the fixed point ``x <- x * target / mean``: one step for an
exactly proportional response, two or three where the packing (made with the material's
E) or the contacts bend the proportion a little. The seeds are the same at every point
(common random numbers), so the steps follow the model, not the seed noise.

Every other free key (``--free KEY=LO:HI``) is searched by optuna's TPE sampler, with the
scalings re-steered inside each trial so that E and C0 stay on target while it searches
the rest. Why optuna and not ``scipy.optimize``: each evaluation is a set of runs costing
seconds to minutes, noisy through the seeds, and may be interrupted; optuna keeps every
trial in an RDB storage (SQLite ``calibration.db`` in the study folder, or a database given
by ``--storage URL``), so Ctrl-C loses at most the runs in flight, a later call resumes the
study, and several machines may share one database (the study then named by a hash of what
defines it, each trial marked with the folder that asked it). TPE needs no gradients and tolerates noise and failed points.

A target is met when the mean over seeds lies within ``tolerance`` (relative) of it; the
95 % interval of the mean is reported beside it. A target the model does not reach within
the budget ends the study with an explanation and the best point, never a loop.
"""
import json
import math
from dataclasses import dataclass
from pathlib import Path

from ..errors import GeodemError, SceneError
from .measure import Stat, parse_response, point_key

#: Default relative tolerance of a target.
TOLERANCE = 0.02
#: Fixed-point steps of the scalings at one point of the other keys.
SCALING_STEPS = 4
#: Loss of a target the point gave no value for (no run failed the way asked).
MISSING_LOSS = 1e6
EVALUATIONS = "evaluations.jsonl"
DATABASE = "calibration.db"
#: The optuna study's name in the study folder's own database.
STUDY = "calibration"


def study_name(definition):
    """The optuna study's name in a shared storage: ``calibration-`` and a hash of what
    defines the calibration (``definition``: a JSON-able dict of scene, targets, free keys,
    seeds, ...), so that one database holds many calibrations and the machines that run
    the same one share its trials."""
    import hashlib
    text = json.dumps(definition, sort_keys=True, default=str)
    return f"{STUDY}-{hashlib.sha256(text.encode()).hexdigest()[:12]}"


def check_storage(url):
    """Open the optuna RDB storage ``url`` now (a bad URL, a missing driver or an
    unreachable database is a :class:`~geodem.errors.SceneError` naming ``--storage``,
    before any run)."""
    try:
        import optuna
        optuna.storages.RDBStorage(url)
    except Exception as exc:  # noqa: BLE001 - SQLAlchemy's and the drivers' errors vary
        first = (str(exc).splitlines() or [type(exc).__name__])[0]
        raise SceneError("--storage", f"cannot open {url!r}: {type(exc).__name__}: "
                                      f"{first}") from None


@dataclass(frozen=True)
class Target:
    """A response and the value its mean over seeds should take."""
    response: object
    value: float

    def error(self, stat):
        """(mean - value) / |value|; None without a mean."""
        if stat.mean is None:
            return None
        return (stat.mean - self.value) / abs(self.value) if self.value else stat.mean

    def met(self, stat, tolerance):
        e = self.error(stat)
        return e is not None and abs(e) <= tolerance

    def in_interval(self, stat):
        return stat.half is not None and abs(stat.mean - self.value) <= stat.half


def parse_target(text, scene_path):
    """A :class:`Target` of ``NAME[@SCENE]=VALUE`` (VALUE in the metric's unit kind)."""
    from ..scene.units import parse_quantity
    if "=" not in text:
        raise SceneError(text, "a target looks like NAME=VALUE (e.g. C0=200MPa, "
                               "T_B@examples/granite_brazilian.toml=20MPa)")
    name, value = text.rsplit("=", 1)
    response = parse_response(name, scene_path)
    kind = "pressure" if response.unit_kind == "pressure" else "dimensionless"
    v = parse_quantity(value.strip(), kind, text)
    if v == 0:
        raise SceneError(text, "a target of 0 has no relative tolerance: give a value")
    return Target(response, v)


@dataclass
class Evaluation:
    """One measured point: its parameter values, overrides and the targets' stats."""
    index: int
    values: dict
    overrides: dict
    stats: dict

    def row(self):
        return {"index": self.index, "values": self.values, "overrides": self.overrides,
                "stats": {k: [s.mean, s.half, list(s.values)] for k, s in self.stats.items()}}

    @classmethod
    def from_row(cls, row):
        return cls(row["index"], row["values"], row["overrides"],
                   {k: Stat(m, h, tuple(v)) for k, (m, h, v) in row["stats"].items()})


class Log:
    """Every evaluation of a study, in ``evaluations.jsonl`` (appended, read back on a
    resume), so the table and the plot show the whole study after an interruption."""

    def __init__(self, out):
        self.path = Path(out) / EVALUATIONS
        self.rows = []
        if self.path.exists():
            for line in self.path.read_text().splitlines():
                if line.strip():
                    self.rows.append(Evaluation.from_row(json.loads(line)))

    def find(self, overrides):
        key = point_key(overrides)
        return next((e for e in self.rows if point_key(e.overrides) == key), None)

    def add(self, values, overrides, stats):
        ev = Evaluation(len(self.rows) + 1, values, overrides, stats)
        self.rows.append(ev)
        with open(self.path, "a") as fh:
            fh.write(json.dumps(ev.row()) + "\n")
        return ev


@dataclass
class Outcome:
    """How a calibration ended: ``reached`` or ``unreachable``, its best evaluation, the
    number of points measured, and (unreachable) why."""
    status: str
    best: Evaluation
    n_evaluations: int
    explanation: str = ""


class Calibration:
    """Steer ``parameters`` until every target is met (module docstring).

    Parameters
    ----------
    scene : Scene
        The resolved scene (the parameters' base values and list keys).
    targets : sequence of Target
    parameters : sequence of Parameter
    measure : callable
        ``measure(overrides) -> {response name: Stat}`` (:func:`geodem.workflows.measure.measure`
        bound to its seeds and folder; a test gives a synthetic one).
    out : Path
        The study folder (log and optuna database).
    tolerance : float
        Relative tolerance of every target.
    trials : int
        optuna trials over the keys without a scaling (the budget; a resumed study counts
        the trials it had).
    base : dict
        ``--set`` overrides every point takes.
    notify : callable
        Progress lines.
    storage : str, optional
        An optuna RDB storage URL (a database several machines share); default: SQLite
        :data:`DATABASE` in ``out``.
    study_name : str
        The optuna study's name in the storage (:func:`study_name` for a shared one).
    """

    def __init__(self, scene, targets, parameters, measure, out, tolerance=TOLERANCE,
                 trials=20, seed=0, base=None, notify=print, storage=None,
                 study_name=STUDY):
        self.scene, self.targets, self.measure = scene, list(targets), measure
        self.base = dict(base or {})
        self.out, self.tolerance, self.trials, self.seed = Path(out), tolerance, trials, seed
        self.notify = notify
        self.storage = storage or f"sqlite:///{(self.out / DATABASE).resolve()}"
        self.study_name = study_name
        self.pairs, self.search = _pair(parameters, self.targets)
        self.out.mkdir(parents=True, exist_ok=True)
        self.log = Log(out)

    # -- one point ------------------------------------------------------------
    def overrides(self, values):
        """The ``--set`` text of parameter values {name: x}."""
        out = dict(self.base)
        for p in [p for p, _ in self.pairs] + self.search:
            out.update(p.overrides(values[p.name], self.scene))
        return out

    def evaluate(self, values):
        """The :class:`Evaluation` of ``values`` (from the log where it was measured)."""
        ov = self.overrides(values)
        done = self.log.find(ov)
        if done is not None:
            return done
        ev = self.log.add(dict(values), ov, self.measure(ov))
        self.notify(f"evaluation {ev.index}: " + self.describe(ev))
        return ev

    def describe(self, ev):
        parts = [f"{k}={_short(v)}" for k, v in ev.values.items()]
        for t in self.targets:
            s = ev.stats[t.response.name]
            # the mean, its 95 % interval, and how many seeds gave a value
            got = "-" if s.mean is None else _short(s.mean) + (
                "" if s.half is None else f" [{_short(s.mean - s.half)}, "
                                          f"{_short(s.mean + s.half)}]")
            if s.n < len(s.values):
                got += f" ({s.n} of {len(s.values)} seeds)"
            parts.append(f"{t.response.name} {got} (target {_short(t.value)}"
                         + (", met)" if t.met(s, self.tolerance) else ")"))
        return ", ".join(parts)

    def met(self, ev, targets=None):
        return all(t.met(ev.stats[t.response.name], self.tolerance)
                   for t in (self.targets if targets is None else targets))

    def loss(self, ev):
        """Sum of squared errors in tolerances (a missing value: :data:`MISSING_LOSS`)."""
        total = 0.0
        for t in self.targets:
            e = t.error(ev.stats[t.response.name])
            total += MISSING_LOSS if e is None else (e / self.tolerance) ** 2
        return total

    def scale(self, values):
        """Fixed-point steps of the scalings from ``values`` (the other keys held); the
        best Evaluation of the steps.

        Each step is ``x <- x (target / mean)^(1/k)``: ``k = 1`` first (an exactly
        proportional response), then the log-log slope of the last two steps, held to
        [0.5, 2], where a response follows its key less than exactly.
        """
        values = dict(values)
        seen, best = [], None
        for _ in range(SCALING_STEPS):
            ev = self.evaluate(values)
            seen.append(ev)
            if best is None or self.loss(ev) < self.loss(best):
                best = ev
            if self.met(ev, [t for _, t in self.pairs]):
                return ev
            for p, t in self.pairs:
                mean = ev.stats[t.response.name].mean
                if mean is None or not mean > 0:
                    return best   # nothing to scale by: the explanation says so
                values[p.name] = p.clip(values[p.name] * (t.value / mean) ** (
                    1.0 / _slope(seen, p.name, t.response.name)))
        return best

    # -- the study ------------------------------------------------------------
    def start(self):
        """Parameter values of the first point: the scene's own (scalings at factor 1)."""
        values = {p.name: p.start() for p, _ in self.pairs}
        for p in self.search:
            values[p.name] = p.scene_value(self.scene)
        return values

    def run(self):
        """Calibrate; an :class:`Outcome` (``reached`` or ``unreachable``)."""
        if not self.search:
            ev = self.scale(self.start())
        else:
            ev = self._optimise()
        best = min(self.log.rows, key=self.loss) if not self.met(ev) else ev
        if self.met(best):
            return Outcome("reached", best, len(self.log.rows))
        return Outcome("unreachable", best, len(self.log.rows), self.explain(best))

    def _origin(self):
        """Which study folder on which machine a trial was asked from: a shared storage
        holds other machines' trials too."""
        import socket
        return f"{socket.gethostname()}:{self.out.resolve()}"

    def _logged(self, trial):
        """This folder's Evaluation of a finished trial, or None (another folder's trial,
        or its log line is gone: then it is only a sample for the sampler)."""
        attrs = trial.user_attrs              # optuna's own attrs: a dict
        if "point" in attrs:
            return next((e for e in self.log.rows if point_key(e.overrides) == attrs["point"]),
                        None)
        index = attrs.get("evaluation")       # a trial of an older geodem: its log index
        return None if index is None or index > len(self.log.rows) else self.log.rows[index - 1]

    def _optimise(self):
        import optuna
        optuna.logging.set_verbosity(optuna.logging.WARNING)
        storage = optuna.storages.RDBStorage(self.storage)
        study = optuna.create_study(study_name=self.study_name, storage=storage,
                                    load_if_exists=True, direction="minimize",
                                    sampler=optuna.samplers.TPESampler(seed=self.seed))
        # a trial of this folder in flight when its last call was stopped: its runs resume
        # through the log and the batch folders, its trial is closed as failed (another
        # machine's running trial is its own)
        for t in study.get_trials(deepcopy=False, states=(optuna.trial.TrialState.RUNNING,)):
            if t.user_attrs.get("origin", self._origin()) == self._origin():
                storage.set_trial_state_values(t._trial_id, optuna.trial.TrialState.FAIL)
        complete = study.get_trials(deepcopy=False,
                                    states=(optuna.trial.TrialState.COMPLETE,))
        if not study.get_trials(deepcopy=False):
            study.enqueue_trial({p.name: p.scene_value(self.scene) for p in self.search})
        best = None
        for trial_done in complete:
            ev = self._logged(trial_done)
            if ev is None:
                continue
            if best is None or self.loss(ev) < self.loss(best):
                best = ev
            if self.met(ev):
                return ev
        for _ in range(self.trials - len(complete)):
            trial = study.ask()
            trial.set_user_attr("origin", self._origin())
            values = dict(best.values) if best is not None else self.start()
            for p in self.search:
                values[p.name] = (trial.suggest_int(p.name, int(p.low), int(p.high))
                                  if p.integer else trial.suggest_float(p.name, p.low, p.high))
            ev = self.scale(values)
            trial.set_user_attr("evaluation", ev.index)
            trial.set_user_attr("point", point_key(ev.overrides))
            study.tell(trial, self.loss(ev))
            if best is None or self.loss(ev) < self.loss(best):
                best = ev
            if self.met(ev):
                return ev
        return best

    def explain(self, best):
        """Why the targets were not all met: per missed target, the best point's value and
        the range every evaluation gave."""
        lines = []
        for t in self.targets:
            s = best.stats[t.response.name]
            if t.met(s, self.tolerance):
                continue
            means = [e.stats[t.response.name].mean for e in self.log.rows
                     if e.stats[t.response.name].mean is not None]
            if not means:
                lines.append(f"{t.response.name}: no evaluation gave a value (every run "
                             "withheld it: see the points' summary.csv for their statuses)")
                continue
            lo, hi = min(means), max(means)
            where = ("outside" if not lo <= t.value <= hi else "inside")
            lines.append(f"{t.response.name}: target {_short(t.value)}, best {_short(s.mean)}; "
                         f"the {len(means)} evaluations gave {_short(lo)} to {_short(hi)} "
                         f"(the target lies {where} that range)")
            pair = next((p for p, pt in self.pairs if pt is t), None)
            if pair is not None and pair.low is not None and \
                    best.values[pair.name] in (pair.low, pair.high):
                lines.append(f"  {pair.name} stopped at its bound {_short(best.values[pair.name])}")
        searched = ", ".join(f"{p.name} in [{_short(p.low)}, {_short(p.high)}]"
                             for p in self.search) or "no other key (only the scalings)"
        return ("not reached within the budget; searched " + searched + ":\n  "
                + "\n  ".join(lines))


def _slope(seen, key, response):
    """d log(response) / d log(key) of the last two evaluations, held to [0.5, 2]
    (1 with fewer, or where the key did not move)."""
    if len(seen) < 2:
        return 1.0
    a, b = seen[-2], seen[-1]
    xa, xb = a.values[key], b.values[key]
    ya, yb = a.stats[response].mean, b.stats[response].mean
    if not (xa > 0 and xb > 0 and ya and yb and ya > 0 and yb > 0) or \
            abs(math.log(xb / xa)) < 1e-9:
        return 1.0
    return min(2.0, max(0.5, math.log(yb / ya) / math.log(xb / xa)))


def _short(x):
    return "-" if x is None else f"{x:.4g}"


def _pair(parameters, targets):
    """(scalings each with the first target of its kind, the other parameters)."""
    pairs, search = [], []
    for p in parameters:
        if p.scaling is None:
            if p.low is None:
                raise SceneError(p.name, "give its range as KEY=LO:HI")
            search.append(p)
            continue
        t = next((t for t in targets if t.response.kind == p.scaling), None)
        if t is None:
            raise SceneError(p.name, f"steers {p.scaling} responses, and no target is one "
                             "(E for material.youngs_modulus; a stress such as C0 or T_B "
                             "for material.strengths)")
        if any(t is pt for _, pt in pairs):
            raise SceneError(p.name, f"a second key for {t.response.name}")
        pairs.append((p, t))
    if not pairs and not search:
        raise SceneError("--free", "name at least one key to calibrate")
    return pairs, search


CALIBRATED = "calibrated.toml"
TABLE = "calibration.csv"
SUMMARY = "calibration.json"
PLOT = "convergence.png"


def write_outputs(cal, outcome, scene_path, command, seeds):
    """The calibrated scene (with its provenance), the table of every evaluation, the
    outcome as JSON and the convergence plot; returns their paths."""
    import datetime

    from ..report.calibration import plot_convergence
    from ..scene.schema import dump_scene, scene_with
    from .tables import write_csv
    out = cal.out
    names = [t.response.name for t in cal.targets]
    cols = ["evaluation"] + list(outcome.best.values) + [
        f"{n}_{x}" for n in names for x in ("mean", "ci95_half", "n", "met")]
    rows = []
    for ev in cal.log.rows:
        row = [ev.index] + [ev.values.get(k) for k in outcome.best.values]
        for t in cal.targets:
            s = ev.stats[t.response.name]
            row += [s.mean, s.half, s.n, t.met(s, cal.tolerance)]
        rows.append(row)
    table = write_csv(out / TABLE, cols, rows)
    stamp = datetime.date.today().isoformat()
    head = [f"# calibrated by geodem on {stamp}: {outcome.status} after "
            f"{outcome.n_evaluations} evaluations over seeds {seeds[0]}..{seeds[-1]}",
            f"# command: {command}"]
    for t in cal.targets:
        s = outcome.best.stats[t.response.name]
        head.append(f"# target {t.response.name} = {_short(t.value)}: mean {_short(s.mean)}"
                    + ("" if s.half is None else f", 95 % interval of the mean "
                                                 f"[{_short(s.mean - s.half)}, "
                                                 f"{_short(s.mean + s.half)}]"))
    head += [f"# set: {k} = {v}" for k, v in outcome.best.overrides.items()]
    text = "\n".join(head) + "\n\n" + dump_scene(scene_with(scene_path, outcome.best.overrides))
    scene_file = out / CALIBRATED
    scene_file.write_text(text)
    summary = {"status": outcome.status, "evaluations": outcome.n_evaluations,
               "explanation": outcome.explanation, "tolerance": cal.tolerance,
               "seeds": list(seeds), "command": command, "date": stamp,
               "best": outcome.best.row(),
               "targets": {t.response.name: t.value for t in cal.targets}}
    (out / SUMMARY).write_text(json.dumps(summary, indent=1) + "\n")
    plot_convergence(out / PLOT, cal.log.rows, cal.targets, cal.tolerance)
    return scene_file, table, out / PLOT
