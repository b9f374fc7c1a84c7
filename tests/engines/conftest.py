"""Load cases for the engine tests: a bonded pair, contract Params of the lattice
material, ``[test]`` sections, a triaxial lattice, a lattice with the model options,
shrunk examples and the numpy breakage engine (YADE's, LIGGGHTS's).

Each fixture returns a function (the tests call it with their own sizes); the
functions themselves are plain (``tests/data/record_yade_pair.py`` uses
:func:`bonded_pair_case`).
"""
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from geodem.construct.lattice import E, lattice_specimen
from geodem.geometry import Box
from geodem.runtime import contract as C
from geodem.specimen import Bonds, Particles, Specimen

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"


def lattice_params(specimen, alpha=1.5, variant="product", damping=0.7, mode="every",
                   interval=1, timestep_safety=0.2, resolution="all", broken_contact="surface",
                   count="all"):
    """Params of the lattice material (E of geodem.construct.lattice), local damping."""
    from geodem.scene.compile import stable_timestep
    return C.Params(
        schema=C.SCHEMA_VERSION,
        material=C.Material(density=2650.0, youngs_modulus=E, friction=0.0),
        damping=C.Damping(kind="local", coefficient=damping),
        timestep_s=stable_timestep(specimen, E, 1.0, timestep_safety),
        progressive=C.Progressive(alpha=alpha, b=4.0, variant=variant, count=count),
        break_check=C.BreakCheck(mode=mode, interval=interval, near_fraction=0.9,
                                 resolution=resolution),
        broken_contact=broken_contact,
        solver=C.SolverSettings(timestep_safety=timestep_safety, skin=0.3, check_interval=100,
                                max_overlap=0.5, threads=1))


def bonded_pair_case(v, alpha=0.0, names=("bottom", "top")):
    """Two particles, one bond, pulled (v > 0) or pushed (v < 0) along z.

    Returns (specimen, loadcase, params, k, L).
    """
    r = np.array([1e-3, 1.1e-3])
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2.05e-3]])
    rij = r.mean()
    k = 0.5 * np.pi * E * rij
    L = 2.05e-3
    bonds = Bonds([0], [1], [L], [k], [845e6 * np.pi * rij ** 2],
                  [2600e6 * np.pi * rij ** 2], [True])
    box = Box(lower_corner=(-r[1],) * 3, size=(2 * r[1], 2 * r[1], L + 2 * r[1]))
    sp = Specimen(Particles(pos, r, 2650.0), bonds, box, {})
    lc = C.LoadCase(
        schema=C.SCHEMA_VERSION, kind="direct_tension" if v > 0 else "uniaxial_compression",
        axis=2, sign=-1.0 if v > 0 else 1.0,
        groups=(C.Group(name=names[0], particles=(0,), velocity=(0.0, 0.0, 0.0)),
                C.Group(name=names[1], particles=(1,), velocity=(0.0, 0.0, float(v)))),
        plates=(),
        measure=C.Measure(source="group", name=names[1], opposite=names[0],
                          area_m2=float(np.pi * rij ** 2), length_m=L, lateral_axes=(0, 1)),
        signals=("axial_strain", "axial_strain_mid", "lateral_strain", "axial_force_N",
                 "axial_stress_Pa"),
        stop=C.Stop(rule="stress_drop", max_strain=0.02, drop_fraction=0.5, min_strain_after_peak=0.0,
                    max_steps=20000, require_breaks=False),
        analysis=C.AnalysisSettings(modulus_window=(0.1, 0.5), crack_initiation_fraction=0.005,
                                    dynamic_ratio=1e-2, quasi_static_limit=1e-3,
                                    vtk_strains=()),
        record_interval=10, settle_steps=0, strain_rate_per_s=abs(v) / L)
    return sp, lc, lattice_params(sp, alpha=alpha), k, L


