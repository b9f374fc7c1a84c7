"""Figures of the triaxial test: lateral strain along the height per plate column (Fig. 4),
stress-strain curves over confinements (Fig. 5a) and the failure envelope (Fig. 5b)."""
from pathlib import Path

import numpy as np

from .style import pyplot as _plt

LATERAL_FIGURE = "lateral_strain.png"


def _face(lc, normal_axis, sense):
    """The pressure plates of one face: (names, their tangent and axial centres, and
    the face's extent along the axis)."""
    names, t, z, span = [], [], [], [np.inf, -np.inf]
    for p in lc.pressure_plates:
        n = np.asarray(p.normal, float)
        if n[normal_axis] * sense > 0.999:
            names.append(p.name)
            t.append(float(np.dot(p.point, p.tangent)))
            z.append(float(p.point[lc.axis]))
            span = [min(span[0], z[-1] - p.half_extents[1]),
                    max(span[1], z[-1] + p.half_extents[1])]
    return names, np.array(t), np.array(z), span


def face_profiles(run_dir, strains):
    """Lateral strain along the height of each plate column of the first lateral face.

    The face is the high side of the first lateral axis (its plates' normal
    is ``-e_k``); a plate's lateral strain is its outward displacement over
    half the specimen's width along ``k``, the strain both faces would give
    if they moved alike.

    Returns
    -------
    dict
        ``columns``: [(tangent coordinate, heights (R,), {strain: lateral
        strains (R,)})], ``strains`` (the history strains used, nearest
        rows), ``axis_name``.
    """
    import pandas as pd

    from ..analysis.results import parse_run_dir
    from ..runtime.loop import PLATES_FILE
    res = parse_run_dir(run_dir)
    lc = res.loadcase
    k = lc.measure.lateral_axes[0]
    names, t, z, span = _face(lc, k, -1.0)
    lo = _face(lc, k, 1.0)[0]
    if not names or not lo:
        raise ValueError(f"{run_dir}: no pressure plates on both faces normal to axis {k}")
    width = float(np.mean([lc.plate(n).point[k] for n in names])
                  - np.mean([lc.plate(n).point[k] for n in lo]))
    table = pd.read_csv(Path(run_dir) / PLATES_FILE)
    e = lc.sign * table["axial_strain"].to_numpy(float)
    rows = {s: int(np.argmin(np.abs(e - s))) for s in strains}
    cols = []
    for tc in np.unique(np.round(t, 12)):
        sel = [i for i in np.argsort(z) if abs(t[i] - tc) < 1e-9]
        heights = z[sel]
        prof = {float(e[r]): table[[names[i] for i in sel]].iloc[r].to_numpy(float)
                / (0.5 * width) for s, r in rows.items()}
        cols.append((float(tc), heights, prof))
    return {"columns": cols, "axis_name": "xyz"[k], "height_axis": "xyz"[lc.axis],
            "span": span}


def profile_strains(metrics, final_strain):
    """Axial strains at which the profiles are drawn: before, at and after the peak."""
    ep = (metrics or {}).get("peak_strain")
    if not ep:
        return list(np.linspace(0.25, 1.0, 4) * final_strain)
    after = np.linspace(ep, final_strain, 4)[1:]
    return [0.5 * ep, ep] + list(after)


