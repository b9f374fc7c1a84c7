"""Rigid walls: infinite planes, finite plates (platens, membrane plates) and cylinders.

Walls are structure-of-arrays too, built with :meth:`Walls.add` before the
Simulation and handed to the kernels as one :data:`WallState`. A wall is
either driven (``control = "velocity"``: it moves at its prescribed velocity,
whatever pushes it; a fixed wall has velocity 0) or loaded
(``control = "pressure"``: a point mass in translation, pushed into the
specimen by ``pressure * area`` and back by its contacts: a membrane plate,
SPEC.md section 6). :func:`geodem.solver.integrate.integrate_walls` moves them.
"""
from collections import namedtuple
from dataclasses import dataclass, field

import numpy as np

from ..runtime import laws

PLANE = 0
CYLINDER = 1

#: A half extent at or above this is infinite (a plane, not a plate).
UNBOUNDED = 1e300

VELOCITY = 0
PRESSURE = 1
CONTROLS = {"velocity": VELOCITY, "pressure": PRESSURE}

#: What the kernels read and write of the walls: kind (``PLANE``,
#: ``CYLINDER``), a point and the unit normal into the specimen (a
#: cylinder's axis), velocity, contact stiffness over Eq. 2, cylinder radius,
#: in-plane unit vectors ``t1, t2`` and half extents along them (at or above
#: ``UNBOUNDED``: unbounded), control (``VELOCITY``, ``PRESSURE``), mass,
#: the constant external force ``force_ext`` (N, 3; pressure x area along
#: the normal), ``force``, the particles' push on each wall of the last step,
#: the Coulomb coefficient ``friction`` and ``seat`` (W, N or W, 0): a seated
#: plane's contact with particle i pushes once the gap is below ``seat[w, i]``
#: (:meth:`Walls.seat_on`), an unseated one's below ``r_i``; ``shear`` (W, N, 3 or
#: W, 0, 3): each particle's tangential spring force on each frictional wall where
#: bodies meet (:meth:`Walls.keep_shear`; none: the history-free law).
WallState = namedtuple("WallState", ["kind", "point", "normal", "velocity", "stiffness_scale",
                                     "radius", "t1", "t2", "half", "control", "mass",
                                     "force_ext", "force", "friction", "seated", "seat",
                                     "shear"])


def _rows(n):
    return field(default_factory=lambda: np.zeros((0,) + n))


@dataclass(frozen=True)
class Wall:
    """One wall, checked as it is made; :meth:`Walls.add` appends it.

    Attributes
    ----------
    name : str
    kind : {PLANE, CYLINDER}
    point, normal : 3-vectors
        A point of the wall and its normal into the specimen (normalised by
        :meth:`frame`); a cylinder's axis point and direction.
    stiffness_scale : float
        Contact stiffness over Eq. 2's ``pi/2 E r_i``.
    radius : float
        Cylinder radius [m].
    velocity : 3-vector
        Prescribed velocity (``"velocity"`` control), start velocity
        (``"pressure"`` control) [m/s].
    half : (float, float)
        Half extents of a finite plate along ``t1``, ``t2`` [m].
    control : {"velocity", "pressure"}
    pressure, area, mass : float
        ``"pressure"`` control only (a plane): the plate is a point mass
        ``mass`` [kg] pushed into the specimen by ``pressure * area`` [N].
    friction : float
        Coulomb coefficient of the wall's contacts (the law of the particle
        contacts, :func:`geodem.runtime.laws.wall_contact_velocity`).
    seated : bool
        A plane whose contacts start relaxed: :meth:`Walls.seat_on` measures
        each particle's contact from its gap at the start.
    tangent : 3-vector, optional
        ``t1`` of a finite plate (unit, normal to ``normal``); ``t2 = n x t1``.
        Default: a unit vector normal to ``normal``.

    Raises
    ------
    ValueError
        On an unknown control, a pressure-controlled cylinder or a
        pressure-controlled plate without a positive mass and area, or a
        velocity-controlled wall given a pressure, area or mass.
    """
    name: str
    kind: int
    point: tuple
    normal: tuple
    stiffness_scale: float = 1.0
    radius: float = 0.0
    velocity: tuple = (0, 0, 0)
    half: tuple = (np.inf, np.inf)
    control: str = "velocity"
    pressure: float = 0.0
    area: float = 0.0
    mass: float = 0.0
    friction: float = 0.0
    seated: bool = False
    tangent: tuple = None

    def __post_init__(self):
        name, kind, control, mass, area = self.name, self.kind, self.control, self.mass, self.area
        if control not in CONTROLS:
            raise ValueError(f"wall {name!r}: control must be one of {sorted(CONTROLS)}, "
                             f"not {control!r}")
        if control == "pressure" and (kind != PLANE or not (mass > 0 and area > 0)):
            raise ValueError(f"wall {name!r}: a pressure-controlled wall is a plane with "
                             f"mass > 0 and area > 0 (got kind {kind}, mass {mass}, area {area})")
        if self.seated and kind != PLANE:
            raise ValueError(f"wall {name!r}: only a plane can be seated")
        if not self.friction >= 0.0:
            raise ValueError(f"wall {name!r}: friction must be >= 0, not {self.friction}")
        if control == "velocity" and (self.pressure or area or mass):
            raise ValueError(f"wall {name!r}: pressure, area and mass are for "
                             "control='pressure'; a velocity-controlled wall moves as prescribed")
        self.frame()

    def frame(self):
        """The unit normal and the unit in-plane ``t1``."""
        normal = np.asarray(self.normal, float)
        normal = normal / np.linalg.norm(normal)
        if self.tangent is None:
            helper = np.array([1.0, 0, 0]) if abs(normal[0]) < 0.9 else np.array([0, 1.0, 0])
            t1 = np.cross(normal, helper)
        else:
            t1 = np.asarray(self.tangent, float)
            if abs(t1 @ normal) > 1e-9 * np.linalg.norm(t1):
                raise ValueError(f"wall {self.name!r}: the tangent must be normal to the normal")
        return normal, t1 / np.linalg.norm(t1)


