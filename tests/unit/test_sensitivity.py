"""geodem sensitivity's Morris screening on a synthetic model with known effects."""
import math
from pathlib import Path

import numpy as np
import pytest

from geodem.scene.schema import scene_with
from geodem.workflows import sensitivity as S
from geodem.workflows.measure import Stat, parse_response
from geodem.workflows.space import parse_parameter

SCENE = Path(__file__).resolve().parents[2] / "examples" / "granite_ucs.toml"


def test_morris_ranks_keys_by_their_effect_over_their_range(tmp_path):
    """y = 0.2 alpha + 0.01 k_c^2 and a response blind to both: mu* of a linear key is
    its slope times its range; the quadratic key has a spread (sigma > 0); a response with
    a gap (no value at some points) loses only the trajectories through them."""
    scene = scene_with(SCENE, {})
    params = [parse_parameter("progressive.alpha=0:3", scene),
              parse_parameter("clusters.stiffness_factor=2:20", scene),
              parse_parameter("progressive.b=1:6", scene)]
    resp = [parse_response(n, SCENE) for n in ("ci_over_peak", "C0", "nu")]
    seen = []

    def measure(ov):
        a, k = float(ov["progressive.alpha"]), float(ov["clusters.stiffness_factor"])
        seen.append(ov)
        gap = len(seen) == 2           # the second point gave no C0
        return {"ci_over_peak": Stat.of([0.2 * a + 0.01 * k * k]),
                "C0": Stat.of([None if gap else 1e8 + 1e6 * a]),
                "nu": Stat.of([0.3])}
    problem, X, Y = S.study(params, resp, measure, scene, {}, trajectories=6, levels=4,
                            notify=lambda *_: None)
    assert len(X) == 6 * 4 and len(seen) == len(X)
    rows = S.write_outputs(tmp_path, problem, X, Y, 4)
    got = {(r[0], r[1]): r for r in rows}
    assert got[("ci_over_peak", "progressive.alpha")][3] == pytest.approx(0.2 * 3.0)
    assert got[("ci_over_peak", "progressive.alpha")][4] == pytest.approx(0.0, abs=1e-12)
    assert got[("ci_over_peak", "clusters.stiffness_factor")][4] > 0.0   # non-linear
    assert got[("ci_over_peak", "progressive.b")][3] == pytest.approx(0.0, abs=1e-12)
    assert got[("C0", "progressive.alpha")][7] == 5       # one trajectory dropped
    assert got[("C0", "progressive.alpha")][3] == pytest.approx(1e6 * 3.0)
    assert got[("nu", "progressive.b")][3] == pytest.approx(0.0, abs=1e-12)
    for name in (S.TABLE, S.POINTS, S.REPORT, S.PLOT):
        assert (tmp_path / name).stat().st_size > 0
    assert "| progressive.alpha |" in (tmp_path / S.REPORT).read_text()


def test_a_response_without_two_whole_trajectories_has_no_effects():
    problem = {"num_vars": 1, "names": ["a"], "bounds": [[0, 1]]}
    X = np.array([[0.0], [1.0], [0.0], [1.0]])
    res, n = S.effects(problem, X, [1.0, math.nan, 2.0, math.nan], 4)
    assert res is None and n == 0
