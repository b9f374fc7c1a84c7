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

from .statistics import packing_statistics
from ..errors import GeodemError, SceneError
from ..geometry.domain import domain_geometry, lattice_sites
from ..specimen import Particles, Specimen
from ..scene.fields import section_to_dict
from ..solver.measure import unbalanced_force_ratio, unbonded_pairs
from ..solver.integrate import grow
from ..solver.settings import Settings
from ..solver.simulation import Simulation
from .domain import domain_walls
from .sizes import relative_radii

# A relaxed packing in which more than half of the particles are rattlers is
# not jammed (jammed frictionless packings have a few per cent).
UNJAMMED_RATTLER_FRACTION = 0.5
# ... nor is one that lost 90 % of the target overlap or pressure on relaxing
# (small wall-dominated packings keep few rattlers while they unjam).
UNJAMMED_TARGET_FRACTION = 0.1

MIN_CONTACTS_TO_STOP = 4.0
# A relaxing packing short of its target takes its next quasi-static
# increment once it has roughly settled (ratio below this many tolerances),
# not only at full rest: near jamming, rest is approached slowly.
SETTLED_TOLERANCES = 10.0
# Steps between checks of a relaxing packing (rest, target): cheap, so more
# often than history rows, which measure coordination and rattlers.
RELAX_CHECK_STEPS = 200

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
    vol = geometry.volume()
    r0 = (p.start_fraction * vol / (p.n_particles * 4.0 / 3.0 * np.pi * np.mean(rel ** 3))) ** (1 / 3)
    # every sphere must fit in its own cell so that the start has no overlap
    r0 = min(r0, 0.49 * h / rel.max())
    radius = rel * r0
    slack = (0.5 * h - radius)[:, None]
    pos = sites + slack * (2.0 * rng.random((p.n_particles, 3)) - 1.0)
    return geometry, pos, radius


def _statistics(sim, geometry):
    pi, pj = unbonded_pairs(sim.pos, sim.radius, sim.nstart, sim.nbr, sim.bi, sim.bj, sim.intact)
    return packing_statistics(sim.pos, sim.radius, geometry, sim.E, pairs=(pi, pj),
                              wall_counts=sim.wall_contacts.astype(np.int64))


