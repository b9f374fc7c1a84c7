"""No silently wrong numbers: what a run reuses, applies, refuses and reports.

Each test reproduces a run that used to exit 0 with a confident, wrong
result, on a 150-particle version of the granite UCS example.
"""
import json

import numpy as np
import pytest

from geodem.cli.common import EXIT_NO_RESULT
from geodem.cli.main import main
from geodem.errors import SceneError
from geodem.specimen import Specimen
from geodem.workflows.run import build_key
from geodem.scene.schema import load_scene, parse_set


def _run(scene, out, *sets, expect=0):
    """``geodem run scene -o out --quiet --set ...``: its result.json (None where it wrote
    none), the command's exit code asserted to be ``expect``."""
    args = ["run", str(scene), "-o", str(out), "--quiet"]
    for s in sets:
        args += ["--set", s]
    code = main(args)
    assert code == expect, f"exit code {code}, expected {expect}"
    return json.loads((out / "result.json").read_text()) if (out / "result.json").exists() \
        else None


@pytest.fixture(scope="module")
def bonded(finished_small_run):
    """(scene file, run directory) of one finished small run: its specimen.npz is a source."""
    return finished_small_run


def test_the_cache_key_covers_the_solver_but_not_the_thread_count(small_rock_scene):
    key = lambda *s: build_key(load_scene(small_rock_scene, parse_set(list(s))),  # noqa: E731
                               small_rock_scene.parent)
    assert key() != key("solver.timestep_safety=0.9")
    assert key() != key("solver.local_damping=0.5")
    assert key() == key("solver.threads=2")


def test_a_reused_specimen_is_said_so(small_rock_scene, tmp_path, capsys):
    out = tmp_path / "run"
    m1 = _run(small_rock_scene, out)
    assert m1["specimen"]["reused"] is False
    assert main(["run", str(small_rock_scene), "-o", str(out)]) == 0
    m2 = json.loads((out / "result.json").read_text())
    assert m2["specimen"]["reused"] is True
    printed = capsys.readouterr()
    assert "reusing the specimen" in printed.err
    # one run beside the paper's numbers: the table says a seed is an anecdote
    assert "one seed" in printed.out and "geodem series" in printed.out
    # another time step packs another specimen: not reused
    # (on the specimen packed at this step the stress does not fall to half its
    # maximum by the scene's max_strain -- measured: 149 MPa, 6 bonds broken -- so
    # the run has no result and exits 3; what is checked here is the specimen)
    m3 = _run(small_rock_scene, out, "solver.timestep_safety=0.3", expect=EXIT_NO_RESULT)
    assert m3["status"] == "no_failure"
    assert m3["specimen"]["reused"] is False
    assert m3["specimen"]["build_key"] != m1["specimen"]["build_key"]


def test_a_bonded_source_takes_the_scenes_bond_properties(bonded, tmp_path):
    scene, run = bonded
    src = f'specimen.source="{run / "specimen.npz"}"'
    base = json.loads((run / "result.json").read_text())
    weak = _run(scene, tmp_path / "weak", src, 'material.tensile_strength="300 MPa"')
    assert weak["peak_stress_Pa"] < 0.8 * base["peak_stress_Pa"]
    sp = Specimen.load(tmp_path / "weak" / "specimen.npz")
    orig = Specimen.load(run / "specimen.npz")
    assert np.array_equal(sp.bonds.i, orig.bonds.i)
    rij = 0.5 * (sp.particles.radius[sp.bonds.i] + sp.particles.radius[sp.bonds.j])
    assert np.allclose(sp.bonds.f_tension, 300e6 * np.pi * rij ** 2, rtol=1e-12)
    stiff = _run(scene, tmp_path / "stiff", src, 'material.youngs_modulus="700 GPa"')
    assert stiff["youngs_modulus_Pa"] > 1.2 * base["youngs_modulus_Pa"]
    sp2 = Specimen.load(tmp_path / "stiff" / "specimen.npz")
    assert np.allclose(sp2.bonds.stiffness, 2 * orig.bonds.stiffness, rtol=1e-12)
    # the run directory records the packing that made the source, not [packing] of the scene
    text = (tmp_path / "weak" / "scene.toml").read_text()
    assert "specimen.source" in text.splitlines()[0]


def test_a_bonded_source_refuses_another_network(bonded, tmp_path):
    scene, run = bonded
    src = f'specimen.source="{run / "specimen.npz"}"'
    for key in ("bonds.tolerance=0.05", "clusters.free_fraction=0.5", "clusters.enabled=false"):
        with pytest.raises(SceneError, match=key.split("=")[0]):
            from geodem.construct.specimen import build_specimen
            build_specimen(load_scene(scene, parse_set([src, key])), scene.parent)
    # ... and through the command: one line, exit 2, no run directory contents
    assert main(["run", str(scene), "-o", str(tmp_path / "x"), "--quiet", "--set", src,
                 "--set", "bonds.tolerance=0.05"]) == 2
    assert not (tmp_path / "x" / "result.json").exists()


