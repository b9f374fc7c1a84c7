"""Figures of a packing like the paper's Fig. 1a (size distribution before and
after inflation) and Fig. 1b (mean coordination against pressure and overlap)."""
import textwrap

import numpy as np

from ..scene.paper import paper_value
from .style import pyplot as _plt

#: The paper's final coordination numbers drawn on Fig. 1b (paper.toml keys).
PAPER_FINALS = (("packing.mean_coordination_eq4", "paper, Eq. 4", ":"),
                ("packing.mean_coordination_eq3", "paper, Eq. 3", "-."))

def plot_size_distribution(path, radii_before, radii_after, title=""):
    """Cumulative number fraction against radius / mean radius, before and after."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(5, 3.6))
    for r, label in ((radii_before, "before inflation"), (radii_after, "after inflation")):
        x = np.sort(r / np.mean(r))
        ax.plot(x, np.arange(1, len(x) + 1) / len(x), label=label)
    ax.set_xlabel("radius / mean radius")
    ax.set_ylabel("cumulative number fraction")
    # a scene's name and growth law make a long title: wrapped, it stays inside the figure
    ax.set_title(textwrap.fill(title or "size distribution (cf. Fig. 1a)", 55), fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend()
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


CONVENTIONS = (
    ("mean_coordination", "all particles"),
    ("mean_coordination_with_walls", "with wall contacts"),
    ("mean_coordination_interior", "interior, no rattlers"),
)


def plot_coordination(path, histories, title=""):
    """Mean coordination against pressure and against mean overlap.

    ``histories`` maps a label (e.g. "Eq. 4, c_hat = 8") to a history DataFrame.
    """
    plt = _plt()
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    styles = ["-", "--", ":"]
    for n, (label, h) in enumerate(histories.items()):
        color = f"C{n}"
        for (col, conv), ls in zip(CONVENTIONS, styles):
            ok = h["mean_pressure_Pa"] > 0
            axes[0].plot(h["mean_pressure_Pa"][ok] / 1e6, h[col][ok], ls, color=color,
                         label=f"{label}: {conv}")
            axes[1].plot(h["mean_overlap_over_radius"][ok], h[col][ok], ls, color=color)
    for key, label, ls in PAPER_FINALS:
        # The paper does not say how it counts (walls, rattlers): a level to
        # read the three conventions against, not one of them.
        for ax in axes:
            ax.axhline(paper_value(key).value, color="0.5", ls=ls, lw=1,
                       label=f"{label}: final" if ax is axes[0] else None)
    axes[0].set_xscale("log")
    axes[1].set_xscale("log")
    axes[0].set_xlabel("mean pressure [MPa]")
    axes[1].set_xlabel("mean overlap / radius")
    axes[0].set_ylabel("mean coordination number")
    for ax in axes:
        ax.grid(alpha=0.3, which="both")
        ax.set_ylim(0, 8)
    axes[0].legend(fontsize=7, loc="lower right")
    fig.suptitle(title or "coordination during inflation (cf. Fig. 1b)")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
