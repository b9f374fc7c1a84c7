"""The run-directory contract: ``loadcase.json`` and ``params.json`` as typed, versioned data.

Every engine runtime reads its inputs through these frozen dataclasses
instead of re-reading dicts with defaults of its own: ``from_dict`` raises
:class:`ParseError` naming every missing or unknown key and every value of
the wrong type, and refuses a file of another schema version. The module is
stdlib only: it is copied into every YADE (and LIGGGHTS) run directory with
the rest of :mod:`geodem.runtime` and imported there.

``docs/run_directory.md`` is generated from the field documentation here
(:func:`geodem.runtime.contract_docs.markdown`; ``tests/unit/test_contract.py`` checks it
is up to date).
"""
import dataclasses
import json
import math
import os

from .records import ParseError, Record, _field, record  # noqa: F401 (re-exported)

#: Version of loadcase.json and params.json. 1: the unversioned dicts of
#: geodem 0.1 (before issue 9); 2: this module; 3: the failure-process
#: readings (``stop.rule``, ``progressive.count``, ``break_check.resolution``,
#: ``broken_contact``; issue 10); 4: ``Plate.friction`` and ``Plate.seated``
#: (the loading frame of platens, issue 10); 5: finite plates
#: (``Plate.tangent``, ``Plate.half_extents``) and ``LoadCase.confinement``
#: (the triaxial test's membrane, issue 11); 6: ``Params.bond_strength`` (the
#: confinement-dependent bond strength, issue 31); 7: ``Params.gravity``,
#: ``Params.bodies`` (the stones of a bed), ``Stop.max_stress_Pa`` and
#: ``LoadCase.cycles`` (the bed's oedometer and sleeper tests, issue 33).
SCHEMA_VERSION = 7

PLATE_CONTROLS = ("velocity", "pressure")
MEASURE_SOURCES = ("group", "plate")
DAMPING_KINDS = ("local", "viscous", "none")
PROGRESSIVE_VARIANTS = ("product", "sum")
BREAK_CHECK_MODES = ("every", "adaptive", "none")
#: Which bonds of a particle are its ``n_c`` in Eq. 7/8.
BOND_COUNTS = ("all", "breakable")
#: How the bonds over strength at one check break (geodem.runtime.breakage).
BREAK_RESOLUTIONS = ("all", "cascade", "worst", "worst_per_particle")
#: Where the contact that replaces a broken bond starts pushing.
BROKEN_CONTACTS = ("surface", "rest_length")
STOP_RULES = ("stress_drop", "max_strain")
#: Why a run ended (``RunStatus.stop_reason``).
STOP_REASONS = ("max_strain", "stress_drop", "max_stress", "cycles", "max_steps",
                "failed_before_loading", "confinement_not_reached")

# -- loadcase.json ----------------------------------------------------------
@record
class Group(Record):
    """Particles glued to the loading frame: all translational DOFs prescribed, no rotation."""
    name: str = _field("str", "name (the measure and the frame refer to it)")
    particles: tuple = _field("ints", "particle indices")
    velocity: tuple = _field("vec3", "prescribed velocity [m/s] once the loading starts")


