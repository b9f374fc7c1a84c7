"""geodem's runtime inside YADE: build a bonded specimen, load it, log what breaks.

Imported by the ``driver.py`` of a run directory, under Debian's python3 with
YADE on ``PYTHONPATH`` (no ``yade`` executable, so no TCP/XMLRPC ports)::

    OMP_NUM_THREADS=1 PYTHONPATH=$(dpkg -L libyade | grep 'yade-double/py$') \\
        python3 driver.py

It reads only data files from the run directory (``specimen.npz``,
``loadcase.json``, ``params.json``; see docs/run_directory.md) and writes
``history.csv`` and ``breaks.csv`` as it runs, then ``final_state.npz`` and
``yade_status.json`` (geodem computes ``result.json`` from them). No
value from a scene is ever evaluated as code: everything arrives as numbers or
strings parsed by ``json``/``numpy``.

Modelling choices (the reference solver's, so that both engines agree):

- every bond is a ``CohFrictPhys`` created by ``utils.createInteraction`` and
  edited in place: ``kn = k``, ``ks = 0``, ``unp = r_i + r_j - L`` gives
  ``F = k (L - d)``; ``normalAdhesion = 1e30`` so YADE never breaks it, this
  module does (:mod:`geodem_yade_breakage`);
- new contacts get ``FrictPhys`` with ``kn = avg(Y r_i, Y r_j)``, ``Y = pi/2 E``,
  i.e. ``k = pi/2 E r_ij`` (Eq. 2); a broken bond becomes such a contact;
- Cundall local damping is ``NewtonIntegrator.damping`` (the reference solver
  copies it); the time step is ``params.timestep_s``.
"""
import json
import math
import os
import sys
import time

import numpy as np
from yade import (O, CohFrictMat, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb,
                  Bo1_Wall_Aabb, InteractionLoop, Ig2_Sphere_Sphere_ScGeom6D,
                  Ig2_Wall_Sphere_ScGeom, Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
                  Ip2_FrictMat_FrictMat_FrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
                  Law2_ScGeom_FrictPhys_CundallStrack, MatchMaker, NewtonIntegrator, PyRunner,
                  utils)

from geodem_signals import (BREAKS_COLUMNS as BREAK_COLUMNS, HISTORY_COLUMNS, FrameMotion,
                            MiddleStrain, frame_boundaries)
from geodem_stop import StopRule, breaks_needed, settle_failed
from geodem_yade_breakage import MODE_NAMES, BreakageEngine

EXIT_UNSTABLE = 3
EXIT_INPUT = 4


class InputError(Exception):
    """A run-directory file is missing or inconsistent."""


def load_inputs(run_dir):
    """Read specimen.npz, loadcase.json and params.json as plain data."""
    def need(name):
        path = os.path.join(run_dir, name)
        if not os.path.exists(path):
            raise InputError(f"{path} is missing")
        return path

    with np.load(need("specimen.npz"), allow_pickle=False) as d:
        spec = {k: d[k] for k in d.files}
    with open(need("loadcase.json")) as fh:
        loadcase = json.load(fh)
    with open(need("params.json")) as fh:
        params = json.load(fh)
    return spec, loadcase, params


class Boundary:
    """A loading group or platen: what moves, how, and how its force is read."""

    def __init__(self, name, kind, ids, velocity, inward, coord0):
        self.name, self.kind, self.ids = name, kind, ids
        self.velocity = np.asarray(velocity, float)
        self.inward = inward          # unit vector into the specimen
        self.coord0 = coord0          # position along the axis at t = 0


