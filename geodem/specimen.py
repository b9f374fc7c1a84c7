"""Particles, bonds and specimens as structure-of-arrays, with lossless npz I/O.

These are the plain data that every stage hands to the next: a packing is a
:class:`Specimen` without bonds; the rock model adds bonds and clusters; the
engines read a specimen and never change it.
"""
import json
from dataclasses import dataclass, field

import numpy as np

from .geometry.base import Geometry
from .geometry.legacy import from_legacy_dict
from .geometry.shapes import geometry_from_dict
from .runtime.laws import sphere_mass

#: 3: ``body`` (the stone of each particle of a bed); 2: ``geometry`` is
#: ``Geometry.to_dict``; 1: the old shape-keyed dict (read by
#: :func:`geodem.geometry.from_legacy_dict`). Files before 3 read with no bodies.
FORMAT_VERSION = 3
#: Arrays every specimen file holds (besides ``format_version``).
SPECIMEN_KEYS = ("pos", "radius", "density", "cluster", "bond_i", "bond_j", "bond_rest_length",
                 "bond_stiffness", "bond_f_tension", "bond_f_compression", "bond_breakable",
                 "geometry", "info")


@dataclass
class Particles:
    """Spheres as arrays.

    Attributes
    ----------
    pos : (N, 3) float64
        Centre positions [m].
    radius : (N,) float64
        Radii [m].
    density : float
        Density [kg/m^3]; masses follow from it.
    cluster : (N,) int32
        Cluster id, -1 for a particle outside every cluster.
    body : (N,) int32
        The body (a stone of a bed) each particle belongs to, -1 for none. Particles of
        two bodies meet by the bodies' contact law (inter-stone friction).
    """
    pos: np.ndarray
    radius: np.ndarray
    density: float
    cluster: np.ndarray = None
    body: np.ndarray = None

    def __post_init__(self):
        self.pos = np.ascontiguousarray(self.pos, dtype=np.float64).reshape(-1, 3)
        self.radius = np.ascontiguousarray(self.radius, dtype=np.float64).ravel()
        if self.cluster is None:
            self.cluster = np.full(len(self.radius), -1, dtype=np.int32)
        self.cluster = np.ascontiguousarray(self.cluster, dtype=np.int32)
        if self.body is None:
            self.body = np.full(len(self.radius), -1, dtype=np.int32)
        self.body = np.ascontiguousarray(self.body, dtype=np.int32)
        if not (len(self.pos) == len(self.radius) == len(self.cluster) == len(self.body)):
            raise ValueError("Particles: pos, radius, cluster and body differ in length")

    def __len__(self):
        return len(self.radius)

    @property
    def mass(self):
        return sphere_mass(self.density, self.radius)

    def subset(self, index):
        """The particles selected by a boolean mask or index array."""
        return Particles(self.pos[index].copy(), self.radius[index].copy(), self.density,
                         self.cluster[index].copy(), self.body[index].copy())

    @property
    def n_bodies(self):
        """How many bodies (stones) the particles make (0: none)."""
        return int(len(np.unique(self.body[self.body >= 0])))


@dataclass
class Bonds:
    """Normal-only breakable springs between particle pairs (i < j).

    Attributes
    ----------
    i, j : (M,) int32
        The bonded particles.
    rest_length : (M,) float64
        L of Eq. 5 [m].
    stiffness : (M,) float64
        k of Eq. 2 (times the cluster factor for cluster bonds) [N/m].
    f_tension, f_compression : (M,) float64
        Undamaged breaking forces of Eq. 6 [N].
    breakable : (M,) bool
        False for the unbreakable bonds inside a cluster.
    """
    i: np.ndarray
    j: np.ndarray
    rest_length: np.ndarray
    stiffness: np.ndarray
    f_tension: np.ndarray
    f_compression: np.ndarray
    breakable: np.ndarray

    def __post_init__(self):
        self.i = np.ascontiguousarray(self.i, dtype=np.int32)
        self.j = np.ascontiguousarray(self.j, dtype=np.int32)
        for name in ("rest_length", "stiffness", "f_tension", "f_compression"):
            setattr(self, name, np.ascontiguousarray(getattr(self, name), dtype=np.float64))
        self.breakable = np.ascontiguousarray(self.breakable, dtype=bool)
        n = len(self.i)
        for name in ("j", "rest_length", "stiffness", "f_tension", "f_compression", "breakable"):
            if len(getattr(self, name)) != n:
                raise ValueError(f"Bonds: {name} has length {len(getattr(self, name))}, not {n}")

    def __len__(self):
        return len(self.i)

    @classmethod
    def empty(cls):
        z = np.zeros(0)
        return cls(np.zeros(0, np.int32), np.zeros(0, np.int32), z, z, z, z, np.zeros(0, bool))

    def subset(self, index, particle_map=None):
        """Selected bonds, optionally renumbering particles with ``particle_map``."""
        i, j = self.i[index], self.j[index]
        if particle_map is not None:
            i, j = particle_map[i], particle_map[j]
        return Bonds(i, j, self.rest_length[index], self.stiffness[index],
                     self.f_tension[index], self.f_compression[index], self.breakable[index])

    def coordination(self, n_particles):
        """Number of bonds of each particle."""
        return np.bincount(self.i, minlength=n_particles) + np.bincount(self.j, minlength=n_particles)


