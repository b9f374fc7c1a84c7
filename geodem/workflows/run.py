"""``geodem run``: scene -> bonded specimen -> load case -> engine -> run directory.

Kept out of cli.py so that the command stays thin and ``geodem --help`` fast.
"""
import dataclasses
import hashlib
from pathlib import Path

from ..construct.sections import PACKING_SECTIONS
from ..errors import GeodemError
from ..scene.schema import dump_scene

#: Sections that determine the bonded specimen (the cache key). The packing
#: is integrated with ``[solver]``'s time step, damping and skin, so those
#: shape it too; ``solver.threads`` does not (the solver is bit-identical for
#: any thread count, see tests/engines/test_determinism.py).
BUILD_SECTIONS = PACKING_SECTIONS + ("specimen", "stone", "bonds", "clusters")
#: The code that builds a specimen: a change in it changes the specimen.
_BUILD_CODE = ("construct", "solver", "geometry", "specimen.py")


def _code_hash():
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent.parent
    for part in _BUILD_CODE:
        p = root / part
        for f in sorted(p.rglob("*.py")) if p.is_dir() else [p]:
            h.update(f.read_bytes())
    return h.hexdigest()


def build_key(scene, scene_dir):
    """Hash of everything that shapes the specimen: scene sections, source file, code."""
    # neither the thread count nor the accuracy preset's name shapes it (a
    # preset's values are in their sections)
    solver = dataclasses.replace(scene.solver, threads=0, accuracy="")
    parts = [f"{name}={solver if name == 'solver' else getattr(scene, name)!r}"
             for name in BUILD_SECTIONS]
    src = scene.specimen.source
    if src:
        p = Path(src) if Path(src).is_absolute() else Path(scene_dir) / src
        parts.append(f"{p.resolve()}:{p.stat().st_mtime_ns if p.exists() else 0}")
    parts.append(_code_hash())
    return hashlib.sha256("\n".join(parts).encode()).hexdigest()[:16]


def get_specimen(scene, scene_dir, run_dir, progress=True):
    """The bonded specimen, reused from ``run_dir/specimen.npz`` when built from the same inputs.

    Returns (specimen, reused); ``specimen.info["reused"]`` says the same, so
    that it reaches result.json. A cache whose content no longer has the
    fingerprint it was built with (edited by hand, or by another tool) is
    rebuilt, not reused under the scene's name.
    """
    from ..construct.specimen import build_specimen
    from ..specimen import Specimen
    key = build_key(scene, scene_dir)
    cached = Path(run_dir) / "specimen.npz"
    if cached.is_file():
        try:
            sp = Specimen.load(cached)
        except GeodemError:  # an unreadable cache is rebuilt
            sp = None
        if sp is not None and sp.info.get("build_key") == key \
                and sp.info.get("built_fingerprint") == sp.fingerprint():
            sp.info["reused"] = True
            return sp, True
    sp = build_specimen(scene, scene_dir, progress=progress)
    sp.info["build_key"] = key
    sp.info["built_fingerprint"] = sp.fingerprint()
    sp.info["reused"] = False
    return sp, False


STATUS_MESSAGES = {
    "no_failure": "the specimen did not fail: up to the end of the run (strain {strain:.4g} "
                  "%, stop: {stop}) the stress never fell below test.drop_fraction of its "
                  "maximum ({max:.4g} MPa, a lower bound of the strength) with bonds "
                  "breaking; no peak strength exists. Load it further (test.max_strain, "
                  "test.max_steps) or check that the bonds can break at these strains",
    "failed_before_loading": "the specimen failed before the loading started: "
                             "{before} of {breakable} breakable bonds broke {phase}; the run "
                             "stopped there",
    "confinement_not_reached": "the confining phase did not reach sigma_3 within "
                               "triaxial.tolerance in its time budget (see log.txt: the axial "
                               "and lateral stress it ended at); the run stopped before the "
                               "loading",
    "no_data": "the run recorded no usable history: {reason}",
    "failed_at_onset": "the specimen failed at the onset of the loading: its bonds gave way "
                       "within the first rows ({broken} of {breakable} breakable bonds broken "
                       "by the end); no modulus or strength is a property of the rock. Are "
                       "the strengths in the right unit (geodem scene shows them in SI)?",
    "impossible_modulus": "the measured modulus exceeds what the specimen's bonds can give "
                          "(see the warning): the run measured its frame or a broken packing",
}


