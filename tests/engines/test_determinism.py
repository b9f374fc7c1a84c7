"""The same scene and seed give the same bits for any thread count (packing and runs).

Float sums over a ``prange`` depend on how the loop is split among threads;
the solver sums in fixed blocks (``integrate.BLOCK``) instead. Before that,
FIRE's power and |v|^2 sums made ``threads = 1`` and ``2`` pack differently.
"""
import numba
import numpy as np
import pytest

from geodem.workflows.execute import run_written
from geodem.construct.packing import pack
from geodem.scene.schema import scene_from_dict
from geodem.solver import fire, integrate

pytestmark = pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2,
                                reason="needs at least 2 numba threads (one core here)")


def _with_threads(n, fn, *args):
    old = numba.get_num_threads()
    numba.set_num_threads(n)
    try:
        return fn(*args)
    finally:
        numba.set_num_threads(old)


def test_block_sums_do_not_depend_on_the_thread_count():
    rng = np.random.default_rng(0)
    n = 10 * integrate.BLOCK + 17
    vel, force = rng.normal(size=(n, 3)), rng.normal(size=(n, 3)) * 1e3
    mass, group = rng.random(n) + 0.5, np.zeros(n, np.int32)
    one = _with_threads(1, fire.power, vel, force, group)
    two = _with_threads(2, fire.power, vel, force, group)
    assert one == two
    assert one[0] == pytest.approx(float(np.sum(vel * force)), rel=1e-12)
    e1 = _with_threads(1, integrate.kinetic_energy, vel, mass, group)
    e2 = _with_threads(2, integrate.kinetic_energy, vel, mass, group)
    assert e1 == e2 == pytest.approx(0.5 * float(np.sum(mass[:, None] * vel ** 2)), rel=1e-12)


def test_packing_is_bit_identical_for_one_and_two_threads(small_packing_scene):
    def packed(threads):
        d = dict(small_packing_scene, solver={"threads": threads})
        return pack(scene_from_dict(d), progress=False).specimen.particles

    a, b = packed(1), packed(2)
    assert a.pos.tobytes() == b.pos.tobytes()
    assert a.radius.tobytes() == b.radius.tobytes()


def test_a_bonded_run_is_bit_identical_for_one_and_two_threads(tmp_path):
    from geodem.construct.specimen import build_specimen
    from geodem.engines import reference
    from geodem.scene import compile as scene_compile
    from geodem.loadcases import loadcase_from_scene
    from geodem.scene.schema import dump_scene

    def scene(threads):
        return scene_from_dict({
            "run": {"name": "det", "seed": 5}, "solver": {"threads": threads},
            # weak bonds, so that the short run breaks some of them
            "material": {"preset": "granite", "tensile_strength": "150 MPa",
                         "compressive_strength": "450 MPa"},
            "packing": {"n_particles": 300, "size": ["6 mm", "6 mm", "12 mm"],
                        "record_interval": 500, "relax_tolerance": 1e-3},
            "bonds": {"tolerance": 0.03},
            "test": {"strain_rate": 50.0, "max_strain": 0.004, "record_interval": 100,
                     "settle_steps": 0, "vtk_strains": []}})

    histories = []
    for threads in (1, 2):
        sc = scene(threads)
        sp = build_specimen(sc)
        lc = loadcase_from_scene(sc, sp)
        rd = tmp_path / f"t{threads}"
        reference.write(sp, lc, scene_compile.params_from_scene(sc, sp, lc), rd, dump_scene(sc))
        histories.append(run_written(reference.ENGINE, rd, vtk=False).history)
    a, b = histories
    assert len(a) > 10 and a.equals(b)
    assert int(a["bonds_broken_tension"].iloc[-1]) > 0  # it got as far as breaking