@dataclass
class Specimen:
    """Particles, their bonds and the geometry the load case needs.

    ``geometry`` is a :class:`geodem.geometry.Geometry`: the packing domain
    of a packing, the specimen's shape (box, cylinder, disc, polyhedron) of a
    bonded specimen; it is required (the default None is refused).
    ``info`` holds free-form provenance (scene name, seed, packing statistics).
    """
    particles: Particles
    bonds: Bonds = field(default_factory=Bonds.empty)
    geometry: Geometry = None
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        if not isinstance(self.geometry, Geometry):
            raise TypeError("Specimen.geometry must be a geodem.geometry shape (Box, "
                            f"Cylinder, Disc, ConvexPolyhedron), got {self.geometry!r}")

    def fingerprint(self):
        """SHA-1 of what the engines read: particles, bonds and geometry, not ``info``.

        Two specimens with the same fingerprint are the same specimen, however
        they were made (built from a scene, or read through ``specimen.source``).
        """
        import hashlib
        p, b = self.particles, self.bonds
        h = hashlib.sha1()
        for a in (p.pos, p.radius, np.float64(p.density), p.cluster, b.i, b.j, b.rest_length,
                  b.stiffness, b.f_tension, b.f_compression, b.breakable):
            a = np.ascontiguousarray(a)
            h.update(f"{a.dtype.str}{a.shape}".encode())
            h.update(a.tobytes())
        if (p.body >= 0).any():   # the fingerprint of a specimen without bodies is kept
            h.update(p.body.tobytes())
        h.update(json.dumps(self.geometry.to_dict(), sort_keys=True).encode())
        return h.hexdigest()

    def save(self, path):
        """Write a lossless ``.npz``."""
        p, b = self.particles, self.bonds
        np.savez_compressed(
            path, format_version=FORMAT_VERSION,
            pos=p.pos, radius=p.radius, density=p.density, cluster=p.cluster, body=p.body,
            bond_i=b.i, bond_j=b.j, bond_rest_length=b.rest_length,
            bond_stiffness=b.stiffness, bond_f_tension=b.f_tension,
            bond_f_compression=b.f_compression, bond_breakable=b.breakable,
            geometry=json.dumps(self.geometry.to_dict()), info=json.dumps(self.info))

    @classmethod
    def load(cls, path):
        """Read a file written by :meth:`save`.

        Raises
        ------
        ParseError
            The file is missing, truncated, corrupted, of an unknown version
            or lacks a key (named); never a partly read specimen.
        """
        import zipfile
        import zlib

        from .errors import ParseError
        try:
            with np.load(path, allow_pickle=False) as d:
                if "format_version" not in d.files or int(d["format_version"]) > FORMAT_VERSION:
                    raise ParseError(f"{path}: not a geodem specimen file of a known version")
                version = int(d["format_version"])
                missing = [k for k in SPECIMEN_KEYS if k not in d.files]
                if missing:
                    raise ParseError(f"{path}: not a complete specimen file: missing "
                                     f"{', '.join(missing)}")
                if version >= 3 and "body" not in d.files:
                    raise ParseError(f"{path}: not a complete specimen file: missing body")
                particles = Particles(d["pos"], d["radius"], float(d["density"]), d["cluster"],
                                      d["body"] if version >= 3 else None)
                bonds = Bonds(d["bond_i"], d["bond_j"], d["bond_rest_length"],
                              d["bond_stiffness"], d["bond_f_tension"],
                              d["bond_f_compression"], d["bond_breakable"])
                geometry, info = json.loads(str(d["geometry"])), json.loads(str(d["info"]))
            try:
                geometry = (from_legacy_dict if version == 1 else geometry_from_dict)(geometry)
            except ParseError as exc:
                raise ParseError(f"{path}: {exc}") from None
        except ParseError:
            raise
        except FileNotFoundError:
            raise ParseError(f"{path}: file not found") from None
        except IsADirectoryError:
            raise ParseError(f"{path}: is a folder, not a specimen file") from None
        except (OSError, ValueError, EOFError, KeyError, zipfile.BadZipFile, zlib.error) as exc:
            if "pickle" in str(exc):  # numpy's guess for a file that is no archive
                raise ParseError(f"{path}: not a geodem specimen file (not an .npz "
                                 "archive)") from None
            raise ParseError(f"{path}: not a readable geodem specimen file "
                             f"({type(exc).__name__}: {exc})") from None
        sp = cls(particles, bonds, geometry, info)
        problem = sp.problem()
        if problem:
            raise ParseError(f"{path}: not a valid specimen: {problem}")
        return sp

    def cut(self, geometry):
        """The part of this specimen inside ``geometry``: a new Specimen.

        Keeps the particles whose centre lies inside (or on the boundary) and
        the bonds between two kept particles, renumbered; the new specimen's
        geometry is ``geometry`` and its info a copy of this one's.
        """
        keep = geometry.contains(self.particles.pos)
        index = np.full(len(keep), -1, np.int64)
        index[keep] = np.arange(int(keep.sum()))
        b = self.bonds
        bonds = b.subset(keep[b.i] & keep[b.j], particle_map=index)
        return Specimen(self.particles.subset(keep), bonds, geometry, dict(self.info))

    def problem(self):
        """What makes this specimen unusable (a sentence), or None.

        Checked on every load, so that a damaged or hand-edited file fails
        with its reason instead of deep inside a solver.
        """
        p, b = self.particles, self.bonds
        n = len(p)
        if not np.isfinite(p.pos).all():
            return "non-finite particle positions"
        if not (np.isfinite(p.radius).all() and (p.radius > 0).all()):
            return "radii must be finite and positive"
        if not (np.isfinite(p.density) and p.density > 0):
            return f"density must be finite and positive, got {p.density}"
        if n and self.geometry is not None:
            # a centre further out than a diameter is no part of this specimen (one
            # particle moved to x = 1000 made the failure analysis ask for 24 GB)
            gap = self.geometry.distance_to_boundary(p.pos)
            out = np.nonzero(gap < -2.0 * float(p.radius.max()))[0]
            if len(out):
                return (f"{len(out)} particle(s) lie outside the specimen's "
                        f"{self.geometry.shape} by more than a diameter (the first: particle "
                        f"{int(out[0])} at {np.round(p.pos[out[0]], 6).tolist()})")
        if len(b):
            if b.i.min() < 0 or b.j.min() < 0 or max(b.i.max(), b.j.max()) >= n:
                return f"bond particle indices outside 0..{n - 1}"
            if (b.i == b.j).any():
                return "a bond joins a particle to itself"
            for name in ("rest_length", "stiffness", "f_tension", "f_compression"):
                v = getattr(b, name)
                if not (np.isfinite(v).all() and (v > 0).all()):
                    return f"bond {name} must be finite and positive"
        return None


