"""The reference solver's state and run loop.

:class:`Simulation` owns the arrays of one DEM system (particles, bonds,
walls, loading groups) and advances them in chunks of steps inside one numba
function, so that Python is only entered to record, rebuild the neighbour
list, or stop. Nothing here knows about packings or load cases: those drive a
Simulation through :meth:`Simulation.advance` and the public arrays.
"""
import math

import numba as nb
import numpy as np

from ..errors import UnstableRun
from ..runtime import laws
from ..runtime.breakage import initial_bond_counts
from . import bodies, fire, forces, gather, integrate, wall_forces
from .measure import contact_statistics
from .neighbors import bond_csr, build_neighbors
from .state import BondState, BreakLog, Control, Law, Neighbours, ParticleState, State, Stats
from .settings import Settings, auto_threads
from .twins import one_thread
from .walls import Walls

DONE = 0
REBUILD = 1
NONFINITE = 2
OVERLAP = 3
SPEED = 4


@nb.njit(cache=True)
def _advance(s, walls, law, ctl, nsteps, fire_st, clock):
    """Run up to ``nsteps`` steps of the state ``s``; return (steps done, status, detail value).

    ``walls`` is a :data:`~geodem.solver.walls.WallState`, ``law`` and
    ``ctl`` the :data:`~geodem.solver.state.Law` and
    :data:`~geodem.solver.state.Control` of this call; ``fire_st`` the FIRE
    state (read when ``ctl.fire``). ``clock[0]`` accumulates the simulated
    time (FIRE varies the step).
    """
    p, b, nl, stats = s.particles, s.bonds, s.neighbours, s.stats
    dt = ctl.dt
    has_bonds = b.i.shape[0] > 0
    has_walls = walls.kind.shape[0] > 0
    # Carried over from earlier calls: the criterion is relative to the rebuild.
    maxd2, maxdr = integrate.moved_since_rebuild(p.pos, nl.pos_ref, p.radius, nl.radius_ref)
    # derived from the masses, counts and strengths, which Python may have set
    integrate.inverse_masses(p)
    if has_bonds:
        forces.damaged_strengths(b, law)
    for k in range(nsteps):
        # Rebuild when some pair may have closed the skin: two particles
        # approach by at most 2 max|dx| + 2 max dr, a wall adds its travel.
        maxd = math.sqrt(maxd2)
        if 2.0 * (maxd + maxdr) >= nl.skin or maxd + maxdr + nl.wall_travel[0] >= nl.skin:
            return k, REBUILD, 0.0
        step = ctl.step0 + k
        check = ctl.break_every > 0 and step % ctl.break_every == 0
        if has_bonds and check and law.confinement > 0.0:
            # the option's strengths depend on the positions: at this step's
            forces.confinement_terms(p, b, law)
            forces.damaged_strengths(b, law)
        # The check is fused into the bond pass: break_bonds (which decides
        # which of the flagged bonds break, and logs them) runs only in a step
        # where some bond is at its strength; the bonds it breaks add nothing
        # to the gather that follows, their pairs being contacts from then.
        if has_bonds and gather.bond_forces(p, b, law, check, ctl.virial,
                                                 ctl.serial) > 0:
            forces.break_bonds(p, b, s.breaks, law, step)
            forces.damaged_strengths(b, law)
        gather.particle_forces(p, b, nl, law, stats, ctl.virial, ctl.serial, dt)
        if has_walls:
            wall_forces.wall_contacts(p, walls, nl, law, stats, dt)
        if ctl.growth_rate > 0.0:
            maxdr = integrate.grow(p.radius, p.mass, p.inv_mass, law.density, stats.contacts,
                                   stats.wall_contacts, ctl.count_walls, ctl.growth_rate,
                                   ctl.c_hat, dt, nl.radius_ref)
        if ctl.fire:
            dt, maxd2 = fire.step(p, fire_st, nl)
        else:
            maxd2 = integrate.leapfrog(p, nl, law, dt, ctl.serial)
        clock[0] += dt
        if has_walls:
            nl.wall_travel[0] += integrate.integrate_walls(walls, law, dt) * dt
        if (step + 1) % ctl.check_every == 0:
            bad, mo, mv = integrate.stability_scan(p.pos, p.vel, p.radius, stats.max_overlap, dt)
            if bad > 0:
                return k + 1, NONFINITE, bad
            if mo > ctl.max_overlap:
                return k + 1, OVERLAP, mo
            # the rule of every engine (geodem.runtime.stability); a global,
            # compiled in
            if mv > laws.MAX_STEP_TRAVEL:
                return k + 1, SPEED, mv
    return nsteps, DONE, 0.0


