"""A point of parameter space measured over seeds: what calibrate and sensitivity evaluate.

A *response* is what a study reads off a point: a metric of ``result.json`` (a
key, or a dotted path into it such as ``failure.crack_initiation_over_peak``),
from the study's scene or from another test's scene (``T_B@granite_brazilian.toml``),
or a Mohr-Coulomb friction angle between two confinements of a triaxial scene
(``phi[0,1MPa]@granite_triaxial.toml``), taken seed by seed from the pair of peak
strengths the two confinements give on the same seed's specimen.

A *point* is a set of ``--set`` overrides. :func:`measure` runs every seed of it
on every scene its responses need, through the batch machinery
(:mod:`geodem.workflows.batch`: resumable, parallel): each point's runs live in
``OUT/points/<hash of the point>/<scene>/``, so a study interrupted and started
again finds the points it had measured and runs only what is missing.

Every point reads each seed's packing from ``OUT/packings/<scene>/`` (``specimen.source``,
as a series or an envelope shares them), made with the point's packing keys but the
scene's own material (a point's ``material.*`` keys left out): E and the strengths then
change the bonds alone, so the modulus follows E exactly and the strengths follow R_m, and
the points differ in what they set, not in their packings' chance. A run of the
calibrated scene from scratch packs with its own E: a statistically equal packing
(``geodem series`` of the calibrated scene checks the transfer).
"""
import hashlib
import json
import math
import re
from dataclasses import dataclass
from pathlib import Path

from ..errors import SceneError

#: Short names a study may use for the metrics it is most often asked for.
ALIASES = {
    "E": "youngs_modulus_Pa", "E_mid": "youngs_modulus_mid_Pa", "nu": "poisson_ratio",
    "C0": "peak_stress_Pa", "UCS": "peak_stress_Pa", "T_B": "specimen_tensile_strength_Pa",
    "residual": "residual_stress_Pa",
    "ci_over_peak": "failure.crack_initiation_over_peak",
    "ci_vol_over_peak": "failure.crack_initiation_volumetric_over_peak",
    "cd_over_peak": "failure.crack_damage_over_peak",
    "first_break_over_peak": "failure.first_break_over_peak",
    "bonds_at_peak": "bonds_broken_at_peak",
    "compression_share": "compression_break_fraction",
}
#: A friction angle response: ``phi[LO,HI]`` (or ``friction_angle[LO,HI]``).
_FRICTION = re.compile(r"^(?:phi|friction_angle)\[([^,\]]+),([^\]]+)\]$")
#: The triaxial key a friction angle's two confinements set.
CONFINEMENT_KEY = "triaxial.confinement"
#: The seeds' packings are made without a point's keys of this section: with the scene's
#: own material (E, the strengths and the contact friction then act on the bonds and the
#: test alone; a friction in the packing would also need another relaxation).
MATERIAL = "material."
#: The statuses whose metrics a study reads (each withholds what it cannot give).
USABLE = ("ok", "no_failure")
#: The result.json metric a friction angle is taken from (sigma_1 at the peak).
STRENGTH_KEY = "peak_stress_Pa"


@dataclass(frozen=True)
class Response:
    """One measured quantity of a point.

    Attributes
    ----------
    name : str
        As the user wrote it (``C0``, ``phi[0,1MPa]@tri.toml``).
    metric : str
        The result.json key or dotted path; ``""`` for a friction angle.
    scene : Path
        The scene whose runs give it (resolved).
    confinements : tuple
        ``(lo, hi)`` [Pa] of a friction angle, else ``()``.
    """
    name: str
    metric: str
    scene: Path
    confinements: tuple = ()

    @property
    def kind(self):
        """``stiffness``, ``strength`` (stresses: proportional to the bond strengths at a
        fixed ratio) or ``other``: what an exact scaling may steer."""
        if self.confinements:
            return "other"
        if self.metric in ("youngs_modulus_Pa", "youngs_modulus_mid_Pa"):
            return "stiffness"
        return "strength" if self.metric.endswith("_Pa") else "other"

    @property
    def unit_kind(self):
        """How a value of this response is read (units.parse_quantity kind)."""
        return "pressure" if self.metric.endswith("_Pa") else "none"


