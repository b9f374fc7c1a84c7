"""What a running test measures: the load case's signals read from an engine's backend.

numpy only (part of the runtime copied into every engine's run directory).
:class:`Probe` turns a :class:`~geodem.runtime.loop.Backend`'s positions,
forces and plate points into the history columns of
:data:`~geodem.runtime.signals.SIGNALS`, the same way for every engine.
"""
import numpy as np

from .contact_area import plate_contact, touching
from .signals import CONTACT_SIGNALS, MEMBRANE_SIGNALS, FrameMotion, MiddleStrain, PlateStrain
from .signals import frame_boundaries


class Probe:
    """The load case's signals of a running backend (:data:`~geodem.runtime.signals.SIGNALS`)."""

    def __init__(self, backend, loadcase, free, radius):
        self.b = backend
        self.radius = np.asarray(radius, float)
        self.lc = loadcase
        ms = loadcase.measure
        self.axis = ax = loadcase.axis
        self.area, self.length = ms.area_m2, ms.length_m
        pos = backend.positions()
        if ms.source == "group":
            self.mine = np.asarray(loadcase.group(ms.name).particles, np.int64)
            self.other = np.asarray(loadcase.group(ms.opposite).particles, np.int64)
            # The specimen pushes the measuring group away from the other one
            # when compressed: that sense counts positive.
            self.sense = np.sign(pos[self.mine, ax].mean() - pos[self.other, ax].mean())
        else:
            self.n_other = np.asarray(loadcase.plate(ms.opposite).normal, float)
            self.n_mine = np.asarray(loadcase.plate(ms.name).normal, float)
        self.free = free
        self.middle = MiddleStrain(pos, self._free_mask(len(pos)), ax, ms.lateral_axes)
        self.pplates = [p.name for p in loadcase.pressure_plates]
        self.plates = None
        if self.pplates:
            self.plate_area = np.array([p.area_m2 for p in loadcase.pressure_plates])
            self.plate_normal = np.array([p.normal for p in loadcase.pressure_plates], float)
            self.plates = PlateStrain(self.plate_points(), self.plate_normal, ms.lateral_axes)
        self.frame = FrameMotion(pos[free, ax], frame_boundaries(loadcase, pos))
        self.d0 = self._distance()
        #: unload-reload cycles completed (set by the loop)
        self.cycle = 0
        if ms.source == "plate":
            self.walls = [(p.name, np.asarray(p.normal, float)) for p in loadcase.plates
                          if p.name not in (ms.name, ms.opposite)]

    def _free_mask(self, n):
        m = np.zeros(n, bool)
        m[self.free] = True
        return m

    def reset(self):
        """The current state is the undeformed one (after the settle phase)."""
        self.d0 = self._distance()
        self.middle.reset(self.b.positions())
        if self.plates is not None:
            self.plates.reset(self.plate_points())

    def plate_points(self):
        """(P, 3) points of the pressure-controlled plates."""
        return np.array([self.b.plate_point(n) for n in self.pplates], float).reshape(-1, 3)

    def confining_stress(self):
        """The particles' push on the pressure plates over their area [Pa]."""
        push = sum(-float(np.dot(self.b.plate_force(n), nrm))
                   for n, nrm in zip(self.pplates, self.plate_normal))
        return push / float(self.plate_area.sum())

    def plate_displacements(self):
        """(P,) outward displacement of each pressure plate since the loading started."""
        return self.plates.displacements(self.plate_points())

    def _distance(self):
        ax, ms = self.axis, self.lc.measure
        if ms.source == "group":
            pos = self.b.positions()
            return abs(pos[self.mine, ax].mean() - pos[self.other, ax].mean())
        return float(np.dot(self.b.plate_point(ms.name) - self.b.plate_point(ms.opposite),
                            self.n_other))

    def force(self):
        ms = self.lc.measure
        if ms.source == "group":
            return float(self.sense * self.b.group_force(ms.name, self.axis).sum())
        return float(-np.dot(self.b.plate_force(ms.name), self.n_mine))

    def strain(self):
        return (self.d0 - self._distance()) / self.length

    def signals(self, strain):
        """{signal: value} of every signal the load case records."""
        force = self.force()
        mid_axial, lateral = self.middle.strains(self.b.positions())
        values = {"axial_strain": strain, "axial_strain_mid": mid_axial,
                  "lateral_strain": lateral, "axial_force_N": force,
                  "axial_stress_Pa": force / self.area}
        if any(s in CONTACT_SIGNALS for s in self.lc.signals):
            lower, upper = self.contact_areas()
            values.update(contact_area_lower_m2=lower[1], contact_area_upper_m2=upper[1])
        if "floor_force_N" in self.lc.signals:
            values.update(settlement_m=strain * self.length, load_cycle=self.cycle,
                          floor_force_N=self.push(self.lc.measure.opposite, self.n_other),
                          wall_force_N=sum(self.push(n, nrm) for n, nrm in self.walls))
        if any(s in MEMBRANE_SIGNALS for s in self.lc.signals):
            lat = self.plates.strains(self.plate_points())
            values.update(confining_stress_Pa=self.confining_stress(),
                          lateral_strain_plates=float(np.mean(lat)),
                          volumetric_strain=strain - float(np.sum(lat)))
        return {s: values[s] for s in self.lc.signals}

    def push(self, name, normal):
        """The particles' push on plate ``name`` along its inward ``normal`` [N]."""
        return float(-np.dot(self.b.plate_force(name), normal))

    def contact_areas(self):
        """((polygon, area) on the opposite plate, the same on the measuring plate)."""
        ms, pos = self.lc.measure, self.b.positions()
        out = []
        for name in (ms.opposite, ms.name):
            point = self.b.plate_point(name)
            normal = np.asarray(self.lc.plate(name).normal, float)
            out.append(plate_contact(pos, self.radius,
                                     touching(pos, self.radius, point, normal), point, normal))
        return out

    def nonaffine_energy(self, moving=True):
        """Kinetic energy relative to the frame-following motion (:class:`FrameMotion`)."""
        f = self.free
        return self.frame.nonaffine_energy(self.b.velocities(f), self.b.masses()[f], moving)
