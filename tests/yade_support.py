"""Shared pieces of the YADE engine tests: lattice specimens, load-case settings, params."""
from types import SimpleNamespace

import pytest

from geodem.construct.lattice import E, R_MC, R_MT, disc_specimen, lattice_specimen  # noqa: F401
from geodem.engines import yade as yade_engine

needs_yade = pytest.mark.skipif(not yade_engine.available(),
                                reason="YADE is not installed (apt-get install -y yade); "
                                       "libyade's yade-double/py was not found by dpkg -L")


def loading_section(**kw):
    """A ``[test]`` section: the scene's defaults with these values (and ``kw``)."""
    import dataclasses

    from geodem.scene.sections import LabTestSection
    d = dataclasses.asdict(LabTestSection())
    d.update(axis=2, end_layer=0.6, strain_rate=20.0, record_interval=50, stop="stress_drop",
             max_strain=0.02,
             drop_fraction=0.6, min_strain_after_peak=0.0005, max_steps=200000,
             modulus_window=(0.1, 0.5), crack_initiation_fraction=0.05, vtk_strains=[],
             platen_stiffness=1.0, break_check_interval=1, settle_steps=0, dynamic_ratio=1e-2,
             quasi_static_limit=1e-3)
    d.update(kw)
    return SimpleNamespace(**d)


def params_for(specimen, loadcase, alpha=1.5, variant="product", damping=0.7, mode="every",
               interval=1):
    """The contract Params of the lattice material (the load case is not needed)."""
    from .engine_cases import params_for as contract_params
    return contract_params(specimen, alpha=alpha, variant=variant, damping=damping, mode=mode,
                           interval=interval)


def triaxial_lattice(confinement=10e6, **test):
    """A 108-particle IL0 lattice in a membrane of 32 pressure plates at ``confinement``
    [Pa], loaded to 0.5 % strain at 50 1/s after 1000 settle steps (``test`` overrides
    the ``[test]`` keys): (specimen, load case)."""
    from geodem.loadcases.triaxial import triaxial_compression
    from geodem.scene.sections import TriaxialSection
    sp = lattice_specimen((3, 3, 6), jitter=0.01, cluster_every=3)
    section = dict(strain_rate=50.0, max_strain=0.005, stop="max_strain", settle_steps=1000)
    section.update(test)
    lc = triaxial_compression(sp, loading_section(**section),
                              TriaxialSection(confinement=confinement),
                              SimpleNamespace(youngs_modulus=E, density=2650.0))
    return sp, lc
