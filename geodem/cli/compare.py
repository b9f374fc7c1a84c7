"""``geodem compare RUN_A RUN_B``: two run directories side by side (+ PNG overlay)."""
import sys

from ..analysis.compare import compare_results, comparison_warnings, plot_overlay


def main(args):
    """``geodem compare RUN_A RUN_B [--json] [--png PATH]`` (called by cli.py)."""
    import json
    from pathlib import Path

    from ..analysis import results
    res = []
    for rd in (args.run_a, args.run_b):
        r = results.parse_run_dir(rd)
        if not r.finished:
            from ..errors import ParseError
            raise ParseError(f"{rd}: no result.json (unfinished run)")
        res.append(r)
    a, b = res
    out = compare_results(a, b)
    out["status"] = {"a": a.metrics["status"], "b": b.metrics["status"]}
    out["warnings"] = comparison_warnings(a, b)
    png = Path(args.png) if args.png else Path(args.run_b) / "compare_stress_strain.png"
    la = f"A: {(a.metrics or {}).get('engine', '?')} ({Path(args.run_a).name})"
    lb = f"B: {(b.metrics or {}).get('engine', '?')} ({Path(args.run_b).name})"
    plot_overlay(png, a, b, la, lb)
    out["png"] = str(png)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    print(f"A = {args.run_a}\nB = {args.run_b}")
    print(f"status: A {out['status']['a']}, B {out['status']['b']}")
    for w in out["warnings"]:
        print(f"warning: {w}", file=sys.stderr)
    print(f"{'metric':40s} {'A':>14s} {'B':>14s} {'(B-A)/|A|':>10s}")
    for k, row in out["metrics"].items():
        def f(v):
            return "-" if v is None else (f"{v:14.6g}" if isinstance(v, (int, float)) else str(v))
        rd = row["rel_diff"]
        print(f"{k:40s} {f(row['a']):>14s} {f(row['b']):>14s} "
              f"{'-' if rd is None else f'{100 * rd:+9.3f}%':>10s}")
    no_peak = a.metrics.get("peak_strain") is None
    for k in ("curve_max_diff_over_peak", "curve_max_diff_over_peak_smoothed"):
        v = out[k]
        if no_peak:
            print(f"{k} (A has no peak: the whole curves): {100 * v:.3f} % of A's largest "
                  "stress")
        else:
            print(f"{k} (up to {out['curve_up_to_fraction_of_peak']:.0%} of A's peak): "
                  f"{100 * v:.3f} % of A's peak")
    print(f"overlay: {png}")
    return 0