def test_rebond_keeps_the_sources_shape(bonded, tmp_path):
    scene, run = bonded
    m = _run(scene, tmp_path / "rb", f'specimen.source="{run / "specimen.npz"}"',
             "specimen.rebond=true", "bonds.tolerance=0.0", expect=EXIT_NO_RESULT)
    # overlapping pairs only: fewer bonds, and 150 particles then make a floppy network
    # (bond coordination 5.1) that does not fail by the scene's max_strain (measured:
    # 47 MPa at most, one bond broken by 1.2 % strain): no result, exit 3
    assert m["status"] == "no_failure" and m["n_bonds"] < json.loads(
        (run / "result.json").read_text())["n_bonds"]


def test_il1_with_gap_bonds_is_refused():
    from geodem.scene.schema import scene_from_dict
    with pytest.raises(SceneError, match="bonds.tolerance"):
        scene_from_dict({"material": {"preset": "granite"},
                         "bonds": {"rest_length": "IL1", "tolerance": 0.03}})


def test_bonds_beyond_their_strength_at_t0_are_counted():
    from geodem.construct.specimen import _over_strength_warning
    from geodem.construct.bonding import make_bonds
    from geodem.specimen import Particles
    pos = np.array([[0, 0, 0], [1.9e-3, 0, 0], [0, 1.995e-3, 0]])
    parts = Particles(pos, np.full(3, 1e-3), 2650.0)
    b = make_bonds(pos, parts.radius, 350e9, 845e6, 2600e6, "IL1",
                   pairs=(np.array([0, 0]), np.array([1, 2])))
    w = _over_strength_warning(b, parts)   # 5 % overlap > 2 R_mC / E_b = 1.5 %; 0.25 % is not
    assert w.startswith("1 of 2 breakable bonds")


def test_a_specimen_that_does_not_fail_is_no_result(bonded, tmp_path, capsys):
    scene, run = bonded
    m = _run(scene, tmp_path / "r", f'specimen.source="{run / "specimen.npz"}"',
             'material.tensile_strength="20 GPa"', 'material.compressive_strength="60 GPa"',
             "test.max_strain=0.002", "test.strain_rate=5", expect=EXIT_NO_RESULT)
    assert m["status"] == "no_failure" and m["peak_stress_Pa"] is None
    assert m["breakage_strain"] is None and m["max_stress_Pa"] > 0
    assert m["bonds_broken_tension"] + m["bonds_broken_compression"] == 0
    captured = capsys.readouterr()
    assert "did not fail" in captured.err and "C0 [MPa]" not in captured.out


def test_a_specimen_failed_before_loading_is_no_result(small_rock_scene, tmp_path, capsys):
    # IL1 on a packing relaxed at a mean overlap of 5e-3: pairs overlapping
    # more than 2 R_mC / E_b = 1.5 % of r start beyond their strength.
    m = _run(small_rock_scene, tmp_path / "r", "bonds.rest_length=IL1", "bonds.tolerance=0",
             expect=EXIT_NO_RESULT)
    assert m["status"] == "failed_before_loading" and m["stop_reason"] == m["status"]
    assert m["peak_stress_Pa"] is None and m["youngs_modulus_Pa"] is None
    assert m["steps"] == 5000        # stopped after settling, without loading
    assert m["bonds_broken_before_loading"] > 0.05 * m["n_breakable_bonds"]
    assert any("beyond their strength" in w for w in m["warnings"])
    assert "before the loading" in capsys.readouterr().err


def test_two_particles_are_no_specimen(tmp_path, capsys, examples_dir):
    assert main(["run", str(examples_dir / "granite_ucs.toml"), "-o", str(tmp_path / "r"),
                 "--quiet", "--set", "packing.n_particles=2"]) == 2
    assert "test.end_layer" in capsys.readouterr().err
    assert not (tmp_path / "r" / "result.json").exists()


def test_a_hand_edited_cached_specimen_is_rebuilt_not_reused(small_rock_scene, tmp_path,
                                                             capsys):
    """Halving the bonds' tensile strength in runs/X/specimen.npz used to be reused as 'built
    from the same scene' (C0 166 -> 77 MPa, scene.toml still 845 MPa)."""
    out = tmp_path / "run"
    m1 = _run(small_rock_scene, out)
    sp = Specimen.load(out / "specimen.npz")
    sp.bonds.f_tension[:] *= 0.5
    sp.save(out / "specimen.npz")
    m2 = _run(small_rock_scene, out)
    assert m2["specimen"]["reused"] is False
    assert "reusing the specimen" not in capsys.readouterr().err
    assert m2["specimen"]["fingerprint"] == m1["specimen"]["fingerprint"]


