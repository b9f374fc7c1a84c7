"""One packing per seed, shared by the runs of a study (a stone series, an envelope).

Each seed's packing is made once in ``out/packings/seed_K/`` and reused while
the values that shape it (``[run]``, ``[material]``, ``[solver]``,
``[packing]``) are the same; the runs read it through ``specimen.source``.
"""
import time
from pathlib import Path

from ..errors import GeodemError

PACKINGS = "packings"
PACKING_FILE = "packing.npz"
#: Beside each packing: the hash of the scene values that made it.
PACKING_KEY = "packing.key"


def _packing_key(scene_path, overrides):
    """Hash of what shapes a seed's packing (the sections geodem run keys specimens by)."""
    import hashlib

    from ..scene.schema import scene_with
    from ..construct.sections import PACKING_SECTIONS
    scene = scene_with(scene_path, overrides)
    text = "\n".join(f"{n}={getattr(scene, n)!r}" for n in PACKING_SECTIONS)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def pack_job(scene_path, overrides, run_dir, engine):
    """Worker job: the packing of one seed, written atomically (:func:`geodem.workflows.pool.run_parallel`)."""
    import os

    from ..scene.schema import scene_with
    from ..construct.packing import pack
    t0 = time.perf_counter()
    try:
        res = pack(scene_with(scene_path, overrides), progress=False)
        out = Path(run_dir)
        out.mkdir(parents=True, exist_ok=True)
        tmp = out / "packing.part.npz"
        res.specimen.save(tmp)
        os.replace(tmp, out / PACKING_FILE)
        (out / PACKING_KEY).write_text(_packing_key(scene_path, overrides) + "\n")
        return "done", {"n_particles": len(res.specimen.particles)}, time.perf_counter() - t0
    except Exception as exc:  # noqa: BLE001 - reported per seed, the others go on
        return f"failed: {type(exc).__name__}: {exc}", {}, time.perf_counter() - t0


def without_packing(overrides):
    """The overrides of runs that read their packing from ``specimen.source``: its
    ``[packing]`` values would only be recorded there, not used."""
    return {k: v for k, v in overrides.items() if not k.startswith("packing.")}


def make_seed_packings(scene_path, asked, out, jobs, quiet, what):
    """The packing of the scene with ``asked[seed]`` overrides for every seed that has none
    with these values yet (in ``out/packings/seed_K``); {seed: path}. A failed one is an
    error; ``what`` starts the progress line."""
    from .paths import STUDY_MARKER, claim
    from .pool import run_parallel
    folder = claim(out, STUDY_MARKER) / PACKINGS
    seeds = list(asked)
    paths = {k: (folder / f"seed_{k}" / PACKING_FILE).resolve() for k in seeds}

    def made(k):
        key = paths[k].parent / PACKING_KEY
        return paths[k].exists() and key.exists() and \
            key.read_text().strip() == _packing_key(scene_path, asked[k])
    todo = [(f"seed_{k}", asked[k]) for k in seeds if not made(k)]
    failed = []
    if not quiet:
        print(f"{what}; {len(seeds) - len(todo)} of {len(seeds)} made with these values")

    def done(name, status, metrics, wall):
        if not quiet:
            print(f"  packing {name}: {status}" + ("" if wall is None else f" ({wall:.1f} s)"),
                  flush=True)
        if status != "done":
            failed.append(f"{name}: {status}")

    run_parallel(todo, folder, scene_path, "reference", jobs, done, job=pack_job)
    if failed:
        raise GeodemError("packings failed, no specimen was run: " + "; ".join(failed))
    return paths