def parse_response(text, default_scene):
    """A :class:`Response` of ``NAME[@SCENE]`` (NAME: a result.json key or dotted path, an
    alias of :data:`ALIASES`, or ``phi[LO,HI]``)."""
    from ..scene.units import parse_quantity
    name, _, scene = text.strip().partition("@")
    scene = Path(scene.strip() or default_scene).resolve()
    if not scene.is_file():
        raise SceneError(text, f"scene file not found: {scene}")
    name = name.strip()
    m = _FRICTION.match(name.replace(" ", ""))
    if m:
        # the unit of HI applies to a bare LO (phi[1,10MPa]), as envelope's --confinement
        lo_text, hi_text = (v.strip() for v in m.groups())
        unit = re.sub(r"^[-+0-9.eE]+", "", hi_text)
        if re.fullmatch(r"[-+0-9.eE]+", lo_text):
            lo_text += unit
        lo, hi = (parse_quantity(v, "pressure", text) for v in (lo_text, hi_text))
        if not 0 <= lo < hi:
            raise SceneError(text, f"the confinements must be 0 <= LO < HI (got {lo:g}, "
                                   f"{hi:g} Pa)")
        from ..scene.schema import scene_with
        kind = scene_with(scene, {}).test.kind
        if kind != "triaxial_compression":
            raise SceneError(text, f"a friction angle needs a triaxial scene ({scene.name} is "
                                   f"{kind}): name one, phi[LO,HI]@examples/granite_triaxial.toml")
        return Response(text.strip(), "", scene, (lo, hi))
    metric = ALIASES.get(name, name)
    if not re.fullmatch(r"[A-Za-z_][A-Za-z0-9_]*(\.[A-Za-z_][A-Za-z0-9_]*)*", metric):
        raise SceneError(text, "is no result.json metric (a key such as peak_stress_Pa, a "
                               f"dotted path, phi[LO,HI], or one of {', '.join(ALIASES)})")
    return Response(text.strip(), metric, scene)


@dataclass(frozen=True)
class Stat:
    """A response over seeds: mean, the 95 % interval's half width (None below two
    values), and the values seed by seed (None where a seed gave none)."""
    mean: float
    half: float
    values: tuple

    @property
    def n(self):
        return sum(v is not None for v in self.values)

    @classmethod
    def of(cls, values, confidence=0.95):
        from scipy.stats import t
        vs = [v for v in values if v is not None]
        if not vs:
            return cls(None, None, tuple(values))
        mean = sum(vs) / len(vs)
        if len(vs) < 2:
            return cls(mean, None, tuple(values))
        sd = math.sqrt(sum((v - mean) ** 2 for v in vs) / (len(vs) - 1))
        half = float(t.ppf(0.5 + 0.5 * confidence, len(vs) - 1)) * sd / math.sqrt(len(vs))
        return cls(mean, half, tuple(values))


def metric_of(result, path):
    """The finite number at ``path`` (dotted) of a result.json dict, else None."""
    v = result
    for part in path.split("."):
        if not isinstance(v, dict) or part not in v:
            return None
        v = v[part]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        return None
    return float(v)


def point_key(overrides):
    """The folder name of a point: a hash of its overrides (text as given)."""
    text = json.dumps(sorted(overrides.items()))
    return hashlib.sha256(text.encode()).hexdigest()[:12]


def friction_angle(strength_lo, strength_hi, lo, hi):
    """Mohr-Coulomb angle [deg] of the line through ``(lo, strength_lo)`` and
    ``(hi, strength_hi)`` in (sigma_3, sigma_1): ``asin((q - 1) / (q + 1))`` of its slope
    q, negative where sigma_1 grows less than sigma_3 (leaving such a seed out would bias
    the mean up); None without both peaks, or for q <= 0 (the peak fell with the
    confinement: no Mohr-Coulomb angle; the seeds' count shows it left out)."""
    if strength_lo is None or strength_hi is None:
        return None
    q = (strength_hi - strength_lo) / (hi - lo)
    if not q > 0:
        return None
    return math.degrees(math.asin((q - 1.0) / (q + 1.0)))


def _jobs(responses, seeds):
    """{scene: [(job name, {key: text})]} of the runs the responses need."""
    out = {}
    for scene in dict.fromkeys(r.scene for r in responses):
        mine = [r for r in responses if r.scene == scene]
        levels = sorted({c for r in mine for c in r.confinements})
        plain = any(not r.confinements for r in mine)
        jobs = []
        for k in seeds:
            if plain:
                jobs.append((f"seed_{k}", {"run.seed": str(k)}))
            jobs += [(f"s3_{c / 1e6:g}MPa_seed_{k}",
                      {"run.seed": str(k), CONFINEMENT_KEY: f"{c:.9g} Pa"}) for c in levels]
        out[scene] = jobs
    return out


