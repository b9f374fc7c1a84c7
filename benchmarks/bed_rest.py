"""Does a stacked bed come to rest under gravity? (issue 33; docs/bed.md, "A bed deeper
than one layer").

Deposits the scene's bed (by default the example's stones stacked in a narrow, deep box:
several layers), settles it as ``geodem run`` does (``bed.settle_gravity`` times gravity
until at rest, then the gravity brought down), then steps it under gravity itself and
measures what the rest test reads and what it does not:

- the stones' unbalanced force ratio (mean |resultant| over mean weight,
  :func:`geodem.construct.settling.unbalanced_ratio`) and kinetic energy at each check;
- the stones' travel since the release (their centroids' largest and mean) and their
  creep: the speed of that travel from the first check on (after the release's jump);
- the contacts between stones (particle pairs of two stones that overlap), and how many
  of them slide (their tangential spring at Coulomb's ``mu F_n``);
- what a load case receives: the ratio of a fresh Simulation at the same positions and
  velocities with the tangential history carried over (the running one's) and without it
  (every engine's start from a settled bed's positions).

Prints one JSON object; with ``--out`` also writes it there.

    python benchmarks/bed_rest.py [--scene examples/ballast_bed.toml] [--set KEY=VALUE ...]
        [--window 300000] [--checks 6] [--out benchmarks/results/bed_rest.json]
"""
import argparse
import json
import math
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
#: The example's 8-stone bed lies in one layer; 16 stones in a 100 x 100 mm box stack.
STACKED = ["bed.stones=16", "bed.particles=150", "packing.n_particles=800",
           'bed.size=["100 mm","100 mm"]', "bed.fill_height=300 mm"]


def stacked_heap(scene):
    """The deposited heap of ``scene`` and the settling Simulation on it."""
    from geodem.construct.bed import container_walls, deposited_bed
    from geodem.construct.packing import pack
    from geodem.construct.settling import settling_simulation
    from geodem.construct.specimen import _STONE_STREAM, bond_specimen
    packing = pack(scene).specimen
    heap, _ = deposited_bed(scene, packing, bond_specimen, _STONE_STREAM)
    sim, g, dt = settling_simulation(heap, scene, container_walls(scene.bed)[0])
    return heap, sim, g, dt


def settle_as_run_does(sim, g, scene):
    """The 1000 g phase and the release of :func:`geodem.construct.settling.settle`; the
    1000 g phase's ratio (on the scale of g)."""
    from geodem.construct import settling as S
    bed = scene.bed
    budget = int(math.ceil(bed.settle_time / sim.dt))
    ratio = S._settle_phase(sim, g, bed.settle_gravity, budget, bed.rest_ratio, None)
    S._release(sim, g, bed.settle_gravity)
    sim.gravity = g
    return ratio


def centroids(sim, body):
    m = sim.mass
    c = np.stack([np.bincount(body, weights=m * sim.pos[:, k]) for k in range(3)], 1)
    return c / np.bincount(body, weights=m)[:, None]


def stone_contacts(sim, body, mu):
    """(contacts between stones, those sliding): list entries of two bodies that overlap,
    each counted once, and those whose tangential spring is at ``mu F_n``."""
    from geodem.runtime import laws
    nl = sim.state.neighbours
    pos, rad = sim.pos, sim.radius
    total = sliding = 0
    for i in range(sim.n):
        for q in range(nl.start[i], nl.start[i + 1]):
            j = int(nl.nbr[q])
            if j < i or body[i] == body[j]:
                continue
            delta = rad[i] + rad[j] - np.linalg.norm(pos[j] - pos[i])
            if delta > 0:
                total += 1
                fn = laws.contact_stiffness(sim.E, 0.5 * (rad[i] + rad[j])) * delta
                sliding += np.linalg.norm(nl.shear[q]) >= 0.999 * mu * fn
    return total, int(sliding)


def handed_off(sim, heap, scene, body, carried):
    """The unbalanced ratio of a fresh Simulation at ``sim``'s positions and velocities,
    with ``sim``'s tangential history (``carried``) or without it, after one step."""
    from geodem.construct.bed import container_walls
    from geodem.construct.settling import settling_simulation, unbalanced_ratio
    from geodem.solver import bodies
    fresh, g, _ = settling_simulation(heap, scene, container_walls(scene.bed)[0])
    fresh.pos[:] = sim.pos
    fresh.vel[:] = sim.vel
    fresh.gravity = g
    fresh.rebuild()
    if carried:
        old, new = sim.state.neighbours, fresh.state.neighbours
        bodies.carry_shear(old.start, old.nbr, old.shear, new.start, new.nbr, new.shear)
        fresh.walls.shear[...] = sim.walls.shear
    fresh.advance(1)
    return unbalanced_ratio(fresh.force, fresh.mass, body, fresh.gravity)


def study(scene, window, checks):
    from geodem.construct.settling import unbalanced_ratio
    t0 = time.perf_counter()
    heap, sim, g, dt = stacked_heap(scene)
    body = np.asarray(heap.particles.body)
    ratio_fast = settle_as_run_does(sim, g, scene)
    out = {"particles": int(sim.n), "stones": int(body.max()) + 1, "timestep_s": dt,
           "settle_gravity": scene.bed.settle_gravity,
           "ratio_at_rest_under_settle_gravity": ratio_fast,
           "steps_to_release_end": int(sim.step), "checks": []}
    c0 = centroids(sim, body)
    for k in range(checks):
        sim.advance(window // checks)
        now = centroids(sim, body)
        if k == 0:
            # the creep is timed from the first check: the release's own jump comes before
            c1, step1 = now, sim.step
        travel = np.linalg.norm(now - c0, axis=1)
        out["checks"].append({
            "step": int(sim.step),
            "unbalanced_ratio": unbalanced_ratio(sim.force, sim.mass, body, sim.gravity),
            "kinetic_energy_J": sim.kinetic_energy(),
            "max_centroid_travel_m": float(travel.max()),
            "mean_centroid_travel_m": float(travel.mean())})
    span = (sim.step - step1) * dt
    creep = np.linalg.norm(centroids(sim, body) - c1, axis=1)
    total, sliding = stone_contacts(sim, body, scene.bed.friction)
    out.update({
        "creep_window_s": span,
        "max_creep_speed_m_s": float(creep.max()) / span,
        "mean_creep_speed_m_s": float(creep.mean()) / span,
        "stone_contacts": total, "stone_contacts_per_stone": total / out["stones"],
        "stone_contacts_sliding": sliding,
        "fresh_ratio_history_carried": handed_off(sim, heap, scene, body, True),
        "fresh_ratio_no_history": handed_off(sim, heap, scene, body, False)})
    out["wall_s"] = time.perf_counter() - t0
    out["threads"] = scene.solver.threads
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--scene", default=str(ROOT / "examples" / "ballast_bed.toml"))
    ap.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                    help="scene overrides after the stacked bed's (default: "
                    + " ".join(STACKED) + ")")
    ap.add_argument("--window", type=int, default=300_000,
                    help="steps under gravity after the release")
    ap.add_argument("--checks", type=int, default=6)
    ap.add_argument("--out", type=Path)
    a = ap.parse_args(argv)
    from geodem.scene.schema import load_scene, parse_set
    scene = load_scene(a.scene, parse_set(STACKED + a.set))
    out = {"scene": str(a.scene), "set": STACKED + a.set, **study(scene, a.window, a.checks)}
    text = json.dumps(out, indent=1)
    print(text)
    if a.out:
        a.out.write_text(text + "\n")


if __name__ == "__main__":
    main()
