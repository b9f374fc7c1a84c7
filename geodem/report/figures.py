"""Figures of the laboratory tests: stress-strain with breaks (Fig. 2a style)
and the failed specimen (Fig. 3b style). matplotlib with the Agg backend."""
from .style import few_ticks_3d, points_per_unit, section_circles
from .style import pyplot as _plt
import numpy as np

from ..scene.kinds import get_kind


def _break_rate_axis(ax, curves, kind, styles):
    """Bonds broken per strain bin of each curve, as grey steps on a third y axis.

    Drawn behind the curves (its own axis below ``ax``), on an offset right
    spine; one bin width for all curves, so their bars compare. Logarithmic:
    a brittle collapse breaks more bonds in one bin than the whole loading
    before it, whose few breaks per bin a linear axis would flatten. Returns
    the axis, or None when no curve has a strain range.
    """
    from ..analysis.failure import break_rate, nice_bin_width
    spec = get_kind(kind)
    spans = [np.ptp(h["axial_strain"].to_numpy(float)) for h in curves.values() if len(h) > 1]
    width = nice_bin_width(max(spans, default=0.0))
    if not width > 0:
        return None
    ax3 = ax.twinx()
    ax3.spines["right"].set_position(("axes", 1.14))
    ax3.set_zorder(ax.get_zorder() - 1)   # behind the stress curves ...
    ax.patch.set_visible(False)          # ... which must not hide it
    unit = "strain" if spec.strain_is_material else "travel / D"
    floor, top = 0.5, 1.0   # empty bins sit on the floor of the log axis
    for k, (label, h) in enumerate(curves.items()):
        r = break_rate(h, kind, bin_width=width)
        if r is None:
            continue
        top = max(top, float(r["counts"].max()))
        ax3.stairs(np.maximum(r["counts"], floor), 100 * r["edges"], baseline=floor,
                   fill=k == 0, color="0.82" if k == 0 else "0.5",
                   ls=styles[k % len(styles)], lw=0.8,
                   label=f"breaks per {100 * width:.2g} % {unit} {label}".strip())
    ax3.set_yscale("log")
    ax3.set_ylim(floor, 2.0 * top)
    ax3.set_ylabel(f"bonds broken per {100 * width:.2g} % {unit}", color="0.4")
    ax3.tick_params(axis="y", which="both", colors="0.4")
    return ax3


def plot_stress_strain(path, curves, kind, title=""):
    """Stress-strain curves with breaks by mode: cumulative, and per strain bin (the rate).

    Parameters
    ----------
    curves : dict label -> history DataFrame (history.csv columns)
    kind : load case kind (its sign and axis labels: geodem.scene.kinds)
    """
    plt = _plt()
    spec = get_kind(kind)
    sg = spec.loading_sign
    fig, ax = plt.subplots(figsize=(7.2, 4.4))
    ax2 = ax.twinx()
    styles = ["-", "--", ":", "-."]
    ax3 = _break_rate_axis(ax, curves, kind, styles)
    for k, (label, h) in enumerate(curves.items()):
        e = 100 * sg * h["axial_strain"].to_numpy(float)
        s = sg * h["axial_stress_Pa"].to_numpy(float) / 1e6
        ls = styles[k % len(styles)]
        ax.plot(e, s, "k" + ls, lw=1.6, label=f"stress {label}".strip())
        ax2.plot(e, h["bonds_broken_tension"], color="tab:blue", ls=ls, lw=1,
                 label=f"tension breaks {label}".strip())
        ax2.plot(e, h["bonds_broken_compression"], color="tab:red", ls=ls, lw=1,
                 label=f"compression breaks {label}".strip())
    xl, yl = spec.axis_labels
    ax.set_xlabel(xl)
    ax.set_ylabel(yl)
    ax2.set_ylabel("broken bonds (cumulative)")
    ax.set_ylim(bottom=0)
    ax2.set_ylim(bottom=0)
    handles, labels = [], []
    for a in (ax, ax2) + ((ax3,) if ax3 is not None else ()):
        h_, l_ = a.get_legend_handles_labels()
        handles, labels = handles + h_, labels + l_
    ax.legend(handles, labels, loc="upper left", fontsize=7, frameon=False)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def plot_failure(path, pos, radius, broken_fraction, axis=2, title="", bounds=None):
    """The failed specimen: particles coloured by their fraction of broken bonds.

    Two views: a 3-D scatter and a slab through the middle (a section along
    the loading axis), where a localised fracture shows as a band. With
    ``bounds`` (the specimen's lower and upper corners before the test), the
    fragments thrown further than a tenth of its size beyond them are not
    drawn but counted in the title: a few of them stretched the main job's
    axes to 50 mm for a 10 mm specimen. Returns how many were left out.
    """
    plt = _plt()
    pos = np.asarray(pos)
    frac = np.asarray(broken_fraction)
    radius = np.asarray(radius)
    n_out = 0
    if bounds is not None:
        lo, hi = (np.asarray(b, float) for b in bounds)
        margin = 0.1 * float((hi - lo).max())
        keep = np.all((pos >= lo - margin) & (pos <= hi + margin), axis=1)
        n_out = int(np.count_nonzero(~keep))
        pos, frac, radius = pos[keep], frac[keep], radius[keep]
        if n_out:
            title = f"{title} ({n_out} fragment particle(s) thrown off the specimen: not drawn)"
    fig = plt.figure(figsize=(9, 4.6))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    order = np.argsort(frac)  # damaged particles drawn last, on top
    span = float(np.ptp(pos, axis=0).max()) * 1e3 + 1e-12
    size = (2.0 * radius * 1e3 * points_per_unit(ax, fig, span)) ** 2
    sc = ax.scatter(pos[order, 0] * 1e3, pos[order, 1] * 1e3, pos[order, 2] * 1e3,
                    c=frac[order], s=size[order], cmap="inferno_r", vmin=0, vmax=1,
                    depthshade=False, edgecolors="none")
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    few_ticks_3d(ax)
    try:
        ax.set_box_aspect(np.ptp(pos, axis=0) + 1e-12)
    except Exception:  # noqa: BLE001 - older matplotlib: keep the default aspect
        pass
    ax2 = fig.add_subplot(1, 2, 2)
    lat = [k for k in range(3) if k != axis]
    depth = pos[:, lat[1]]
    mid = np.abs(depth - np.median(depth)) < 0.25 * np.ptp(depth)
    o = np.argsort(frac[mid])
    section_circles(ax2, pos[mid, lat[0]][o] * 1e3, pos[mid, axis][o] * 1e3,
                    radius[mid][o] * 1e3, frac[mid][o], "inferno_r", 0.0, 1.0)
    ax2.set_xlabel(f"{'xyz'[lat[0]]} [mm]")
    ax2.set_ylabel(f"{'xyz'[axis]} [mm]")
    ax2.set_title("central slab (half the depth)", fontsize=8)
    fig.colorbar(sc, ax=[ax, ax2], shrink=0.7, label="fraction of bonds broken")
    fig.suptitle(title, fontsize=9)
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return n_out
