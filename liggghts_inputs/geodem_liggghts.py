"""geodem's LIGGGHTS backend: the run of a deck, driven through LIGGGHTS' C library.

Run by the ``driver.py`` of a run directory (``python3 driver.py``, or under
``mpirun -np N``). Everything that is not LIGGGHTS' -- the typed inputs, the
settle and confining phases, the signals, the break log, the stop rule, the
outputs and exit codes -- is the shared runtime ``geodem_runtime/`` beside it,
the same code the reference and YADE engines run. This module runs
``deck.in`` (the specimen, its contact law, groups and plates, written by
geodem's host), then steps it in chunks and, between chunks, does in numpy
what LIGGGHTS-PUBLIC 3.8 cannot:

- **Breakage and progressive failure** (Eq. 6-8):
  :class:`geodem_runtime.breakage.BreakageEngine` on the gathered positions.
  With ``break_check.mode = "every"`` and ``interval = 1`` (the reference's
  every-step check) the check is adaptive: every step while a bond is above
  ``near_fraction`` of its strength or one broke at the last check, otherwise
  every ``chunk_steps`` (``liggghts.json``); with ``interval > 1`` at the same
  steps as the reference. A broken bond's ``bond_coeff`` changes at once;
  it is purged from LIGGGHTS' bond lists (``delete_bonds``) once its
  particles have separated, at most ``purge_steps`` later, so that no bond
  whose partner has left a process's ghost region survives under MPI.
- **Bonded pairs are bonds, not contacts.** LIGGGHTS adds its contact force
  ``k_n (r_i + r_j - d)`` to an overlapping bonded pair (``special_bonds`` does
  not stop ``pair gran``). Each bond has a type of its own, so its harmonic
  coefficients are chosen per regime: where the pair overlaps, ``2K = k - k_n``
  and ``r0 = (k L - k_n s) / (k - k_n)`` (``s = r_i + r_j``), so that bond and
  contact together are the model's ``k (L - d)``; elsewhere ``K = k/2``,
  ``r0 = L``. A broken bond keeps a type while its particles touch, set so
  that the pair pushes by the model's contact law (``broken_contact``: from
  ``s``, or from ``min(L, s)``) with the exact ``k = pi/2 E r_ij`` instead of
  its radius class's ``k_n``. The regime is the one at the start of a chunk.
- **Local damping** is in the deck (``fix addforce`` of atom-style
  variables of the law, geodem_runtime.laws.local_damping, with the host's
  factors: ``liggghts_deck.damping_increments``); **glued groups** are ``fix setforce``
  groups moved by ``velocity set``; **plates** are meshes moved by
  ``fix move/mesh linear/variable``; **pressure plates** (the triaxial
  membrane) are ``fix mesh/surface/stress/servo`` meshes, one per plate,
  moved at a speed proportional to their net force (a massless plate of
  the reference's point mass's response time,
  :func:`liggghts_rules.servo_mobility`);
  ``set_confinement`` sets each servo's target and gain.

A bed (bodies meeting, ``liggghts_deck.body_types``): each stone's own atom types, so
that ``tangential history`` with a friction per pair of types is the reference's
Cundall-Strack spring between stones and on the frictional walls, and none within a
stone (whose bonded pairs' compensation stays normal only); ``fix gravity`` before the
damping; ``fix nve`` (no spin); load cycles by the plates' velocity variables.

Not built: seated platens and frictional contacts outside a bed, which the deck cannot
give the reference's law (refused as input errors). A sleeper (a finite
velocity-controlled plate) is a solid rectangle in the reference as LIGGGHTS' mesh is.
"""
import dataclasses
import os
import shutil
import sys
import tempfile

import numpy as np

from geodem_runtime import contract, loop
from geodem_runtime.breakage import BreakageEngine
from geodem_runtime.laws import bodies_meet, contact_stiffness, sphere_mass
from geodem_runtime.stability import instability
from liggghts_rules import (group_id, plate_id, servo_kp, servo_mobility,
                                           servo_speed_limit, servo_target, unsupported)
from liggghts_lib import Liggghts

#: A compensating bond whose slope would be 0 (k equal to k_n) gets this
#: fraction of k_n instead, with r0 far enough to give the same force: a
#: constant force to a relative error of this size per unit of d / r0.
SLOPE_FLOOR = 1e-9
#: A broken pair is purged once it is this fraction of the mean radius apart.
PURGE_GAP = 0.25