def pack(scene, progress=True, history_path=None):
    """Build a dense packing from ``scene.packing``.

    Parameters
    ----------
    scene : geodem.scene.schema.Scene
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
    p = scene.packing
    rng = np.random.default_rng(scene.run.seed)
    geometry, pos, radius = initial_state(scene, rng)
    radii_start = radius.copy()
    sim = _packing_simulation(scene, geometry, pos, radius)
    vol = geometry.volume()
    history = _History(history_path, geometry, vol, scene.material.youngs_modulus)
    bar = None
    if progress:
        from tqdm import tqdm
        bar = tqdm(total=p.max_steps, unit="step", desc=f"pack {scene.run.name}", leave=False,
                   disable=None)  # None: off when stderr is no terminal
    try:
        relaxed, phase, n_increments = _inflate_and_relax(scene, sim, vol, history, bar)
    finally:
        history.close()
        if bar is not None:
            bar.close()
    if not relaxed:
        what = "reach the growth target" if phase == "grow" else "relax to rest"
        raise GeodemError(f"packing.max_steps: the packing did not {what} within "
                          f"{p.max_steps} steps; raise max_steps or growth_rate")
    result = _result(scene, sim, geometry, history, radii_start, n_increments, t_start)
    why = overshoot(result.specimen, result.statistics, p)
    if why:
        raise GeodemError(f"packing: {why}; the packing is refused (a specimen made from it "
                          "would be stiffer and stronger than its bonds allow): lower "
                          "packing.growth_rate, or narrow the radius distribution")
    missed = missed_porosity(result.statistics["porosity"], p)
    if missed:
        raise GeodemError(missed)
    return result


#: How far (absolute) a packing at rest may end from its target porosity.
POROSITY_TOLERANCE = 0.01


def missed_porosity(porosity, p):
    """Why a packing stopped by porosity is not the one asked for (else None): a target
    looser than a packing can be at rest ends where the relaxed packing jams (0.6 asked,
    0.4375 built without a word)."""
    if p.stop != "porosity" or abs(porosity - p.target_porosity) <= POROSITY_TOLERANCE:
        return None
    return (f"packing.target_porosity: asked {p.target_porosity:g}, the packing at rest has "
            f"{porosity:.4f} (a packing at rest of these radii is held no looser than where its "
            "spheres jam). Ask for a "
            f"porosity below about {porosity + POROSITY_TOLERANCE:.2f}, or stop by overlap "
            "or pressure")


#: A relaxed packing whose mean overlap exceeds its target this many times has
#: overshot it (growth_rate = 1 reached 6-7 times the target, with particle
#: centres pushed through the walls); the packings of the examples end within
#: 5 % of it, below.
OVERSHOOT_FACTOR = 3.0


def overshoot(specimen, stats, packing):
    """Why a relaxed packing is not one (a message), or None.

    Inflation must not overshoot its target: no particle centre outside the
    domain (an overlap of a whole radius with a wall), and, with the overlap
    target, a mean overlap within :data:`OVERSHOOT_FACTOR` of it.
    """
    p = specimen.particles
    outside = int(np.count_nonzero(~specimen.geometry.contains(p.pos)))
    if outside:
        return (f"{outside} of {len(p)} particle centres ended outside the domain (pushed "
                "through its walls while growing)")
    if packing.stop == "overlap":
        got = stats["mean_overlap_over_radius"]
        if got > OVERSHOOT_FACTOR * packing.target_overlap:
            return (f"the mean overlap {got:.3g} of the mean radius is "
                    f"{got / packing.target_overlap:.1f} times packing.target_overlap "
                    f"{packing.target_overlap:g} (the growth overshot it)")
    return None


def _packing_simulation(scene, geometry, pos, radius):
    """The Simulation that inflates the start lattice: walls of the domain, Eq. 3 or 4."""
    p, s, mat = scene.packing, scene.solver, scene.material
    if p.relax_method == "fire" and mat.friction > 0:
        raise SceneError("packing.relax_method", "'fire' relaxes frictionless packings only; "
                         f"material.friction is {mat.friction}: use 'damped'")
    settings = Settings(density=mat.density, youngs_modulus=mat.youngs_modulus,
                        friction=mat.friction, damping=s.damping,
                        damping_coefficient=s.damping_coefficient,
                        timestep_safety=s.timestep_safety, skin=s.skin,
                        check_interval=s.check_interval, max_overlap=s.max_overlap,
                        threads=s.threads)
    sim = Simulation(pos, radius, settings, walls=domain_walls(geometry, p.wall_stiffness))
    sim.c_hat = p.c_hat if p.growth == "coordination" else np.inf
    sim.count_wall_contacts = p.count_wall_contacts
    return sim


def _inflate_and_relax(scene, sim, vol, history, bar):
    """Grow, then relax (growing again if the packing unjams) until at rest at the target.

    Returns (relaxed, the phase it ended in, quasi-static increments taken).
    """
    p, s, mat = scene.packing, scene.solver, scene.material
    phase = "grow"
    next_record = p.record_interval
    n_increments = 0
    # Measured at the end of each chunk; nothing moves before the next one
    # (an increment grows the radii, but only while relaxing, where the
    # chunk does not depend on them).
    cs, measures = sim.contact_stats(), _measures(sim, vol)
    while sim.step < p.max_steps:
        if phase == "grow":
            rmean = float(sim.radius.mean())
            sim.growth_rate = p.growth_rate / contact_time(rmean, mat.density,
                                                           mat.youngs_modulus)
            sim.dt = s.timestep_safety * sim.critical_timestep()
            n = _growth_chunk(p, sim, cs, measures, next_record - sim.step)
        else:
            sim.growth_rate = 0.0
            n = min(RELAX_CHECK_STEPS, next_record - sim.step)
        sim.advance(n)
        if bar is not None:
            bar.update(n)
        cs = sim.contact_stats()
        measures = _measures(sim, vol)
        ubf = unbalanced_force_ratio(sim.force, sim.group, cs["mean_contact_force"])
        # A fast growth meets an overlap target in collisions of a gas;
        # only a packing that holds together (four contacts a particle,
        # walls included) has reached it.
        switch = phase == "grow" and _target_reached(p, cs, measures) and \
            float(np.mean(sim.contacts + sim.wall_contacts)) >= MIN_CONTACTS_TO_STOP
        st = None
        if sim.step >= next_record or switch:
            next_record = sim.step + p.record_interval
            st = history.record(sim, phase, cs, ubf)
            if bar is not None:
                bar.set_postfix(phase=phase, c=f"{st['mean_coordination_interior']:.2f}",
                                ov=f"{cs['mean_overlap_over_radius']:.1e}")
        if switch:
            phase = "relax"
            _start_relaxing(p, sim)
        elif phase == "relax":
            verdict = _relax_verdict(p, sim, cs, measures, ubf, st)
            if verdict == "unjammed":
                phase = "grow"
                sim.stop_fire()
            elif verdict == "increment":
                _increment(p, sim, cs, measures)
                n_increments += 1
                _start_relaxing(p, sim)
            elif verdict == "rest":
                if st is None:
                    history.record(sim, phase, cs, ubf)
                return True, phase, n_increments
    return False, phase, n_increments


def _relax_verdict(p, sim, cs, measures, ubf, st):
    """What a relaxing packing does next: "unjammed", "increment", "rest" or None (go on).

    ``st`` is the history row just taken (None between rows): only a row
    measures rattlers; the target is measured at every check, so a packing
    that relaxes into a gas grows again within a check, not a row, later.
    """
    if _target_measure(p, cs, measures) < UNJAMMED_TARGET_FRACTION or \
            (st is not None and st["rattler_fraction"] > UNJAMMED_RATTLER_FRACTION):
        # Fast growth can reach the target in collisions before the packing
        # jams; relaxed, it would be a gas. Grow on until the target holds
        # in a jammed packing.
        return "unjammed"
    short = 1.0 - _target_measure(p, cs, measures)
    if p.target_at_rest and short > p.target_tolerance:
        if ubf < SETTLED_TOLERANCES * p.relax_tolerance:
            return "increment"
        return None
    return "rest" if ubf < p.relax_tolerance else None


def _result(scene, sim, geometry, history, radii_start, n_increments, t_start):
    """The PackingResult of a relaxed Simulation (its wall time counted from ``t_start``)."""
    import pandas as pd
    p, mat = scene.packing, scene.material
    rows = pd.DataFrame(history.rows, columns=HISTORY_COLUMNS)
    stats = _statistics(sim, geometry)
    coordination = stats.pop("coordination_per_particle")
    info = {
        "kind": "packing", "scene": scene.run.name, "seed": scene.run.seed,
        "growth": p.growth, "c_hat": p.c_hat if p.growth == "coordination" else None,
        "youngs_modulus_Pa": mat.youngs_modulus, "wall_stiffness": p.wall_stiffness,
        "steps": int(sim.step), "quasi_static_increments": n_increments, "statistics": stats,
        "scene_sections": {name: section_to_dict(getattr(scene, name))
                           for name in ("run", "material", "solver", "packing")},
    }
    specimen = Specimen(Particles(sim.pos.copy(), sim.radius.copy(), mat.density),
                        geometry=geometry, info=info)
    scale = sim.radius.mean() / radii_start.mean()
    return PackingResult(specimen, rows, radii_start * scale, stats,
                         time.perf_counter() - t_start, coordination)


class _History:
    """History rows of a packing, appended to a CSV as they come (kept if interrupted)."""

    def __init__(self, path, geometry, volume, youngs_modulus):
        self.rows = []
        self.geometry, self.volume, self.E = geometry, volume, youngs_modulus
        self._fh = open(path, "w", newline="") if path else None
        self._writer = None

    def record(self, sim, phase, cs, ubf):
        """Measure, append and write one row; return the packing statistics."""
        st = _statistics(sim, self.geometry)
        pressure = sim.mean_pressure(self.volume)
        row = {
            "step": sim.step, "time_s": sim.time, "phase": phase,
            "mean_radius_m": float(sim.radius.mean()), "mean_pressure_Pa": pressure,
            "pressure_over_E": pressure / self.E, "unbalanced_force_ratio": ubf,
            "kinetic_energy_J": sim.kinetic_energy(),
        }
        for key in HISTORY_COLUMNS:
            if key not in row:
                row[key] = st[key]
        self.rows.append(row)
        if self._fh is not None:
            if self._writer is None:
                self._writer = csv.DictWriter(self._fh, fieldnames=HISTORY_COLUMNS)
                self._writer.writeheader()
            self._writer.writerow(row)
            self._fh.flush()
        return st

    def close(self):
        if self._fh is not None:
            self._fh.close()


def _measures(sim, vol):
    """The stop criteria's measures that are cheap to take between records."""
    r = sim.radius
    # r * r * r, not r ** 3: numpy's float power took 2 ms at 1e5 particles
    solid = (4.0 / 3.0) * np.pi * float(np.sum(r * r * r))
    return {"mean_pressure_Pa": sim.mean_pressure(vol), "porosity": 1.0 - solid / vol}


