"""geodem's data files (materials.toml, paper.toml) and the one TOML reader of the package."""
from pathlib import Path

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

DATA_DIR = Path(__file__).resolve().parent


def read_toml(path):
    """The table of a TOML file (``tomllib.TOMLDecodeError`` on bad syntax)."""
    with open(path, "rb") as fh:
        return tomllib.load(fh)
