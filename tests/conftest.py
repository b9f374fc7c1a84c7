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
        "material": {"youngs_modulus": "10 GPa"},
        "packing": {"n_particles": 300, "size": ["8 mm", "8 mm", "8 mm"],
                    "record_interval": 500, "max_steps": 200000},
    }
