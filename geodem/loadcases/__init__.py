"""Engine-neutral load cases: the ``loadcase.json`` dict of docs/run_directory.md.

A load case says which particles are glued to the loading frame, which rigid
platens exist, how they move, how force and strain are measured and when to
stop. Engines turn it into their own commands; none of it is engine-specific.
Which builder serves which ``[test] kind`` is declared in :mod:`geodem.kinds`.
"""
from ..errors import GeodemError
from ..kinds import get_kind
from .brazilian import brazilian
from .uniaxial import direct_tension, uniaxial, uniaxial_compression


def loadcase_from_scene(scene, specimen):
    """The load case of ``scene.test`` for ``specimen``."""
    kind = get_kind(scene.test.kind)
    lc = kind.build(specimen, scene.test)
    # The builder writes the kind and sign that the engines and the analysis
    # read back: they must be the registry's.
    if (lc.kind, lc.sign) != (kind.name, kind.loading_sign):
        raise GeodemError(f"the {kind.name} builder {kind.builder} wrote kind {lc.kind!r}, "
                          f"sign {lc.sign:+g}; geodem.kinds says {kind.name!r}, "
                          f"{kind.loading_sign:+g}")
    return lc


__all__ = ["brazilian", "direct_tension", "loadcase_from_scene", "uniaxial",
           "uniaxial_compression"]
