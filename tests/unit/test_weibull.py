"""Weibull statistics (geodem.analysis.weibull): Eq. 11 and the two fits."""
import numpy as np
import pytest

from geodem.analysis.weibull import (survival_probabilities, weibull_least_squares, weibull_max_likelihood)


def test_survival_probabilities_rank_by_eq_11():
    x, ps = survival_probabilities([30.0, 10.0, 20.0])
    assert x.tolist() == [10.0, 20.0, 30.0]
    assert ps.tolist() == pytest.approx([0.75, 0.5, 0.25])


@pytest.mark.parametrize("m, s0", [(2.5, 60.0), (8.0, 1.3e8)])
def test_both_fits_recover_synthetic_weibull_samples_within_3_percent(m, s0):
    x = s0 * np.random.default_rng(7).weibull(m, 2000)
    ls = weibull_least_squares(x)
    ml = weibull_max_likelihood(x)
    for fit in (ls, ml):
        assert fit["modulus"] == pytest.approx(m, rel=0.03)
        assert fit["sigma_0"] == pytest.approx(s0, rel=0.03)
    assert ls["r_squared"] > 0.99 and ls["n"] == ml["n"] == 2000
    lo, hi = ml["modulus_ci"]
    assert lo < m < hi and hi - lo < 0.2 * m
    lo, hi = ml["sigma_0_ci"]
    assert lo < s0 < hi


def test_the_ml_intervals_cover_the_truth_about_95_percent_of_the_time():
    """20 strengths a series, as the paper's stones: 200 series, coverage of m."""
    rng = np.random.default_rng(3)
    hits = sum(lo < 2.5 < hi for lo, hi in
               (weibull_max_likelihood(50.0 * rng.weibull(2.5, 20))["modulus_ci"]
                for _ in range(200)))
    assert 0.85 <= hits / 200 <= 1.0


def test_bad_strengths_are_refused():
    with pytest.raises(ValueError, match="at least two"):
        weibull_least_squares([5.0])
    with pytest.raises(ValueError, match="finite and positive"):
        weibull_max_likelihood([5.0, -1.0, 3.0])
    with pytest.raises(ValueError, match="all values are equal"):
        weibull_max_likelihood([5.0, 5.0, 5.0])


def test_the_weibull_command_fits_a_csv_column_and_names_bad_input(tmp_path, capsys):
    import json

    import pandas as pd

    from geodem.cli.main import main
    x = 60e6 * np.random.default_rng(1).weibull(2.5, 2000)
    csv = tmp_path / "series.csv"
    pd.DataFrame({"sigma_char": x, "seed": range(len(x))}).to_csv(csv, index=False)
    png = tmp_path / "w.png"
    assert main(["weibull", str(csv), "--column", "sigma_char", "--png", str(png),
                 "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["least_squares"]["modulus"] == pytest.approx(2.5, rel=0.03)
    assert out["max_likelihood"]["sigma_0"] == pytest.approx(60e6, rel=0.03)
    assert png.stat().st_size > 0
    assert main(["weibull", str(csv), "--column", "p_min"]) == 2
    assert "no column 'p_min' (columns: sigma_char, seed)" in capsys.readouterr().err
    pd.DataFrame({"sigma_char": [1.0, -2.0, 3.0]}).to_csv(csv, index=False)
    png.unlink()
    assert main(["weibull", str(csv), "--column", "sigma_char", "--png", str(png)]) == 2
    assert "finite and positive" in capsys.readouterr().err and not png.exists()


def test_the_weibull_command_refuses_bad_options_before_fitting(tmp_path, capsys):
    import pandas as pd

    from geodem.cli.main import main
    csv = tmp_path / "t.csv"
    pd.DataFrame({"sigma/MPa": [50.0, 60.0, 70.0, 80.0]}).to_csv(csv, index=False)
    assert main(["weibull", str(csv), "--column", "sigma/MPa"]) == 0
    assert (tmp_path / "t.sigma_MPa.weibull.png").exists()
    capsys.readouterr()
    assert main(["weibull", str(csv), "--column", "sigma/MPa", "--png", "p.txt"]) == 2
    assert "must end in .png" in capsys.readouterr().err
    assert main(["weibull", str(csv), "--column", "sigma/MPa", "--confidence", "1.5"]) == 2
    assert "--confidence" in capsys.readouterr().err
    assert main(["weibull", str(tmp_path), "--column", "x"]) == 2
    assert "not a file" in capsys.readouterr().err
    lo, hi = weibull_max_likelihood([50.0, 60.0])["modulus_ci"]
    assert 0 < lo < hi


def test_the_weibull_command_fits_one_count_and_refuses_survivors_unless_asked(tmp_path,
                                                                               capsys):
    """The README's advice named table2.csv, which has no sigma_char_Pa column, and stones
    that did not fail dropped out silently: --where picks one count's rows of a series'
    summary.csv, a row without a strength is refused (survivors bias the fit) unless
    --drop-survivors, which says how many it left out."""
    import json

    from geodem.cli.main import main
    rng = np.random.default_rng(3)
    s = 50e6 * rng.weibull(3.0, 30)
    csv = tmp_path / "summary.csv"
    rows = [f"N{n}_{k},{n},{float(v)!r}" for k, (n, v) in enumerate(zip([300] * 10 + [700] * 20, s))]
    rows[12] = "N700_12,700,"                          # a stone that did not fail
    csv.write_text("job,stone.particles,sigma_char_Pa\n" + "\n".join(rows) + "\n")
    args = ["weibull", str(csv), "--column", "sigma_char_Pa", "--png", str(tmp_path / "w.png")]
    assert main(args + ["--where", "stone.particles=300", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["n"] == 10
    assert main(args + ["--where", "stone.particles=700"]) == 2
    assert "survivors" in capsys.readouterr().err
    assert main(args + ["--where", "stone.particles=700", "--drop-survivors"]) == 0
    assert "19 values (1 rows without one left out" in capsys.readouterr().out
    assert main(args + ["--where", "stone.particles=1000"]) == 2
    assert "no row has stone.particles = 1000" in capsys.readouterr().err
