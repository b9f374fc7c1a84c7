"""The laboratory test kinds: each declared once, by one :func:`register` call.

A kind says how its load case is built (a builder in :mod:`geodem.loadcases`,
imported only when a load case is built), in which sense it loads, which
metrics its analysis adds, what its report table compares with the paper
(entries of ``geodem/data/paper.toml``), how its figure's axes read and what
it is called. ``[test] kind``'s choices are :data:`KINDS`; the load cases,
the analysis, the figures and the report look a kind up here instead of
branching on its name, so a new kind (triaxial, crushing) is one more
registration.

Stdlib only (no numpy, numba or engines): ``geodem --help`` and the scene
schema import it.
"""
import importlib
from dataclasses import dataclass

from ..errors import GeodemError


@dataclass(frozen=True)
class ReportRow:
    """One row of a test's table: ``metric`` (a result.json key) times ``scale``.

    ``paper`` is the key of the paper.toml value it is compared with (read
    through :mod:`geodem.scene.paper`, scaled alike), or None where the paper
    reports none. ``label`` may name result.json keys in braces, a setting the
    row's definition depends on (``{crack_initiation_fraction:.2%}``): the
    table shows the run's value (:meth:`text`).
    """
    label: str
    metric: str
    scale: float
    paper: str | None = None

    def text(self, metrics):
        """The label with the result.json values it names (``metrics``) filled in."""
        return self.label.format_map(metrics) if "{" in self.label else self.label


@dataclass(frozen=True)
class TestKind:
    """Everything geodem knows about one kind of laboratory test.

    Attributes
    ----------
    name : str
        ``[test] kind`` and ``loadcase.json``'s ``kind``.
    label : str
        Human name (figure titles, ``geodem scene --doc``).
    builder : str
        ``"module:function"`` building the load case dict from
        ``(specimen, scene.test)``.
    loading_sign : float
        +1 where the test loads in the contract's "positive in compression"
        sense, -1 where it pulls: the analysis, the stop rule and the
        figures negate stress and strain by it, so a peak is a maximum.
    strain_is_material : bool
        The history's strain is a strain of the material (not platen travel
        over a diameter): E, Poisson's ratio, the initial stress and the
        breakage strain exist.
    metrics : tuple of str
        Metrics the analysis adds for this kind (names of
        :data:`geodem.analysis.kind_metrics.EXTRA_METRICS`).
    report_rows : tuple of ReportRow
        The kind's rows of ``geodem run``'s table, before :data:`COMMON_ROWS`.
    axis_labels : (str, str)
        Strain and stress axis labels of the stress-strain figure.
    reads : tuple of str
        Scene sections beyond ``[test]`` the builder takes, as keyword
        arguments of those names (the triaxial test's ``triaxial`` and
        ``material``).
    rock_rows : bool
        The table ends with :data:`ROCK_ROWS` (a specimen of rock: its bond coordination
        beside the paper's packing, its peak strain) before the wall time; a bed of
        stones, which is loaded, not failed, has its own rows alone.
    volumetric : bool
        A compression test whose history's middle third has a lateral strain:
        the crack measures read off its volumetric strain (Martin's crack
        initiation and crack damage, :mod:`geodem.analysis.cracking`) exist.
    paper_material : str
        The material preset (``geodem/data/materials.toml``) of the paper's
        values in this kind's table: granite (section 3), the ballast
        stones' solid (section 4.2).
    """
    __test__ = False   # a name pytest would otherwise try to collect

    name: str
    label: str
    builder: str
    loading_sign: float
    strain_is_material: bool
    metrics: tuple
    report_rows: tuple
    axis_labels: tuple
    paper_material: str = "granite"
    reads: tuple = ()
    volumetric: bool = False
    rock_rows: bool = True

    def build(self, specimen, test, **sections):
        """The load case of ``test`` (a ``[test]`` section) for ``specimen``; ``sections``
        are the scene sections of :attr:`reads`."""
        module, func = self.builder.split(":")
        missing = [k for k in self.reads if k not in sections]
        if missing or set(sections) - set(self.reads):
            raise GeodemError(f"the {self.name} builder takes the sections {self.reads}, "
                              f"got {tuple(sections)}")
        return getattr(importlib.import_module(module), func)(specimen, test, **sections)

    def table_rows(self):
        """Every row of this kind's table: its own, the rock's (:attr:`rock_rows`), then
        the wall time."""
        return self.report_rows + (ROCK_ROWS if self.rock_rows else ()) + (WALL_TIME_ROW,)