class InputError(Exception):
    """The inputs ask for something this deck cannot reproduce."""


def refuse_unsupported(lc, params, spec):
    """InputError for what the LIGGGHTS engine does not model (liggghts_rules)."""
    body = spec["body"] if "body" in spec else ()
    why = unsupported(lc, params, bodies_meet(body))
    if why:
        raise InputError(why)


class Compensation:
    """The harmonic coefficients that make each bonded pair's force the model's."""

    def __init__(self, spec, eng, params, model):
        r = spec["radius"].astype(np.float64)
        t = model["atom_type"].astype(np.int64) - 1
        kn = model["kn"]
        self.bi, self.bj = eng.bi, eng.bj
        self.s = r[eng.bi] + r[eng.bj]
        self.kn = kn[t[eng.bi], t[eng.bj]]
        self.kc = contact_stiffness(params.material.youngs_modulus, 0.5 * (r[eng.bi] + r[eng.bj]))
        self.k, self.L = eng.k, eng.rest
        # Where a broken pair's contact starts pushing.
        self.start = np.minimum(self.L, self.s) if params.broken_contact == "rest_length" \
            else self.s
        self.K = 0.5 * self.k            # what LIGGGHTS has now (data.lmp)
        self.r0 = self.L.copy()
        self.dead = np.zeros(len(self.k), bool)     # K = 0 for good: to be purged
        self.gap = PURGE_GAP * float(r.mean())

    def targets(self, d, intact):
        """(K, r0) of every bond for distances ``d`` and the intact mask."""
        on = d < self.s                         # LIGGGHTS' contact acts
        push = ~intact & (d < self.start)       # a broken pair's model contact acts
        a = np.where(intact, self.k * self.L, np.where(push, self.kc * self.start, 0.0))
        slope = np.where(intact, self.k, np.where(push, self.kc, 0.0))
        a = a - np.where(on, self.kn * self.s, 0.0)
        slope = slope - np.where(on, self.kn, 0.0)
        floor = SLOPE_FLOOR * self.kn
        flat = np.abs(slope) < floor
        slope = np.where(flat & (a != 0.0), floor, slope)
        with np.errstate(divide="ignore", invalid="ignore"):
            r0 = np.where(slope != 0.0, a / slope, self.s)
        return 0.5 * slope, r0

    def update(self, pos, intact):
        """bond_coeff commands for the bonds whose coefficients change; the bonds that die."""
        live = ~self.dead
        i, j = self.bi, self.bj
        d = np.sqrt(((pos[j] - pos[i]) ** 2).sum(axis=1))
        K, r0 = self.targets(d, intact)
        die = live & ~intact & (d > self.s + self.gap)
        K = np.where(die, 0.0, K)
        changed = np.nonzero(live & ((K != self.K) | (r0 != self.r0)))[0]
        self.K[changed] = K[changed]
        self.r0[changed] = r0[changed]
        self.dead |= die
        return ([f"bond_coeff {b + 1} {float(self.K[b])!r} {float(self.r0[b])!r}"
                 for b in changed], np.nonzero(die)[0])


