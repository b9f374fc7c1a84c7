"""The run loop every engine shares: settle, load, measure, log breaks, stop, report.

numpy only (part of the runtime copied into every engine's run directory).
An engine supplies a :class:`Backend` -- its simulation seen through a few
reads and one ``advance`` -- and :func:`run` does the rest exactly as for
every other engine: the settle phase with the frame at rest, the history
rows of the load case's signals, the break log, the stop rule, the final
state and ``status.json``. What stays in an engine is only what is its own
(creating bodies and bonds, stepping, reading positions and forces).
"""
import abc
import csv
import math
import os
import time

import numpy as np

from . import contract
from .probe import Probe
from .signals import history_columns
from .signals import BREAKS_COLUMNS, CONFINEMENT_COLUMNS, CONTACT_SIGNALS, PLATES_COLUMNS
from .stability import instability
from .stop import StopRule, breaks_needed, settle_failed

#: Exit codes of an engine runtime process (the host maps them to errors).
EXIT_OK = 0
EXIT_UNSTABLE = 3
EXIT_INPUT = 4
MODE_NAMES = {1: "tension", 2: "compression"}
FINAL_STATE = "final_state.npz"
#: The confining plates' displacements per history row (signals.PLATES_COLUMNS).
PLATES_FILE = "plates.csv"
#: The confining phase, one row per servo update (signals.CONFINEMENT_COLUMNS).
CONFINEMENT_FILE = "confinement.csv"
#: Positions and plates at the row of the largest stress (load cases that
#: record contact areas: the crushing test's Fig. 8a is drawn from it).
PEAK_STATE = "peak_state.npz"
#: ``snapshot_strain_<e>.npz``: positions and bonds at each of ``analysis.vtk_strains``,
#: written by every engine's loop and turned into VTK by the host (geodem.report.vtk).
SNAPSHOT_PREFIX = "snapshot_"
#: Steps between two looks at the measuring plate's stress under load cycles: it turns
#: at the first look past a cycle's force, not at the next history row (at the sleeper
#: example's 1000-step rows a 0.2-1.5 kN cycle turned at 69 N and 1.6 kN, and its
#: settlement moved 17 % with record_interval); a sleeper's 50 000-step cycle of 4.5 kN
#: rises ~9 N in 50 steps.
CYCLE_TURN_STEPS = 50


class Unstable(Exception):
    """The integration blew up at ``step``; what was recorded stays, no result is written."""

    def __init__(self, step, message):
        super().__init__(f"step {step}: {message}")
        self.step = step


class Backend(abc.ABC):
    """An engine's running simulation, as the shared loop sees it.

    Attributes ``n`` (particles) and ``dt`` [s]; the arrays returned may be
    views of the engine's state and are only read.
    """

    @property
    @abc.abstractmethod
    def step(self):
        """Steps done so far (int)."""

    @property
    @abc.abstractmethod
    def time(self):
        """Simulated time so far [s]."""

    @abc.abstractmethod
    def advance(self, steps):
        """Run ``steps`` steps (raises :class:`Unstable` or the engine's own error)."""

    @abc.abstractmethod
    def positions(self):
        """(N, 3) particle centres."""

    @abc.abstractmethod
    def velocities(self, index):
        """(k, 3) translational velocities of particles ``index``."""

    @abc.abstractmethod
    def masses(self):
        """(N,) particle masses."""

    @abc.abstractmethod
    def group_force(self, name, axis):
        """(k,) components along ``axis`` of the forces on group ``name``'s particles."""

    @abc.abstractmethod
    def plate_force(self, name):
        """(3,) contact force of the particles on plate ``name``."""

    @abc.abstractmethod
    def plate_point(self, name):
        """(3,) current point of plate ``name``."""

    @abc.abstractmethod
    def set_frame_moving(self, moving):
        """Give the groups and velocity-controlled plates their velocities, or stop them."""

    @abc.abstractmethod
    def set_group_velocity(self, name, velocity):
        """Move group ``name`` at ``velocity`` (3,) from now on (the confining servo)."""

    def set_plate_velocity(self, name, velocity):
        """Move the velocity-controlled plate ``name`` at ``velocity`` (3,) from now on (the
        unloading and reloading of :class:`~geodem.runtime.contract.Cycles`)."""
        raise NotImplementedError(f"{type(self).__name__} cannot move a plate at a new "
                                  "velocity during a run (load cycles)")

    @abc.abstractmethod
    def set_confinement(self, pressure):
        """Load every pressure-controlled plate with ``pressure`` [Pa] times its area."""

    @abc.abstractmethod
    def take_breaks(self):
        """(bond, step, mode) int arrays of the bonds broken since the last call."""

    @abc.abstractmethod
    def kinetic_energy(self):
        """Translational kinetic energy of the free particles [J]."""

    @abc.abstractmethod
    def bond_state(self):
        """(intact (M,) bool, bond force (M,)) for the final state."""

    @abc.abstractmethod
    def break_checks(self):
        """Breakage checks run so far."""


