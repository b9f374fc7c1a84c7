"""Triaxial compression in a membrane of small pressure plates (paper section 3.2.1).

The axial loading is the uniaxial test's (glued end layers, strain
control, :mod:`geodem.loadcases.uniaxial`). The prism's four lateral faces
are tiled by square plates of about ``[triaxial] plate_size`` mean diameters,
each a point mass of ``plate_mass`` mean particle masses pushed into the
specimen by ``sigma_3`` times its area and free to move along its normal
only (:func:`geodem.solver.integrate.integrate_walls`): the plates' contacts
are frictionless, so a normal is the only direction a force moves them in,
and a plate that keeps its place in the face cannot open a gap to its
neighbours. Their contact stiffness is proportional to ``sigma_3``
(``k = pi sigma_3 r_i / plate_overlap``: a particle carrying the pressure
on its projected area ``pi r_i^2`` overlaps a plate by ``plate_overlap
r_i`` whatever the pressure). ``membrane = "walls"`` puts one such plate on
each whole face instead: the rigid-wall confinement the paper compares with.

The run first confines the specimen hydrostatically
(:class:`~geodem.runtime.contract.Confinement`: the plates' pressure ramps
up while a servo holds the axial stress at the same value), then loads it
axially with the pressure held. ``sigma_3 = 0`` is the uniaxial test, with no
plate at all. Each plate starts touching the outermost particle it covers
(:func:`touching_the_surface`), not at the packing box's face.
"""
import dataclasses
import math

import numpy as np

from ..errors import SceneError
from ..geometry.box import Box
from ..runtime import contract as C
from ..runtime.signals import TRIAXIAL_SIGNALS
from .uniaxial import uniaxial

#: The confining phase's time budget over its ramp time, the servo's time
#: constant as a fraction of it, and its speed limit over the loading speed.
BUDGET_OVER_RAMP = 20.0
SERVO_OVER_RAMP = 1.0 / 20.0
SERVO_SPEED_OVER_LOADING = 5.0


def plate_stiffness_scale(pressure, overlap, youngs_modulus):
    """``stiffness_scale`` of a plate contact with ``k = pi sigma_3 r_i / overlap``.

    The contract's plate contact is ``stiffness_scale * pi/2 E r_i``
    (:func:`geodem.runtime.laws.contact_stiffness`), so the scale is
    ``2 sigma_3 / (overlap E)``, the same for every particle size.
    """
    return 2.0 * pressure / (overlap * youngs_modulus)


def _tiles(length, side):
    """Number of whole tiles of about ``side`` along ``length`` (at least one)."""
    return max(1, int(round(length / side)))


def face_plates(box, axis, lateral, side, scale, mass_per_area, pressure):
    """Pressure plates tiling the two faces of ``box`` normal to ``lateral``.

    ``side = inf`` gives one plate per face, a rigid wall named
    ``wall_{x|y|z}{-|+}``. Membrane plates are named
    ``membrane_{x|y|z}{-|+}_{i}_{j}``: the face, then the column along the
    face's other lateral axis and the row along the loading axis.
    """
    other = 3 - axis - lateral
    (lo_o, hi_o), (lo_a, hi_a) = box.extent(other), box.extent(axis)
    n_o = 1 if math.isinf(side) else _tiles(hi_o - lo_o, side)
    n_a = 1 if math.isinf(side) else _tiles(hi_a - lo_a, side)
    h_o, h_a = 0.5 * (hi_o - lo_o) / n_o, 0.5 * (hi_a - lo_a) / n_a
    area = 4.0 * h_o * h_a
    e_o = np.eye(3)[other]
    plates = []
    for sense, at in ((1.0, box.extent(lateral)[0]), (-1.0, box.extent(lateral)[1])):
        normal = sense * np.eye(3)[lateral]
        face = f"{'xyz'[lateral]}{'-' if sense > 0 else '+'}"
        for i in range(n_o):
            for j in range(n_a):
                point = np.zeros(3)
                point[lateral] = at
                point[other] = lo_o + (2 * i + 1) * h_o
                point[axis] = lo_a + (2 * j + 1) * h_a
                plates.append(C.Plate(
                    name=f"wall_{face}" if math.isinf(side) else f"membrane_{face}_{i}_{j}", point=tuple(float(x) for x in point),
                    normal=tuple(float(x) for x in normal), velocity=(0.0, 0.0, 0.0),
                    stiffness_scale=float(scale), control="pressure",
                    pressure_Pa=float(pressure), area_m2=float(area),
                    mass_kg=float(mass_per_area * area), friction=0.0, seated=False,
                    tangent=tuple(float(x) for x in e_o), half_extents=(h_o, h_a)))
    return plates


