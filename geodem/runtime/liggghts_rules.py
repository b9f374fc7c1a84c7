"""What the LIGGGHTS deck (written by the host) and its driver must agree on, in one place.

What the LIGGGHTS engine cannot reproduce (:func:`unsupported`): the host
refuses such a run before writing anything
(:meth:`geodem.engines.liggghts.LiggghtsEngine.write`), and the driver
refuses a run directory edited by hand (``geodem_liggghts.py``); messages
name the scene key, with the contract field behind it. And the deck's names
of the load case's groups and plates (:func:`group_id`, :func:`plate_id`).
"""


def group_id(k):
    """The deck's group of the load case's ``k``-th glued group (molecule ID ``k + 1``)."""
    return f"g{k + 1}"


def plate_id(w):
    """The deck's mesh of the load case's ``w``-th plate (its STL file ``{id}.stl``)."""
    return f"p{w + 1}"


def unsupported(lc, params):
    """Why LIGGGHTS cannot run ``lc`` with ``params`` (a message), or None."""
    if params.material.friction != 0.0:
        return ("material.friction > 0 is not reproduced in LIGGGHTS (the reference solver's "
                "friction is viscously regularised); use friction = 0")
    if params.damping.kind not in ("local", "none"):
        return (f"solver.damping = {params.damping.kind!r} (damping.kind): LIGGGHTS' harmonic "
                "bonds have no dashpot; only 'local' (Cundall) or 'none' can be reproduced")
    for p in lc.plates:
        if p.control != "velocity":
            return (f"plate {p.name!r}: pressure-controlled plates (the triaxial membrane) are "
                    "not built for LIGGGHTS yet")
        if p.seated or p.friction > 0.0:
            return (f"plate {p.name!r}: seated or frictional platens are not built for LIGGGHTS "
                    "(use test.frame = 'glued', or test.platen_friction = 0 on unseated platens)")
    return None
