"""A stone's particles coloured by their distance from its centre (the paper's Fig. 7)."""


def stone_figure(specimen, path, title=""):
    """3D view and central slab of a stone's particles, coloured by distance from its centre."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    p = specimen.particles
    c = p.pos.mean(axis=0)
    dist = np.linalg.norm(p.pos - c, axis=1)
    # marker areas in proportion to the particles' sections, a few hundred
    # particles staying apart
    size = 60.0 * (p.radius / p.radius.mean()) ** 2 * min(1.0, 300.0 / len(p.radius)) ** 0.5
    fig = plt.figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    sc = ax.scatter(*(1e3 * p.pos.T), c=1e3 * dist, s=size, cmap="viridis", depthshade=False)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    ax.set_box_aspect(np.maximum(np.ptp(p.pos, axis=0), 1e-12))
    ax2 = fig.add_subplot(1, 2, 2)
    slab = np.abs(p.pos[:, 1] - c[1]) < 0.25 * np.ptp(p.pos[:, 1])
    ax2.scatter(1e3 * p.pos[slab, 0], 1e3 * p.pos[slab, 2], c=1e3 * dist[slab],
                s=size[slab], cmap="viridis")
    ax2.set_aspect("equal")
    ax2.set_title("central slab (half the depth)", fontsize=9)
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("z [mm]")
    fig.subplots_adjust(left=0.02, right=0.86, wspace=0.3)
    fig.colorbar(sc, ax=[ax, ax2], label="distance from the centre [mm]", shrink=0.8)
    fig.suptitle(title or f"stone: {len(p.radius)} particles", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)
