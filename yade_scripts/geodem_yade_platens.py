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
"""
import math

import numpy as np
from yade import O

from geodem_runtime.laws import (contact_stiffness, regularised_coulomb, seated_gap,
                                 wall_contact_velocity)


def handled_here(plate):
    """Whether ``plate`` (a contract Plate) needs this engine rather than a YADE ``Wall``."""
    return plate.seated or plate.friction > 0.0


class PythonPlates:
    """The plates of :func:`handled_here`, velocity-controlled planes."""

    def __init__(self, plates, pos, radius, mass, youngs_modulus, dt):
        self.names = [p.name for p in plates]
        self.point = np.array([p.point for p in plates], float).reshape(-1, 3)
        self.normal = np.array([p.normal for p in plates], float).reshape(-1, 3)
        self.velocity0 = np.array([p.velocity for p in plates], float).reshape(-1, 3)
        self.velocity = self.velocity0.copy()
        self.friction = np.array([p.friction for p in plates], float)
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

    def apply(self, pos):
        """Contact forces of the step on ``pos``, then the plates move."""
        for w in range(len(self.names)):
            self.force[w] = self._contacts(w, pos)
        self.point += self.velocity * self.dt

    def _contacts(self, w, pos):
        # Scalar arithmetic per contact: numpy's per-call overhead (np.cross
        # alone) cost 15 ms a step on 60 contacts.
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
                vc0, vc1, vc2 = wall_contact_velocity(ri, v[0], v[1], v[2], om[0], om[1], om[2],
                                                      u0, u1, u2, n0, n1, n2)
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
