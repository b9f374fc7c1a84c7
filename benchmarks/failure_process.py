#!/usr/bin/env python3
"""How does the granite UCS fail? Candidate readings of the model, one at a time, over seeds.

Runs ``examples/granite_ucs.toml`` (1000 particles, IL0, clusters, alpha =
1.5, b = 4) to ``--max-strain`` (the post-peak curve, ``test.stop =
max_strain``) for every candidate reading of the model and every seed, and
prints JSON: per candidate the mean and spread over the seeds of crack
initiation / peak, the broken fraction at the end and at 80 % post-peak
stress, the localisation of the broken bonds (fraction inside the planar
band two mean diameters wide that holds the most breaks beyond the share
of breakable bonds inside it: that excess, what the same search finds for
as many random bonds, and the band's inclination to the axis), the stress drop at the first post-peak arrest, the peak C0
and E. It draws ``benchmarks/failure_process.png`` (the curves of the first
seed with the break rate) and writes ``benchmarks/results/failure_process.json``.

Each candidate changes one thing against ``--base`` (the overrides that
define the model under test, by default the scene's defaults; the study
of the model before ``breakage.broken_contact = rest_length`` became the
default is ``--base breakage.broken_contact=surface``):

    python benchmarks/failure_process.py                     # all, 3 seeds, 2 at a time
    python benchmarks/failure_process.py --only current rest_length --seeds 1 2 3
    python benchmarks/failure_process.py --base breakage.broken_contact=surface \
        --specimens runs/failure_process --out runs/failure_process_surface
    # the default model's table in the README (benchmarks/results/failure_process.json):
    python benchmarks/failure_process.py --only current worst overlap_only no_clusters \
        dt_double platens platens_frictionless n4000 --specimens runs/failure_process \
        --out runs/failure_process_rest --before runs/failure_process

A finished run directory (``--out/<candidate>/seed<k>`` with status.json,
the same command and the same resolved scene) is reused, so an interrupted study resumes where it stopped.
Candidates that keep the packing reuse the packing of the ``current`` run of
the same seed (``specimen.source``; ``rebond`` where the bonds change).
"""
import argparse
import concurrent.futures as cf
import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

SCENE = ROOT / "examples" / "granite_ucs.toml"

#: name -> (what it changes, overrides, how it uses the seed's base specimen:
#: "same" = the bonded specimen as is, "rebond" = its packing bonded again,
#: None = a specimen of its own).
CANDIDATES = {
    "current": ("the scene's defaults (and --base)", [], None),
    "rest_length": ("a broken bond's contact pushes from min(L, r_i + r_j)",
                    ["breakage.broken_contact=rest_length"], "same"),
    "surface": ("a broken bond's contact pushes from the sphere surfaces",
                ["breakage.broken_contact=surface"], "same"),
    "worst": ("one bond per step: the most overloaded", ["breakage.resolution=worst"], "same"),
    "worst_per_particle": ("per particle, the most overloaded bond",
                           ["breakage.resolution=worst_per_particle"], "same"),
    "cascade": ("re-checked at the same positions until no bond is over strength",
                ["breakage.resolution=cascade"], "same"),
    "count_breakable": ("n_c of Eq. 7/8 counts breakable bonds only",
                        ["progressive.count=breakable"], "same"),
    "overlap_only": ("bonds between overlapping pairs only, of a packing twice as dense",
                     ["bonds.tolerance=0", "packing.target_overlap=0.01"], None),
    "small_clusters": ("stamps of 1-2 instead of 1.5-3 mean radii",
                       ["clusters.stamp_radius=[1.0,2.0]"], "rebond"),
    "free_half": ("half the particles outside clusters instead of a quarter",
                  ["clusters.free_fraction=0.5"], "rebond"),
    "no_clusters": ("no clusters", ["clusters.enabled=false"], "rebond"),
    "dt_half": ("half the time step (timestep_safety 0.1): a cascade of one ring of bonds per "
                "step runs twice as fast in time", ["solver.timestep_safety=0.1"], "same"),
    "dt_double": ("twice the time step (timestep_safety 0.4)", ["solver.timestep_safety=0.4"],
                  "same"),
    "platens": ("between seated platens with friction 0.5 instead of glued end layers",
                ["test.frame=platens", "test.platen_friction=0.5"], "same"),
    "platens_frictionless": ("between seated frictionless platens",
                             ["test.frame=platens", "test.platen_friction=0"], "same"),
    "n4000": ("4000 particles (same particle size, box scaled by 4^(1/3))",
              ["packing.n_particles=4000", "packing.size=[0.015874,0.015874,0.031748]"], None),
}
DEFAULT = [k for k in CANDIDATES if k not in ("n4000", "rest_length")]