def _numpy_breakage(bonds, radius, alpha, variant="product", count="all", resolution="all",
                    interval=1, confinement_friction=0.0):
    from geodem.runtime.breakage import BreakageEngine
    spec = {"bond_i": bonds.i, "bond_j": bonds.j, "bond_rest_length": bonds.rest_length,
            "bond_stiffness": bonds.stiffness, "bond_f_tension": bonds.f_tension,
            "bond_f_compression": bonds.f_compression, "bond_breakable": bonds.breakable,
            "radius": radius}
    params = SimpleNamespace(
        progressive=C.Progressive(alpha=alpha, b=4.0, variant=variant, count=count),
        break_check=C.BreakCheck(mode="every", interval=interval, near_fraction=0.9,
                                 resolution=resolution),
        bond_strength=C.BondStrength(confinement_friction=confinement_friction))
    return BreakageEngine.from_inputs(spec, params)


def _loading_section(**kw):
    import dataclasses

    from geodem.scene.sections import LabTestSection
    d = dataclasses.asdict(LabTestSection())
    d.update(axis=2, end_layer=0.6, strain_rate=20.0, record_interval=50, stop="stress_drop",
             max_strain=0.02,
             drop_fraction=0.6, min_strain_after_peak=0.0005, max_steps=200000,
             modulus_window=(0.1, 0.5), crack_initiation_fraction=0.05, vtk_strains=[],
             platen_stiffness=1.0, break_check_interval=1, settle_steps=0, dynamic_ratio=1e-2,
             quasi_static_limit=1e-3)
    d.update(kw)
    return SimpleNamespace(**d)


def _triaxial_lattice(confinement=10e6, **test):
    from geodem.loadcases.triaxial import triaxial_compression
    from geodem.scene.sections import TriaxialSection
    sp = lattice_specimen((3, 3, 6), jitter=0.01, cluster_every=3)
    section = dict(strain_rate=50.0, max_strain=0.005, stop="max_strain", settle_steps=1000)
    section.update(test)
    lc = triaxial_compression(sp, _loading_section(**section),
                              TriaxialSection(confinement=confinement),
                              SimpleNamespace(youngs_modulus=E, density=2650.0))
    return sp, lc


def _options_lattice(phi=30.0, modulus=6.0):
    """The 384-particle IL0 lattice with clusters (the tension lattice's) in uniaxial
    compression at 20 1/s, with both model options: its strengths Weibull-scattered
    (modulus ``modulus``, the scatter's stream of seed 1) and Params with
    ``phi`` [deg] of the confinement-dependent strength. Returns (specimen, load case,
    params with the option, params without)."""
    import dataclasses
    import math

    from geodem.construct.bonding import scatter_strengths
    from geodem.construct.specimen import STRENGTH_STREAM
    from geodem.loadcases import uniaxial_compression
    sp = lattice_specimen((4, 4, 6), jitter=0.01, cluster_every=3)
    sp.bonds = scatter_strengths(sp.bonds, modulus, np.random.default_rng([1, STRENGTH_STREAM]))
    lc = uniaxial_compression(sp, _loading_section(strain_rate=20.0))
    off = lattice_params(sp)
    on = dataclasses.replace(off, bond_strength=C.BondStrength(
        confinement_friction=math.tan(math.radians(phi))))
    return sp, lc, on, off


#: The engines' agreement on the shrunk examples was measured with the paper's raw
#: presets; with the calibrated ones (E_b and the strengths of another fit) the shrunk
#: specimens are other specimens (a 100-particle stone crushed to another peak in the
#: reference than in YADE and LIGGGHTS; the 300-particle disc broke no bond before its
#: peak). The cases keep the raw presets unless an override names one.
RAW_PRESETS = {"granite_calibrated": "granite", "ballast_calibrated": "ballast"}


