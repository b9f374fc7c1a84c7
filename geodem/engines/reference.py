"""The reference engine: runs a run directory on geodem's own solver.

Three functions, as every engine: :func:`write` (the inputs), :func:`run`
(appends history.csv and breaks.csv while it goes, leaves the final state and
VTK files, writes result.json last) and :func:`parse`.
"""
import time
from pathlib import Path

import numpy as np

from ..analysis.stress_strain import broken_fraction
from ..errors import SceneError, UnstableRun
from ..runtime.signals import FrameMotion, MiddleStrain, frame_boundaries
from ..runtime.stop import StopRule, breaks_needed, settle_failed
from . import base

NAME = "reference"
MODE_NAMES = {1: "tension", 2: "compression"}


def write(specimen, loadcase, params, run_dir, scene_text=None):
    """Write the run directory's inputs (see :func:`geodem.engines.base.write_inputs`)."""
    return base.write_inputs(specimen, loadcase, params, run_dir, scene_text)


def parse(run_dir):
    """Read a run directory back (finished or not)."""
    res = base.parse_run_dir(run_dir)
    res.extra["engine"] = NAME
    return res


class _Probe:
    """Axial force, strain and lateral strain of a running Simulation, as the contract says."""

    def __init__(self, sim, loadcase, specimen):
        self.sim = sim
        self.axis = ax = int(loadcase["axis"])
        ms = loadcase["measure"]
        self.area = float(ms["area_m2"])
        self.length = float(ms["length_m"])
        self.source = ms["source"]
        if self.source == "group":
            groups = {g["name"]: np.asarray(g["particles"], np.int64) for g in loadcase["groups"]}
            self.mine = groups[ms["name"]]
            self.other = [v for k, v in groups.items() if k != ms["name"]][0]
            # The specimen pushes the measuring group away from the other one
            # when compressed: that sense counts positive.
            self.sense = np.sign(sim.pos[self.mine, ax].mean() - sim.pos[self.other, ax].mean())
        else:
            self.w = sim.walls.index(ms["name"])
            self.w_other = [k for k in range(len(sim.walls)) if k != self.w][0]
        self.d0 = self._distance()
        lat = ms.get("lateral_axes", [k for k in range(3) if k != ax])
        self.middle = MiddleStrain(sim.pos, sim.group == 0, ax, lat)
        self.free = np.nonzero(sim.group == 0)[0]
        self.frame = FrameMotion(sim.pos[self.free, ax], frame_boundaries(loadcase, sim.pos))

    def reset(self):
        """The current state is the undeformed one (after the settle phase)."""
        self.d0 = self._distance()
        self.middle.reset(self.sim.pos)

    def _distance(self):
        ax = self.axis
        if self.source == "group":
            return abs(self.sim.pos[self.mine, ax].mean() - self.sim.pos[self.other, ax].mean())
        w = self.sim.walls
        n = w.normal[self.w_other]
        return float(np.dot(w.point[self.w] - w.point[self.w_other], n))

    def force(self):
        if self.source == "group":
            return float(self.sense * self.sim.force[self.mine, self.axis].sum())
        w = self.sim.walls
        return float(-np.dot(self.sim.wall_force[self.w], w.normal[self.w]))

    def strain(self):
        return (self.d0 - self._distance()) / self.length

    def nonaffine_energy(self, moving=True):
        """Kinetic energy relative to the frame-following motion (:class:`FrameMotion`)."""
        f = self.free
        return self.frame.nonaffine_energy(self.sim.vel[f], self.sim.mass[f], moving)

    def middle_strains(self):
        """(axial, lateral) strain of the middle third (:class:`MiddleStrain`)."""
        return self.middle.strains(self.sim.pos)


def make_simulation(specimen, loadcase, params):
    """A :class:`~geodem.solver.simulation.Simulation` set up for the load case."""
    from ..solver.simulation import Simulation
    from ..solver.walls import PLANE, Walls

    mat, dmp, pr, sv = params["material"], params["damping"], params["progressive"], \
        params.get("solver", {})
    walls = Walls()
    for pl in loadcase.get("platens", []):
        walls.add(pl["name"], PLANE, pl["point"], pl["normal"], pl.get("stiffness_scale", 1.0),
                  velocity=pl["velocity"])
    kind = dmp["kind"]
    bc = params.get("break_check", {"mode": "every", "interval": 1})
    if bc.get("mode", "every") != "every":
        raise SceneError("params.break_check.mode", "the reference engine checks breakage "
                         "every `interval` steps (mode 'every')")
    p = specimen.particles
    sim = Simulation(p.pos, p.radius, mat["density"], mat["youngs_modulus"],
                     bonds=specimen.bonds, walls=walls, friction=mat.get("friction", 0.0),
                     damping=kind,
                     local_damping=dmp["coefficient"] if kind == "local" else 0.0,
                     viscous_damping=dmp["coefficient"] if kind == "viscous" else 0.0,
                     timestep_safety=sv.get("timestep_safety", 0.2), skin=sv.get("skin", 0.3),
                     progressive=(pr["alpha"], pr["b"], pr["variant"]),
                     check_interval=sv.get("check_interval", 100),
                     max_overlap=sv.get("max_overlap", 0.5), threads=sv.get("threads", 0),
                     break_check_interval=int(bc.get("interval", 1)))
    sim.dt = float(params["timestep_s"])
    groups = loadcase.get("groups", [])
    if groups:
        g = np.zeros(sim.n, np.int32)
        gv = np.zeros((len(groups) + 1, 3))
        for k, grp in enumerate(groups, start=1):
            g[np.asarray(grp["particles"], np.int64)] = k
            gv[k] = grp["velocity"]
        sim.set_groups(g, gv)
    return sim


