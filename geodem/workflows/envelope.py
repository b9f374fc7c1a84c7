"""``geodem envelope``: a triaxial scene over confinements and seeds, and its failure envelope.

``geodem envelope SCENE --confinement 0,1,10,50MPa [--seeds N] [--engine] [-j N]``
packs one specimen per seed (shared by every confinement, so that the
confinements are paired by specimen), runs every (confinement, seed) through
the batch machinery (:mod:`geodem.workflows.batch`: resumable, in parallel), then
writes

- ``envelope.csv`` / ``.md``: per confinement the peak and residual
  ``sigma_1``, the crack-initiation stress beside ``0.4 C0 + sigma_3``
  (``C0`` the mean peak at ``sigma_3 = 0`` where it is run) and the measured
  confinement, mean and standard deviation over the seeds;
- ``friction.csv`` (and in the .md): the Mohr-Coulomb friction angle and
  cohesion for each pair of neighbouring confinements and for a line over
  all of them (:func:`geodem.analysis.envelope.mohr_coulomb`), of the peak
  and of the residual strength; per pair also over the seeds one by one
  (mean and sd), with the paper's Table 1 beside;
- ``curves.png`` (Fig. 5a) and ``envelope.png`` (Fig. 5b).
"""
import math
import re
import time
from pathlib import Path

from ..errors import GeodemError, SceneError
from .tables import write_csv, write_job_table
from ..scene.units import parse_quantity

ENVELOPE_CSV = "envelope.csv"
FRICTION_CSV = "friction.csv"
ENVELOPE_MD = "envelope.md"
#: What the per-confinement table reads of each run's result.json.
COLUMNS = (("peak_stress_Pa", "peak sigma_1"), ("residual_stress_Pa", "residual sigma_1"),
           ("crack_initiation_stress_Pa", "crack initiation sigma_1"),
           ("crack_initiation_volumetric_stress_Pa",
            "crack initiation sigma_1 (crack volumetric strain)"),
           ("crack_damage_stress_Pa", "crack damage sigma_1"),
           ("first_break_stress_Pa", "first break sigma_1"),
           ("deviator_peak_Pa", "peak deviator"),
           ("confining_stress_at_peak_Pa", "sigma_3 measured at the peak"),
           ("youngs_modulus_Pa", "E"))


def parse_confinements(text):
    """``"0,1,10,50MPa"`` -> [0, 1e6, 10e6, 50e6] Pa: a unit on the last item applies to
    the items without one; at least two distinct values, none negative."""
    items = [t.strip() for t in (text or "").split(",") if t.strip()]
    if len(items) < 2:
        raise SceneError("--confinement", f"at least two confinements are needed (got "
                         f"{text!r})")
    unit = re.sub(r"^[-+0-9.eE\s]+", "", items[-1]).strip()
    if not unit and not any(re.search(r"[A-Za-z]", t) for t in items):
        raise SceneError("--confinement", f"give a unit, e.g. 0,1,10,50MPa (got {text!r})")
    out = []
    for t in items:
        q = t if re.search(r"[A-Za-z]", t) else f"{t} {unit}"
        out.append(parse_quantity(q, "pressure", "--confinement"))
    if any(v < 0 for v in out):
        raise SceneError("--confinement", f"confinements must be >= 0 (got {text!r})")
    if len(set(out)) != len(out):
        raise SceneError("--confinement", f"a confinement is given twice ({text!r})")
    return sorted(out)


def job_name(sigma_3, seed):
    """Run directory of one confinement and seed: ``s3_10MPa_seed_1``."""
    return f"s3_{sigma_3 / 1e6:g}MPa_seed_{seed}"


def write_table(out, confinements, seeds, overrides, packings):
    """The batch table: one job per (confinement, seed), the seed's packing as its source."""
    keys = ["run.seed", "triaxial.confinement", "specimen.source"] + list(overrides)
    return write_job_table(Path(out) / "envelope_table.csv", keys,
                           ((job_name(s3, k), [k, f"{s3:.9g} Pa", str(packings[k])]
                             + [overrides[x] for x in keys[3:]])
                            for s3 in confinements for k in seeds))


