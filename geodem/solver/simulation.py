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
from . import fire, forces, integrate
from .measure import contact_statistics
from .neighbors import bond_csr, build_neighbors
from .walls import Walls

DONE = 0
REBUILD = 1
NONFINITE = 2
OVERLAP = 3
SPEED = 4


@nb.njit(cache=True)
def _advance(nsteps, step0, dt, pos, vel, omega, force, torque, radius, mass, density, group,
             group_vel, E, mu, zeta, damping, lam, use_rotation,
             bi, bj, rest, kb, cb, ft, fc, breakable, intact, n_bonds, n_bonds0, alpha, bmax,
             sum_variant, break_every, bond_f, bond_n, bond_fd, mode, log_bond, log_step,
             log_mode, n_log,
             nstart, nbr, nbond, pb_start, pb_bond, skin, pos_ref, radius_ref,
             pw_i, pw_w, wtype, wpoint, wnormal, wvel, wkscale, wradius, wt1, wt2, whalf,
             wmass, wfext, wall_force, wall_travel,
             contacts, wcontacts, max_ov, virial,
             grow_rate, c_hat, count_walls, check_every, max_overlap, fire_on, fire_st, clock):
    """Run up to ``nsteps`` steps; return (steps done, status code, detail value).

    ``clock[0]`` accumulates the simulated time (FIRE varies the step).
    """
    n_bonds_total = bi.shape[0]
    # Carried over from earlier calls: the criterion is relative to the rebuild.
    maxd2, maxdr = integrate.moved_since_rebuild(pos, pos_ref, radius, radius_ref)
    for s in range(nsteps):
        # Rebuild when some pair may have closed the skin: two particles
        # approach by at most 2 max|dx| + 2 max dr, a wall adds its travel.
        maxd = math.sqrt(maxd2)
        if 2.0 * (maxd + maxdr) >= skin or maxd + maxdr + wall_travel[0] >= skin:
            return s, REBUILD, 0.0
        step = step0 + s
        if n_bonds_total > 0:
            forces.bond_spring_dashpot(pos, vel, bi, bj, rest, kb, cb, intact, bond_f, bond_n,
                                       bond_fd)
            if break_every > 0 and step % break_every == 0:
                nb_new = forces.bond_breakage_check(pos, bi, bj, rest, kb, ft, fc, breakable,
                                                    intact, n_bonds, n_bonds0, alpha, bmax,
                                                    sum_variant, mode)
                if nb_new > 0:
                    # Serial and in bond order: deterministic, and the counts
                    # used above are those at the start of the step.
                    for b in range(n_bonds_total):
                        if mode[b] != 0:
                            intact[b] = False
                            bond_f[b] = 0.0
                            bond_fd[b] = 0.0
                            n_bonds[bi[b]] -= 1
                            n_bonds[bj[b]] -= 1
                            k = n_log[0]
                            log_bond[k] = b
                            log_step[k] = step
                            log_mode[k] = mode[b]
                            n_log[0] = k + 1
        forces.particle_forces(pos, vel, omega, radius, mass, E, mu, zeta, nstart, nbr, nbond,
                               intact, pb_start, pb_bond, bi, bond_f, bond_n, bond_fd, force,
                               torque, contacts, max_ov, virial)
        if wtype.shape[0] > 0:
            forces.wall_contacts(pos, vel, radius, mass, E, zeta, pw_i, pw_w, wtype, wpoint,
                                 wnormal, wvel, wkscale, wradius, wt1, wt2, whalf, force,
                                 wall_force, wcontacts, max_ov)
        if grow_rate > 0.0:
            maxdr = integrate.grow(radius, mass, density, contacts, wcontacts, count_walls,
                                   grow_rate, c_hat, dt, radius_ref)
        if fire_on:
            dt, maxd2 = fire.step(pos, vel, force, mass, group, group_vel, fire_st, pos_ref)
        else:
            maxd2 = integrate.leapfrog(pos, vel, omega, force, torque, mass, radius, group,
                                       group_vel, damping, lam, use_rotation, dt, pos_ref)
        clock[0] += dt
        if wtype.shape[0] > 0:
            vmax = 0.0
            for w in range(wtype.shape[0]):
                if wmass[w] > 0.0:
                    for k in range(3):
                        wvel[w, k] += (wall_force[w, k] + wfext[w, k]) / wmass[w] * dt
                sp = 0.0
                for k in range(3):
                    wpoint[w, k] += wvel[w, k] * dt
                    sp += wvel[w, k] * wvel[w, k]
                vmax = max(vmax, math.sqrt(sp))
            wall_travel[0] += vmax * dt
        if (step + 1) % check_every == 0:
            bad, mo, mv = integrate.stability_scan(pos, vel, radius, max_ov, dt)
            if bad > 0:
                return s + 1, NONFINITE, bad
            if mo > max_overlap:
                return s + 1, OVERLAP, mo
            if mv > 0.1:
                return s + 1, SPEED, mv
    return nsteps, DONE, 0.0