class Run:
    """One YADE simulation built from a run directory."""

    def __init__(self, run_dir):
        self.run_dir = run_dir
        self.spec, self.lc, self.params = load_inputs(run_dir)
        self.t_start = time.perf_counter()
        self.axis = int(self.lc.get("axis", 2))
        self.dt = float(self.params["timestep_s"])
        mat = self.params["material"]
        self.E = float(mat["youngs_modulus"])
        self.friction = float(mat.get("friction", 0.0))
        if self.friction != 0.0:
            # YADE's Coulomb contact has an elastic shear spring; the
            # reference's is viscously regularised: they would not agree.
            raise InputError("material.friction > 0 is not reproduced in YADE (the reference "
                             "solver's friction is viscously regularised); use friction = 0")
        self.n = len(self.spec["radius"])
        self.cluster = self.spec["cluster"].astype(np.int64)
        self.radius = self.spec["radius"].astype(np.float64)
        self.history_fh = self.breaks_fh = None
        self.broken_counts = {"tension": 0, "compression": 0, "cluster": 0}
        self.peak = (-np.inf, 0.0, 0)   # stress, strain (loading sense), step
        self.stop_reason = "max_steps"
        self.settle = int(self.lc.get("settle_steps", 0))
        self.last_row = None

    # -- building ---------------------------------------------------------
    def build(self):
        """Bodies, the exact bond network, loading frame and engines."""
        O.reset()
        O.dt = self.dt
        density = float(self.spec["density"])
        # One material for all spheres: bonds are set per interaction, new
        # contacts take young = pi/2 E (set after the bonds exist).
        mid = O.materials.append(CohFrictMat(
            young=self.E, poisson=1.0, frictionAngle=0.0,
            density=density, isCohesive=True, momentRotationLaw=False, label="spheres"))
        pos = self.spec["pos"]
        bodies = [utils.sphere((float(p[0]), float(p[1]), float(p[2])), float(r), material=mid)
                  for p, r in zip(pos, self.radius)]
        ids = O.bodies.append(bodies)
        if list(ids) != list(range(self.n)):
            raise InputError("YADE did not number the particles 0..N-1")
        self.walls = []
        self._platens(mid)
        ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=False,
                                                       setCohesionOnNewContacts=False)
        self.iloop = InteractionLoop(
            [Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Wall_Sphere_ScGeom()], [ip2],
            [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=False),
             Law2_ScGeom_FrictPhys_CundallStrack()])
        damp = self.params.get("damping", {"kind": "local", "coefficient": 0.0})
        if damp.get("kind", "local") not in ("local", "none"):
            raise InputError(f"damping.kind {damp.get('kind')!r}: YADE's bonds have no "
                             "dashpot; only 'local' (Cundall) or 'none' can be reproduced")
        lam = float(damp.get("coefficient", 0.0)) if damp.get("kind") == "local" else 0.0
        # The break check runs first in a step, on the positions after the
        # previous one, as in the reference solver.
        main = sys.modules["__main__"].__dict__
        main["_geodem_break_hook"] = self.break_hook
        # mode "none" (benchmarks, purely elastic runs): no PyRunner at all.
        check = [] if self.params.get("break_check", {}).get("mode") == "none" else [
            PyRunner(command="_geodem_break_hook()", iterPeriod=1, label="geodemBreak")]
        O.engines = check + [
            ForceResetter(),
            InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
            self.iloop,
            NewtonIntegrator(damping=lam, gravity=(0, 0, 0)),
        ]
        self._bonds()
        self._groups()
        # From now on new contacts are FrictPhys with k = pi/2 E r_ij.
        self.iloop.physDispatcher.functors = [Ip2_FrictMat_FrictMat_FrictPhys(
            kn=MatchMaker(algo="avg"), ks=MatchMaker(algo="avg"))]
        for m in O.materials:
            if m.label == "spheres":
                m.young = 0.5 * math.pi * self.E
        self._open_outputs()

    def _bonds(self):
        s = self.spec
        bi, bj = s["bond_i"].astype(np.int64), s["bond_j"].astype(np.int64)
        rest, kb = s["bond_rest_length"], s["bond_stiffness"]
        r = self.radius
        for b in range(len(bi)):
            i, j = int(bi[b]), int(bj[b])
            I = utils.createInteraction(i, j)
            ph = I.phys
            ph.kn = float(kb[b])
            ph.ks = 0.0
            ph.unp = float(r[i] + r[j] - rest[b])
            ph.normalAdhesion = 1e30
            ph.shearAdhesion = 1e30
            ph.cohesionBroken = False
            ph.unpMax = -1.0
            ph.momentRotationLaw = False
            ph.tangensOfFrictionAngle = 0.0
        prog = self.params.get("progressive", {})
        chk = self.params.get("break_check", {})
        mode = chk.get("mode", "adaptive")
        mode = "every" if mode == "none" else mode     # engine built but never called
        self.breakage = BreakageEngine(
            bi, bj, rest, kb, s["bond_f_tension"], s["bond_f_compression"],
            s["bond_breakable"], self.n, alpha=float(prog.get("alpha", 0.0)),
            bmax=float(prog.get("b", 4.0)), sum_variant=prog.get("variant", "product") == "sum",
            mode=mode, interval=int(chk.get("interval", 1 if mode == "every" else 10)),
            near_fraction=float(chk.get("near_fraction", 0.9)))
        self.bond_cluster = (self.cluster[bi] >= 0) & (self.cluster[bi] == self.cluster[bj])
        self.k_contact = 0.25 * math.pi * self.E * (r[bi] + r[bj])   # pi/2 E r_ij

    def _platens(self, mid):
        """Rigid planes (YADE ``Wall``) normal to a coordinate axis."""
        self.platen_bodies = {}
        for p in self.lc.get("platens", []):
            n = np.asarray(p["normal"], float)
            ax = int(np.argmax(np.abs(n)))
            if abs(abs(n[ax]) - np.linalg.norm(n)) > 1e-12 * np.linalg.norm(n):
                raise InputError(f"platen {p['name']!r}: YADE walls must be normal to an axis")
            scale = float(p.get("stiffness_scale", 1.0))
            # kn = avg(Y_wall r, Y r) = scale Y r needs Y_wall = (2 scale - 1) Y.
            if scale <= 0.5:
                raise InputError(f"platen {p['name']!r}: stiffness_scale must exceed 0.5 in YADE")
            wm = O.materials.append(CohFrictMat(
                young=(2.0 * scale - 1.0) * 0.5 * math.pi * self.E, poisson=1.0,
                frictionAngle=0.0, density=1000.0, isCohesive=False,
                label="platen_" + str(len(self.platen_bodies))))
            w = utils.wall(tuple(float(x) for x in p["point"]), axis=ax,
                           sense=int(np.sign(n[ax])), material=wm)
            w.state.vel = tuple(float(x) for x in p.get("velocity", (0, 0, 0)))
            wid = O.bodies.append(w)
            self.platen_bodies[p["name"]] = (wid, n / np.linalg.norm(n), p)

    def _groups(self):
        """Kinematic groups and platens as Boundary objects; the measured pair."""
        a = self.axis
        pos = self.spec["pos"]
        centre = 0.5 * (pos[:, a].min() + pos[:, a].max())
        self.boundaries = []
        self.group_mask = np.zeros(self.n, bool)
        mass = float(self.spec["density"]) * 4.0 / 3.0 * math.pi * self.radius ** 3
        for g in self.lc.get("groups", []):
            ids = np.asarray(g["particles"], dtype=np.int64)
            v = tuple(float(x) for x in g.get("velocity", (0, 0, 0)))
            for i in ids:
                b = O.bodies[int(i)]
                b.state.blockedDOFs = "xyzXYZ"
                b.state.vel = v
                b.state.angVel = (0, 0, 0)
            self.group_mask[ids] = True
            c0 = float(pos[ids, a].mean())
            inward = np.zeros(3)
            inward[a] = -1.0 if c0 > centre else 1.0
            self.boundaries.append(Boundary(g["name"], "group", ids, v, inward, c0))
        for name, (wid, n, p) in self.platen_bodies.items():
            self.boundaries.append(Boundary(name, "platen", wid, p.get("velocity", (0, 0, 0)),
                                            n, float(p["point"][a])))
        self.free_ids = [int(i) for i in np.nonzero(~self.group_mask)[0]]
        self.free_mass = mass[~self.group_mask]
        m = self.lc["measure"]
        src = "platen" if m.get("source") == "platen" else "group"
        cand = [b for b in self.boundaries if b.kind == src]
        meas = [b for b in cand if b.name == m["name"]]
        if not meas or len(cand) < 2:
            raise InputError(f"measure: no {src} {m['name']!r} with an opposite {src}")
        self.meas = meas[0]
        self.other = [b for b in cand if b is not self.meas][0]
        # Distance between the two boundaries along the axis: exactly linear
        # in time for kinematic boundaries, so strain needs no position read.
        self.gap0 = abs(self.meas.coord0 - self.other.coord0)
        sign = 1.0 if self.meas.coord0 > self.other.coord0 else -1.0
        self.gap_rate = sign * (self.meas.velocity[a] - self.other.velocity[a])
        self.length = float(m.get("length_m", self.gap0))
        # The load case chooses area_m2 (pi D t / 2 for the Brazilian test).
        self.stress_factor = 1.0 / float(m["area_m2"])
        # Strains of the middle third, measured as the reference engine does.
        self.frame = FrameMotion(pos[~self.group_mask, a], frame_boundaries(self.lc, pos))
        self.middle = MiddleStrain(pos, ~self.group_mask, a,
                                   m.get("lateral_axes", [k for k in range(3) if k != a]))
        self.sign = -1.0 if self.lc.get("kind") == "direct_tension" else 1.0

    # -- measuring ---------------------------------------------------------
    def positions(self):
        """(N, 3) particle centres; coordsAndDisplacements is ~30x faster than b.state.pos."""
        cols = [np.asarray(utils.coordsAndDisplacements(k)[0][:self.n]) for k in range(3)]
        return np.column_stack(cols)

    def kinetic_energy(self, nonaffine=False, moving=True):
        """Translational kinetic energy of the free particles (the reference's measures).

        ``nonaffine``: also the energy relative to the frame-following motion.
        """
        v = np.array([O.bodies[i].state.vel for i in self.free_ids], dtype=float).reshape(-1, 3)
        total = float(0.5 * (self.free_mass * (v * v).sum(axis=1)).sum())
        if not nonaffine:
            return total
        return total, self.frame.nonaffine_energy(v, self.free_mass, moving)

    def strain(self, step):
        """Axial strain after ``step`` steps: the frame moves only after the settle phase."""
        return -self.gap_rate * max(step - self.settle, 0) * self.dt / self.length

    def axial_force(self):
        """Force on the measuring boundary, positive when it is pushed outward."""
        b = self.meas
        if b.kind == "group":
            f = np.asarray(utils.sumForces([int(i) for i in b.ids], tuple(b.inward)))
            return -float(f)
        f = O.forces.f(b.ids)
        return -float(np.dot(np.asarray(f), b.inward))

    def record(self, step, pos=None, moving=True):
        if pos is None:
            pos = self.positions()
        if not np.isfinite(pos).all():
            raise FloatingPointError(f"non-finite positions at step {step}")
        force = self.axial_force()
        stress = force * self.stress_factor
        strain = self.strain(step)
        mid_axial, lat = self.middle.strains(pos)
        ke, ke_rel = self.kinetic_energy(nonaffine=True, moving=moving)
        c = self.broken_counts
        row = [step, step * self.dt, strain, mid_axial, lat, force, stress, c["tension"],
               c["compression"], c["cluster"], ke, ke_rel]
        self.history_fh.write(",".join(_fmt(v) for v in row) + "\n")
        self.history_fh.flush()
        self.last_row = row
        return strain, stress

    # -- breaking ----------------------------------------------------------
    def break_hook(self):
        """PyRunner body: run the check when due, turn broken bonds into contacts."""
        step = O.iter
        eng = self.breakage
        if not eng.due(step):
            return
        pos = self.positions()
        bonds, modes = eng.check(step, pos)
        if len(bonds) == 0:
            return
        strain = self.strain(step)
        lines = []
        for b, m in zip(bonds, modes):
            i, j = int(eng.bi[b]), int(eng.bj[b])
            I = O.interactions[i, j]
            ph = I.phys
            # As a contact: repulsive only, k = pi/2 E r_ij, erased by the
            # law once the spheres separate.
            ph.cohesionBroken = True
            ph.normalAdhesion = 0.0
            ph.shearAdhesion = 0.0
            ph.unp = 0.0
            ph.unpMax = 0.0
            ph.kn = float(self.k_contact[b])
            cl = bool(self.bond_cluster[b])
            self.broken_counts[MODE_NAMES[int(m)]] += 1
            if cl:
                self.broken_counts["cluster"] += 1
            c = 0.5 * (pos[i] + pos[j])
            lines.append(",".join(_fmt(v) for v in (
                step, step * self.dt, strain, int(b), i, j, MODE_NAMES[int(m)],
                c[0], c[1], c[2], int(cl))))
        self.breaks_fh.write("\n".join(lines) + "\n")
        self.breaks_fh.flush()

    # -- running -----------------------------------------------------------
    def _set_frame_velocity(self, moving):
        """Give the groups and platens their prescribed velocity, or stop them."""
        for b in self.boundaries:
            v = tuple(float(x) for x in b.velocity) if moving else (0.0, 0.0, 0.0)
            ids = [int(i) for i in b.ids] if b.kind == "group" else [int(b.ids)]
            for i in ids:
                O.bodies[i].state.vel = v

    def _open_outputs(self):
        self.history_fh = open(os.path.join(self.run_dir, "history.csv"), "w")
        self.history_fh.write(",".join(HISTORY_COLUMNS) + "\n")
        self.breaks_fh = open(os.path.join(self.run_dir, "breaks.csv"), "w")
        self.breaks_fh.write(",".join(BREAK_COLUMNS) + "\n")
        self.history_fh.flush()
        self.breaks_fh.flush()

    def run(self):
        """Advance in chunks of ``record_interval`` steps until the stop rule holds."""
        m = self.lc["measure"]
        an = self.lc["analysis"]
        n_breakable = int(np.sum(self.spec["bond_breakable"]))
        rule = StopRule(self.lc["stop"], an["dynamic_ratio"],
                        float(m["area_m2"]) * float(m["length_m"]),
                        breaks_needed(an["crack_initiation_fraction"], n_breakable))
        max_steps = rule.max_steps
        rec = max(1, int(self.lc.get("record_interval", 100)))
        t0 = time.perf_counter()
        if self.settle > 0:
            # Frame and platens at rest, as the reference engine does: an IL1
            # specimen settles into its preloaded equilibrium first.
            self._set_frame_velocity(False)
            for _ in range(self.settle):
                O.step()
            self._set_frame_velocity(True)
            self.middle.reset(self.positions())
            print(f"geodem_yade: settled {self.settle} steps: kinetic energy "
                  f"{self.kinetic_energy():.3e} J", flush=True)
            # The settled state is the first history row (strain 0), as the reference's.
            strain, stress = self.record(O.iter, moving=False)
            broken = self.broken_counts["tension"] + self.broken_counts["compression"]
            rule.update(0.0, self.sign * stress, self.last_row[-1], broken)
            if settle_failed(broken, n_breakable):
                self.stop_reason = "failed_before_loading"
        step = O.iter
        max_steps += self.settle
        while self.stop_reason != "failed_before_loading":
            k = min(rec, max_steps - step)
            if k <= 0:
                self.stop_reason = "max_steps"
                break
            # O.step() runs the engines synchronously (~1 us of overhead);
            # O.run(k, True) waits by polling and costs ~40 ms per call.
            for _ in range(k):
                O.step()
            step = O.iter
            strain, stress = self.record(step)
            # Stop rule in the loading sense (tension negated), as the reference.
            s, e = self.sign * stress, self.sign * strain
            if s > self.peak[0]:
                self.peak = (s, e, step)
            broken = self.broken_counts["tension"] + self.broken_counts["compression"]
            done = rule.update(e, s, self.last_row[-1], broken)
            if done:
                self.stop_reason = done
                break
        self.loop_time = time.perf_counter() - t0
        self.history_fh.close()
        self.breaks_fh.close()

    def status(self):
        """What the host needs to finish the run (it computes the metrics)."""
        c = self.broken_counts
        return {
            "engine": "yade",
            "stop_reason": self.stop_reason,
            "steps": int(O.iter),
            "timestep_s": self.dt,
            "wall_time_s": time.perf_counter() - self.t_start,
            "loop_wall_time_s": self.loop_time,
            "n_particles": self.n,
            "n_bonds": int(len(self.breakage.bi)),
            "bonds_broken_tension": c["tension"],
            "bonds_broken_compression": c["compression"],
            "break_checks": int(self.breakage.n_checks),
            "break_check_mode": self.breakage.mode,
            "break_check_interval": self.breakage.interval,
            "peak_step": int(self.peak[2]),
        }

    def save_final_state(self):
        """final_state.npz as the reference engine leaves it: pos, intact, bond_force."""
        pos = self.positions()
        eng = self.breakage
        d = np.sqrt(((pos[eng.bj] - pos[eng.bi]) ** 2).sum(axis=1))
        f = np.where(eng.intact, eng.k * (eng.rest - d), 0.0)
        tmp = os.path.join(self.run_dir, "final_state.part.npz")
        np.savez_compressed(tmp, pos=pos, intact=eng.intact, bond_force=f)
        os.replace(tmp, os.path.join(self.run_dir, "final_state.npz"))


