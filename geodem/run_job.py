"""``geodem run``: scene -> bonded specimen -> load case -> engine -> run directory.

Kept out of cli.py so that the command stays thin and ``geodem --help`` fast.
"""
import hashlib
from pathlib import Path

from .scene import dump_scene

#: Sections that determine the bonded specimen (the cache key).
BUILD_SECTIONS = ("run", "material", "packing", "specimen", "bonds", "clusters")

PAPER = {
    "youngs_modulus_Pa": (65e9, "E [GPa]", 1e-9),
    "peak_stress_Pa": (200e6, "C0 [MPa]", 1e-6),
    "breakage_strain": (0.003, "breakage strain [%]", 100),
    "crack_initiation_stress_Pa": (None, "crack initiation [MPa]", 1e-6),
    "compression_break_fraction": (0.40, "compression breaks [%]", 100),
    "mean_bond_coordination": (6.6, "mean bond coordination", 1),
}


def build_key(scene, scene_dir):
    """Hash of everything that shapes the specimen (a source by path and mtime)."""
    parts = [f"{name}={getattr(scene, name)!r}" for name in BUILD_SECTIONS]
    src = scene.specimen.source
    if src:
        p = Path(src) if Path(src).is_absolute() else Path(scene_dir) / src
        parts.append(f"{p.resolve()}:{p.stat().st_mtime_ns if p.exists() else 0}")
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def get_specimen(scene, scene_dir, run_dir, progress=True):
    """The bonded specimen, reused from ``run_dir/specimen.npz`` when built from the same inputs."""
    from .build.specimen import build_specimen
    from .model import Specimen
    key = build_key(scene, scene_dir)
    cached = Path(run_dir) / "specimen.npz"
    if cached.exists():
        try:
            sp = Specimen.load(cached)
            if sp.info.get("build_key") == key:
                return sp, True
        except Exception:  # noqa: BLE001 - an unreadable cache is rebuilt
            pass
    sp = build_specimen(scene, scene_dir, progress=progress)
    sp.info["build_key"] = key
    return sp, False


def paper_rows(metrics):
    """(label, ours, paper) rows for the comparison table."""
    kind = metrics.get("kind")
    rows = []
    if kind == "uniaxial_compression":
        keys = list(PAPER)
    elif kind == "direct_tension":
        keys = ["youngs_modulus_Pa", "compression_break_fraction", "mean_bond_coordination"]
    else:
        keys = ["compression_break_fraction", "mean_bond_coordination"]
    for k in keys:
        ref, label, scale = PAPER[k]
        if kind == "direct_tension" and k == "compression_break_fraction":
            ref = 0.20
        if kind == "brazilian" and k == "compression_break_fraction":
            ref = None
        v = metrics.get(k)
        rows.append((label, None if v is None else v * scale, None if ref is None else ref * scale))
    if kind in ("direct_tension", "brazilian"):
        v = metrics.get("tensile_strength_Pa")
        label = "T_B [MPa]" if kind == "brazilian" else "tensile strength [MPa]"
        rows.insert(0, (label, None if v is None else v * 1e-6, 20.0 if kind == "brazilian" else None))
    rows.append(("peak strain [%]", 100 * metrics["peak_strain"]
                 if metrics.get("peak_strain") is not None else None, None))
    rows.append(("wall time [s]", metrics.get("wall_time_s"), None))
    return rows


def format_table(metrics):
    lines = [f"{'':28s} {'geodem':>10s} {'paper':>10s}"]
    for label, ours, ref in paper_rows(metrics):
        a = "-" if ours is None else f"{ours:10.3g}"
        b = "-" if ref is None else f"{ref:10.3g}"
        lines.append(f"{label:28s} {a:>10s} {b:>10s}")
    return "\n".join(lines)


def run_scene(scene, scene_dir, run_dir=None, engine="reference", progress=True):
    """Build, write, run and evaluate one scene; return (Result, metrics)."""
    from .engines import base, get_engine
    from .loadcases import loadcase_from_scene
    from .report.tests import write_figures
    eng = get_engine(engine)
    run_dir = Path(run_dir) if run_dir else Path("runs") / scene.run.name
    specimen, cached = get_specimen(scene, scene_dir, run_dir, progress)
    loadcase = loadcase_from_scene(scene, specimen)
    params = base.params_from_scene(scene, specimen, loadcase)
    eng.write(specimen, loadcase, params, run_dir, scene_text=dump_scene(scene))

    def figures(rd, metrics):
        write_figures(rd, metrics)

    res = eng.run(run_dir, progress=progress, before_result=figures)
    res.extra["specimen_cached"] = cached
    return res, res.metrics