@record
class Plate(Record):
    """A rigid plane (normal into the specimen); repulsive contact ``stiffness_scale k``.

    ``control = "velocity"``: it moves at ``velocity``. ``"pressure"``: a
    point mass ``mass_kg`` pushed into the specimen by ``pressure_Pa *
    area_m2`` and by its contacts (a membrane plate).
    """
    name: str = _field("str", "name")
    point: tuple = _field("vec3", "a point of the plane at the start [m]")
    normal: tuple = _field("vec3", "unit normal pointing into the specimen")
    velocity: tuple = _field("vec3", "prescribed velocity [m/s] (velocity control; the "
                                     "start velocity under pressure control)")
    stiffness_scale: float = _field("float", "contact stiffness over pi/2 E r_i")
    control: str = _field("str", "velocity or pressure", PLATE_CONTROLS)
    pressure_Pa: float = _field("float", "pressure on the plate (pressure control; 0 "
                                         "otherwise)")
    area_m2: float = _field("float", "area the pressure acts on (pressure control; 0 "
                                     "otherwise)")
    mass_kg: float = _field("float", "the plate's mass (pressure control; 0 otherwise)")
    friction: float = _field("float", "Coulomb coefficient of its contacts (the law of the "
                                      "particle contacts; 0: frictionless)")
    seated: bool = _field("bool", "true: each particle's contact is measured from its gap at "
                                  "the start, min(r_i, gap_i) (the end faces start flat and "
                                  "relaxed against the plate); false: from r_i")
    # The two fields below have constructor defaults (an unbounded plane);
    # loadcase.json must still give them (from_dict requires every key).
    tangent: tuple = dataclasses.field(default=(0.0, 0.0, 0.0), metadata={
        "kind": "vec3", "choices": None,
        "doc": "a finite plate's first in-plane unit axis ([0, 0, 0] for an unbounded plane)"})
    half_extents: tuple = dataclasses.field(default=(), metadata={
        "kind": "floats", "choices": None,
        "doc": "[along tangent, along normal x tangent]: a finite rectangle whose contacts "
               "are the particles whose centre projects inside it [m]; []: an unbounded "
               "plane"})

    @property
    def finite(self):
        """Whether the plate is a finite rectangle (else an unbounded plane)."""
        return len(self.half_extents) == 2

    def check(self, where):
        if len(self.half_extents) not in (0, 2) or any(h <= 0 for h in self.half_extents):
            raise ParseError(f"{where}.half_extents: must be [] (unbounded) or two numbers "
                             f"> 0 (got {list(self.half_extents)})")
        if self.finite:
            t = self.tangent
            nt = math.sqrt(sum(x * x for x in t))
            dot = sum(a * b for a, b in zip(t, self.normal))
            if abs(nt - 1.0) > 1e-9 or abs(dot) > 1e-9:
                raise ParseError(f"{where}.tangent: a finite plate needs a unit tangent "
                                 f"normal to its normal (|t| = {nt:.6g}, t.n = {dot:.3g})")
        if not self.friction >= 0.0:
            raise ParseError(f"{where}.friction: must be >= 0 (got {self.friction})")
        if self.control == "pressure" and (self.mass_kg <= 0 or self.area_m2 <= 0):
            raise ParseError(f"{where}: a pressure-controlled plate needs mass_kg > 0 and "
                             f"area_m2 > 0 (got {self.mass_kg}, {self.area_m2})")
        n = math.sqrt(sum(x * x for x in self.normal))
        if abs(n - 1.0) > 1e-9:
            raise ParseError(f"{where}.normal: must be a unit vector (|n| = {n:.6g})")


@record
class Measure(Record):
    """How force and strain are read: the measuring boundary against the opposite one."""
    source: str = _field("str", "group or plate: what the two boundaries are",
                         MEASURE_SOURCES)
    name: str = _field("str", "the measuring boundary (force is read on it)")
    opposite: str = _field("str", "the opposite boundary (strain is the change of the "
                                  "distance between the two)")
    area_m2: float = _field("float", "stress = force / area_m2 (pi D t / 2 for the "
                                     "Brazilian test: its tensile stress directly)")
    length_m: float = _field("float", "strain = change of distance / length_m")
    lateral_axes: tuple = _field("ints", "axes the lateral strain is averaged over")


