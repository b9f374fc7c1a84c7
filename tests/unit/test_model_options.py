"""The model options beyond the paper's reading (issue 31 item 4; docs/model_options.md).

Weibull-scattered bond strengths (``bonds.strength_weibull_modulus``): the
factors' mean and modulus, their stream, what they leave alone, the cache
key. The confinement-dependent strength (``breakage.confinement_friction_angle``):
its laws by hand and what the scene compiles it to. The kernel and the
engines' numpy check are compared in tests/engines/test_breakage_equivalence.py.
"""
import math

import numpy as np
import pytest

from geodem.construct.bonding import make_bonds, scatter_strengths, weibull_factors
from geodem.errors import SceneError
from geodem.runtime import contract as C
from geodem.runtime import laws
from geodem.scene.schema import scene_from_dict as _from_dict

E, RMT, RMC = 3.5e11, 845e6, 2600e6


def scene_from_dict(data):
    return _from_dict({"material": {"preset": "granite"}, **data})


# -- Weibull scatter ------------------------------------------------------------------
@pytest.mark.parametrize("m", [3.0, 6.0, 10.0])
def test_the_factors_have_mean_one_and_the_modulus_fitted_back(m):
    from geodem.analysis.weibull import weibull_max_likelihood
    w = weibull_factors(m, 200_000, np.random.default_rng(5))
    assert w.mean() == pytest.approx(1.0, abs=3e-3)
    fit = weibull_max_likelihood(w)
    assert fit["modulus"] == pytest.approx(m, rel=0.01)
    # the scale 1 / Gamma(1 + 1/m): 37 % survive at it
    assert fit["sigma_0"] == pytest.approx(1.0 / math.gamma(1.0 + 1.0 / m), rel=3e-3)


