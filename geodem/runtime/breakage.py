"""Bond breakage and progressive failure (SPEC Eq. 6-8) as one vectorised check.

numpy only, for the engines whose own bond laws cannot break a bond by
Eq. 6-8 (YADE; LIGGGHTS): the engine hands in positions and turns the bonds
this engine flags into plain contacts. The reference solver does the same
arithmetic inside its numba kernel (``geodem.solver.forces``);
``tests/test_breakage_equivalence.py`` checks that both flag the same bonds
with the same modes.

The order of operations follows the reference solver: at the start of step
``n`` (positions after ``n`` steps) every intact breakable bond is compared
with its strength, using the bond counts of the start of that step; all
flagged bonds break together, in bond order, and the counts drop afterwards.
"""
import numpy as np

MODE_NONE = 0
MODE_TENSION = 1
MODE_COMPRESSION = 2
MODE_NAMES = {MODE_TENSION: "tension", MODE_COMPRESSION: "compression"}


class BreakageEngine:
    """Vectorised Eq. 6-8 over every bond, with a fixed or adaptive period.

    Parameters
    ----------
    bi, bj : (M,) int arrays
        Bonded particles (i < j), equal to the body ids in YADE.
    rest, stiffness, f_tension, f_compression : (M,) float arrays
        Rest length L [m], k [N/m], undamaged breaking forces [N].
    breakable : (M,) bool
        False for cluster bonds, which are never checked.
    n_particles : int
    alpha, bmax : float
        Eq. 8 parameters; ``alpha == 0`` switches damage off (factor 1, no
        bookkeeping read).
    sum_variant : bool
        Eq. 7 with ``n_i + n_j`` instead of ``n_i n_j``.
    mode : {"every", "adaptive"}
        ``every``: check when ``step % interval == 0`` (the reference
        solver's rule). ``adaptive``: check every step while some bond is
        above ``near_fraction`` of its strength or a bond broke at the last
        check, otherwise every ``interval`` steps.
    interval : int
    near_fraction : float
    """

    @classmethod
    def from_inputs(cls, spec, params):
        """The engine of a run directory: ``spec`` the specimen.npz arrays, ``params`` a
        :class:`~geodem.runtime.contract.Params`."""
        pr, chk = params.progressive, params.break_check
        mode = "every" if chk.mode == "none" else chk.mode   # built but never called
        return cls(spec["bond_i"], spec["bond_j"], spec["bond_rest_length"],
                   spec["bond_stiffness"], spec["bond_f_tension"], spec["bond_f_compression"],
                   spec["bond_breakable"], len(spec["radius"]), alpha=pr.alpha, bmax=pr.b,
                   sum_variant=pr.variant == "sum", mode=mode, interval=chk.interval,
                   near_fraction=chk.near_fraction)

    def __init__(self, bi, bj, rest, stiffness, f_tension, f_compression, breakable,
                 n_particles, alpha=0.0, bmax=4.0, sum_variant=False, mode="adaptive",
                 interval=10, near_fraction=0.9):
        self.bi = np.asarray(bi, dtype=np.int64)
        self.bj = np.asarray(bj, dtype=np.int64)
        self.rest = np.asarray(rest, dtype=np.float64)
        self.k = np.asarray(stiffness, dtype=np.float64)
        self.ft = np.asarray(f_tension, dtype=np.float64)
        self.fc = np.asarray(f_compression, dtype=np.float64)
        self.breakable = np.asarray(breakable, dtype=bool)
        self.intact = np.ones(len(self.bi), dtype=bool)
        self.n0 = (np.bincount(self.bi, minlength=n_particles)
                   + np.bincount(self.bj, minlength=n_particles)).astype(np.int64)
        self.n = self.n0.copy()
        self.alpha = float(alpha)
        self.bmax = float(bmax)
        self.sum_variant = bool(sum_variant)
        if mode not in ("every", "adaptive"):
            raise ValueError(f"break_check.mode must be 'every' or 'adaptive', not {mode!r}")
        self.mode = mode
        self.interval = max(1, int(interval))
        self.near = float(near_fraction)
        self.next_check = 0
        self.n_checks = 0
        # Only breakable bonds are ever checked: cluster bonds cost nothing.
        self.active = np.nonzero(self.breakable)[0]

    def due(self, step):
        """Whether the check runs at the start of ``step``."""
        if self.mode == "every":
            return step % self.interval == 0
        return step >= self.next_check

    def check(self, step, pos):
        """Check the bonds against the positions ``pos`` (N, 3) at the start of ``step``.

        Returns
        -------
        (bonds, modes) : int arrays of the bonds that break now (bond order)
            and their modes (1 tension, 2 compression). The caller converts
            them into contacts; this object has already updated its counts.
        """
        self.n_checks += 1
        a = self.active
        if len(a) == 0:
            self.next_check = step + self.interval
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        i = self.bi[a]
        j = self.bj[a]
        d = np.sqrt(((pos[j] - pos[i]) ** 2).sum(axis=1))
        f = self.k[a] * (self.rest[a] - d)
        factor = 1.0
        if self.alpha > 0.0:
            ni, nj = self.n[i], self.n[j]
            ni0, nj0 = self.n0[i], self.n0[j]
            broken = (ni0 - ni) + (nj0 - nj)
            expo = np.minimum(self.alpha * broken, self.bmax)
            if self.sum_variant:
                ratio = (ni + nj) / (ni0 + nj0)
            else:
                ratio = (ni * nj) / (ni0 * nj0)
            # broken == 0 gives exponent 0 and factor 1, as in the reference.
            factor = np.where(broken > 0, ratio ** expo, 1.0)
        st = self.ft[a] * factor
        sc = self.fc[a] * factor
        tens = (f < 0.0) & (-f >= st)
        comp = (f > 0.0) & (f >= sc)
        hit = tens | comp
        if self.mode == "adaptive":
            # Utilisation of the most loaded bond decides the next check.
            util = np.where(f < 0.0, -f / np.maximum(st, 1e-300), f / np.maximum(sc, 1e-300))
            near = bool(hit.any()) or (util.max() >= self.near)
            self.next_check = step + (1 if near else self.interval)
        if not hit.any():
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        idx = np.nonzero(hit)[0]
        bonds = a[idx]
        modes = np.where(tens[idx], MODE_TENSION, MODE_COMPRESSION).astype(np.int64)
        self.intact[bonds] = False
        np.subtract.at(self.n, self.bi[bonds], 1)
        np.subtract.at(self.n, self.bj[bonds], 1)
        self.active = np.nonzero(self.breakable & self.intact)[0]
        return bonds, modes
