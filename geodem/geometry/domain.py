"""Packing domains from the scene's ``[packing] domain`` and the start lattice in them."""
from .base import PackingDomain
from .box import Box
from .cylinder import Cylinder


def _box(size):
    return Box(lower_corner=(0.0, 0.0, 0.0), size=[float(x) for x in size])


def _cylinder(size):
    d, h = size
    return Cylinder(base_centre=(0.5 * d, 0.5 * d, 0.0), diameter=float(d), height=float(h),
                    axis=2)


#: ``[packing] domain`` -> the domain for its ``size`` (box: [x, y, z] with the
#: lower corner at the origin; cylinder: [diameter, height] along z, standing
#: on z = 0 and touching the planes x = 0 and y = 0).
DOMAINS = {"box": _box, "cylinder": _cylinder}


def domain_geometry(domain, size):
    """The packing domain named ``domain`` ("box" or "cylinder") of ``size``."""
    return DOMAINS[domain](size)


def lattice_sites(domain, n):
    """Centres of ``n`` or more cubic cells of equal spacing that lie inside ``domain``.

    Returns (sites, spacing). The spacing is the largest that still holds ``n``
    whole cells, so the dilute start fills the domain evenly.
    """
    if not isinstance(domain, PackingDomain):
        raise TypeError(f"a {domain.shape} cannot hold a packing lattice")
    h = (domain.volume() / n) ** (1.0 / 3.0)
    for _ in range(200):
        sites = domain.cell_centres(h)
        if len(sites) >= n:
            return sites, h
        h *= 0.99
    raise ValueError("cannot place the particles on a lattice in this domain")