@record
class Stop(Record):
    """When a run stops (:class:`geodem.runtime.stop.StopRule`)."""
    rule: str = _field("str", "stress_drop: stop at the drop below drop_fraction x peak (or at "
                              "max_strain); max_strain: always run to max_strain", STOP_RULES)
    max_strain: float = _field("float", "stop beyond this strain (loading sense)")
    drop_fraction: float = _field("float", "after the peak, stop once stress < this x peak")
    min_strain_after_peak: float = _field("float", "... and the strain is this far past it")
    max_steps: int = _field("int", "step budget of the loading (the settle steps come on top)")
    require_breaks: bool = _field("bool", "a drop counts only with the crack-initiation "
                                          "number of bonds broken during the loading")
    # A constructor default (no stress limit); loadcase.json must still give it.
    max_stress_Pa: float = dataclasses.field(default=0.0, metadata={
        "kind": "float", "choices": None,
        "doc": "stop once the stress (loading sense) reaches this [Pa] (0: no such limit)"})

    def check(self, where):
        if not 0.0 <= self.max_stress_Pa < math.inf:
            raise ParseError(f"{where}.max_stress_Pa: must be a finite number >= 0 (got "
                             f"{self.max_stress_Pa})")


@record
class Cycles(Record):
    """Unloading and reloading (the bed's oedometer and sleeper tests).

    The measuring plate moves at its velocity until the stress reaches
    ``high_Pa``, then back at the same speed until it falls to ``low_Pa``: one
    cycle; then forward again. The run ends after ``count`` cycles (stop reason
    ``cycles``). ``count = 0``: monotonic loading.
    """
    count: int = _field("int", "unload-reload cycles (0: none)")
    low_Pa: float = _field("float", "stress [Pa] at which an unloading turns to reloading")
    high_Pa: float = _field("float", "stress [Pa] at which a loading turns to unloading")

    def check(self, where):
        if self.count < 0:
            raise ParseError(f"{where}.count: must be >= 0 (got {self.count})")
        if self.count and not 0.0 <= self.low_Pa < self.high_Pa < math.inf:
            raise ParseError(f"{where}: cycles need 0 <= low_Pa < high_Pa (got "
                             f"{self.low_Pa}, {self.high_Pa})")


#: Monotonic loading.
NO_CYCLES = Cycles(count=0, low_Pa=0.0, high_Pa=0.0)


@record
class AnalysisSettings(Record):
    """How the metrics are read (``geodem/analysis/stress_strain.py``)."""
    modulus_window: tuple = _field("floats", "[lo, hi] stress window of the E fit")
    crack_initiation_fraction: float = _field("float", "crack initiation: broken fraction "
                                                       "of the breakable bonds")
    dynamic_ratio: float = _field("float", "rows above this kinetic/work ratio are dynamic")
    quasi_static_limit: float = _field("float", "limit of the pre-peak kinetic/work ratio")
    vtk_strains: tuple = _field("floats", "strains (loading sense) with VTK snapshots")


@record
class Confinement(Record):
    """The confining phase of a triaxial test (:meth:`geodem.runtime.loop.Loop.confine`).

    After the settle phase the pressure of every pressure-controlled plate
    rises linearly from 0 to ``pressure_Pa`` over ``ramp_time_s`` while the
    measuring group is servo-controlled along the axis to the same axial
    stress (a hydrostatic state); the phase ends once the axial stress and the
    confining stress measured on the plates are within ``tolerance`` of the
    pressure. The pressure is then held while the loading runs.
    ``pressure_Pa = 0``: no such phase.
    """
    pressure_Pa: float = _field("float", "confining pressure sigma_3 [Pa] (0: none)")
    ramp_time_s: float = _field("float", "time over which the pressure rises to pressure_Pa")
    max_time_s: float = _field("float", "time budget of the whole phase (the run stops with "
                                        "confinement_not_reached beyond it)")
    tolerance: float = _field("float", "relative tolerance of the axial and confining stress")
    servo_time_s: float = _field("float", "time constant of the axial servo: the frame moves at "
                                          "(target - stress) / servo_modulus_Pa x length / "
                                          "servo_time_s")
    servo_modulus_Pa: float = _field("float", "modulus the servo assumes (an upper bound of "
                                              "the specimen's keeps it stable)")
    servo_speed_m_s: float = _field("float", "the servo's speed limit [m/s]")

    def check(self, where):
        if self.pressure_Pa < 0:
            raise ParseError(f"{where}.pressure_Pa: must be >= 0 (got {self.pressure_Pa})")
        if self.pressure_Pa > 0:
            for k in ("ramp_time_s", "max_time_s", "tolerance", "servo_time_s",
                      "servo_modulus_Pa", "servo_speed_m_s"):
                if not getattr(self, k) > 0:
                    raise ParseError(f"{where}.{k}: must be > 0 with a confining pressure")