def _mean_sd(values):
    """(mean, sd, n) of the values (None and non-finite left out), by
    :func:`geodem.workflows.tables.metric_statistics`."""
    from .tables import metric_statistics
    st = metric_statistics([{"v": v} for v in values if v is not None]).get("v")
    return (None, None, 0) if st is None else (st["mean"], st["std"], st["n"])


def envelope_rows(results, confinements):
    """Per confinement: n runs with a result, mean and sd of each of :data:`COLUMNS`, and
    ``0.4 C0 + sigma_3`` where ``sigma_3 = 0`` was run. ``results``: {(s3, seed): metrics}."""
    from ..scene.paper import paper_value
    ratio = paper_value("triaxial.crack_initiation_deviator_over_ucs").value
    rows = []
    for s3 in confinements:
        ok = [m for (c, _), m in results.items() if c == s3 and m.get("status") == "ok"]
        row = {"sigma_3_Pa": s3, "n_runs": sum(1 for c, _ in results if c == s3),
               "n_ok": len(ok)}
        for key, _ in COLUMNS:
            mean, sd, _n = _mean_sd([m.get(key) for m in ok])
            row[key] = mean
            row[key + "_sd"] = sd
        rows.append(row)
    c0 = next((r["peak_stress_Pa"] for r in rows if r["sigma_3_Pa"] == 0), None)
    for r in rows:
        r["ci_expected_Pa"] = None if c0 is None else ratio * c0 + r["sigma_3_Pa"]
    return rows


def friction_table(results, confinements, key):
    """Mohr-Coulomb pairs and fit of metric ``key`` (peak or residual sigma_1).

    The pairs and the fit take every seed's value; per pair the angle is also
    computed seed by seed (the confinements share each seed's specimen) and
    given as mean and sd over the seeds."""
    from ..analysis.envelope import from_line, mohr_coulomb
    pts = [(c, m[key]) for (c, _), m in sorted(results.items())
           if m.get("status") == "ok" and m.get(key) is not None]
    if len({c for c, _ in pts}) < 2:
        return None
    try:
        mc = mohr_coulomb([c for c, _ in pts], [v for _, v in pts])
    except ValueError as exc:
        raise GeodemError(f"no envelope of {key}: {exc}") from None
    seeds = sorted({k for _, k in results})
    for pair in mc["pairs"]:
        lo, hi = pair["sigma_3_lo_Pa"], pair["sigma_3_hi_Pa"]
        angles = []
        for k in seeds:
            a, b = results.get((lo, k)), results.get((hi, k))
            if not (a and b and a.get("status") == b.get("status") == "ok"):
                continue
            if a.get(key) is None or b.get(key) is None:
                continue
            q = (b[key] - a[key]) / (hi - lo)
            phi, _ = from_line(a[key] - q * lo, q)
            if phi is not None:
                angles.append(phi)
        mean, sd, n = _mean_sd(angles)
        pair.update(seed_angle_mean_deg=mean, seed_angle_sd_deg=sd, seed_pairs=n)
    return mc


def _fmt(v, scale=1.0, digits=4):
    return "" if v is None else f"{v * scale:.{digits}g}"