def free_particles(loadcase, n):
    """Indices of the ``n`` particles outside the load case's glued groups."""
    glued = np.zeros(n, bool)
    for g in loadcase.groups:
        glued[np.asarray(g.particles, np.int64)] = True
    return np.nonzero(~glued)[0]


class BreakingBackend(Backend):
    """The part of a :class:`Backend` that is the same for every engine whose bonds the
    runtime's :class:`~geodem.runtime.breakage.BreakageEngine` breaks (YADE, LIGGGHTS).

    The engine sets ``breakage`` (the BreakageEngine), ``mass`` (N,), ``free``
    (:func:`free_particles`) and ``_breaks`` (a list
    of ``(bond, step, mode)`` it appends to as bonds break).
    """

    def take_breaks(self):
        rows, self._breaks = self._breaks, []
        a = np.array(rows, np.int64).reshape(-1, 3)
        return a[:, 0], a[:, 1], a[:, 2]

    def kinetic_energy(self):
        v = self.velocities(self.free)
        return float(0.5 * (self.mass[self.free] * (v * v).sum(axis=1)).sum())

    def bond_state(self):
        eng = self.breakage
        pos = self.positions()
        d = np.sqrt(((pos[eng.bj] - pos[eng.bi]) ** 2).sum(axis=1))
        return eng.intact, np.where(eng.intact, eng.k * (eng.rest - d), 0.0)

    def break_checks(self):
        return self.breakage.n_checks


class CsvWriter:
    """A CSV file written row by row and flushed, so an interrupted run keeps what it had."""

    def __init__(self, path, columns):
        self.columns = list(columns)
        self._fh = open(path, "w", newline="")
        self._w = csv.writer(self._fh)
        self._w.writerow(self.columns)
        self._fh.flush()

    def rows(self, rows):
        self._w.writerows(rows)
        self._fh.flush()

    def row(self, values):
        self.rows([[values[c] for c in self.columns]])

    def close(self):
        self._fh.close()


class BreakLog:
    """Writes the backend's break events to breaks.csv and counts them by mode.

    A break's strain is interpolated by step between the two rows around it
    (the frame moves at constant speed); its position is the bond centre at
    the row that logs it.
    """

    def __init__(self, path, backend, spec):
        self.b = backend
        self.bi = np.asarray(spec["bond_i"], np.int64)
        self.bj = np.asarray(spec["bond_j"], np.int64)
        cl = np.asarray(spec["cluster"], np.int64)
        self.cl_bond = (cl[self.bi] >= 0) & (cl[self.bi] == cl[self.bj])
        self.counts = np.zeros(3, np.int64)   # tension, compression, cluster
        self.out = CsvWriter(path, BREAKS_COLUMNS)

    def log(self, prev_step, prev_strain, strain):
        """Write the breaks since the last call."""
        b, st, mode = self.b.take_breaks()
        if not len(b):
            return
        i, j = self.bi[b], self.bj[b]
        pos = self.b.positions()
        c = 0.5 * (pos[i] + pos[j])
        step, dt = self.b.step, self.b.dt
        es = prev_strain + (strain - prev_strain) * (st - prev_step) / max(step - prev_step, 1)
        self.out.rows([[int(st[k]), st[k] * dt, es[k], int(b[k]), int(i[k]), int(j[k]),
                        MODE_NAMES[int(mode[k])], c[k, 0], c[k, 1], c[k, 2],
                        int(self.cl_bond[b[k]])] for k in range(len(b))])
        self.counts[0] += int(np.sum(mode == 1))
        self.counts[1] += int(np.sum(mode == 2))
        self.counts[2] += int(np.sum(self.cl_bond[b]))

    def broken(self):
        """Bonds broken in tension or compression so far."""
        return int(self.counts[:2].sum())


def load_specimen(run_dir):
    """specimen.npz as plain arrays (no pickles)."""
    path = os.path.join(run_dir, "specimen.npz")
    if not os.path.exists(path):
        raise contract.ParseError(f"{path}: missing")
    with np.load(path, allow_pickle=False) as d:
        return {k: d[k] for k in d.files}


