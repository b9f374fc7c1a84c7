"""Dense packings by inflation: Eq. 3 (standard) and Eq. 4 (coordination-controlled).

The particles start dilute on a randomly disturbed cubic lattice inside the
domain and grow, with dynamics (damped DEM), until a target mean overlap,
pressure or porosity; growth then stops and the packing relaxes until the
unbalanced force ratio falls below a tolerance. If the relaxed packing is not
jammed (most particles rattlers: a fast growth met the target in collisions),
growth resumes.

The growth rate is given normalised by the contact time of a mean particle,
``t_c = sqrt(m(r_mean) / k(r_mean)) = r_mean sqrt(8 rho / (3 E))``, so that a
scene's ``growth_rate`` means the same at any particle size and modulus.
"""
import csv
import math
import time
from dataclasses import dataclass

import numpy as np

from ..analysis.packing import packing_statistics
from ..errors import GeodemError
from ..geometry import domain_geometry, domain_volume, lattice_sites
from ..model import Particles, Specimen
from ..solver.measure import contact_pairs
from ..solver.simulation import Simulation
from .domain import domain_walls
from .sizes import relative_radii

# A relaxed packing in which more than half of the particles are rattlers is
# not jammed (jammed frictionless packings have a few per cent).
UNJAMMED_RATTLER_FRACTION = 0.5
# ... nor is one that lost 90 % of the target overlap or pressure on relaxing
# (small wall-dominated packings keep few rattlers while they unjam).
UNJAMMED_TARGET_FRACTION = 0.1

HISTORY_COLUMNS = [
    "step", "time_s", "phase", "mean_radius_m", "mean_pressure_Pa", "pressure_over_E",
    "mean_coordination", "mean_coordination_with_walls", "mean_coordination_interior",
    "rattler_fraction", "porosity", "mean_overlap_over_radius", "max_overlap_over_radius",
    "unbalanced_force_ratio", "kinetic_energy_J",
]


@dataclass
class PackingResult:
    """What :func:`pack` returns: the packed specimen and how it got there."""
    specimen: Specimen
    history: "object"           # pandas.DataFrame of HISTORY_COLUMNS
    radii_before: np.ndarray    # radii of the start lattice, scaled to the final mean
    statistics: dict
    wall_time_s: float
    coordination: np.ndarray    # particle-particle contacts of each particle at the end


def contact_time(radius, density, youngs_modulus):
    """sqrt(m/k) of a particle of ``radius`` with k = pi/2 E r."""
    return radius * math.sqrt(8.0 * density / (3.0 * youngs_modulus))


def initial_state(scene, rng):
    """Dilute disturbed lattice: (geometry, positions, radii)."""
    p = scene.packing
    geometry = domain_geometry(p.domain, p.size)
    rel = relative_radii(p.n_particles, p.distribution, p.half_width, p.radius_table, rng)
    sites, h = lattice_sites(geometry, p.n_particles)
    chosen = np.sort(rng.choice(len(sites), p.n_particles, replace=False))
    sites = sites[chosen]
    vol = domain_volume(geometry)
    r0 = (p.start_fraction * vol / (p.n_particles * 4.0 / 3.0 * np.pi * np.mean(rel ** 3))) ** (1 / 3)
    # every sphere must fit in its own cell so that the start has no overlap
    r0 = min(r0, 0.49 * h / rel.max())
    radius = rel * r0
    slack = (0.5 * h - radius)[:, None]
    pos = sites + slack * (2.0 * rng.random((p.n_particles, 3)) - 1.0)
    return geometry, pos, radius


def _statistics(sim, geometry):
    pi, pj = contact_pairs(sim.pos, sim.radius, sim.nstart, sim.nbr, sim.nbond, sim.intact)
    return packing_statistics(sim.pos, sim.radius, geometry, sim.E, pairs=(pi, pj),
                              wall_counts=sim.wall_contacts.astype(np.int64))


