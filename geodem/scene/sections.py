"""Scene sections of the bonded rock model and its laboratory tests.

Registered into :data:`geodem.scene.schema.SECTIONS` by ``scene.py``; kept here so
that the packing sections and the rock sections can grow independently.

What is a material and what is the model: the values of the rock (density,
E_b, the bond strengths R_mT and R_mC, friction) are ``[material]``'s and
have no defaults (a scene names a preset or gives them). The values below
that default to the paper's (clusters five times stiffer and unbreakable,
a quarter of the particles free, progressive failure alpha = 1.5, b = 4;
section 2.3) define the paper's *model* of a bonded rock: the paper keeps
them for both of its materials and calibrates E_b, R_mT and R_mC on top of
them, so they are defaults of the model, not of a material.
"""
from dataclasses import dataclass

from ..errors import SceneError
from ..runtime.contract import (BOND_COUNTS, BREAK_RESOLUTIONS, BROKEN_CONTACTS,
                                PROGRESSIVE_VARIANTS, STOP_RULES)
from .kinds import KINDS
from .fields import param

#: [bonds] keys of earlier scene files that are [material] keys now.
MOVED_TO_MATERIAL = ("tensile_strength", "compressive_strength")


@dataclass(frozen=True)
class SpecimenSection:
    source: str = param("", "a specimen .npz to reuse (packed or bonded; relative to the "
                            "scene file); empty = pack it from [packing]", type=str)
    shape: str = param("auto", "specimen shape: auto = prism for a box packing, cylinder for a "
                               "cylinder packing; stone = a ballast stone cut out of the "
                               "packing ([stone])",
                       choices=("auto", "prism", "cylinder", "disc", "stone", "bed"))
    cut: bool = param(False, "cut the shape (cut_size, centred) out of the packing instead of "
                             "using the packing domain as the shape", type=bool)
    cut_size: tuple = param((), "prism: [x, y, z]; cylinder/disc: [diameter, height]",
                            kind="length", low=0, low_open=True)
    rebond: bool = param(False, "with a bonded source: discard its bonds and bond again from "
                                "[bonds]/[clusters]", type=bool)

    def check(self, name):
        if self.cut and self.shape in ("stone", "bed"):
            raise SceneError(f"{name}.cut", f"a {self.shape}'s stones are always cut out of "
                             "the packing (by their planes, [stone]): leave cut = false")
        if self.cut:
            need = 3 if self.shape == "prism" else 2
            if self.shape == "auto":
                raise SceneError(f"{name}.shape", "cut = true needs an explicit shape")
            if len(self.cut_size) != need:
                raise SceneError(f"{name}.cut_size", f"a {self.shape} cut needs {need} lengths")


@dataclass(frozen=True)
class StoneSection:
    """A ballast stone: tangent planes on a perturbed ellipsoid (specimen.shape = 'stone')."""
    particles: int = param(500, "particle centres the stone holds: it is scaled to hold this "
                                "many (the paper: 300, 500, 700, 1000); the packing needs "
                                "about 4 particles per stone particle", type=int, low=4)
    aspect: tuple = param((0.8, 0.6), "[b/a, c/a] of the ellipsoid before their variation "
                                      "(1 >= b/a >= c/a > 0)", low=0, low_open=True, high=1.0)
    variation: float = param(0.1, "a, b/a and c/a each scaled by a uniform factor in "
                                  "[1 - variation, 1 + variation]", low=0.0, high=1.0,
                             high_open=True)
    surface_move: float = param(0.3, "largest turn of a tangent point along the surface [rad]",
                                low=0.0, high=0.785, high_open=True)
    normal_move: float = param(0.05, "largest move of a tangent point along the normal, over "
                                     "its distance from the centre", low=0.0, high=0.5,
                               high_open=True)
    sets: int = param(2, "sets of six tangent planes (the paper: 2; each after the first in a "
                         "random orientation)", type=int, low=1, high=10)
    size: float = param(0.0, "equivalent diameter (6 V / pi)^(1/3) the cut stone is scaled "
                             "to, particles with it (0 = as cut, at the packing's scale; the "
                             "paper's stones are about 50 mm across)", kind="length", low=0.0)

    def check(self, name):
        if not isinstance(self.aspect, tuple) or len(self.aspect) != 2:
            raise SceneError(f"{name}.aspect", f"must be two ratios [b/a, c/a], got "
                             f"{self.aspect!r}")
        if self.aspect[1] > self.aspect[0]:
            raise SceneError(f"{name}.aspect", f"must be [b/a, c/a] with c/a <= b/a (the "
                             f"semi-axes a >= b >= c), got {list(self.aspect)}")


