"""Force chains of a bed: the normal forces between its stones, from positions alone.

A contact between two stones is linear-elastic in its normal direction on every engine
(Eq. 1-2, ``F_n = k delta`` with ``k = pi/2 E r_ij``), so its normal force follows from
the particles' positions alone and a run of any engine gives the same chains from its
``final_state.npz``. (The tangential springs' history is not in a state file: the chains
are the normal forces, as force chains are usually drawn.) Contacts between fragments of
one broken stone are not counted: their pairs may carry a broken bond's rest contact.
"""
import numpy as np
import pandas as pd

#: The columns of ``force_chains.csv``: a row per pair of stones in contact.
CHAIN_COLUMNS = ("stone_a", "stone_b", "contacts", "normal_force_N", "x_m", "y_m", "z_m")


def stone_contacts(pos, radius, body, youngs_modulus):
    """The particle contacts between different stones and their normal forces.

    Parameters
    ----------
    pos : (N, 3) array
        Particle centres [m].
    radius : (N,) array
        Particle radii [m].
    body : (N,) int array
        Each particle's stone (>= 0).
    youngs_modulus : float
        The contacts' E [Pa] (the scene's ``material.youngs_modulus``).

    Returns
    -------
    i, j : int arrays
        The particles of each contact (``body[i] != body[j]``).
    force : (M, 3) array
        The normal force on ``j`` [N] (along ``pos[j] - pos[i]``).
    point : (M, 3) array
        The contact points, midway along the overlap [m].
    """
    from scipy.spatial import cKDTree

    from ..runtime.laws import contact_stiffness
    pos, radius, body = np.asarray(pos, float), np.asarray(radius, float), np.asarray(body)
    pairs = cKDTree(pos).query_pairs(2.0 * float(radius.max()), output_type="ndarray")
    if len(pairs) == 0:
        pairs = np.zeros((0, 2), np.int64)
    i, j = pairs[:, 0], pairs[:, 1]
    d = np.linalg.norm(pos[j] - pos[i], axis=1)
    delta = radius[i] + radius[j] - d
    keep = (body[i] != body[j]) & (delta > 0.0) & (d > 0.0)
    i, j, d, delta = i[keep], j[keep], d[keep], delta[keep]
    n = (pos[j] - pos[i]) / d[:, None]
    k = contact_stiffness(youngs_modulus, 0.5 * (radius[i] + radius[j]))
    force = (k * delta)[:, None] * n
    point = pos[i] + (radius[i] - 0.5 * delta)[:, None] * n
    return i, j, force, point


def chain_table(pos, radius, body, youngs_modulus):
    """A row per pair of stones in contact (:data:`CHAIN_COLUMNS`): how many particle
    contacts it has, the magnitude of their summed normal forces and their mean point."""
    i, j, force, point = stone_contacts(pos, radius, body, youngs_modulus)
    if len(i) == 0:
        return pd.DataFrame(columns=list(CHAIN_COLUMNS))
    a, b = np.asarray(body)[i], np.asarray(body)[j]
    # orient every force from the lower stone number to the higher before summing
    flip = a > b
    force = np.where(flip[:, None], -force, force)
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    df = pd.DataFrame({"stone_a": lo, "stone_b": hi, "fx": force[:, 0], "fy": force[:, 1],
                       "fz": force[:, 2], "x_m": point[:, 0], "y_m": point[:, 1],
                       "z_m": point[:, 2]})
    g = df.groupby(["stone_a", "stone_b"], sort=True)
    out = g.agg(contacts=("fx", "size"), fx=("fx", "sum"), fy=("fy", "sum"),
                fz=("fz", "sum"), x_m=("x_m", "mean"), y_m=("y_m", "mean"),
                z_m=("z_m", "mean")).reset_index()
    out["normal_force_N"] = np.sqrt(out["fx"] ** 2 + out["fy"] ** 2 + out["fz"] ** 2)
    return out[list(CHAIN_COLUMNS)]


def chain_statistics(table):
    """Measures of a chain table: the pairs in contact, the largest and the mean force,
    and the share of the pairs above the mean force (the strong network, Radjai et al.,
    Phys. Rev. Lett. 80 (1998) 61) and of the force they carry."""
    f = np.asarray(table["normal_force_N"], float)
    if len(f) == 0:
        return {"stone_pairs": 0, "max_force_N": 0.0, "mean_force_N": 0.0,
                "strong_fraction": 0.0, "strong_force_share": 0.0}
    strong = f > f.mean()
    return {"stone_pairs": int(len(f)), "max_force_N": float(f.max()),
            "mean_force_N": float(f.mean()), "strong_fraction": float(strong.mean()),
            "strong_force_share": float(f[strong].sum() / f.sum()) if f.sum() > 0 else 0.0}
