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


def pack_job(task, stop):
    """Worker job: the packing of one seed, written atomically; its
    :class:`~geodem.workflows.executors.Outcome` (its hash: :func:`_packing_key`)."""
    import os

    from .executors import Outcome
    from ..scene.schema import scene_with
    from ..construct.packing import pack
    t0 = time.perf_counter()
    key = ""
    try:
        key = _packing_key(task.scene_path, task.overrides)
        res = pack(scene_with(task.scene_path, task.overrides), progress=False)
        out = Path(task.run_dir)
        out.mkdir(parents=True, exist_ok=True)
        tmp = out / "packing.part.npz"
        res.specimen.save(tmp)
        os.replace(tmp, out / PACKING_FILE)
        (out / PACKING_KEY).write_text(key + "\n")
        return Outcome("done", {"n_particles": len(res.specimen.particles)},
                       time.perf_counter() - t0, key)
    except Exception as exc:  # noqa: BLE001 - reported per seed, the others go on
        return Outcome(f"failed: {type(exc).__name__}: {exc}", {}, time.perf_counter() - t0,
                       key)


def without_packing(overrides):
    """The overrides of runs that read their packing from ``specimen.source``: its
    ``[packing]`` values would only be recorded there, not used."""
    return {k: v for k, v in overrides.items() if not k.startswith("packing.")}


def make_seed_packings(scene_path, asked, out, executor, quiet, what):
    """The packing of the scene with ``asked[seed]`` overrides for every seed that has none
    with these values yet (in ``out/packings/seed_K``), made on ``executor``; {seed: path}.
    A failed one is an error; ``what`` starts the progress line."""
    from .executors import Task, run_study
    from .paths import STUDY_MARKER, claim
    folder = claim(out, STUDY_MARKER) / PACKINGS
    seeds = list(asked)
    paths = {k: (folder / f"seed_{k}" / PACKING_FILE).resolve() for k in seeds}
    keys = {k: _packing_key(scene_path, asked[k]) for k in seeds}

    def made(k):
        key = paths[k].parent / PACKING_KEY
        return paths[k].exists() and key.exists() and key.read_text().strip() == keys[k]
    todo = [Task(f"seed_{k}", str(scene_path), asked[k], str(folder / f"seed_{k}"),
                 "reference", keys[k]) for k in seeds if not made(k)]
    failed = []
    if not quiet:
        print(f"{what}; {len(seeds) - len(todo)} of {len(seeds)} made with these values")

    def done(run):
        if run.failed:
            failed.append(f"{run.name}: {run.status}")

    run_study(executor, todo, pack_job, done, quiet, label="packing ")
    if failed:
        raise GeodemError("packings failed, no specimen was run: " + "; ".join(failed))
    return paths
