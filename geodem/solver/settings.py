"""What a :class:`~geodem.solver.simulation.Simulation` runs with: one record, checked once.

A load case's settings come from the contract (:meth:`Settings.from_params`,
the only place params.json is turned into solver settings); a packing or a
test builds one directly. The choice lists are the contract's.
"""
import math
import numbers
import os
from dataclasses import dataclass

from ..runtime import contract


#: ``threads = 0`` (auto) steps on more than one thread only from this many particles
#: on, and only while the machine has an idle core for each thread. Measured on 2
#: cores (benchmarks/threads.py, benchmarks/results/threads.json): on an idle machine
#: two threads give 1.5x at 10^3 particles and 1.9x from 4 800 on; beside one busy
#: process they give 0.40x at 10^3 and 0.89-0.96x from 4 800 on (OpenMP's threads
#: spin at every barrier for the one whose core is taken). A passive wait policy
#: made two threads 0.17x at 10^3 on an idle machine (threads_passive.json).
AUTO_PARALLEL_PARTICLES = 5000


def auto_threads(n_particles, cores=None, load=None):
    """The threads of ``threads = 0``: 1 below :data:`AUTO_PARALLEL_PARTICLES` or while
    the last minute's load leaves fewer idle cores than threads; else every core.

    ``cores`` and ``load`` default to numba's thread count and ``os.getloadavg()``.
    """
    if cores is None:
        import numba
        cores = numba.config.NUMBA_NUM_THREADS
    if n_particles < AUTO_PARALLEL_PARTICLES or cores <= 1:
        return 1
    if load is None:
        try:
            load = os.getloadavg()[0]
        except OSError:                  # no load average here: assume the worst
            return 1
    idle = int(cores - load + 0.5)
    return max(1, min(cores, idle))


