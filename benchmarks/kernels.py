"""Throughput of the reference solver's kernels: particle-steps per second.

Measures the contact-force kernel, the integrator and a whole step (forces,
walls, integration, neighbour upkeep) on a dense frictionless configuration
(a disturbed cubic lattice with 1 % overlaps), at 10^4 and 10^5 particles, on
one and on two threads. Prints JSON.

    python benchmarks/kernels.py [--sizes 10000 100000] [--steps 50]
"""
import argparse
import json
import time

import numba
import numpy as np

from geodem.solver import gather, integrate
from geodem.solver.simulation import Simulation
from geodem.solver.settings import Settings
from geodem.solver.twins import one_thread
from geodem.solver.walls import box_walls


def dense_system(n, seed=0):
    m = int(round(n ** (1 / 3)))
    h = 1e-3
    g = np.stack(np.meshgrid(*[np.arange(m)] * 3, indexing="ij"), -1).reshape(-1, 3) * h + h / 2
    rng = np.random.default_rng(seed)
    pos = g + rng.normal(0, 0.01 * h, g.shape)
    rad = 0.505 * h * (1 + 0.1 * (rng.random(len(g)) - 0.5))
    walls = box_walls([0, 0, 0], [m * h] * 3, 0.1)
    return Simulation(pos, rad, Settings(density=2650, youngs_modulus=1e10, damping="local"), walls=walls)


def timeit(fn, reps):
    fn()
    t = time.perf_counter()
    for _ in range(reps):
        fn()
    return (time.perf_counter() - t) / reps


def measure(n, steps, threads):
    numba.set_num_threads(threads)
    sim = dense_system(n)
    sim.advance(2)
    st, law = sim.state, sim.law()

    def contact():
        gather.particle_forces(st.particles, st.bonds, st.neighbours, law, st.stats, True,
                               one_thread())

    def integ():
        # zero forces and a zero step: the same work every call, nothing moves
        still = st.particles._replace(force=sim.force * 0.0)
        integrate.leapfrog(still, st.neighbours, law, 0.0, one_thread())

    t_c = timeit(contact, steps)
    t_i = timeit(integ, steps)
    t0 = time.perf_counter()
    sim.advance(steps)
    t_s = (time.perf_counter() - t0) / steps
    return {"n_particles": len(sim.radius), "threads": threads,
            "contacts_per_particle": float(sim.contacts.mean()),
            "contact_kernel_particle_steps_per_s": len(sim.radius) / t_c,
            "integration_particle_steps_per_s": len(sim.radius) / t_i,
            "full_step_particle_steps_per_s": len(sim.radius) / t_s}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--threads", type=int, nargs="+", default=[1, 2])
    args = ap.parse_args()
    out = [measure(n, args.steps, t) for n in args.sizes for t in args.threads
           if t <= numba.config.NUMBA_NUM_THREADS]
    print(json.dumps({"benchmark": "kernels", "results": out}, indent=2))


if __name__ == "__main__":
    main()