@dataclass(frozen=True)
class BondsSection:
    rest_length: str = param("IL0", "Eq. 5: IL0 = |x_i - x_j| (relaxed), IL1 = r_i + r_j "
                                    "(internal stress)", choices=("IL0", "IL1"))
    tolerance: float = param(0.0, "bond pairs with gap < tolerance * r_ij (0: overlapping only)",
                             low=0.0, high=1.0)
    # docs/model_options.md; geodem.construct.bonding.scatter_strengths
    strength_weibull_modulus: float = param(0.0, "option: each breakable bond's two strengths "
                                                 "times a Weibull factor of this modulus m "
                                                 "and mean 1, drawn at construction from the "
                                                 "seed's stream 13 (after YADE's JCFpm "
                                                 "xSectionWeibullShapeParameter, Weibull "
                                                 "1951; 0 = off, "
                                                 "every bond Eq. 6's)", low=0.0)

    @classmethod
    def prepare(cls, name, table):
        """Refuse the bond strengths here: they are material values (``[material]``)."""
        for key in MOVED_TO_MATERIAL:
            if key in table:
                raise SceneError(f"{name}.{key}", f"is a material value: give it as "
                                 f"material.{key}, or name a material preset "
                                 "(geodem materials lists them)")
        return table

    def check(self, name):
        m = self.strength_weibull_modulus
        if 0 < m < 0.5:
            # 1 / Gamma(1 + 1/m) under 1e-6 and a spread over many decades:
            # no longer a strength scatter
            raise SceneError(f"{name}.strength_weibull_modulus", f"must be 0 (off) or at least "
                             f"0.5 (got {m}; rock: about 3-30)")
        if self.rest_length == "IL1" and self.tolerance > 0:
            # IL1 stores r_i + r_j as rest length: a pair bonded across a gap
            # g starts in tension k g, beyond R_mT for any g above ~1e-3 r.
            raise SceneError(f"{name}.tolerance", f"must be 0 with rest_length = 'IL1' (got "
                             f"{self.tolerance}): IL1 bonds across a gap start in tension "
                             "beyond their strength; bond overlapping pairs only")


@dataclass(frozen=True)
class ClustersSection:
    enabled: bool = param(True, "build clusters by the 3-D stamp logic", type=bool)
    stamp_radius: tuple = param((1.5, 3.0), "[min, max] stamp radius over the mean particle "
                                "radius (uniform)", low=0, low_open=True)
    free_fraction: float = param(0.25, "target fraction of particles outside every cluster "
                                       "(paper: about 1/4, section 2.3)",
                                 low=0.0, high=1.0, high_open=True)
    stiffness_factor: float = param(5.0, "stiffness of intra-cluster bonds over Eq. 2 "
                                         "(paper: 5, section 2.3)", low=0, low_open=True)
    breakable: bool = param(False, "intra-cluster bonds may break (paper: no, section 2.3)",
                            type=bool)
    max_attempts: int = param(20000, "random stamp placements tried", type=int, low=1)

    def check(self, name):
        if len(self.stamp_radius) != 2 or self.stamp_radius[0] > self.stamp_radius[1]:
            raise SceneError(f"{name}.stamp_radius", "must be [min, max] with min <= max")


@dataclass(frozen=True)
class ProgressiveSection:
    alpha: float = param(1.5, "alpha of Eq. 8 (0 = no progressive failure; paper: 1.5 with "
                              "clusters, section 2.3)", low=0.0)
    b: float = param(4.0, "maximal exponent b of Eq. 8 (paper: 4 with clusters, section 2.3)",
                     low=0.0)
    variant: str = param("product", "Eq. 7 with the product or the (weaker) sum of bond counts",
                         choices=PROGRESSIVE_VARIANTS)
    count: str = param("all", "n_c of Eq. 7/8: all bonds of a particle (its coordination "
                              "number at t = 0, as the paper says) or its breakable ones only",
                       choices=BOND_COUNTS)


