"""Matplotlib for every figure: the Agg backend (no display), imported only when drawing."""


def pyplot():
    """``matplotlib.pyplot`` on the Agg backend."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def section_circles(ax, x, y, radius, values, cmap, vmin=None, vmax=None):
    """Particles of a slab drawn as circles of their true radius (data units).

    A scatter's markers are sized in points, so their size against the axes
    changes with the figure and the specimen; circles in data units are to scale.
    Sets equal aspect and limits that hold every circle; returns the collection
    (for a colour bar).
    """
    import numpy as np
    from matplotlib.collections import EllipseCollection
    from matplotlib.ticker import MaxNLocator
    x, y, d = (np.asarray(a, float) for a in (x, y, 2.0 * np.asarray(radius, float)))
    coll = EllipseCollection(d, d, np.zeros_like(d), units="xy", offsets=np.column_stack([x, y]),
                             offset_transform=ax.transData, cmap=cmap, edgecolors="none")
    coll.set_array(np.asarray(values, float))
    coll.set_clim(vmin, vmax)
    ax.add_collection(coll)
    if len(x):
        r = d / 2.0
        ax.set_xlim((x - r).min(), (x + r).max())
        ax.set_ylim((y - r).min(), (y + r).max())
    ax.set_aspect("equal")
    # a narrow slab's axis got a tick every millimetre or less: labels overlapped
    ax.xaxis.set_major_locator(MaxNLocator(nbins=4))
    ax.yaxis.set_major_locator(MaxNLocator(nbins=5))
    return coll


def points_per_unit(ax, fig, span):
    """Roughly how many points one data unit spans on a 3-D axes of ``span`` units.

    A 3-D scatter cannot draw true circles; this keeps its markers near their
    particles' size whatever the figure's size or the specimen's extent.
    """
    box = ax.get_position()
    width_in = min(box.width * fig.get_figwidth(), box.height * fig.get_figheight())
    # the projected cube takes ~0.7 of its axes' box
    return 0.7 * width_in * 72.0 / max(float(span), 1e-12)


def few_ticks_3d(ax, n=4):
    """At most ``n`` ticks on each axis of a 3-D view (a 10 mm depth got one a millimetre,
    labels run together)."""
    from matplotlib.ticker import MaxNLocator
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(MaxNLocator(nbins=n))