class Loop:
    """One test run of a backend: settle, then load to the stop rule.

    Parameters
    ----------
    backend : Backend
    loadcase : contract.LoadCase
    spec : dict
        specimen.npz arrays (:func:`load_specimen`).
    run_dir : str
    engine : str
        Name written to status.json.
    on_row : callable(row, loading_strain), optional
        Called after every history row (progress bars, VTK snapshots, tests).
    say : callable(str), optional
        Where progress lines go (log.txt or stdout).
    """

    def __init__(self, backend, loadcase, spec, run_dir, engine, on_row=None, say=None):
        self.b, self.lc, self.spec = backend, loadcase, spec
        self.run_dir, self.engine = run_dir, engine
        self.on_row = on_row
        self.say = say or (lambda msg: None)
        self.free = free_particles(loadcase, len(spec["radius"]))
        self.radius = np.asarray(spec["radius"], float)
        self.everyone = np.arange(len(self.radius))
        self.probe = Probe(backend, loadcase, self.free, spec["radius"])
        self.n_breakable = int(np.sum(spec["bond_breakable"]))
        an, ms = loadcase.analysis, loadcase.measure
        self.rule = StopRule(loadcase.stop, an.dynamic_ratio, ms.area_m2 * ms.length_m,
                             breaks_needed(an.crack_initiation_fraction, self.n_breakable))
        self.columns = history_columns(loadcase.signals)
        self.reason = "max_steps"
        self.prev = (0, 0.0)          # step and strain of the last row
        self.t0 = time.perf_counter()
        self.loop_time = 0.0
        self.keep_peak = any(x in CONTACT_SIGNALS for x in loadcase.signals)
        self.peak = None
        self.confine_steps = 0
        self.plates_out = None
        # The stop rule and the analysis judge the deviator sigma_1 - sigma_3.
        self.offset = loadcase.confinement.pressure_Pa
        self.snapshots = sorted(loadcase.analysis.vtk_strains)
        self.unloading = False        # the measuring plate's sense under load cycles

    def _keep_peak(self, row):
        """Keep the state of the largest stress so far (:data:`PEAK_STATE`)."""
        stress = self.lc.sign * row["axial_stress_Pa"]
        if self.peak is None or stress > self.peak["stress"]:
            names = [p.name for p in self.lc.plates]
            self.peak = {"stress": stress, "step": self.b.step, "pos": self.b.positions().copy(),
                         "plate_point": np.array([self.b.plate_point(n) for n in names]),
                         "plate_normal": np.array([p.normal for p in self.lc.plates], float),
                         "plate_name": np.array(names)}

    def record(self, strain, moving=True):
        """Log the breaks, write one history row, tell ``on_row``; return the row."""
        b = self.b
        # Every engine, every row: a blown-up run is reported, never recorded
        # and finished (an engine's own checks may look only for NaN).
        why = instability(b.positions(), b.velocities(self.everyone), self.radius, b.dt)
        if why is not None:
            raise Unstable(b.step, why)
        self.breaks.log(self.prev[0], self.prev[1], strain)
        c = self.breaks.counts
        row = {"step": b.step, "time_s": b.time}
        row.update(self.probe.signals(strain))
        row.update({"bonds_broken_tension": int(c[0]), "bonds_broken_compression": int(c[1]),
                    "bonds_broken_cluster": int(c[2]), "kinetic_energy_J": b.kinetic_energy(),
                    "kinetic_energy_nonaffine_J": self.probe.nonaffine_energy(moving)})
        self.hist.row(row)
        if self.plates_out is not None:
            self.plates_out.rows([[b.step, b.time, strain]
                                  + self.probe.plate_displacements().tolist()])
        if self.keep_peak:
            self._keep_peak(row)
        while self.snapshots and self.lc.sign * strain >= self.snapshots[0]:
            self._snapshot(f"strain_{self.snapshots.pop(0):.5f}")
        if self.on_row is not None:
            self.on_row(row, self.lc.sign * strain)
        return row

    def _snapshot(self, tag):
        """Positions and bond state now, as :data:`SNAPSHOT_PREFIX` ``tag`` ``.npz``."""
        intact, force = self.b.bond_state()
        np.savez(os.path.join(self.run_dir, f"{SNAPSHOT_PREFIX}{tag}.npz"),
                 pos=self.b.positions(), intact=intact, bond_force=force)

    def _start(self):
        """Settle with the frame at rest, confine, then the history's first row."""
        settle = self.lc.settle_steps
        b = self.b
        b.set_frame_moving(False)
        if self.lc.confinement.pressure_Pa > 0:
            b.set_confinement(0.0)    # the plates are loaded by the confining phase only
        b.advance(settle)
        self.say(f"settled {settle} steps: kinetic energy {b.kinetic_energy():.3e} J")
        if self.lc.confinement.pressure_Pa > 0:
            self.confine()
        b.set_frame_moving(True)
        self.probe.reset()
        # The settled (and confined) state is the history's first row (strain
        # 0): the preload, and the bonds lost before the loading.
        row = self.record(0.0, moving=False)
        self.prev = (b.step, 0.0)
        self.rule.update(0.0, self._stress(row), row["kinetic_energy_nonaffine_J"],
                         self.breaks.broken())
        if settle_failed(self.breaks.broken(), self.n_breakable):
            self.reason = "failed_before_loading"

    def _stress(self, row):
        """The row's stress in the loading sense, less the confinement (the deviator)."""
        return self._deviator(row["axial_stress_Pa"])

    def _deviator(self, axial_stress):
        """An axial stress (the probe's force over its area) in the loading sense, less the
        confinement."""
        return self.lc.sign * axial_stress - self.offset

    def confine(self):
        """The hydrostatic confining phase of :class:`~geodem.runtime.contract.Confinement`.

        The plates' pressure rises linearly; the measuring group is moved along
        the axis by a proportional servo towards the same axial stress, at
        most ``servo_speed_m_s``. The phase ends when the axial stress and the
        confining stress have been within the tolerance at three checks in a
        row (a check every tenth of the servo's time constant), or with
        ``confinement_not_reached`` at its time budget.
        """
        c, b, ms = self.lc.confinement, self.b, self.lc.measure
        p = c.pressure_Pa
        v = np.asarray(self.lc.group(ms.name).velocity, float)
        if not np.linalg.norm(v) > 0:
            raise contract.ParseError("confinement: the measuring group has no loading "
                                      "velocity to give the servo its direction")
        u = v / np.linalg.norm(v)
        ramp = max(1, int(math.ceil(c.ramp_time_s / b.dt)))
        budget = int(math.ceil(c.max_time_s / b.dt))
        chunk = max(1, min(self.lc.record_interval, int(c.servo_time_s / b.dt / 10)))
        gain = ms.length_m / (c.servo_modulus_Pa * c.servo_time_s)
        s0 = b.step
        self.reason = "confinement_not_reached"
        out = CsvWriter(os.path.join(self.run_dir, CONFINEMENT_FILE), CONFINEMENT_COLUMNS)
        try:
            self._servo(c, u, ramp, budget, chunk, gain, out)
        finally:
            out.close()
        b.set_group_velocity(ms.name, np.zeros(3))
        b.set_confinement(p)
        self.confine_steps = b.step - s0
        self.say(f"confined to {p / 1e6:.4g} MPa in {self.confine_steps} steps: axial "
                 f"{self.probe.force() / ms.area_m2 / 1e6:.4g} MPa, lateral "
                 f"{self.probe.confining_stress() / 1e6:.4g} MPa"
                 + ("" if self.reason == "max_steps" else " (NOT REACHED: run stopped)"))

    def _servo(self, c, u, ramp, budget, chunk, gain, out):
        """The confining phase's loop (:meth:`confine`); one confinement.csv row a chunk."""
        b, ms, p = self.b, self.lc.measure, c.pressure_Pa
        s0, calm = b.step, 0
        while b.step - s0 < budget:
            target = p * min(1.0, (b.step - s0) / ramp)
            b.set_confinement(target)
            sigma = self.probe.force() / ms.area_m2
            speed = float(np.clip((target - sigma) * gain, -c.servo_speed_m_s,
                                  c.servo_speed_m_s))
            b.set_group_velocity(ms.name, speed * u)
            b.advance(chunk)
            sigma = self.probe.force() / ms.area_m2
            conf = self.probe.confining_stress()
            strain = self.probe.strain()
            lat = self.probe.plates.strains(self.probe.plate_points()) \
                if not self.probe.plates.missing else [math.nan]
            out.rows([[b.step, b.time, target, sigma, conf, strain, float(np.mean(lat)),
                       strain - float(np.sum(lat))]])
            if b.step - s0 < ramp:
                continue
            ok = abs(sigma - p) <= c.tolerance * p and abs(conf - p) <= c.tolerance * p
            calm = calm + 1 if ok else 0
            if calm >= 3:
                self.reason = "max_steps"
                break

    def _cycle(self, stress):
        """Turn the measuring plate at the cycles' stresses (:class:`contract.Cycles`);
        return ``"cycles"`` once the last cycle is done, else None."""
        cyc, name = self.lc.cycles, self.lc.measure.name
        v = np.asarray(self.lc.plate(name).velocity, float)
        if not self.unloading and stress >= cyc.high_Pa:
            self.unloading = True
            self.b.set_plate_velocity(name, -v)
        elif self.unloading and stress <= cyc.low_Pa:
            self.unloading = False
            if self.probe.cycle + 1 >= cyc.count:
                # the row written next is the last cycle's end; the analysis counts it
                return "cycles"
            self.probe.cycle += 1
            self.b.set_plate_velocity(name, v)
        return None

    def _advance(self, n):
        """Advance ``n`` steps; under load cycles by :data:`CYCLE_TURN_STEPS` at a time,
        turning the plate where its stress passes a cycle's force (:meth:`_cycle`).
        Returns ``"cycles"`` once the last cycle is done (the steps stop there), else
        None."""
        if not self.lc.cycles.count:
            self.b.advance(n)
            return None
        while n > 0:
            m = min(CYCLE_TURN_STEPS, n)
            self.b.advance(m)
            n -= m
            done = self._cycle(self._deviator(self.probe.force() / self.probe.area))
            if done:
                return done
        return None

    def run(self):
        """Run to the stop rule; write history.csv and breaks.csv as it goes."""
        lc, b = self.lc, self.b
        t_loop = time.perf_counter()
        self.hist = CsvWriter(os.path.join(self.run_dir, "history.csv"), self.columns)
        self.breaks = BreakLog(os.path.join(self.run_dir, "breaks.csv"), b, self.spec)
        if self.probe.pplates:
            self.plates_out = CsvWriter(os.path.join(self.run_dir, PLATES_FILE),
                                        PLATES_COLUMNS + self.probe.pplates)
        try:
            if lc.settle_steps > 0 or lc.confinement.pressure_Pa > 0:
                self._start()
            end = lc.stop.max_steps + b.step
            while self.reason not in ("failed_before_loading", "confinement_not_reached"):
                n = min(lc.record_interval, end - b.step)
                if n <= 0:
                    break
                cycled = self._advance(n)
                strain = self.probe.strain()
                row = self.record(strain)
                self.prev = (b.step, strain)
                done = self.rule.update(lc.sign * strain, self._stress(row),
                                        row["kinetic_energy_nonaffine_J"],
                                        self.breaks.broken()) or cycled
                if done:
                    self.reason = done
                    break
        finally:
            self.hist.close()
            self.breaks.out.close()
            if self.plates_out is not None:
                self.plates_out.close()
            self.loop_time = time.perf_counter() - t_loop
        self.say(f"finished ({self.reason}) after {b.step} steps, {self.loop_time:.2f} s")
        return self.reason

    def finish(self):
        """final_state.npz and status.json (the last file the runtime writes)."""
        intact, force = self.b.bond_state()
        tmp = os.path.join(self.run_dir, "final_state.part.npz")
        names = [p.name for p in self.lc.plates]
        np.savez_compressed(tmp, pos=self.b.positions(), intact=intact, bond_force=force,
                            plate_name=np.array(names, dtype=str),
                            plate_point=np.array([self.b.plate_point(n) for n in names],
                                                 float).reshape(-1, 3))
        os.replace(tmp, os.path.join(self.run_dir, FINAL_STATE))
        if self.peak is not None:
            tmp = os.path.join(self.run_dir, "peak_state.part.npz")
            np.savez_compressed(tmp, **self.peak)
            os.replace(tmp, os.path.join(self.run_dir, PEAK_STATE))
        c = self.breaks.counts
        status = contract.RunStatus(
            schema=contract.SCHEMA_VERSION, engine=self.engine, stop_reason=self.reason,
            steps=int(self.b.step), timestep_s=float(self.b.dt),
            wall_time_s=time.perf_counter() - self.t0, loop_wall_time_s=self.loop_time,
            n_particles=int(len(self.spec["radius"])), n_bonds=int(len(self.spec["bond_i"])),
            bonds_broken_tension=int(c[0]), bonds_broken_compression=int(c[1]),
            bonds_broken_cluster=int(c[2]), break_checks=int(self.b.break_checks()),
            confinement_steps=int(self.confine_steps))
        contract.write(self.run_dir, status)
        return status


def clear_outputs(run_dir):
    """Remove status.json and result.json: a re-run is unfinished until it ends again."""
    for name in (contract.STATUS_FILE, "result.json"):
        path = os.path.join(run_dir, name)
        if os.path.exists(path):
            os.remove(path)
