"""``geodem weibull TABLE``: Weibull modulus and scale of a column of strengths (Eq. 11)."""
import json
from pathlib import Path

from ..errors import GeodemError
from ..report.weibull import read_strengths, weibull_plot


def main(args):
    """``geodem weibull RESULTS.csv --column NAME [--png PATH] [--json]``."""
    import re

    from ..analysis.weibull import weibull_least_squares, weibull_max_likelihood
    if not 0.0 < args.confidence < 1.0:
        raise GeodemError(f"--confidence must lie between 0 and 1 (got {args.confidence})")
    where = []
    for item in args.where or []:
        col, sep, value = item.partition("=")
        if not sep or not col.strip():
            raise GeodemError(f"--where {item!r}: must be COLUMN=VALUE")
        where.append((col.strip(), value.strip()))
    if args.png:
        png = Path(args.png)
        if png.suffix.lower() != ".png":
            raise GeodemError(f"--png {args.png}: the plot's name must end in .png")
    else:
        # the rows chosen are part of the name: two --where selections wrote one file
        chosen = "".join(f".{c}={v}" for c, v in where)
        safe = re.sub(r"[^A-Za-z0-9_.=-]+", "_", args.column + chosen)
        png = Path(args.table).with_name(f"{Path(args.table).stem}.{safe}.weibull.png")
    values, dropped = read_strengths(args.table, args.column, where, args.drop_survivors)
    try:
        ls = weibull_least_squares(values)
        ml = weibull_max_likelihood(values, args.confidence)
    except ValueError as exc:
        raise GeodemError(f"{args.table}: column {args.column!r}: {exc}") from None
    out = {"column": args.column, "n": ls["n"], "left_out": dropped, "least_squares": ls,
           "max_likelihood": ml}
    weibull_plot(values, ls, png, args.column, title=", ".join(f"{c} = {v}" for c, v in where)
                 or None)
    out["plot"] = str(png)
    if args.json:
        print(json.dumps(out, indent=2))
        return 0
    lo, hi = ml["modulus_ci"]
    slo, shi = ml["sigma_0_ci"]
    print(f"{args.column}: {ls['n']} values" + (
        f" ({dropped} rows without one left out: the fit is biased to the weaker specimens)"
        if dropped else ""))
    print(f"least squares (Eq. 11): m = {ls['modulus']:.4g}, sigma_0 = {ls['sigma_0']:.5g}, "
          f"R^2 = {ls['r_squared']:.4f}")
    print(f"maximum likelihood:     m = {ml['modulus']:.4g} [{lo:.4g}, {hi:.4g}], "
          f"sigma_0 = {ml['sigma_0']:.5g} [{slo:.5g}, {shi:.5g}] ({ml['confidence']:.0%})")
    if ls["n"] < 10:
        print(f"({ls['n']} values: the intervals are wide; the paper fits 20 stones a row)")
    print(f"plot: {png}")
    return 0