def _start_relaxing(p, sim):
    """Start (or restart, after an increment) the relaxation the scene asks for."""
    if p.relax_method == "fire":
        sim.start_fire()


def _growth_chunk(p, sim, cs, measures, until_record):
    """Steps to grow before the stop criterion is checked again.

    The radii grow by ``rate dt`` per step; a mean overlap rises by about
    twice that once the packing is jammed. Checking only at record rows let a
    fast growth overshoot the target several times over, so the check comes
    when a quarter of what is left to the target may have been used up.
    """
    per_step = sim.growth_rate * sim.dt
    if per_step <= 0.0:
        return until_record
    if p.stop == "overlap":
        room = 0.5 * max(p.target_overlap - cs["mean_overlap_over_radius"], 0.0)
    elif p.stop == "porosity":
        # the solid fraction grows by three radius increments
        room = abs(measures["porosity"] - p.target_porosity) / 3.0
    else:
        # The pressure follows the overlap; before the packing carries a
        # twentieth of the target there is no overlap to scale from.
        m = measures["mean_pressure_Pa"] / p.target_pressure
        room = 0.5 * cs["mean_overlap_over_radius"] * (1.0 / m - 1.0) if m > 0.05 else 1e-3
        room = max(room, 0.0)
    n = int(0.25 * room / per_step)
    return max(1, min(n, until_record))


