"""``geodem info``, ``scene``, ``materials``, ``engines``: what a specimen, a scene, the
presets and the engines are."""
import json

from ..errors import GeodemError
from .common import load_args


def _print_summary(d, quiet=False):
    width = max(len(k) for k in d)
    for k, v in d.items():
        if isinstance(v, float):
            v = f"{v:.6g}"
        print(f"{k:<{width}}  {v}")


def cmd_info(args):
    from ..construct.statistics import packing_statistics
    from ..specimen import Specimen

    sp = Specimen.load(args.file)
    E = sp.info.get("youngs_modulus_Pa")
    if E is None:
        raise GeodemError(f"{args.file}: the specimen does not record the contact modulus")
    stats = packing_statistics(sp.particles.pos, sp.particles.radius, sp.geometry, E)
    stats.pop("coordination_per_particle")
    stats["n_bonds"] = len(sp.bonds)
    if len(sp.bonds):
        stats["mean_bond_coordination"] = 2.0 * len(sp.bonds) / len(sp.particles)
    if args.json:
        print(json.dumps(stats, indent=2))
    else:
        _print_summary(stats)
    return 0


def cmd_scene(args):
    from ..scene.schema import dump_scene, scene_doc
    if args.doc:
        print(scene_doc())
        return 0
    if args.scene is None:
        raise GeodemError("scene: give a scene file to validate and print resolved, or --doc "
                          "for every key")
    scene = load_args(args)
    print(dump_scene(scene))
    return 0


def cmd_materials(args):
    from ..scene.materials import materials_doc
    print("\n".join(materials_doc()))
    return 0


def cmd_engines(args):
    import json as _json

    from ..engines import engine_table
    rows = engine_table()
    if args.json:
        print(_json.dumps(rows, indent=2))
        return 0
    for r in rows:
        state = f"available, {r['version']}" if r["available"] else "not available"
        print(f"{r['engine']:10s} {state}")
        print(f"{'':10s} {r['details']}" + (f" ({r['executable']})" if r["executable"] else ""))
    return 0