def pack(scene, progress=True, history_path=None):
    """Build a dense packing from ``scene.packing``.

    Parameters
    ----------
    scene : geodem.scene.Scene
    progress : bool
        Show a progress bar.
    history_path : path, optional
        CSV appended row by row while the packing grows (kept if interrupted).

    Returns
    -------
    PackingResult

    Raises
    ------
    GeodemError
        If the target or rest is not reached within ``max_steps``.
    UnstableRun
        If the integration blows up.
    """
    t_start = time.perf_counter()
    p, s, mat = scene.packing, scene.solver, scene.material
    rng = np.random.default_rng(scene.run.seed)
    geometry, pos, radius = initial_state(scene, rng)
    radii_start = radius.copy()
    walls = domain_walls(geometry, p.wall_stiffness)
    sim = Simulation(pos, radius, mat.density, mat.youngs_modulus, walls=walls,
                     friction=mat.friction, damping=s.damping, local_damping=s.local_damping,
                     viscous_damping=s.viscous_damping, timestep_safety=s.timestep_safety,
                     skin=s.skin, check_interval=s.check_interval, max_overlap=s.max_overlap,
                     threads=s.threads)
    sim.c_hat = p.c_hat if p.growth == "coordination" else np.inf
    sim.count_wall_contacts = p.count_wall_contacts
    vol = domain_volume(geometry)

    rows = []
    writer = None
    fh = open(history_path, "w", newline="") if history_path else None
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=p.max_steps, unit="step", desc=f"pack {scene.run.name}", leave=False)
    phase = "grow"
    relaxed = False
    try:
        while sim.step < p.max_steps:
            rmean = float(sim.radius.mean())
            if phase == "grow":
                sim.growth_rate = p.growth_rate / contact_time(rmean, mat.density,
                                                               mat.youngs_modulus)
            else:
                sim.growth_rate = 0.0
            sim.dt = s.timestep_safety * sim.critical_timestep()
            sim.advance(p.record_interval)
            if bar is not None:
                bar.update(p.record_interval)
            cs = sim.contact_stats()
            st = _statistics(sim, geometry)
            ubf = float(np.linalg.norm(sim.force, axis=1).mean() / cs["mean_contact_force"]) \
                if cs["mean_contact_force"] > 0 else float("inf")
            row = {
                "step": sim.step, "time_s": sim.time, "phase": phase,
                "mean_radius_m": float(sim.radius.mean()),
                "mean_pressure_Pa": sim.mean_pressure(vol),
                "pressure_over_E": sim.mean_pressure(vol) / mat.youngs_modulus,
                "unbalanced_force_ratio": ubf, "kinetic_energy_J": sim.kinetic_energy(),
            }
            for key in HISTORY_COLUMNS:
                if key not in row:
                    row[key] = st[key]
            rows.append(row)
            if fh is not None:
                if writer is None:
                    writer = csv.DictWriter(fh, fieldnames=HISTORY_COLUMNS)
                    writer.writeheader()
                writer.writerow(row)
                fh.flush()
            if bar is not None:
                bar.set_postfix(phase=phase, c=f"{st['mean_coordination_interior']:.2f}",
                                ov=f"{cs['mean_overlap_over_radius']:.1e}")
            if phase == "grow" and _target_reached(p, cs, row):
                phase = "relax"
            elif phase == "relax":
                if st["rattler_fraction"] > UNJAMMED_RATTLER_FRACTION or \
                        _target_measure(p, cs, row) < UNJAMMED_TARGET_FRACTION:
                    # Fast growth can reach the target in collisions before
                    # the packing jams; relaxed, it would be a gas. Grow on
                    # until the target holds in a jammed packing.
                    phase = "grow"
                elif ubf < p.relax_tolerance:
                    relaxed = True
                    break
    finally:
        if fh is not None:
            fh.close()
        if bar is not None:
            bar.close()
    if not relaxed:
        what = "reach the growth target" if phase == "grow" else "relax to rest"
        raise GeodemError(f"packing.max_steps: the packing did not {what} within "
                          f"{p.max_steps} steps; raise max_steps or growth_rate")
    import pandas as pd
    history = pd.DataFrame(rows, columns=HISTORY_COLUMNS)
    stats = _statistics(sim, geometry)
    coordination = stats.pop("coordination_per_particle")
    stats["mean_pressure_Pa"] = sim.mean_pressure(vol)
    info = {
        "kind": "packing", "scene": scene.run.name, "seed": scene.run.seed,
        "growth": p.growth, "c_hat": p.c_hat if p.growth == "coordination" else None,
        "youngs_modulus_Pa": mat.youngs_modulus, "wall_stiffness": p.wall_stiffness,
        "steps": int(sim.step), "statistics": stats,
    }
    specimen = Specimen(Particles(sim.pos.copy(), sim.radius.copy(), mat.density),
                        geometry=geometry, info=info)
    scale = sim.radius.mean() / radii_start.mean()
    return PackingResult(specimen, history, radii_start * scale, stats,
                         time.perf_counter() - t_start, coordination)


def _target_measure(p, cs, row):
    """The stop criterion's measure as a fraction of its target (1 = reached)."""
    if p.stop == "overlap":
        return cs["mean_overlap_over_radius"] / p.target_overlap
    if p.stop == "pressure":
        return row["mean_pressure_Pa"] / p.target_pressure
    return (1.0 - row["porosity"]) / (1.0 - p.target_porosity)


def _target_reached(p, cs, row):
    return _target_measure(p, cs, row) >= 1.0
