"""The paper's reported values, read from ``geodem/data/paper.toml``.

One place for every number geodem compares its results with: the report
tables (:mod:`geodem.report.paper`) and figures look entries up by their
dotted key (``"uniaxial_compression.peak_stress"``). Each entry carries its
citation (section, table, figure or equation of the paper). Stdlib only, so
that ``geodem --help`` stays fast.
"""
import functools
import math
from dataclasses import dataclass

from ..data import DATA_DIR, read_toml
from ..errors import GeodemError

PAPER_FILE = DATA_DIR / "paper.toml"


@dataclass(frozen=True)
class PaperValue:
    """One reported number: ``value`` in SI ``unit``, and where the paper says it."""
    key: str
    value: float
    unit: str
    cite: str
    note: str = ""


@dataclass(frozen=True)
class PaperTable:
    """One reported table (``rows`` of numbers, one ``units`` entry per column)."""
    key: str
    columns: tuple
    units: tuple
    rows: tuple
    cite: str
    note: str = ""

    def column(self, name):
        """The values of column ``name``, one per row."""
        k = self.columns.index(name)
        return tuple(row[k] for row in self.rows)


_VALUE_KEYS = {"value", "unit", "cite", "note"}
_TABLE_KEYS = {"columns", "units", "rows", "cite", "note"}


def _number(where, x):
    if isinstance(x, bool) or not isinstance(x, (int, float)):
        raise GeodemError(f"{where}: {x!r} is not a number")
    return float(x)


def _entry(key, d):
    """A PaperValue or PaperTable from one TOML table; anything else is an error."""
    where = f"{PAPER_FILE.name}: {key}"
    cite = d.get("cite")
    if not isinstance(cite, str) or not cite.strip():
        raise GeodemError(f"{where}: every entry needs a non-empty 'cite'")
    if "value" in d:
        extra = set(d) - _VALUE_KEYS
        if extra or "unit" not in d:
            raise GeodemError(f"{where}: a value has value, unit, cite (and note); "
                              f"got {sorted(d)}")
        value = _number(where, d["value"])
        if not math.isfinite(value):
            raise GeodemError(f"{where}: value must be finite")
        return PaperValue(key, value, str(d["unit"]), cite, str(d.get("note", "")))
    if set(d) - _TABLE_KEYS or not {"columns", "units", "rows"} <= set(d):
        raise GeodemError(f"{where}: a table has columns, units, rows, cite (and note); "
                          f"got {sorted(d)}")
    columns, units = tuple(d["columns"]), tuple(d["units"])
    if len(units) != len(columns):
        raise GeodemError(f"{where}: {len(columns)} columns but {len(units)} units")
    rows = []
    for n, row in enumerate(d["rows"]):
        if len(row) != len(columns):
            raise GeodemError(f"{where}: row {n} has {len(row)} values, not {len(columns)}")
        rows.append(tuple(_number(f"{where} row {n}", x) for x in row))
    return PaperTable(key, columns, units, tuple(rows), cite, str(d.get("note", "")))


def _walk(prefix, d, out):
    """Entries are the tables that hold a 'cite'; the others group them."""
    for name, v in d.items():
        key = f"{prefix}.{name}" if prefix else name
        if not isinstance(v, dict):
            raise GeodemError(f"{PAPER_FILE.name}: {key} is not an entry (no table)")
        if "cite" in v:
            out[key] = _entry(key, v)
        else:
            _walk(key, v, out)


@functools.lru_cache(maxsize=None)
def paper_entries():
    """Every entry of paper.toml: {dotted key: PaperValue or PaperTable}."""
    data = read_toml(PAPER_FILE)
    out = {}
    _walk("", data, out)
    return out


def paper_value(key):
    """The PaperValue at ``key``; an unknown key is an error that lists the known ones."""
    entries = paper_entries()
    entry = entries.get(key)
    if not isinstance(entry, PaperValue):
        known = ", ".join(k for k, e in entries.items() if isinstance(e, PaperValue))
        raise GeodemError(f"no paper value {key!r} in {PAPER_FILE.name} (known: {known})")
    return entry


def paper_table(key):
    """The PaperTable at ``key``."""
    entry = paper_entries().get(key)
    if not isinstance(entry, PaperTable):
        raise GeodemError(f"no paper table {key!r} in {PAPER_FILE.name}")
    return entry