def _increment(p, sim, cs, measures):
    """One quasi-static growth increment of a relaxed packing towards its target.

    Eq. 4 (or 3) integrated over one large step with the contacts held: each
    radius grows by ``g (1 - c_n / c_hat)`` scaled so that the mean relative
    growth is ``g``: the overlap still missing (see below) or, for a porosity
    target, the radius ratio that closes the gap. Particles never shrink.
    """
    m = _target_measure(p, cs, measures)
    if p.stop == "porosity":
        g = m ** (-1.0 / 3.0) - 1.0
    else:
        # The pressure grows in proportion to the mean overlap. A contact's
        # overlap grows by two radius increments if nothing moves; relaxing
        # takes part back, and the packing may still be settling: growing
        # the radii by the missing overlap itself undershoots a little and
        # never overshoots by more than the shortfall.
        g = cs["mean_overlap_over_radius"] * (1.0 / max(m, 1e-12) - 1.0)
    c = sim.contacts + (sim.wall_contacts if p.count_wall_contacts else 0)
    weight = np.maximum(1.0 - c / sim.c_hat, 0.0)
    if weight.mean() <= 0.0:
        raise GeodemError(f"packing.c_hat: every particle has {sim.c_hat:g} or more contacts; "
                          "Eq. 4 cannot grow the packing to its target")
    grow(sim.radius, sim.mass, sim.inv_mass, sim.density, sim.contacts, sim.wall_contacts,
         p.count_wall_contacts, g / weight.mean(), sim.c_hat, 1.0, sim.radius_ref)
    sim.dt = sim.safety * sim.critical_timestep()


def _target_measure(p, cs, measures):
    """The stop criterion's measure as a fraction of its target (1 = reached)."""
    if p.stop == "overlap":
        return cs["mean_overlap_over_radius"] / p.target_overlap
    if p.stop == "pressure":
        return measures["mean_pressure_Pa"] / p.target_pressure
    return (1.0 - measures["porosity"]) / (1.0 - p.target_porosity)


def _target_reached(p, cs, measures):
    return _target_measure(p, cs, measures) >= 1.0
