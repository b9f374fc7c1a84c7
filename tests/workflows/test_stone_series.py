"""geodem series --stones: crushing strength statistics (the paper's Table 2)."""
from pathlib import Path

import pandas as pd
import pytest

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SCENE = EXAMPLES / "ballast_crushing.toml"


def test_a_three_stone_series_runs_resumes_and_writes_table2(tmp_path, capsys):
    """3 stones of 60 and 100 particles (packings of 350 made once per seed and shared
    by both counts): Table 2 with a Weibull fit per count and measure, the plots; a second
    call runs nothing again."""
    from geodem.cli.main import main
    scene = tmp_path / "stones.toml"
    scene.write_text(SCENE.read_text().replace("n_particles = 2000", "n_particles = 350")
                     .replace("particles = 500", "particles = 100"))
    out = tmp_path / "stones"
    argv = ["series", str(scene), "--stones", "3", "--particles", "100,60",
            "-j", "2", "-o", str(out), "--quiet"]
    # a packing too small for the largest count is refused with what to set; stone.particles
    # may be set: it is the count packing.n_particles is meant for
    assert main(argv + ["--set", "packing.n_particles=200"]) == 2
    err = capsys.readouterr().err
    assert "200 for its largest stones of 100" in err and "--set stone.particles=100" in err
    assert main(argv + ["--set", "packing.n_particles=200", "--set", "stone.particles=50",
                        "--set", "run.seed=2"]) == 2
    assert "run.seed is what a series varies" in capsys.readouterr().err
    assert main(argv) == 0
    t2 = pd.read_csv(out / "table2.csv")
    assert t2["n_particles"].tolist() == [60, 100] and (t2["n_stones"] == 3).all()
    for prefix in ("sigma", "p_min", "p_avg"):
        assert (t2[f"{prefix}_0_MPa"] > 0).all() and (t2[f"m_{prefix}"] > 0).all()
        assert ((t2[f"r2_{prefix}"] > 0) & (t2[f"r2_{prefix}"] <= 1)).all()
    runs = pd.read_csv(out / "summary.csv")
    assert len(runs) == 6 and set(runs["stone.particles"]) == {60, 100}
    # the seeds' packings are shared: one per seed, 350 particles
    packings = sorted((out / "packings").glob("seed_*/packing.npz"))
    assert len(packings) == 3
    from geodem.analysis.weibull import weibull_least_squares
    s = runs[runs["stone.particles"] == 100]["sigma_char_Pa"].to_numpy()
    assert t2.loc[1, "sigma_0_MPa"] == pytest.approx(
        weibull_least_squares(s)["sigma_0"] / 1e6, rel=1e-3)
    assert "| paper |" not in (out / "table2.md").read_text()    # no paper row for 60/100
    assert (out / "weibull_N60.png").exists() and (out / "weibull_N100.png").exists()
    capsys.readouterr()
    stamp = (out / "N60_seed1" / "result.json").stat().st_mtime_ns
    argv.remove("--quiet")
    assert main(argv) == 0
    assert "0 to run" in capsys.readouterr().out
    assert (out / "N60_seed1" / "result.json").stat().st_mtime_ns == stamp


@pytest.mark.parametrize("argv, field", [
    (["--stones", "1"], "--stones"),
    (["--stones", "3", "--particles", "300,x"], "--particles"),
    (["--stones", "3", "--particles", "2"], "--particles"),
    (["--seeds", "2", "--particles", "300"], "--particles"),
])
def test_bad_stone_series_input_is_refused_before_anything_runs(tmp_path, capsys, argv,
                                                               field):
    from geodem.cli.main import main
    out = tmp_path / "never"
    assert main(["series", str(SCENE), *argv, "-o", str(out)]) == 2
    assert field in capsys.readouterr().err
    assert not (out / "packings").exists()


def test_a_stone_series_needs_a_crushing_scene(tmp_path, capsys):
    from geodem.cli.main import main
    assert main(["series", str(EXAMPLES / "granite_ucs.toml"), "--stones", "3",
                 "-o", str(tmp_path / "x")]) == 2
    assert "crushing scene" in capsys.readouterr().err
