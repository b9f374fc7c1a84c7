"""The numpy breakage engine (YADE's, LIGGGHTS's) and the numba kernel flag the same bonds.

Random bonded networks whose bonds sit near their strength (Eq. 6), with and
without progressive failure (Eq. 7/8, product and sum), for every
``break_check.resolution`` and both ``progressive.count``: step the
reference solver one step at a time and feed the positions it checked to
:class:`geodem.runtime.breakage.BreakageEngine` (built by ``from_inputs``, as
YADE builds it); every step both must break the same bonds, in the same
order, with the same modes. No YADE needed.
"""

import numpy as np
import pytest

from geodem.specimen import Bonds
from geodem.runtime import contract as C



def _network(seed, n_side=5):
    """A jittered cubic network, bonded to its 6 (and some diagonal) neighbours, loaded
    so that the bond forces lie around their strengths."""
    rng = np.random.default_rng(seed)
    r = 1e-3
    g = np.stack(np.meshgrid(*[np.arange(n_side)] * 3, indexing="ij"), -1).reshape(-1, 3)
    rest_pos = g * 2.0 * r
    n = len(rest_pos)
    d = np.linalg.norm(rest_pos[:, None] - rest_pos[None], axis=2)
    i, j = np.nonzero(np.triu((d > 0) & (d < 2.0 * r * 1.5)))
    rest = d[i, j]
    k = 0.5 * np.pi * 3.5e11 * r * np.ones(len(i))
    # Displace the particles randomly: bond forces k (L - d) of both signs.
    pos = rest_pos + rng.normal(0.0, 0.01 * r, rest_pos.shape)
    f = k * (rest - np.linalg.norm(pos[j] - pos[i], axis=1))
    scale = rng.uniform(0.7, 1.6, len(i))
    ft = np.maximum(np.abs(f), 1e-9) * scale
    fc = np.maximum(np.abs(f), 1e-9) * rng.uniform(0.7, 1.6, len(i))
    breakable = rng.random(len(i)) > 0.1          # some cluster bonds
    bonds = Bonds(i, j, rest, k, ft, fc, breakable)
    return pos, np.full(n, r), bonds


@pytest.mark.parametrize("count", C.BOND_COUNTS)
@pytest.mark.parametrize("resolution", C.BREAK_RESOLUTIONS)
@pytest.mark.parametrize("alpha,variant,seed", [(0.0, "product", 1), (1.5, "product", 2),
                                                (1.5, "sum", 3), (4.0, "product", 4)])
def test_numpy_engine_breaks_what_the_kernel_breaks(numpy_breakage, alpha, variant, seed,
                                                    resolution, count):
    from geodem.solver.simulation import Simulation
    from geodem.solver.settings import Settings
    pos, radius, bonds = _network(seed)
    sim = Simulation(pos, radius, Settings(density=2650.0, youngs_modulus=3.5e11, damping="local", alpha=alpha, b=4.0, variant=variant, threads=1, bond_count=count, break_resolution=resolution, damping_coefficient=0.7), bonds=bonds)
    eng = numpy_breakage(bonds, radius, alpha, variant, count, resolution)
    assert (eng.count, eng.resolution) == (count, resolution)
    np.testing.assert_array_equal(eng.n0, sim.n_bonds0)
    total = 0
    logged = 0
    several = 0                 # checks at which more than one bond broke
    for step in range(60):
        before = sim.pos.copy()
        sim.advance(1)
        b, st, mode = sim.breaks_since(logged)
        logged += len(b)
        nb, nmode = eng.check(step, before)
        # the same bonds in the same order (cascade: pass by pass, bond order in each)
        assert np.array_equal(b, nb), f"step {step}: bonds differ"
        assert np.array_equal(mode.astype(np.int64), nmode), f"step {step}: modes differ"
        assert np.all(st == step)
        if resolution == "worst":
            assert len(b) <= 1
        several += len(b) > 1
        total += len(b)
    # the networks are built near failure: the comparison is not vacuous
    assert total > (20 if resolution != "worst" else 10)
    if resolution != "worst":
        assert several > 0
    assert np.array_equal(eng.intact, sim.intact)
    np.testing.assert_array_equal(eng.n, sim.n_bonds)
    assert not np.any(~eng.intact & ~bonds.breakable), "a cluster bond broke"