def test_a_folder_of_the_users_with_a_specimen_file_is_not_cleared(bonded, tmp_path, capsys):
    """A folder that holds a specimen.npz (a packing copied in) is no run directory: a run
    used to delete the user's .png and .vtu there and overwrite specimen.npz, exit 0."""
    _, run = bonded
    mine = tmp_path / "mywork"
    mine.mkdir()
    (mine / "specimen.npz").write_bytes((run / "specimen.npz").read_bytes())
    (mine / "my_figure.png").write_bytes(b"png")
    (mine / "my_packing.vtu").write_bytes(b"vtu")
    code = main(["run", str(run / "scene.toml"), "-o", str(mine), "--quiet"])
    assert code == 2 and "no geodem run directory" in capsys.readouterr().err
    assert sorted(p.name for p in mine.iterdir()) == ["my_figure.png", "my_packing.vtu",
                                                     "specimen.npz"]
    assert (mine / "specimen.npz").read_bytes() == (run / "specimen.npz").read_bytes()


def test_a_batch_refuses_a_folder_with_the_users_summary(small_rock_scene, tmp_path, capsys):
    """`geodem batch -o DIR` overwrote the user's DIR/summary.csv."""
    out = tmp_path / "mine"
    out.mkdir()
    (out / "summary.csv").write_text("my,numbers\n1,2\n")
    table = tmp_path / "table.csv"
    table.write_text("name,run.seed\na,1\n")
    code = main(["batch", str(small_rock_scene), "--table", str(table), "-o", str(out),
                 "--quiet"])
    assert code == 2 and "no geodem study folder" in capsys.readouterr().err
    assert (out / "summary.csv").read_text() == "my,numbers\n1,2\n"
    assert sorted(p.name for p in out.iterdir()) == ["summary.csv"]


def test_a_strength_without_its_unit_is_warned_about_and_fails_at_onset(bonded, tmp_path,
                                                                         capsys):
    """`material.tensile_strength=845` (845 Pa) broke 81 % of the bonds at 2e-5 strain and
    was reported 'ok' with E 6.2 MPa, C0 0.54 MPa and a breakage strain of 5.86 % in a run
    that ended at 1.2 %."""
    scene, run = bonded
    out = tmp_path / "ts845"
    code = main(["run", str(scene), "-o", str(out), "--quiet",
                 "--set", f'specimen.source="{run / "specimen.npz"}"',
                 "--set", "material.tensile_strength=845"])
    err = capsys.readouterr().err
    assert "material.tensile_strength = 845" in err and "did you mean 845 MPa?" in err
    assert code == EXIT_NO_RESULT and "failed at the onset of the loading" in err
    m = json.loads((out / "result.json").read_text())
    assert m["status"] == "failed_at_onset"
    assert m["youngs_modulus_Pa"] is None and m["peak_stress_Pa"] is None
    assert m["breakage_strain"] is None


def test_a_modulus_above_what_the_bonds_can_give_is_no_result(bonded):
    """E above the affine (Voigt) bound of the bonds and contacts is impossible: a packing
    pushed through its walls gave 475 GPa from bonds of E_b = 350 GPa, 'status ok'."""
    from geodem.analysis import results
    _, run = bonded
    m = json.loads((run / "result.json").read_text())
    assert 0 < m["youngs_modulus_mid_Pa"] < m["youngs_modulus_bound_Pa"]
    assert 0 < m["youngs_modulus_Pa"] < m["youngs_modulus_bound_Pa"]
    res = results.parse_run_dir(run)
    fake = dict(m, youngs_modulus_mid_Pa=1.2 * m["youngs_modulus_bound_Pa"], status="ok",
                warnings=[])
    results._check_modulus_bound(fake, res.specimen(), res.loadcase, res.params)
    assert fake["status"] == "impossible_modulus"
    assert "affine bound" in fake["warnings"][-1]


def test_result_json_names_the_accuracy_preset(bonded, tmp_path):
    """result.json did not say which accuracy preset (speed against error) a run used."""
    from geodem.analysis import results
    _, run = bonded
    assert json.loads((run / "result.json").read_text())["accuracy_preset"] is None
    (tmp_path / "scene.toml").write_text('[solver]\naccuracy = "balanced"\n')
    assert results._accuracy_preset(tmp_path) == "balanced"


def test_a_failure_before_the_loading_names_the_confining_ramp():
    """triaxial.confinement = 1 GPa broke the bonds during the confining ramp, and the message
    said 'while it settled (bonds beyond their strength at t = 0?)'."""
    from geodem.workflows.run import status_message
    m = {"status": "failed_before_loading", "bonds_broken_before_loading": 900,
         "n_breakable_bonds": 1000, "confinement_Pa": 1e9}
    assert "confined to sigma_3 = 1000 MPa" in status_message(m)
    assert "while it settled (bonds" in status_message(dict(m, confinement_Pa=0.0))
