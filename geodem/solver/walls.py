"""Rigid walls: infinite planes, finite plates (platens, membrane plates) and cylinders.

Walls are structure-of-arrays too. A wall with ``mass == 0`` is kinematic
(moves with its prescribed velocity); with ``mass > 0`` it is a free rigid
body in translation, pushed by ``external_force`` and by the particles.
"""
from dataclasses import dataclass, field

import numpy as np

PLANE = 0
CYLINDER = 1


@dataclass
class Walls:
    kind: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    point: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    normal: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    velocity: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    stiffness_scale: np.ndarray = field(default_factory=lambda: np.zeros(0))
    radius: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t1: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    t2: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    half: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    mass: np.ndarray = field(default_factory=lambda: np.zeros(0))
    external_force: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    names: list = field(default_factory=list)

    def __len__(self):
        return len(self.kind)

    def add(self, name, kind, point, normal, stiffness_scale=1.0, radius=0.0, velocity=(0, 0, 0),
            half=(np.inf, np.inf), mass=0.0, external_force=(0, 0, 0)):
        """Append one wall; return its index."""
        normal = np.asarray(normal, float)
        normal = normal / np.linalg.norm(normal)
        helper = np.array([1.0, 0, 0]) if abs(normal[0]) < 0.9 else np.array([0, 1.0, 0])
        t1 = np.cross(normal, helper)
        t1 /= np.linalg.norm(t1)
        t2 = np.cross(normal, t1)

        def app(a, v):
            return np.concatenate([a, np.asarray(v, float).reshape((1,) + a.shape[1:])])

        self.kind = np.append(self.kind, kind).astype(np.int64)
        self.point = app(self.point, point)
        self.normal = app(self.normal, normal)
        self.velocity = app(self.velocity, velocity)
        self.stiffness_scale = np.append(self.stiffness_scale, stiffness_scale)
        self.radius = np.append(self.radius, radius)
        self.t1 = app(self.t1, t1)
        self.t2 = app(self.t2, t2)
        self.half = app(self.half, np.minimum(np.asarray(half, float), 1e301))
        self.mass = np.append(self.mass, mass)
        self.external_force = app(self.external_force, external_force)
        self.names.append(name)
        return len(self.kind) - 1

    def index(self, name):
        return self.names.index(name)


def box_walls(lo, hi, stiffness_scale=1.0):
    """Six inward-facing planes bounding the box [lo, hi]."""
    w = Walls()
    lo = np.asarray(lo, float)
    hi = np.asarray(hi, float)
    for axis, label in enumerate("xyz"):
        n = np.zeros(3)
        n[axis] = 1.0
        w.add(f"{label}-", PLANE, lo, n, stiffness_scale)
        w.add(f"{label}+", PLANE, hi, -n, stiffness_scale)
    return w


def cylinder_walls(center_bottom, diameter, height, axis=2, stiffness_scale=1.0):
    """A cylinder mantle with two end planes (axis along ``axis``)."""
    w = Walls()
    a = np.zeros(3)
    a[axis] = 1.0
    c = np.asarray(center_bottom, float)
    w.add("mantle", CYLINDER, c, a, stiffness_scale, radius=0.5 * diameter)
    w.add("bottom", PLANE, c, a, stiffness_scale)
    w.add("top", PLANE, c + height * a, -a, stiffness_scale)
    return w
