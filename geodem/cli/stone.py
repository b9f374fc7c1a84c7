"""``geodem stone SCENE``: the scene's ballast stone, as a mesh, a table of shape measures
and, unless ``--shape-only``, the bonded stone itself (section 4.1, Fig. 7).

Written to ``-o DIR``: ``stone.stl`` and ``stone.obj`` (the polyhedron, trimesh),
``stone.json`` (volume, equivalent diameter, elongation, flatness, sphericity,
faces, semi-axes; with particles: their number, bonds, the placement), and
with particles ``specimen.npz`` (reusable as ``specimen.source``) and
``stone.png``.
"""
import json
from pathlib import Path

from ..errors import SceneError


def shape_of(scene):
    """The scene's stone polyhedron alone, scaled to ``stone.size`` (which must be set)."""
    from ..construct.specimen import _STONE_STREAM
    from ..construct.stones import ellipsoid_stone, scaled_stone
    st = scene.stone
    if not st.size > 0:
        raise SceneError("stone.size", "--shape-only needs the stone's size (its equivalent "
                         "diameter, e.g. \"50 mm\"): without particles nothing else sets it")
    shape = ellipsoid_stone(1.0, aspect=st.aspect, variation=st.variation,
                            surface_move=st.surface_move, normal_move=st.normal_move,
                            sets=st.sets, seed=[scene.run.seed, _STONE_STREAM])
    f = st.size / shape.measures()["equivalent_diameter_m"]
    return scaled_stone(shape, f, (0.0, 0.0, 0.0))


def main(args):
    """``geodem stone SCENE [--set K=V] [-o DIR] [--shape-only] [--json]``."""
    from ..workflows.paths import check_run_dir, claim, writable_dir
    from .common import load_args
    scene = load_args(args)
    if scene.specimen.shape != "stone":
        raise SceneError("specimen.shape", f"is {scene.specimen.shape!r}: geodem stone needs "
                         "a stone scene (shape = 'stone', the [stone] section)")
    # a folder of the user's own is refused, as a run's is: this writes specimen.npz,
    # stone.png and stone.stl there (they deleted a user's files of those names)
    out = check_run_dir(writable_dir(Path(args.output) if args.output
                                     else Path("runs") / f"{scene.run.name}_stone", "-o"), "-o")
    if args.shape_only:
        shape = shape_of(scene)
        info = {**shape.measures(), "semi_axes_m": list(shape.semi_axes)}
        mesh = shape.mesh()
        specimen = None
    else:
        from ..construct.specimen import build_specimen
        import trimesh
        specimen = build_specimen(scene, Path(args.scene).resolve().parent,
                                  progress=not args.json)
        info = dict(specimen.info["stone"])
        info.update(n_particles=len(specimen.particles), n_bonds=len(specimen.bonds))
        mesh = trimesh.convex.convex_hull(specimen.geometry.vertices())
    claim(out)
    # a bonded stone written here before belongs to another call: no stale files
    for name in ("stone.stl", "stone.obj", "stone.json", "specimen.npz", "stone.png"):
        (out / name).unlink(missing_ok=True)
    mesh.export(out / "stone.stl")
    mesh.export(out / "stone.obj")
    if specimen is not None:
        from ..report.stones import stone_figure
        specimen.save(out / "specimen.npz")
        stone_figure(specimen, out / "stone.png")
    (out / "stone.json").write_text(json.dumps(info, indent=2) + "\n")
    if args.json:
        print(json.dumps(info, indent=2))
        return 0
    print(f"stone of {scene.run.name!r} (seed {scene.run.seed}) in {out}:")
    for key in ("volume_m3", "equivalent_diameter_m", "elongation", "flatness", "sphericity",
                "faces", "n_particles", "n_bonds"):
        if key in info:
            v = info[key]
            print(f"  {key:24s} {v:.4g}" if isinstance(v, float) else f"  {key:24s} {v}")
    files = ["stone.stl", "stone.obj", "stone.json"] + (
        ["specimen.npz", "stone.png"] if specimen is not None else [])
    print("  files: " + ", ".join(files))
    return 0
