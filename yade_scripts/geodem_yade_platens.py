"""Seated and frictional platens in YADE, as a Python engine with the reference's law.

YADE's own ``Wall`` contact cannot start relaxed against a particle that the
packing's walls pressed (a seated plane pushes from ``min(r_i, gap_i)``,
:func:`geodem_runtime.laws.seated_gap`), and its Coulomb contact has an
elastic shear spring where the reference's friction is viscously
regularised (:func:`geodem_runtime.laws.regularised_coulomb` of
:func:`geodem_runtime.laws.wall_contact_velocity`). So these plates are
not YADE bodies: a ``PyRunner`` after the ``InteractionLoop`` computes their
contacts on the positions of the step, adds force and torque to the
particles (``O.forces.addF/addT``, on top of the step's interaction forces)
and then moves each plate by ``v dt``, in the reference solver's order
(contacts on the step's positions, then the walls move).

The pressure-controlled finite plates of a triaxial membrane
(:class:`MembranePlates`) are YADE bodies that never collide (a box with no
bounding functor and ``mask = 0``) with the plate's mass, free only along
their normal, so that ``NewtonIntegrator`` moves them with the particles'
Cundall damping, as the reference solver's
:func:`~geodem.solver.integrate.integrate_walls`; their contacts are
computed here, vectorised over a list of candidate (particle, plate) pairs,
and each plate body gets its contacts' reaction plus ``pressure x area``
along its normal.
"""
import math

import numpy as np
from yade import O

from geodem_runtime.laws import (block_contact, contact_stiffness, regularised_coulomb,
                                 seated_gap, wall_contact_velocity)


def handled_here(plate, bodies=False):
    """Whether ``plate`` (a contract Plate) needs this engine rather than a YADE ``Wall``.

    Seated and finite plates always; frictional ones unless ``bodies`` meet (a bed),
    where the reference's walls keep a tangential spring with history, which is YADE's
    own Cundall-Strack law on a ``Wall``.
    """
    return plate.seated or plate.finite or (plate.friction > 0.0 and not bodies)


class PythonPlates:
    """The plates of :func:`handled_here`, velocity-controlled planes."""

    def __init__(self, plates, pos, radius, mass, youngs_modulus, dt):
        self.names = [p.name for p in plates]
        self.point = np.array([p.point for p in plates], float).reshape(-1, 3)
        self.normal = np.array([p.normal for p in plates], float).reshape(-1, 3)
        self.velocity0 = np.array([p.velocity for p in plates], float).reshape(-1, 3)
        self.velocity = self.velocity0.copy()
        self.friction = np.array([p.friction for p in plates], float)
        # a finite plate (a sleeper) is a solid rectangle (_block)
        self.finite = [p.finite for p in plates]
        self.t1 = np.array([p.tangent for p in plates], float).reshape(-1, 3)
        self.t2 = np.cross(self.normal, self.t1)
        self.half = np.array([p.half_extents if p.finite else (math.inf, math.inf)
                              for p in plates], float).reshape(-1, 2)
        self.force = np.zeros((len(plates), 3))
        self.radius, self.mass, self.dt = radius, mass, dt
        self.k = [contact_stiffness(youngs_modulus, radius, p.stiffness_scale) for p in plates]
        self.seat = []
        for w, p in enumerate(plates):
            gap = (pos - self.point[w]) @ self.normal[w]
            self.seat.append(np.array([seated_gap(float(r), float(g))
                                       for r, g in zip(radius, gap)]) if p.seated
                             else radius.copy())

    def __len__(self):
        return len(self.names)

    def set_moving(self, moving):
        self.velocity[:] = self.velocity0 if moving else 0.0

    def set_velocity(self, name, velocity):
        """Plate ``name`` moves at ``velocity`` from now on (load cycles)."""
        self.velocity[self.names.index(name)] = velocity

    def apply(self, pos):
        """Contact forces of the step on ``pos``, then the plates move."""
        for w in range(len(self.names)):
            self.force[w] = self._contacts(w, pos)
        self.point += self.velocity * self.dt

    def _block(self, w, pos):
        """A finite plate's contacts (a sleeper: frictionless, unseated) as a solid
        rectangle, :func:`geodem_runtime.laws.block_contact` per particle near it."""
        rel = pos - self.point[w]
        h1, h2 = self.half[w]
        near = np.nonzero((rel @ self.normal[w] < self.radius)
                          & (np.abs(rel @ self.t1[w]) <= h1 + self.radius)
                          & (np.abs(rel @ self.t2[w]) <= h2 + self.radius))[0]
        n, t1, t2 = (tuple(float(x) for x in a[w]) for a in (self.normal, self.t1, self.t2))
        total = np.zeros(3)
        for i in near.tolist():
            delta, m0, m1, m2 = block_contact(tuple(float(x) for x in rel[i]), n, t1, t2,
                                              (float(h1), float(h2)), float(self.radius[i]))
            if delta > 0.0:
                f = float(self.k[w][i]) * delta
                O.forces.addF(i, (f * m0, f * m1, f * m2))
                total -= (f * m0, f * m1, f * m2)
        return tuple(total)

    def _contacts(self, w, pos):
        # Scalar arithmetic per contact: numpy's per-call overhead (np.cross
        # alone) cost 15 ms a step on 60 contacts.
        if self.finite[w]:
            return self._block(w, pos)
        n0, n1, n2 = (float(x) for x in self.normal[w])
        delta = self.seat[w] - (pos - self.point[w]) @ self.normal[w]
        mu = float(self.friction[w])
        u0, u1, u2 = (float(x) for x in self.velocity[w])
        t0 = t1 = t2 = 0.0
        for i in np.nonzero(delta > 0.0)[0].tolist():
            k = float(self.k[w][i])
            f = k * float(delta[i])
            g0 = g1 = g2 = 0.0
            if mu > 0.0:
                st = O.bodies[i].state
                v, om = st.vel, st.angVel
                ri = float(self.radius[i])
                vc0, vc1, vc2 = wall_contact_velocity(ri, (v[0], v[1], v[2]),
                                                      (om[0], om[1], om[2]), (u0, u1, u2),
                                                      (n0, n1, n2))
                g0, g1, g2, _ = regularised_coulomb(mu * f, 2.0 * math.sqrt(k * float(
                    self.mass[i])), -vc0, -vc1, -vc2, n0, n1, n2)
                if g0 or g1 or g2:
                    # torque = (-r_i n) x F_t
                    O.forces.addT(i, (-ri * (n1 * g2 - n2 * g1), -ri * (n2 * g0 - n0 * g2),
                                      -ri * (n0 * g1 - n1 * g0)))
            F = (f * n0 + g0, f * n1 + g1, f * n2 + g2)
            O.forces.addF(i, F)
            t0 -= F[0]
            t1 -= F[1]
            t2 -= F[2]
        return (t0, t1, t2)


