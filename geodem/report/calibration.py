"""Figures of a study: a calibration's convergence, a sensitivity's Morris screening."""
import numpy as np

from .style import pyplot as _plt


def plot_convergence(path, evaluations, targets, tolerance):
    """Each target's mean over seeds (95 % interval as bars) against the evaluation, with
    the target and its tolerance band."""
    plt = _plt()
    n = len(targets)
    fig, axes = plt.subplots(n, 1, figsize=(6.4, 2.2 * n + 0.6), sharex=True, squeeze=False)
    x = np.array([e.index for e in evaluations])
    for ax, t in zip(axes[:, 0], targets):
        st = [e.stats[t.response.name] for e in evaluations]
        # moduli in GPa, stresses in MPa, the rest as they are
        scale, unit = {"stiffness": (1e-9, "GPa"), "strength": (1e-6, "MPa")}.get(
            t.response.kind, (1.0, ""))
        mean = scale * np.array([np.nan if s.mean is None else s.mean for s in st])
        half = scale * np.array([np.nan if s.half is None else s.half for s in st])
        ax.errorbar(x, mean, yerr=np.nan_to_num(half), fmt="o-", ms=4, capsize=3,
                    label="mean over seeds (95 % interval)")
        v = t.value * scale
        ax.axhline(v, color="k", lw=1, label="target")
        ax.axhspan(v * (1 - tolerance), v * (1 + tolerance), color="C1", alpha=0.3,
                   label=f"tolerance {tolerance:.0%}")
        # the name without its scene path, which clipped the label
        ax.set_ylabel(t.response.name.split("@")[0] + (f" [{unit}]" if unit else ""),
                      fontsize=8)
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=7, loc="best")
    axes[-1, 0].set_xlabel("evaluation")
    axes[-1, 0].xaxis.get_major_locator().set_params(integer=True)
    fig.suptitle("calibration", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plot_morris(path, names, results):
    """mu* against sigma per response (Morris): keys far right matter, keys high above the
    diagonal act through interactions or non-linearly."""
    plt = _plt()
    shown = {r: res for r, res in results.items() if res is not None}
    n = max(1, len(shown))
    cols = min(3, n)
    rows = int(np.ceil(n / cols))
    fig, axes = plt.subplots(rows, cols, figsize=(4.2 * cols, 3.6 * rows), squeeze=False)
    for ax, (r, res) in zip(axes.flat, shown.items()):
        ms, sg = np.asarray(res["mu_star"]), np.asarray(res["sigma"])
        ax.scatter(ms, sg, s=18)
        for x, y, name in zip(ms, sg, names):
            ax.annotate(name, (x, y), fontsize=6, xytext=(3, 2), textcoords="offset points")
        top = float(max(ms.max(), sg.max(), 1e-30)) * 1.15
        ax.plot([0, top], [0, top], color="0.7", lw=0.8)
        ax.set_xlim(0, top)
        ax.set_ylim(0, top)
        ax.set_title(r, fontsize=8)
        ax.set_xlabel("mu*", fontsize=8)
        ax.set_ylabel("sigma", fontsize=8)
        ax.tick_params(labelsize=6)
    for ax in list(axes.flat)[len(shown):]:
        ax.set_visible(False)
    fig.suptitle("Morris screening: mu* (importance) and sigma (interaction)", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
