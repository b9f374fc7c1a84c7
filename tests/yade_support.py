"""Shared pieces of the YADE engine tests: small bonded specimens and load cases.

Specimens are perturbed FCC lattices (bond coordination ~12, so the normal-only
network is rigid) built in milliseconds, so that engine tests spend their time
in the engines, not in packing.
"""
from types import SimpleNamespace

import numpy as np
import pytest

from geodem.build.bonding import make_bonds
from geodem.engines import yade as yade_engine
from geodem.model import Particles, Specimen

E = 3.5e11
R_MT, R_MC = 845e6, 2600e6

needs_yade = pytest.mark.skipif(not yade_engine.available(),
                                reason="YADE is not installed (apt-get install -y yade); "
                                       "libyade's yade-double/py was not found by dpkg -L")


def lattice_specimen(cells=(4, 4, 4), r=1e-3, jitter=0.03, seed=1, rest_length="IL0",
                     cluster_every=0):
    """A perturbed FCC prism with bonds between touching neighbours."""
    rng = np.random.default_rng(seed)
    a = 2.0 * np.sqrt(2.0) * r * 0.995          # neighbours overlap by ~0.5 %
    base = np.array([[0, 0, 0], [0.5, 0.5, 0], [0.5, 0, 0.5], [0, 0.5, 0.5]])
    nx, ny, nz = cells
    g = np.stack(np.meshgrid(np.arange(nx), np.arange(ny), np.arange(nz), indexing="ij"),
                 -1).reshape(-1, 3)
    pos = ((g[:, None, :] + base[None]) * a).reshape(-1, 3) + 0.5 * r
    pos += rng.normal(0, jitter * 0.1 * r, pos.shape)
    radius = r * (1.0 + rng.uniform(-jitter, jitter, len(pos)))
    cluster = np.full(len(pos), -1, np.int32)
    if cluster_every:
        cluster[::cluster_every] = 0
        cluster[1::cluster_every] = 0
    bonds = make_bonds(pos, radius, E, R_MT, R_MC, rest_length=rest_length, cluster=cluster,
                       tolerance=0.02)
    lo = (pos - radius[:, None]).min(axis=0)
    hi = (pos + radius[:, None]).max(axis=0)
    geometry = {"shape": "prism", "origin": lo.tolist(), "size": (hi - lo).tolist()}
    return Specimen(Particles(pos, radius, 2650.0, cluster), bonds, geometry,
                    {"rest_length": rest_length})


def test_section(**kw):
    d = dict(axis=2, end_layer=0.6, strain_rate=20.0, record_interval=50, max_strain=0.02,
             drop_fraction=0.6, min_strain_after_peak=0.0005, max_steps=200000,
             modulus_window=(0.1, 0.5), crack_initiation_fraction=0.05, vtk_strains=[],
             platen_stiffness=1.0, break_check_interval=1)
    d.update(kw)
    return SimpleNamespace(**d)


def params_for(specimen, loadcase, alpha=1.5, variant="product", damping=0.7, mode="every",
               interval=1):
    from geodem.engines.base import stable_timestep
    return {
        "material": {"density": 2650.0, "youngs_modulus": E, "friction": 0.0},
        "damping": {"kind": "local", "coefficient": damping},
        "timestep_s": stable_timestep(specimen, E, 1.0, 0.2),
        "progressive": {"alpha": alpha, "b": 4.0, "variant": variant},
        "break_check": {"mode": mode, "interval": interval, "near_fraction": 0.9},
        "solver": {"threads": 1},
    }