def status_message(metrics):
    """One line that says why a finished run has no result, or None when it has one."""
    st = metrics.get("status")
    if st == "ok":
        return None
    mx = metrics.get("max_stress_Pa")
    return STATUS_MESSAGES[st].format(
        max=(mx or 0.0) / 1e6, strain=100 * (metrics.get("final_strain") or 0.0),
        stop=metrics.get("stop_reason"), before=metrics.get("bonds_broken_before_loading"),
        breakable=metrics.get("n_breakable_bonds"),
        broken=(metrics.get("bonds_broken_tension") or 0)
        + (metrics.get("bonds_broken_compression") or 0),
        reason=metrics.get("no_data_reason") or "fewer than two rows, or every row dynamic",
        phase=_phase_before_loading(metrics.get("confinement_Pa")))


def _phase_before_loading(confinement):
    """Where a specimen that failed before its loading was: settling, or being confined."""
    if confinement:
        return (f"while it settled and was confined to sigma_3 = {confinement / 1e6:.4g} MPa "
                "(the confining ramp: a confinement beyond what its bonds bear?)")
    return "while it settled (bonds beyond their strength at t = 0?)"


def scene_as_used(scene, specimen):
    """TOML of the scene as the run used it.

    With ``specimen.source`` the packing is the source's, not one made from
    ``[packing]``: that section is replaced by the one the source records,
    so that the run directory never shows a value that was not used.
    """
    from ..scene.fields import build_section
    from ..scene.schema import SECTIONS
    if not scene.specimen.source:
        return dump_scene(scene)
    recorded = specimen.info.get("scene_sections", {}).get("packing")
    head = (f"# The specimen comes from specimen.source = {scene.specimen.source!r}; "
            "[packing] is what made that source")
    if recorded is None:
        head += " -- not recorded in the source: the values below were NOT used"
    else:
        scene = scene.replace(packing=build_section(SECTIONS["packing"], "packing", recorded))
    return head + "\n" + dump_scene(scene)


def run_scene(scene, scene_dir, run_dir=None, engine="reference", progress=True, notify=None,
              on_row=None):
    """Build, write, run and evaluate one scene; return (Result, metrics).

    ``engine``: a name or an :class:`~geodem.engines.interface.Engine`.
    ``notify(message)``, when given, hears before the run starts that the
    specimen is reused and what is wrong with it (bonds beyond their
    strength at t = 0, too few particles); result.json holds the same.
    ``on_row(row, loading_strain)``: called after each history row by an in-process
    engine (a study's job asks there whether it was cancelled).
    """
    from .execute import run_engine
    eng, specimen, loadcase, params, run_dir, cached, text = _prepare(
        scene, scene_dir, run_dir, engine, progress, notify, running=True)
    res = run_engine(eng, specimen, loadcase, params, run_dir, scene_text=text,
                     progress=progress, before_result=write_figures, on_row=on_row)
    res.extra["specimen_cached"] = cached
    return res, res.metrics


def write_scene(scene, scene_dir, run_dir=None, engine="reference", progress=True, notify=None):
    """Build the specimen and write the engine's run directory without running it."""
    eng, specimen, loadcase, params, run_dir, _, text = _prepare(
        scene, scene_dir, run_dir, engine, progress, notify, running=False)
    return eng.write(specimen, loadcase, params, run_dir, text)


