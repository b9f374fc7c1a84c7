"""The bed's load cases: the oedometer and the sleeper test (docs/bed.md).

The settled bed (:mod:`geodem.construct.bed`) stands on the floor z = 0 inside its
container's side walls (rigid planes at rest). A rigid platen starts on the bed's
highest particle and moves down at ``strain_rate * H``, ``H`` the bed's height:

- ``oedometer``: the platen covers the whole container (its stress is the force over
  the container's area); it stops at ``bed.stress`` or at ``test.max_strain``;
- ``sleeper``: the platen is a rectangle of ``bed.sleeper``'s footprint centred on the
  bed (a finite plate: it touches the particles whose centre lies under it); its stress
  is the force over the footprint.

With ``bed.cycles`` the platen turns back when its force reaches the high force of
``bed.cycle_force`` and forward again at the low one, ``cycles`` times (the settlement
test; :class:`~geodem.runtime.contract.Cycles`). Gravity acts throughout: the floor
carries the bed's weight and the platen's force, the walls what the bed pushes sideways
(``floor_force_N``, ``wall_force_N``).
"""
import dataclasses

import numpy as np

from ..errors import SceneError
from ..runtime.signals import BED_SIGNALS
from ..scene.kinds import get_kind
from .common import loadcase, velocity_plate

#: The loading axis: the bed's gravity is along -z.
AXIS = 2


def _bed_frame(specimen, test, bed, kind):
    """(plates, measure, cycles, stop stress) of a bed test."""
    from ..construct.bed import container_walls, footprint_extent
    from ..runtime import contract as C
    if specimen.particles.n_bodies == 0 or "bed" not in specimen.info:
        raise SceneError("test.kind", f"the {kind} test loads a bed of stones: "
                         "specimen.shape = 'bed' ([bed])")
    p = specimen.particles
    walls, area = container_walls(bed)
    ez = np.array([0.0, 0.0, 1.0])
    ex, ey = footprint_extent(bed)
    centre = np.array([ex / 2, ey / 2, 0.0])
    top = float((p.pos[:, 2] + p.radius).max())
    if kind == "sleeper":
        top = _sleeper_start(p, centre, np.array(bed.sleeper) / 2, bed)
    speed = test.strain_rate * top
    plates = [dataclasses.replace(velocity_plate("floor", centre, ez, (0.0, 0.0, 0.0), test),
                                  friction=float(bed.floor_friction))]
    for name, point, normal in walls:
        plates.append(dataclasses.replace(velocity_plate(name, point, normal, (0.0, 0.0, 0.0),
                                                         test),
                                          friction=float(bed.wall_friction)))
    platen = velocity_plate("platen", centre + top * ez, -ez, (0.0, 0.0, -speed), test)
    if kind == "sleeper":
        sx, sy = bed.sleeper
        if sx > ex or sy > ey:
            raise SceneError("bed.sleeper", f"the sleeper's footprint {[sx, sy]} m exceeds "
                             f"the container's {[ex, ey]} m")
        platen = dataclasses.replace(platen, tangent=(1.0, 0.0, 0.0),
                                     half_extents=(sx / 2, sy / 2))
        area = sx * sy
    plates.append(platen)
    measure = C.Measure(source="plate", name="platen", opposite="floor", area_m2=area,
                        length_m=top, lateral_axes=(0, 1))
    cycles = C.NO_CYCLES
    if bed.cycles:
        lo, hi = bed.cycle_force
        cycles = C.Cycles(count=int(bed.cycles), low_Pa=lo / area, high_Pa=hi / area)
    return tuple(plates), measure, cycles


def _sleeper_start(p, centre, half, bed):
    """The height at which a sleeper of ``half`` extents lowered onto the bed first touches
    a particle: not the bed's highest particle (a sleeper over a lower stone would travel
    to it through the air and report that as settlement), and the edges' too (a solid
    rectangle, :func:`geodem.runtime.laws.block_contact`: a particle beyond an edge by
    ``e < r`` touches it at ``z + sqrt(r^2 - e^2)``)."""
    excess = np.maximum(np.abs(p.pos[:, :2] - centre[:2]) - half, 0.0)
    e2 = (excess ** 2).sum(axis=1)
    near = e2 < p.radius ** 2
    if not ((excess == 0).all(axis=1)).any():
        raise SceneError("bed.sleeper", f"no stone lies under the sleeper's footprint "
                         f"{list(bed.sleeper)} m at the bed's centre")
    return float((p.pos[near, 2] + np.sqrt(p.radius[near] ** 2 - e2[near])).max())


def _bed_test(specimen, test, bed, kind):
    plates, measure, cycles = _bed_frame(specimen, test, bed, kind)
    lc = loadcase(test, signals=BED_SIGNALS, kind=kind, axis=AXIS,
                  sign=get_kind(kind).loading_sign, groups=(), plates=plates, measure=measure)
    # a bed is not a specimen that fails: it is loaded to a stress, a strain or its cycles
    stress = float(bed.stress) if kind == "oedometer" and not bed.cycles else 0.0
    stop = dataclasses.replace(lc.stop, rule="max_strain", require_breaks=False,
                               max_stress_Pa=stress)
    return dataclasses.replace(lc, stop=stop, cycles=cycles)


def oedometer(specimen, test, bed):
    """The oedometer LoadCase of a settled bed (a platen over the whole container)."""
    return _bed_test(specimen, test, bed, "oedometer")


def sleeper(specimen, test, bed):
    """The sleeper LoadCase of a settled bed (a platen of the sleeper's footprint)."""
    return _bed_test(specimen, test, bed, "sleeper")