class LiggghtsBackend(loop.BreakingBackend):
    """One LIGGGHTS run of a deck, as the shared loop sees it."""

    def __init__(self, lmp, spec, lc, params, opts, model):
        self.lmp, self.spec, self.lc, self.params, self.opts = lmp, spec, lc, params, opts
        self.dt = params.timestep_s
        self.n = len(spec["radius"])
        r = spec["radius"].astype(np.float64)
        self.mass = sphere_mass(float(spec["density"]), r)
        chk = params.break_check
        self.checking = chk.mode != "none"
        if chk.mode == "every" and chk.interval == 1:
            chk = dataclasses.replace(chk, mode="adaptive", interval=opts.chunk_steps)
        self.breakage = BreakageEngine.from_inputs(spec, dataclasses.replace(params,
                                                                             break_check=chk))
        self.comp = Compensation(spec, self.breakage, params, model)
        self.groups = {g.name: group_id(k) for k, g in enumerate(lc.groups)}
        self.plate_id = {p.name: plate_id(w) for w, p in enumerate(lc.plates)}
        moved = [p for p in lc.plates if p.control == "velocity"]
        self.point = {p.name: np.asarray(p.point, float) for p in moved}
        self.plate_v = {p.name: np.zeros(3) for p in moved}
        self.servos = {p.name: p for p in lc.pressure_plates}
        self.vel_max = servo_speed_limit(params, r)
        self.mobility = {p.name: servo_mobility(p, spec["pos"], r, params.material.youngs_modulus)
                         for p in lc.pressure_plates}
        self.free = loop.free_particles(lc, self.n)
        self.radius = r
        # judged between chunks too, not only at history rows: a run above the critical
        # time step grew LIGGGHTS' neighbour lists to 6 GB without reaching one
        self.check_every = max(1, int(params.solver.check_interval))
        self._next_stability = self.check_every
        self._step = 0
        self._pos_step = -1
        self._breaks = []
        self._pre = True            # the next run sets up (first run, after a purge)
        self.last_purge = 0
        self._purged = np.zeros(len(self.breakage.k), bool)
        self.n_commands = 0         # bond_coeff commands sent (for the log)
        self._targets = {}          # each servo plate's target force, once changed
        lmp.file("deck.in")
        if lmp.natoms() != self.n:
            raise InputError(f"LIGGGHTS read {lmp.natoms()} atoms, the specimen has {self.n}")
        # The frame moves from the start, as in the other engines (a settle
        # phase stops it first).
        self.set_frame_moving(True)
        self._coefficients()

    # -- what the shared loop reads -----------------------------------------
    @property
    def step(self):
        return self._step

    @property
    def time(self):
        return self._step * self.dt

    def advance(self, steps):
        end = self._step + steps
        while self._step < end:
            if self.checking and self.breakage.due(self._step):
                self._check()
            self._coefficients()
            self._purge()
            n = min(end - self._step, self.opts.chunk_steps, self._until_check())
            self.lmp.command(f"run {n} pre {'yes' if self._pre else 'no'} post no")
            self._pre = False
            for name, v in self.plate_v.items():
                self.point[name] = self.point[name] + v * (n * self.dt)
            self._step += n
            if self._step >= self._next_stability:
                self._next_stability = self._step + self.check_every
                why = instability(self.positions(), self.lmp.gather("v", 3), self.radius,
                                  self.dt)
                if why is not None:
                    raise loop.Unstable(self._step, why)

    def _until_check(self):
        eng = self.breakage
        if not self.checking:
            return self.opts.chunk_steps
        if eng.mode == "adaptive":
            return max(1, eng.next_check - self._step)
        return eng.interval - self._step % eng.interval

    def positions(self):
        if self._pos_step != self._step:
            self._pos = self.lmp.gather("x", 3)
            self._pos.setflags(write=False)
            self._pos_step = self._step
        return self._pos

    def velocities(self, index):
        return self.lmp.gather("v", 3)[np.asarray(index, np.int64)]

    def masses(self):
        return self.mass

    def group_force(self, name, axis):
        """The group's total force along ``axis`` (fix setforce's sum before zeroing), as one
        entry: the loop only sums."""
        return self.lmp.fix_vector(self.groups[name] + "_frame", 3)[axis:axis + 1]

    def plate_force(self, name):
        return self.lmp.fix_vector(self.plate_id[name], 3)

    def plate_point(self, name):
        if name in self.servos:        # the servo's centre of mass: its vector's 10th-12th
            return self.lmp.fix_vector(self.plate_id[name], 12)[9:12].copy()
        return self.point[name].copy()

    def set_frame_moving(self, moving):
        for g in self.lc.groups:
            self.set_group_velocity(g.name, g.velocity if moving else (0.0, 0.0, 0.0))
        for p in self.lc.plates:
            if p.name in self.plate_v:
                self.plate_v[p.name] = np.asarray(p.velocity, float) if moving \
                    else np.zeros(3)
        self._send_plate_velocities()

    def set_plate_velocity(self, name, velocity):
        self.plate_v[name] = np.asarray(velocity, float)
        self._send_plate_velocities()

    def _send_plate_velocities(self):
        # Redefined in the deck's order, so that every move/mesh finds its
        # variables where it left them (LIGGGHTS re-appends a redefined one).
        for p in self.lc.plates:
            if p.name in self.plate_v:
                pid, v = self.plate_id[p.name], self.plate_v[p.name]
                for a, x in zip("xyz", v):
                    self.lmp.command(f"variable {pid}_v{a} equal {float(x)!r}")

    def set_group_velocity(self, name, velocity):
        vx, vy, vz = (float(x) for x in velocity)
        self.lmp.command(f"velocity {self.groups[name]} set {vx!r} {vy!r} {vz!r} units box")

    def set_confinement(self, pressure):
        """Each pressure plate's servo target ``pressure x area`` and the gain that keeps
        its mobility (:func:`liggghts_rules.servo_kp`)."""
        for name, p in self.servos.items():
            target = servo_target(pressure * p.area_m2, p.pressure_Pa * p.area_m2)
            if self._targets.get(name) == target:
                continue
            self._targets[name] = target
            pid = self.plate_id[name]
            kp = servo_kp(target, self.vel_max, self.mobility[name])
            self.lmp.command(f"fix_modify {pid} servo/target_val {target!r}")
            self.lmp.command(f"fix_modify {pid} servo/ctrlParam {kp!r} 0.0 0.0")

    # -- between chunks -------------------------------------------------------
    def _check(self):
        bonds, modes = self.breakage.check(self._step, self.positions())
        self._breaks += [(int(b), self._step, int(m)) for b, m in zip(bonds, modes)]

    def _coefficients(self):
        cmds, _ = self.comp.update(self.positions(), self.breakage.intact)
        self.lmp.commands(cmds)
        self.n_commands += len(cmds)

    def _purge(self):
        """delete_bonds for the dead bonds not yet purged, at most every purge_steps."""
        comp = self.comp
        todo = np.nonzero(comp.dead & ~self._purged)[0]
        if not len(todo) or self._step - self.last_purge < self.opts.purge_steps:
            return
        for b in todo:
            self.lmp.command(f"delete_bonds all bond {int(b) + 1}")
        self.lmp.command("delete_bonds all stats remove")
        self._purged = comp.dead.copy()
        self.last_purge = self._step
        self._pre = True


