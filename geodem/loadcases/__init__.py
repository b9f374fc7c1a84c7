"""Engine-neutral load cases: the ``loadcase.json`` dict of docs/run_directory.md.

A load case says which particles are glued to the loading frame, which rigid
platens exist, how they move, how force and strain are measured and when to
stop. Engines turn it into their own commands; none of it is engine-specific.
Which builder serves which ``[test] kind`` is declared in :mod:`geodem.scene.kinds`.
"""
from ..errors import GeodemError
from ..scene.kinds import get_kind
from .brazilian import brazilian
from .crushing import crushing
from .triaxial import triaxial_compression
from .uniaxial import direct_tension, uniaxial, uniaxial_compression


def loadcase_from_scene(scene, specimen):
    """The load case of ``scene.test`` for ``specimen``."""
    kind = get_kind(scene.test.kind)
    lc = kind.build(specimen, scene.test, **{k: getattr(scene, k) for k in kind.reads})
    # The builder writes the kind and sign that the engines and the analysis
    # read back: they must be the registry's.
    if (lc.kind, lc.sign) != (kind.name, kind.loading_sign):
        raise GeodemError(f"the {kind.name} builder {kind.builder} wrote kind {lc.kind!r}, "
                          f"sign {lc.sign:+g}; geodem.scene.kinds says {kind.name!r}, "
                          f"{kind.loading_sign:+g}")
    return lc


#: The [test] keys each way of loading reads beyond the common ones; a key
#: set away from its default where nothing reads it is warned about.
_FRAME_KEYS = {"glued": ("end_layer",), "platens": ("platen_stiffness", "platen_friction")}
_KIND_KEYS = {"brazilian": ("platen_stiffness", "platen_friction"),
              "crushing": ("platen_stiffness", "platen_friction")}


def ignored_stone_settings(scene):
    """Warnings for ``[stone]`` keys set away from their defaults where the specimen is
    no stone (``specimen.shape`` other than ``"stone"``)."""
    import dataclasses

    if scene.specimen.shape == "stone":
        return []
    default = type(scene.stone)()
    return [f"stone.{f.name} = {getattr(scene.stone, f.name)!r} is not read with "
            f"specimen.shape = {scene.specimen.shape!r} (ignored)"
            for f in dataclasses.fields(scene.stone)
            if getattr(scene.stone, f.name) != getattr(default, f.name)]


def ignored_triaxial_settings(scene):
    """Warnings for ``[triaxial]`` keys set away from their defaults where the test is
    not triaxial, or where sigma_3 = 0 (no membrane)."""
    import dataclasses

    tri = scene.triaxial
    default = type(tri)()
    if scene.test.kind == "triaxial_compression":
        if tri.confinement > 0:
            return []
        where = "triaxial.confinement = 0 (no membrane: the uniaxial test)"
    else:
        where = f"test.kind = {scene.test.kind!r}"
    return [f"triaxial.{f.name} = {getattr(tri, f.name)!r} is not read with {where} (ignored)"
            for f in dataclasses.fields(tri)
            if getattr(tri, f.name) != getattr(default, f.name)]


def ignored_settings(test):
    """Warnings for the ``[test]`` keys set away from their defaults that this test
    does not read (e.g. ``platen_friction`` with glued end layers)."""
    import dataclasses

    default = type(test)()
    if test.kind in ("uniaxial_compression", "direct_tension", "triaxial_compression"):
        used = _FRAME_KEYS[test.frame] + ("frame",)
        where = f"frame = {test.frame!r}"
    else:
        used = _KIND_KEYS.get(test.kind, ())
        where = f"kind = {test.kind!r}"
    own = {k for keys in list(_FRAME_KEYS.values()) + list(_KIND_KEYS.values()) for k in keys}
    own.add("frame")
    return [f"test.{f.name} = {getattr(test, f.name)!r} is not read with test.{where} "
            "(ignored)" for f in dataclasses.fields(test)
            if f.name in own and f.name not in used
            and getattr(test, f.name) != getattr(default, f.name)]


__all__ = ["brazilian", "crushing", "direct_tension", "ignored_settings",
           "ignored_triaxial_settings", "triaxial_compression",
           "ignored_stone_settings", "loadcase_from_scene",
           "uniaxial", "uniaxial_compression"]
