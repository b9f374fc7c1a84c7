"""``geodem pack SCENE -o OUT.npz``: a dense packing by inflation (Eq. 3/4), with its
history, size table, Fig. 1a/1b and VTK beside it."""
from pathlib import Path

from ..workflows.paths import writable_file
from .common import load_args
from .inspect import _print_summary


def packing_outputs(out):
    """Paths of the files ``geodem pack -o OUT.npz`` writes beside OUT.npz."""
    out = Path(out)
    stem = out.with_suffix("")
    return {
        "specimen": out,
        "history": Path(f"{stem}_history.csv"),
        "sizes": Path(f"{stem}_sizes.csv"),
        "fig1a": Path(f"{stem}_fig1a.png"),
        "fig1b": Path(f"{stem}_fig1b.png"),
        "vtk": Path(f"{stem}.vtu"),
    }


def _refuse_to_replace(path):
    """A packing may replace an earlier packing of ``geodem pack``, not another file (a
    bonded specimen, a user's npz): that overwrote a run's specimen without a word."""
    from ..errors import GeodemError
    from ..specimen import Specimen
    if not path.exists():
        return
    try:
        old = Specimen.load(path)
    except GeodemError:
        old = None
    if old is None or old.info.get("kind") != "packing" or len(old.bonds):
        raise GeodemError(f"-o: {path} exists and is no packing of geodem pack (a bonded "
                          "specimen, or another file): name another file, or remove it first")


def cmd_pack(args):
    import os

    import pandas as pd

    from ..construct.packing import pack
    from ..report.packing import plot_coordination, plot_size_distribution
    from ..report.vtk import write_spheres

    scene = load_args(args)
    paths = packing_outputs(writable_file(args.output, "-o", ".npz"))
    _refuse_to_replace(paths["specimen"])
    paths["specimen"].parent.mkdir(parents=True, exist_ok=True)
    res = pack(scene, progress=not args.quiet, history_path=paths["history"])
    sp = res.specimen
    pd.DataFrame({"radius_before_m": res.radii_before,
                  "radius_after_m": sp.particles.radius}).to_csv(paths["sizes"], index=False)
    label = f"Eq. 4, c_hat = {scene.packing.c_hat:g}" if scene.packing.growth == "coordination" \
        else "Eq. 3"
    plot_size_distribution(paths["fig1a"], res.radii_before, sp.particles.radius,
                           f"{scene.run.name}: size distribution ({label})")
    plot_coordination(paths["fig1b"], {label: res.history}, f"{scene.run.name}: coordination")
    write_spheres(paths["vtk"], sp.particles.pos, sp.particles.radius,
                  coordination=res.coordination)
    # The specimen is written last and atomically: its presence means "finished".
    tmp = paths["specimen"].with_name(paths["specimen"].name + ".part.npz")
    sp.save(tmp)
    os.replace(tmp, paths["specimen"])
    summary = {k: v for k, v in res.statistics.items()}
    summary["wall_time_s"] = round(res.wall_time_s, 2)
    summary["steps"] = sp.info["steps"]
    _print_summary(summary, args.quiet)
    return 0
