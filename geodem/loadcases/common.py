"""Pieces shared by the load cases."""
from ..runtime import contract as C
from ..runtime.signals import AXIAL_SIGNALS


def velocity_plate(name, point, normal, velocity, test, seated=False):
    """A rigid plane moved at ``velocity``, with the ``[test]`` section's platen
    stiffness and friction (a platen of the Brazilian or uniaxial test)."""
    return C.Plate(name=name, point=tuple(float(x) for x in point),
                   normal=tuple(float(x) for x in normal),
                   velocity=tuple(float(x) for x in velocity),
                   stiffness_scale=float(test.platen_stiffness), control="velocity",
                   pressure_Pa=0.0, area_m2=0.0, mass_kg=0.0,
                   friction=float(test.platen_friction), seated=bool(seated))


def loadcase(test, signals=AXIAL_SIGNALS, **parts):
    """The :class:`~geodem.runtime.contract.LoadCase` of ``parts`` recording ``signals``,
    with the ``[test]`` section's stop rule, analysis settings, record interval and
    settle phase."""
    stop = C.Stop(rule=str(test.stop), max_strain=float(test.max_strain), drop_fraction=float(test.drop_fraction),
                  min_strain_after_peak=float(test.min_strain_after_peak),
                  max_steps=int(test.max_steps),
                  # a stress drop without any broken bond is a seating or
                  # settling transient, not failure
                  require_breaks=True)
    analysis = C.AnalysisSettings(
        modulus_window=tuple(float(x) for x in test.modulus_window),
        crack_initiation_fraction=float(test.crack_initiation_fraction),
        dynamic_ratio=float(test.dynamic_ratio),
        quasi_static_limit=float(test.quasi_static_limit),
        vtk_strains=tuple(float(x) for x in test.vtk_strains))
    return C.LoadCase(schema=C.SCHEMA_VERSION, signals=tuple(signals), stop=stop,
                      analysis=analysis, record_interval=int(test.record_interval),
                      settle_steps=int(test.settle_steps),
                      strain_rate_per_s=float(test.strain_rate), **parts)


def loading_frame(lc):
    """How a load case holds the specimen, in words (None without a load case)."""
    if lc is None:
        return None
    parts = ["glued end layers"] if lc.groups else []
    # the measuring platen's (a bed's floor and walls have their own friction)
    moving = [q for q in lc.plates if q.control == "velocity"]
    mine = [q for q in moving if lc.measure.source == "plate" and q.name == lc.measure.name]
    parts += [f"{'seated ' if p.seated else ''}platens, friction {p.friction:g}"
              for p in (mine or moving)[:1]]
    return " + ".join(parts)