#: No confining phase (every test but the confined triaxial one).
NO_CONFINEMENT = Confinement(pressure_Pa=0.0, ramp_time_s=0.0, max_time_s=0.0, tolerance=0.0,
                             servo_time_s=0.0, servo_modulus_Pa=0.0, servo_speed_m_s=0.0)


@record
class LoadCase(Record):
    """``loadcase.json``: which particles and plates load the specimen, what is measured."""
    schema: int = _field("int", f"contract version ({SCHEMA_VERSION})")
    kind: str = _field("str", "test kind (geodem's registry of test kinds)")
    axis: int = _field("int", "loading axis (0, 1, 2)")
    sign: float = _field("float", "+1 where the test loads in compression (the contract's "
                                  "positive sense), -1 in tension")
    groups: tuple = _field((Group,), "glued particle groups")
    plates: tuple = _field((Plate,), "rigid plates")
    measure: Measure = _field(Measure, "the measured boundary pair")
    signals: tuple = _field("strs", "history.csv columns measured (geodem.runtime.signals)")
    stop: Stop = _field(Stop, "stop rule")
    analysis: AnalysisSettings = _field(AnalysisSettings, "how the metrics are read")
    record_interval: int = _field("int", "steps between history rows")
    settle_steps: int = _field("int", "steps with the frame at rest before the loading")
    strain_rate_per_s: float = _field("float", "nominal strain rate [1/s]")
    confinement: Confinement = dataclasses.field(default=NO_CONFINEMENT, metadata={
        "kind": Confinement, "choices": None,
        "doc": "the confining phase (pressure_Pa = 0: none)"})
    cycles: Cycles = dataclasses.field(default=NO_CYCLES, metadata={
        "kind": Cycles, "choices": None,
        "doc": "unloading and reloading of the measuring plate (count = 0: monotonic)"})

    def check(self, where):
        _check_schema(self.schema, where)
        if self.cycles.count:
            if self.measure.source != "plate" or \
                    self.plate(self.measure.name).control != "velocity":
                raise ParseError(f"{where}.cycles: the cycled boundary is the measuring "
                                 "plate, moved at a velocity (measure.source = 'plate')")
        if self.confinement.pressure_Pa > 0:
            if self.measure.source != "group":
                raise ParseError(f"{where}.confinement: the axial servo drives the measuring "
                                 "group (measure.source = 'group')")
            if not self.pressure_plates:
                raise ParseError(f"{where}.confinement: a confining pressure needs "
                                 "pressure-controlled plates")
        names = [g.name for g in self.groups] + [p.name for p in self.plates]
        if len(set(names)) != len(names):
            raise ParseError(f"{where}: group and plate names must be unique ({names})")
        pool = [g.name for g in self.groups] if self.measure.source == "group" \
            else [p.name for p in self.plates]
        for key in ("name", "opposite"):
            v = getattr(self.measure, key)
            if v not in pool:
                raise ParseError(f"{where}.measure.{key}: no {self.measure.source} {v!r} "
                                 f"(have {pool})")
        if self.measure.name == self.measure.opposite:
            raise ParseError(f"{where}.measure: name and opposite are the same boundary")
        if self.axis not in (0, 1, 2):
            raise ParseError(f"{where}.axis: must be 0, 1 or 2, got {self.axis}")
        if self.sign not in (1.0, -1.0):
            raise ParseError(f"{where}.sign: must be +1 or -1, got {self.sign}")
        if self.record_interval < 1:
            raise ParseError(f"{where}.record_interval: must be >= 1")

    def group(self, name):
        return next(g for g in self.groups if g.name == name)

    @property
    def pressure_plates(self):
        """The pressure-controlled plates (the confining membrane or walls)."""
        return tuple(p for p in self.plates if p.control == "pressure")

    def plate(self, name):
        return next(p for p in self.plates if p.name == name)


