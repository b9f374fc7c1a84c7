"""What a running test records, for every engine: the history columns and the strains.

numpy only: this file is part of the runtime copied into every engine's run
directory (see :mod:`geodem.runtime`).

A load case names the *signals* it records (``LoadCase.signals``): the
history columns between ``step, time_s`` and the bond counts. Each is
defined once in :data:`SIGNALS` and measured by
:class:`geodem.runtime.probe.Probe`; a new load case (confining stress,
volumetric strain, platen displacement) adds its signals here.
"""
import numpy as np

#: Every signal a load case may record: history column -> what it is.
SIGNALS = {
    "axial_strain": "change of the distance between the measured boundaries over "
                    "measure.length_m, positive in compression",
    "axial_strain_mid": "axial strain of the free particles in the middle third "
                        "(affine fit, MiddleStrain), positive in compression",
    "lateral_strain": "mean lateral strain of the same particles over measure.lateral_axes, "
                      "positive when the specimen widens",
    "axial_force_N": "force on the measuring boundary along the axis, positive when the "
                     "specimen pushes it outward (compression)",
    "axial_stress_Pa": "axial_force_N / measure.area_m2",
    "contact_area_lower_m2": "area of the convex polygon around the particles touching the "
                             "opposite plate (measure.opposite; geodem.runtime.contact_area)",
    "contact_area_upper_m2": "the same on the measuring plate (measure.name)",
    "confining_stress_Pa": "the particles' push on the pressure-controlled plates over their "
                           "area (the confining stress sigma_3 the membrane exerts)",
    "lateral_strain_plates": "mean over measure.lateral_axes of the change of the distance "
                             "between the opposite faces' plates (mean outward displacement "
                             "of each face's plates) over the initial width, positive when "
                             "the specimen widens",
    "volumetric_strain": "axial_strain minus the sum of the plates' lateral strains over "
                         "measure.lateral_axes (small strains), positive in contraction",
    "settlement_m": "the measuring plate's travel into the specimen since the loading began "
                    "(axial_strain x measure.length_m) [m]",
    "load_cycle": "unload-reload cycles completed (LoadCase.cycles)",
    "floor_force_N": "the particles' push on the opposite plate (measure.opposite) along its "
                     "normal [N]: the platen's force plus the bed's weight, at rest",
    "wall_force_N": "the particles' push on every other plate along its normal, summed [N] "
                    "(a container's side walls)",
}
#: The signals of the uniaxial and Brazilian tests, in their history order.
AXIAL_SIGNALS = ("axial_strain", "axial_strain_mid", "lateral_strain", "axial_force_N",
                 "axial_stress_Pa")
#: The signals of the crushing test: a stone has no middle third.
CRUSHING_SIGNALS = ("axial_strain", "axial_force_N", "axial_stress_Pa",
                    "contact_area_lower_m2", "contact_area_upper_m2")
#: Signals measured on the plates' contacts (a load case of plates only).
CONTACT_SIGNALS = ("contact_area_lower_m2", "contact_area_upper_m2")
#: Signals of the confining plates (LoadCase.pressure_plates).
MEMBRANE_SIGNALS = ("confining_stress_Pa", "lateral_strain_plates", "volumetric_strain")
#: The triaxial test's signals.
TRIAXIAL_SIGNALS = AXIAL_SIGNALS + MEMBRANE_SIGNALS
#: The signals of a bed's oedometer and sleeper tests.
BED_SIGNALS = ("axial_strain", "axial_force_N", "axial_stress_Pa", "settlement_m",
               "load_cycle", "floor_force_N", "wall_force_N")
COUNT_COLUMNS = ["bonds_broken_tension", "bonds_broken_compression", "bonds_broken_cluster"]
ENERGY_COLUMNS = ["kinetic_energy_J", "kinetic_energy_nonaffine_J"]


def history_columns(signals):
    """The columns of history.csv for a load case recording ``signals``."""
    unknown = [s for s in signals if s not in SIGNALS]
    if unknown:
        raise KeyError(f"unknown signal(s) {unknown} (known: {', '.join(SIGNALS)})")
    return ["step", "time_s"] + list(signals) + COUNT_COLUMNS + ENERGY_COLUMNS


#: The columns of history.csv of the uniaxial and Brazilian tests.
HISTORY_COLUMNS = history_columns(AXIAL_SIGNALS)
#: confinement.csv (the confining phase, geodem.runtime.loop.Loop.confine):
#: one row per servo update; strains from the state before the settle phase,
#: signs as in history.csv.
CONFINEMENT_COLUMNS = ["step", "time_s", "target_Pa", "axial_stress_Pa", "confining_stress_Pa",
                       "axial_strain", "lateral_strain_plates", "volumetric_strain"]
#: plates.csv (a load case with pressure-controlled plates): these, then one
#: column per plate, its outward displacement along its normal since the
#: start of the loading [m].
PLATES_COLUMNS = ["step", "time_s", "axial_strain"]
BREAKS_COLUMNS = ["step", "time_s", "axial_strain", "bond", "i", "j", "mode", "x", "y", "z",
                  "cluster_bond"]


