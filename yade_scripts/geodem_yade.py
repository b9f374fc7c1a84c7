"""geodem's YADE backend: the bodies, bonds and stepping of a run, in YADE.

Imported by the ``driver.py`` of a run directory, under Debian's python3 with
YADE on ``PYTHONPATH`` (no ``yade`` executable, so no TCP/XMLRPC ports)::

    OMP_NUM_THREADS=1 PYTHONPATH=$(dpkg -L libyade | grep 'yade-double/py$') \\
        python3 driver.py

Everything that is not YADE's -- reading the typed inputs, the settle phase,
the signals, the break log, the stop rule, the outputs and exit codes -- is
the shared runtime ``geodem_runtime/`` beside it (geodem's
``geodem/runtime``), the same code the reference engine runs. This module
only creates bodies and interactions, steps, reads positions and forces, and
turns the bonds that the runtime's breakage engine (Eq. 6-8) flags into
contacts. No value from a scene is ever evaluated as code.

Modelling choices (the reference solver's, so that both engines agree):

- every bond is a ``CohFrictPhys`` created by ``utils.createInteraction`` and
  edited in place: ``kn = k``, ``ks = 0``, ``unp = r_i + r_j - L`` gives
  ``F = k (L - d)``; ``normalAdhesion = 1e30`` so YADE never breaks it, the
  runtime's :class:`~geodem_runtime.breakage.BreakageEngine` does;
- new contacts get ``FrictPhys`` with ``kn = avg(Y r_i, Y r_j)``, ``Y = pi/2 E``,
  i.e. ``k = pi/2 E r_ij`` (Eq. 2, ``geodem_runtime.laws``);
- a broken bond becomes such a contact (``broken_contact = "surface"``, and
  ``"rest_length"`` where ``L >= r_i + r_j``): its ``CohFrictPhys`` gets
  ``cohesionBroken = True``, ``normalAdhesion = 0``, ``unp = 0``, ``kn = k_ij``,
  so the law pushes with ``k_ij (r_i + r_j - d)`` and erases the interaction
  once the spheres separate;
- ``broken_contact = "rest_length"`` with ``L < r_i + r_j`` (IL0 pairs that
  overlap): the reference pushes with ``k_ij max(0, L - d)``. YADE's law
  cannot: with ``normalAdhesion = 0`` it would yield in tension and move
  ``unp`` (the reference point would ratchet). So the interaction stays a
  non-broken ``CohFrictPhys`` that never yields or breaks
  (``normalAdhesion = 1e30``, ``unp = r_i + r_j - L``, i.e. ``F = kn (L - d)``,
  marked ``fragile = False``), and the break hook switches ``kn`` between
  ``k_ij`` (``d < L``) and 0 (``d >= L``, no tension) every step, on the
  positions the law sees in that step (one ``positions()`` per step while such
  pairs exist; only the pairs whose state changed are touched);
- the break check runs at the start of a step (``PyRunner`` first among the
  engines) on the positions after the previous step, as in the reference
  solver, and a bond broken there is already a contact in that step's forces
  (the reference breaks, then computes the contacts); ``progressive.count``
  and ``break_check.resolution`` are the runtime's
  :class:`~geodem_runtime.breakage.BreakageEngine`'s;
- plates that are seated or have friction are not YADE walls but a Python
  engine with the reference's law (:mod:`geodem_yade_platens`);
- a pressure-controlled plate (the triaxial membrane, or one pressure wall per
  face) is a body of its own: a ``utils.box`` that never collides (no
  bounding functor, ``mask = 0``) with ``state.mass = mass_kg``, free only
  along its normal (``blockedDOFs``: the other two axes and all rotations),
  so that ``NewtonIntegrator`` moves it with the particles' Cundall damping
  exactly as the reference's ``integrate_walls`` (the leapfrog ``v += F/m
  dt``, ``x += v dt``; a blocked component gets no acceleration, where the
  reference projects the velocity on the normal). Its contacts are the
  reference's finite-plate law, ``k delta n`` with ``k = stiffness_scale
  pi/2 E r_i`` where the centre projects inside the rectangle, computed on
  the step's positions by the platen ``PyRunner`` (vectorised over candidate
  pairs, :class:`geodem_yade_platens.MembranePlates`), which adds each
  plate's reaction plus ``pressure x area`` along its normal to the plate
  body. The external force is ``pressure_Pa x area`` from the start, as in
  the reference (the settle phase runs with it), and ``set_confinement``
  changes it; ``set_frame_moving`` leaves the plates' velocities alone
  (dynamic state). Only axis-aligned, frictionless, unseated plates;
- every ``PyRunner`` has ``initRun = True``: without it YADE skips it at
  ``O.iter = 0``, where the reference already checks the bonds and pushes
  and moves its walls;
- Cundall local damping is ``NewtonIntegrator.damping`` (the reference solver
  copies it); the time step is ``params.timestep_s``.
"""
import math
import sys