@dataclass
class Walls:
    """The walls of a system, one row each (see :data:`WallState` for the columns)."""
    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    point: np.ndarray = _rows((3,))
    normal: np.ndarray = _rows((3,))
    velocity: np.ndarray = _rows((3,))
    stiffness_scale: np.ndarray = _rows(())
    radius: np.ndarray = _rows(())
    t1: np.ndarray = _rows((3,))
    t2: np.ndarray = _rows((3,))
    half: np.ndarray = _rows((2,))
    control: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    mass: np.ndarray = _rows(())
    force_ext: np.ndarray = _rows((3,))
    force: np.ndarray = _rows((3,))
    friction: np.ndarray = _rows(())
    seated: np.ndarray = field(default_factory=lambda: np.zeros(0, np.bool_))
    seat: np.ndarray = field(default_factory=lambda: np.zeros((0, 0)))
    shear: np.ndarray = field(default_factory=lambda: np.zeros((0, 0, 3)))
    names: list = field(default_factory=list)

    def __len__(self):
        return len(self.kind)

    def add(self, wall):
        """Append one :class:`Wall`; return its index."""
        if not isinstance(wall, Wall):
            raise TypeError(f"Walls.add takes a Wall, not {type(wall).__name__}")
        n, t1 = wall.frame()

        def app(a, v):
            return np.concatenate([a, np.asarray(v, float).reshape((1,) + a.shape[1:])])

        self.kind = np.append(self.kind, wall.kind).astype(np.int64)
        self.point = app(self.point, wall.point)
        self.normal = app(self.normal, n)
        self.velocity = app(self.velocity, wall.velocity)
        self.stiffness_scale = np.append(self.stiffness_scale, wall.stiffness_scale)
        self.radius = np.append(self.radius, wall.radius)
        self.t1 = app(self.t1, t1)
        self.t2 = app(self.t2, np.cross(n, t1))
        self.half = app(self.half, np.minimum(np.asarray(wall.half, float), 2.0 * UNBOUNDED))
        self.control = np.append(self.control, CONTROLS[wall.control]).astype(np.int64)
        self.mass = np.append(self.mass, wall.mass)
        self.force_ext = app(self.force_ext, float(wall.pressure) * float(wall.area) * n)
        self.force = app(self.force, np.zeros(3))
        self.friction = np.append(self.friction, float(wall.friction))
        self.seated = np.append(self.seated, bool(wall.seated))
        self.seat = np.zeros((len(self.kind), 0))
        self.shear = np.zeros((len(self.kind), 0, 3))
        self.names.append(wall.name)
        return len(self.kind) - 1

    def seat_on(self, pos, radius):
        """Measure each seated plane's contacts from the particles' positions now.

        Particle i pushes on seated plane w once its gap is below
        :func:`~geodem.runtime.laws.seated_gap` of its gap at this moment.
        """
        seat = np.zeros((len(self.kind), len(pos)) if self.seated.any() else (len(self.kind), 0))
        for w in np.nonzero(self.seated)[0]:
            gap = (np.asarray(pos) - self.point[w]) @ self.normal[w]
            seat[w] = [laws.seated_gap(float(r), float(g)) for r, g in zip(radius, gap)]
        self.seat = seat

    def keep_shear(self, n):
        """Give the frictional walls' contacts with ``n`` particles a tangential spring with
        history (Cundall and Strack, as between bodies): a bed's stones rest on a floor.

        The history-free law (:func:`~geodem.runtime.laws.regularised_coulomb`) holds a
        tangential force only while the contact slides: a heap pushed sideways by the
        stones above creeps on it (a stone of an 8-stone heap crept 0.14 mm in 24 ms at
        rest under 100 g).
        """
        self.shear = np.zeros((len(self.kind), int(n), 3))

    def index(self, name):
        return self.names.index(name)

    def state(self):
        """The walls as the kernels take them (the same arrays: writes go through)."""
        return WallState(self.kind, self.point, self.normal, self.velocity, self.stiffness_scale,
                         self.radius, self.t1, self.t2, self.half, self.control, self.mass,
                         self.force_ext, self.force, self.friction, self.seated, self.seat,
                         self.shear)


def box_walls(lo, hi, stiffness_scale=1.0):
    """Six inward-facing planes bounding the box [lo, hi]."""
    w = Walls()
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    for axis, label in enumerate("xyz"):
        n = np.zeros(3)
        n[axis] = 1.0
        w.add(Wall(f"{label}-", PLANE, lo, n, stiffness_scale))
        w.add(Wall(f"{label}+", PLANE, hi, -n, stiffness_scale))
    return w


def cylinder_walls(center_bottom, diameter, height, axis=2, stiffness_scale=1.0):
    """A cylinder mantle with two end planes (axis along ``axis``)."""
    w = Walls()
    a = np.zeros(3)
    a[axis] = 1.0
    c = np.asarray(center_bottom, float)
    w.add(Wall("mantle", CYLINDER, c, a, stiffness_scale, radius=0.5 * diameter))
    w.add(Wall("bottom", PLANE, c, a, stiffness_scale))
    w.add(Wall("top", PLANE, c + height * a, -a, stiffness_scale))
    return w
