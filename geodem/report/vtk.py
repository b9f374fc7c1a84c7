"""VTK files of spheres and bonds (meshio), for ParaView (use a Glyph filter
with the ``radius`` point data as scale, "scale by scalar", factor 2)."""
import numpy as np


def write_spheres(path, pos, radius, **point_data):
    """Write particles as VTK points with ``radius`` and any extra per-particle arrays."""
    import meshio
    n = len(radius)
    data = {"radius": np.asarray(radius, float)}
    for k, v in point_data.items():
        data[k] = np.asarray(v)
    cells = [("vertex", np.arange(n).reshape(-1, 1))]
    meshio.write(path, meshio.Mesh(np.asarray(pos, float), cells, point_data=data))


def write_bonds(path, pos, bond_i, bond_j, **cell_data):
    """Write bonds as VTK line cells between particle centres."""
    import meshio
    lines = np.stack([bond_i, bond_j], axis=1).astype(np.int64)
    data = {k: [np.asarray(v)] for k, v in cell_data.items()}
    meshio.write(path, meshio.Mesh(np.asarray(pos, float), [("line", lines)], cell_data=data))


def write_state(run_dir, tag, pos, radius, bond_i, bond_j, intact, bond_force, breakable,
                cluster, **point_data):
    """``particles_{tag}.vtu`` (coloured by broken-bond fraction) and ``bonds_{tag}.vtu`` (the
    intact bonds with their force) of one moment of a run, for every engine."""
    from pathlib import Path

    from ..analysis.stress_strain import broken_fraction
    frac = broken_fraction(len(pos), bond_i, bond_j, intact)
    write_spheres(Path(run_dir) / f"particles_{tag}.vtu", pos, radius, broken_fraction=frac,
                  cluster=cluster, **point_data)
    write_bonds(Path(run_dir) / f"bonds_{tag}.vtu", pos, bond_i[intact], bond_j[intact],
                force=bond_force[intact], breakable=breakable[intact].astype(np.int8))
