"""Every rock example scene runs (shortened) through ``geodem run``."""
import json
from pathlib import Path

import pytest

from geodem.cli.main import EXIT_NO_RESULT, main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SHORT = ["packing.n_particles=200", "test.strain_rate=50", "test.max_steps=40000",
         "test.settle_steps=500", "solver.threads=1"]
SIZES = {"granite_brazilian": 'packing.size=["8 mm", "3 mm"]'}
# Shortened to 40 000 steps, these need not reach failure (the IL1 specimen of
# 200 particles is weakened by its preload, the disc seats for ~1 % travel,
# the triaxial specimen is confined first).
MAY_NOT_FAIL = ("granite_ucs_il1", "granite_brazilian", "granite_triaxial")


@pytest.mark.parametrize("name", ["granite_ucs", "granite_ucs_il1", "granite_tension",
                                  "granite_brazilian", "granite_triaxial"])
def test_example_runs(name, tmp_path, capsys):
    scene = EXAMPLES / f"{name}.toml"
    size = SIZES.get(name, 'packing.size=["5 mm", "5 mm", "10 mm"]')
    args = ["run", str(scene), "-o", str(tmp_path / name), "--quiet", "--set", size]
    for s in SHORT:
        args += ["--set", s]
    code = main(args)
    rd = tmp_path / name
    m = json.loads((rd / "result.json").read_text())
    captured = capsys.readouterr()
    if name in MAY_NOT_FAIL and code == EXIT_NO_RESULT:
        # Shortened, the run may end before the specimen fails: it says so.
        assert m["status"] == "no_failure" and "did not fail" in captured.err
    else:
        assert code == 0 and m["status"] == "ok"
        assert "paper" in captured.out and "mean bond coordination" in captured.out
    assert m["n_particles"] > 0 and m["steps"] > 0
    assert (rd / "stress_strain.png").exists() and (rd / "failure.png").exists()
    assert (rd / "particles_final.vtu").exists()
    # the specimen is cached: a second run reuses it
    from geodem.workflows.run import get_specimen
    from geodem.scene.schema import load_scene, parse_set
    sc = load_scene(scene, parse_set([size] + SHORT))
    _, cached = get_specimen(sc, scene.parent, rd, progress=False)
    assert cached
