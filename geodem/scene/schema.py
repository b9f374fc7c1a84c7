"""The scene: every input of a geodem job, validated, in SI units.

A scene file is TOML with one table per section. Every key is declared below
with its unit and meaning; ``geodem scene --doc`` prints them all. Unknown
keys, wrong units and impossible values raise :class:`SceneError` naming the
key. Quantities may carry units (``"10 MPa"``, ``"2.5 mm"``); plain numbers are
SI. ``[material]`` names a preset of ``geodem/data/materials.toml``
(``preset = "granite"``) or gives every value: material values have no
defaults.
"""
import dataclasses
import math
from dataclasses import MISSING, dataclass


from .accuracy import accuracy_doc, accuracy_presets, apply_accuracy
from ..data import tomllib
from ..errors import SceneError
from ..runtime.contract import DAMPING_KINDS
from .kinds import kinds_doc
from .materials import materials_doc, required_material_hint, resolve_material, unit_warnings
from .fields import build_section, param, safe_name, section_doc, section_to_dict


@dataclass(frozen=True)
class RunSection:
    name: str = param("geodem", "name of the job, used in file names (runs/<name>): letters, "
                                "digits, _ . -", type=str)
    seed: int = param(1, "seed of the one random generator of the scene", type=int, low=0)

    def check(self, name):
        if not safe_name(self.name):
            raise SceneError(f"{name}.name", f"{self.name!r} must be 1-100 of the characters "
                             "A-Z a-z 0-9 _ . - (it names the run directory runs/<name>: no "
                             "path separator, no '..', no control character)")


# No material value has a default: a scene names a preset (materials.toml)
# or gives every value, so that a ballast scene that forgets R_mT is refused
# instead of silently getting granite's.
@dataclass(frozen=True, kw_only=True)
class MaterialSection:
    preset: str = param("", "a named material (geodem materials) that gives every key below "
                            "the scene does not give itself; '' = none: give them all", type=str)
    density: float = param(MISSING, "particle density", kind="density", low=0, low_open=True)
    youngs_modulus: float = param(MISSING, "E of Eq. 2 (bond and contact stiffness "
                                           "k = pi/2 E r_ij)", kind="pressure", low=0,
                                  low_open=True)
    tensile_strength: float = param(MISSING, "R_mT of Eq. 6 (tensile bond strength)",
                                    kind="pressure", low=0, low_open=True)
    compressive_strength: float = param(MISSING, "R_mC of Eq. 6 (compressive bond strength)",
                                        kind="pressure", low=0, low_open=True)
    friction: float = param(MISSING, "Coulomb friction coefficient of unbonded contacts "
                                     "(0 = off, the paper's normal-only contacts)", low=0.0)

    @classmethod
    def prepare(cls, name, table):
        """The scene's table with its preset's values where it gives none (see materials.py)."""
        return resolve_material(name, table)

    def unit_warnings(self):
        """Values orders of magnitude from every preset's: a unit left out? (materials.py)"""
        return unit_warnings(self, {f.name: f.metadata["kind"] for f in dataclasses.fields(self)
                                    if f.metadata["kind"] in ("pressure", "density")})

    @classmethod
    def explain_required(cls, name):
        return required_material_hint(name)


@dataclass(frozen=True)
class SolverSection:
    accuracy: str = param("", "accuracy preset (geodem/data/accuracy.toml, measured by "
                              "benchmarks/tradeoff.py): sets the keys it names (a scene file "
                              "giving one too is refused, --set wins); '' = none",
                          choices=("",) + tuple(accuracy_presets()))
    timestep_safety: float = param(0.2, "time step = safety * sqrt(m_min/k_max)", low=0,
                                   low_open=True)
    damping: str = param("local", "damping model", choices=DAMPING_KINDS)
    local_damping: float = param(0.7, "Cundall local damping coefficient (damping = local)",
                                 low=0.0, high=1.0, high_open=True)
    viscous_damping: float = param(0.05, "critical damping ratio of the contact dashpot "
                                         "(damping = viscous)", low=0.0)
    skin: float = param(0.3, "Verlet skin as a fraction of the mean radius", low=0,
                        low_open=True, high=5.0)
    threads: int = param(0, "numba threads (0 = auto: one below 5000 particles or on a busy "
                            "machine, every core otherwise; a study's runs take one each)",
                         type=int, low=0)
    check_interval: int = param(100, "steps between stability checks", type=int, low=1)
    max_overlap: float = param(0.5, "an overlap above this fraction of the smaller radius "
                                    "is reported as unstable", low=0, low_open=True, high=2.0)

    @property
    def damping_coefficient(self):
        """The coefficient of the chosen damping (0 for none): the contract's and the
        packing's ``Damping(kind, coefficient)`` are read from here."""
        return {"local": self.local_damping, "viscous": self.viscous_damping,
                "none": 0.0}[self.damping]


