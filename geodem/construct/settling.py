"""Settling a deposited bed under gravity on the reference solver (docs/bed.md): first under
``bed.settle_gravity`` times gravity, then, the gravity brought down (:func:`_release`),
under gravity itself, until the stones' unbalanced force ratio falls below
``bed.rest_ratio`` (:func:`unbalanced_ratio`)."""
import math
import sys

import numpy as np

from ..errors import SceneError

#: Steps between two checks of the settling bed.
SETTLE_CHECK_STEPS = 2000


def unbalanced_ratio(force, mass, body, g):
    """Mean |resultant force| over mean weight of the stones (0 at rest).

    ``force`` (N, 3) are the particles' contact and bond forces; a stone's resultant
    adds its particles' weight ``m g``. Its bonds' forces cancel in it, so that the
    stones' stiff inner vibrations (a bond's 1e-11 m is a particle's weight) do not
    hide whether the stones rest on each other.
    """
    n = int(body.max()) + 1
    net = force + mass[:, None] * np.asarray(g, float)
    res = np.stack([np.bincount(body, weights=net[:, k], minlength=n) for k in range(3)], 1)
    weight = np.bincount(body, weights=mass, minlength=n) * float(np.linalg.norm(g))
    return float(np.linalg.norm(res, axis=1).mean() / weight.mean()) if weight.any() else 0.0


def settling_simulation(specimen, scene, side_walls):
    """The reference solver's Simulation of the deposited heap as :func:`settle` runs it:
    bonds held, the bed's contact law, the floor z = 0 and the container's ``side_walls``
    (``(name, point, normal)`` each, :func:`geodem.construct.bed.container_walls`), gravity
    ``g`` itself (:func:`settle` multiplies it). Returns (simulation, g, time step)."""
    from ..runtime import laws
    from ..solver.settings import Settings
    from ..solver.simulation import Simulation
    from ..solver.walls import PLANE, Wall, Walls
    bed, mat, sv = scene.bed, scene.material, scene.solver
    p = specimen.particles
    walls = Walls()
    walls.add(Wall("floor", PLANE, (0.0, 0.0, 0.0), (0.0, 0.0, 1.0), 1.0,
                   friction=bed.floor_friction))
    for name, point, normal in side_walls:
        walls.add(Wall(name, PLANE, point, normal, 1.0, friction=bed.wall_friction))
    g = (0.0, 0.0, -bed.gravity)
    b = specimen.bonds
    dt = laws.stable_timestep(p.radius, p.mass, mat.youngs_modulus, 1.0, b.i, b.j, b.stiffness,
                              sv.timestep_safety)
    settings = Settings(density=mat.density, youngs_modulus=mat.youngs_modulus,
                        friction=mat.friction, damping=sv.damping,
                        damping_coefficient=sv.damping_coefficient, timestep=dt,
                        skin=sv.skin, threads=sv.threads, break_check_interval=0,
                        virial=False, gravity=g, body_friction=bed.friction,
                        tangential_ratio=bed.tangential_ratio)
    sim = Simulation(p.pos, p.radius, settings, bonds=specimen.bonds, walls=walls,
                     bodies=p.body)
    return sim, g, dt


def settle(specimen, scene, side_walls, progress=False):
    """The deposited heap settled under gravity on the reference solver
    (:func:`settling_simulation`, ``side_walls`` as it takes them); returns (positions,
    what it took).

    Raises
    ------
    SceneError
        Where the heap is not at rest (``bed.rest_ratio``) within ``bed.settle_time``.
    """
    bed = scene.bed
    sim, g, dt = settling_simulation(specimen, scene, side_walls)
    budget = int(math.ceil(bed.settle_time / dt))
    ratio, steps = math.inf, []
    for factor in ([bed.settle_gravity] if bed.settle_gravity > 1.0 else []) + [1.0]:
        if factor == 1.0 and steps:
            _release(sim, g, bed.settle_gravity)
        ratio = _settle_phase(sim, g, factor, budget, bed.rest_ratio,
                              progress and f"x{factor:g} gravity")
        steps.append(int(sim.step) - sum(steps))
        if ratio >= bed.rest_ratio:
            raise SceneError("bed.settle_time", f"the bed is not at rest after {sim.time:.3g} s "
                             f"under {factor:g} x gravity (unbalanced force ratio {ratio:.3g} > "
                             f"bed.rest_ratio {bed.rest_ratio}): raise bed.settle_time or the "
                             "damping")
    return sim.pos.copy(), {"settle_steps": int(sim.step), "settle_time_s": float(sim.time),
                            "settle_gravity": float(bed.settle_gravity),
                            "settle_steps_by_phase": steps,
                            "unbalanced_force_ratio": ratio, "timestep_s": dt}


