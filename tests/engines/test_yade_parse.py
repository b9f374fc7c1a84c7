"""The YADE parser on recorded outputs (tests/data/yade_pair_tension): no YADE needed."""
import shutil
from pathlib import Path

import pytest

from geodem.workflows.execute import read_result
from geodem.engines import yade
from geodem.errors import ParseError

DATA = Path(__file__).resolve().parents[1] / "data" / "yade_pair_tension"


@pytest.fixture
def run_dir(tmp_path):
    dst = tmp_path / "run"
    shutil.copytree(DATA, dst)
    return dst


def test_recorded_run_parses(run_dir):
    res = read_result(yade.ENGINE, run_dir)
    assert res.finished and res.status.engine == "yade"
    assert len(res.breaks) == 1 and res.breaks["mode"][0] == "tension"
    assert res.metrics["engine"] == "yade"
    assert res.metrics["bonds_broken_tension"] == 1
    assert list(res.history.columns)[:3] == ["step", "time_s", "axial_strain"]


def test_truncated_history_raises(run_dir):
    p = run_dir / "history.csv"
    text = p.read_text()
    p.write_text(text[: len(text) - 40])        # the last row cut in half
    with pytest.raises(ParseError):
        read_result(yade.ENGINE, run_dir)


def test_history_missing_rows_raises(run_dir):
    p = run_dir / "history.csv"
    lines = p.read_text().splitlines()
    p.write_text("\n".join(lines[:-5]) + "\n")   # whole rows lost at the end
    with pytest.raises(ParseError):
        read_result(yade.ENGINE, run_dir)


def test_truncated_breaks_raises(run_dir):
    p = run_dir / "breaks.csv"
    p.write_text(p.read_text().splitlines()[0] + "\n")   # header only: the break is lost
    with pytest.raises(ParseError):
        read_result(yade.ENGINE, run_dir)


@pytest.mark.parametrize("name", ["result.json", "status.json", "history.csv"])
def test_missing_output_raises(run_dir, name):
    (run_dir / name).unlink()
    with pytest.raises(ParseError):
        read_result(yade.ENGINE, run_dir)


def test_corrupt_result_raises(run_dir):
    (run_dir / "result.json").write_text('{"peak_stress_Pa": 1.0, ')
    with pytest.raises(ParseError):
        read_result(yade.ENGINE, run_dir)
