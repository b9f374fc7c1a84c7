"""Bond breakage and progressive failure (SPEC Eq. 6-8) as one vectorised check.

numpy only, for the engines whose own bond laws cannot break a bond by
Eq. 6-8 (YADE; LIGGGHTS): the engine hands in positions and turns the bonds
this engine flags into plain contacts. The reference solver does the same
arithmetic inside its numba kernel (``geodem.solver.forces``);
``tests/engines/test_breakage_equivalence.py`` checks that both flag the same bonds
with the same modes.

The order of operations follows the reference solver: at the start of step
``n`` (positions after ``n`` steps) every intact breakable bond is compared
with its strength, using the bond counts of the start of that step. Which of
the flagged bonds break is ``resolution`` (``params.break_check.resolution``,
:func:`geodem.solver.forces.break_bonds`):

- ``all``: every flagged bond, together, in bond order; the counts drop afterwards;
- ``cascade``: then the check again at the same positions with the lowered
  counts, until no bond is over its strength (a no-op without damage,
  ``alpha == 0``); the bonds come back pass by pass, in bond order within a pass;
- ``worst``: only the most overloaded flagged bond (force over its damaged
  strength in its mode; ties: the lowest bond index);
- ``worst_per_particle``: the flagged bonds that are the most overloaded
  flagged bond of both their particles (ties: the lowest bond index).

``count`` (``params.progressive.count``) says which bonds are a particle's
``n_c`` of Eq. 7/8: ``all`` (cluster bonds included) or ``breakable`` only.

With the option of a confinement-dependent strength
(``params.bond_strength.confinement_friction`` = tan(phi_b) > 0) a bond's
strengths are :func:`~geodem.runtime.laws.confined_strength`: the damaged
Eq. 6 strength plus tan(phi_b) max(0, p_ij) pi r_ij^2, ``p_ij`` the mean of
its particles' :func:`~geodem.runtime.laws.particle_pressure` from their
intact bonds at the checked positions (again after each pass of
``cascade``, which is then no no-op even without damage).
"""
import numpy as np

from . import laws
from .contract import BOND_COUNTS, BREAK_RESOLUTIONS
from .laws import MODE_COMPRESSION, MODE_NONE, MODE_TENSION  # noqa: F401 (re-exported)

MODE_NAMES = {MODE_TENSION: "tension", MODE_COMPRESSION: "compression"}


def initial_bond_counts(bi, bj, breakable, n_particles, count):
    """``n_c(0)`` of Eq. 7/8 per particle: its bonds, all or (``count = "breakable"``) the
    breakable ones only; the one rule for this engine and the reference solver."""
    if count not in BOND_COUNTS:
        raise ValueError(f"progressive.count must be 'all' or 'breakable', not {count!r}")
    bi, bj = np.asarray(bi), np.asarray(bj)
    if count == "breakable":
        keep = np.asarray(breakable, bool)
        bi, bj = bi[keep], bj[keep]
    return (np.bincount(bi, minlength=n_particles)
            + np.bincount(bj, minlength=n_particles)).astype(np.int64)


