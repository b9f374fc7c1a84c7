"""What a new user lost or was silently given: refused runs that wiped results, folders
left behind, a user's files deleted beside a run, a packing target missed without a word
(the issue-30 trial's findings)."""
import json
import shutil

import numpy as np
import pytest

from geodem.cli.main import main


@pytest.fixture(scope="module")
def finished(finished_small_run):
    return finished_small_run


def _copy(run, to):
    shutil.copytree(run, to)
    return sorted(p.name for p in to.iterdir())


@pytest.mark.parametrize("bad", ["specimen.source=/nonexistent.npz", "test.end_layer=4"])
def test_a_refused_run_leaves_the_earlier_runs_results(finished, tmp_path, capsys, bad):
    """A run refused with exit 2 (a missing source, end layers gluing the specimen) had
    already cleared result.json, history.csv, the figures and scene.toml of the folder."""
    scene, run = finished
    rd = tmp_path / "rd"
    before = _copy(run, rd)
    assert main(["run", str(scene), "-o", str(rd), "--quiet", "--set", bad]) == 2
    assert sorted(p.name for p in rd.iterdir()) == before
    assert json.loads((rd / "result.json").read_text())["status"] == "ok"


def test_a_refused_run_leaves_no_folder(finished, tmp_path):
    scene, _ = finished
    assert main(["run", str(scene), "-o", str(tmp_path / "new"), "--quiet",
                 "--set", "test.end_layer=4"]) == 2
    assert not (tmp_path / "new").exists()


def test_a_rerun_keeps_the_users_own_files_beside_its_outputs(finished, tmp_path):
    """A rerun deleted every *.png and *.vtu of the folder, a user's plot and export too."""
    scene, run = finished
    rd = tmp_path / "rd"
    _copy(run, rd)
    (rd / "my_plot.png").write_bytes(b"png")
    (rd / "my_export.vtu").write_bytes(b"vtu")
    (rd / "failure.png").write_bytes(b"old")          # geodem's own: replaced
    assert main(["run", str(scene), "-o", str(rd), "--quiet"]) == 0
    assert (rd / "my_plot.png").read_bytes() == b"png"
    assert (rd / "my_export.vtu").read_bytes() == b"vtu"
    assert (rd / "failure.png").read_bytes() != b"old"


def test_geodem_stone_refuses_a_folder_of_the_users(tmp_path, examples_dir, capsys):
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "stone.png").write_bytes(b"mine")
    code = main(["stone", str(examples_dir / "ballast_crushing.toml"), "--shape-only",
                 "-o", str(mine)])
    assert code == 2 and "no geodem run directory" in capsys.readouterr().err
    assert (mine / "stone.png").read_bytes() == b"mine"
    assert main(["stone", str(examples_dir / "ballast_crushing.toml"), "--shape-only",
                 "-o", str(tmp_path / "new")]) == 0
    assert main(["stone", str(examples_dir / "ballast_crushing.toml"), "--shape-only",
                 "-o", str(tmp_path / "new")]) == 0      # its own folder: written again


def test_pack_does_not_overwrite_a_bonded_specimen(finished, tmp_path, capsys):
    scene, run = finished
    target = tmp_path / "specimen.npz"
    target.write_bytes((run / "specimen.npz").read_bytes())
    assert main(["pack", str(scene), "-o", str(target), "--quiet"]) == 2
    assert "no packing of geodem pack" in capsys.readouterr().err
    assert target.read_bytes() == (run / "specimen.npz").read_bytes()


def test_a_porosity_target_a_packing_cannot_hold_is_refused(finished, tmp_path, capsys):
    """target_porosity = 0.6 built 0.4375 and said nothing."""
    scene, _ = finished
    out = tmp_path / "p.npz"
    assert main(["pack", str(scene), "-o", str(out), "--quiet", "--set", "packing.stop=porosity",
                 "--set", "packing.target_porosity=0.6"]) == 2
    err = capsys.readouterr().err
    assert "packing.target_porosity: asked 0.6" in err and not out.exists()


@pytest.mark.parametrize("value", ["10 mm", "[1, 2]"])
def test_one_value_for_a_list_and_a_list_for_one_value_are_refused(finished, capsys, value):
    scene, _ = finished
    key = "packing.size" if value == "10 mm" else "test.max_strain"
    assert main(["scene", str(scene), "--set", f"{key}={value}"]) == 2
    err = capsys.readouterr().err
    assert key in err and ("must be a list" in err or "must be a single value" in err)
    assert "Traceback" not in err


def test_zero_processes_are_refused(finished, tmp_path):
    scene, _ = finished
    with pytest.raises(SystemExit) as exc:
        main(["series", str(scene), "--seeds", "1", "-j", "0", "-o", str(tmp_path / "s")])
    assert exc.value.code == 2 and not (tmp_path / "s").exists()


def test_weibull_plots_of_two_selections_are_two_files(tmp_path, capsys):
    table = tmp_path / "t.csv"
    rng = np.random.default_rng(1)
    rows = ["stone.particles,sigma_char_Pa"] + [f"{n},{x:.6g}" for n in (300, 700)
                                                for x in rng.weibull(3, 12) * 5e7]
    table.write_text("\n".join(rows) + "\n")
    for n in (300, 700):
        assert main(["weibull", str(table), "--column", "sigma_char_Pa",
                     "--where", f"stone.particles={n}"]) == 0
    pngs = sorted(p.name for p in tmp_path.glob("*.png"))
    assert len(pngs) == 2 and any("700" in p for p in pngs)
