"""Does coordination-controlled inflation (Eq. 4) raise the coordination number?

Packs the same scene with Eq. 4 (c_hat = 8) and Eq. 3 under several protocols
(growth rate, wall contacts counted in c_n, wall stiffness, start density) and
compares the three coordination conventions at equal mean overlap, read off
the growth histories, plus the relaxed end state (growth stopped at the
target, then FIRE relaxation: ``target_at_rest = false``). A sweep of targets
held at rest (``target_at_rest = true``: quasi-static Eq. 4/3 increments
until the relaxed packing meets the target) then gives packings of both laws
at rest over a range of overlaps, at the base and a fast growth rate, to
compare them at rest at equal overlap. Prints JSON and draws
benchmarks/coordination_study.png (coordination against mean overlap: lines
during growth, markers at rest).

    python benchmarks/coordination_study.py [--n 2000] [--variants base fast ...]
        [--sweep 1e-3 2e-3 ...] [--sweep-rates 2e-4 1e-3]
"""
import argparse
import json
from pathlib import Path

import numpy as np

from geodem.construct.packing import pack
from geodem.errors import GeodemError
from geodem.scene.schema import scene_from_dict

HERE = Path(__file__).resolve().parent
OVERLAPS = [1e-3, 2e-3, 5e-3, 1e-2]
CONVENTIONS = ["mean_coordination", "mean_coordination_with_walls", "mean_coordination_interior"]

VARIANTS = {
    "base": {},
    "fast": {"growth_rate": 1e-3},
    "slow": {"growth_rate": 5e-5},
    "walls_in_cn": {"count_wall_contacts": True},
    "stiff_walls": {"wall_stiffness": 1.0},
    "dilute_start": {"start_fraction": 0.15},
}


def scene(n, growth, extra, seed):
    side = 16e-3 * (n / 2000) ** (1 / 3)
    packing = {"n_particles": n, "size": [side] * 3, "growth": growth, "c_hat": 8.0,
               "target_overlap": 1.2e-2, "target_at_rest": False, "record_interval": 200,
               "max_steps": 1_000_000}
    packing.update(extra)
    return scene_from_dict({"run": {"name": growth, "seed": seed},
                            "material": {"preset": "granite", "youngs_modulus": "10 GPa"}, "packing": packing})


def at_overlaps(history):
    g = history[history.phase == "grow"]
    ov = g.mean_overlap_over_radius.to_numpy()
    # overlap rises monotonically during growth only once jammed: use the last crossing
    out = {}
    for target in OVERLAPS:
        idx = np.nonzero(ov >= target)[0]
        if len(idx) == 0:
            out[f"{target:g}"] = None
            continue
        k = idx[0]
        out[f"{target:g}"] = {c: float(g[c].iloc[k]) for c in CONVENTIONS}
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--variants", nargs="+", default=list(VARIANTS))
    ap.add_argument("--sweep", type=float, nargs="*", default=[1e-3, 2e-3, 5e-3, 1e-2, 2e-2],
                    help="targets at rest of the relaxed sweep")
    ap.add_argument("--sweep-rates", type=float, nargs="*", default=[2e-4, 1e-3],
                    help="growth rates of the relaxed sweep")
    ap.add_argument("--plot", default=str(HERE / "coordination_study.png"))
    args = ap.parse_args()
    results = {}
    histories = {}
    for name in args.variants:
        row = {}
        for growth in ("coordination", "standard"):
            res = pack(scene(args.n, growth, VARIANTS[name], args.seed), progress=False)
            histories[(name, growth)] = res.history
            final = {k: res.statistics[k] for k in CONVENTIONS + ["mean_overlap_over_radius",
                                                                 "rattler_fraction", "porosity"]}
            r = res.specimen.particles.radius
            final["radius_cv"] = float(r.std() / r.mean())
            row[growth] = {"at_equal_overlap": at_overlaps(res.history), "relaxed": final,
                           "wall_time_s": res.wall_time_s}
        gain = {}
        for key in row["coordination"]["at_equal_overlap"]:
            a = row["coordination"]["at_equal_overlap"][key]
            b = row["standard"]["at_equal_overlap"][key]
            if a and b:
                gain[key] = {c: a[c] - b[c] for c in CONVENTIONS}
        row["eq4_minus_eq3_at_equal_overlap"] = gain
        results[name] = {"settings": VARIANTS[name], **row}
    sweep = {"coordination": [], "standard": []}
    for rate in args.sweep_rates:
        for target in args.sweep:
            for growth in sweep:
                extra = {"target_overlap": target, "target_at_rest": True, "growth_rate": rate}
                try:
                    res = pack(scene(args.n, growth, extra, args.seed), progress=False)
                except GeodemError as exc:  # e.g. no rest within the step budget
                    sweep[growth].append({"growth_target": target, "growth_rate": rate,
                                          "error": str(exc)})
                    continue
                row = {k: res.statistics[k] for k in CONVENTIONS + ["mean_overlap_over_radius",
                                                                   "rattler_fraction",
                                                                   "mean_pressure_Pa"]}
                row.update(growth_target=target, growth_rate=rate, steps=res.specimen.info["steps"],
                           quasi_static_increments=res.specimen.info["quasi_static_increments"])
                sweep[growth].append(row)
    _plot(args.plot, histories, sweep)
    print(json.dumps({"benchmark": "coordination_study", "n_particles": args.n,
                      "results": results, "relaxed_sweep": sweep}, indent=2))


def _plot(path, histories, sweep):
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    names = sorted({k[0] for k in histories})
    fig, axes = plt.subplots(1, len(CONVENTIONS), figsize=(15, 4.5), sharey=True)
    for c, ax in zip(CONVENTIONS, axes):
        for n, name in enumerate(names):
            for growth, ls in (("coordination", "-"), ("standard", "--")):
                h = histories[(name, growth)]
                g = h[(h.phase == "grow") & (h.mean_overlap_over_radius > 0)]
                ax.plot(g.mean_overlap_over_radius, g[c], ls, color=f"C{n}",
                        label=f"{name}, {'Eq. 4' if growth == 'coordination' else 'Eq. 3'}")
        rates = sorted({p["growth_rate"] for g in sweep.values() for p in g})
        for growth, marker in (("coordination", "o"), ("standard", "s")):
            for rate, color in zip(rates, ("k", "0.5", "0.75")):
                pts = [p for p in sweep.get(growth, [])
                       if "error" not in p and p["growth_rate"] == rate]
                ax.plot([p["mean_overlap_over_radius"] for p in pts], [p[c] for p in pts],
                        marker, color=color, mfc="none" if growth == "standard" else color,
                        label=f"at rest, {'Eq. 4' if growth == 'coordination' else 'Eq. 3'}, "
                              f"rate {rate:g}")
        ax.set_xscale("log")
        ax.set_xlim(1e-4, 3e-2)
        ax.set_ylim(3, 8)
        ax.set_title(c)
        ax.set_xlabel("mean overlap / radius (during growth)")
        ax.grid(alpha=0.3, which="both")
    axes[0].set_ylabel("mean coordination")
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
