"""Single-stone crushing between two rigid platens (the paper's section 4.2).

The stone (``specimen.shape = "stone"``) was laid at rest on the lower
platen when it was built (:mod:`geodem.construct.placement`): z is up. The
lower platen touches its lowest particle, the upper one its highest (the
height the paper finds by lowering the upper platen with a small force);
the upper platen then comes down at ``strain_rate * d0``, ``d0`` the platens'
initial distance. The contract's stress is ``F / d0^2``, so that the
characteristic strength ``sigma_char = F / d^2`` (Eq. 10, ``d`` the platen
distance at failure) is the peak stress over ``(1 - peak strain)^2``. The
platens are not seated (they touch single particles, nothing is pressed)
and carry ``[test]``'s platen stiffness and friction. Failure is the shared
stop rule: the force falls below ``drop_fraction`` of its peak with bonds
broken. Each history row records both platens' contact areas
(:mod:`geodem.runtime.contact_area`).
"""
import numpy as np

from ..errors import SceneError
from ..geometry.polyhedron import ConvexPolyhedron
from ..scene.kinds import get_kind
from ..runtime.signals import CRUSHING_SIGNALS
from .common import loadcase, velocity_plate

KIND = "crushing"
#: The loading axis: the placement lays the stone on a platen below it.
AXIS = 2


def crushing(specimen, test):
    """The crushing LoadCase of a placed stone."""
    from ..runtime import contract as C
    if not isinstance(specimen.geometry, ConvexPolyhedron):
        raise SceneError("specimen.shape", "the crushing test needs a stone: shape = 'stone' "
                         f"(this specimen is a {specimen.geometry.shape})")
    p = specimen.particles
    lo = float((p.pos[:, AXIS] - p.radius).min())
    hi = float((p.pos[:, AXIS] + p.radius).max())
    d0 = hi - lo
    n = np.zeros(3)
    n[AXIS] = 1.0
    centre = p.pos.mean(axis=0)
    return loadcase(
        test, signals=CRUSHING_SIGNALS, kind=KIND, axis=AXIS, sign=get_kind(KIND).loading_sign, groups=(),
        plates=(velocity_plate("bottom", _at(centre, lo), n, (0.0, 0.0, 0.0), test),
                velocity_plate("top", _at(centre, hi), -n, -test.strain_rate * d0 * n, test)),
        measure=C.Measure(source="plate", name="top", opposite="bottom", area_m2=d0 * d0,
                          length_m=d0, lateral_axes=(0, 1)))


def _at(centre, z):
    """The point of a platen at height ``z`` under the stone's centre."""
    q = np.array(centre, float)
    q[AXIS] = z
    return q