import numpy as np
from yade import (O, CohFrictMat, ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb,
                  Bo1_Wall_Aabb, InteractionLoop, Ig2_Sphere_Sphere_ScGeom6D,
                  Ig2_Wall_Sphere_ScGeom, Ip2_CohFrictMat_CohFrictMat_CohFrictPhys,
                  Ip2_FrictMat_FrictMat_FrictPhys, Law2_ScGeom6D_CohFrictPhys_CohesionMoment,
                  Law2_ScGeom_FrictPhys_CundallStrack, MatchMaker, NewtonIntegrator, PyRunner,
                  utils)

from geodem_runtime import contract, loop
from geodem_yade_platens import MembranePlates, PythonPlates, handled_here
from geodem_runtime.breakage import BreakageEngine
from geodem_runtime.laws import bodies_meet, contact_stiffness, sphere_mass
from yade_rules import unsupported


class InputError(Exception):
    """The inputs ask for something YADE cannot reproduce."""


class YadeBackend(loop.BreakingBackend):
    """One YADE simulation built from a run directory's typed inputs."""

    def __init__(self, spec, lc, params):
        self.spec, self.lc, self.params = spec, lc, params
        self.dt = params.timestep_s
        self.E = params.material.youngs_modulus
        self.n = len(spec["radius"])
        self.radius = spec["radius"].astype(np.float64)
        # the stones of a bed (specimen format 3; older files have none)
        self.body = np.asarray(spec["body"], np.int64) if "body" in spec \
            else np.full(self.n, -1, np.int64)
        self.bodies = bodies_meet(self.body)
        why = unsupported(params, lc, self.bodies)
        if why:
            raise InputError(why)
        self.mass = sphere_mass(float(spec["density"]), self.radius)
        self.breakage = BreakageEngine.from_inputs(spec, params)
        r, bi, bj = self.radius, self.breakage.bi, self.breakage.bj
        self.k_contact = contact_stiffness(self.E, 0.5 * (r[bi] + r[bj]))
        # Broken bonds that push from their rest length (module docstring),
        # and whether their kn is on now.
        self.keeps_rest = (np.asarray(self.breakage.rest < r[bi] + r[bj])
                           & (params.broken_contact == "rest_length"))
        self.rest_bonds = np.zeros(0, np.int64)
        self.rest_on = np.zeros(0, bool)
        self.n_toggles = 0          # kn switches of rest-length contacts (for checks)
        self.groups = {g.name: np.asarray(g.particles, np.int64) for g in lc.groups}
        self.free = loop.free_particles(lc, self.n)
        self._breaks = []           # (bond, step, mode) since the last take_breaks
        self.build()

    # -- building ---------------------------------------------------------
    def build(self):
        """Bodies, the exact bond network, loading frame and engines."""
        O.reset()
        self._pos_iter = -1             # positions() reads the new bodies
        O.dt = self.dt
        y = contact_stiffness(self.E, 1.0)      # Y: k = Y r_ij
        # One material for all spheres: bonds are set per interaction, new
        # contacts take young = Y (set after the bonds exist).
        mats = self._sphere_materials()
        pos = self.spec["pos"]
        bodies = [utils.sphere((float(p[0]), float(p[1]), float(p[2])), float(r),
                               material=mats[k])
                  for p, r, k in zip(pos, self.radius, self._material_index())]
        if list(O.bodies.append(bodies)) != list(range(self.n)):
            raise InputError("YADE did not number the particles 0..N-1")
        if self.bodies:
            # a bed's particles do not spin (the reference's Simulation.law)
            for b in bodies:
                b.state.blockedDOFs = "XYZ"
        self._plates(y)
        ip2 = Ip2_CohFrictMat_CohFrictMat_CohFrictPhys(setCohesionNow=False,
                                                       setCohesionOnNewContacts=False)
        iloop = InteractionLoop(
            [Ig2_Sphere_Sphere_ScGeom6D(), Ig2_Wall_Sphere_ScGeom()], [ip2],
            [Law2_ScGeom6D_CohFrictPhys_CohesionMoment(always_use_moment_law=False),
             Law2_ScGeom_FrictPhys_CundallStrack()])
        d = self.params.damping
        lam = d.coefficient if d.kind == "local" else 0.0
        # The break check runs first in a step, on the positions after the
        # previous one, as in the reference solver.
        sys.modules["__main__"].__dict__["_geodem_break_hook"] = self.break_hook
        sys.modules["__main__"].__dict__["_geodem_platens"] = self.plates_hook
        # mode "none" (benchmarks, purely elastic runs): no PyRunner at all.
        # initRun: a PyRunner skips the first step (O.iter 0) without it, where
        # the reference solver already checks, and moves and pushes its walls.
        check = [] if self.params.break_check.mode == "none" else [
            PyRunner(command="_geodem_break_hook()", iterPeriod=1, initRun=True,
                     label="geodemBreak")]
        # Seated or frictional plates and the membrane's pressure plates act
        # after the interactions, before the integrator (geodem_yade_platens).
        platens = [PyRunner(command="_geodem_platens()", iterPeriod=1, initRun=True,
                            label="geodemPlatens")] \
            if len(self.py_plates) or len(self.membrane) else []
        gravity = tuple(float(g) for g in self.params.gravity)
        O.engines = check + [ForceResetter(),
                             InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Wall_Aabb()]),
                             iloop] + platens + [NewtonIntegrator(damping=lam,
                                                                  gravity=gravity)]
        self._bonds()
        self._glue_groups()
        # From now on new contacts are FrictPhys with k = Y r_ij.
        iloop.physDispatcher.functors = [Ip2_FrictMat_FrictMat_FrictPhys(
            kn=MatchMaker(algo="avg"), ks=MatchMaker(algo="avg"),
            **({"frictAngle": self._friction_angles()} if self.bodies else {}))]
        for m in self.sphere_mats:
            O.materials[m].young = y

    def _material_index(self):
        """Each particle's index into :meth:`_sphere_materials`' list (its body's, or 0)."""
        if not self.bodies:
            return np.zeros(self.n, np.int64)
        return np.searchsorted(self.body_ids, self.body)

    def _sphere_materials(self):
        """The particles' materials: one, or one a body where bodies meet, so that a
        MatchMaker gives their contacts the bodies' friction and none within a body
        (:meth:`_friction_angles`). ``poisson`` is YADE's ks / kn: the bodies'
        ``tangential_ratio`` (FrictPhys' ks = avg(E r poisson)); a rock's contacts have
        no friction, so its ks is never read."""
        ratio = float(self.params.bodies.tangential_ratio) if self.bodies else 1.0
        self.body_ids = np.unique(self.body) if self.bodies else np.zeros(1, np.int64)
        self.sphere_mats = [O.materials.append(CohFrictMat(
            young=self.E, poisson=ratio, frictionAngle=0.0, density=float(self.spec["density"]),
            isCohesive=True, momentRotationLaw=False,
            label="spheres" if k == 0 else f"spheres_{k}"))
            for k in range(len(self.body_ids))]
        return self.sphere_mats

    def _friction_angles(self):
        """A MatchMaker of the contacts' friction angles where bodies meet: atan(mu) of the
        bodies' friction between two bodies, none within one, each wall's
        own against every body (YADE's FrictPhys takes tan of it: mu to rounding)."""
        matches = [(m, m, 0.0) for m in self.sphere_mats]
        for wm, mu in self.wall_friction:
            matches += [(wm, m, math.atan(mu)) for m in self.sphere_mats]
        return MatchMaker(matches=matches, algo="val",
                          val=math.atan(float(self.params.bodies.friction)))

    def _bonds(self):
        s, r = self.spec, self.radius
        for b in range(len(self.breakage.bi)):
            i, j = int(s["bond_i"][b]), int(s["bond_j"][b])
            ph = utils.createInteraction(i, j).phys
            ph.kn = float(s["bond_stiffness"][b])
            ph.ks = 0.0
            ph.unp = float(r[i] + r[j] - s["bond_rest_length"][b])
            ph.normalAdhesion = 1e30
            ph.shearAdhesion = 1e30
            ph.cohesionBroken = False
            ph.unpMax = -1.0
            ph.momentRotationLaw = False
            ph.tangensOfFrictionAngle = 0.0

    def _plates(self, y):
        """Rigid planes (YADE ``Wall``) normal to a coordinate axis; seated or
        frictional ones in Python (:mod:`geodem_yade_platens`); pressure plates
        as bodies of their own (:meth:`_pressure_plates`)."""
        self.plate_ids = {}
        self.wall_friction = []      # (material, mu) of the YADE walls (a bed's MatchMaker)
        for p in self.lc.plates:
            if p.control == "pressure" or (p.control == "velocity"
                                           and handled_here(p, self.bodies)):
                continue
            if p.control != "velocity":
                raise InputError(f"plate {p.name!r}: control {p.control!r} is not built in "
                                 "YADE")
            if p.finite:
                raise InputError(f"plate {p.name!r}: a finite velocity-controlled plate is "
                                 "not built in YADE (only pressure plates may be finite)")
            n = np.asarray(p.normal, float)
            ax = int(np.argmax(np.abs(n)))
            if abs(abs(n[ax]) - 1.0) > 1e-12:
                raise InputError(f"plate {p.name!r}: YADE walls must be normal to an axis")
            # kn = avg(Y_wall r, Y r) = scale Y r needs Y_wall = (2 scale - 1) Y.
            if p.stiffness_scale <= 0.5:
                raise InputError(f"plate {p.name!r}: stiffness_scale must exceed 0.5 in YADE")
            # a bed's walls (bodies meeting) take YADE's Cundall-Strack law, the
            # reference's spring with history there: ks = ratio kn, friction by
            # _friction_angles
            ratio = float(self.params.bodies.tangential_ratio) if self.bodies else 1.0
            wm = O.materials.append(CohFrictMat(
                young=(2.0 * p.stiffness_scale - 1.0) * y, poisson=ratio, frictionAngle=0.0,
                density=1000.0, isCohesive=False, label="plate_" + str(len(self.plate_ids))))
            # every wall's, frictionless ones too: the MatchMaker's fallback is the
            # friction between bodies
            self.wall_friction.append((wm, float(p.friction)))
            w = utils.wall(tuple(p.point), axis=ax, sense=int(np.sign(n[ax])), material=wm)
            w.state.vel = tuple(p.velocity)
            self.plate_ids[p.name] = O.bodies.append(w)
        self.py_plates = PythonPlates([p for p in self.lc.plates if p.control == "velocity"
                                       and handled_here(p, self.bodies)],
                                      np.asarray(self.spec["pos"], float), self.radius,
                                      self.mass, self.E, self.dt)
        self._pressure_plates()

    def _pressure_plates(self):
        """Each pressure plate a body: a box that never collides (no bounding functor,
        ``mask = 0``) of the plate's mass, translating along its normal only
        (``blockedDOFs``: the other two axes and every rotation), so that the
        NewtonIntegrator moves it as the reference's ``integrate_walls`` does
        (leapfrog, Cundall damping per component: the blocked components have
        no acceleration, and the reference projects them away). Its contacts
        and pressure are :class:`geodem_yade_platens.MembranePlates`'."""
        plates = self.lc.pressure_plates
        ids = []
        if plates:
            bm = O.materials.append(CohFrictMat(young=self.E, poisson=1.0, frictionAngle=0.0,
                                                density=1000.0, isCohesive=False,
                                                label="pressure_plates"))
        for p in plates:
            n = np.asarray(p.normal, float)
            ax = int(np.argmax(np.abs(n)))
            if abs(abs(n[ax]) - 1.0) > 1e-12 or np.count_nonzero(n) != 1:
                raise InputError(f"plate {p.name!r}: a pressure plate must be normal to a "
                                 "coordinate axis in YADE")
            if p.friction != 0.0 or p.seated:
                raise InputError(f"plate {p.name!r}: a pressure plate must be frictionless "
                                 "and not seated in YADE")
            # The box's size is only for viewers (the plate's rectangle): no
            # bound, no interactions.
            ext = np.full(3, float(self.radius.mean()))
            ext[ax] = 1e-3 * ext[ax]
            if p.finite:
                t = np.asarray(p.tangent, float)
                if np.count_nonzero(t) != 1:
                    raise InputError(f"plate {p.name!r}: a finite pressure plate's tangent "
                                     "must be a coordinate axis in YADE")
                a1 = int(np.argmax(np.abs(t)))
                ext[a1], ext[3 - ax - a1] = p.half_extents
            b = utils.box(tuple(float(x) for x in p.point), tuple(float(x) for x in ext),
                          material=bm, fixed=False)
            b.mask = 0
            b.state.mass = float(p.mass_kg)
            b.state.blockedDOFs = "xyz".replace("xyz"[ax], "") + "XYZ"
            v = float(np.dot(p.velocity, n))
            b.state.vel = tuple(float(x) for x in v * n)
            b.state.angVel = (0.0, 0.0, 0.0)
            ids.append(O.bodies.append(b))
        self.membrane = MembranePlates(plates, ids, self.radius, self.E,
                                       skin=0.5 * float(self.radius.max()))

    def _glue_groups(self):
        for g in self.lc.groups:
            for i in g.particles:
                b = O.bodies[int(i)]
                b.state.blockedDOFs = "xyzXYZ"
                b.state.vel = tuple(g.velocity)
                b.state.angVel = (0, 0, 0)

    # -- what the shared loop reads -----------------------------------------
    @property
    def step(self):
        return O.iter

    @property
    def time(self):
        return O.iter * self.dt

    def advance(self, steps):
        # O.step() runs the engines synchronously (~1 us of overhead);
        # O.run(k, True) waits by polling and costs ~40 ms per call.
        for _ in range(steps):
            O.step()

    def positions(self):
        """(N, 3) centres, read-only; coordsAndDisplacements is ~30x faster than b.state.pos.

        Read once per step: the break hook, the platen engine and the loop's
        record all see the positions of one ``O.iter`` (only the integrator,
        last in a step, moves the bodies).
        """
        self._read_bodies()
        return self._pos

    def _read_bodies(self):
        """Positions of every body (particles, then walls and pressure plates) at this
        ``O.iter``, once."""
        if self._pos_iter != O.iter:
            self._all = np.column_stack([np.asarray(utils.coordsAndDisplacements(k)[0])
                                         for k in range(3)])
            self._all.setflags(write=False)
            self._pos = self._all[:self.n]
            self._pos_iter = O.iter

    def plates_hook(self):
        """PyRunner body after the InteractionLoop: the Python platens' and the membrane's
        contacts on this step's positions (:mod:`geodem_yade_platens`)."""
        pos = self.positions()
        if len(self.py_plates):
            self.py_plates.apply(pos)
        if len(self.membrane):
            self.membrane.apply(pos, self._all[self.membrane.ids])

    def velocities(self, index):
        return np.array([O.bodies[int(i)].state.vel for i in index], float).reshape(-1, 3)

    def masses(self):
        return self.mass

    def group_force(self, name, axis):
        return np.array([O.forces.f(int(i))[axis] for i in self.groups[name]], float)

    def plate_force(self, name):
        if name in self.membrane.index:
            # the contacts' push only, not the plate's own pressure force
            return self.membrane.force[self.membrane.index[name]].copy()
        if name in self.py_plates.names:
            return self.py_plates.force[self.py_plates.names.index(name)].copy()
        return np.asarray(O.forces.f(self.plate_ids[name]), float)

    def plate_point(self, name):
        if name in self.membrane.index:
            return np.asarray(O.bodies[int(self.membrane.ids[self.membrane.index[name]])]
                              .state.pos, float)
        if name in self.py_plates.names:
            return self.py_plates.point[self.py_plates.names.index(name)].copy()
        return np.asarray(O.bodies[self.plate_ids[name]].state.pos, float)

    def set_frame_moving(self, moving):
        # Only the groups and the prescribed plates: a pressure plate's
        # velocity is its dynamic state (as in the reference engine).
        for g in self.lc.groups:
            v = tuple(g.velocity) if moving else (0.0, 0.0, 0.0)
            for i in g.particles:
                O.bodies[int(i)].state.vel = v
        for p in self.lc.plates:
            if p.name in self.plate_ids:
                O.bodies[self.plate_ids[p.name]].state.vel = tuple(p.velocity) if moving \
                    else (0.0, 0.0, 0.0)
        self.py_plates.set_moving(moving)

    def set_plate_velocity(self, name, velocity):
        v = tuple(float(x) for x in velocity)
        if name in self.plate_ids:
            O.bodies[self.plate_ids[name]].state.vel = v
        elif name in self.py_plates.names:
            self.py_plates.set_velocity(name, v)
        else:
            raise InputError(f"plate {name!r}: only a velocity-controlled plate turns "
                             "(load cycles)")

    def set_group_velocity(self, name, velocity):
        v = tuple(float(x) for x in velocity)
        for i in self.groups[name]:
            O.bodies[int(i)].state.vel = v

    def set_confinement(self, pressure):
        self.membrane.set_pressure(float(pressure))

    # -- breaking ----------------------------------------------------------
    def break_hook(self):
        """PyRunner body, first in every step: the check when due, broken bonds into
        contacts, and the rest-length contacts' kn for this step's positions."""
        step = O.iter
        eng = self.breakage
        due = eng.due(step)
        if not due and not len(self.rest_bonds):
            return
        pos = self.positions()
        if due:
            bonds, modes = eng.check(step, pos)
            for b, m in zip(bonds, modes):
                self._to_contact(int(b))
                self._breaks.append((int(b), step, int(m)))
            kept = bonds[self.keeps_rest[bonds]]
            if len(kept):
                self.rest_bonds = np.concatenate([self.rest_bonds, kept])
                self.rest_on = np.concatenate([self.rest_on, np.zeros(len(kept), bool)])
        if len(self.rest_bonds):
            self._switch_rest_contacts(pos)

    def _to_contact(self, b):
        eng = self.breakage
        ph = O.interactions[int(eng.bi[b]), int(eng.bj[b])].phys
        if self.keeps_rest[b]:
            # Still the bond's CohFrictPhys (unp = r_i + r_j - L, adhesion
            # 1e30), now with the contact's stiffness, switched on by
            # _switch_rest_contacts while d < L.
            ph.fragile = False
            ph.kn = 0.0
            return
        # As a contact: repulsive only, k = Y r_ij, erased by the law once
        # the spheres separate.
        ph.cohesionBroken = True
        ph.normalAdhesion = 0.0
        ph.shearAdhesion = 0.0
        ph.unp = 0.0
        ph.unpMax = 0.0
        ph.kn = float(self.k_contact[b])

    def _switch_rest_contacts(self, pos):
        """kn = k_ij where d < L, 0 elsewhere, for the rest-length contacts (vectorised;
        only the pairs whose state changed are touched)."""
        eng = self.breakage
        rb = self.rest_bonds
        i, j = eng.bi[rb], eng.bj[rb]
        d = np.sqrt(((pos[j] - pos[i]) ** 2).sum(axis=1))
        on = d < eng.rest[rb]
        for q in np.nonzero(on != self.rest_on)[0]:
            O.interactions[int(i[q]), int(j[q])].phys.kn = \
                float(self.k_contact[rb[q]]) if on[q] else 0.0
        self.n_toggles += int((on != self.rest_on).sum())
        self.rest_on = on