@dataclass(frozen=True)
class BreakageSection:
    """How a bond breaks and what it leaves (not part of the specimen: no rebuild)."""
    # benchmarks/failure_process.py (docs/failure_process.md): with
    # "surface" every broken IL0 bond of the examples pushes with k delta_0,
    # about a bond's tensile strength, and the UCS specimen disintegrates.
    broken_contact: str = param("rest_length", "the contact that replaces a broken bond pushes "
                                               "from min(L, r_i + r_j) (rest_length: an IL0 "
                                               "pair stays as relaxed as its bond was) or from "
                                               "the sphere surfaces (surface)",
                                choices=BROKEN_CONTACTS)
    resolution: str = param("all", "bonds over strength at one check: all break (counts of "
                                   "the step's start); cascade: re-checked with the new counts "
                                   "at the same positions; worst: only the most overloaded; "
                                   "worst_per_particle: the most overloaded at each particle",
                            choices=BREAK_RESOLUTIONS)
    # docs/model_options.md; geodem.runtime.laws.confinement_strength
    confinement_friction_angle: float = param(0.0, "option: phi_b [deg] of a confinement-"
                                                   "dependent strength after Wang & Tonon "
                                                   "(2009): both breaking forces of a bond "
                                                   "grow by tan(phi_b) max(0, p_ij) pi "
                                                   "r_ij^2, p_ij the mean of its particles' "
                                                   "mean stresses from their intact bonds "
                                                   "(0 = off, the paper's Eq. 6-8)",
                                              kind="angle", low=0.0, high=90.0,
                                              high_open=True)


@dataclass(frozen=True)
class LabTestSection:
    kind: str = param("uniaxial_compression", "laboratory test (see the test kinds below)",
                      choices=tuple(KINDS))
    axis: int = param(2, "loading axis (0, 1, 2) of prism/cylinder tests", type=int, low=0,
                      high=2)
    strain_rate: float = param(10.0, "axial strain rate (platen or frame speed / length)",
                               kind="rate", low=0, low_open=True)
    frame: str = param("glued", "uniaxial loading frame: glued end layers (the paper) or two "
                                "rigid platens at the packing box's faces, seated flat "
                                "(compression only; see platen_friction)",
                       choices=("glued", "platens"))
    end_layer: float = param(1.0, "thickness of the glued end layers in mean diameters",
                             low=0, low_open=True)
    max_strain: float = param(0.01, "stop at this axial strain (loading sense)", low=0,
                              low_open=True)
    drop_fraction: float = param(0.5, "the specimen failed once, after the peak, stress < this "
                                      "x peak (stop = stress_drop stops there)", low=0.0,
                                 high=1.0)
    stop: str = param("stress_drop", "stress_drop: stop at the failure (or max_strain); "
                                     "max_strain: always load to max_strain (post-peak curve)",
                      choices=STOP_RULES)
    min_strain_after_peak: float = param(0.0005, "... and the strain is this far past the peak",
                                         low=0.0)
    max_steps: int = param(2_000_000, "step budget", type=int, low=1)
    settle_steps: int = param(5000, "steps with the frame at rest before loading (lets an "
                                    "IL1 specimen reach its preloaded equilibrium)", type=int,
                              low=0)
    record_interval: int = param(100, "steps between history rows", type=int, low=1)
    platen_stiffness: float = param(1.0, "platen stiffness scale (Brazilian, crushing, "
                                         "frame = 'platens')", low=0, low_open=True)
    platen_friction: float = param(0.0, "Coulomb coefficient of the platens' contacts "
                                        "(Brazilian, crushing, frame = 'platens')", low=0.0)
    break_check_interval: int = param(1, "steps between breakage checks", type=int, low=1)
    vtk_strains: tuple = param((), "axial strains (loading sense) at which to write VTK "
                                   "(the final state is always written)", low=0)
    modulus_window: tuple = param((0.1, 0.5), "E is fitted on the pre-peak stress window "
                                  "[lo, hi] x (peak - initial stress) above the initial stress",
                                  low=0.0, high=1.0)
    crack_initiation_fraction: float = param(0.005, "crack initiation: stress when the broken "
                                             "bonds first reach this fraction of the breakable "
                                             "bonds", low=0, low_open=True, high=1.0)
    dynamic_ratio: float = param(1e-2, "the peak is the largest stress among the rows whose "
                                       "kinetic energy is at most this fraction of the frame's "
                                       "work (leaves out the impact spike of a collapse)",
                                 low=0, low_open=True)
    # The granite UCS example at 1000 particles, seeds 1 and 2, against 5 1/s (the
    # accurate preset): the ratio grows as the rate squared and the peak's error as its
    # square root, about 5.5 sqrt(ratio): 10 1/s 1.2e-5 / 5.6e-5 (C0 +1.8 / +2.3 %),
    # 20 1/s 6.1e-5 / 1.5e-4 (+3.6 / +7.1 %), 40 1/s 2.7e-4 / 4.4e-4 (+8.0 / +12.7 %).
    # 6e-5 passes the runs within the balanced preset's stated C0 error (2.2 %) and no
    # other; the old 5e-4 passed 40 1/s at +8 %.
    quasi_static_limit: float = param(6e-5, "a run is quasi-static when, before the peak "
                                            "(rows above half of it, before the first break), "
                                            "the kinetic energy relative to the frame's motion "
                                            "is below this fraction of the frame's work "
                                            "(median)", low=0, low_open=True)

    def check(self, name):
        lo, hi = (self.modulus_window + (None, None))[:2]
        if len(self.modulus_window) != 2 or lo >= hi:
            raise SceneError(f"{name}.modulus_window", "must be [lo, hi] with lo < hi")