def _values(response, results, seeds):
    """The response's value seed by seed (None where a run gave none)."""
    def ok(name):
        # a run that did not fail still has its modulus (its strengths are withheld as
        # None by the analysis); other statuses give none
        m = results.get(name)
        return m if m is not None and m.get("status") in USABLE else None
    vals = []
    for k in seeds:
        if response.confinements:
            lo, hi = response.confinements
            a, b = ok(f"s3_{lo / 1e6:g}MPa_seed_{k}"), ok(f"s3_{hi / 1e6:g}MPa_seed_{k}")
            vals.append(None if a is None or b is None else friction_angle(
                metric_of(a, STRENGTH_KEY), metric_of(b, STRENGTH_KEY), lo, hi))
        else:
            m = ok(f"seed_{k}")
            vals.append(None if m is None else metric_of(m, response.metric))
    return vals


def measure(overrides, responses, seeds, out, engine="reference", executor=None):
    """Run the point ``overrides`` over ``seeds`` on every scene the ``responses`` need.

    Parameters
    ----------
    overrides : dict
        ``{section.key: text}`` of the point (``--set``); not ``run.seed``.
    responses : sequence of Response
    seeds : sequence of int
    out : Path
        The study folder; the point's runs go to ``out/points/<point_key>/<scene stem>``.
    engine : str
    executor : executor, optional
        Where the runs go (:func:`geodem.workflows.executors.open_executor`; default: the
        local pool of one process).

    Returns
    -------
    dict
        {response name: :class:`Stat`}; a seed whose run failed or gave no value is
        None in ``values`` and left out of the mean.
    """
    from .batch import run_batch
    from .executors import open_executor
    from .packings import make_seed_packings, without_packing
    from .paths import STUDY_MARKER, claim
    from .tables import write_job_table
    executor = open_executor() if executor is None else executor
    folder = Path(out) / "points" / point_key(overrides)
    results, statuses = {}, {}
    for scene, scene_jobs in _jobs(responses, seeds).items():
        # one packing per seed and scene, made without the point's material (module
        # docstring): the scalings then change the bonds alone, and act exactly
        shaping = {k: v for k, v in overrides.items() if not k.startswith(MATERIAL)}
        packings = make_seed_packings(scene, {k: {**shaping, "run.seed": str(k)} for k in seeds},
                                      Path(out) / "packings" / scene.stem, executor, True, "")
        point = without_packing(overrides)
        rd = claim(folder / scene.stem, STUDY_MARKER)
        keys = ["specimen.source"] + list(dict.fromkeys(
            k for _, ov in scene_jobs for k in ov)) + list(point)
        rows = [(name, [str(packings[int(ov["run.seed"])])]
                 + [ov.get(k, "") for k in keys[1:len(keys) - len(point)]]
                 + [point[k] for k in point]) for name, ov in scene_jobs]
        table = write_job_table(rd / "table.csv", keys, rows)
        for row in run_batch(scene, table, rd, engine, executor, quiet=True):
            results.setdefault(scene, {})[row.name] = row.metrics
            statuses.setdefault(scene, {})[row.name] = row.status
    (folder / "point.json").write_text(json.dumps({"overrides": overrides}, indent=1) + "\n")
    _check_results(responses, results, statuses)
    return {r.name: Stat.of(_values(r, results.get(r.scene, {}), seeds)) for r in responses}


def _check_results(responses, results, statuses):
    """A point none of whose runs gave a result (an engine missing, a scene refused) is an
    error with the first run's reason, not a study of empty means; a metric that no
    result.json of its scene holds (a misspelt name) is an error naming it."""
    from ..errors import GeodemError
    for scene, runs in results.items():
        done = {n: m for n, m in runs.items() if m}
        if not done:
            first = next(iter(runs), "?")
            raise GeodemError(f"every run of {scene.name} failed, no study is made of them: "
                              f"{first}: {statuses[scene].get(first, 'no result.json')}")
        for r in (r for r in responses if r.scene == scene and r.metric):
            top = r.metric.split(".")[0]
            if not any(top in m for m in done.values()):
                known = sorted({k for m in done.values() for k in m})
                raise SceneError(r.name, f"is no metric of {scene.name}'s result.json (its "
                                         f"keys: {', '.join(known)}; aliases: "
                                         f"{', '.join(ALIASES)})")
