"""A stone laid on the lower platen: the rest the paper's placement converges to.

The paper (section 4.2) presses the lower platen gently against the stone,
which may only rotate about its held centre, until it rests stably. A
constant force ``F`` on the platen does the work ``F h(u)`` as the stone
turns, where ``h(u) = max_i (u . (x_i - c) + r_i)`` is the stone's support
distance from its centre of mass ``c`` in the downward direction ``u``. The
stone therefore turns down the slope of ``h`` and rests at the first local
minimum it reaches: lying on a face, with the platen's resultant through
the centre, inside the triangle of (at least) three supports. For a stone
that is rigid under the gentle force this end state does not depend on the
force or the damping, so it is computed rather than simulated: the gradient
flow of ``h`` on the sphere of directions, from the stone's cut orientation,
on ``h`` smoothed over a width ``s`` that shrinks from 0.3 to 0.003 mean
radii (at ``s`` the supports' heights differ by O(s)).

The upper platen, lowered with a small force onto the highest particle,
tips the stone unless the force's line falls inside the lower supports
(the first trial: the top particle 5 mm off the centre, outside the
support triangle, and the stone rocked over 2 % of platen travel at forces
below 5 % of its strength). Squeezed between the two platens, the stone
does the work ``F w(u)``, ``w(u) = h(u) + h(-u)`` the platens' distance, so
it turns on to the nearest local minimum of ``w``: the second stage of the
flow. There the top contact lies over the lower supports and nothing
tips. Both engines then start from the same placed stone.
"""
import numpy as np

from ..specimen import Particles, Specimen
from ..geometry.polyhedron import ConvexPolyhedron

#: Smoothing widths (over the mean radius) and largest turn per step [rad].
_STAGES = ((0.3, 1e-2), (0.03, 1e-3), (0.003, 1e-4))
_MAX_STEPS = 20000


def support(q, r, u, s=0.0):
    """Support distance ``h(u)`` of spheres at ``q`` (relative to the centre), radii ``r``,
    and its gradient; smoothed over the width ``s`` (a log-sum-exp) when ``s > 0``."""
    z = q @ u + r
    if s <= 0:
        k = int(np.argmax(z))
        return float(z[k]), q[k]
    zm = z.max()
    w = np.exp((z - zm) / s)
    sw = w.sum()
    return float(zm + s * np.log(sw)), (w @ q) / sw


def width(q, r, u, s=0.0):
    """The distance ``h(u) + h(-u)`` between two parallel platens touching the spheres
    (normal ``u``), and its gradient; smoothed over ``s`` as :func:`support`."""
    h1, g1 = support(q, r, u, s)
    h2, g2 = support(q, r, -u, s)
    return h1 + h2, g1 - g2


def _descend(f, u, s, turn, scale):
    """Gradient flow of ``f(u, s) -> (value, gradient)`` on the unit sphere from ``u``."""
    for _ in range(_MAX_STEPS):
        h, g = f(u, s)
        gt = g - (g @ u) * u
        norm = float(np.linalg.norm(gt))
        if norm < 1e-9 * scale:
            break
        # at most `turn` radians, and no further than the flow's own step
        step = min(turn, norm / scale) / norm
        v = u - step * gt
        v /= np.linalg.norm(v)
        if f(v, s)[0] >= h:       # overshoot: halve the turn
            turn *= 0.5
            if turn < 1e-12:
                break
            continue
        u = v
    return u


def _flow(f, q, radius, u):
    """:func:`_descend` through the smoothing stages."""
    scale = float(np.linalg.norm(q, axis=1).max())
    rbar = float(radius.mean())
    for s, turn in _STAGES:
        u = _descend(f, u, s * rbar, turn, scale)
    return u


def rest_direction(pos, radius, mass, start=(0.0, 0.0, -1.0)):
    """The downward direction in which the spheres rest on a plane below them, and then
    between that plane and a second one lowered onto them.

    Parameters
    ----------
    pos, radius, mass : arrays
        The stone's particles (N, 3), (N,), (N,).
    start : (3,) array
        The downward direction the placement starts from.

    Returns
    -------
    (u_lower (3,), u (3,), centre (3,))
        The rest on the lower platen alone (a local minimum of the support
        distance :func:`support`), the rest between both platens (from there,
        a local minimum of :func:`width`) and the centre of mass.
    """
    c = np.average(pos, axis=0, weights=mass)
    q = pos - c
    u = np.asarray(start, float)
    u = u / np.linalg.norm(u)
    lower = _flow(lambda v, s: support(q, radius, v, s), q, radius, u)
    both = _flow(lambda v, s: width(q, radius, v, s), q, radius, lower)
    return lower, both, c


def rotation_onto(u, v):
    """The proper rotation (3, 3) that turns unit ``u`` onto unit ``v`` by the least angle."""
    u = np.asarray(u, float)
    v = np.asarray(v, float)
    axis = np.cross(u, v)
    sin, cos = float(np.linalg.norm(axis)), float(u @ v)
    if sin < 1e-15:
        if cos > 0:
            return np.eye(3)
        # half a turn about any axis normal to u
        p = np.cross(u, [1.0, 0.0, 0.0] if abs(u[0]) < 0.9 else [0.0, 1.0, 0.0])
        p /= np.linalg.norm(p)
        return 2.0 * np.outer(p, p) - np.eye(3)
    k = axis / sin
    kx = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return np.eye(3) + sin * kx + (1.0 - cos) * kx @ kx


def rotated(specimen, rot, centre):
    """``specimen`` turned rigidly by ``rot`` about ``centre`` (bonds are unchanged: their
    rest lengths are distances; a polyhedron geometry turns with it)."""
    c = np.asarray(centre, float)
    p = specimen.particles
    pos = (p.pos - c) @ rot.T + c
    g = specimen.geometry
    if isinstance(g, ConvexPolyhedron):
        n = np.array(g.normals, float)
        d = np.array(g.offsets, float)
        n2 = n @ rot.T
        g = ConvexPolyhedron(normals=tuple(map(tuple, n2)),
                             offsets=tuple(float(x) for x in d - n @ c + n2 @ c))
    return Specimen(Particles(pos, p.radius.copy(), p.density, p.cluster.copy()),
                    specimen.bonds.subset(np.arange(len(specimen.bonds))), g,
                    dict(specimen.info))


def place_on_platen(specimen):
    """The stone turned to rest on a plane below it and under one above (z up).

    Returns
    -------
    (Specimen, dict)
        The placed stone (turned about its centre of mass) and what the
        placement did: the turns on the lower platen and then between both
        [deg], and the particles within 0.01 mean radii of either platen.
    """
    p = specimen.particles
    lower, u, c = rest_direction(p.pos, p.radius, p.mass)
    down = np.array([0.0, 0.0, -1.0])
    placed = rotated(specimen, rotation_onto(u, down), c)
    z = placed.particles.pos[:, 2]
    tol = 0.01 * float(p.radius.mean())
    low, high = z - p.radius, z + p.radius

    def angle(a, b):
        return float(np.degrees(np.arccos(np.clip(a @ b, -1.0, 1.0))))
    return placed, {"turn_on_lower_deg": angle(lower, down),
                    "turn_between_platens_deg": angle(u, lower),
                    "lower_supports": int(np.sum(low < low.min() + tol)),
                    "upper_supports": int(np.sum(high > high.max() - tol))}