_NO_FIRE = np.zeros(5)


def _bodies(bodies, n):
    """The (N,) int32 body of each particle (-1: none) from ``bodies`` (None: none)."""
    if bodies is None:
        return np.full(n, -1, np.int32)
    b = np.ascontiguousarray(bodies, np.int32)
    if b.shape != (n,):
        raise ValueError(f"Simulation bodies: one body id per particle ({n}), got shape "
                         f"{b.shape}")
    return b

#: The damping names and their kernels' codes.
_DAMPING = {"none": integrate.DAMP_NONE, "local": integrate.DAMP_LOCAL,
            "viscous": integrate.DAMP_VISCOUS}
#: Where a broken bond's contact pushes from: whether from ``min(L, r_i + r_j)``.
_REST_CONTACT = {"surface": False, "rest_length": True}
def _view(group, name):
    """A read-only attribute for one array of the grouped state: the array itself, not a copy."""
    def get(self):
        return getattr(getattr(self.state, group), name)
    return property(get, doc=f"``state.{group}.{name}`` (callers may write into it)")


class Simulation:
    """A DEM system on the reference solver.

    The arrays live in :attr:`state` (a :data:`~geodem.solver.state.State`
    of named tuples that the kernels take whole) and in :attr:`walls`; the
    attributes ``pos``, ``vel``, ``bi``, ``intact``, ``nstart``, ... are
    those same arrays. Scalars (``dt``, ``growth_rate``, ``c_hat``, ...) are
    plain attributes, read at each :meth:`advance`.

    Parameters
    ----------
    pos, radius : arrays
        Particle centres (N, 3) and radii (N) [m]; copied.
    settings : geodem.solver.settings.Settings
        Material, damping, failure law and numerics (a load case's come from
        its contract, :meth:`Settings.from_params`). With ``virial`` off (a
        test of a bonded specimen: 5 ns a particle-step less on the granite
        example) :meth:`mean_pressure` raises.
    bonds : geodem.specimen.Bonds, optional
        The bond network (its stiffness and strengths are used as given).
    walls : Walls, optional
        Complete before the Simulation is made (its arrays are used in place).
    """

    pos = _view("particles", "pos")
    vel = _view("particles", "vel")
    omega = _view("particles", "omega")
    force = _view("particles", "force")
    torque = _view("particles", "torque")
    radius = _view("particles", "radius")
    mass = _view("particles", "mass")
    inv_mass = _view("particles", "inv_mass")
    group = _view("particles", "group")
    group_vel = _view("particles", "group_vel")
    bi = _view("bonds", "i")
    bj = _view("bonds", "j")
    rest = _view("bonds", "rest")
    kb = _view("bonds", "k")
    cb = _view("bonds", "c")
    ft = _view("bonds", "f_tension")
    fc = _view("bonds", "f_compression")
    breakable = _view("bonds", "breakable")
    intact = _view("bonds", "intact")
    bond_f = _view("bonds", "force")
    mode = _view("bonds", "mode")
    pressure = _view("bonds", "pressure")
    confinement_term = _view("bonds", "confinement")
    n_bonds = _view("bonds", "count")
    n_bonds0 = _view("bonds", "count0")
    pb_start = _view("bonds", "p_start")
    pb_partner = _view("bonds", "p_partner")
    pb_bond = _view("bonds", "p_bond")
    log_bond = _view("breaks", "bond")
    log_step = _view("breaks", "step")
    log_mode = _view("breaks", "mode")
    n_log = _view("breaks", "count")
    nstart = _view("neighbours", "start")
    nbr = _view("neighbours", "nbr")
    pw_i = _view("neighbours", "wall_i")
    pw_w = _view("neighbours", "wall_w")
    skin = _view("neighbours", "skin")
    pos_ref = _view("neighbours", "pos_ref")
    radius_ref = _view("neighbours", "radius_ref")
    wall_travel = _view("neighbours", "wall_travel")
    contacts = _view("stats", "contacts")
    wall_contacts = _view("stats", "wall_contacts")
    max_ov = _view("stats", "max_overlap")
    virial = _view("stats", "virial")

    @property
    def wall_force(self):
        """The particles' push on each wall at the last step (``walls.force``, (W, 3))."""
        return self.walls.force

    def __init__(self, pos, radius, settings, bonds=None, walls=None, bodies=None):
        if not isinstance(settings, Settings):
            raise TypeError("Simulation takes a geodem.solver.settings.Settings, not "
                            f"{type(settings).__name__}")
        s = self.settings = settings
        # set every time: numba's thread count is the process's, and an earlier
        # Simulation's setting must not decide this one's
        threads = int(s.threads) or auto_threads(len(radius))
        nb.set_num_threads(max(1, min(threads, nb.config.NUMBA_NUM_THREADS)))
        pos = np.array(pos, dtype=np.float64, order="C")
        radius = np.array(radius, dtype=np.float64)
        n = len(radius)
        self.n = n
        self.density = float(s.density)
        mass = laws.sphere_mass(self.density, radius)
        particles = ParticleState(pos, np.zeros((n, 3)), np.zeros((n, 3)), np.zeros((n, 3)),
                                  np.zeros((n, 3)), radius, mass, 1.0 / mass,
                                  np.zeros(n, np.int32), np.zeros((1, 3)),
                                  _bodies(bodies, n))
        self.gravity = tuple(float(g) for g in s.gravity)
        self.body_friction = float(s.body_friction)
        self.tangential_ratio = float(s.tangential_ratio)
        # whether two bodies may meet: the tangential springs' bookkeeping costs
        # nothing where they cannot
        body = particles.body
        self.has_bodies = laws.bodies_meet(body)
        self.E = float(s.youngs_modulus)
        self.mu = float(s.friction)
        self.damping_name = s.damping
        self.damping = _DAMPING[s.damping]
        self.lam = s.local_damping
        self.zeta = s.viscous_damping
        self.safety = float(s.timestep_safety)
        self.skin_fraction = float(s.skin)
        self.check_interval = int(s.check_interval)
        self.max_overlap = float(s.max_overlap)
        self.break_check_interval = int(s.break_check_interval)
        self.walls = walls if walls is not None else Walls()
        if self.has_bodies and (self.walls.friction > 0.0).any():
            # stones rest on a floor by the same spring with history as on each other
            self.walls.keep_shear(n)
        if self.walls.seated.any():
            # seated planes start relaxed against the particles as they are now
            self.walls.seat_on(pos, radius)
        self.resolution = forces.RESOLUTIONS[s.break_resolution]
        self.confinement_friction = float(s.confinement_friction)
        self.rest_contact = _REST_CONTACT[s.broken_contact]
        bond_state, breaks = self._bond_state(bonds, (s.alpha, s.b, s.variant), mass,
                                              s.bond_count)
        # zeroed again at each rebuild
        stats = Stats(np.zeros(n, np.int32), np.zeros(n, np.int32), np.zeros(n), np.zeros(n))
        self.state = State(particles, bond_state, breaks, None, stats)
        self.step = 0
        self.time = 0.0
        self.n_rebuilds = 0
        self.growth_rate = 0.0
        self.c_hat = np.inf
        self.count_wall_contacts = False
        self.track_virial = bool(s.virial)
        # whether steps ran since the virial was last summed
        self._virial_stale = False
        self.dt = float(s.timestep) if s.timestep is not None \
            else self.critical_timestep() * self.safety
        self._fire = None
        # size of the system at the start, to tell a blow-up from motion
        self._extent0 = float(np.ptp(pos, axis=0).max() + 2.0 * radius.max()) if n else 1.0
        self.rebuild()

    # -- set-up -----------------------------------------------------------
    def _bond_state(self, bonds, progressive, mass, bond_count):
        from ..specimen import Bonds
        b = bonds if bonds is not None else Bonds.empty()
        self.bonds = b
        bi, bj = b.i.copy(), b.j.copy()
        kb = b.stiffness.copy()
        m = len(b)
        if self.zeta > 0 and m:
            meff = mass[bi] * mass[bj] / (mass[bi] + mass[bj])
            cb = 2.0 * self.zeta * np.sqrt(kb * meff)
        else:
            cb = np.zeros(m)
        count0 = initial_bond_counts(bi, bj, b.breakable, self.n, bond_count).astype(np.int32)
        alpha, bmax, variant = progressive
        self.alpha, self.bmax = float(alpha), float(bmax)
        if variant not in ("product", "sum"):
            raise ValueError(f"progressive variant must be 'product' or 'sum', not {variant!r}")
        self.sum_variant = variant == "sum"
        p_start, p_mid, p_partner, p_bond = bond_csr(self.n, bi, bj)
        by_i = bool(np.all(bi[1:] >= bi[:-1]))
        i_first = np.searchsorted(bi, np.arange(self.n + 1)) if by_i else np.zeros(0, np.int64)
        bond_state = BondState(bi, bj, b.rest_length.copy(), kb, cb, b.f_tension.copy(),
                               b.f_compression.copy(), b.breakable.copy(), np.ones(m, bool),
                               np.zeros(m), np.zeros((m, 4)), np.zeros(m, np.int8),
                               count0.copy(), count0, p_start, p_mid, p_partner, p_bond,
                               i_first.astype(np.int64), np.tile([-np.inf, np.inf], (m, 1)),
                               np.zeros(self.n), np.zeros(m))
        breaks = BreakLog(np.zeros(m, np.int64), np.zeros(m, np.int64), np.zeros(m, np.int8),
                          np.zeros(1, np.int64))
        return bond_state, breaks

    def law(self):
        """Material, damping and Eq. 7/8 as the kernels take them (:data:`~.state.Law`)."""
        # A bed's particles do not spin: their bonds are normal-only, so a
        # sphere of a stone free to turn rolls through any friction at its
        # contacts (a tripod of three bonded spheres slid down a 15 degree
        # slope at mu = 0.5); a stone turns by its particles' translations.
        rotation = not self.has_bodies and (self.mu > 0.0
                                            or bool((self.walls.friction > 0.0).any()))
        return Law(self.E, self.mu, self.zeta, self.damping, self.lam, rotation,
                   self.density, self.alpha, self.bmax, self.sum_variant, self.resolution,
                   self.rest_contact, self.confinement_friction, self.gravity,
                   self.has_bodies, self.body_friction, self.tangential_ratio)

    def critical_timestep(self):
        """sqrt(m / k) of the lightest particle against its stiffest possible contact."""
        scale = float(self.walls.stiffness_scale.max()) if len(self.walls) else 0.0
        k = laws.stiffest_links(self.radius, self.E, scale, self.bi, self.bj, self.kb)
        return float(laws.oscillation_time(self.mass, k).min())

    def set_groups(self, group, group_velocity):
        """Assign particles to kinematic groups (0 = free) with velocities (G+1, 3)."""
        p = self.state.particles._replace(
            group=np.ascontiguousarray(group, np.int32),
            group_vel=np.ascontiguousarray(group_velocity, np.float64).reshape(-1, 3))
        self.state = self.state._replace(particles=p)

    def rebuild(self):
        """Rebuild the neighbour and wall-contact lists."""
        pos, radius = self.pos, self.radius
        skin = self.skin_fraction * float(radius.mean())
        start, nbr = build_neighbors(pos, radius, skin, self.pb_start, self.pb_partner)
        if len(self.walls):
            wall_i, wall_w = wall_forces.wall_pairs(pos, radius, skin, self.walls)
        else:
            wall_i = wall_w = np.zeros(0, np.int64)
        shear = np.zeros((len(nbr) if self.has_bodies else 0, 3))
        old = self.state.neighbours
        if self.has_bodies and old is not None and len(old.shear):
            bodies.carry_shear(old.start, old.nbr, old.shear, start, nbr, shear)
        nl = Neighbours(start, nbr, wall_i, wall_w, skin, pos.copy(), radius.copy(),
                        np.zeros(1), shear)
        self.state = self.state._replace(neighbours=nl)
        self.wall_contacts[:] = 0
        self.n_rebuilds += 1

    # -- running ----------------------------------------------------------
    def start_fire(self):
        """Relax by FIRE minimisation from now on (see :mod:`geodem.solver.fire`).

        FIRE moves frictionless particles only; it starts at the current
        ``dt`` and may grow the step to 0.4 sqrt(m_min / k_max), below the
        stability limit of a light particle with 12 stiff contacts.
        """
        if self.mu > 0.0:
            raise ValueError("FIRE relaxation needs frictionless contacts (friction = 0)")
        self._fire = fire.fire_state(self.dt, max(self.dt, 0.4 * self.critical_timestep()))

    def stop_fire(self):
        """Back to damped dynamics with the fixed step ``dt``."""
        if self._fire is not None:
            self._fire = None
            self.vel[:] = 0.0  # FIRE's velocities are not physical

    def relax_time_step(self):
        """The step FIRE uses now (``dt`` when FIRE is off)."""
        return float(self._fire[fire.DT]) if self._fire is not None else self.dt

    def advance(self, nsteps):
        """Advance ``nsteps`` steps.

        Raises
        ------
        UnstableRun
            On non-finite values, an overlap above ``max_overlap`` of a radius,
            or a particle moving more than a tenth of its radius in one step.
        """
        if self._fire is not None and self.growth_rate > 0.0:
            raise ValueError("particles cannot grow during FIRE relaxation")
        done = 0
        walls, law = self.walls.state(), self.law()
        fire_st = self._fire if self._fire is not None else _NO_FIRE
        clock = np.zeros(1)
        while done < nsteps:
            ctl = Control(self.step, float(self.dt), self.break_check_interval,
                          self.check_interval, self.max_overlap, float(self.growth_rate),
                          float(self.c_hat), bool(self.count_wall_contacts),
                          self._fire is not None, self.track_virial, one_thread())
            k, code, value = _advance(self.state, walls, law, ctl, nsteps - done, fire_st, clock)
            if k:
                self._virial_stale = not self.track_virial
            done += k
            self.step += k
            self.time += clock[0]
            clock[0] = 0.0
            if code == REBUILD:
                # A blow-up between two stability checks makes positions
                # non-finite and sends the list rebuild here first: report it
                # as the instability it is, not as a grid error.
                if not (np.isfinite(self.pos).all() and np.isfinite(self.vel).all()):
                    raise UnstableRun(self.step, "non-finite positions/velocities "
                                      f"(time step {self.dt:.3e} s)")
                extent = float(np.ptp(self.pos, axis=0).max())
                if extent > 1e4 * self._extent0:
                    raise UnstableRun(self.step, f"particles flew {extent:.3g} m apart "
                                      f"(time step {self.dt:.3e} s)")
                self.rebuild()
            elif code == NONFINITE:
                raise UnstableRun(self.step, f"{int(value)} non-finite position/velocity "
                                  f"components (time step {self.dt:.3e} s)")
            elif code == OVERLAP:
                raise UnstableRun(self.step, f"overlap reached {value:.3g} of a radius "
                                  f"(limit {self.max_overlap}); time step {self.dt:.3e} s is "
                                  "too large or the loading too fast")
            elif code == SPEED:
                raise UnstableRun(self.step, f"a particle moved {value:.3g} of its radius in "
                                  f"one step (time step {self.dt:.3e} s)")
        return done

    # -- measuring --------------------------------------------------------
    def breaks_since(self, start):
        """Break events logged from index ``start``: (bond, step, mode) arrays."""
        end = int(self.n_log[0])
        return (self.log_bond[start:end].copy(), self.log_step[start:end].copy(),
                self.log_mode[start:end].copy())

    def contact_stats(self):
        """Dict of unbonded contact statistics (overlaps, mean force)."""
        c, s_ov, m_ov, s_f = contact_statistics(self.pos, self.radius, self.nstart, self.nbr,
                                                self.bi, self.bj, self.intact)
        return {
            "n_contacts": int(c),
            "mean_overlap_over_radius": s_ov / c if c else 0.0,
            "max_overlap_over_radius": float(m_ov),
            # k is linear in r_ij: sum k delta = k(sum r_ij delta)
            "mean_contact_force": laws.contact_stiffness(self.E, s_f) / c if c else 0.0,
        }

    def kinetic_energy(self):
        return float(integrate.kinetic_energy(self.vel, self.mass, self.group))

    def mean_pressure(self, volume):
        """Mean stress from the virial of contacts and bonds, ``sum F d / 3V`` (0 before
        the first step: a packing's history starts from its dilute lattice)."""
        if not volume > 0:
            raise ValueError(f"mean_pressure: volume must be > 0, got {volume!r}")
        if self._virial_stale:
            raise RuntimeError("mean_pressure: the last steps ran with track_virial = False "
                               "(Settings(virial=False)), which does not sum the virial")
        return float(self.virial.sum() / (3.0 * volume))