class BreakLog:
    """Appends the solver's break events to breaks.csv and counts them by mode."""

    def __init__(self, path, sim, cluster):
        self.sim = sim
        self.cl_bond = (cluster[sim.bi] >= 0) & (cluster[sim.bi] == cluster[sim.bj])
        self.counts = np.zeros(3, np.int64)   # tension, compression, cluster
        self.n_logged = 0
        self.out = base.CsvAppender(path, base.BREAKS_COLUMNS)

    def log(self, prev_step, prev_strain, strain):
        """Write the breaks since the last call; the strain is interpolated by step."""
        sim = self.sim
        b, st, mode = sim.breaks_since(self.n_logged)
        self.n_logged += len(b)
        if not len(b):
            return
        i, j = sim.bi[b], sim.bj[b]
        c = 0.5 * (sim.pos[i] + sim.pos[j])
        # Constant frame speed: strain is linear in the step within a chunk.
        es = prev_strain + (strain - prev_strain) * (st - prev_step) / max(sim.step - prev_step, 1)
        self.out.write([[int(st[k]), st[k] * sim.dt, es[k], int(b[k]), int(i[k]), int(j[k]),
                         MODE_NAMES[int(mode[k])], c[k, 0], c[k, 1], c[k, 2],
                         int(self.cl_bond[b[k]])] for k in range(len(b))])
        self.counts[0] += int(np.sum(mode == 1))
        self.counts[1] += int(np.sum(mode == 2))
        self.counts[2] += int(np.sum(self.cl_bond[b]))

    def close(self):
        self.out.close()


def settle_frame_at_rest(sim, steps):
    """Advance ``steps`` with the frame and platens at rest, then give them their velocities back.

    An IL1 specimen releases its internal stress into its preloaded
    equilibrium before the loading starts.
    """
    gv, wv = sim.group_vel.copy(), sim.walls.velocity.copy()
    sim.group_vel[:] = 0.0
    sim.walls.velocity[:] = 0.0
    sim.advance(steps)
    sim.group_vel[:] = gv
    sim.walls.velocity[:] = wv


def history_row(sim, probe, strain, counts, moving=True):
    """One history.csv row (dict of :data:`~geodem.engines.base.HISTORY_COLUMNS`).

    ``moving = False`` for the settled state: the frame has not moved yet.
    """
    force = probe.force()
    mid_axial, lateral = probe.middle_strains()
    return {"step": sim.step, "time_s": sim.time, "axial_strain": strain,
            "axial_strain_mid": mid_axial, "lateral_strain": lateral,
            "axial_force_N": force, "axial_stress_Pa": force / probe.area,
            "bonds_broken_tension": int(counts[0]),
            "bonds_broken_compression": int(counts[1]),
            "bonds_broken_cluster": int(counts[2]),
            "kinetic_energy_J": sim.kinetic_energy(),
            "kinetic_energy_nonaffine_J": probe.nonaffine_energy(moving)}


def write_state_vtk(run_dir, tag, sim, cluster):
    """Particles (coloured by broken-bond fraction) and intact bonds at this moment."""
    from ..report.vtk import write_bonds, write_spheres
    frac = broken_fraction(sim.n, sim.bi, sim.bj, sim.intact)
    write_spheres(Path(run_dir) / f"particles_{tag}.vtu", sim.pos, sim.radius,
                  broken_fraction=frac, cluster=cluster, intact_bonds=sim.n_bonds,
                  group=sim.group)
    keep = sim.intact
    write_bonds(Path(run_dir) / f"bonds_{tag}.vtu", sim.pos, sim.bi[keep], sim.bj[keep],
                force=sim.bond_f[keep], breakable=sim.breakable[keep].astype(np.int8))