#: Rows a test of a rock specimen's table ends with, before the wall time.
ROCK_ROWS = (
    # The bonds join the packing's contacts (section 2.2): the paper's bond
    # coordination is its packing's coordination.
    ReportRow("mean bond coordination", "mean_bond_coordination", 1,
              "packing.mean_coordination_eq4"),
    ReportRow("peak strain [%]", "peak_strain", 100),
)
#: Every test's table's last row.
WALL_TIME_ROW = ReportRow("wall time [s]", "wall_time_s", 1)

#: name -> TestKind, in registration order.
KINDS = {}


def register(kind):
    """Add ``kind`` to :data:`KINDS`; a name registered twice is an error."""
    if kind.name in KINDS:
        raise GeodemError(f"test kind {kind.name!r} is registered twice")
    KINDS[kind.name] = kind
    return kind


def get_kind(name):
    """The registered kind ``name``; an unknown one is an error naming the known kinds."""
    try:
        return KINDS[name]
    except KeyError:
        raise GeodemError(f"unknown test kind {name!r} (known: {', '.join(KINDS)})") from None


_E_PAPER = "uniaxial_compression.youngs_modulus"


def _crack_rows(stress):
    """The crack-initiation rows of a compression test, each naming its definition
    (geodem.analysis.cracking); ``stress`` names the stress (" sigma_1" under
    confinement). The bond count's label gives the run's crack_initiation_fraction."""
    return (ReportRow(f"crack initiation{stress} ({{crack_initiation_fraction:.2%}} bonds) [MPa]",
                      "crack_initiation_stress_Pa", 1e-6),
            ReportRow(f"crack initiation{stress} (crack vol. strain) [MPa]",
                      "crack_initiation_volumetric_stress_Pa", 1e-6),
            ReportRow(f"crack damage{stress} (vol. strain reversal) [MPa]",
                      "crack_damage_stress_Pa", 1e-6),
            ReportRow(f"first break{stress} [MPa]", "first_break_stress_Pa", 1e-6))

register(TestKind(
    name="uniaxial_compression",
    label="uniaxial compression",
    builder="geodem.loadcases.uniaxial:uniaxial_compression",
    loading_sign=1.0,
    strain_is_material=True,
    metrics=(),
    report_rows=(
        ReportRow("E [GPa]", "youngs_modulus_Pa", 1e-9, _E_PAPER),
        ReportRow("E, middle third [GPa]", "youngs_modulus_mid_Pa", 1e-9),
        ReportRow("C0 [MPa]", "peak_stress_Pa", 1e-6, "uniaxial_compression.peak_stress"),
        ReportRow("breakage strain [%]", "breakage_strain", 100,
                  "uniaxial_compression.breakage_strain"),
        *_crack_rows(""),
        ReportRow("compression breaks [%]", "compression_break_fraction", 100,
                  "uniaxial_compression.compression_break_fraction"),
    ),
    axis_labels=("axial strain [%]", "axial stress [MPa]"),
    volumetric=True,
))

register(TestKind(
    name="direct_tension",
    label="direct tension",
    builder="geodem.loadcases.uniaxial:direct_tension",
    loading_sign=-1.0,
    strain_is_material=True,
    metrics=("specimen_tensile_strength_Pa",),
    report_rows=(
        ReportRow("tensile strength [MPa]", "specimen_tensile_strength_Pa", 1e-6),
        # The paper reports E in compression only; normal springs are as
        # stiff in tension, so the same E is expected.
        ReportRow("E [GPa]", "youngs_modulus_Pa", 1e-9, _E_PAPER),
        ReportRow("compression breaks [%]", "compression_break_fraction", 100,
                  "direct_tension.compression_break_fraction"),
    ),
    axis_labels=("axial tensile strain [%]", "axial tensile stress [MPa]"),
))

register(TestKind(
    name="brazilian",
    label="Brazilian test",
    builder="geodem.loadcases.brazilian:brazilian",
    loading_sign=1.0,
    strain_is_material=False,
    metrics=("specimen_tensile_strength_Pa",),
    report_rows=(
        ReportRow("T_B [MPa]", "specimen_tensile_strength_Pa", 1e-6, "brazilian.tensile_strength"),
        ReportRow("compression breaks [%]", "compression_break_fraction", 100),
    ),
    axis_labels=("platen travel / D [%]", "2F / (pi D t) [MPa]"),
))