class BreakageEngine:
    """Vectorised Eq. 6-8 over every bond, with a fixed or adaptive period.

    Parameters
    ----------
    spec : mapping
        The specimen.npz arrays (:func:`geodem.runtime.loop.load_specimen`):
        ``bond_i``, ``bond_j`` (i < j, equal to the body ids in YADE),
        ``bond_rest_length`` L [m], ``bond_stiffness`` k [N/m],
        ``bond_f_tension``, ``bond_f_compression`` (undamaged breaking forces
        [N]), ``bond_breakable`` (False for cluster bonds, never checked) and
        ``radius`` (the particle count).
    progressive : contract.Progressive
        Eq. 7/8: ``alpha == 0`` switches damage off (factor 1, no bookkeeping
        read); ``variant`` "sum" takes ``n_i + n_j`` instead of ``n_i n_j``;
        ``count`` which bonds are a particle's ``n_c`` (all, or breakable only).
    check : contract.BreakCheck
        ``mode`` "every": check when ``step % interval == 0`` (the reference
        solver's rule); "adaptive": every step while some bond is above
        ``near_fraction`` of its strength or a bond broke at the last check,
        otherwise every ``interval`` steps; "none" builds an engine that is
        never called. ``resolution``: which of the bonds over strength at one
        check break (module docstring).
    strength : contract.BondStrength
        ``confinement_friction`` tan(phi_b) of the confinement-dependent strength
        (0: off, nothing of it computed).
    """

    @classmethod
    def from_inputs(cls, spec, params):
        """The engine of a run directory: ``spec`` the specimen.npz arrays, ``params`` a
        :class:`~geodem.runtime.contract.Params`."""
        return cls(spec, params.progressive, params.break_check, params.bond_strength)

    def __init__(self, spec, progressive, check, strength):
        self.bi = np.asarray(spec["bond_i"], dtype=np.int64)
        self.bj = np.asarray(spec["bond_j"], dtype=np.int64)
        self.rest = np.asarray(spec["bond_rest_length"], dtype=np.float64)
        self.k = np.asarray(spec["bond_stiffness"], dtype=np.float64)
        self.ft = np.asarray(spec["bond_f_tension"], dtype=np.float64)
        self.fc = np.asarray(spec["bond_f_compression"], dtype=np.float64)
        self.breakable = np.asarray(spec["bond_breakable"], dtype=bool)
        self.intact = np.ones(len(self.bi), dtype=bool)
        resolution, count = check.resolution, progressive.count
        if resolution not in BREAK_RESOLUTIONS:
            raise ValueError("break_check.resolution must be one of "
                             f"{', '.join(BREAK_RESOLUTIONS)}, not {resolution!r}")
        self.count = count
        self.resolution = resolution
        self.n0 = initial_bond_counts(self.bi, self.bj, self.breakable, len(spec["radius"]),
                                      count)
        self.n = self.n0.copy()
        self.alpha = float(progressive.alpha)
        self.bmax = float(progressive.b)
        self.sum_variant = progressive.variant == "sum"
        mode = "every" if check.mode == "none" else check.mode
        if mode not in ("every", "adaptive"):
            raise ValueError(f"break_check.mode must be 'every' or 'adaptive', not {mode!r}")
        self.mode = mode
        self.interval = max(1, int(check.interval))
        self.near = float(check.near_fraction)
        self.next_check = 0
        self.n_checks = 0
        # Only breakable bonds are ever checked: cluster bonds cost nothing.
        self.active = np.nonzero(self.breakable)[0]
        self.friction = float(strength.confinement_friction)
        radius = np.asarray(spec["radius"], dtype=np.float64)
        self.radius = radius
        self.r_ij = 0.5 * (radius[self.bi] + radius[self.bj])
        # the bincount of every bond's share at its two particles, i-ends first
        self._ends = np.concatenate([self.bi, self.bj])

    def due(self, step):
        """Whether the check runs at the start of ``step``."""
        if self.mode == "every":
            return step % self.interval == 0
        return step >= self.next_check

    def check(self, step, pos):
        """Check the bonds against the positions ``pos`` (N, 3) at the start of ``step``.

        Returns
        -------
        (bonds, modes) : int arrays of the bonds that break now and their
            modes (1 tension, 2 compression), in bond order (``cascade``:
            pass by pass). The caller converts them into contacts; this
            object has already updated its counts.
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
        c = self.confinement(pos)
        tens, comp, st, sc = self._judge(a, f, c)
        hit = tens | comp
        if self.mode == "adaptive":
            # Utilisation of the most loaded bond decides the next check.
            util = np.where(f < 0.0, -f / np.maximum(st, 1e-300), f / np.maximum(sc, 1e-300))
            near = bool(hit.any()) or (util.max() >= self.near)
            self.next_check = step + (1 if near else self.interval)
        out_b, out_m = [], []
        while hit.any():
            idx = np.nonzero(hit)[0]
            if len(idx) > 1 and self.resolution in ("worst", "worst_per_particle"):
                idx = self._keep_worst(idx, f, tens, st, sc, i, j)
            bonds = a[idx]
            out_b.append(bonds)
            out_m.append(np.where(tens[idx], MODE_TENSION, MODE_COMPRESSION).astype(np.int64))
            self.intact[bonds] = False
            np.subtract.at(self.n, self.bi[bonds], 1)
            np.subtract.at(self.n, self.bj[bonds], 1)
            if self.resolution != "cascade" or (self.alpha == 0.0 and self.friction == 0.0):
                break
            # Again at the same positions with the lowered counts (and the
            # confinement of the bonds left).
            keep = self.intact[a]
            a, i, j, f = a[keep], i[keep], j[keep], f[keep]
            c = self.confinement(pos)
            tens, comp, st, sc = self._judge(a, f, c)
            hit = tens | comp
        if not out_b:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        self.active = np.nonzero(self.breakable & self.intact)[0]
        if len(out_b) == 1:
            return out_b[0], out_m[0]
        return np.concatenate(out_b), np.concatenate(out_m)

    def _judge(self, a, f, c):
        """Bonds ``a`` with elastic forces ``f``: (tension, compression) flags, and
        their damaged strengths (tension, compression) by the counts now, plus the
        confinement terms ``c`` of every bond (None: off)."""
        factor = self._factors(self.bi[a], self.bj[a]) if self.alpha > 0.0 else 1.0
        ca = 0.0 if c is None else c[a]
        st = laws.confined_strength(self.ft[a], factor, ca)
        sc = laws.confined_strength(self.fc[a], factor, ca)
        return (laws.breaks_in_tension(f, st), laws.breaks_in_compression(f, sc), st, sc)

    def pressures(self, pos):
        """Each particle's :func:`~geodem.runtime.laws.particle_pressure` from its intact
        bonds at ``pos`` [Pa], compression positive.

        ``bincount`` adds a particle's shares in the order of the reference
        solver's bond CSR (the bonds it is the ``i`` of, then the ``j`` of, each
        in bond order; a broken bond's share is an exact 0): the same bits as
        :func:`geodem.solver.forces.confinement_terms`.
        """
        d = np.sqrt(((pos[self.bj] - pos[self.bi]) ** 2).sum(axis=1))
        share = np.where(self.intact, 0.5 * ((self.k * (self.rest - d)) * d), 0.0)
        virial = np.bincount(self._ends, weights=np.concatenate([share, share]),
                             minlength=len(self.radius))
        return laws.particle_pressure(virial, self.radius)

    def confinement(self, pos):
        """Every bond's :func:`~geodem.runtime.laws.confinement_strength` at ``pos`` [N],
        or None with the option off."""
        if self.friction == 0.0:
            return None
        p = self.pressures(pos)
        return laws.confinement_strength(self.friction, p[self.bi], p[self.bj], self.r_ij)

    def _factors(self, i, j):
        """Eq. 7/8's :func:`~geodem.runtime.laws.progressive_factor` of the bonds of particles
        ``i, j`` by the counts now.

        The law is scalar (numba compiles the same function for the reference
        solver): it is called once per distinct ``(n_i, n_j, n_i0, n_j0)``,
        of which a specimen has a few hundred at most, so that every factor
        has the kernel's bits (Python's float power is the C library's
        ``pow``, as numba's).
        """
        ni, nj, ni0, nj0 = self.n[i], self.n[j], self.n0[i], self.n0[j]
        base = int(self.n0.max()) + 1           # 0 <= n <= n0 < base
        keys, inverse = np.unique(((ni * base + nj) * base + ni0) * base + nj0,
                                  return_inverse=True)
        values = np.empty(len(keys))
        for q, key in enumerate(keys.tolist()):
            key, b0 = divmod(key, base)
            key, a0 = divmod(key, base)
            a, b = divmod(key, base)
            values[q] = laws.progressive_factor(a, b, a0, b0, self.alpha, self.bmax,
                                                self.sum_variant)
        return values[inverse.reshape(-1)]

    def _keep_worst(self, idx, f, tens, st, sc, i, j):
        """Of the flagged positions ``idx`` (into the checked bonds), those ``resolution``
        breaks: the most overloaded one, or those most overloaded at both particles.

        Overload = |F| / damaged strength in the bond's mode, as
        :func:`geodem.solver.forces.overload`; ties go to the lowest bond
        index (the checked bonds are in bond order).
        """
        with np.errstate(divide="ignore", invalid="ignore"):
            u = np.where(tens[idx], -f[idx] / st[idx], f[idx] / sc[idx])
        if self.resolution == "worst":
            return idx[[int(np.argmax(u))]]         # argmax: the first of equal maxima
        # The best flagged bond of every particle: sort the (particle, bond)
        # ends by particle, overload down, position up; take each particle's first.
        ends = np.concatenate([i[idx], j[idx]])
        pos_ = np.concatenate([idx, idx])
        uu = np.concatenate([u, u])
        order = np.lexsort((pos_, -uu, ends))
        e, q = ends[order], pos_[order]
        first = np.ones(len(e), bool)
        first[1:] = e[1:] != e[:-1]
        best = np.full(len(self.n), -1, np.int64)
        best[e[first]] = q[first]
        return idx[(best[i[idx]] == idx) & (best[j[idx]] == idx)]