def _fmt(v):
    if isinstance(v, (bool, np.bool_)):
        return str(int(v))
    if isinstance(v, (int, np.integer)):
        return str(int(v))
    if isinstance(v, str):
        return v
    return repr(float(v))


STATUS_FILE = "yade_status.json"


def write_status(run_dir, status):
    """yade_status.json, atomically: its presence marks a finished simulation.

    result.json (the metrics) is written by geodem on the host from the
    recorded history, the same code for every engine.
    """
    tmp = os.path.join(run_dir, STATUS_FILE + ".part")
    with open(tmp, "w") as fh:
        json.dump(status, fh, indent=2)
    os.replace(tmp, os.path.join(run_dir, STATUS_FILE))


def main(run_dir):
    """Build, run and write the outputs of ``run_dir``; return the exit code."""
    for name in ("result.json", STATUS_FILE):
        old = os.path.join(run_dir, name)
        if os.path.exists(old):
            os.remove(old)     # a re-run is unfinished until it ends again
    try:
        run = Run(run_dir)
        run.build()
    except (InputError, KeyError, ValueError) as exc:
        print(f"geodem_yade: input error: {exc}", file=sys.stderr, flush=True)
        return EXIT_INPUT
    print(f"geodem_yade: {run.n} particles, {len(run.breakage.bi)} bonds, "
          f"dt = {run.dt:.6g} s", flush=True)
    try:
        run.run()
    except FloatingPointError as exc:
        print(f"geodem_yade: UNSTABLE step={O.iter}: {exc}", file=sys.stderr, flush=True)
        return EXIT_UNSTABLE
    run.save_final_state()
    res = run.status()
    write_status(run_dir, res)
    print(f"geodem_yade: finished ({res['stop_reason']}) after {res['steps']} steps, "
          f"{res['wall_time_s']:.2f} s", flush=True)
    return 0


def bond_network():
    """Arrays (i, j, kn, rest_length) of the intact bonds now in YADE (for checks).

    The rest length is read back from the law's own state: ``L = r_i + r_j - unp``.
    """
    rows = []
    for I in O.interactions:
        ph = I.phys
        if type(ph).__name__ != "CohFrictPhys" or ph.cohesionBroken:
            continue
        i, j = sorted((I.id1, I.id2))
        ri, rj = O.bodies[i].shape.radius, O.bodies[j].shape.radius
        rows.append((i, j, ph.kn, ri + rj - ph.unp))
    rows.sort()
    a = np.array(rows, dtype=float).reshape(-1, 4)
    return a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2], a[:, 3]
