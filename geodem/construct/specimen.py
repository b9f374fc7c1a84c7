"""Scene -> bonded :class:`~geodem.specimen.Specimen` (shape, clusters, bonds).

The steps, in order: get a packing (pack it from ``[packing]`` or load
``[specimen] source``), take its shape (the packing domain, or a cut), turn a
disc into its loading frame, draw clusters (``[clusters]``), bond (``[bonds]``).
A source that already has bonds keeps its network (cut to the shape if
``cut = true``) unless ``rebond = true``.
"""
from pathlib import Path

import numpy as np

from ..errors import ParseError, SceneError
from ..runtime.laws import breaks_in_compression, breaks_in_tension
from ..specimen import Particles, Specimen
from ..scene.fields import section_to_dict
from ..specimen import bond_statistics
from .bonding import make_bonds, scatter_strengths
from .clusters import stamp_clusters
from .shapes import SPECIMEN_SHAPES, cut_geometry, domain_shape, shape_word, to_disc

#: Keys that decide which pairs are bonded and which particles form clusters:
#: a bonded source keeps its own network, so the scene may not ask for another.
NETWORK_KEYS = {"bonds": ("tolerance",),
                "clusters": ("enabled", "stamp_radius", "free_fraction", "max_attempts")}
#: Particles per loaded volume above which the paper finds the UCS size-independent.
SIZE_INDEPENDENT_PARTICLES = 700

# Sub-stream of the scene's seed for the stamps, so that the packing's own
# draws (seeded by the same scene seed) and the clusters never share numbers.
_CLUSTER_STREAM = 7
_STONE_STREAM = 11
#: Sub-stream of the scene's seed for the bond strength scatter
#: (``bonds.strength_weibull_modulus``): ``default_rng([run.seed, 13])``, drawn
#: only when the scatter is on, so that the packing, the stone and the clusters
#: are the same with and without it.
STRENGTH_STREAM = 13


def load_source(scene, scene_dir=None):
    """The specimen named by ``[specimen] source`` (path relative to the scene file)."""
    src = Path(scene.specimen.source)
    if not src.is_absolute() and scene_dir is not None:
        src = Path(scene_dir) / src
    if not src.exists():
        raise SceneError("specimen.source", f"file not found: {src}")
    try:
        return Specimen.load(src)
    except ParseError as exc:
        raise SceneError("specimen.source", str(exc)) from None


def shaped_specimen(scene, packing):
    """The specimen shape of ``[specimen]`` taken from a packing or bonded specimen.

    The packing domain itself, or a cut (``cut = true``), turned into the
    Brazilian frame for a disc. A bonded specimen keeps its shape unless it
    is cut; a cut keeps the bonds among the particles it keeps.
    """
    sp = scene.specimen
    shape = sp.shape
    geometry = packing.geometry
    if shape == "stone":
        return stone_specimen(scene, packing)
    if sp.cut:
        shaped = packing.cut(cut_geometry(packing.particles.pos, shape, sp.cut_size))
    elif packing.info.get("kind") == "bonded_specimen":
        if shape != "auto" and type(geometry) is not SPECIMEN_SHAPES[shape]:
            raise SceneError("specimen.shape", f"the source is a {shape_word(geometry)} "
                             f"specimen, not a {shape}; use shape = 'auto' or cut = true")
        return _copy(packing)
    else:
        shaped = Specimen(packing.particles, packing.bonds,
                          domain_shape(geometry, shape), packing.info)
    if shape == "disc":
        parts, disc = to_disc(shaped.particles, shaped.geometry)
        shaped = Specimen(parts, shaped.bonds, disc, shaped.info)
    return _copy(shaped)


def stone_specimen(scene, packing):
    """The scene's ballast stone cut out of ``packing`` and laid on the lower platen.

    The shape is drawn from ``[stone]`` (a sub-stream of the scene's seed),
    scaled to hold ``stone.particles`` particle centres
    (:func:`~geodem.construct.stones.stone_from_packing`), scaled with its
    particles to the equivalent diameter ``stone.size`` (before bonding: the
    bonds' stiffness and strength follow Eq. 2/6 at the new radii), and turned to rest
    on a plane below it (:func:`~geodem.construct.placement.place_on_platen`).
    Its shape measures and the placement go to ``info["stone"]``.
    """
    from .placement import place_on_platen
    from .stones import ellipsoid_stone, scaled_specimen, stone_from_packing
    st = scene.stone
    shape = ellipsoid_stone(1.0, aspect=st.aspect, variation=st.variation,
                            surface_move=st.surface_move, normal_move=st.normal_move,
                            sets=st.sets, seed=[scene.run.seed, _STONE_STREAM])
    if st.particles > len(packing.particles) / 2:
        raise SceneError("stone.particles", f"{st.particles} particles need a packing of about "
                         f"{4 * st.particles} (4 per stone particle), not "
                         f"{len(packing.particles)}: raise packing.n_particles")
    try:
        stone, shape = stone_from_packing(packing, shape, st.particles)
    except ValueError as exc:
        raise SceneError("stone.particles", f"{exc} (packing.n_particles = "
                         f"{len(packing.particles)})") from None
    scale = 1.0
    if st.size > 0:
        scale = st.size / shape.measures()["equivalent_diameter_m"]
        stone, shape = scaled_specimen(stone, shape, scale)
    placed, how = place_on_platen(stone)
    placed.info["stone"] = {**shape.measures(), "semi_axes_m": list(shape.semi_axes),
                            "scale_from_packing": scale, "placement": how}
    return _copy(placed)