class MiddleStrain:
    """Axial and lateral strain of the middle third of a specimen, from its particles.

    The free particles whose centres lie in the middle third of the extent
    along ``axis`` are selected at the start; at any later time the strains
    are the slopes of a least-squares affine fit of their displacements,
    ``u_k = eps_k x_k + c_k`` per axis: ``axial`` is ``-eps_axis`` (positive
    in compression, as ``axial_strain``), ``lateral`` the mean of ``eps_k``
    over ``lateral_axes`` (positive when the specimen widens). Both are taken
    on the same particles, away from the glued end layers, which hold the
    specimen's ends laterally: their ratio is Poisson's ratio of the material
    rather than of the test set-up (the frame strain against the bulge of the
    middle gave 0.63 on the granite prism).

    Parameters
    ----------
    pos : (N, 3) array
        Positions at the start of the loading.
    free : (N,) bool array
        Particles that are not moved by the loading frame.
    axis : int
    lateral_axes : sequence of int
    """

    def __init__(self, pos, free, axis, lateral_axes):
        z = pos[:, axis]
        lo, hi = z.min(), z.max()
        third = (hi - lo) / 3.0
        self.index = np.nonzero((z > lo + third) & (z < hi - third) & free)[0]
        self.axis = int(axis)
        self.lateral_axes = [int(k) for k in lateral_axes]
        self.reset(pos)

    def reset(self, pos):
        """Take ``pos`` as the undeformed state (after a settle phase)."""
        self.x0 = pos[self.index].copy()
        self._x0c = self.x0 - self.x0.mean(axis=0) if len(self.index) else self.x0
        self._var = (self._x0c ** 2).sum(axis=0)

    def _eps(self, pos, k):
        if len(self.index) < 2 or self._var[k] <= 0:
            return 0.0
        u = pos[self.index, k] - self.x0[:, k]
        return float(np.dot(self._x0c[:, k], u - u.mean()) / self._var[k])

    def strains(self, pos):
        """(axial, lateral) strain of the middle third at positions ``pos``."""
        axial = -self._eps(pos, self.axis)
        lat = [self._eps(pos, k) for k in self.lateral_axes]
        return axial, (float(np.mean(lat)) if lat else 0.0)


def frame_boundaries(loadcase, pos):
    """((coord, velocity), (coord, velocity)) of the two loading boundaries along the axis.

    The measured pair of ``loadcase.measure`` (a :class:`~geodem.runtime.contract.LoadCase`):
    the centroid of a glued group's particles, or a plate's point.
    """
    ax = loadcase.axis
    ms = loadcase.measure
    out = []
    for name in (ms.opposite, ms.name):
        if ms.source == "group":
            g = loadcase.group(name)
            out.append((float(pos[np.asarray(g.particles, np.int64), ax].mean()),
                        np.asarray(g.velocity, float)))
        else:
            p = loadcase.plate(name)
            out.append((float(p.point[ax]), np.asarray(p.velocity, float)))
    return out


class FrameMotion:
    """The velocity field that follows the loading frame, and the energy of what does not.

    A quasi-statically loaded specimen moves with the frame: each particle's
    velocity is interpolated linearly along the axis between the two loading
    boundaries. That motion is no inertia effect (it grows with the rate
    squared and is harmless); the kinetic energy of the velocities *relative
    to it* is what elastic waves, seating transients and collapses carry.

    Parameters
    ----------
    coords : (M,) array
        Positions along the axis of the free particles at the start.
    boundaries : see :func:`frame_boundaries`.
    """

    def __init__(self, coords, boundaries):
        (za, va), (zb, vb) = boundaries
        self.frac = (np.asarray(coords, float) - za) / (zb - za) if zb != za \
            else np.zeros(len(coords))
        self.va, self.dv = va, vb - va

    def nonaffine_energy(self, vel, mass, moving=True):
        """0.5 sum m |v - v_frame|^2 of the free particles' velocities ``vel`` (M, 3).

        ``moving = False``: the frame is at rest (the settled state), so the
        energy is taken relative to rest.
        """
        rel = vel - self.va - self.frac[:, None] * self.dv if moving else vel
        return float(0.5 * np.sum(mass * np.sum(rel * rel, axis=1)))


class PlateStrain:
    """Lateral strain of a specimen from the confining plates' displacements.

    Each plate's outward displacement is ``-(p - p0) . n`` (``n`` its normal
    into the specimen, ``p0`` its point at :meth:`reset`). For each lateral
    axis, the plates facing along it form two opposite faces; the axis'
    strain is the sum of both faces' mean outward displacements over the
    faces' initial distance.

    Parameters
    ----------
    points : (P, 3) array
        The plates' points now.
    normals : (P, 3) array
    lateral_axes : sequence of int

    :meth:`strains` raises ValueError where a lateral axis lacks plates on
    one of its faces (a load case whose pressure plates are no membrane).
    """

    def __init__(self, points, normals, lateral_axes):
        self.normals = np.asarray(normals, float)
        self.faces, self.missing = [], []
        for k in lateral_axes:
            lo = np.nonzero(self.normals[:, k] > 0.999)[0]     # the face at the low side
            hi = np.nonzero(self.normals[:, k] < -0.999)[0]
            if len(lo) and len(hi):
                self.faces.append((k, lo, hi))
            else:
                self.missing.append(k)
        self.reset(points)

    def reset(self, points):
        """The plates' points now are the undeformed state."""
        self.p0 = np.array(points, float)
        self.width = [float(self.p0[hi, k].mean() - self.p0[lo, k].mean())
                      for k, lo, hi in self.faces]

    def displacements(self, points):
        """(P,) outward displacement of each plate since :meth:`reset`."""
        return -np.einsum("pk,pk->p", np.asarray(points, float) - self.p0, self.normals)

    def strains(self, points):
        """Lateral strain per axis (list, in ``lateral_axes`` order)."""
        if self.missing:
            raise ValueError(f"lateral axes {self.missing}: the pressure plates do not cover "
                             "both faces normal to them")
        u = self.displacements(points)
        return [(u[lo].mean() + u[hi].mean()) / w
                for (_, lo, hi), w in zip(self.faces, self.width)]