def run(run_dir, progress=False, callback=None, before_result=None, vtk=True):
    """Run a written run directory to its stop criterion.

    Parameters
    ----------
    run_dir : path
    progress : bool
        Show a progress bar (strain in the loading sense).
    callback : callable(sim, row), optional
        Called after every history row (tests use it to interrupt).
    before_result : callable(run_dir, metrics), optional
        Called before result.json is written (figures).
    vtk : bool
        Write VTK files at ``analysis.vtk_strains`` and at the end.

    Returns
    -------
    Result

    Raises
    ------
    UnstableRun
        The integration blew up; history.csv keeps what was recorded and no
        result.json is written.
    """
    from ..analysis.stress_strain import loading_sign
    run_dir = Path(run_dir)
    specimen, lc, params = base.read_inputs(run_dir)
    t0 = time.perf_counter()
    sim = make_simulation(specimen, lc, params)
    probe = _Probe(sim, lc, specimen)
    sign = loading_sign(lc["kind"])
    stop = lc["stop"]
    every = int(lc.get("record_interval", 100))
    vtk_strains = sorted(lc.get("analysis", {}).get("vtk_strains", []))
    cluster = specimen.particles.cluster
    ms = lc["measure"]
    an = lc["analysis"]
    rule = StopRule(stop, an["dynamic_ratio"], float(ms["area_m2"]) * float(ms["length_m"]),
                    breaks_needed(an["crack_initiation_fraction"], int(sim.breakable.sum())))
    reason = "max_steps"
    prev_step, prev_strain = 0, 0.0
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=1000, desc=f"{lc['kind']} ({NAME})", unit="‰ε_max", leave=False,
                   mininterval=1.0, disable=None)  # None: off when stderr is no terminal
    # Line-buffered: a killed run keeps its log up to the last line.
    log = open(run_dir / "log.txt", "a", buffering=1)
    log.write(f"reference engine: {sim.n} particles, {len(sim.bi)} bonds, dt = {sim.dt:.4e} s\n")
    hist = base.CsvAppender(run_dir / "history.csv", base.HISTORY_COLUMNS)
    breaks = BreakLog(run_dir / "breaks.csv", sim, cluster)
    counts = breaks.counts

    def record(strain, moving=True):
        breaks.log(prev_step, prev_strain, strain)
        row = history_row(sim, probe, strain, counts, moving)
        hist.write(row)
        if callback is not None:
            callback(sim, row)
        return row

    try:
        settle = int(lc.get("settle_steps", 0))
        if settle > 0:
            settle_frame_at_rest(sim, settle)
            probe.reset()
            log.write(f"settled {settle} steps: kinetic energy {sim.kinetic_energy():.3e} J\n")
            # The settled state is the history's first row (strain 0): the
            # preload, and the bonds lost before the loading.
            row = record(0.0, moving=False)
            prev_step = sim.step
            rule.update(0.0, sign * row["axial_stress_Pa"], row["kinetic_energy_nonaffine_J"],
                        int(counts[:2].sum()))
            if settle_failed(int(counts[:2].sum()), int(sim.breakable.sum())):
                reason = "failed_before_loading"
        while reason != "failed_before_loading":
            n = min(every, stop["max_steps"] + settle - sim.step)
            if n <= 0:
                break
            sim.advance(n)
            strain = probe.strain()
            row = record(strain)
            prev_step, prev_strain = sim.step, strain
            e, s = sign * strain, sign * row["axial_stress_Pa"]
            while vtk and vtk_strains and e >= vtk_strains[0]:
                write_state_vtk(run_dir, f"strain_{vtk_strains.pop(0):.5f}", sim, cluster)
            if bar is not None:
                bar.n = min(1000, int(1000 * e / stop["max_strain"]))
                bar.set_postfix(stress=f"{s / 1e6:.1f} MPa", breaks=int(counts[:2].sum()))
            done = rule.update(e, s, row["kinetic_energy_nonaffine_J"], int(counts[:2].sum()))
            if done:
                reason = done
                break
    except UnstableRun as exc:
        log.write(f"UNSTABLE: {exc}\n")
        raise
    finally:
        hist.close()
        breaks.close()
        if bar is not None:
            bar.close()
        log.close()
    wall = time.perf_counter() - t0
    np.savez_compressed(run_dir / base.FINAL_STATE, pos=sim.pos, intact=sim.intact,
                        bond_force=sim.bond_f)
    if vtk:
        write_state_vtk(run_dir, "final", sim, cluster)
    extra = {"engine": NAME, "wall_time_s": wall, "stop_reason": reason,
             "timestep_s": sim.dt, "steps": int(sim.step),
             "mean_bond_coordination": 2.0 * len(sim.bi) / sim.n}
    base.finish(run_dir, extra, before_result)
    return parse(run_dir)