#: Steps over which a heap at rest under ``bed.settle_gravity`` is brought to gravity, and
#: the steps of each of its stages (a fall of 1000^(1/400) = 1.7 % each).
RELEASE_STEPS = 200_000
RELEASE_STAGE = 500


def _release(sim, g, factor):
    """Bring the gravity from ``factor g`` down to ``g`` geometrically over
    :data:`RELEASE_STEPS` steps. Coulomb's friction holds a heap whose every force falls in
    proportion, so only the contacts' elastic compression relaxes, if slowly against a
    stone's rocking on its contacts (~0.2 ms): released at once from 1000 g to g, a
    20-stone heap sprang up (unbalanced force ratio 50) and took longer to calm than it
    took to settle; by decades, each at rest, each decade took longer than the one before;
    in 25 stages of 24 % over 50 000 steps it still sprang up (ratio 12)."""
    chunks = RELEASE_STEPS // RELEASE_STAGE
    for k in range(1, chunks + 1):
        sim.gravity = tuple(float(factor) ** (1.0 - k / chunks) * x for x in g)
        sim.advance(RELEASE_STAGE)


def _settle_phase(sim, g, factor, budget, rest_ratio, label):
    """Step ``sim`` under ``factor`` times gravity ``g`` until the heap rests or its step
    count reaches ``budget``; return the last unbalanced force ratio, relative to the
    stones' weight under ``g`` itself.

    At rest means at rest on the scale of the heap under ``g``: the stones' mean unbalanced
    force below ``rest_ratio`` of their weight under ``g`` and their kinetic energy below
    1e-3 of their potential energy under ``g``, so ``factor`` times stricter than the same
    test under ``factor g``. What is still moving when gravity is brought down keeps its
    momentum: a 40-stone heap whose mean ratio was 0.8 % under 1000 g (the median 3e-7,
    one stone tipping over at 13 %) took that stone's motion, 10^2 of its weight under g,
    into the release, and a 20-stone heap released at 1.7 % under 1000 g stood at ratio
    12.7 under g and needed 0.08 s to calm.

    A multiple of gravity is a change of time scale alone while the contacts' overlaps stay
    far below the particles' size: every force (weights, contacts, Cundall's damping,
    Coulomb's friction) scales with it, so that the heap takes the same path sqrt(multiple)
    times faster. The phase at gravity itself then confirms the rest.
    """
    sim.gravity = tuple(factor * x for x in g)
    body = np.asarray(sim.state.particles.body)
    ratio = math.inf
    while sim.step < budget:
        sim.advance(SETTLE_CHECK_STEPS)
        ratio = factor * unbalanced_ratio(sim.force, sim.mass, body, sim.gravity)
        if label and sim.step % (25 * SETTLE_CHECK_STEPS) == 0:
            # stderr, as tqdm's bars: stdout is result.json alone under geodem run --json
            print(f"  settling ({label}): t = {sim.time:.4f} s, unbalanced force ratio "
                  f"{ratio:.3g} (of the weight under g)", file=sys.stderr, flush=True)
        if (ratio < rest_ratio
                and factor * sim.kinetic_energy() < 1e-3 * _potential(sim, g)):
            return ratio
    return ratio


def _potential(sim, g):
    """The heap's potential energy above its lowest particle (a scale of its motion)."""
    z = sim.pos[:, 2]
    return float((sim.mass * (z - z.min())).sum() * np.linalg.norm(g))
