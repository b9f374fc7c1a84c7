"""``geodem sensitivity``: Morris elementary effects of scene keys on failure responses.

Morris' screening (Morris 1991; Campolongo et al. 2007's mu*) with SALib: ``r``
trajectories through a ``p``-level grid of the keys' ranges, each a one-at-a-time walk of
``k + 1`` points, so ``r (k + 1)`` points in all, each measured as a mean over seeds
(:func:`geodem.workflows.measure.measure`, resumable). Per response and key, mu* (the
mean absolute elementary effect, in the response's unit per the key's whole range: for a
response linear in the key, its change from LO to HI; averaged over the rest of the
space), sigma (their spread: interaction
or non-linearity) and mu*'s bootstrap interval. A point whose runs gave no value for a
response drops that response's trajectory through it; a response left with fewer than two
whole trajectories has no effects (the table says so).
"""
import math
from pathlib import Path

from .measure import parse_response

#: The failure responses a sensitivity study reads when none are named (result.json).
DEFAULT_RESPONSES = {
    "uniaxial_compression": (
        "youngs_modulus_Pa", "poisson_ratio", "peak_stress_Pa",
        "failure.first_break_over_peak", "failure.crack_initiation_over_peak",
        "failure.crack_initiation_volumetric_over_peak", "failure.crack_damage_over_peak",
        "bonds_broken_at_peak", "residual_stress_Pa", "compression_break_fraction"),
    "triaxial_compression": (
        "youngs_modulus_Pa", "peak_stress_Pa", "failure.first_break_over_peak",
        "failure.crack_initiation_over_peak", "failure.crack_initiation_volumetric_over_peak",
        "bonds_broken_at_peak", "residual_stress_Pa", "compression_break_fraction"),
    "brazilian": ("specimen_tensile_strength_Pa",),
    "direct_tension": ("specimen_tensile_strength_Pa", "youngs_modulus_Pa"),
}
SAMPLE_SEED = 0
TABLE = "sensitivity.csv"
POINTS = "points.csv"
REPORT = "sensitivity.md"
PLOT = "morris.png"


def default_responses(scene, scene_path):
    """The :data:`DEFAULT_RESPONSES` of the scene's test kind."""
    names = DEFAULT_RESPONSES.get(scene.test.kind)
    if names is None:
        from ..errors import SceneError
        raise SceneError("--response", f"no default responses for test.kind = "
                                       f"{scene.test.kind!r}: name them")
    return [parse_response(n, scene_path) for n in names]


def sample(parameters, trajectories, levels, seed=SAMPLE_SEED):
    """(SALib problem, the sample's rows) of a Morris design over the parameters' ranges."""
    from SALib.sample import morris
    problem = {"num_vars": len(parameters), "names": [p.name for p in parameters],
               "bounds": [[p.low, p.high] for p in parameters]}
    return problem, morris.sample(problem, trajectories, num_levels=levels, seed=seed)


def check_design(scene_path, base, parameters, scene, trajectories, levels):
    """Every point of the design is a scene its sections accept, before any run (a range
    such as m = 0:0.4 put refused values on the grid, found after the first points)."""
    from ..scene.schema import scene_with
    _, X = sample(parameters, trajectories, levels)
    for row in X:
        scene_with(scene_path, point_overrides(parameters, row, scene, base))


def point_overrides(parameters, row, scene, base):
    """The ``--set`` text of one sample row (integers rounded)."""
    out = dict(base)
    for p, x in zip(parameters, row):
        out.update(p.overrides(float(x), scene))
    return out


def effects(problem, X, Y, levels, seed=SAMPLE_SEED):
    """SALib's Morris analysis of one response over whole trajectories only; None with
    fewer than two (``Y`` nan where a point gave no value)."""
    import numpy as np
    from SALib.analyze import morris
    k = problem["num_vars"]
    Y = np.asarray(Y, float)
    rows = [t for t in range(len(Y) // (k + 1))
            if np.all(np.isfinite(Y[t * (k + 1):(t + 1) * (k + 1)]))]
    if len(rows) < 2:
        return None, len(rows)
    keep = np.concatenate([np.arange(t * (k + 1), (t + 1) * (k + 1)) for t in rows])
    res = morris.analyze(problem, X[keep], Y[keep], num_levels=levels, seed=seed,
                         print_to_console=False)
    return res, len(rows)


def study(parameters, responses, measure, scene, base, trajectories, levels, notify=print):
    """Measure every point of the design; (problem, X, {response: means}, per-point stats)."""
    import numpy as np
    problem, X = sample(parameters, trajectories, levels)
    Y = {r.name: np.full(len(X), np.nan) for r in responses}
    for i, row in enumerate(X):
        stats = measure(point_overrides(parameters, row, scene, base))
        for r in responses:
            m = stats[r.name].mean
            Y[r.name][i] = math.nan if m is None else m
        notify(f"point {i + 1} of {len(X)}: " + ", ".join(
            f"{p.name}={x:.4g}" for p, x in zip(parameters, row)))
    return problem, X, Y


def write_outputs(out, problem, X, Y, levels):
    """sensitivity.csv, points.csv, sensitivity.md and morris.png; returns the table rows
    (response, key, mu, mu*, sigma, mu* interval, mu* over |mean response|, trajectories)."""
    import numpy as np

    from ..report.calibration import plot_morris
    from .tables import write_csv
    out = Path(out)
    names = problem["names"]
    write_csv(out / POINTS, ["point"] + names + list(Y),
              ([i + 1] + list(map(float, X[i])) + [None if not np.isfinite(Y[r][i]) else
                                                   float(Y[r][i]) for r in Y]
               for i in range(len(X))))
    rows, found = [], {}
    for r, y in Y.items():
        res, n_traj = effects(problem, X, y, levels)
        found[r] = res
        scale = float(np.nanmean(np.abs(y))) if np.isfinite(y).any() else math.nan
        for j, key in enumerate(names):
            if res is None:
                rows.append([r, key, None, None, None, None, None, n_traj])
                continue
            ms = float(res["mu_star"][j])
            rows.append([r, key, float(res["mu"][j]), ms, float(res["sigma"][j]),
                         float(res["mu_star_conf"][j]), ms / scale if scale else None, n_traj])
    write_csv(out / TABLE, ["response", "parameter", "mu", "mu_star", "sigma",
                            "mu_star_conf95", "mu_star_over_mean", "trajectories"], rows)
    _write_report(out / REPORT, rows, Y)
    plot_morris(out / PLOT, names, found)
    return rows


def _write_report(path, rows, Y):
    lines = ["# Morris screening", "",
             "mu*: mean absolute elementary effect (the response's change over the key's whole "
             "range, for a linear response); sigma: their spread; mu*/mean: mu* over the response's mean |value|.", ""]
    for r in Y:
        mine = [x for x in rows if x[0] == r]
        lines += [f"## {r}", ""]
        if mine[0][3] is None:
            lines += [f"no effects: {mine[0][7]} whole trajectories with a value (two needed)",
                      ""]
            continue
        lines += ["| key | mu* | sigma | mu*/mean | mu |", "|---|---|---|---|---|"]
        for x in sorted(mine, key=lambda x: -x[3]):
            lines.append(f"| {x[1]} | {x[3]:.4g} +- {x[5]:.2g} | {x[4]:.4g} | "
                         + ("" if x[6] is None else f"{x[6]:.3g}") + f" | {x[2]:.4g} |")
        lines.append("")
    Path(path).write_text("\n".join(lines) + "\n")
