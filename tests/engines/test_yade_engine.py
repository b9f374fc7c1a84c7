"""The YADE engine against the specimen and the reference solver (runs YADE for real)."""
import dataclasses
import subprocess

import numpy as np
import pytest

from geodem.runtime.loop import EXIT_INPUT
from geodem.workflows.execute import read_result, run_written
from geodem.engines import reference, yade
from geodem.errors import RunFailed
from geodem.geometry import Box
from geodem.specimen import Bonds, Particles, Specimen
from geodem.runtime.laws import contact_stiffness

from geodem.construct.lattice import E, lattice_specimen

pytestmark = [pytest.mark.engine, pytest.mark.yade]

NETWORK_SCRIPT = """
import os, sys
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from yade import *
import geodem_yade
from geodem_runtime import contract, loop
lc, params = contract.read_inputs(HERE)
run = geodem_yade.YadeBackend(loop.load_specimen(HERE), lc, params)
O.step()
i, j, kn, rest = geodem_yade.bond_network()
np.savez(os.path.join(HERE, "network.npz"), i=i, j=j, kn=kn, rest=rest,
         f0=np.array([O.forces.f(k) for k in range(run.n)]))
"""


def _uniaxial(specimen, loading_section):
    from geodem.loadcases import uniaxial_compression
    return uniaxial_compression(specimen, loading_section())


