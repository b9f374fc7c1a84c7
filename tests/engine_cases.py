"""Small load cases for the engine tests: a bonded pair, contract Params for lattices."""
import numpy as np

from geodem.construct.lattice import E
from geodem.geometry import Box
from geodem.specimen import Bonds, Particles, Specimen
from geodem.runtime import contract as C


def params_for(specimen, alpha=1.5, variant="product", damping=0.7, mode="every", interval=1,
               timestep_safety=0.2, resolution="all", broken_contact="surface", count="all"):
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


def pair_case(v, alpha=0.0, names=("bottom", "top")):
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
    return sp, lc, params_for(sp, alpha=alpha), k, L


def numpy_breakage(bonds, radius, alpha, variant="product", count="all", resolution="all",
                   interval=1):
    """The runtime's BreakageEngine as YADE builds it (from specimen arrays and Params parts)."""
    from types import SimpleNamespace

    from geodem.runtime.breakage import BreakageEngine
    spec = {"bond_i": bonds.i, "bond_j": bonds.j, "bond_rest_length": bonds.rest_length,
            "bond_stiffness": bonds.stiffness, "bond_f_tension": bonds.f_tension,
            "bond_f_compression": bonds.f_compression, "bond_breakable": bonds.breakable,
            "radius": radius}
    params = SimpleNamespace(
        progressive=C.Progressive(alpha=alpha, b=4.0, variant=variant, count=count),
        break_check=C.BreakCheck(mode="every", interval=interval, near_fraction=0.9,
                                 resolution=resolution))
    return BreakageEngine.from_inputs(spec, params)