def _prepare(scene, scene_dir, run_dir, engine, progress, notify, running):
    """Engine, specimen, load case, params and run directory of a scene (both above;
    ``running``: the run directory is run here, not only written)."""
    from ..engines import get_engine
    from .paths import check_run_dir, claim
    from ..loadcases import ignored_settings, ignored_stone_settings, ignored_triaxial_settings
    from ..scene.compile import compile_run
    eng = get_engine(engine) if isinstance(engine, str) else engine
    eng.check_scene(scene, running)     # before a packing that may take minutes
    run_dir = check_run_dir(Path(run_dir) if run_dir else Path("runs") / scene.run.name,
                            "run directory")
    # the folder is neither made nor cleared before the scene, its specimen and the load
    # case are accepted: a refused run leaves no folder, and an earlier run's results
    # where they were (the engine's write clears them, rundir.clear_old_outputs)
    specimen, cached = get_specimen(scene, scene_dir, run_dir, progress)
    loadcase, params = compile_run(scene, specimen)
    claim(run_dir)
    # with the specimen's own warnings, into result.json (not only to the terminal)
    specimen.info["warnings"] = list(dict.fromkeys(
        specimen.info.get("warnings", []) + _resolution_warnings(scene, specimen)))
    if notify is not None:
        if cached:
            notify(f"reusing the specimen in {run_dir / 'specimen.npz'} (built from the same "
                   "scene, source and code)")
        for w in (scene.material.unit_warnings() + specimen.info.get("warnings", [])
                  + ignored_settings(scene.test)
                  + ignored_stone_settings(scene) + ignored_triaxial_settings(scene)):
            notify(f"warning: {w}")
    return eng, specimen, loadcase, params, run_dir, cached, scene_as_used(scene, specimen)


def _resolution_warnings(scene, specimen):
    """A calibrated material used at another particle count (scene/materials.py); a stone
    keeps its packing's particle size, so its count says nothing of the resolution."""
    from ..scene.materials import resolution_warning
    if scene.specimen.shape in ("stone", "bed"):
        return []
    w = resolution_warning(scene.material, len(specimen.particles))
    return [w] if w else []


def write_figures(run_dir, metrics=None):
    """The figures of a finished run: stress_strain.png and failure.png of every run, and
    its kind's own (a stone's crushing, a triaxial membrane); the drawing is
    :mod:`geodem.report`'s."""
    import numpy as np

    from ..scene.kinds import get_kind
    from ..engines.rundir import FINAL_STATE
    from ..report.figures import plot_failure, plot_stress_strain
    from ..analysis.results import parse_run_dir
    from ..analysis.stress_strain import broken_fraction
    run_dir = Path(run_dir)
    res = parse_run_dir(run_dir)
    kind = res.loadcase.kind
    m = metrics or res.metrics or {}
    title = f"{run_dir.name}: {get_kind(kind).label}"
    if m.get("mean_bond_coordination") is not None:
        title += f", bond coordination {m['mean_bond_coordination']:.2f}"
    plot_stress_strain(run_dir / "stress_strain.png", {"": res.history}, kind, title)
    fs = run_dir / FINAL_STATE
    if fs.exists():
        sp = res.specimen()
        with np.load(fs) as d:
            frac = broken_fraction(len(sp.particles), sp.bonds.i, sp.bonds.j, d["intact"])
            pos = d["pos"]
        p0 = sp.particles.pos
        plot_failure(run_dir / "failure.png", pos, sp.particles.radius, frac,
                     int(res.loadcase.axis), title, bounds=(p0.min(axis=0), p0.max(axis=0)))
    if kind in ("oedometer", "sleeper"):
        from ..report.bed import write_bed_figures
        write_bed_figures(run_dir, res.specimen(), res.params.material.youngs_modulus)
    if kind == "crushing":
        from ..report.stones import write_crushing_figures
        write_crushing_figures(run_dir, res.specimen())
    if res.loadcase.pressure_plates:
        from ..report.triaxial import write_triaxial_figures
        write_triaxial_figures(run_dir, m)