def main(run_dir, mpi=False):
    """Build, run and write the outputs of ``run_dir``; return the exit code."""
    from liggghts_lib import unbuffered_stdout
    unbuffered_stdout()
    loop.clear_outputs(run_dir)
    lmp = None
    try:
        lc, params = contract.read_inputs(run_dir)
        opts = contract.read(run_dir, "liggghts.json")
        spec = loop.load_specimen(run_dir)
        with np.load(os.path.join(run_dir, "liggghts_model.npz")) as m:
            model = {k: m[k] for k in m.files}
        refuse_unsupported(lc, params, spec)
    except (contract.ParseError, InputError, KeyError, ValueError, OSError) as exc:
        print(f"geodem_liggghts: input error: {exc}", file=sys.stderr, flush=True)
        return loop.EXIT_INPUT
    os.chdir(run_dir)
    lmp = Liggghts(["-log", "none", "-echo", "none"], mpi=mpi)
    main_rank = lmp.rank == 0
    # Every rank takes the same decisions; only rank 0 writes the run directory.
    out_dir = run_dir if main_rank else tempfile.mkdtemp(prefix="geodem_rank")
    say = (lambda msg: print("geodem_liggghts: " + msg, flush=True)) if main_rank \
        else (lambda msg: None)
    try:
        try:
            backend = LiggghtsBackend(lmp, spec, lc, params, opts, model)
            run = loop.Loop(backend, lc, spec, out_dir, "liggghts", say=say)
            say(f"{backend.n} particles, {len(backend.breakage.bi)} bonds, dt = "
                f"{backend.dt:.6g} s, {lmp.size} process(es), chunks of at most "
                f"{opts.chunk_steps} steps")
            run.run()
        except loop.Unstable as exc:
            print(f"geodem_liggghts: UNSTABLE step={exc.step}: {exc}", file=sys.stderr,
                  flush=True)
            return loop.EXIT_UNSTABLE
        except InputError as exc:
            print(f"geodem_liggghts: input error: {exc}", file=sys.stderr, flush=True)
            return loop.EXIT_INPUT
        run.finish()            # final_state.npz: the host's final VTK files
        say(f"{backend.n_commands} bond_coeff changes (contact compensation and breaks)")
    finally:
        lmp.close()
        if not main_rank:
            shutil.rmtree(out_dir, ignore_errors=True)
    return loop.EXIT_OK