register(TestKind(
    name="crushing",
    label="single-stone crushing",
    builder="geodem.loadcases.crushing:crushing",
    loading_sign=1.0,
    strain_is_material=False,
    metrics=("peak_force_N", "sigma_char_Pa", "contact_area_lower_m2",
             "contact_area_upper_m2", "contact_area_mean_m2", "p_min_Pa", "p_avg_Pa",
             "breakage_strain"),
    report_rows=(
        ReportRow("peak force [kN]", "peak_force_N", 1e-3),
        ReportRow("sigma_char = F/d^2 [MPa]", "sigma_char_Pa", 1e-6),
        ReportRow("contact area, lower [mm^2]", "contact_area_lower_m2", 1e6),
        ReportRow("contact area, upper [mm^2]", "contact_area_upper_m2", 1e6),
        ReportRow("contact area, mean [mm^2]", "contact_area_mean_m2", 1e6,
                  "crushing.contact_area"),
        ReportRow("p_min = F/larger area [MPa]", "p_min_Pa", 1e-6),
        ReportRow("p_avg = F/mean area [MPa]", "p_avg_Pa", 1e-6),
        ReportRow("breakage strain [%]", "breakage_strain", 100, "crushing.breakage_strain"),
        ReportRow("compression breaks [%]", "compression_break_fraction", 100,
                  "crushing.compression_break_fraction"),
    ),
    axis_labels=("platen travel / d0 [%]", "F / d0^2 [MPa]"),
    paper_material="ballast",
))

register(TestKind(
    name="triaxial_compression",
    label="triaxial compression",
    builder="geodem.loadcases.triaxial:triaxial_compression",
    loading_sign=1.0,
    strain_is_material=True,
    metrics=("confining_stress_at_peak_Pa",),
    report_rows=(
        ReportRow("sigma_3 [MPa]", "confinement_Pa", 1e-6),
        ReportRow("sigma_3 at the peak [MPa]", "confining_stress_at_peak_Pa", 1e-6),
        ReportRow("peak sigma_1 [MPa]", "peak_stress_Pa", 1e-6),
        ReportRow("peak deviator [MPa]", "deviator_peak_Pa", 1e-6),
        ReportRow("residual sigma_1 [MPa]", "residual_stress_Pa", 1e-6),
        *_crack_rows(" sigma_1"),
        ReportRow("E [GPa]", "youngs_modulus_Pa", 1e-9, _E_PAPER),
        ReportRow("compression breaks [%]", "compression_break_fraction", 100),
    ),
    axis_labels=("axial strain [%]", "axial stress sigma_1 [MPa]"),
    reads=("triaxial", "material"),
    volumetric=True,
))


for _name, _label in (("oedometer", "oedometer test of a bed of stones"),
                      ("sleeper", "sleeper test of a bed of stones")):
    register(TestKind(
        name=_name,
        label=_label,
        builder=f"geodem.loadcases.bed:{_name}",
        loading_sign=1.0,
        strain_is_material=False,
        metrics=(),             # geodem.analysis.bed adds the bed's own
        report_rows=(
            ReportRow("settlement [mm]", "settlement_m", 1e3),
            ReportRow("largest platen force [kN]", "max_platen_force_N", 1e-3),
            ReportRow("load cycles", "load_cycles", 1),
            ReportRow("bonds broken", "bonds_broken", 1),
            ReportRow("stones broken", "stones_broken", 1),
            ReportRow("fragments", "fragments", 1),
            ReportRow("Marsal's breakage index [%]", "breakage_index_marsal", 1),
            ReportRow("compression breaks [%]", "compression_break_fraction", 100),
        ),
        axis_labels=("settlement / bed height [%]", "platen stress [MPa]"),
        paper_material="ballast",
        reads=("bed",),
        rock_rows=False,
    ))


def kinds_doc():
    """Lines listing the registered kinds (``geodem scene --doc``)."""
    lines = ["# Test kinds ([test] kind = NAME)"]
    width = max(len(k) for k in KINDS)
    for k in KINDS.values():
        lines.append(f"{k.name:<{width}}  {k.label}")
    return lines
