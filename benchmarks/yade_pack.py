"""YADE's own route to a dense packing (makeCloud + growParticles), timed.

Runs inside YADE through the port-free module import (see ENGINES.md):
    OMP_NUM_THREADS=1 PYTHONPATH=$YADE_PY python3 benchmarks/yade_pack.py N TARGET_OVERLAP OUT.json [TOL]
Grows the cloud in multiplicative steps until the mean overlap / radius of the
contacts reaches TARGET_OVERLAP in a packing that holds together, then relaxes until YADE's unbalancedForce()
(the same ratio as geodem's) is below TOL (default 1e-2, geodem's example
tolerance); prints nothing, writes JSON.
"""
import json
import math
import sys
import time

from yade import *  # noqa: F401,F403  (PyRunner-free; engines resolve in __main__)
from yade import O, pack, utils
from yade.wrapper import (ForceResetter, InsertionSortCollider, Bo1_Sphere_Aabb, Bo1_Box_Aabb,
                          InteractionLoop, Ig2_Sphere_Sphere_ScGeom, Ig2_Box_Sphere_ScGeom,
                          Ip2_FrictMat_FrictMat_FrictPhys, Law2_ScGeom_FrictPhys_CundallStrack,
                          NewtonIntegrator, FrictMat)


def mean_overlap():
    s, c = 0.0, 0
    for i in O.interactions:
        if not i.isReal:
            continue
        b1, b2 = O.bodies[i.id1], O.bodies[i.id2]
        if not (hasattr(b1.shape, "radius") and hasattr(b2.shape, "radius")):
            continue
        r = 0.5 * (b1.shape.radius + b2.shape.radius)
        s += i.geom.penetrationDepth / r
        c += 1
    return s / c if c else 0.0


def coordination():
    """2 x sphere-sphere contacts / spheres."""
    c, n = 0, 0
    for b in O.bodies:
        if hasattr(b.shape, "radius"):
            n += 1
    for i in O.interactions:
        if i.isReal and hasattr(O.bodies[i.id1].shape, "radius") and \
                hasattr(O.bodies[i.id2].shape, "radius"):
            c += 1
    return 2.0 * c / n if n else 0.0


def main():
    n = int(sys.argv[1])
    target = float(sys.argv[2])
    out = sys.argv[3]
    tol = float(sys.argv[4]) if len(sys.argv) > 4 else 1e-2
    t0 = time.perf_counter()
    E = 350e9
    O.materials.append(FrictMat(young=math.pi / 2 * E, poisson=0.5, frictionAngle=0,
                                density=2650))
    side = 0.025 * (n / 1e4) ** (1 / 3)
    sp = pack.SpherePack()
    r_mean = (0.35 * side ** 3 / (n * 4 / 3 * math.pi)) ** (1 / 3)
    sp.makeCloud((0, 0, 0), (side, side, side), rMean=r_mean, rRelFuzz=0.25, num=n)
    sp.toSimulation()
    O.bodies.append(utils.aabbWalls([(0, 0, 0), (side, side, side)], thickness=0))
    O.engines = [
        ForceResetter(),
        InsertionSortCollider([Bo1_Sphere_Aabb(), Bo1_Box_Aabb()]),
        InteractionLoop([Ig2_Sphere_Sphere_ScGeom(), Ig2_Box_Sphere_ScGeom()],
                        [Ip2_FrictMat_FrictMat_FrictPhys()],
                        [Law2_ScGeom_FrictPhys_CundallStrack()]),
        NewtonIntegrator(damping=0.7),
    ]
    O.dt = 0.2 * utils.PWaveTimeStep()
    steps = 0
    # As in geodem: a growing gas meets the overlap target in collisions, so
    # growth stops only once the packing holds together (4 contacts a
    # sphere), and grows on if it comes apart while relaxing.
    for _ in range(20):
        while mean_overlap() < target or coordination() < 4.0:
            utils.growParticles(1.002)
            O.dt = 0.2 * utils.PWaveTimeStep()
            O.run(200, True)
            steps += 200
            if steps > 2_000_000:
                break
        while utils.unbalancedForce() > tol and steps < 4_000_000:
            O.run(500, True)
            steps += 500
        if coordination() >= 4.0:
            break
    nc = sum(1 for i in O.interactions if i.isReal)
    with open(out, "w") as fh:
        json.dump({"n_particles": n, "wall_time_s": time.perf_counter() - t0, "steps": steps,
                   "mean_overlap_over_radius": mean_overlap(),
                   "unbalanced_force": utils.unbalancedForce(),
                   "real_interactions": nc, "mean_coordination": coordination()}, fh)


main()