def _example_case(example, overrides):
    from geodem.construct.specimen import build_specimen
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene import compile as scene_compile
    from geodem.scene.schema import load_scene, parse_set
    shipped = load_scene(EXAMPLES / example).material.preset
    if shipped in RAW_PRESETS and not any(o.startswith("material.preset=") for o in overrides):
        overrides = [f"material.preset={RAW_PRESETS[shipped]}"] + list(overrides)
    scene = load_scene(EXAMPLES / example, parse_set(overrides))
    sp = build_specimen(scene, EXAMPLES)
    lc = loadcase_from_scene(scene, sp)
    return sp, lc, scene_compile.params_from_scene(scene, sp, lc)


@pytest.fixture(scope="session")
def pair_case():
    """:func:`bonded_pair_case`: ``(v, alpha=0.0, names=("bottom", "top"))`` ->
    (specimen, loadcase, params, k, L)."""
    return bonded_pair_case


@pytest.fixture(scope="session")
def params_for():
    """:func:`lattice_params`: ``(specimen, alpha=1.5, variant="product", damping=0.7,
    mode="every", interval=1, timestep_safety=0.2, resolution="all",
    broken_contact="surface", count="all")`` -> Params of the lattice material."""
    return lattice_params


@pytest.fixture(scope="session")
def numpy_breakage():
    """A function ``(bonds, radius, alpha, variant="product", count="all",
    resolution="all", interval=1, confinement_friction=0.0)``: the runtime's
    BreakageEngine as YADE builds it (from specimen arrays and Params parts)."""
    return _numpy_breakage


@pytest.fixture(scope="session")
def loading_section():
    """A function ``(**kw)``: a ``[test]`` section, the scene's defaults with the
    engine tests' values (and ``kw``)."""
    return _loading_section


@pytest.fixture(scope="session")
def triaxial_lattice():
    """A function ``(confinement=10e6, **test)``: a 108-particle IL0 lattice in a
    membrane of 32 pressure plates at ``confinement`` [Pa], loaded to 0.5 % strain at
    50 1/s after 1000 settle steps (``test`` overrides the ``[test]`` keys):
    (specimen, load case)."""
    return _triaxial_lattice


@pytest.fixture(scope="session")
def options_lattice():
    """A function ``(phi=30.0, modulus=6.0)``: the tension lattice in uniaxial
    compression with both model options (scattered strengths, confinement-dependent
    strength): (specimen, load case, params with, params without the confinement)."""
    return _options_lattice


#: A small bed (issue 33): 8 stones of 120 particles in two layers in a 150 x 150 mm box,
#: settled, then the oedometer at 10 1/s up to just past the first break (at about 1 %).
SMALL_BED = ["bed.particles=120", "packing.n_particles=480", "bed.size=[\"150 mm\",\"150 mm\"]",
             "bed.fill_height=\"200 mm\"", "test.strain_rate=10", "test.max_strain=0.0125",
             "test.record_interval=200"]
_BED = {}


def _bed_case(overrides=()):
    """The small bed (:data:`SMALL_BED`, built and settled once a session) under the
    load case of ``overrides`` (test and cycle keys: they leave the bed as it is)."""
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene import compile as scene_compile
    from geodem.scene.schema import load_scene, parse_set
    if "specimen" not in _BED:
        _BED["specimen"] = _example_case("ballast_bed.toml", SMALL_BED)[0]
    sp = _BED["specimen"]
    scene = load_scene(EXAMPLES / "ballast_bed.toml", parse_set(SMALL_BED + list(overrides)))
    lc = loadcase_from_scene(scene, sp)
    return sp, lc, scene_compile.params_from_scene(scene, sp, lc)


@pytest.fixture(scope="session")
def bed_case():
    """A function ``(overrides=())``: the small bed (:data:`SMALL_BED`) under the load
    case of the ``--set`` overrides (test and cycle keys), (specimen, load case, params)."""
    return _bed_case


@pytest.fixture(scope="session")
def example_case():
    """A function ``(example, overrides)``: ``examples/<example>`` with the ``--set``
    overrides, built: (specimen, load case, params)."""
    return _example_case