def _copy(specimen):
    """A specimen whose arrays are not shared with ``specimen``'s."""
    p, b = specimen.particles, specimen.bonds
    return Specimen(Particles(p.pos.copy(), p.radius.copy(), p.density, p.cluster.copy(),
                              p.body.copy()),
                    b.subset(np.arange(len(b))), specimen.geometry, dict(specimen.info))


def _bonds_of(scene, particles, cluster, pairs=None):
    """Eq. 2/5/6 bonds of ``scene`` on ``particles`` (on ``pairs`` if given), their strengths
    scattered where ``bonds.strength_weibull_modulus`` asks (:func:`scatter_strengths`)."""
    cl, bo, mat = scene.clusters, scene.bonds, scene.material
    bonds = make_bonds(particles.pos, particles.radius, mat.youngs_modulus,
                       mat.tensile_strength, mat.compressive_strength, bo.rest_length,
                       bo.tolerance, cluster, cl.stiffness_factor, cl.breakable, pairs=pairs)
    if bo.strength_weibull_modulus == 0:
        return bonds
    rng = np.random.default_rng([scene.run.seed, STRENGTH_STREAM])
    return scatter_strengths(bonds, bo.strength_weibull_modulus, rng)


def _over_strength_warning(bonds, particles):
    """A warning when bonds start beyond their strength (IL1 with large overlaps)."""
    if not len(bonds):
        return None
    d = np.linalg.norm(particles.pos[bonds.j] - particles.pos[bonds.i], axis=1)
    f = bonds.stiffness * (bonds.rest_length - d)
    over = bonds.breakable & (breaks_in_tension(f, bonds.f_tension)
                              | breaks_in_compression(f, bonds.f_compression))
    n = int(over.sum())
    if n == 0:
        return None
    return (f"{n} of {int(bonds.breakable.sum())} breakable bonds start beyond their strength "
            "and break at once (IL1: pairs overlapping more than 2 R_mC / E_b of r_ij; "
            "pack to a smaller packing.target_overlap)")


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
    bonds = _bonds_of(scene, particles, cluster)
    parts = Particles(particles.pos, particles.radius, particles.density, cluster)
    return _specimen(scene, parts, bonds, geometry, info, cinfo)


def _specimen(scene, parts, bonds, geometry, info, cinfo):
    bo = scene.bonds
    sections = dict(info.pop("scene_sections", {}))
    sections.update({"bonds": section_to_dict(bo), "clusters": section_to_dict(scene.clusters),
                     "material": section_to_dict(scene.material)})
    info.update({
        "kind": "bonded_specimen",
        "rest_length": bo.rest_length,
        "bond_tolerance": bo.tolerance,
        "youngs_modulus_Pa": scene.material.youngs_modulus,
        "clusters": cinfo,
        "bonds": bond_statistics(bonds, len(parts), parts.cluster),
        "scene_sections": sections,
    })
    warnings = [_over_strength_warning(bonds, parts)]
    # (a rock sample's strength; a bed's stones have their own particle counts)
    if len(parts) < SIZE_INDEPENDENT_PARTICLES and scene.specimen.shape != "bed":
        warnings.append(f"{len(parts)} particles: below about {SIZE_INDEPENDENT_PARTICLES} the "
                        "paper finds the strength size-dependent (section 3.1)")
    info["warnings"] = [w for w in warnings if w]
    return Specimen(parts, bonds, geometry, info)


def check_network_keys(scene, source):
    """Refuse scene values that would need another bond network than the source's."""
    recorded = source.info.get("scene_sections", {})
    if "bonds" not in recorded and "bond_tolerance" in source.info:
        recorded = {**recorded, "bonds": {"tolerance": source.info["bond_tolerance"]}}
    for section, keys in NETWORK_KEYS.items():
        mine = section_to_dict(getattr(scene, section))
        theirs = recorded.get(section, {})
        for key in keys:
            if key in theirs and _differs(mine[key], theirs[key]):
                raise SceneError(f"{section}.{key}", f"is {mine[key]!r}, but the bond network "
                                 f"comes from specimen.source, built with {theirs[key]!r}; "
                                 "set specimen.rebond = true to bond it again, or leave "
                                 "the key at the source's value")


#: The keys that made a bed's heap (its stones and their settling); a reused bed
#: (``specimen.source``) refuses other values. Its loading (breakable, stress, cycles,
#: sleeper) and its contacts' friction may differ.
BED_BUILD_KEYS = {"bed": ("stones", "particles", "grading", "gravity", "settle_gravity"),
                  "stone": ("aspect", "variation", "surface_move", "normal_move", "sets")}


def _plain(v):
    """Lists for tuples (a section's values as its TOML reads back)."""
    return [_plain(x) for x in v] if isinstance(v, (list, tuple)) else v


