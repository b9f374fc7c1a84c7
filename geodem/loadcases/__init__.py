"""Engine-neutral load cases: the ``loadcase.json`` dict of docs/run_directory.md.

A load case says which particles are glued to the loading frame, which rigid
platens exist, how they move, how force and strain are measured and when to
stop. Engines turn it into their own commands; none of it is engine-specific.
"""
from .brazilian import brazilian
from .uniaxial import direct_tension, uniaxial, uniaxial_compression

BUILDERS = {
    "uniaxial_compression": uniaxial_compression,
    "direct_tension": direct_tension,
    "brazilian": brazilian,
}

#: +1 where the test loads in the "positive in compression" sense of the
#: contract (compression, Brazilian), -1 for direct tension.
LOADING_SIGN = {"uniaxial_compression": 1.0, "direct_tension": -1.0, "brazilian": 1.0}


def loadcase_from_scene(scene, specimen):
    """The load case of ``scene.test`` for ``specimen``."""
    t = scene.test
    return BUILDERS[t.kind](specimen, t)


__all__ = ["BUILDERS", "LOADING_SIGN", "brazilian", "direct_tension", "loadcase_from_scene",
           "uniaxial", "uniaxial_compression"]
