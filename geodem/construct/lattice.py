"""Bonded FCC lattice specimens: rigid (bond coordination ~12), built in milliseconds.

For engine tests and benchmarks, where the time should go into the engines
and the specimen must be exactly reproducible at any size; not a model of
rock (use :mod:`geodem.construct.specimen` for that).
"""
import numpy as np

from ..geometry.box import Box
from ..geometry.cylinder import Disc
from ..specimen import Particles, Specimen
from .bonding import make_bonds

E = 3.5e11
R_MT, R_MC = 845e6, 2600e6


def lattice_specimen(cells=(4, 4, 4), r=1e-3, jitter=0.005, seed=1, rest_length="IL0",
                     cluster_every=0, overlap=0.002):
    """A perturbed FCC prism with bonds between touching neighbours.

    Neighbours overlap by ``overlap`` of a diameter (as in a packing at
    p/E ~ 1e-3, so that a broken bond's contact force stays below its
    strength); ``jitter`` is the relative spread of radii. With
    ``cluster_every = k`` the four particles of every k-th unit cell form a
    cluster.
    """
    rng = np.random.default_rng(seed)
    a = 2.0 * np.sqrt(2.0) * r * (1.0 - overlap)
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    nx, ny, nz = cells
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                 -1).reshape(-1, 3)
    pos = ((g[:, None, :] + base[None]) * a).reshape(-1, 3) + 0.5 * r
    pos += rng.normal(0, jitter * 0.1 * r, pos.shape)
    radius = r * (1.0 + rng.uniform(-jitter, jitter, len(pos)))
    cluster = np.full(len(pos), -1, np.int32)
    if cluster_every:
        cell = np.arange(len(pos)) // 4
        sel = cell % cluster_every == 0
        cluster[sel] = cell[sel]
    bonds = make_bonds(pos, radius, E, R_MT, R_MC, rest_length=rest_length, cluster=cluster,
                       tolerance=0.02)
    lo = (pos - radius[:, None]).min(axis=0)
    hi = (pos + radius[:, None]).max(axis=0)
    geometry = Box(lower_corner=lo, size=hi - lo)
    return Specimen(Particles(pos, radius, 2650.0, cluster), bonds, geometry,
                    {"rest_length": rest_length})


def disc_specimen(cells=(3, 9, 9), r=1e-3, jitter=0.005, seed=2, cluster_every=0):
    """A lattice disc, axis x, loaded along z (the Brazilian test's layout)."""
    full = lattice_specimen(cells, r, jitter, seed, cluster_every=cluster_every)
    p = full.particles
    lo = np.array(full.geometry.lower_corner)
    size = np.array(full.geometry.size)
    c = lo + 0.5 * size
    R = 0.5 * min(size[1], size[2])
    keep = (p.pos[:, 1] - c[1]) ** 2 + (p.pos[:, 2] - c[2]) ** 2 < (R - r) ** 2
    idx = np.nonzero(keep)[0]
    m = np.full(len(p), -1)
    m[idx] = np.arange(len(idx))
    sel = keep[full.bonds.i] & keep[full.bonds.j]
    bonds = full.bonds.subset(sel, particle_map=m)
    pos = p.pos[idx] - c  # origin at the disc centre, as shapes.to_disc
    parts = Particles(pos, p.radius[idx], p.density, p.cluster[idx])
    geometry = Disc(centre=(0.0, 0.0, 0.0), diameter=2 * R, thickness=float(size[0]), axis=0,
                    load_axis=2)
    return Specimen(parts, bonds, geometry, {"rest_length": "IL0"})
