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


def convert_snapshots(run_dir):
    """Every engine's ``snapshot_*.npz`` and ``final_state.npz`` as particles_*.vtu and
    bonds_*.vtu (ParaView); a snapshot is removed once converted.

    Particles carry their broken-bond fraction, cluster, glued group (0: free)
    and intact bond count; bonds their force and whether they can break.
    """
    from pathlib import Path

    from ..runtime import contract
    from ..runtime.loop import FINAL_STATE, SNAPSHOT_PREFIX, load_specimen
    run_dir = Path(run_dir)
    spec = load_specimen(str(run_dir))
    lc, _ = contract.read_inputs(str(run_dir))
    group = np.zeros(len(spec["radius"]), np.int32)
    for k, grp in enumerate(lc.groups, start=1):
        group[np.asarray(grp.particles, np.int64)] = k
    bi, bj = np.asarray(spec["bond_i"], np.int64), np.asarray(spec["bond_j"], np.int64)
    snaps = [(s.stem[len(SNAPSHOT_PREFIX):], s)
             for s in sorted(run_dir.glob(SNAPSHOT_PREFIX + "*.npz"))]
    for tag, path in snaps + [("final", run_dir / FINAL_STATE)]:
        with np.load(path) as d:
            intact = np.asarray(d["intact"], bool)
            count = (np.bincount(bi[intact], minlength=len(group))
                     + np.bincount(bj[intact], minlength=len(group)))
            write_state(run_dir, tag, d["pos"], spec["radius"], bi, bj, intact,
                        d["bond_force"], spec["bond_breakable"], spec["cluster"],
                        intact_bonds=count, group=group)
        if tag != "final":
            path.unlink()
