"""``geodem run``'s table: a test's metrics beside what the paper reports.

Which rows a kind shows and which paper value each row compares with is
declared with the kind (:mod:`geodem.scene.kinds`); the paper's numbers come from
``geodem/data/paper.toml`` (:mod:`geodem.scene.paper`).
"""
from ..scene.kinds import get_kind
from ..scene.paper import paper_value


def paper_rows(metrics):
    """(label, ours, paper) rows of the table, both scaled to the label's unit.

    Parameters
    ----------
    metrics : dict
        result.json of a run (``kind`` and every metric the kind's rows name).
    """
    rows = []
    for row in get_kind(metrics["kind"]).table_rows():
        v = metrics[row.metric]
        ref = None if row.paper is None else paper_value(row.paper).value
        rows.append((row.text(metrics), None if v is None else v * row.scale,
                     None if ref is None else ref * row.scale))
    return rows + failure_rows(metrics)


def _crack_initiation_reference(kind):
    """The paper's crack initiation over the peak, where it compares (``kind``'s name)."""
    # s_ci = 0.4 C0 + s_3 (section 3.2.2): 0.4 of the peak where s_3 = 0. The
    # paper's experiments read it off strains, as the crack volumetric strain does.
    return paper_value("triaxial.crack_initiation_deviator_over_ucs").value \
        if kind == "uniaxial_compression" else None


def failure_rows(metrics):
    """(label, ours, paper) rows of how the specimen failed (result.json's ``failure``);
    none for a bed, which is loaded, not failed (its own rows are its kind's)."""
    f = metrics.get("failure")
    if not f or "bed" in metrics:
        return []
    ci_ref = _crack_initiation_reference(metrics["kind"])
    final = (f["localisation"]["final"] or {}).get("band_2d") or {}
    broken = f["broken_fraction_final"]
    bonds = f"crack initiation ({metrics['crack_initiation_fraction']:.2%} bonds) / peak"
    volumetric = [("crack initiation (crack vol. strain) / peak",
                   f["crack_initiation_volumetric_over_peak"], ci_ref)] \
        if get_kind(metrics["kind"]).volumetric else []
    return [(bonds, f["crack_initiation_over_peak"], ci_ref), *volumetric,
            ("bonds broken at the end [%]", None if broken is None else 100 * broken, None),
            ("damage band excess", final.get("excess"), None)]


#: The material the paper's reported values belong to unless a kind says
#: otherwise (:attr:`geodem.scene.kinds.TestKind.paper_material`).
PAPER_MATERIAL = "granite"


def is_paper_material(material, preset=PAPER_MATERIAL):
    """True when a scene's ``[material]`` section is the paper's ``preset``, value for value,
    or a preset calibrated to meet its values (``stands_for``), unchanged."""
    import dataclasses

    from ..scene.fields import build_section
    from ..scene.materials import material_presets
    candidates = [preset] + [m.name for m in material_presets().values()
                             if m.stands_for == preset]
    keys = [f.name for f in dataclasses.fields(material) if f.name != "preset"]
    for name in candidates:
        ref = build_section(type(material), "material", {"preset": name})
        if all(getattr(material, k) == getattr(ref, k) for k in keys):
            return True
    return False


#: Printed under a table that compares one run with the paper.
SINGLE_SEED_CAVEAT = ("(one seed: the spread over seeds is as large as most differences from "
                      "the paper; `geodem series SCENE --seeds 10` gives it)")


def format_table(metrics, paper_material=True):
    """The rows of :func:`paper_rows` as text columns (``-`` where a value is missing).

    ``paper_material = False`` (the run's material is not the one of the
    paper's values for this kind): the paper column is left empty, with a
    line saying why, so that no run is read against numbers of another
    material.
    """
    preset = get_kind(metrics["kind"]).paper_material
    rows = list(paper_rows(metrics))
    w = max([28] + [len(label) for label, _, _ in rows])
    lines = [f"{'':{w}s} {'geodem':>10s} {'paper':>10s}"]
    for label, ours, ref in rows:
        a = "-" if ours is None else f"{ours:10.3g}"
        b = "-" if ref is None or not paper_material else f"{ref:10.3g}"
        lines.append(f"{label:{w}s} {a:>10s} {b:>10s}")
    if not paper_material:
        lines.append(f"(the paper's values are for its {preset} (material.preset = "
                     f"'{preset}' unchanged); this run's material differs)")
    return "\n".join(lines)


#: The failure ratios a series shows under its kind's rows: (label, flattened key of
#: result.json's ``failure``, whether the paper's sigma_ci = 0.4 C0 compares).
SERIES_FAILURE_ROWS = (
    ("first break / peak", "failure.first_break_over_peak", False),
    ("crack initiation (0.5 % bonds) / peak", "failure.crack_initiation_over_peak", True),
    ("crack initiation (crack vol. strain) / peak",
     "failure.crack_initiation_volumetric_over_peak", True),
    ("crack damage (vol. strain reversal) / peak", "failure.crack_damage_over_peak", False),
)


def flat_failure(result):
    """result.json with its ``failure`` numbers as ``failure.KEY`` (for the statistics)."""
    out = dict(result)
    for k, v in (result.get("failure") or {}).items():
        if isinstance(v, (int, float)) and not isinstance(v, bool):
            out[f"failure.{k}"] = v
    return out


def format_series_table(stats, kind, paper_material=True, n_runs=0):
    """A series' means over seeds beside the paper: label, mean, the 95 % interval of the
    mean, the seeds' range, and the paper's value (the kind's rows of :func:`paper_rows`,
    then :data:`SERIES_FAILURE_ROWS` where the runs have them).

    ``stats``: :func:`geodem.workflows.tables.metric_statistics` of the runs (with
    :func:`flat_failure`).
    """
    rows = []
    for row in get_kind(kind).table_rows():
        s = stats.get(row.metric)
        ref = None if row.paper is None else paper_value(row.paper).value * row.scale
        try:
            label = row.text({k: v["mean"] for k, v in stats.items()})
        except (KeyError, ValueError):
            label = row.label
        rows.append((label, s, row.scale, ref))
    ci_ref = _crack_initiation_reference(kind)
    for label, key, compares in SERIES_FAILURE_ROWS:
        if key in stats:
            rows.append((label, stats[key], 1.0, ci_ref if compares else None))
    w = max([28] + [len(r[0]) for r in rows])
    lines = [f"{'':{w}s} {'mean':>15s} {'95 % interval':>19s} {'seeds range':>19s} "
             f"{'paper':>8s}"]
    for label, s, scale, ref in rows:
        if s is None:
            cells = ("-", "", "")
        else:
            ci = "" if s["ci_low"] is None else \
                f"[{s['ci_low'] * scale:.3g}, {s['ci_high'] * scale:.3g}]"
            count = f" (n={s['n']})" if s["n"] < n_runs else ""
            cells = (f"{s['mean'] * scale:.3g}{count}", ci,
                     f"{s['min'] * scale:.3g} .. {s['max'] * scale:.3g}")
        b = "-" if ref is None or not paper_material else f"{ref:.3g}"
        lines.append(f"{label:{w}s} {cells[0]:>15s} {cells[1]:>19s} {cells[2]:>19s} {b:>8s}")
    if not paper_material:
        lines.append("(the paper's values are for its granite; this material differs)")
    return "\n".join(lines)
