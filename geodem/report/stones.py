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
    from .style import few_ticks_3d, points_per_unit, section_circles
    fig = plt.figure(figsize=(11, 4.8))
    ax = fig.add_subplot(1, 2, 1, projection="3d")
    # markers of the particles' own diameter on this axes (the 3-D view's are
    # sized in points; the slab's are true circles)
    span = 1e3 * float(np.ptp(p.pos, axis=0).max())
    size = (2e3 * p.radius * points_per_unit(ax, fig, span)) ** 2
    sc = ax.scatter(*(1e3 * p.pos.T), c=1e3 * dist, s=size, cmap="viridis", depthshade=False)
    ax.set_xlabel("x [mm]")
    ax.set_ylabel("y [mm]")
    ax.set_zlabel("z [mm]")
    few_ticks_3d(ax)
    ax.set_box_aspect(np.maximum(np.ptp(p.pos, axis=0), 1e-12))
    ax2 = fig.add_subplot(1, 2, 2)
    slab = np.abs(p.pos[:, 1] - c[1]) < 0.25 * np.ptp(p.pos[:, 1])
    section_circles(ax2, 1e3 * p.pos[slab, 0], 1e3 * p.pos[slab, 2], 1e3 * p.radius[slab],
                    1e3 * dist[slab], "viridis", float(1e3 * dist.min()), float(1e3 * dist.max()))
    ax2.set_title("central slab (half the depth)", fontsize=9)
    ax2.set_xlabel("x [mm]")
    ax2.set_ylabel("z [mm]")
    fig.subplots_adjust(left=0.02, right=0.86, wspace=0.5)
    fig.colorbar(sc, ax=[ax, ax2], label="distance from the centre [mm]", shrink=0.8)
    fig.suptitle(title or f"stone: {len(p.radius)} particles", fontsize=10)
    fig.savefig(path, dpi=110)
    plt.close(fig)


def contact_figure(peak_state, radius, path, title=""):
    """Both platens' contact polygons at the largest force, with the touching particles'
    circles (the paper's Fig. 8a), from a run's ``peak_state.npz``.

    Returns {plate name: area [m^2]} as drawn.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from ..runtime.contact_area import plane_basis, plate_contact, touching
    with np.load(peak_state) as d:
        pos, points, normals = d["pos"], d["plate_point"], d["plate_normal"]
        names, step = [str(x) for x in d["plate_name"]], int(d["step"])
    radius = np.asarray(radius, float)
    fig, ax = plt.subplots(figsize=(5.2, 4.6))
    # one frame for both plates: the lower plate's plane and basis, so that the
    # two polygons lie over each other as seen from above (the planes are
    # parallel: the areas are the runtime's own)
    t1, t2 = plane_basis(normals[0])
    areas = {}
    for k, (name, point, normal) in enumerate(zip(names, points, normals)):
        touch = touching(pos, radius, point, normal)
        poly, area = plate_contact(pos, radius, touch, points[0], normals[0])
        areas[name] = area
        if poly is None:
            continue
        rel = pos[touch] - points[0]
        xy = np.column_stack([rel @ t1, rel @ t2]) * 1e3
        colour = f"C{k}"
        for (x, y), r in zip(xy, radius[touch] * 1e3):
            ax.add_patch(plt.Circle((x, y), r, fill=False, color=colour, lw=0.6))
        ring = np.vstack([poly, poly[:1]]) * 1e3
        ax.plot(ring[:, 0], ring[:, 1], "-", color=colour,
                label=f"{name}: {len(xy)} particles, {area * 1e6:.0f} mm^2")
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.set_xlabel("in-plane x [mm]")
    ax.set_ylabel("in-plane y [mm]")
    # the legend under the axes: above them it covered the title
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.14), ncol=1)
    ax.set_title(title or f"contact areas at the largest force (step {step})", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return areas


def write_crushing_figures(run_dir, specimen):
    """stone.png (Fig. 7), stone.stl (the stone's polyhedron) and contact_areas.png
    (Fig. 8a) of a crushing run directory."""
    from pathlib import Path

    from ..runtime.loop import PEAK_STATE
    run_dir = Path(run_dir)
    stone_figure(specimen, run_dir / "stone.png")
    g = specimen.geometry
    if hasattr(g, "vertices"):
        import trimesh
        trimesh.convex.convex_hull(g.vertices()).export(run_dir / "stone.stl")
    if (run_dir / PEAK_STATE).exists():
        contact_figure(run_dir / PEAK_STATE, specimen.particles.radius,
                       run_dir / "contact_areas.png")
