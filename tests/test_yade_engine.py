"""The YADE engine against the specimen and the reference solver (runs YADE for real)."""
import subprocess

import numpy as np
import pytest

from geodem.engines import reference, yade
from geodem.errors import RunFailed
from geodem.model import Bonds, Particles, Specimen

from .yade_support import E, lattice_specimen, needs_yade, params_for

pytestmark = [pytest.mark.engine, needs_yade]

NETWORK_SCRIPT = """
import os, sys
import numpy as np
HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
from yade import *
import geodem_yade
run = geodem_yade.Run(HERE)
run.build()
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
    prof = yade.profile()
    proc = subprocess.run([prof.python, str(rd / "network.py")], cwd=rd, env=prof.env(),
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


def _pair(rd_parent, v, alpha=0.0):
    """Two particles, one bond, pulled (v > 0) or pushed (v < 0) along z."""
    r = np.array([1e-3, 1.1e-3])
    pos = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 2.05e-3]])
    rij = r.mean()
    k = 0.5 * np.pi * E * rij
    L = 2.05e-3
    bonds = Bonds([0], [1], [L], [k], [845e6 * np.pi * rij ** 2],
                  [2600e6 * np.pi * rij ** 2], [True])
    sp = Specimen(Particles(pos, r, 2650.0), bonds, {"shape": "prism"}, {})
    lc = {"kind": "direct_tension" if v > 0 else "uniaxial_compression", "axis": 2,
          "groups": [{"name": "bottom", "particles": [0], "velocity": [0, 0, 0]},
                     {"name": "top", "particles": [1], "velocity": [0, 0, v]}],
          "platens": [],
          "measure": {"source": "group", "name": "top", "area_m2": np.pi * rij ** 2,
                      "length_m": L, "lateral_axes": [0, 1]},
          "stop": {"max_strain": 0.02, "drop_fraction": 0.5, "min_strain_after_peak": 0.0,
                   "max_steps": 20000, "require_breaks": False},
          "analysis": {"modulus_window": [0.1, 0.5], "crack_initiation_fraction": 0.005,
                       "dynamic_ratio": 1e-2, "quasi_static_limit": 1e-3, "vtk_strains": []},
          "record_interval": 10}
    params = params_for(sp, lc, alpha=alpha)
    return sp, lc, params, k, L


@pytest.mark.parametrize("v,mode", [(0.5, "tension"), (-0.5, "compression")])
def test_single_bond_breaks_at_same_force(tmp_path, v, mode):
    sp, lc, params, k, L = _pair(tmp_path, v)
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
    dt = params["timestep_s"]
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
    sp, lc, params, k, L = _pair(tmp_path, 0.5)
    lc["groups"][1]["name"] = payload
    lc["measure"]["name"] = payload
    lc["groups"][0]["name"] = code + "\n" + "{{ 7*7 }}"
    params["note"] = code
    scene = f'[run]\nname = "{payload}"\n# {code}\n'
    rd = yade.write(sp, lc, params, tmp_path / "run", scene_text=scene)
    text = (rd / "driver.py").read_text()
    assert "touch" not in text and "49" not in text
    res = yade.run(rd)
    assert res.finished
    assert not marker.exists()


def test_failing_run_raises_run_failed_with_log(tmp_path):
    sp, lc, params, k, L = _pair(tmp_path, 0.5)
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
    sp, lc, params, k, L = _pair(tmp_path, 0.5)
    lc["measure"]["name"] = "no such group"
    rd = yade.write(sp, lc, params, tmp_path / "run")
    with pytest.raises(RunFailed) as info:
        yade.run(rd)
    assert info.value.returncode == yade.EXIT_INPUT
    assert "no such group" in info.value.log_tail
