"""``geodem weibull``: Weibull statistics of a column of strengths, table and plot (Fig. 8b)."""
import json
import math
from pathlib import Path

from ..errors import GeodemError


def read_strengths(path, column, where=(), drop_survivors=False):
    """The values of ``column`` in the CSV ``path`` (its rows matching every ``where``
    ``(column, value)``), and how many rows had none.

    A row without a strength is a stone (a run) that did not fail: a survivor,
    whose strength is only known to exceed what it was loaded to. Fitting
    without it biases the fit to the weaker specimens (sigma_0 too low, m too
    high where survivors are many), so such rows are refused unless
    ``drop_survivors``. Errors name the file and column.

    Returns
    -------
    (values, n_dropped)
    """
    import pandas as pd
    p = Path(path)
    if not p.exists():
        raise GeodemError(f"{p}: no such file")
    if not p.is_file():
        raise GeodemError(f"{p}: not a file (a CSV table is needed)")
    try:
        table = pd.read_csv(p)
    except (ValueError, pd.errors.ParserError) as exc:
        raise GeodemError(f"{p}: not a CSV table ({exc})") from None
    for col in [column] + [c for c, _ in where]:
        if col not in table:
            raise GeodemError(f"{p}: no column {col!r} (columns: {', '.join(map(str, table))})")
    for col, value in where:
        table = table[table[col].astype(str) == str(value)]
    if len(table) == 0:
        raise GeodemError(f"{p}: no row has " + ", ".join(f"{c} = {v}" for c, v in where))
    values = pd.to_numeric(table[column], errors="coerce")
    bad = int(values.isna().sum())
    if bad and not drop_survivors:
        raise GeodemError(f"{p}: column {column!r} has {bad} empty or non-numeric value(s) of "
                          f"{len(values)}: runs that did not fail (survivors, stronger than "
                          "they were loaded to) or failed runs; fitting without them biases "
                          "the fit to the weaker ones: give --drop-survivors to fit the rest "
                          "anyway")
    return values.dropna().to_numpy(float), bad


def weibull_plot(values, fit, path, label, title=None):
    """ln ln(1/P_s) against ln(stress), the least-squares line (the paper's Fig. 8b);
    ``title`` says which rows were fitted."""
    weibull_plot_many([(label, values, fit)], path, title)


def weibull_plot_many(series, path, title=None):
    """:func:`weibull_plot` of several measures ``[(label, values, fit)]`` in one plot."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..analysis.weibull import survival_probabilities
    fig, ax = plt.subplots(figsize=(5, 4))
    for k, (label, values, fit) in enumerate(series):
        x, ps = survival_probabilities(values)
        lx = np.log(x)
        colour = f"C{k}"
        ax.plot(lx, np.log(np.log(1 / ps)), "o", ms=4, color=colour,
                label=f"{label} (n = {len(x)})")
        m, s0 = fit["modulus"], fit["sigma_0"]
        ax.plot(lx, m * (lx - math.log(s0)), "-", color=colour,
                label=f"m = {m:.3g}, sigma_0 = {s0:.4g}, R^2 = {fit['r_squared']:.3f}")
    units = {label.rpartition("[")[2] for label, _, _ in series if label.endswith("]")}
    unit = f" [{units.pop()}" if len(units) == 1 and len(series) > 1 else ""
    ax.set_xlabel(f"ln({series[0][0]})" if len(series) == 1 else f"ln(stress{unit})")
    ax.set_ylabel("ln ln(1 / P_s)")
    if title:
        ax.set_title(title, fontsize=9)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