# -- params.json ------------------------------------------------------------
@record
class Material(Record):
    """The material of contacts and plates (bonds carry their own stiffness and strengths)."""
    density: float = _field("float", "particle density [kg/m^3]")
    youngs_modulus: float = _field("float", "E of Eq. 2 for contacts and plates [Pa]")
    friction: float = _field("float", "Coulomb coefficient of unbonded contacts")


@record
class Damping(Record):
    """How motion is damped (YADE reproduces local and none only)."""
    kind: str = _field("str", "local (Cundall), viscous or none", DAMPING_KINDS)
    coefficient: float = _field("float", "Cundall coefficient or critical damping ratio")


@record
class Progressive(Record):
    """Eq. 7/8; ``alpha = 0``: no damage."""
    alpha: float = _field("float", "alpha of Eq. 8")
    b: float = _field("float", "maximal exponent b of Eq. 8")
    variant: str = _field("str", "product or sum of the bond counts in Eq. 7",
                          PROGRESSIVE_VARIANTS)
    count: str = _field("str", "n_c of Eq. 7/8 counts all of a particle's bonds (the "
                               "coordination number at t = 0) or its breakable bonds only",
                        BOND_COUNTS)


@record
class BreakCheck(Record):
    """When bonds are checked against Eq. 6-8 (:mod:`geodem.runtime.breakage`)."""
    mode: str = _field("str", "every: each interval steps; adaptive: every step while a "
                              "bond is near its strength, else each interval; none: never",
                       BREAK_CHECK_MODES)
    interval: int = _field("int", "steps between checks")
    near_fraction: float = _field("float", "adaptive: 'near' means above this fraction of "
                                           "the strength")
    resolution: str = _field("str", "all: every bond over strength breaks, judged by the "
                                    "counts of the step's start; cascade: then re-checked at "
                                    "the same positions with the new counts until none is; "
                                    "worst: only the most overloaded bond; worst_per_particle: "
                                    "a bond only where it is the most overloaded of both its "
                                    "particles", BREAK_RESOLUTIONS)


@record
class BondStrength(Record):
    """A bond's breaking forces beyond Eq. 6-8 (model options; 0: the paper's model)."""
    confinement_friction: float = _field("float", "tan(phi_b): each breaking force grows by "
                                                  "tan(phi_b) max(0, p_ij) pi r_ij^2, p_ij the "
                                                  "mean of its particles' mean stresses from "
                                                  "their intact bonds (docs/model_options.md; "
                                                  "0: off)")

    def check(self, where):
        if not 0.0 <= self.confinement_friction < math.inf:
            raise ParseError(f"{where}.confinement_friction: must be a finite number >= 0 "
                             f"(got {self.confinement_friction})")


#: The paper's bond strength: Eq. 6-8 alone.
PAPER_STRENGTH = BondStrength(confinement_friction=0.0)


@record
class Bodies(Record):
    """The contacts between particles of different bodies (the stones of a bed).

    Particles carry a body id (``specimen.npz``'s ``body``; -1: none). Two particles of
    two bodies meet with Eq. 1-2 in the normal direction and a Cundall-Strack
    tangential spring of ``tangential_ratio`` times the normal stiffness, capped by
    Coulomb's ``friction`` (YADE's FrictPhys, LIGGGHTS' tangential history). Within a
    bed the particles do not spin (normal-only bonds cannot hold a sphere's turn).
    """
    friction: float = _field("float", "Coulomb coefficient between bodies")
    tangential_ratio: float = _field("float", "tangential over normal contact stiffness")

    def check(self, where):
        for k in ("friction", "tangential_ratio"):
            if not 0.0 <= getattr(self, k) < math.inf:
                raise ParseError(f"{where}.{k}: must be a finite number >= 0 (got "
                                 f"{getattr(self, k)})")