class MembranePlates:
    """Pressure-controlled plates (a triaxial membrane) with the reference solver's law.

    Plate ``q`` is YADE body ``ids[q]``, at ``point`` (its body's position),
    with unit normal ``n`` into the specimen, in-plane axes ``t1 =
    tangent``, ``t2 = n x t1`` and half extents ``(h1, h2)`` (``inf``: an
    unbounded plane). Particle ``i`` touches it where ``delta = r_i - (x_i -
    p).n > 0`` and its centre projects inside the rectangle, ``|(x_i -
    p).t1| <= h1`` and ``|(x_i - p).t2| <= h2``
    (:func:`geodem.solver.wall_forces.wall_contacts`); the force on the
    particle is ``k delta n`` with ``k = stiffness_scale pi/2 E r_i``, the
    plate gets ``-k delta n``. Frictionless and without dashpot (YADE runs
    local or no damping only, where the reference's wall contacts have none).

    Only the candidate pairs (``ci``, ``cw``) are evaluated: those within
    ``skin`` of a contact when the list was built; it is rebuilt once the
    largest particle displacement plus the largest plate displacement since
    then reaches ``skin`` (neither the gap nor the in-plane coordinates of a
    pair can change by more), so no contact is ever missed.
    """

    def __init__(self, plates, ids, radius, youngs_modulus, skin):
        self.names = [p.name for p in plates]
        self.index = {name: q for q, name in enumerate(self.names)}
        self.ids = np.asarray(ids, np.int64)
        P = len(plates)
        self.normal = np.array([p.normal for p in plates], float).reshape(P, 3)
        self.normal /= np.linalg.norm(self.normal, axis=1)[:, None]
        self.t1 = np.zeros((P, 3))
        self.half = np.full((P, 2), np.inf)
        for q, p in enumerate(plates):
            if p.finite:
                t = np.asarray(p.tangent, float)
                self.t1[q] = t / np.linalg.norm(t)
                self.half[q] = p.half_extents
            else:
                self.t1[q, int(np.argmin(np.abs(self.normal[q])))] = 1.0
        self.t2 = np.cross(self.normal, self.t1)
        self.area = np.array([p.area_m2 for p in plates], float)
        self.scale = np.array([p.stiffness_scale for p in plates], float)
        self.radius = np.asarray(radius, float)
        self.E = float(youngs_modulus)
        self.skin = float(skin)
        # As the reference's Walls.add: pressure_Pa x area along the normal
        # from the start (set_confinement changes it).
        self.ext = np.zeros((P, 3))
        for q, p in enumerate(plates):
            self.ext[q] = float(p.pressure_Pa) * float(p.area_m2) * self.normal[q]
        self.force = np.zeros((P, 3))    # the particles' contact force on each plate
        self.pos_ref = None              # positions at the last rebuild
        self.n_rebuilds = 0

    def __len__(self):
        return len(self.names)

    def set_pressure(self, pressure):
        """External force ``pressure x area`` along each normal (the reference's
        ``set_confinement``, same arithmetic order)."""
        for q in range(len(self.names)):
            self.ext[q] = pressure * float(self.area[q]) * self.normal[q]

    def _rebuild(self, pos, point):
        ci, cw = [], []
        for q in range(len(self.names)):
            r = pos - point[q]
            near = r @ self.normal[q] - self.radius < self.skin
            near &= np.abs(r @ self.t1[q]) <= self.half[q, 0] + self.skin
            near &= np.abs(r @ self.t2[q]) <= self.half[q, 1] + self.skin
            idx = np.nonzero(near)[0]
            ci.append(idx)
            cw.append(np.full(len(idx), q, np.int64))
        # Per plate, particles in increasing order: the reference's wall pairs'
        # order, so that each plate's reaction sums its contacts alike.
        self.ci = i = np.concatenate(ci).astype(np.int64)
        self.cw = w = np.concatenate(cw)
        self.k = contact_stiffness(self.E, self.radius[i], self.scale[w])
        self.r_c = self.radius[i]
        # Axis-aligned plates: r.n = sign (x_a - p_a) exactly as the reference's
        # three-term dot product (the other terms are zeros), and the same for
        # the in-plane coordinates (flat indices into pos and point).
        ax, a1, a2 = (np.argmax(np.abs(v), axis=1) for v in (self.normal, self.t1, self.t2))
        self.sign = self.normal[np.arange(len(ax)), ax][w]
        self.gn, self.pn = 3 * i + ax[w], 3 * w + ax[w]
        self.g1, self.p1 = 3 * i + a1[w], 3 * w + a1[w]
        self.g2, self.p2 = 3 * i + a2[w], 3 * w + a2[w]
        self.h1, self.h2 = self.half[w, 0], self.half[w, 1]
        self.touching, slot = np.unique(i, return_inverse=True)
        self.slot = slot.reshape(-1)
        self.slot_f = 3 * self.slot + ax[w]      # the particle's force component
        self.slot_w = self.pn                    # the plate's
        self.pos_ref, self.point_ref = pos.copy(), point.copy()
        self.n_rebuilds += 1

    def apply(self, pos, point):
        """The contacts on ``pos`` and the plates' ``point`` (P, 3) at the start of the
        step: forces on the particles, reaction plus pressure on the plate bodies."""
        if self.pos_ref is None or (
                np.sqrt(((pos - self.pos_ref) ** 2).sum(axis=1).max())
                + np.sqrt(((point - self.point_ref) ** 2).sum(axis=1).max()) >= self.skin):
            self._rebuild(pos, point)
        x, p = np.ascontiguousarray(pos).reshape(-1), np.ascontiguousarray(point).reshape(-1)
        delta = self.r_c - self.sign * (x[self.gn] - p[self.pn])
        on = delta > 0.0
        on &= np.abs(x[self.g1] - p[self.p1]) <= self.h1
        on &= np.abs(x[self.g2] - p[self.p2]) <= self.h2
        # The force on the particle along the normal's axis: (k delta) n_a.
        f = np.where(on, self.k * delta, 0.0) * self.sign
        P, nt = len(self.names), len(self.touching)
        react = -np.bincount(self.slot_w, weights=f, minlength=3 * P).reshape(P, 3)
        fp = np.bincount(self.slot_f, weights=f, minlength=3 * nt).reshape(nt, 3)
        hit = np.bincount(self.slot, weights=on, minlength=nt) > 0
        for b, fb in zip(self.touching[hit].tolist(), fp[hit].tolist()):
            O.forces.addF(b, tuple(fb))
        self.force = react
        for b, fb in zip(self.ids.tolist(), (react + self.ext).tolist()):
            O.forces.addF(b, tuple(fb))