def cluster_bond_mask(bonds, cluster):
    """True for bonds whose two particles lie in the same cluster."""
    cluster = np.asarray(cluster)
    return (cluster[bonds.i] >= 0) & (cluster[bonds.i] == cluster[bonds.j])


def bond_statistics(bonds, n_particles, cluster=None):
    """Numbers that describe a bond network (reported beside E and C0).

    ``mean_bond_coordination`` is ``2 M / N`` over all particles; a network of
    normal-only springs is rigid only above 6 (Maxwell counting in 3-D).
    """
    deg = bonds.coordination(n_particles)
    out = {
        "n_particles": int(n_particles),
        "n_bonds": int(len(bonds)),
        "mean_bond_coordination": float(2.0 * len(bonds) / n_particles) if n_particles else 0.0,
        "unbonded_particles": int(np.sum(deg == 0)),
        "n_breakable_bonds": int(bonds.breakable.sum()),
    }
    if cluster is not None:
        cl = np.asarray(cluster)
        inside = cluster_bond_mask(bonds, cl) if len(bonds) else np.zeros(0, bool)
        out["n_cluster_bonds"] = int(inside.sum())
        out["n_clusters"] = int(len(np.unique(cl[cl >= 0])))
        out["free_fraction"] = float(np.mean(cl < 0)) if len(cl) else 0.0
    return out
