"""Brazilian test: a disc compressed along a diameter between two rigid platens.

The disc (see :func:`geodem.construct.shapes.to_disc`) has its axis along x and
is loaded along z. The platens are infinite planes touching the outermost
particles; the top one moves down at ``strain_rate * D``. ``area_m2`` is set
to ``pi D t / 2`` so that the contract's ``axial_stress_Pa = F / area_m2`` is
the Brazilian tensile stress ``2 F / (pi D t)`` directly.
"""
import numpy as np

from ..errors import SceneError
from .common import stop_and_analysis


def brazilian(specimen, test):
    g = specimen.geometry
    if g.get("shape") != "disc":
        raise SceneError("specimen.shape", "the Brazilian test needs shape = 'disc'")
    d, t = g["size"]
    ax = int(g.get("load_axis", 2))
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
    stop, analysis = stop_and_analysis(test)
    return {
        "kind": "brazilian",
        "axis": ax,
        "groups": [],
        "platens": [
            {"name": "bottom", "point": point_lo.tolist(), "normal": n.tolist(),
             "velocity": [0.0, 0.0, 0.0], "stiffness_scale": float(test.platen_stiffness)},
            {"name": "top", "point": point_hi.tolist(), "normal": (-n).tolist(),
             "velocity": v.tolist(), "stiffness_scale": float(test.platen_stiffness)},
        ],
        "measure": {"source": "platen", "name": "top", "area_m2": float(np.pi * d * t / 2.0),
                    "length_m": float(d), "diameter_m": float(d), "thickness_m": float(t),
                    "lateral_axes": [k for k in range(3) if k not in (ax, int(g.get("axis", 0)))]},
        "stop": stop,
        "record_interval": int(test.record_interval),
        "settle_steps": int(test.settle_steps),
        "strain_rate_per_s": float(test.strain_rate),
        "analysis": analysis,
    }
