"""``calibrate``: fit element stiffnesses to measured equilibria, write the fit as a new model."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from ._common import add_json, add_model, finite_float, positive_float, print_json

DEFAULT_PARAMETERS = [
    "spring.stiffness_n_per_mm",
    "bushing_lower_arm.torsional_stiffness_nmm_per_rad",
    "bushing_upper_arm.torsional_stiffness_nmm_per_rad",
    "anti_roll_bar.torsional_stiffness_nmm_per_rad",
    "bump_stop.k_secant_n_per_mm[1]",
    "rebound_stop.k_secant_n_per_mm[0]",
]


def add_arguments(p):
    add_model(p)
    p.add_argument("--params", default=",".join(DEFAULT_PARAMETERS),
                   help="comma-separated element parameters el:ELEMENT:KEY[INDEX] to fit (the parameter syntax of "
                   "compare, sensitivity and study; ELEMENT.KEY[INDEX] is its alias) (default: %(default)s)")
    p.add_argument("--start", action="append", default=[], metavar="PARAM=VALUE",
                   help="start value of a parameter (repeatable); default: the model's value")
    p.add_argument("--bounds", nargs=2, type=positive_float, default=(0.2, 5.0), metavar=("LO", "HI"),
                   help="bounds as factors of the start values, 0 < LO <= 1 <= HI (default 0.2 5)")
    p.add_argument("--resolution", type=positive_float, default=0.05,
                   help="measurement resolution in mm, to call a parameter undetermined (default 0.05)")
    p.add_argument("--out", required=True, help="new model folder for the fitted set (must not exist)")
    add_json(p)


def parse_start(items: list[str], params: list[str]) -> dict[str, float]:
    """``--start PARAM=VALUE`` items -> {param: value > 0}; a UsageError naming the item otherwise."""
    from comparison.core.errors import UsageError
    from comparison.core.variants import canonical_parameter

    start = {}
    for item in items:
        key, eq, value = item.partition("=")
        key = key.strip()
        if not eq:
            raise UsageError(f"--start '{item}' must be PARAM=VALUE")
        same = [q for q in params if canonical_parameter(q) == canonical_parameter(key)]   # either spelling
        if not same:
            raise UsageError(f"--start '{item}': '{key}' is not among --params {params}")
        key = same[0]
        try:
            v = finite_float(value)
        except argparse.ArgumentTypeError as exc:
            raise UsageError(f"--start '{item}': {exc}") from None
        if v <= 0:
            raise UsageError(f"--start '{item}': the start value must be > 0 (the fit is relative to it)")
        start[key] = v
    return start


def run(args) -> int:
    from comparison.calibration import calibrate
    from comparison.core.errors import UsageError
    from comparison.core.io import check_output_dir
    from comparison.core.loader import load_model, write_model_toml

    params = [s.strip() for s in args.params.split(",") if s.strip()]
    if not params:
        raise UsageError(f"--params '{args.params}' names no parameter to fit")
    start = parse_start(args.start, params)
    lo, hi = args.bounds
    if not (lo <= 1.0 <= hi and lo < hi and math.isfinite(hi)):
        raise UsageError(f"--bounds {lo:g} {hi:g} must satisfy 0 < LO <= 1 <= HI, LO < HI (factors of the start values)")
    out = check_output_dir(args.out, "--out")      # the raw argument: Path('') would be the working folder
    if out.resolve() == Path(args.model).resolve() or (out / "model.toml").exists():
        raise UsageError(f"--out '{out}' holds a model already; the fit is always written to a new folder")
    model = load_model(args.model)
    res = calibrate(model, params, start=start, bounds=tuple(args.bounds), name=out.name,
                    resolution_mm=args.resolution)
    file = write_model_toml(res.model, out)
    data = res.to_dict() | {"model_file": str(file)}
    if args.json:
        print_json(data)
        return 0
    print(f"calibrated {len(params)} parameters of {model.name} against {len(res.residuals_mm) // 2} equilibria: "
          f"{res.status}")
    for k, v in res.parameters.items():
        print(f"  {k:55s} {res.start[k]:14.6g} -> {v:14.6g}")
    print("  residuals (mm):")
    for r in res.residuals_mm:
        print(f"    {r['regime']:24s} {r['side']:5s} measured {r['measured_mm']:9.3f} fitted {r['fitted_mm']:9.4f} "
              f"residual {r['residual_mm']:+.4f}")
    if res.undetermined:
        print(f"  undetermined by the data (a 100 % change moves no height by more than {args.resolution} mm):")
        for u in res.undetermined:
            print("    " + " ".join(f"{w:+.2f}*{k}" for k, w in u["direction"].items())
                  + f"   (singular value {u['singular_value']:.3g} mm)")
    print(f"  written to {file}")
    return 0