def write_outputs(out, rows, friction):
    """envelope.csv, friction.csv and envelope.md."""
    from ..scene.paper import paper_table
    out = Path(out)
    cols = ["sigma_3_Pa", "n_runs", "n_ok"] + [c for key, _ in COLUMNS
                                               for c in (key, key + "_sd")] + ["ci_expected_Pa"]
    write_csv(out / ENVELOPE_CSV, cols,
              ([_fmt(r[c], digits=9) if isinstance(r[c], float) else r[c] for c in cols]
               for r in rows))
    fcols = ["strength", "sigma_3_lo_Pa", "sigma_3_hi_Pa", "slope", "friction_angle_deg",
             "cohesion_Pa", "seed_angle_mean_deg", "seed_angle_sd_deg", "seed_pairs",
             "r_squared"]
    write_csv(out / FRICTION_CSV, fcols,
              ([name + (" (fit over all)" if p.get("fit") else "")]
               + [_fmt(p.get(c), digits=9) if isinstance(p.get(c), float) else p.get(c, "")
                  for c in fcols[1:]]
               for name, mc in friction.items() if mc is not None
               for p in mc["pairs"] + [dict(mc["fit"], sigma_3_lo_Pa=rows[0]["sigma_3_Pa"],
                                            sigma_3_hi_Pa=rows[-1]["sigma_3_Pa"], fit=True)]))
    t1 = paper_table("triaxial.friction_angle")
    # Table 1's rows are read as the pairs of neighbouring confinements of
    # Fig. 5b ending at them: 1 MPa the pair 0-1 MPa, 10 MPa the pair 1-10 MPa.
    levels = [0.0] + [row[0] for row in t1.rows]
    paper = {(levels[k], row[0]): row for k, row in enumerate(t1.rows)}
    md = ["| sigma_3 [MPa] | runs ok | peak sigma_1 [MPa] | residual sigma_1 [MPa] | "
          "crack initiation [MPa] | 0.4 C0 + sigma_3 [MPa] | sigma_3 at peak [MPa] | "
          "E [GPa] |", "|---|---|---|---|---|---|---|---|"]
    for r in rows:
        def ms(key, scale=1e-6):
            sd = r[key + "_sd"]
            return _fmt(r[key], scale) + ("" if sd is None else f" ± {_fmt(sd, scale, 2)}")
        md.append(f"| {_fmt(r['sigma_3_Pa'], 1e-6)} | {r['n_ok']}/{r['n_runs']} | "
                  f"{ms('peak_stress_Pa')} | {ms('residual_stress_Pa')} | "
                  f"{ms('crack_initiation_stress_Pa')} | {_fmt(r['ci_expected_Pa'], 1e-6)} | "
                  f"{ms('confining_stress_at_peak_Pa')} | {ms('youngs_modulus_Pa', 1e-9)} |")
    md += ["", "Mohr-Coulomb friction angle between neighbouring confinements (means over "
               "the seeds; 'per seed': the angle of each seed's pair, mean ± sd), and the "
               "paper's Table 1 (peak strength; its 1 MPa row read as the pair 0–1 MPa, "
               "its 10 MPa row as 1–10 MPa):", "",
           "| strength | sigma_3 [MPa] | phi [deg] | per seed [deg] | cohesion [MPa] | "
           "paper | granite | PFC3D |", "|---|---|---|---|---|---|---|---|"]
    for name, mc in friction.items():
        if mc is None:
            continue
        for p in mc["pairs"]:
            ref = paper.get((p["sigma_3_lo_Pa"], p["sigma_3_hi_Pa"])) if name == "peak" \
                else None
            per = _fmt(p["seed_angle_mean_deg"], digits=3) + (
                "" if p["seed_angle_sd_deg"] is None else
                f" ± {_fmt(p['seed_angle_sd_deg'], digits=2)}") + f" (n = {p['seed_pairs']})"

            def cell(i, ref=ref):
                return "" if ref is None or math.isnan(ref[i]) else f"{ref[i]:g}"
            md.append(f"| {name} | {_fmt(p['sigma_3_lo_Pa'], 1e-6)}–"
                      f"{_fmt(p['sigma_3_hi_Pa'], 1e-6)} | "
                      f"{_fmt(p['friction_angle_deg'], digits=3)} | {per} | "
                      f"{_fmt(p['cohesion_Pa'], 1e-6)} | {cell(2)} | {cell(1)} | {cell(3)} |")
        f = mc["fit"]
        md.append(f"| {name} | fit over all (R² {_fmt(f['r_squared'], digits=3)}) | "
                  f"{_fmt(f['friction_angle_deg'], digits=3)} | | "
                  f"{_fmt(f['cohesion_Pa'], 1e-6)} | | | |")
    md += ["", f"Paper: {t1.cite}; {t1.note.replace('; nan: not given', '')}; an empty "
               "cell: not given."]
    (out / ENVELOPE_MD).write_text("\n".join(md) + "\n")
    return out / ENVELOPE_MD