def _differs(a, b):
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) != len(b) or any(_differs(x, y) for x, y in zip(a, b))
    if isinstance(a, (int, float)) and isinstance(b, (int, float)) and \
            not isinstance(a, bool) and not isinstance(b, bool):
        return not np.isclose(float(a), float(b), rtol=1e-12, atol=0.0)
    return a != b


def rebond_properties(scene, source):
    """The source's network (pairs, clusters) with the scene's bond properties.

    Stiffness (``material.youngs_modulus``, ``clusters.stiffness_factor``),
    rest length (``bonds.rest_length``), strengths and breakability are
    derived from the scene on the source's pairs, so that every value the
    run records is the one it used.
    """
    check_network_keys(scene, source)
    b = source.bonds
    p = source.particles
    parts = Particles(p.pos, p.radius, scene.material.density, p.cluster)
    bonds = _bonds_of(scene, parts, p.cluster, pairs=(b.i, b.j))
    info = {k: v for k, v in source.info.items() if k not in ("warnings", "reused")}
    info["source"] = str(scene.specimen.source)
    return _specimen(scene, parts, bonds, source.geometry, info,
                     source.info.get("clusters", {}))


def _bed_source(scene, src):
    """A settled bed reused (``specimen.source``): its stones, positions and pairs, with
    the scene's bond properties (:func:`rebond_properties`) and ``bed.breakable``."""
    if "bed" not in src.info or scene.specimen.shape != "bed":
        raise SceneError("specimen.shape", "a bed is reused as a bed: specimen.shape = 'bed' "
                         "with a source written by a bed run (its specimen.npz)")
    was, bed = src.info["bed"], scene.bed
    for key, now, then in (("container", bed.container, was["container"]),
                           ("size", list(bed.size), was["size_m"]),
                           ("fill_height", bed.fill_height, was["fill_height_m"])):
        if _differs(now, then):
            raise SceneError(f"bed.{key}", f"the reused bed ({scene.specimen.source}) was "
                             f"built with bed.{key} = {then!r}, not {now!r}: its walls are "
                             "the load case's; give the source's, or build a new bed")
    # what made the heap: a scene that names other stones would run the source's silently
    recorded = src.info.get("scene_sections", {})
    for section, keys in BED_BUILD_KEYS.items():
        mine, theirs = section_to_dict(getattr(scene, section)), recorded.get(section, {})
        for key in keys:
            if key in theirs and _differs(_plain(mine[key]), _plain(theirs[key])):
                raise SceneError(f"{section}.{key}", f"the reused bed "
                                 f"({scene.specimen.source}) was built with {section}.{key} "
                                 f"= {theirs[key]!r}, not {mine[key]!r}: give the source's, "
                                 "or build a new bed (without specimen.source)")
    rebonded = rebond_properties(scene, src)
    p = rebonded.particles
    if not scene.bed.breakable:
        rebonded.bonds.breakable[:] = False
    rebonded.info["bed"] = src.info["bed"]
    return Specimen(Particles(p.pos, p.radius, p.density, p.cluster, src.particles.body),
                    rebonded.bonds, src.geometry, rebonded.info)


def build_specimen(scene, scene_dir=None, progress=False):
    """The bonded specimen of a scene.

    Parameters
    ----------
    scene : geodem.scene.schema.Scene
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
        if "bed" in src.info or scene.specimen.shape == "bed":
            return _bed_source(scene, src)
        if len(src.bonds) and not scene.specimen.rebond:
            if type(src.geometry) not in SPECIMEN_SHAPES.values():
                raise SceneError("specimen.source", "a bonded source must have a specimen "
                                 "shape (prism, cylinder or disc) in its geometry, not a "
                                 f"{src.geometry.shape}")
            return rebond_properties(scene, shaped_specimen(scene, src))
        packing = src
        pinfo = {"source": str(scene.specimen.source), "packing": src.info}
    else:
        from .packing import pack
        res = pack(scene, progress=progress)
        packing = res.specimen
        pinfo = {"packing": packing.info}
    if scene.specimen.shape == "bed":
        # each stone is bonded on its own (no bond between two stones)
        from .bed import bed_specimen
        bed = bed_specimen(scene, packing, bond_specimen, _STONE_STREAM, progress=progress)
        bed.info.update({k: v for k, v in pinfo.items() if k != "stone"},
                        scene=scene.run.name, seed=scene.run.seed)
        return bed
    shaped = shaped_specimen(scene, packing)
    particles, geometry = shaped.particles, shaped.geometry
    if len(particles) < 2:
        raise SceneError("specimen.cut_size", "the specimen holds fewer than two particles")
    if "stone" in shaped.info:
        pinfo["stone"] = shaped.info["stone"]
    pinfo["scene"] = scene.run.name
    pinfo["seed"] = scene.run.seed
    # What made the packing, as recorded by the packing itself.
    pinfo["scene_sections"] = {k: v for k, v in packing.info.get("scene_sections", {}).items()
                               if k not in NETWORK_KEYS}
    return bond_specimen(scene, particles, geometry, pinfo)