def _sets(items):
    out = []
    for s in items:
        out += ["--set", s]
    return out


def run_one(name, seed, args):
    """Run (or reuse) one candidate at one seed; return its row (or an error row)."""
    _, overrides, reuse = CANDIDATES[name]
    out = Path(args.out) / name / f"seed{seed}"
    sets = [f"run.seed={seed}", "test.stop=max_strain", f"test.max_strain={args.max_strain}",
            "test.vtk_strains=[]", f"solver.threads=1"] + list(args.base) + overrides
    own = Path(args.specimens or "") / name / f"seed{seed}" / "specimen.npz"
    if args.specimens and reuse != "rebond" and own.is_file():
        # The same candidate's bonded specimen from another study.
        sets.append(f"specimen.source={own.resolve()}")
    elif reuse is not None:
        home = Path(args.specimens or args.out).resolve() / "current" / f"seed{seed}"
        sets.append(f"specimen.source={home}/specimen.npz")
        if reuse == "rebond":
            sets.append("specimen.rebond=true")
    cmd = [sys.executable, "-m", "geodem", "run", str(SCENE), "-o", str(out), "--quiet"] \
        + _sets(sets)
    marker = out / "study_command.json"
    # The resolved scene, not only the command: a changed default reruns.
    from geodem.scene.schema import dump_scene, load_scene, parse_set
    stamp = {"command": cmd[3:], "scene": dump_scene(load_scene(SCENE, parse_set(sets)))}
    done = (out / "status.json").exists() and marker.exists() \
        and json.loads(marker.read_text()) == stamp
    if not done or args.force:
        out.mkdir(parents=True, exist_ok=True)
        env = dict(os.environ, OMP_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
        p = subprocess.run(cmd, capture_output=True, text=True, env=env)
        if not (out / "status.json").exists():
            return {"candidate": name, "seed": seed, "error": (p.stderr or p.stdout)[-400:]}
        marker.write_text(json.dumps(stamp))
    return summarise(name, seed, out)


def summarise(name, seed, run_dir):
    """The row of one finished run directory, from geodem's own metrics."""
    from geodem.analysis import results
    from geodem.engines import rundir
    m = results.compute_metrics(run_dir, rundir.read_status(run_dir))
    f = m["failure"]
    loc = (f["localisation"]["final"] or {}).get("band_2d") or {}
    zone = (f["localisation"]["first"] or {}).get("band_2d") or {}
    res = results.parse_run_dir(run_dir)
    modes = res.breaks["mode"].to_numpy()
    h = res.history
    nb = (h["bonds_broken_tension"] + h["bonds_broken_compression"]).to_numpy()
    first = np.nonzero(nb > nb[0])[0]
    s_first = float(h["axial_stress_Pa"].to_numpy()[first[0]]) if len(first) else None

    def mpa(v):
        return None if v is None else v / 1e6
    return {
        "candidate": name, "seed": seed, "run_dir": str(run_dir), "status": m.get("status"),
        "youngs_modulus_GPa": None if m.get("youngs_modulus_Pa") is None
        else m["youngs_modulus_Pa"] / 1e9,
        "peak_MPa": mpa(m.get("peak_stress_Pa")), "max_MPa": mpa(m.get("max_stress_Pa")),
        "peak_strain": m.get("peak_strain"),
        "crack_initiation_MPa": mpa(m.get("crack_initiation_stress_Pa")),
        "ci_over_peak": f.get("crack_initiation_over_peak"),
        "first_break_over_peak": None if s_first is None or not m.get("peak_stress_Pa")
        else s_first / m["peak_stress_Pa"],
        "broken_at_peak": f.get("broken_fraction_at_peak"),
        "broken_at_80_post_peak": f.get("broken_fraction_at_80_post_peak"),
        "broken_final": f.get("broken_fraction_final"),
        "arrest_drop": f.get("stress_drop_at_arrest"),
        "arrest_MPa": mpa(f.get("arrest_stress_Pa")),
        "band_fraction": loc.get("fraction"), "band_excess": loc.get("excess"),
        "band_chance_excess": loc.get("chance_excess"),
        "first_band_excess": zone.get("excess"),
        "first_band_inclination_deg": zone.get("inclination_deg"),
        "band_inclination_deg": loc.get("inclination_deg"),
        "first_break_mode": str(modes[0]) if len(modes) else None,
        "compression_share": float((modes == "compression").mean()) if len(modes) else None,
        "wall_time_s": m.get("wall_time_s"),
    }


KEYS = ("youngs_modulus_GPa", "peak_MPa", "ci_over_peak", "first_break_over_peak",
        "broken_at_peak",
        "broken_at_80_post_peak", "broken_final", "arrest_drop", "band_fraction",
        "band_excess", "band_chance_excess", "band_inclination_deg", "first_band_excess",
        "first_band_inclination_deg", "compression_share")


def aggregate(rows):
    """Per candidate: mean, standard deviation and count of every key over the seeds."""
    table = {}
    for name in dict.fromkeys(r["candidate"] for r in rows):
        rs = [r for r in rows if r["candidate"] == name and "error" not in r]
        entry = {"what": CANDIDATES[name][0], "seeds": [r["seed"] for r in rs]}
        for k in KEYS:
            v = np.array([r[k] for r in rs if r.get(k) is not None], float)
            entry[k] = None if len(v) == 0 else {
                "mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else None,
                "n": int(len(v))}
        table[name] = entry
    return table


def plot(rows, path, before=None):
    """Stress-strain curves with the break rate below, one column per seed (up to three).

    ``before``: a study's --out whose ``current`` runs are drawn too, dashed,
    as "before" (the model a change is measured against). The stress axis
    stops at 1.3 x the largest quasi-static peak: a collapse's impact spike
    would squash the curves.
    """
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from geodem.analysis import results
    from geodem.engines import rundir
    ok = [r for r in rows if "error" not in r]
    seeds = sorted({r["seed"] for r in ok})[:3]
    if not seeds:
        return
    fig, axes = plt.subplots(2, len(seeds), figsize=(5 * len(seeds), 7), sharex=True,
                             squeeze=False, gridspec_kw={"height_ratios": [2, 1]})
    top = max((r["peak_MPa"] or r["max_MPa"] or 0.0) for r in ok)
    n = results.parse_run_dir(ok[0]["run_dir"]).specimen().particles.pos.shape[0]
    for col, seed in enumerate(seeds):
        ax, ax2 = axes[0, col], axes[1, col]
        curves = [(r["candidate"], r["run_dir"], "-") for r in ok if r["seed"] == seed]
        if before and (Path(before) / "current" / f"seed{seed}" / "status.json").exists():
            curves.append(("before", str(Path(before) / "current" / f"seed{seed}"), "--"))
        for name, run_dir, style in curves:
            h = results.parse_run_dir(run_dir).history
            e = h["axial_strain"].to_numpy() * 100
            ax.plot(e, h["axial_stress_Pa"].to_numpy() / 1e6, style, lw=1, label=name)
            nb = (h["bonds_broken_tension"] + h["bonds_broken_compression"]).to_numpy()
            de = np.diff(e, prepend=e[0])
            rate = np.where(de > 0, np.diff(nb, prepend=nb[0]) / np.maximum(de, 1e-12), 0.0)
            k = 5
            ax2.plot(e, np.convolve(rate, np.ones(k) / k, mode="same") / 100, style, lw=0.8)
        ax.set_ylim(-5, 1.3 * top)
        ax.set_title(f"granite UCS, {n} particles, seed {seed}")
        ax2.set_xlabel("axial strain [%]")
        ax2.set_yscale("symlog", linthresh=1)
        ax2.set_ylim(bottom=0)
    axes[0, 0].set_ylabel("axial stress [MPa]")
    axes[1, 0].set_ylabel("bonds broken per 0.01 % strain")
    axes[0, 0].legend(fontsize=7, ncol=2)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main(argv=None):
    ap = argparse.ArgumentParser(
        description=__doc__.splitlines()[0], formatter_class=argparse.RawDescriptionHelpFormatter,
        epilog="candidates:\n" + "\n".join(f"  {k:19s} {v[0]}" for k, v in CANDIDATES.items()))
    ap.add_argument("--only", nargs="+", default=DEFAULT, choices=list(CANDIDATES),
                    metavar="CANDIDATE", help="candidates to run (default: all but "
                    "n4000 and rest_length, today's default; see below)")
    ap.add_argument("--seeds", nargs="+", type=int, default=[1, 2, 3],
                    help="run.seed values (default 1 2 3)")
    ap.add_argument("--base", nargs="*", default=[],
                    help="section.key=value overrides that define the model under test")
    ap.add_argument("--max-strain", type=float, default=0.012,
                    help="strain every run loads to (default 0.012)")
    ap.add_argument("--jobs", type=int, default=2,
                    help="runs at a time, one thread each (default 2)")
    ap.add_argument("--specimens", help="a finished study's --out: reuse its specimens "
                                        "(each candidate's own, else its current/seedK)")
    ap.add_argument("--before", help="a study's --out whose current runs the plot draws "
                                     "too, dashed")
    ap.add_argument("--force", action="store_true", help="run again even if finished")
    ap.add_argument("--out", default="runs/failure_process",
                    help="run directories (default runs/failure_process)")
    ap.add_argument("--json", default=str(ROOT / "benchmarks/results/failure_process.json"),
                    help="the table (default: the repository's benchmarks/results/)")
    ap.add_argument("--plot", default=str(ROOT / "benchmarks/failure_process.png"),
                    help="the curves (default: the repository's benchmarks/)")
    args = ap.parse_args(argv)
    names = list(args.only)
    rows = []
    # The runs that build the seeds' specimens come first: the others reuse them.
    first = [("current", s) for s in args.seeds if "current" in names or (
        not args.specimens and any(CANDIDATES[n][2] for n in names))]
    rest = [(n, s) for n in names for s in args.seeds if n != "current"]
    with cf.ThreadPoolExecutor(args.jobs) as pool:
        for batch in (first, rest):
            for row in pool.map(lambda job: run_one(job[0], job[1], args), batch):
                rows.append(row)
                print(json.dumps({k: row.get(k) for k in ("candidate", "seed", "peak_MPa",
                                                          "ci_over_peak", "broken_final",
                                                          "band_excess", "error")}),
                      file=sys.stderr, flush=True)
    rows = [r for r in rows if r["candidate"] in names]
    out = {"scene": str(SCENE.relative_to(ROOT)), "base": args.base,
           "max_strain": args.max_strain, "seeds": args.seeds,
           "paper": {"ci_over_peak": "about 0.4-0.5", "fracture": "localised, nearly complete",
                     "arrest": "after about 20 % stress drop"},
           "candidates": aggregate(rows), "runs": rows}
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(out, indent=1))
    if args.plot:
        plot(rows, args.plot, args.before)
    print(json.dumps(out["candidates"], indent=1))


if __name__ == "__main__":
    main()