@pytest.mark.parametrize("rest_length", ["IL0", "IL1"])
def test_bond_network_equals_specimen(tmp_path, rest_length, params_for, loading_section):
    sp = lattice_specimen((3, 3, 3), rest_length=rest_length, cluster_every=5)
    lc = _uniaxial(sp, loading_section)
    rd = yade.write(sp, lc, params_for(sp), tmp_path / "run")
    (rd / "network.py").write_text(NETWORK_SCRIPT)
    setup = yade.find_yade()
    proc = subprocess.run([setup.python, str(rd / "network.py")], cwd=rd, env=setup.env(),
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr[-2000:]
    net = np.load(rd / "network.npz")
    b = sp.bonds
    order = np.lexsort((b.j, b.i))
    assert len(net["i"]) == len(b)          # none missing, none extra
    np.testing.assert_array_equal(net["i"], b.i[order])
    np.testing.assert_array_equal(net["j"], b.j[order])
    np.testing.assert_allclose(net["kn"], b.stiffness[order], rtol=1e-12, atol=0)
    np.testing.assert_allclose(net["rest"], b.rest_length[order], rtol=1e-12, atol=0)
    assert (~b.breakable).any() and (b.stiffness > b.stiffness.min() * 4).any()  # clusters
    if rest_length == "IL0":
        # Relaxed bonds: no force at t = 0 (only roundoff of r_i + r_j - unp).
        assert np.abs(net["f0"]).max() < 1e-6 * b.f_tension.min()


@pytest.mark.parametrize("v,mode", [(0.5, "tension"), (-0.5, "compression")])
def test_single_bond_breaks_at_same_force(tmp_path, v, mode, pair_case):
    sp, lc, params, k, L = pair_case(v)
    out = dict(zip(("reference", "yade"), _both(tmp_path, sp, lc, params)))
    br_ref, br_y = out["reference"].breaks, out["yade"].breaks
    assert len(br_ref) == len(br_y) == 1
    assert br_ref["mode"][0] == br_y["mode"][0] == mode
    assert br_ref["step"][0] == br_y["step"][0]
    # The force at the break, from the prescribed motion: just past the strength.
    step = int(br_y["step"][0])
    dt = params.timestep_s
    f = k * (L - (L + v * step * dt))
    strength = sp.bonds.f_tension[0] if mode == "tension" else sp.bonds.f_compression[0]
    assert strength <= abs(f) <= strength + k * abs(v) * dt * 1.000001
    # Same recorded force history in both engines, to roundoff, up to the break.
    h_r, h_y = out["reference"].history, out["yade"].history
    pre = h_r["step"] < step
    np.testing.assert_allclose(h_y["axial_force_N"][pre], h_r["axial_force_N"][pre],
                               rtol=1e-9, atol=1e-9 * strength)


def _both(tmp_path, sp, lc, params):
    """The parsed results of the reference solver and of YADE on the same inputs."""
    out = {}
    for name, eng in (("reference", reference.ENGINE), ("yade", yade.ENGINE)):
        rd = eng.write(sp, lc, params, tmp_path / name)
        run_written(eng, rd, vtk=False)
        out[name] = read_result(eng, rd)
    return out["reference"], out["yade"]


def _same_breaks(a, b):
    cols = ["step", "bond", "mode"]
    assert a.breaks[cols].values.tolist() == b.breaks[cols].values.tolist()


@pytest.mark.parametrize("broken_contact", ["surface", "rest_length"])
@pytest.mark.parametrize("v", [0.5, -0.5])
def test_broken_pair_contact_agrees(tmp_path, v, broken_contact, pair_case):
    """The IL0 pair (L < r_i + r_j) past its break: the contact that replaces the bond.

    Every step is recorded. The row of step n + 1 holds the forces of step n;
    the bond broke at the start of step ``brk``, and in both engines its pair
    is a contact already in that step's forces: ``k_ij max(0, ref - d)`` with
    ``ref = r_i + r_j`` (surface) or ``min(L, r_i + r_j)`` (rest_length).
    Pulled: the rest-length contact is off at once (d > L), the surface one
    pushes hard (d < r_i + r_j); pushed: the rest-length contact carries on
    where the bond stopped, the surface one jumps.
    """
    sp, lc, params, k, L = pair_case(v)
    params = dataclasses.replace(params, broken_contact=broken_contact)
    lc = dataclasses.replace(lc, record_interval=1)
    ref_res, y_res = _both(tmp_path, sp, lc, params)
    _same_breaks(ref_res, y_res)
    assert len(y_res.breaks) == 1
    brk = int(y_res.breaks["step"][0])
    h_r, h_y = ref_res.history, y_res.history
    np.testing.assert_array_equal(h_y["step"], h_r["step"])
    assert h_r["step"].iloc[-1] >= brk + 1             # the history goes past the break
    strength = max(sp.bonds.f_tension[0], sp.bonds.f_compression[0])
    np.testing.assert_allclose(h_y["axial_force_N"], h_r["axial_force_N"], rtol=1e-6,
                               atol=1e-9 * strength)
    rs = float(sp.particles.radius.sum())
    d = L + v * brk * params.timestep_s                # the top particle moves at v
    ref = min(L, rs) if broken_contact == "rest_length" else rs
    expected = contact_stiffness(E, 0.5 * rs) * max(0.0, ref - d)
    for h in (h_r, h_y):
        f = h["axial_force_N"][h["step"] == brk + 1].iloc[0]
        assert f == pytest.approx(expected, rel=1e-9, abs=1e-9 * strength)
    if v > 0:
        assert (expected == 0.0) == (broken_contact == "rest_length")


def _chain_case(pair_case, params_for, v, strength, interval, resolution, broken_contact,
                max_strain=0.005):
    """Six IL0 particles in a line along z (radii 1 and 1.1 mm, L = 2.05 mm), the ends
    moved as pair_case's; bond b has pair_case's strengths times ``strength[b]``."""
    _, lc, _, _, _ = pair_case(v)
    s = np.asarray(strength, float)
    n = len(s) + 1
    r = np.where(np.arange(n) % 2 == 0, 1e-3, 1.1e-3)
    L = 2.05e-3
    pos = np.zeros((n, 3))
    pos[:, 2] = np.arange(n) * L
    rij = 0.5 * (r[:-1] + r[1:])
    area = np.pi * rij ** 2
    bonds = Bonds(np.arange(n - 1), np.arange(1, n), np.full(n - 1, L), 0.5 * np.pi * E * rij,
                  845e6 * area * s, 2600e6 * area * s, np.ones(n - 1, bool))
    rm = r.max()
    box = Box(lower_corner=(-rm,) * 3, size=(2 * rm, 2 * rm, (n - 1) * L + 2 * rm))
    sp = Specimen(Particles(pos, r, 2650.0), bonds, box, {})
    g0, g1 = lc.groups
    lc = dataclasses.replace(
        lc, groups=(dataclasses.replace(g0, particles=(0,)),
                    dataclasses.replace(g1, particles=(n - 1,))),
        measure=dataclasses.replace(lc.measure, length_m=(n - 1) * L),
        stop=dataclasses.replace(lc.stop, rule="max_strain", max_strain=max_strain),
        strain_rate_per_s=abs(v) / ((n - 1) * L))
    params = params_for(sp, alpha=0.0, interval=interval, resolution=resolution,
                         broken_contact=broken_contact)
    return sp, lc, params


@pytest.mark.parametrize("broken_contact", ["surface", "rest_length"])
def test_worst_resolution_agrees(tmp_path, broken_contact, pair_case, params_for):
    """A chain pulled apart, checked every 50 steps: at the first check where bonds are
    over strength, three are (bonds 1, 2, 3; bond 2 the weakest). "all" breaks the
    three, "worst" only bond 2, after which the chain is unloaded and nothing else
    breaks. YADE and the reference break the same bonds at the same steps and record
    the same forces."""
    strength = (1.0, 0.975, 0.96, 0.97, 1.0)
    got = {}
    for res in ("all", "worst"):
        sp, lc, params = _chain_case(pair_case, params_for, 0.5, strength, 50, res,
                                     broken_contact)
        ref_res, y_res = _both(tmp_path / res, sp, lc, params)
        _same_breaks(ref_res, y_res)
        h_r, h_y = ref_res.history, y_res.history
        np.testing.assert_array_equal(h_y["step"], h_r["step"])
        peak = np.abs(h_r["axial_force_N"]).max()
        np.testing.assert_allclose(h_y["axial_force_N"], h_r["axial_force_N"], rtol=1e-6,
                                   atol=1e-6 * peak)
        got[res] = y_res.breaks
    first = got["all"]["step"][0]
    assert got["all"]["bond"][got["all"]["step"] == first].tolist() == [1, 2, 3]
    assert got["worst"]["bond"].tolist() == [2] and got["worst"]["step"][0] == first
    if broken_contact == "surface":
        # the overlapping pairs left by the three breaks push their neighbours apart
        assert len(got["all"]) == 5
    else:
        assert len(got["all"]) == 3


def test_text_fields_do_not_execute(tmp_path, pair_case):
    marker = tmp_path / "PWNED"
    payload = f"x'); import os; os.system('touch {marker}'); ('"
    code = f"__import__('os').system('touch {marker}')"
    sp, lc, params, k, L = pair_case(0.5, names=(code + "\n" + "{{ 7*7 }}", payload))
    scene = f'[run]\nname = "{payload}"\n# {code}\n'
    rd = yade.write(sp, lc, params, tmp_path / "run", scene_text=scene)
    text = (rd / "driver.py").read_text()
    assert "touch" not in text and "49" not in text
    res = run_written(yade.ENGINE, rd)
    assert res.finished and res.loadcase.measure.name == payload
    assert not marker.exists()


def test_unknown_params_key_is_refused_by_the_runtime(tmp_path, pair_case):
    import json
    sp, lc, params, k, L = pair_case(0.5)
    rd = yade.write(sp, lc, params, tmp_path / "run")
    d = json.loads((rd / "params.json").read_text())
    d["note"] = "__import__('os')"
    (rd / "params.json").write_text(json.dumps(d))
    with pytest.raises(RunFailed) as info:
        run_written(yade.ENGINE, rd)
    assert info.value.returncode == EXIT_INPUT
    assert "params.json: unknown key(s) note" in info.value.log_tail


def test_failing_run_raises_run_failed_with_log(tmp_path, pair_case):
    sp, lc, params, k, L = pair_case(0.5)
    rd = yade.write(sp, lc, params, tmp_path / "run")
    (rd / "specimen.npz").write_bytes(b"not an npz file")
    with pytest.raises(RunFailed) as info:
        run_written(yade.ENGINE, rd)
    err = info.value
    # an unreadable specimen is an input error: the driver's exit code for it, its one
    # line (measured: "geodem_yade: input error: Cannot load file containing pickled
    # data when allow_pickle=False", numpy's words after the colon), no traceback
    assert err.returncode == EXIT_INPUT
    assert str(err).startswith(f"the YADE driver rejected its input (exit code {EXIT_INPUT})")
    assert str(rd.resolve()) in str(err)
    assert "geodem_yade: input error: " in err.log_tail
    assert "Traceback" not in err.log_tail
    assert not (rd / "result.json").exists()


def test_input_error_raises_run_failed(tmp_path, pair_case):
    sp, lc, params, k, L = pair_case(0.5)
    lc = dataclasses.replace(lc, measure=dataclasses.replace(lc.measure, name="no such group"))
    rd = yade.write(sp, lc, params, tmp_path / "run")
    with pytest.raises(RunFailed) as info:
        run_written(yade.ENGINE, rd)
    assert info.value.returncode == EXIT_INPUT
    assert "no such group" in info.value.log_tail


def test_hand_run_then_geodem_finish(tmp_path, pair_case):
    """The README's hand route: python3 driver.py, then geodem finish writes result.json."""
    import sys
    sp, lc, params, k, L = pair_case(0.5)
    rd = yade.write(sp, lc, params, tmp_path / "run")
    setup = yade.find_yade()
    proc = subprocess.run(yade.command(rd, setup), cwd=rd, env=setup.env(),
                          capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert (rd / "status.json").exists() and not (rd / "result.json").exists()
    out = subprocess.run([sys.executable, "-m", "geodem", "finish", str(rd)],
                         capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    res = read_result(yade.ENGINE, rd)
    assert res.metrics["bonds_broken_tension"] == 1 and res.metrics["engine"] == "yade"
