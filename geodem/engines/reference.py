"""The reference engine: runs a run directory on geodem's own solver, in-process.

What is its own is :class:`ReferenceBackend` (a
:class:`~geodem.solver.simulation.Simulation` seen through the shared
runtime's :class:`~geodem.runtime.loop.Backend`) and :func:`make_simulation`;
the run loop, measurements, break log, stop rule and status file are the
shared runtime's (:mod:`geodem.runtime.loop`), as in every engine.
"""
import platform
from pathlib import Path

import numpy as np

from .. import __version__
from ..errors import EngineNotFound, ParseError, SceneError, UnstableRun
from ..runtime import contract, loop
from . import rundir
from .interface import Engine, Profile


class ReferenceBackend(loop.Backend):
    """A Simulation as the shared loop reads it (arrays are the solver's own, read only)."""

    def __init__(self, sim, loadcase):
        self.sim = sim
        self.n = sim.n
        self.dt = sim.dt
        self.groups = {g.name: np.asarray(g.particles, np.int64) for g in loadcase.groups}
        # make_simulation numbers the groups 1.. in the load case's order
        self.group_index = {g.name: k for k, g in enumerate(loadcase.groups, start=1)}
        # name -> wall row, once: the probe reads every plate at each row and servo check
        self.wall_index = {name: w for w, name in enumerate(sim.walls.names)}
        self.pressure_plates = [(self.wall_index[p.name], p) for p in loadcase.pressure_plates]
        self._logged = 0
        self._stopped = None

    @property
    def step(self):
        return self.sim.step

    @property
    def time(self):
        return self.sim.time

    def advance(self, steps):
        self.sim.advance(steps)

    def positions(self):
        return self.sim.pos

    def velocities(self, index):
        return self.sim.vel[index]

    def masses(self):
        return self.sim.mass

    def group_force(self, name, axis):
        return self.sim.force[self.groups[name], axis]

    def plate_force(self, name):
        return self.sim.wall_force[self.wall_index[name]]

    def plate_point(self, name):
        return self.sim.walls.point[self.wall_index[name]]

    def set_frame_moving(self, moving):
        # Only the prescribed walls: a pressure plate's velocity is its state.
        from ..solver.walls import VELOCITY
        sim = self.sim
        driven = sim.walls.control == VELOCITY
        if not moving:
            self._stopped = sim.group_vel.copy(), sim.walls.velocity[driven].copy()
            sim.group_vel[:] = 0.0
            sim.walls.velocity[driven] = 0.0
        elif self._stopped is not None:
            sim.group_vel[:], sim.walls.velocity[driven] = self._stopped
            self._stopped = None

    def set_group_velocity(self, name, velocity):
        self.sim.group_vel[self.group_index[name]] = velocity

    def set_plate_velocity(self, name, velocity):
        self.sim.walls.velocity[self.wall_index[name]] = velocity

    def set_confinement(self, pressure):
        w = self.sim.walls
        for q, pl in self.pressure_plates:
            w.force_ext[q] = pressure * pl.area_m2 * np.asarray(pl.normal, float)

    def take_breaks(self):
        b, st, mode = self.sim.breaks_since(self._logged)
        self._logged += len(b)
        return b, st, mode

    def kinetic_energy(self):
        return self.sim.kinetic_energy()

    def bond_state(self):
        return self.sim.intact, self.sim.bond_f

    def break_checks(self):
        every = self.sim.break_check_interval
        # interval 0: break_check.mode = "none", never checked
        return -(-self.sim.step // every) if every > 0 and len(self.sim.bi) else 0


def read_inputs(run_dir):
    """(Specimen, LoadCase, Params) of a run directory."""
    from ..specimen import Specimen
    run_dir = Path(run_dir)
    if not (run_dir / "specimen.npz").exists():
        raise ParseError(f"{run_dir}: no specimen.npz (not a run directory?)")
    lc, params = rundir.contract_read(contract.read_inputs, str(run_dir))
    return Specimen.load(run_dir / "specimen.npz"), lc, params


def make_simulation(specimen, loadcase, params):
    """A :class:`~geodem.solver.simulation.Simulation` set up for the load case."""
    from ..solver.settings import Settings
    from ..solver.simulation import Simulation
    from ..solver.walls import PLANE, Wall, Walls

    walls = Walls()
    for pl in loadcase.plates:
        pressure = dict(pressure=pl.pressure_Pa, area=pl.area_m2, mass=pl.mass_kg) \
            if pl.control == "pressure" else {}
        finite = dict(half=pl.half_extents, tangent=pl.tangent) if pl.finite else {}
        walls.add(Wall(pl.name, PLANE, pl.point, pl.normal, pl.stiffness_scale,
                  velocity=pl.velocity, control=pl.control, friction=pl.friction,
                  seated=pl.seated, **pressure, **finite))
    p = specimen.particles
    try:
        settings = Settings.from_params(params)
    except ValueError as exc:
        raise SceneError("params.break_check.mode", str(exc)) from None
    sim = Simulation(p.pos, p.radius, settings, bonds=specimen.bonds, walls=walls,
                     bodies=p.body)
    if loadcase.groups:
        g = np.zeros(sim.n, np.int32)
        gv = np.zeros((len(loadcase.groups) + 1, 3))
        for k, grp in enumerate(loadcase.groups, start=1):
            g[np.asarray(grp.particles, np.int64)] = k
            gv[k] = grp.velocity
        sim.set_groups(g, gv)
    return sim


class _Extras:
    """The reference engine's own per-row extra: the progress bar."""

    def __init__(self, lc, progress, on_row):
        self.max_strain = lc.stop.max_strain
        self.on_row = on_row
        self.bar = None
        if progress:
            from tqdm import tqdm
            self.bar = tqdm(total=1000, desc=f"{lc.kind} (reference)", unit="‰ε_max",
                            leave=False, mininterval=1.0, disable=None)  # None: no tty, no bar

    def __call__(self, row, e):
        if self.on_row is not None:
            self.on_row(row, e)
        if self.bar is not None:
            self.bar.n = min(1000, int(1000 * e / self.max_strain))
            self.bar.set_postfix(stress=f"{row['axial_stress_Pa'] / 1e6:.1f} MPa",
                                 breaks=row["bonds_broken_tension"]
                                 + row["bonds_broken_compression"])

    def close(self):
        if self.bar is not None:
            self.bar.close()


class ReferenceEngine(Engine):
    """geodem's numba solver, in this process."""

    name = "reference"

    def profile(self):
        import importlib.metadata as md
        try:
            numba = md.version("numba")
        except md.PackageNotFoundError:
            raise EngineNotFound("numba is not installed (pip install numba)") from None
        return Profile(self.name, f"geodem {__version__}", "in-process",
                       f"numba {numba}, Python {platform.python_version()}")

    def write(self, specimen, loadcase, params, run_dir, scene_text=None):
        return rundir.write_inputs(specimen, loadcase, params, run_dir, scene_text)

    def execute(self, run_dir, progress=False, timeout=None, on_row=None):
        """Run in this process (``timeout`` is not supported and must be None)."""
        if timeout is not None:
            raise ValueError("the reference engine runs in-process: no timeout")
        run_dir = Path(run_dir)
        loop.clear_outputs(str(run_dir))
        specimen, lc, params = read_inputs(run_dir)
        sim = make_simulation(specimen, lc, params)
        spec = loop.load_specimen(str(run_dir))
        extras = _Extras(lc, progress, on_row)
        # Line-buffered: a killed run keeps its log up to the last line.
        with open(run_dir / "log.txt", "a", buffering=1) as log:
            log.write(f"reference engine: {sim.n} particles, {len(sim.bi)} bonds, "
                      f"dt = {sim.dt:.4e} s\n")
            run = loop.Loop(ReferenceBackend(sim, lc), lc, spec, str(run_dir), self.name,
                            on_row=extras, say=lambda msg: log.write(msg + "\n"))
            try:
                run.run()
            except (UnstableRun, loop.Unstable) as exc:
                log.write(f"UNSTABLE: {exc}\n")
                if isinstance(exc, loop.Unstable):
                    raise UnstableRun(exc.step, str(exc)) from None
                raise
            finally:
                extras.close()
        run.finish()


ENGINE = ReferenceEngine()
#: Module-level shortcut (scripts, tests): the engine's own method.
write = ENGINE.write