@dataclass(frozen=True)
class PackingSection:
    n_particles: int = param(1000, "number of particles", type=int, low=2)
    domain: str = param("box", "domain shape", choices=("box", "cylinder"))
    size: tuple = param((0.02, 0.02, 0.02), "box: [x, y, z] edge lengths; cylinder: "
                        "[diameter, height]", kind="length", low=0, low_open=True)
    distribution: str = param("eq9", "radius distribution", choices=("eq9", "uniform", "table"))
    half_width: float = param(0.25, "half width a of Eq. 9 / of the uniform distribution "
                                    "(relative to r0)", low=0.0, high=0.5, high_open=True)
    radius_table: tuple = param((), "table distribution: [[radius/r0, fraction], ...]", type=list)
    growth: str = param("coordination", "inflation law: Eq. 4 (coordination) or Eq. 3",
                        choices=("coordination", "standard"))
    c_hat: float = param(8.0, "desired coordination number of Eq. 4", low=0, low_open=True)
    count_wall_contacts: bool = param(False, "count wall contacts in c_n of Eq. 4", type=bool)
    growth_rate: float = param(2e-4, "normalised growth rate R_dot times the contact time "
                                     "sqrt(m/k) of a mean particle", low=0, low_open=True)
    wall_stiffness: float = param(0.1, "wall stiffness relative to a particle contact "
                                       "(< 1: soft walls)", low=0, low_open=True)
    start_fraction: float = param(0.35, "solid volume fraction of the dilute start lattice",
                                  low=0.01, high=0.5)
    stop: str = param("overlap", "stop criterion of growth",
                      choices=("overlap", "pressure", "porosity"))
    target_overlap: float = param(5e-3, "target mean overlap / mean radius of the contacts",
                                  low=0, low_open=True, high=0.2)
    target_pressure: float = param(10e6, "target mean pressure", kind="pressure", low=0,
                                   low_open=True)
    target_porosity: float = param(0.36, "target porosity", low=0, low_open=True, high=1.0)
    target_at_rest: bool = param(True, "the target must hold in the relaxed packing: while it "
                                       "falls short, the radii take one quasi-static growth "
                                       "increment (Eq. 4 or 3) and relax again", type=bool)
    target_tolerance: float = param(0.05, "relative shortfall of the relaxed packing accepted "
                                          "as meeting the target", low=0, low_open=True,
                                    high=0.5)
    relax_method: str = param("fire", "how the grown packing relaxes to rest: FIRE energy "
                                      "minimisation (frictionless only) or the solver's damped "
                                      "dynamics", choices=("fire", "damped"))
    # With damped dynamics a frictionless packing at rest creeps in
    # avalanches: on 2000 particles the ratio hovered between 2e-3 and 3e-2
    # for 40 000 steps; FIRE goes below 1e-3 in a few thousand steps.
    relax_tolerance: float = param(1e-2, "relaxed when the unbalanced force ratio (mean net "
                                         "force / mean contact force) is below this",
                                   low=0, low_open=True)
    max_steps: int = param(2_000_000, "step budget of growth plus relaxation", type=int, low=1)
    record_interval: int = param(200, "steps between history rows", type=int, low=1)

    def check(self, name):
        if self.domain == "box" and len(self.size) != 3:
            raise SceneError(f"{name}.size", "a box needs [x, y, z]")
        if self.domain == "cylinder" and len(self.size) != 2:
            raise SceneError(f"{name}.size", "a cylinder needs [diameter, height]")
        for i, row in enumerate(self.radius_table):
            # checked whatever the distribution: a table given is a table meant
            if not (isinstance(row, tuple) and len(row) == 2
                    and all(isinstance(x, (int, float)) and not isinstance(x, bool)
                            for x in row)) or row[0] <= 0 or row[1] < 0:
                raise SceneError(f"{name}.radius_table[{i}]",
                                 f"each row is [radius/r0 > 0, fraction >= 0], got {row!r}")
        if self.distribution == "table":
            if not self.radius_table:
                raise SceneError(f"{name}.radius_table", "distribution = 'table' needs a table")
            if sum(r[1] for r in self.radius_table) <= 0:
                raise SceneError(f"{name}.radius_table", "fractions sum to zero")
        if self.stop == "porosity":
            # Random sphere packings do not get below ~0.26 (Kepler's bound is
            # 0.2595 for monodisperse spheres) without huge overlaps, and the
            # growth starts from the lattice porosity, so it cannot stop above it.
            start = 1.0 - self.start_fraction
            if not 0.26 <= self.target_porosity < start:
                raise SceneError(f"{name}.target_porosity",
                                 f"cannot be met: must lie in [0.26, {start:.3f}) (the start "
                                 f"lattice has porosity {start:.3f}); got {self.target_porosity}")


SECTIONS = {
    "run": RunSection,
    "material": MaterialSection,
    "solver": SolverSection,
    "packing": PackingSection,
}

