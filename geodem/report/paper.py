"""``geodem run``'s table: a test's metrics beside what the paper reports.

Which rows a kind shows and which paper value each row compares with is
declared with the kind (:mod:`geodem.kinds`); the paper's numbers come from
``geodem/data/paper.toml`` (:mod:`geodem.paper`).
"""
from ..kinds import get_kind
from ..paper import paper_value


def paper_rows(metrics):
    """(label, ours, paper) rows of the table, both scaled to the label's unit.

    Parameters
    ----------
    metrics : dict
        result.json of a run (``kind`` and every metric the kind's rows name).
    """
    rows = []
    for row in get_kind(metrics["kind"]).table_rows():
        v = metrics[row.metric]
        ref = None if row.paper is None else paper_value(row.paper).value
        rows.append((row.label, None if v is None else v * row.scale,
                     None if ref is None else ref * row.scale))
    return rows


def format_table(metrics):
    """The rows of :func:`paper_rows` as text columns (``-`` where a value is missing)."""
    lines = [f"{'':28s} {'geodem':>10s} {'paper':>10s}"]
    for label, ours, ref in paper_rows(metrics):
        a = "-" if ours is None else f"{ours:10.3g}"
        b = "-" if ref is None else f"{ref:10.3g}"
        lines.append(f"{label:28s} {a:>10s} {b:>10s}")
    return "\n".join(lines)
