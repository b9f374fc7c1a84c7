"""Every rock example scene runs (shortened) through ``geodem run`` and ends as it should."""
import json
from pathlib import Path

import pytest

from geodem.cli.common import EXIT_NO_RESULT
from geodem.cli.main import main

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
SHORT = ["packing.n_particles=200", "test.strain_rate=50", "test.max_steps=40000",
         "test.settle_steps=500", "solver.threads=1",
         # shrunk to 200 particles each example's specimen is another one; with the
         # calibrated granite (fitted at 1000) the tension prism of seed 1 came out
         # floppy (E 12 GPa) and did not fail in the budget: the paper's raw granite,
         # with which the statuses below were measured
         "material.preset=granite"]
SIZES = {"granite_brazilian": 'packing.size=["8 mm", "3 mm"]'}
#: What each example ends with, shrunk so (200 particles, at most 40 000 steps at
#: 50 1/s). Run in full, every one fails ("ok"; outputs of the current code). Shrunk,
#: two do not, and say so ("no_failure", exit 3), far from the edge either way:
#: - granite_ucs_il1: bonded on its overlapping pairs only (tolerance 0, as IL1
#:   needs), 200 particles give a bond coordination of 4.6 (5.46 in full), far below the 6 a
#:   normal-only network needs to be rigid: it carries under 5 MPa as a mechanism and no
#:   bond breaks by the 0.92 % strain of the last step (the 23 MPa maximum it reports
#:   is the preload's transient at step 0). In full: 98 MPa at 0.54 %.
#: - granite_brazilian: the disc seats on the platens for ~1 % travel before it
#:   carries load; 40 000 steps reach 0.76 %, at 2 MPa, no bond broken. In full:
#:   17.7 MPa at 1.08 %.
#: The other three fail well inside the budget (C0 143 MPa at 0.28 %, tension
#: 121 MPa at 0.21 %, triaxial sigma_1 175 MPa at 0.48 %).
STATUS = {"granite_ucs": "ok", "granite_ucs_il1": "no_failure", "granite_tension": "ok",
          "granite_brazilian": "no_failure", "granite_triaxial": "ok"}


@pytest.mark.parametrize("name", list(STATUS))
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
    assert m["status"] == STATUS[name]
    if STATUS[name] == "no_failure":
        # the step budget ran out before the specimen failed, and the run says so
        assert code == EXIT_NO_RESULT and m["stop_reason"] == "max_steps"
        assert "did not fail" in captured.err and "stop: max_steps" in captured.err
        assert m["peak_stress_Pa"] is None
    else:
        assert code == 0 and m["peak_stress_Pa"] > 0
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
