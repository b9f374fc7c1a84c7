"""The one compile step: a resolved scene and its specimen -> the contract.

:func:`compile_run` gives the :class:`~geodem.runtime.contract.LoadCase` (the
test kind's builder, :mod:`geodem.loadcases`) and the
:class:`~geodem.runtime.contract.Params` (time step, damping, break check,
solver settings). Every value an engine reads is derived here, once;
engines and runtimes read the contract and never re-derive or re-default it.
"""
import math

from ..runtime import contract, laws


def compile_run(scene, specimen):
    """(LoadCase, Params) of ``scene`` for ``specimen``: what every engine is given."""
    from ..loadcases import loadcase_from_scene
    loadcase = loadcase_from_scene(scene, specimen)
    return loadcase, params_from_scene(scene, specimen, loadcase)


def stable_timestep(specimen, youngs_modulus, platen_scale=0.0, safety=0.2):
    """``safety * min sqrt(m / k)`` over particles, k their stiffest possible link.

    The reference solver's rule (:func:`geodem.runtime.laws.stiffest_links`),
    so that every engine is given the same ``timestep_s``.
    """
    p, b = specimen.particles, specimen.bonds
    return laws.stable_timestep(p.radius, p.mass, youngs_modulus, platen_scale, b.i, b.j,
                                b.stiffness, safety)


def params_from_scene(scene, specimen, loadcase):
    """The :class:`~geodem.runtime.contract.Params` of a scene."""
    s, mat, pr, t, bo = scene.solver, scene.material, scene.progressive, scene.test, scene.breakage
    scale = max([pl.stiffness_scale for pl in loadcase.plates], default=0.0)
    C = contract
    return C.Params(
        schema=C.SCHEMA_VERSION,
        material=C.Material(density=mat.density, youngs_modulus=mat.youngs_modulus,
                            friction=mat.friction),
        damping=C.Damping(kind=s.damping, coefficient=s.damping_coefficient),
        timestep_s=stable_timestep(specimen, mat.youngs_modulus, scale, s.timestep_safety),
        progressive=C.Progressive(alpha=pr.alpha, b=pr.b, variant=pr.variant, count=pr.count),
        break_check=C.BreakCheck(mode="every", interval=int(t.break_check_interval),
                                 near_fraction=0.9, resolution=bo.resolution),
        broken_contact=bo.broken_contact,
        bond_strength=bond_strength(bo),
        **bed_params(scene),
        solver=C.SolverSettings(timestep_safety=s.timestep_safety, skin=s.skin,
                                check_interval=s.check_interval, max_overlap=s.max_overlap,
                                threads=s.threads))


def bed_params(scene):
    """Gravity and the inter-stone contact law of a bed (none for any other specimen)."""
    if scene.specimen.shape != "bed":
        return {}
    bed = scene.bed
    return {"gravity": (0.0, 0.0, -float(bed.gravity)),
            "bodies": contract.Bodies(friction=float(bed.friction),
                                      tangential_ratio=float(bed.tangential_ratio))}


def bond_strength(breakage):
    """The :class:`~geodem.runtime.contract.BondStrength` of a ``[breakage]`` section:
    ``tan(phi_b)`` of ``confinement_friction_angle`` [deg] (0: exactly 0, off)."""
    phi = breakage.confinement_friction_angle
    friction = math.tan(math.radians(phi)) if phi > 0 else 0.0
    return contract.BondStrength(confinement_friction=friction)