def touching_the_surface(plates, pos, radius):
    """``plates`` each moved along its normal to touch the specimen without overlap.

    A plate is put where the outermost particle it covers (centre projecting
    inside it, the contact kernels' rule) just touches it: ``min (x_i - p) . n
    - r_i`` over those particles is zero; one that covers no particle keeps
    its place. The box's faces are the packing's soft walls, which the packed
    particles overlap by up to 0.3 of a radius, six times the overlap
    ``plate_overlap`` gives at sigma_3. A plate left there starts with the
    full sigma_3's stiffness on that overlap while it is unloaded (the settle
    phase): it was kicked out at a speed growing as sqrt(sigma_3), flew on
    undamped (Cundall damping acts on a force, and there was none), and came
    back in the ramp as a blow, after the axial servo had loaded the
    unconfined specimen for half of the ramp. On the triaxial example shrunk
    to 300 particles at 200 MPa: the plates 0.2 of the width out when the
    ramp began, the confining stress then at 1.7 times its target, 9 bonds
    broken before the loading; touching, the confining stress follows the
    target within 5 % of sigma_3 and no bond breaks.

    Parameters
    ----------
    plates : sequence of contract.Plate
        Finite pressure plates (``half_extents`` of two values).
    pos : (N, 3) array
        Particle centres at the start [m].
    radius : (N,) array
        Particle radii [m].

    Returns
    -------
    list of contract.Plate
    """
    out = []
    for pl in plates:
        point, n = np.asarray(pl.point, float), np.asarray(pl.normal, float)
        t1 = np.asarray(pl.tangent, float)
        rel = pos - point
        covered = (np.abs(rel @ t1) <= pl.half_extents[0]) & \
            (np.abs(rel @ np.cross(n, t1)) <= pl.half_extents[1])
        if covered.any():
            gap = float(np.min(rel[covered] @ n - radius[covered]))
            point = point + gap * n
        out.append(dataclasses.replace(pl, point=tuple(float(x) for x in point)))
    return out


def triaxial_compression(specimen, test, triaxial, material):
    """The LoadCase of a triaxial test of ``specimen`` at ``triaxial.confinement``."""
    if test.frame != "glued":
        raise SceneError("test.frame", "the triaxial test loads through glued end layers "
                         "(frame = 'glued'), as the paper's")
    base = uniaxial(specimen, test, -1.0)
    p = float(triaxial.confinement)
    if p == 0:
        # sigma_3 = 0 is the uniaxial test: no plate, no confining phase.
        return dataclasses.replace(base, kind="triaxial_compression")
    box = specimen.geometry
    if not isinstance(box, Box):
        raise SceneError("specimen.shape", f"the membrane tiles the faces of a prism; a "
                         f"{box.shape} is not supported yet (use a box packing)")
    parts = specimen.particles
    d_mean = 2.0 * float(parts.radius.mean())
    m_mean = float(parts.mass.mean())
    side = float(triaxial.plate_size) * d_mean
    mass_per_area = float(triaxial.plate_mass) * m_mean / side ** 2
    scale = plate_stiffness_scale(p, triaxial.plate_overlap, material.youngs_modulus)
    axis = int(test.axis)
    tile = math.inf if triaxial.membrane == "walls" else side
    plates = touching_the_surface(
        [pl for k in range(3) if k != axis
         for pl in face_plates(box, axis, k, tile, scale, mass_per_area, p)],
        np.asarray(parts.pos, float), np.asarray(parts.radius, float))
    length = base.measure.length_m
    transit = length / math.sqrt(material.youngs_modulus / material.density)
    ramp = max(triaxial.ramp_transits * transit,
               p / (material.youngs_modulus * test.strain_rate))
    v_load = float(np.linalg.norm(base.group("top").velocity))
    confinement = C.Confinement(
        pressure_Pa=p, ramp_time_s=ramp, max_time_s=BUDGET_OVER_RAMP * ramp,
        tolerance=float(triaxial.tolerance), servo_time_s=SERVO_OVER_RAMP * ramp,
        servo_modulus_Pa=float(material.youngs_modulus),
        servo_speed_m_s=SERVO_SPEED_OVER_LOADING * v_load)
    return dataclasses.replace(base, kind="triaxial_compression", plates=tuple(plates),
                               signals=TRIAXIAL_SIGNALS, confinement=confinement)
