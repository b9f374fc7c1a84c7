"""Spheres among themselves: which touch (a k-d tree; the solver keeps its own lists)."""
import numpy as np


def touching_pairs(pos, radius):
    """Pairs (i < j) with ``|x_i - x_j| < r_i + r_j`` (k-d tree, for saved packings)."""
    from scipy.spatial import cKDTree
    tree = cKDTree(pos)
    pairs = tree.query_pairs(2.0 * radius.max(), output_type="ndarray")
    if len(pairs) == 0:
        return np.zeros(0, np.int64), np.zeros(0, np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(pos[j] - pos[i], axis=1)
    keep = d < radius[i] + radius[j]
    return i[keep], j[keep]