def plot_profiles(path, runs, strains, title=""):
    """Fig. 4: per run (label -> run dir), the centre and the edge column of one face."""
    plt = _plt()
    data = {label: face_profiles(rd, strains) for label, rd in runs.items()}
    ncol = sum(min(2, len(d["columns"])) for d in data.values())
    fig, axes = plt.subplots(1, ncol, figsize=(max(3.2 * ncol, 6.4), 4.2), sharey=True,
                             squeeze=False)
    axes = axes[0]
    cmap = plt.get_cmap("viridis")
    a = 0
    for label, d in data.items():
        cols = d["columns"]
        # the middle column and the one at the face's first edge
        picks = [cols[len(cols) // 2]] + ([cols[0]] if len(cols) > 1 else [])
        names = ("wall",) if len(cols) == 1 and len(cols[0][1]) == 1 else ("middle", "edge")
        for which, (tc, h, prof) in zip(names, picks):
            ax = axes[a]
            a += 1
            for n, (e, lat) in enumerate(sorted(prof.items())):
                c = cmap(n / max(len(prof) - 1, 1))
                if len(h) == 1:    # one rigid wall: uniform over the height
                    ax.plot([100 * lat[0]] * 2, [1e3 * x for x in d["span"]], color=c,
                            label=f"{100 * e:.2f} %")
                else:
                    ax.plot(100 * lat, 1e3 * h, "o-", color=c, ms=3, label=f"{100 * e:.2f} %")
            ax.set_title(f"{label}: {d['axis_name']}+ face, {which}" + (
                "" if which == "wall" else f" column\n(at {1e3 * tc:.2f} mm along the face)"),
                fontsize=8)
            ax.set_xlabel("lateral strain [%]")
            ax.grid(alpha=0.3)
    axes[0].set_ylabel(f"height {data[next(iter(data))]['height_axis']} [mm]")
    axes[0].legend(title="axial strain", fontsize=7, title_fontsize=7)
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_triaxial_figures(run_dir, metrics):
    """lateral_strain.png of a run with confining plates (Fig. 4 for one run)."""
    from ..analysis.results import parse_run_dir
    res = parse_run_dir(run_dir)
    if not res.loadcase.pressure_plates or len(res.history) < 2:
        return None
    final = float(res.loadcase.sign * res.history["axial_strain"].iloc[-1])
    strains = profile_strains(metrics, final)
    return plot_profiles(Path(run_dir) / LATERAL_FIGURE, {Path(run_dir).name: run_dir}, strains,
                         "lateral strain of the confining plates: outward displacement / "
                         "half width")


def _save(fig, ax, path, labels, title, legend_size):
    """Axis labels, grid, legend and title; write ``path`` and close the figure."""
    ax.set_xlabel(labels[0])
    ax.set_ylabel(labels[1])
    ax.grid(alpha=0.3)
    ax.legend(fontsize=legend_size)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    _plt().close(fig)
    return path


def curves_figure(path, run_dirs):
    """Fig. 5a: sigma_1 against axial strain per confinement, every seed (seed 1 bold)."""
    import pandas as pd
    plt = _plt()
    levels = sorted({s3 for s3, _ in run_dirs})
    cmap = plt.get_cmap("plasma")
    fig, ax = plt.subplots(figsize=(6, 4.5))
    for (s3, seed), rd in sorted(run_dirs.items()):
        h = Path(rd) / "history.csv"
        if not (Path(rd) / "result.json").exists() or not h.exists():
            continue
        d = pd.read_csv(h)
        c = cmap(0.85 * levels.index(s3) / max(len(levels) - 1, 1))
        ax.plot(100 * d["axial_strain"], d["axial_stress_Pa"] / 1e6, color=c,
                lw=1.2 if seed == 1 else 0.6, alpha=1.0 if seed == 1 else 0.5,
                label=f"sigma_3 = {s3 / 1e6:g} MPa" if seed == 1 else None)
    return _save(fig, ax, path, ("axial strain [%]", "axial stress sigma_1 [MPa]"),
                 "triaxial compression (seed 1 bold, other seeds thin)", 8)


def envelope_figure(path, run_dirs, rows, friction):
    """Fig. 5b: peak and residual sigma_1 against sigma_3 with their Mohr-Coulomb lines,
    crack initiation beside 0.4 C0 + sigma_3."""
    from ..engines.rundir import read_json
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4.5))
    marks = (("peak_stress_Pa", "o", "peak", "C0"), ("residual_stress_Pa", "s", "residual", "C1"),
             ("crack_initiation_stress_Pa", "^", "crack initiation", "C2"))
    for (s3, seed), rd in sorted(run_dirs.items()):
        r = Path(rd) / "result.json"
        m = read_json(r) if r.exists() else {}
        if m.get("status") != "ok":
            continue
        for key, mk, lab, color in marks:
            if m.get(key) is not None:
                ax.plot(s3 / 1e6, m[key] / 1e6, mk, color=color,
                        mfc=color if lab == "peak" else "none", ms=5,
                        label=lab if (s3, seed) == min(run_dirs) else None)
    x = np.linspace(0, max(s3 for s3, _ in run_dirs), 50)
    for name, color in (("peak", "C0"), ("residual", "C1")):
        mc = friction.get(name)
        if mc is not None:
            f = mc["fit"]
            phi = f["friction_angle_deg"]
            ax.plot(x / 1e6, (f["intercept_Pa"] + f["slope"] * x) / 1e6, "-", color=color,
                    lw=0.8, label=f"{name} fit: phi = " + ("n/a" if phi is None
                                                            else f"{phi:.1f} deg"))
    ci = [(r["sigma_3_Pa"], r["ci_expected_Pa"]) for r in rows if r["ci_expected_Pa"]]
    if ci:
        ax.plot([c[0] / 1e6 for c in ci], [c[1] / 1e6 for c in ci], ":", color="C2",
                label="0.4 C0 + sigma_3 (experiments)")
    return _save(fig, ax, path, ("confinement sigma_3 [MPa]", "sigma_1 [MPa]"),
                 "failure envelope (Fig. 5b)", 7)


def envelope_figures(out, run_dirs, rows, friction):
    """curves.png (Fig. 5a) and envelope.png (Fig. 5b) of an envelope's runs
    ({(sigma_3, seed): run dir})."""
    out = Path(out)
    return [curves_figure(out / "curves.png", run_dirs),
            envelope_figure(out / "envelope.png", run_dirs, rows, friction)]
