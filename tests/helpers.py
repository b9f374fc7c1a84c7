"""Helpers shared by tests."""
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def run_cli(*args):
    """Run ``python -m geodem`` in a subprocess; return CompletedProcess."""
    import subprocess
    return subprocess.run([sys.executable, "-m", "geodem", *map(str, args)],
                          capture_output=True, text=True, cwd=ROOT)
