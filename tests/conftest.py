import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"

os.environ.setdefault("MPLBACKEND", "Agg")


@pytest.fixture
def small_packing_scene():
    """A scene dict for a quick packing (a few hundred particles)."""
    return {
        "run": {"name": "small", "seed": 3},
        "material": {"preset": "granite", "youngs_modulus": "10 GPa"},
        "packing": {"n_particles": 300, "size": ["8 mm", "8 mm", "8 mm"],
                    "record_interval": 500, "max_steps": 200000},
    }


def edited_example(name, edits):
    """The text of ``examples/<name>.toml`` with each ``(old, new)`` of ``edits`` replaced;
    each ``old`` must be there (an edited example would otherwise pass unshrunk)."""
    text = (EXAMPLES / f"{name}.toml").read_text()
    for a, b in edits:
        assert a in text, a
        text = text.replace(a, b)
    return text


def small_rock_text():
    """The granite UCS example shrunk to a few seconds per run (scene text)."""
    return edited_example("granite_ucs", (
        ("n_particles = 1000", "n_particles = 150"),
        ('size = ["10 mm", "10 mm", "20 mm"]', 'size = ["5 mm", "5 mm", "10 mm"]'),
        ("vtk_strains = [0.003, 0.006]", "vtk_strains = []"),
        ('accuracy = "balanced"', 'timestep_safety = 0.2'),
        ("[test]\n", '[test]\nstrain_rate = "50 1/s"\n'),
        # these tests want a result, not the post-peak curve
        ('stop = "max_strain"', 'stop = "stress_drop"')))


@pytest.fixture
def small_rock_scene(tmp_path):
    """:func:`small_rock_text` as a scene file."""
    p = tmp_path / "scene.toml"
    p.write_text(small_rock_text())
    return p