def main(run_dir):
    """Build, run and write the outputs of ``run_dir``; return the exit code."""
    loop.clear_outputs(run_dir)
    try:
        lc, params = contract.read_inputs(run_dir)
        spec = loop.load_specimen(run_dir)
        backend = YadeBackend(spec, lc, params)
        run = loop.Loop(backend, lc, spec, run_dir, "yade",
                        say=lambda msg: print("geodem_yade: " + msg, flush=True))
    except (contract.ParseError, InputError, KeyError, ValueError) as exc:
        print(f"geodem_yade: input error: {exc}", file=sys.stderr, flush=True)
        return loop.EXIT_INPUT
    print(f"geodem_yade: {backend.n} particles, {len(backend.breakage.bi)} bonds, "
          f"dt = {backend.dt:.6g} s", flush=True)
    try:
        run.run()
    except loop.Unstable as exc:
        print(f"geodem_yade: UNSTABLE step={exc.step}: {exc}", file=sys.stderr, flush=True)
        return loop.EXIT_UNSTABLE
    run.finish()
    if backend.keeps_rest.any():
        print(f"geodem_yade: {len(backend.rest_bonds)} broken bonds push from their rest "
              f"length; {backend.n_toggles} switches of their kn", flush=True)
    return loop.EXIT_OK


def bond_network():
    """Arrays (i, j, kn, rest_length) of the intact bonds now in YADE (for checks).

    The rest length is read back from the law's own state: ``L = r_i + r_j - unp``.
    Rest-length contacts of broken bonds (``fragile = False``) are not bonds.
    """
    rows = []
    for I in O.interactions:
        ph = I.phys
        if type(ph).__name__ != "CohFrictPhys" or ph.cohesionBroken or not ph.fragile:
            continue
        i, j = sorted((I.id1, I.id2))
        ri, rj = O.bodies[i].shape.radius, O.bodies[j].shape.radius
        rows.append((i, j, ph.kn, ri + rj - ph.unp))
    rows.sort()
    a = np.array(rows, dtype=float).reshape(-1, 4)
    return a[:, 0].astype(np.int64), a[:, 1].astype(np.int64), a[:, 2], a[:, 3]
