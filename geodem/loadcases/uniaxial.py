"""Uniaxial compression and direct tension with glued end layers (paper section 3.1).

The particles within ``end_layer`` mean diameters of each end face are fixed
to the loading frame: they move exactly with it, laterally too (an infinitely
stiff machine with a strong end constraint, as in the paper). The bottom
layer stands still; the top layer moves at ``strain_rate * length`` towards
(compression) or away from (tension) the bottom. ``length`` is the distance
between the centroids of the two layers along the axis: the part of the
specimen that deforms, so that strain is not diluted by the rigid layers.
"""
import numpy as np

from ..construct.shapes import cross_section
from ..errors import SceneError
from .common import stop_and_analysis

#: Free particles (outside the glued layers) a uniaxial specimen needs: with
#: none, the "specimen" is the frame itself (two particles gave E = 1440 GPa).
#: Small specimens are warned about (geodem.construct.specimen), not refused.
MIN_FREE_PARTICLES = 1


def end_layers(specimen, axis, thickness):
    """Indices of particles whose centre lies within ``thickness`` of each end face."""
    g = specimen.geometry
    pos = specimen.particles.pos
    if g.get("shape") == "prism":
        lo = g["origin"][axis]
        hi = lo + g["size"][axis]
    elif g.get("shape") == "cylinder":
        lo = g["origin"][2]
        hi = lo + g["size"][1]
    else:
        raise SceneError("test.kind", f"uniaxial tests need a prism or cylinder, not "
                         f"{g.get('shape')!r}")
    z = pos[:, axis]
    bottom = np.nonzero(z - lo < thickness)[0]
    top = np.nonzero(hi - z < thickness)[0]
    if len(bottom) == 0 or len(top) == 0 or np.intersect1d(bottom, top).size:
        raise SceneError("test.end_layer", "the end layers are empty or overlap")
    free = len(pos) - len(bottom) - len(top)
    if free < MIN_FREE_PARTICLES:
        raise SceneError("test.end_layer", f"the glued end layers hold {len(pos) - free} of "
                         f"the {len(pos)} particles, leaving {free} free to deform (at least "
                         f"{MIN_FREE_PARTICLES} needed): use more particles or thinner layers")
    return bottom, top


def uniaxial(specimen, test, direction):
    """Load case dict; ``direction`` = -1 compression, +1 tension (top's sense along axis)."""
    axis = int(test.axis)
    p = specimen.particles
    thick = test.end_layer * 2.0 * float(p.radius.mean())
    bottom, top = end_layers(specimen, axis, thick)
    area, height, width = cross_section(specimen.geometry, axis)
    length = float(p.pos[top, axis].mean() - p.pos[bottom, axis].mean())
    v = np.zeros(3)
    v[axis] = direction * test.strain_rate * length
    stop, analysis = stop_and_analysis(test)
    kind = "uniaxial_compression" if direction < 0 else "direct_tension"
    return {
        "kind": kind,
        "axis": axis,
        "groups": [
            {"name": "bottom", "particles": bottom.tolist(), "velocity": [0.0, 0.0, 0.0]},
            {"name": "top", "particles": top.tolist(), "velocity": v.tolist()},
        ],
        "platens": [],
        "measure": {"source": "group", "name": "top", "area_m2": area, "length_m": length,
                    "lateral_width_m": width, "specimen_height_m": height,
                    "lateral_axes": [k for k in range(3) if k != axis]},
        "stop": stop,
        "record_interval": int(test.record_interval),
        "settle_steps": int(test.settle_steps),
        "strain_rate_per_s": float(test.strain_rate),
        "analysis": analysis,
    }


def uniaxial_compression(specimen, test):
    """Uniaxial compression: top layer moves towards the fixed bottom layer."""
    return uniaxial(specimen, test, -1.0)


def direct_tension(specimen, test):
    """Direct tension: the same frame pulling."""
    return uniaxial(specimen, test, +1.0)
