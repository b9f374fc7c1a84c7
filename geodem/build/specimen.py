"""Scene -> bonded :class:`~geodem.model.Specimen` (shape, clusters, bonds).

The steps, in order: get a packing (pack it from ``[packing]`` or load
``[specimen] source``), take its shape (the packing domain, or a cut), turn a
disc into its loading frame, draw clusters (``[clusters]``), bond (``[bonds]``).
A source that already has bonds is used as it is unless ``rebond = true``.
"""
from pathlib import Path

import numpy as np

from ..errors import SceneError
from ..model import Particles, Specimen
from .bonding import bond_statistics, make_bonds
from .clusters import stamp_clusters
from .shapes import cut_shape, domain_shape, to_disc

# Sub-stream of the scene's seed for the stamps, so that the packing's own
# draws (seeded by the same scene seed) and the clusters never share numbers.
_CLUSTER_STREAM = 7


def load_source(scene, scene_dir=None):
    """The specimen named by ``[specimen] source`` (path relative to the scene file)."""
    src = Path(scene.specimen.source)
    if not src.is_absolute() and scene_dir is not None:
        src = Path(scene_dir) / src
    if not src.exists():
        raise SceneError("specimen.source", f"file not found: {src}")
    return Specimen.load(src)


def shaped_particles(scene, packing):
    """(Particles, geometry) of the specimen shape from a packed Specimen."""
    sp = scene.specimen
    p = packing.particles
    geometry = packing.geometry
    shape = sp.shape
    if sp.cut:
        mask, g = cut_shape(p.pos, p.radius, shape, sp.cut_size, geometry)
        parts = p.subset(mask)
    else:
        g = domain_shape(geometry, "cylinder" if shape == "disc" else shape)
        parts = Particles(p.pos.copy(), p.radius.copy(), p.density, p.cluster.copy())
    if shape == "disc":
        new, g = to_disc(parts.pos, g)
        parts = Particles(new, parts.radius, parts.density, parts.cluster)
    return parts, g


def bond_specimen(scene, particles, geometry, info=None):
    """Draw clusters and bond ``particles``; return the Specimen."""
    cl, bo = scene.clusters, scene.bonds
    info = dict(info or {})
    if cl.enabled:
        rng = np.random.default_rng([scene.run.seed, _CLUSTER_STREAM])
        cluster, cinfo = stamp_clusters(particles.pos, particles.radius, rng, cl.stamp_radius,
                                        cl.free_fraction, cl.max_attempts)
    else:
        cluster = np.full(len(particles), -1, np.int32)
        cinfo = {"n_stamps": 0, "free_fraction": 1.0, "n_clusters": 0}
    bonds = make_bonds(particles.pos, particles.radius, scene.material.youngs_modulus,
                       bo.tensile_strength, bo.compressive_strength, bo.rest_length,
                       bo.tolerance, cluster, cl.stiffness_factor, cl.breakable)
    parts = Particles(particles.pos, particles.radius, particles.density, cluster)
    info.update({
        "kind": "bonded_specimen",
        "rest_length": bo.rest_length,
        "bond_tolerance": bo.tolerance,
        "youngs_modulus_Pa": scene.material.youngs_modulus,
        "clusters": cinfo,
        "bonds": bond_statistics(bonds, len(parts), cluster),
    })
    return Specimen(parts, bonds, geometry, info)


def build_specimen(scene, scene_dir=None, progress=False):
    """The bonded specimen of a scene.

    Parameters
    ----------
    scene : geodem.scene.Scene
    scene_dir : path, optional
        Directory that a relative ``specimen.source`` is taken from.
    progress : bool
        Progress bar while packing.

    Returns
    -------
    Specimen
        With ``info["bonds"]`` (n_bonds, mean_bond_coordination, ...) and
        ``info["clusters"]`` (achieved free fraction, ...).
    """
    if scene.specimen.source:
        src = load_source(scene, scene_dir)
        if len(src.bonds) and not scene.specimen.rebond:
            if src.geometry.get("shape") not in ("prism", "cylinder", "disc"):
                raise SceneError("specimen.source", "a bonded source must have a specimen "
                                 "shape (prism, cylinder or disc) in its geometry")
            return src
        packing = src
        pinfo = {"source": str(scene.specimen.source), "packing": src.info}
    else:
        from .packing import pack
        res = pack(scene, progress=progress)
        packing = res.specimen
        pinfo = {"packing": packing.info}
    particles, geometry = shaped_particles(scene, packing)
    if len(particles) < 2:
        raise SceneError("specimen.cut_size", "the specimen holds fewer than two particles")
    pinfo["scene"] = scene.run.name
    pinfo["seed"] = scene.run.seed
    return bond_specimen(scene, particles, geometry, pinfo)
