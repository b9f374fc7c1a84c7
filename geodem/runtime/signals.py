"""What a running test records, for every engine: the history columns and the strains.

numpy only: this file is also copied into YADE run directories as
``geodem_signals.py`` and imported there by the YADE runtime.
"""
import numpy as np

HISTORY_COLUMNS = ["step", "time_s", "axial_strain", "axial_strain_mid", "lateral_strain",
                   "axial_force_N", "axial_stress_Pa", "bonds_broken_tension",
                   "bonds_broken_compression", "bonds_broken_cluster", "kinetic_energy_J",
                   "kinetic_energy_nonaffine_J"]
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

    The glued groups (centroid of their particles) or, without groups, the
    platens (their point), as ``loadcase.json`` gives them.
    """
    ax = int(loadcase["axis"])
    if loadcase["groups"]:
        return [(float(pos[np.asarray(g["particles"], np.int64), ax].mean()),
                 np.asarray(g["velocity"], float)) for g in loadcase["groups"][:2]]
    return [(float(p["point"][ax]), np.asarray(p["velocity"], float))
            for p in loadcase["platens"][:2]]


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