@dataclass(frozen=True)
class TriaxialSection:
    """The confining system of a triaxial test (test.kind = 'triaxial_compression')."""
    confinement: float = param(0.0, "confining pressure sigma_3 (0: the uniaxial test)",
                               kind="pressure", low=0)
    membrane: str = param("plates", "plates: a membrane of small pressure plates, each free to "
                                    "move along its normal (the paper's section 3.2.1); walls: "
                                    "one rigid pressure wall per lateral face",
                          choices=("plates", "walls"))
    plate_size: float = param(2.5, "side of a membrane plate in mean particle diameters (the "
                                   "faces are tiled by whole plates of about this side)",
                              low=0, low_open=True)
    plate_mass: float = param(5.0, "a plate's mass in mean particle masses (a wall: the mass of "
                                   "the plates it replaces, in proportion to its area)",
                              low=0, low_open=True)
    plate_overlap: float = param(0.05, "plate contact stiffness: the overlap over r_i of a "
                                       "particle carrying the pressure on pi r_i^2 (k = pi "
                                       "sigma_3 r_i / plate_overlap: the overlap does not depend "
                                       "on the pressure)", low=0, low_open=True, high=1.0)
    tolerance: float = param(0.01, "the confining phase ends when the axial and the confining "
                                   "stress are this close to sigma_3 (relative)", low=0,
                             low_open=True, high=0.5)
    ramp_transits: float = param(50.0, "time of the pressure ramp in wave transits L / "
                                       "sqrt(E / rho) along the specimen (at least; or the time "
                                       "the loading takes to reach sigma_3 / E)",
                                 low=0, low_open=True)


