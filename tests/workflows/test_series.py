"""geodem series: a scene over seeds, and the statistics of its metrics."""
import math

import pandas as pd
import pytest

from geodem.workflows.tables import metric_statistics


def test_statistics_of_hand_values():
    """mean, sample sd, min/max and the t interval of the mean; non-numbers, None, bools
    and non-finite values are left out per metric."""
    rows = [{"E": 1.0, "s": "ok", "q": True, "c": None}, {"E": 2.0, "c": 5.0},
            {"E": 3.0, "c": float("nan")}]
    st = metric_statistics(rows)
    assert set(st) == {"E", "c"}
    e = st["E"]
    half = 4.302652729911275 / math.sqrt(3)         # t(0.975, 2) sd / sqrt(n), sd = 1
    assert (e["n"], e["mean"], e["std"], e["min"], e["max"]) == (3, 2.0, 1.0, 1.0, 3.0)
    assert (e["ci_low"], e["ci_high"]) == pytest.approx((2 - half, 2 + half))
    assert st["c"] == {"n": 1, "mean": 5.0, "std": None, "min": 5.0, "max": 5.0,
                       "ci_low": None, "ci_high": None}


def test_a_two_seed_series_runs_resumes_and_refuses_bad_input(tmp_path, small_rock_scene,
                                                              capsys):
    from geodem.cli.main import main
    out = tmp_path / "series"
    argv = ["series", str(small_rock_scene), "--seeds", "2", "-o", str(out), "--quiet"]
    assert main(argv) == 0
    table = pd.read_csv(out / "series_table.csv")
    assert table["run.seed"].tolist() == [1, 2] and table["name"].tolist() == ["seed_1",
                                                                              "seed_2"]
    summary = pd.read_csv(out / "series_summary.csv").set_index("metric")
    peaks = [pd.read_json(out / f"seed_{k}" / "result.json", typ="series")["peak_stress_Pa"]
             for k in (1, 2)]
    assert summary.loc["peak_stress_Pa", "mean"] == pytest.approx(sum(peaks) / 2, rel=1e-5)
    assert "| peak_stress_Pa | 2 |" in (out / "series_summary.md").read_text()
    capsys.readouterr()
    stamp = (out / "seed_1" / "result.json").stat().st_mtime_ns
    assert main(argv) == 0                                  # resumed: nothing reruns
    assert (out / "seed_1" / "result.json").stat().st_mtime_ns == stamp
    # other settings in the same folder: the finished runs are not taken for them
    capsys.readouterr()
    argv2 = [a for a in argv if a != "--quiet"] + ["--set", "test.strain_rate=9"]
    assert main(argv2) == 0
    assert "2 finished with another scene, settings or engine: run again" in \
        capsys.readouterr().out
    assert (out / "seed_1" / "result.json").stat().st_mtime_ns != stamp
    assert "strain_rate = 9.0" in (out / "seed_1" / "scene.toml").read_text()
    for extra, word in ((["--set", "run.seed=4"], "--seeds"), (["--set", "nokey"], "--set"),
                        (["--set", "test.frame=machine"], "test.frame")):
        assert main(["series", str(small_rock_scene), "--seeds", "2", "-o",
                     str(tmp_path / "bad")] + extra) == 2
        assert word in capsys.readouterr().err
        assert not (tmp_path / "bad").exists()
    assert main(["series", str(small_rock_scene), "--seeds", "0", "-o",
                 str(tmp_path / "bad")]) == 2
