"""Uniaxial compression and direct tension with glued end layers (paper section 3.1).

The particles within ``end_layer`` mean diameters of each end face are fixed
to the loading frame: they move exactly with it, laterally too (an infinitely
stiff machine with a strong end constraint, as in the paper). The bottom
layer stands still; the top layer moves at ``strain_rate * length`` towards
(compression) or away from (tension) the bottom. ``length`` is the distance
between the centroids of the two layers along the axis: the part of the
specimen that deforms, so that strain is not diluted by the rigid layers.

``frame = "platens"`` (compression only) loads the specimen instead between
two rigid platens at the faces of the box it was packed in, with the
``[test]`` section's ``platen_friction``. They are seated
(:attr:`~geodem.runtime.contract.Plate.seated`): the end particles that the
packing's walls pressed start at zero force, like ground-flat end faces;
without that, the walls' packing overlaps push on the relaxed IL0 bonds and
break nearly all of them before the loading starts (benchmarks/
failure_process.py, README "The failure process"). ``length`` is then the
platens' distance.
"""
import numpy as np

from ..errors import SceneError
from ..geometry.box import Box
from ..geometry.cylinder import Cylinder
from ..scene.kinds import get_kind
from ..runtime import contract as C
from .common import loadcase, velocity_plate

#: Free particles (outside the glued layers) a uniaxial specimen needs: with
#: none, the "specimen" is the frame itself (two particles gave E = 1440 GPa).
#: Small specimens are warned about (geodem.construct.specimen), not refused.
MIN_FREE_PARTICLES = 1
#: The free length between the glued layers, in mean particle diameters, below
#: which a test measures its frame: test.end_layer = 4 on a 300-particle 20 mm
#: prism glued ~19 of the 20 mm and gave E 358 GPa (above the bonds' 350).
MIN_FREE_DIAMETERS = 3.0


def _prism_or_cylinder(specimen):
    g = specimen.geometry
    if not isinstance(g, (Box, Cylinder)):
        raise SceneError("test.kind", f"uniaxial tests need a prism or cylinder, not a "
                         f"{g.shape}")
    return g


def end_layers(specimen, axis, thickness):
    """Indices of particles whose centre lies within ``thickness`` of each end face."""
    g = _prism_or_cylinder(specimen)
    pos = specimen.particles.pos
    lo, hi = g.extent(axis)
    z = pos[:, axis]
    bottom = np.nonzero(z - lo < thickness)[0]
    top = np.nonzero(hi - z < thickness)[0]
    if len(bottom) == 0 or len(top) == 0 or np.intersect1d(bottom, top).size:
        raise SceneError("test.end_layer", "the end layers are empty or overlap")
    d = 2.0 * float(specimen.particles.radius.mean())
    free_length = float(hi - lo) - 2.0 * thickness
    if free_length < MIN_FREE_DIAMETERS * d:
        raise SceneError("test.end_layer", f"the glued end layers ({thickness * 1e3:.3g} mm "
                         f"each) leave {max(free_length, 0.0) * 1e3:.3g} of the specimen's "
                         f"{float(hi - lo) * 1e3:.3g} mm free to deform, "
                         f"{max(free_length, 0.0) / d:.2g} mean particle diameters (at least "
                         f"{MIN_FREE_DIAMETERS} needed): the test would measure the glued "
                         "ends, not the rock; use thinner layers or more particles")
    free = len(pos) - len(bottom) - len(top)
    if free < MIN_FREE_PARTICLES:
        raise SceneError("test.end_layer", f"the glued end layers hold {len(pos) - free} of "
                         f"the {len(pos)} particles, leaving {free} free to deform (at least "
                         f"{MIN_FREE_PARTICLES} needed): use more particles or thinner layers")
    return bottom, top


def _cross_section(specimen, axis):
    try:
        return specimen.geometry.cross_section(axis)[0]
    except ValueError:
        raise SceneError("test.axis", f"a {specimen.geometry.shape} is loaded along its "
                         "own axis") from None


def between_platens(specimen, test):
    """Uniaxial compression between two seated platens at the packing box's faces."""
    axis = int(test.axis)
    g = _prism_or_cylinder(specimen)
    area = _cross_section(specimen, axis)
    lo, hi = (float(x) for x in g.extent(axis))
    n = np.zeros(3)
    n[axis] = 1.0
    kind = "uniaxial_compression"
    return loadcase(
        test, kind=kind, axis=axis, sign=get_kind(kind).loading_sign, groups=(),
        plates=(velocity_plate("bottom", lo * n, n, (0.0, 0.0, 0.0), test, seated=True),
                velocity_plate("top", hi * n, -n, -test.strain_rate * (hi - lo) * n, test,
                               seated=True)),
        measure=C.Measure(source="plate", name="top", opposite="bottom", area_m2=float(area),
                          length_m=hi - lo, lateral_axes=tuple(k for k in range(3)
                                                               if k != axis)))


def uniaxial(specimen, test, direction):
    """The LoadCase; ``direction`` = -1 compression, +1 tension (top's sense along axis)."""
    axis = int(test.axis)
    if test.frame == "platens":
        if direction > 0:
            raise SceneError("test.frame", "platens only push: direct tension pulls through "
                             "glued end layers (frame = 'glued')")
        return between_platens(specimen, test)
    p = specimen.particles
    thick = test.end_layer * 2.0 * float(p.radius.mean())
    bottom, top = end_layers(specimen, axis, thick)
    area = _cross_section(specimen, axis)
    length = float(p.pos[top, axis].mean() - p.pos[bottom, axis].mean())
    v = np.zeros(3)
    v[axis] = direction * test.strain_rate * length
    kind = "uniaxial_compression" if direction < 0 else "direct_tension"
    return loadcase(
        test, kind=kind, axis=axis, sign=get_kind(kind).loading_sign,
        groups=(C.Group(name="bottom", particles=tuple(int(i) for i in bottom),
                        velocity=(0.0, 0.0, 0.0)),
                C.Group(name="top", particles=tuple(int(i) for i in top),
                        velocity=tuple(float(x) for x in v))),
        plates=(),
        measure=C.Measure(source="group", name="top", opposite="bottom", area_m2=float(area),
                          length_m=length, lateral_axes=tuple(k for k in range(3) if k != axis)))


def uniaxial_compression(specimen, test):
    """Uniaxial compression: top layer moves towards the fixed bottom layer."""
    return uniaxial(specimen, test, -1.0)


def direct_tension(specimen, test):
    """Direct tension: the same frame pulling."""
    return uniaxial(specimen, test, +1.0)