#: No bodies (a specimen of one rock): the ratio is YADE's FrictMat default (0.25).
NO_BODIES = Bodies(friction=0.0, tangential_ratio=0.25)


@record
class SolverSettings(Record):
    """The reference solver's numerics (other engines ignore what they have no use for)."""
    timestep_safety: float = _field("float", "dt = safety sqrt(m_min / k_max)")
    skin: float = _field("float", "Verlet skin over the mean radius")
    check_interval: int = _field("int", "steps between stability checks")
    max_overlap: float = _field("float", "overlap over radius reported as unstable")
    threads: int = _field("int", "numba threads (0 = all)")


@record
class Params(Record):
    """``params.json``: material, damping, time step, progressive failure, numerics."""
    schema: int = _field("int", f"contract version ({SCHEMA_VERSION})")
    material: Material = _field(Material, "material of the contacts")
    damping: Damping = _field(Damping, "damping")
    timestep_s: float = _field("float", "time step [s]")
    progressive: Progressive = _field(Progressive, "progressive failure")
    break_check: BreakCheck = _field(BreakCheck, "breakage check period")
    broken_contact: str = _field("str", "surface: a broken bond's pair pushes where the "
                                        "spheres overlap (delta = r_i + r_j - d); rest_length: "
                                        "from min(L, r_i + r_j), so that an IL0 pair stays "
                                        "relaxed where its bond left it", BROKEN_CONTACTS)
    solver: SolverSettings = _field(SolverSettings, "reference solver numerics")
    # A constructor default (the paper's model); params.json must still give it.
    bond_strength: BondStrength = dataclasses.field(default=PAPER_STRENGTH, metadata={
        "kind": BondStrength, "choices": None,
        "doc": "the bond strength options (confinement_friction = 0: Eq. 6-8 alone)"})
    gravity: tuple = dataclasses.field(default=(0.0, 0.0, 0.0), metadata={
        "kind": "vec3", "choices": None,
        "doc": "body force per unit mass on every free particle [m/s^2] (a bed: [0, 0, "
               "-9.81]; damped with the contact forces, as YADE's NewtonIntegrator)"})
    bodies: Bodies = dataclasses.field(default=NO_BODIES, metadata={
        "kind": Bodies, "choices": None,
        "doc": "the contact law between bodies (a bed's stones)"})

    def check(self, where):
        _check_schema(self.schema, where)
        if not all(math.isfinite(g) for g in self.gravity):
            raise ParseError(f"{where}.gravity: must be three finite numbers")
        if not self.timestep_s > 0:
            raise ParseError(f"{where}.timestep_s: must be > 0, got {self.timestep_s}")


@record
class RunStatus(Record):
    """``status.json``: what an engine's runtime reports when its simulation has ended.

    Its presence marks a finished simulation; ``result.json`` is computed
    from the recorded files after it.
    """
    schema: int = _field("int", f"contract version ({SCHEMA_VERSION})")
    engine: str = _field("str", "engine name")
    stop_reason: str = _field("str", "why the run ended", STOP_REASONS)
    steps: int = _field("int", "steps run, settle steps included")
    timestep_s: float = _field("float", "time step used [s]")
    wall_time_s: float = _field("float", "wall time of the whole runtime [s]")
    loop_wall_time_s: float = _field("float", "wall time of settle and loading [s]")
    n_particles: int = _field("int", "particles")
    n_bonds: int = _field("int", "bonds at the start")
    bonds_broken_tension: int = _field("int", "bonds broken in tension")
    bonds_broken_compression: int = _field("int", "bonds broken in compression")
    bonds_broken_cluster: int = _field("int", "cluster bonds broken (of those above)")
    break_checks: int = _field("int", "breakage checks run")
    confinement_steps: int = _field("int", "steps of the confining phase (0 without one)")

    def check(self, where):
        _check_schema(self.schema, where)