# The rock model's sections (specimen, bonds, clusters, progressive, test).
from .sections import ROCK_SECTIONS  # noqa: E402

SECTIONS.update(ROCK_SECTIONS)


class Scene:
    """All sections of a job, each a frozen dataclass (``scene.packing.c_hat``)."""

    __slots__ = ("_sections",)

    def __init__(self, sections):
        object.__setattr__(self, "_sections", dict(sections))

    def __getattr__(self, name):
        try:
            return self._sections[name]
        except KeyError:
            raise AttributeError(name) from None

    def __setattr__(self, name, value):
        raise AttributeError("a Scene is immutable; use replace()")

    def __eq__(self, other):
        return isinstance(other, Scene) and self._sections == other._sections

    def replace(self, **sections):
        """A copy with whole sections replaced."""
        return Scene({**self._sections, **sections})

    def to_dict(self):
        return {name: section_to_dict(obj) for name, obj in self._sections.items()}


def parse_set(assignments):
    """Turn ``["section.key=value", ...]`` into a nested dict of overrides.

    The value is read as a TOML value when it parses as one (numbers, booleans,
    quoted strings, lists), else taken as a plain string ("10 MPa").
    """
    out = {}
    for text in assignments or ():
        if "=" not in text:
            raise SceneError(text, "an override must look like section.key=value")
        key, raw = text.split("=", 1)
        key = key.strip()
        if key.count(".") != 1:
            raise SceneError(key, "an override key must look like section.key")
        section, name = key.split(".")
        try:
            value = tomllib.loads(f"v = {raw}")["v"]
        except tomllib.TOMLDecodeError:
            value = raw.strip()
        out.setdefault(section, {})[name] = value
    return out


def scene_from_dict(data, overrides=None):
    """Validate a nested dict (as read from TOML) into a :class:`Scene`."""
    for section in overrides or {}:
        if section not in SECTIONS:
            raise SceneError(section, f"unknown section (known: {', '.join(SECTIONS)})")
    data = apply_accuracy(data, overrides)
    kwargs = {}
    for name, table in data.items():
        if name not in SECTIONS:
            raise SceneError(name, f"unknown section (known: {', '.join(SECTIONS)})")
        kwargs[name] = build_section(SECTIONS[name], name, table)
    for name, cls in SECTIONS.items():
        if name not in kwargs:   # a section the scene leaves out: its defaults
            kwargs[name] = build_section(cls, name, {})
    return Scene({name: kwargs[name] for name in SECTIONS})


def load_scene(path, overrides=None):
    """Read and validate a scene file.

    Parameters
    ----------
    path : str or Path
        TOML file.
    overrides : dict, optional
        Nested dict of values that replace the file's (see :func:`parse_set`).
    """
    try:
        with open(path, "rb") as fh:
            data = tomllib.load(fh)
    except FileNotFoundError:
        raise SceneError(str(path), "scene file not found") from None
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(str(path), f"not valid TOML: {exc}") from None
    except UnicodeDecodeError as exc:
        # TOML is UTF-8; an editor may have saved UTF-16 (it starts with a byte-order mark)
        bom = " (it starts with a UTF-16 byte-order mark: save it as UTF-8)" \
            if exc.object[:2] in (b"\xff\xfe", b"\xfe\xff") else ""
        raise SceneError(str(path), f"not UTF-8 text{bom}: {exc.reason} at byte "
                                    f"{exc.start}") from None
    except IsADirectoryError:
        raise SceneError(str(path), "is a directory, not a scene file") from None
    except OSError as exc:
        raise SceneError(str(path), f"cannot be read: {exc.strerror or exc}") from None
    return scene_from_dict(data, overrides)


def scene_with(scene_path, overrides):
    """The scene file ``scene_path`` with ``overrides`` {section.key: text} applied."""
    return load_scene(scene_path, parse_set([f"{k}={v}" for k, v in overrides.items()]))


def _toml_value(v):
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int,)):
        return str(v)
    if isinstance(v, float):
        return repr(v) if math.isfinite(v) else '"nan"'
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(v)


def dump_scene(scene):
    """TOML text of a resolved scene (SI numbers), loadable by :func:`load_scene`."""
    lines = []
    for name in SECTIONS:
        obj = getattr(scene, name, None)
        if obj is None:
            continue
        lines.append(f"[{name}]")
        for k, v in section_to_dict(obj).items():
            lines.append(f"{k} = {_toml_value(v)}")
        lines.append("")
    return "\n".join(lines)


def scene_doc():
    """Documentation of every section and key, the material presets and the test kinds."""
    lines = []
    for name, cls in SECTIONS.items():
        lines += section_doc(cls, name) + [""]
    lines += materials_doc() + [""] + accuracy_doc() + [""] + kinds_doc()
    return "\n".join(lines)
