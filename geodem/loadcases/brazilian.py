"""Brazilian test: a disc compressed along a diameter between two rigid platens.

The disc (see :func:`geodem.construct.shapes.to_disc`) has its axis along x and
is loaded along z. The platens are infinite planes touching the outermost
particles; the top one moves down at ``strain_rate * D``. ``area_m2`` is set
to ``pi D t / 2`` so that the contract's ``axial_stress_Pa = F / area_m2`` is
the Brazilian tensile stress ``2 F / (pi D t)`` directly.
"""
import numpy as np

from ..errors import SceneError
from ..geometry.cylinder import Disc
from ..scene.kinds import get_kind
from ..runtime import contract as C
from .common import loadcase, velocity_plate


def brazilian(specimen, test):
    g = specimen.geometry
    if not isinstance(g, Disc):
        raise SceneError("specimen.shape", "the Brazilian test needs shape = 'disc'")
    d, t = g.diameter, g.thickness
    ax = g.load_axis
    p = specimen.particles
    lo = float((p.pos[:, ax] - p.radius).min())
    hi = float((p.pos[:, ax] + p.radius).max())
    n = np.zeros(3)
    n[ax] = 1.0
    v = -test.strain_rate * d * n
    point_lo = np.zeros(3)
    point_lo[ax] = lo
    point_hi = np.zeros(3)
    point_hi[ax] = hi
    return loadcase(
        test, kind="brazilian", axis=ax, sign=get_kind("brazilian").loading_sign, groups=(),
        plates=(velocity_plate("bottom", point_lo, n, (0.0, 0.0, 0.0), test),
                velocity_plate("top", point_hi, -n, v, test)),
        measure=C.Measure(source="plate", name="top", opposite="bottom",
                          area_m2=float(np.pi * d * t / 2.0), length_m=float(d),
                          lateral_axes=tuple(k for k in range(3)
                                             if k not in (ax, g.axis))))
