"""``rocketfmu sensitivity``: which dispersed input drives the spread of apogee and landing (Sobol, SALib)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..analysis.studies import PARAMS, parse_distribution
from ..core.errors import ConfigError
from .options import add_recovery_option, environment_summary
from .study import SHOW_ERRORS, _common, _spec


def add_parser(sub) -> None:
    names = ", ".join(PARAMS)
    s = sub.add_parser(
        "sensitivity", help="Sobol sensitivity of apogee and landing to the dispersed inputs",
        description="Variance-based (Sobol) sensitivity, with SALib: Saltelli's sample of the --disperse "
                    "distributions, N (D + 2) flights for D inputs, then per output (apogee_m, landing_radius_m, "
                    "landing_east_m, landing_north_m) and input the first-order index S1 (the share of the "
                    "output's variance the input explains alone) and the total index ST (with its interactions), "
                    f"each with a 95 %% confidence half-width. Parameters: {names}.")
    _common(s)
    for a in s._actions:  # the shared -o is the flights table of sweep/montecarlo; here it is the indices
        if a.dest == "out":
            a.help = "the index table, one row per (output, input): S1, S1_conf, ST, ST_conf (Parquet, or CSV)"
            a.metavar = "TABLE.parquet|.csv"
    s.add_argument("-n", type=int, required=True, metavar="BASE",
                   help="Saltelli base sample N, a power of 2 (e.g. 256): N (D + 2) flights")
    s.add_argument("--seed", type=int, help="seed of the scrambled Sobol sequence and of the bootstrap")
    s.add_argument("--disperse", action="append", default=[], metavar="NAME=normal:MEAN,SIGMA|uniform:LOW,HIGH",
                   help="a dispersed input, as montecarlo's (repeatable; at least one)")
    add_recovery_option(s)
    s.add_argument("--flights", type=Path, metavar="FLIGHTS.parquet|.csv",
                   help="also keep the table of every flight of the sample (as montecarlo's -o)")
    s.add_argument("--plot", type=Path, metavar="BARS.png", help="bar chart of S1 and ST per output (default next to -o)")
    s.add_argument("--rrd", type=Path, metavar="OUT.rrd",
                   help="a Rerun recording: the sample's landing zone (points, 1/2/3-sigma ellipses, on the map "
                        "with the rocket's site) and beside it the indices as bar charts")
    s.set_defaults(func=run_sensitivity_command)


def run_sensitivity_command(args) -> int:
    from ..analysis.sensitivity import FailedRuns, flights_for, landing_ellipses, run_sensitivity, write_indices
    from ..analysis.studies import base_config, table_format
    from ..files import refuse_overwriting_inputs

    if args.allow_failures:
        raise ConfigError("--allow-failures: Sobol indices need every flight of the sample; sensitivity refuses a "
                          "study with failed flights (--flights keeps their table)")
    spec = _spec(args)
    dists = dict(parse_distribution(d) for d in args.disperse)
    if not dists:
        raise ConfigError("--disperse: give at least one dispersed input NAME=normal:MEAN,SIGMA or "
                          "NAME=uniform:LOW,HIGH")
    if args.n is None or args.n < 2:
        raise ConfigError(f"-n {args.n}: the base sample N must be >= 2 (N (D + 2) flights; a power of 2)")
    if args.flights is not None:
        table_format(args.flights, "--flights")
        refuse_overwriting_inputs([("rocket", args.rocket), ("-o", args.out)], [("--flights", args.flights)])
    plot = args.plot or args.out.with_suffix(".png")
    refuse_overwriting_inputs([("-o", args.out)], [("--plot", plot)])
    try:
        result = run_sensitivity(spec, dists, args.n, args.seed, args.workers, args.engine, args.address,
                                 args.flights)
    except FailedRuns as exc:
        print(f"rocketfmu: error: {len(exc.failed)} of {exc.total} flights failed; Sobol indices need every flight "
              "of the Saltelli sample. First errors:", file=sys.stderr)
        for r in exc.failed[:SHOW_ERRORS]:
            print(f"  case {r['case']}: {r['error']}", file=sys.stderr)
        if args.flights is not None:
            print(f"  (every flight's row is in {args.flights})", file=sys.stderr)
        return 1
    write_indices(result.indices, args.out)
    from ..outputs.plots import plot_sensitivity

    cfg = base_config(spec)
    flights = len(result.rows)
    title = f"{cfg.name}: Sobol indices, N = {args.n}, {flights} flights"
    png = plot_sensitivity(result.indices, plot, title, result.moments)
    summary = {"flights": flights, "base_n": args.n, "inputs": result.inputs,
               "cost_flights": flights_for(args.n, len(dists)), "calc_second_order": False, "conf_level": 0.95,
               "out": str(args.out), "plot": str(png),
               "outputs": {o: {**result.moments[o],
                               "indices": {r["input"]: {k: r[k] for k in ("S1", "S1_conf", "ST", "ST_conf")}
                                           for r in result.indices if r["output"] == o}}
                           for o in result.outputs},
               # the 2N plain draws of the sample (its matrices A and B)
               "landing_ellipses": landing_ellipses(result.base_rows()),
               "environment": environment_summary(cfg)}
    if args.flights is not None:
        summary["flights_table"] = str(args.flights)
    if args.rrd is not None:
        from ..analysis.compare import site_of
        from ..outputs.rerun import write_sensitivity_rrd

        summary["rrd"] = str(write_sensitivity_rrd(result.base_rows(), result.indices, args.rrd, site_of(cfg),
                                                   title=title, moments=result.moments))
        if site_of(cfg) is None:
            print(f"rocketfmu: warning: rocket {cfg.name!r} has no launch site ([launch] latitude_deg/longitude_deg): "
                  "the recording shows the landing points in metres only, not on the map", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
        return 0
    print(f"Sobol sensitivity: {len(dists)} inputs, N = {args.n}, {flights} flights -> {args.out}")
    for o in result.outputs:
        m = result.moments[o]
        print(f"  {o}  (mean {m['mean']:.2f}, std {m['std']:.2f})")
        for r in (x for x in result.indices if x["output"] == o):
            print(f"    {r['input']:16s} S1 {r['S1']:6.3f} ± {r['S1_conf']:.3f}   ST {r['ST']:6.3f} ± {r['ST_conf']:.3f}")
    print(f"  plot: {png}")
    if "rrd" in summary:
        print(f"  rrd: {summary['rrd']}")
    return 0