def _bonds():
    rng = np.random.default_rng(0)
    pos = rng.uniform(0, 6e-3, (200, 3))
    r = np.full(200, 0.7e-3)
    cluster = np.where(np.arange(200) % 3 == 0, np.arange(200) // 30, -1)
    return make_bonds(pos, r, E, RMT, RMC, tolerance=0.3, cluster=cluster)


def test_scatter_multiplies_both_strengths_of_breakable_bonds_by_one_factor():
    b = _bonds()
    assert (~b.breakable).sum() > 5 and b.breakable.sum() > 100
    s = scatter_strengths(b, 3.0, np.random.default_rng([1, 13]))
    w = s.f_tension / b.f_tension
    np.testing.assert_allclose(s.f_compression / b.f_compression, w, rtol=1e-15)
    assert np.all(w[~b.breakable] == 1.0) and np.all(w[b.breakable] != 1.0)
    for name in ("i", "j", "rest_length", "stiffness", "breakable"):
        np.testing.assert_array_equal(getattr(s, name), getattr(b, name))
    # the same seed, the same factors; another seed, others
    again = scatter_strengths(b, 3.0, np.random.default_rng([1, 13]))
    np.testing.assert_array_equal(again.f_tension, s.f_tension)
    other = scatter_strengths(b, 3.0, np.random.default_rng([2, 13]))
    assert not np.array_equal(other.f_tension, s.f_tension)
    assert scatter_strengths(b, 0.0, None) is b


def _scene(**bonds):
    # a small packing: the example's granite at 150 particles
    from geodem.scene.schema import load_scene, parse_set
    from pathlib import Path
    ex = Path(__file__).resolve().parents[2] / "examples" / "granite_ucs.toml"
    sets = ["packing.n_particles=150"] + [f"bonds.{k}={v}" for k, v in bonds.items()]
    return load_scene(ex, parse_set(sets))


@pytest.fixture(scope="module")
def built():
    """The granite example at 150 particles: off, explicitly off, m = 3 (seed 1), m = 3 at
    seed 2 (specimens)."""
    from geodem.construct.specimen import build_specimen
    off = build_specimen(_scene(), ".")
    zero = build_specimen(_scene(strength_weibull_modulus=0), ".")
    m3 = build_specimen(_scene(strength_weibull_modulus=3), ".")
    return off, zero, m3


def test_off_is_byte_identical_and_on_changes_only_the_strengths(built):
    off, zero, m3 = built
    assert zero.fingerprint() == off.fingerprint()
    assert zero.bonds.f_tension.tobytes() == off.bonds.f_tension.tobytes()
    assert zero.bonds.f_compression.tobytes() == off.bonds.f_compression.tobytes()
    # the same packing, clusters and network (the scatter draws from a stream of its own)
    for a, b in ((m3.particles.pos, off.particles.pos), (m3.particles.cluster,
                                                          off.particles.cluster),
                 (m3.bonds.i, off.bonds.i), (m3.bonds.j, off.bonds.j),
                 (m3.bonds.stiffness, off.bonds.stiffness),
                 (m3.bonds.rest_length, off.bonds.rest_length)):
        np.testing.assert_array_equal(a, b)
    w = m3.bonds.f_tension / off.bonds.f_tension
    br = off.bonds.breakable
    assert np.all(w[~br] == 1.0)
    expect = weibull_factors(3.0, len(w), np.random.default_rng([1, 13]))
    np.testing.assert_allclose(w[br], expect[br], rtol=1e-15)
    assert m3.info["scene_sections"]["bonds"]["strength_weibull_modulus"] == 3.0


def test_the_specimen_cache_rebuilds_when_the_modulus_changes(tmp_path, built):
    from geodem.workflows.run import build_key, get_specimen
    a, b = _scene(), _scene(strength_weibull_modulus=3)
    assert build_key(a, ".") != build_key(b, ".")
    assert build_key(a, ".") == build_key(_scene(), ".")
    sp, reused = get_specimen(a, ".", tmp_path, progress=False)
    sp.save(tmp_path / "specimen.npz")
    assert get_specimen(a, ".", tmp_path, progress=False)[1] is True
    sp3, reused3 = get_specimen(b, ".", tmp_path, progress=False)
    assert reused3 is False and sp3.fingerprint() == built[2].fingerprint()


@pytest.mark.parametrize("m", [0.1, 0.49, -1.0])
def test_a_modulus_that_is_no_scatter_is_refused(m):
    with pytest.raises(SceneError, match="strength_weibull_modulus"):
        scene_from_dict({"bonds": {"strength_weibull_modulus": m}})


# -- confinement-dependent strength ------------------------------------------------------
def test_the_confinement_laws_by_hand():
    r = 1e-3
    assert laws.bond_area(r) == math.pi * (r * r)
    np.testing.assert_array_equal(laws.bond_area(np.array([r, 2 * r])),
                                  np.pi * np.array([r, 2 * r]) ** 2)
    # p = sum f d / 2 / (3 V): one bond of 1 kN over 2 mm
    p = laws.particle_pressure(0.5 * 1e3 * 2e-3, r)
    assert p == pytest.approx(1e3 * 2e-3 / 2 / (3 * 4 / 3 * math.pi * r ** 3), rel=1e-15)
    mu = math.tan(math.radians(30))
    assert laws.confinement_strength(mu, 1e8, 3e8, r) == pytest.approx(mu * 2e8 * math.pi * r * r,
                                                                       rel=1e-15)
    # tension in the mean stress gives no strength (and takes none away)
    assert laws.confinement_strength(mu, 1e8, -3e8, r) == 0.0
    got = laws.confinement_strength(mu, np.array([1e8, -1e8]), np.array([3e8, -3e8]), r)
    np.testing.assert_allclose(got, [mu * 2e8 * math.pi * r * r, 0.0], rtol=1e-15)
    # off: the strength is Eq. 6's times Eq. 7/8's factor, to the bit
    assert laws.confined_strength(1234.5678, 0.37, 0.0) == 1234.5678 * 0.37
    assert laws.confined_strength(1000.0, 0.5, 200.0) == 700.0    # the factor: cohesion only


@pytest.mark.parametrize("phi,friction", [(0.0, 0.0), (10.0, math.tan(math.radians(10))),
                                          (30.0, math.tan(math.radians(30)))])
def test_the_angle_compiles_once_to_the_contract(phi, friction):
    from geodem.scene.compile import bond_strength
    scene = scene_from_dict({"breakage": {"confinement_friction_angle": phi}})
    assert scene.breakage.confinement_friction_angle == phi
    got = bond_strength(scene.breakage)
    assert got == C.BondStrength(confinement_friction=friction)
    assert C.BondStrength.from_dict(got.to_dict()) == got


@pytest.mark.parametrize("phi", [-1.0, 90.0, 95.0])
def test_an_angle_outside_0_90_is_refused(phi):
    with pytest.raises(SceneError, match="confinement_friction_angle"):
        scene_from_dict({"breakage": {"confinement_friction_angle": phi}})


def test_params_json_carries_the_option_and_refuses_without_it():
    from geodem.solver.settings import Settings
    d = {"confinement_friction": 0.5}
    assert C.BondStrength.from_dict(d).confinement_friction == 0.5
    with pytest.raises(C.ParseError, match="unknown"):
        C.BondStrength.from_dict({**d, "angle": 30})
    with pytest.raises(C.ParseError, match="confinement_friction"):
        C.BondStrength.from_dict({"confinement_friction": -0.1})
    with pytest.raises(ValueError, match="confinement_friction"):
        Settings(density=1.0, youngs_modulus=1.0, confinement_friction=-1.0)


def test_every_new_key_is_documented_by_geodem_scene():
    from geodem.scene.schema import scene_doc
    doc = scene_doc()
    for key in ("strength_weibull_modulus", "confinement_friction_angle"):
        line = next(x for x in doc.splitlines() if x.strip().startswith(key))
        assert "option" in line and ("JCFpm" in line or "Wang & Tonon" in line)