@record
class LiggghtsRun(Record):
    """``liggghts.json``: how the LIGGGHTS driver runs its deck (the LIGGGHTS engine's own)."""
    schema: int = _field("int", f"contract version ({SCHEMA_VERSION})")
    chunk_steps: int = _field("int", "most steps LIGGGHTS runs between two reads by the driver "
                                     "(break check, contact compensation); 1 while a bond is "
                                     "near its strength (break_check.near_fraction)")
    stiffness_tolerance: float = _field("float", "radius classes: each pair's contact k_n is "
                                                 "within this fraction of pi/2 E r_ij")
    purge_steps: int = _field("int", "broken bonds are purged from LIGGGHTS' bond lists at "
                                     "most this many steps after breaking")
    ranks: int = _field("int", "MPI processes (1: no MPI)")

    def check(self, where):
        _check_schema(self.schema, where)
        for k in ("chunk_steps", "purge_steps", "ranks"):
            if getattr(self, k) < 1:
                raise ParseError(f"{where}.{k}: must be >= 1 (got {getattr(self, k)})")
        if not 0 < self.stiffness_tolerance < 0.5:
            raise ParseError(f"{where}.stiffness_tolerance: must be in (0, 0.5) "
                             f"(got {self.stiffness_tolerance})")


def _check_schema(version, where):
    if version != SCHEMA_VERSION:
        raise ParseError(f"{where}: schema {version}, but this geodem reads schema "
                         f"{SCHEMA_VERSION}; write the run directory again with this geodem "
                         "(geodem run SCENE -o RUN_DIR; the run's scene is RUN_DIR/scene.toml)")


# -- files ------------------------------------------------------------------
FILES = {"loadcase.json": LoadCase, "params.json": Params, "status.json": RunStatus,
         "liggghts.json": LiggghtsRun}
STATUS_FILE = "status.json"


def write(run_dir, *records):
    """Write each record (LoadCase, Params, RunStatus) to its file, atomically."""
    names = {cls: name for name, cls in FILES.items()}
    for obj in records:
        path = os.path.join(run_dir, names[type(obj)])
        with open(path + ".part", "w") as fh:
            json.dump(obj.to_dict(), fh, indent=1)
            fh.write("\n")
        os.replace(path + ".part", path)


def read(run_dir, name):
    """The record of ``name`` (loadcase.json or params.json) in ``run_dir``.

    A file without ``schema`` was written by geodem before the contract was
    versioned (schema 1): refused, with what to do.
    """
    path = os.path.join(run_dir, name)
    try:
        with open(path) as fh:
            data = json.load(fh)
    except FileNotFoundError:
        raise ParseError(f"{path}: missing") from None
    except json.JSONDecodeError as exc:
        raise ParseError(f"{path}: not valid JSON ({exc})") from None
    if isinstance(data, dict) and "schema" not in data:
        raise ParseError(f"{name}: no schema version: written by geodem before the contract "
                         f"was versioned (schema 1); this geodem reads schema "
                         f"{SCHEMA_VERSION}; write the run directory again (geodem run SCENE "
                         "-o RUN_DIR; the run's scene is RUN_DIR/scene.toml)")
    if isinstance(data, dict):
        # Another version's keys differ: say which version, not which keys.
        _check_schema(data["schema"], name)
    return FILES[name].from_dict(data, name)


def read_inputs(run_dir):
    """(LoadCase, Params) of a run directory."""
    return read(run_dir, "loadcase.json"), read(run_dir, "params.json")
