"""The YADE engine against the specimen and the reference solver (runs YADE for real)."""
import dataclasses
import subprocess

import numpy as np
import pytest

from geodem.engines import reference, yade
from geodem.errors import RunFailed

from .engine_cases import pair_case
from .yade_support import lattice_specimen, needs_yade, params_for

pytestmark = [pytest.mark.engine, needs_yade]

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


def _uniaxial(specimen):
    from geodem.loadcases import uniaxial_compression
    from .yade_support import loading_section
    return uniaxial_compression(specimen, loading_section())


@pytest.mark.parametrize("rest_length", ["IL0", "IL1"])
def test_bond_network_equals_specimen(tmp_path, rest_length):
    sp = lattice_specimen((3, 3, 3), rest_length=rest_length, cluster_every=5)
    lc = _uniaxial(sp)
    rd = yade.write(sp, lc, params_for(sp, lc), tmp_path / "run")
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
def test_single_bond_breaks_at_same_force(tmp_path, v, mode):
    sp, lc, params, k, L = pair_case(v)
    out = {}
    for name, eng in (("reference", reference), ("yade", yade)):
        rd = eng.write(sp, lc, params, tmp_path / name)
        if name == "reference":
            eng.run(rd, vtk=False)
        else:
            eng.run(rd)
        out[name] = eng.parse(rd)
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


def test_text_fields_do_not_execute(tmp_path):
    marker = tmp_path / "PWNED"
    payload = f"x'); import os; os.system('touch {marker}'); ('"
    code = f"__import__('os').system('touch {marker}')"
    sp, lc, params, k, L = pair_case(0.5, names=(code + "\n" + "{{ 7*7 }}", payload))
    scene = f'[run]\nname = "{payload}"\n# {code}\n'
    rd = yade.write(sp, lc, params, tmp_path / "run", scene_text=scene)
    text = (rd / "driver.py").read_text()
    assert "touch" not in text and "49" not in text
    res = yade.run(rd)
    assert res.finished and res.loadcase.measure.name == payload
    assert not marker.exists()


def test_unknown_params_key_is_refused_by_the_runtime(tmp_path):
    import json
    sp, lc, params, k, L = pair_case(0.5)
    rd = yade.write(sp, lc, params, tmp_path / "run")
    d = json.loads((rd / "params.json").read_text())
    d["note"] = "__import__('os')"
    (rd / "params.json").write_text(json.dumps(d))
    with pytest.raises(RunFailed) as info:
        yade.run(rd)
    assert info.value.returncode == yade.EXIT_INPUT
    assert "params.json: unknown key(s) note" in info.value.log_tail


def test_failing_run_raises_run_failed_with_log(tmp_path):
    sp, lc, params, k, L = pair_case(0.5)
    rd = yade.write(sp, lc, params, tmp_path / "run")
    (rd / "specimen.npz").write_bytes(b"not an npz file")
    with pytest.raises(RunFailed) as info:
        yade.run(rd)
    err = info.value
    assert err.returncode not in (None, 0)
    assert str(rd.resolve()) in str(err)
    assert "Traceback" in err.log_tail or "error" in err.log_tail.lower()
    assert not (rd / "result.json").exists()


def test_input_error_raises_run_failed(tmp_path):
    sp, lc, params, k, L = pair_case(0.5)
    lc = dataclasses.replace(lc, measure=dataclasses.replace(lc.measure, name="no such group"))
    rd = yade.write(sp, lc, params, tmp_path / "run")
    with pytest.raises(RunFailed) as info:
        yade.run(rd)
    assert info.value.returncode == yade.EXIT_INPUT
    assert "no such group" in info.value.log_tail


def test_hand_run_then_geodem_finish(tmp_path):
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
    res = yade.parse(rd)
    assert res.metrics["bonds_broken_tension"] == 1 and res.metrics["engine"] == "yade"