@dataclass(frozen=True)
class BedSection:
    """A bed of breakable stones in a container (specimen.shape = 'bed'; docs/bed.md)."""
    stones: int = param(8, "number of stones", type=int, low=1)
    particles: int = param(200, "particle centres each stone holds ([stone]'s shape keys "
                                "shape each stone, each its own draw)", type=int, low=4)
    grading: tuple = param(((31.5, 0.0), (40.0, 30.0), (50.0, 70.0), (63.0, 100.0)),
                           "[[sieve size in mm, % passing by mass], ...], sizes rising: each "
                           "stone's equivalent diameter is drawn from it (an illustrative "
                           "31.5-63 mm ballast grading)", type=list)
    container: str = param("box", "box, or cylinder (a prism of 24 rigid planes tangent to "
                                  "the circle)", choices=("box", "cylinder"))
    size: tuple = param((0.2, 0.2), "box: [x, y]; cylinder: [diameter]", kind="length", low=0,
                        low_open=True)
    fill_height: float = param(0.25, "the stones are placed below this height (refused if "
                                     "they do not fit)", kind="length", low=0, low_open=True)
    friction: float = param(-1.0, "Coulomb coefficient between stones (required: -1 means "
                                  "not given; the contacts inside a stone keep "
                                  "material.friction)")
    tangential_ratio: float = param(0.25, "tangential over normal stiffness of the contacts "
                                          "between stones (YADE's FrictMat default)", low=0)
    wall_friction: float = param(0.0, "Coulomb coefficient of the container's side walls",
                                 low=0)
    floor_friction: float = param(0.5, "Coulomb coefficient of the container's floor (a "
                                       "frictionless floor lets a heap spread for ever)",
                                  low=0)
    breakable: bool = param(True, "the stones' bonds may break (false: every bond of the bed "
                                  "unbreakable, the comparison without breakage)", type=bool)
    gravity: float = param(9.81, "gravitational acceleration [m/s^2], along -z", low=0)
    rest_ratio: float = param(0.01, "the bed is settled when its unbalanced force ratio (mean "
                                    "net force over mean weight) is below this", low=0,
                              low_open=True)
    settle_time: float = param(1.0, "time budget of the settling under gravity [s] (refused "
                                    "beyond)", low=0, low_open=True)
    settle_gravity: float = param(1000.0, "the heap first settles under this multiple of "
                                          "gravity until at rest on the scale of the heap "
                                          "under gravity, which then falls to gravity in "
                                          "stages: the same path in sqrt(multiple) times "
                                          "fewer steps while the contacts stay stiff (1: "
                                          "gravity alone; docs/bed.md)", low=1)
    stress: float = param(0.0, "oedometer: stop once the platen's stress reaches this (0: at "
                               "test.max_strain)", kind="pressure", low=0)
    cycles: int = param(0, "unload-reload cycles between cycle_force's two forces (0: "
                           "monotonic)", type=int, low=0)
    cycle_force: tuple = param((), "[low, high] force on the platen or sleeper between which it "
                                   "cycles", kind="force", low=0)
    sleeper: tuple = param((0.1, 0.1), "sleeper test: [x, y] of the sleeper's footprint, "
                                       "centred on the bed", kind="length", low=0, low_open=True)

    def check(self, name):
        rows = self.grading
        for i, row in enumerate(rows):
            if not (isinstance(row, tuple) and len(row) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in row)):
                raise SceneError(f"{name}.grading[{i}]", "each row is [sieve size in mm, % "
                                 f"passing], got {row!r}")
        if len(rows) < 2:
            raise SceneError(f"{name}.grading", "needs at least two sieves")
        sizes, passing = [r[0] for r in rows], [r[1] for r in rows]
        if not all(b > a > 0 for a, b in zip(sizes, sizes[1:])) or sizes[0] <= 0:
            raise SceneError(f"{name}.grading", f"sieve sizes must rise and be > 0, got {sizes}")
        if not (all(b >= a for a, b in zip(passing, passing[1:])) and passing[0] == 0
                and passing[-1] == 100):
            raise SceneError(f"{name}.grading", "% passing must rise from 0 at the smallest "
                             f"sieve to 100 at the largest (the stones' sizes lie between), "
                             f"got {passing}")
        need = 2 if self.container == "box" else 1
        if len(self.size) != need:
            raise SceneError(f"{name}.size", f"a {self.container} needs {need} length(s), got "
                             f"{len(self.size)}")
        if self.cycles and len(self.cycle_force) != 2:
            raise SceneError(f"{name}.cycle_force", "cycles need [low, high] forces")
        if len(self.cycle_force) == 2 and not self.cycle_force[0] < self.cycle_force[1]:
            raise SceneError(f"{name}.cycle_force", f"low must be below high, got "
                             f"{list(self.cycle_force)}")
        if len(self.sleeper) != 2:
            raise SceneError(f"{name}.sleeper", "the footprint is [x, y]")
        extent = self.size if self.container == "box" else self.size * 2
        if any(a > b for a, b in zip(self.sleeper, extent)):
            raise SceneError(f"{name}.sleeper", f"the footprint {list(self.sleeper)} m exceeds "
                             f"the container's {list(extent)} m")

    @property
    def sieves_m(self):
        """The grading's sieve sizes [m] (the scene gives mm, as a lab's table)."""
        return tuple(1e-3 * float(r[0]) for r in self.grading)

    @property
    def passing(self):
        """The grading's mass fractions passing each sieve (0-1)."""
        return tuple(0.01 * float(r[1]) for r in self.grading)


ROCK_SECTIONS = {
    "specimen": SpecimenSection,
    "stone": StoneSection,
    "bonds": BondsSection,
    "clusters": ClustersSection,
    "progressive": ProgressiveSection,
    "breakage": BreakageSection,
    "test": LabTestSection,
    "triaxial": TriaxialSection,
    "bed": BedSection,
}