@dataclass(frozen=True)
class Settings:
    """The solver's material, damping, failure law and numerics.

    Attributes
    ----------
    density, youngs_modulus : float
        Particle density [kg/m^3] and E of Eq. 2 [Pa].
    friction : float
        Coulomb coefficient of unbonded contacts.
    damping : str
        One of ``contract.DAMPING_KINDS``; ``damping_coefficient`` is Cundall's
        coefficient (local) or the critical damping ratio (viscous).
    timestep_safety : float
        ``dt = safety sqrt(m_min / k_max)`` where ``timestep`` is None.
    timestep : float or None
        The time step [s] as given (a load case's ``params.timestep_s``).
    skin : float
        Verlet skin over the mean radius.
    alpha, b, variant, bond_count : float, float, str, str
        Eq. 7/8 (``contract.Progressive``); ``alpha = 0``: no damage.
    check_interval, max_overlap : int, float
        Steps between stability checks; the overlap over radius reported as unstable.
    threads : int
        numba threads (0 = auto: :func:`auto_threads`).
    break_check_interval : int
        Steps between bond checks (0: never).
    break_resolution, broken_contact : str
        ``contract.BREAK_RESOLUTIONS``, ``contract.BROKEN_CONTACTS``.
    confinement_friction : float
        ``tan(phi_b)`` of the confinement-dependent bond strength
        (``contract.BondStrength``; 0: off, the paper's Eq. 6-8).
    virial : bool
        Sum the virial (a packing's mean pressure needs it; a load case does not).
    gravity : (3,) tuple
        Body force per unit mass [m/s^2] on every free particle.
    body_friction, tangential_ratio : float
        Coulomb coefficient and ``k_t / k_n`` of the contacts between particles of
        different bodies (the stones of a bed; :func:`geodem.solver.bodies.body_push`).
    """
    density: float
    youngs_modulus: float
    friction: float = 0.0
    damping: str = "local"
    damping_coefficient: float = 0.7
    timestep_safety: float = 0.2
    timestep: float = None
    skin: float = 0.3
    alpha: float = 0.0
    b: float = 4.0
    variant: str = "product"
    bond_count: str = "all"
    check_interval: int = 100
    max_overlap: float = 0.5
    threads: int = 0
    break_check_interval: int = 1
    break_resolution: str = "all"
    broken_contact: str = "surface"
    confinement_friction: float = 0.0
    virial: bool = True
    gravity: tuple = (0.0, 0.0, 0.0)
    body_friction: float = 0.0
    tangential_ratio: float = 0.25

    def __post_init__(self):
        # The scene's checks do not cover a Simulation built from Python, where
        # e.g. a skin <= 0 would rebuild the neighbour list forever.
        for name, choices in (("damping", contract.DAMPING_KINDS),
                              ("variant", contract.PROGRESSIVE_VARIANTS),
                              ("bond_count", contract.BOND_COUNTS),
                              ("break_resolution", contract.BREAK_RESOLUTIONS),
                              ("broken_contact", contract.BROKEN_CONTACTS)):
            self._need(name, getattr(self, name) in choices,
                       "one of " + ", ".join(map(repr, choices)))
        cf = self.confinement_friction
        self._need("confinement_friction", isinstance(cf, numbers.Real) and 0 <= cf < math.inf,
                   "a finite number >= 0")
        g = self.gravity
        self._need("gravity", len(g) == 3 and all(isinstance(x, numbers.Real)
                                                  and math.isfinite(x) for x in g),
                   "three finite numbers [m/s^2]")
        for name in ("body_friction", "tangential_ratio"):
            v = getattr(self, name)
            self._need(name, isinstance(v, numbers.Real) and 0 <= v < math.inf,
                       "a finite number >= 0")
        for name in ("density", "youngs_modulus", "timestep_safety", "skin", "max_overlap"):
            v = getattr(self, name)
            self._need(name, isinstance(v, numbers.Real) and 0 < v < math.inf,
                       "a finite number > 0")
        if self.timestep is not None:
            self._need("timestep", isinstance(self.timestep, numbers.Real)
                       and 0 < self.timestep < math.inf, "a finite number > 0")
        c = self.damping_coefficient
        if self.damping == "local":
            self._need("damping_coefficient", 0 <= c < 1, "in [0, 1) for local damping")
        elif self.damping == "viscous":
            self._need("damping_coefficient", 0 <= c < math.inf, "a finite number >= 0")
        for name, low in (("threads", 0), ("check_interval", 1), ("break_check_interval", 0)):
            v = getattr(self, name)
            self._need(name, isinstance(v, numbers.Integral) and v >= low,
                       f"an integer >= {low}")

    def _need(self, name, ok, what):
        if not ok:
            raise ValueError(f"Simulation {name}: must be {what}, got {getattr(self, name)!r}")

    @property
    def local_damping(self):
        """Cundall's coefficient (0 unless ``damping == "local"``)."""
        return float(self.damping_coefficient) if self.damping == "local" else 0.0

    @property
    def viscous_damping(self):
        """The critical damping ratio (0 unless ``damping == "viscous"``)."""
        return float(self.damping_coefficient) if self.damping == "viscous" else 0.0

    @classmethod
    def from_params(cls, params):
        """The settings of a load case's :class:`~geodem.runtime.contract.Params`.

        The reference engine checks bonds every ``interval`` steps or never
        (``break_check.mode`` "every" or "none"); the time step is the
        contract's, not derived again.
        """
        mat, dmp, pr, sv, bc = (params.material, params.damping, params.progressive,
                                params.solver, params.break_check)
        if bc.mode not in ("every", "none"):
            raise ValueError("params.break_check.mode: the reference engine checks breakage "
                             "every `interval` steps (mode 'every') or never ('none')")
        return cls(density=mat.density, youngs_modulus=mat.youngs_modulus,
                   friction=mat.friction, damping=dmp.kind, damping_coefficient=dmp.coefficient,
                   timestep_safety=sv.timestep_safety, timestep=params.timestep_s, skin=sv.skin,
                   alpha=pr.alpha, b=pr.b, variant=pr.variant, bond_count=pr.count,
                   check_interval=sv.check_interval, max_overlap=sv.max_overlap,
                   threads=sv.threads,
                   break_check_interval=bc.interval if bc.mode == "every" else 0,
                   break_resolution=bc.resolution, broken_contact=params.broken_contact,
                   confinement_friction=params.bond_strength.confinement_friction,
                   virial=False, gravity=tuple(params.gravity),
                   body_friction=params.bodies.friction,
                   tangential_ratio=params.bodies.tangential_ratio)