_NO_FIRE = np.zeros(5)


class Simulation:
    """A DEM system on the reference solver.

    Parameters
    ----------
    pos, radius : arrays
        Particle centres (N, 3) and radii (N) [m]; copied.
    density : float
        [kg/m^3].
    youngs_modulus : float
        E of Eq. 2 for unbonded contacts and walls [Pa].
    bonds : geodem.model.Bonds, optional
        The bond network (its stiffness and strengths are used as given).
    walls : Walls, optional
    friction : float
        Coulomb coefficient of unbonded contacts (0: no tangential force, no rotation).
    damping : {"local", "viscous", "none"}
    local_damping : float
        Cundall coefficient.
    viscous_damping : float
        Critical damping ratio of every contact, bond and wall dashpot.
    timestep_safety : float
        ``dt = safety * sqrt(m_min / k_max)``.
    skin : float
        Verlet skin as a fraction of the mean radius.
    progressive : tuple (alpha, b, variant), optional
        Eq. 7/8; ``alpha = 0`` switches damage off (no bookkeeping).
    check_interval, max_overlap : stability checks (see SolverSection).
    threads : int
        numba threads (0 = all).
    """

    def __init__(self, pos, radius, density, youngs_modulus, bonds=None, walls=None,
                 friction=0.0, damping="local", local_damping=0.7, viscous_damping=0.0,
                 timestep_safety=0.2, skin=0.3, progressive=(0.0, 4.0, "product"),
                 check_interval=100, max_overlap=0.5, threads=0, break_check_interval=1):
        if threads:
            nb.set_num_threads(min(int(threads), nb.config.NUMBA_NUM_THREADS))
        self.pos = np.array(pos, dtype=np.float64, order="C")
        self.radius = np.array(radius, dtype=np.float64)
        n = len(self.radius)
        self.n = n
        self.density = float(density)
        self.mass = self.density * (4.0 / 3.0) * np.pi * self.radius ** 3
        self.vel = np.zeros((n, 3))
        self.omega = np.zeros((n, 3))
        self.force = np.zeros((n, 3))
        self.torque = np.zeros((n, 3))
        self.group = np.zeros(n, np.int32)
        self.group_vel = np.zeros((1, 3))
        self.E = float(youngs_modulus)
        self.mu = float(friction)
        self.damping_name = damping
        self.damping = {"none": 0, "local": 1, "viscous": 2}[damping]
        self.lam = float(local_damping) if damping == "local" else 0.0
        self.zeta = float(viscous_damping) if damping == "viscous" else 0.0
        self.safety = float(timestep_safety)
        self.skin_fraction = float(skin)
        self.check_interval = int(check_interval)
        self.max_overlap = float(max_overlap)
        self.break_check_interval = int(break_check_interval)
        self.walls = walls if walls is not None else Walls()
        self.wall_force = np.zeros((len(self.walls), 3))
        self.wall_travel = np.zeros(1)
        self._set_bonds(bonds, progressive)
        self.contacts = np.zeros(n, np.int32)
        self.wall_contacts = np.zeros(n, np.int32)  # zeroed again at each rebuild
        self.max_ov = np.zeros(n)
        self.virial = np.zeros(n)
        self.step = 0
        self.time = 0.0
        self.n_rebuilds = 0
        self.growth_rate = 0.0
        self.c_hat = np.inf
        self.count_wall_contacts = False
        self.dt = self.critical_timestep() * self.safety
        self._fire = None
        # size of the system at the start, to tell a blow-up from motion
        self._extent0 = float(np.ptp(self.pos, axis=0).max() + 2.0 * self.radius.max()) if n else 1.0
        self.rebuild()

    # -- set-up -----------------------------------------------------------
    def _set_bonds(self, bonds, progressive):
        from ..model import Bonds
        b = bonds if bonds is not None else Bonds.empty()
        self.bonds = b
        self.bi, self.bj = b.i.copy(), b.j.copy()
        self.rest = b.rest_length.copy()
        self.kb = b.stiffness.copy()
        self.ft, self.fc = b.f_tension.copy(), b.f_compression.copy()
        self.breakable = b.breakable.copy()
        self.intact = np.ones(len(b), bool)
        m = len(b)
        if self.zeta > 0 and m:
            meff = self.mass[self.bi] * self.mass[self.bj] / (self.mass[self.bi] + self.mass[self.bj])
            self.cb = 2.0 * self.zeta * np.sqrt(self.kb * meff)
        else:
            self.cb = np.zeros(m)
        self.n_bonds0 = b.coordination(self.n).astype(np.int32)
        self.n_bonds = self.n_bonds0.copy()
        alpha, bmax, variant = progressive
        self.alpha, self.bmax = float(alpha), float(bmax)
        if variant not in ("product", "sum"):
            raise ValueError(f"progressive variant must be 'product' or 'sum', not {variant!r}")
        self.sum_variant = variant == "sum"
        self.bond_f = np.zeros(m)
        self.bond_fd = np.zeros(m)
        self.bond_n = np.zeros((m, 3))
        self.mode = np.zeros(m, np.int8)
        self.log_bond = np.zeros(m, np.int64)
        self.log_step = np.zeros(m, np.int64)
        self.log_mode = np.zeros(m, np.int8)
        self.n_log = np.zeros(1, np.int64)
        self.pb_start, self.pb_partner, self.pb_bond = bond_csr(self.n, self.bi, self.bj)

    def critical_timestep(self):
        """sqrt(m / k) of the lightest particle against its stiffest possible contact."""
        rmax = self.radius.max()
        k_contact = 0.5 * np.pi * self.E * 0.5 * (self.radius + rmax)
        k = k_contact
        if len(self.walls):
            k = np.maximum(k, self.walls.stiffness_scale.max() * 0.5 * np.pi * self.E * self.radius)
        if len(self.kb):
            kbmax = np.zeros(self.n)
            np.maximum.at(kbmax, self.bi, self.kb)
            np.maximum.at(kbmax, self.bj, self.kb)
            k = np.maximum(k, kbmax)
        return float(np.sqrt(self.mass / k).min())

    def set_groups(self, group, group_velocity):
        """Assign particles to kinematic groups (0 = free) with velocities (G+1, 3)."""
        self.group = np.ascontiguousarray(group, np.int32)
        self.group_vel = np.ascontiguousarray(group_velocity, np.float64).reshape(-1, 3)

    def rebuild(self):
        """Rebuild the neighbour and wall-contact lists."""
        skin = self.skin_fraction * float(self.radius.mean())
        self.skin = skin
        self.nstart, self.nbr, self.nbond = build_neighbors(
            self.pos, self.radius, skin, self.pb_start, self.pb_partner, self.pb_bond)
        w = self.walls
        if len(w):
            self.pw_i, self.pw_w = forces.wall_pairs(self.pos, self.radius, skin, w.kind,
                                                     w.point, w.normal, w.radius)
        else:
            self.pw_i = self.pw_w = np.zeros(0, np.int64)
        self.wall_contacts[:] = 0
        self.pos_ref = self.pos.copy()
        self.radius_ref = self.radius.copy()
        self.wall_travel[0] = 0.0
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
        w = self.walls
        use_rot = self.mu > 0.0
        fire_st = self._fire if self._fire is not None else _NO_FIRE
        clock = np.zeros(1)
        while done < nsteps:
            k, code, value = _advance(
                nsteps - done, self.step, self.dt, self.pos, self.vel, self.omega, self.force,
                self.torque, self.radius, self.mass, self.density, self.group, self.group_vel,
                self.E, self.mu, self.zeta, self.damping, self.lam, use_rot,
                self.bi, self.bj, self.rest, self.kb, self.cb, self.ft, self.fc, self.breakable,
                self.intact, self.n_bonds, self.n_bonds0, self.alpha, self.bmax,
                self.sum_variant, self.break_check_interval, self.bond_f, self.bond_n,
                self.bond_fd, self.mode, self.log_bond, self.log_step, self.log_mode,
                self.n_log, self.nstart, self.nbr, self.nbond, self.pb_start, self.pb_bond,
                self.skin, self.pos_ref, self.radius_ref, self.pw_i, self.pw_w, w.kind,
                w.point, w.normal, w.velocity, w.stiffness_scale, w.radius, w.t1, w.t2, w.half,
                w.mass, w.external_force, self.wall_force, self.wall_travel,
                self.contacts, self.wall_contacts, self.max_ov, self.virial,
                self.growth_rate, self.c_hat, self.count_wall_contacts, self.check_interval,
                self.max_overlap, self._fire is not None, fire_st, clock)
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
                                                self.nbond, self.intact)
        return {
            "n_contacts": int(c),
            "mean_overlap_over_radius": s_ov / c if c else 0.0,
            "max_overlap_over_radius": float(m_ov),
            "mean_contact_force": 0.5 * np.pi * self.E * s_f / c if c else 0.0,
        }

    def kinetic_energy(self):
        return float(integrate.kinetic_energy(self.vel, self.mass, self.group))

    def mean_pressure(self, volume):
        """Mean stress from the virial of contacts and bonds, ``sum F d / 3V``."""
        return float(self.virial.sum() / (3.0 * volume))
