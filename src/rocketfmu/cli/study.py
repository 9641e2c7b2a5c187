"""``rocketfmu sweep`` and ``rocketfmu montecarlo``: many flights, on all cores or on Ray."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..analysis.studies import (PARAMS, StudySpec, first_rows, grid_columns, monte_carlo_columns, parse_distribution,
                                parse_range, stream_study, summarize_table, table_format, weather_times,
                                with_weather_times)
from ..core.errors import ConfigError
from ..files import refuse_overwriting_inputs
from ..outputs.plots import image_format, plot_dispersion
from .options import (add_environment_options, add_method_options, add_recovery_option, environment_overrides,
                      environment_summary)

def _common(p) -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--preset", metavar="NAME", help="a shipped rocket (default enterprise)")
    g.add_argument("--rocket", type=Path, metavar="FILE.toml")
    p.add_argument("--frame", choices=("xy", "pp"), help="frame (default: the rocket's, else pp)")
    add_method_options(p, study=True)
    p.add_argument("--fmu", action="store_true", help="fly each case through RocketFMU (and Recovery) in fmpy")
    p.add_argument("--fmu-dir", type=Path, help="where the FMUs are (built if missing; default out/fmu, with --native "
                                                "out/fmu-native)")
    p.add_argument("--native", action="store_true",
                   help="with --fmu: the compiled native FMUs (built once for the study's rocket, site and weather)")
    p.add_argument("--workers", type=int, help="processes (default: all cores)")
    p.add_argument("--engine", choices=("local", "ray"), default="local", help="local processes or Ray tasks")
    p.add_argument("--address", help="Ray cluster address (default: start or join a local Ray)")
    p.add_argument("-o", "--out", type=Path, required=True, metavar="RESULTS.parquet|.csv",
                   help="result table, one row per flight: Parquet, or CSV for spreadsheets (by the extension)")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.add_argument("--allow-failures", action="store_true",
                   help="exit 0 even when some flights failed (default: exit status 1)")
    add_environment_options(p)


def add_parser(sub) -> None:
    names = ", ".join(PARAMS)
    s = sub.add_parser("sweep", help="a parameter grid of flights",
                       description=f"Fly the full grid of --param values. Parameters: {names}.")
    _common(s)
    s.add_argument("--param", action="append", default=[], metavar="NAME=START:STOP:STEP|V1,V2,...",
                   help="a swept parameter (repeatable)")
    s.add_argument("--seed", type=int, help="with air brakes whose controller has noise: the seed of each flight's "
                                            "noise (default: a fresh one, recorded in each row's airbrake_seed)")
    add_recovery_option(s)
    s.set_defaults(func=run_sweep)
    m = sub.add_parser("montecarlo", help="Monte Carlo dispersion",
                       description=f"Fly N cases drawn from --disperse distributions. Parameters: {names}.")
    _common(m)
    m.add_argument("-n", type=int, required=True, help="number of flights")
    m.add_argument("--seed", type=int, help="random seed (the same rows for any number of workers; with air brakes "
                                            "whose controller has noise, each flight's noise seed comes from it and "
                                            "the case's index)")
    m.add_argument("--disperse", action="append", default=[], metavar="NAME=normal:MEAN,SIGMA|uniform:LOW,HIGH")
    add_recovery_option(m)
    m.add_argument("--plot", type=Path, help="PNG: apogee histogram and landing ellipses (default next to -o)")
    m.add_argument("--rrd", type=Path, metavar="OUT.rrd",
                   help="save a Rerun recording: the landing points and their 1/2/3-sigma ellipses on the map "
                        "(with the rocket's launch site) and in metres about the pad")
    m.add_argument("--draw-weather", action="store_true",
                   help="draw one time of the reanalysis atmosphere file per flight (the day's weather dispersed)")
    m.set_defaults(func=run_montecarlo)


def _spec(args) -> StudySpec:
    rocket = str(args.rocket) if args.rocket else (args.preset or "enterprise")
    if args.rocket and not Path(args.rocket).is_file():
        raise ConfigError(f"--rocket {str(args.rocket)!r}: no such file")
    if not args.rocket:
        from ..rocket import preset_path
        preset_path(rocket)  # raises for an unknown preset
    table_format(args.out)
    if getattr(args, "plot", None) is not None:
        image_format(args.plot)
    refuse_overwriting_inputs([("rocket", args.rocket)], [("-o", args.out), ("--plot", getattr(args, "plot", None)),
                                                          ("--rrd", getattr(args, "rrd", None))])
    if args.workers is not None and args.workers < 1:
        raise ConfigError(f"--workers {args.workers}: must be >= 1")
    env = tuple((k, v) for k, v in environment_overrides(args).items() if v is not None)
    if args.native and not args.fmu:
        raise ConfigError("--native goes with --fmu (which FMUs fly the cases)")
    fmu_dir = args.fmu_dir or Path("out/fmu-native" if args.native else "out/fmu")
    spec = StudySpec(rocket, args.frame, args.method, recovery=args.recovery, fmu=args.fmu,
                     fmu_dir=str(fmu_dir), dt_s=args.dt, rtol=args.rtol, environment=env,
                     draw_weather=bool(getattr(args, "draw_weather", False)), native=args.native)
    if args.recovery:
        from ..analysis.studies import base_config
        if base_config(spec).recovery is None:
            raise ConfigError(f"--recovery: rocket {rocket!r} has no [recovery] table")
    return spec


#: How many failed cases' errors are printed.
SHOW_ERRORS = 3

#: Flights drawn in the dispersion plot and the Rerun map at most (the first, in case order: the
#: cases are independent draws, so a random sample of the study): the summary covers them all.
PLOT_FLIGHTS = 10_000


def _report(args, summary: dict, errors: list[dict], extra: dict, spec=None) -> int:
    from ..analysis.studies import base_config

    summary.update(extra)
    if spec is not None:
        summary["environment"] = environment_summary(base_config(spec))  # the base case's, before dispersion
    n, failed = summary["flights"], summary["failed"]
    code = 1 if failed and not args.allow_failures else 0
    if failed:
        summary["first_errors"] = errors[:SHOW_ERRORS]
        print(f"rocketfmu: {'warning' if args.allow_failures else 'error'}: {failed} of {n} flights "
              f"failed; the statistics cover the {n - failed} that did not. First errors:", file=sys.stderr)
        for r in errors[:SHOW_ERRORS]:
            print(f"  case {r['case']}: {r['error']}", file=sys.stderr)
        if not args.allow_failures:
            print("  (the failed rows are in the table with their error; --allow-failures exits 0)", file=sys.stderr)
    if args.json:
        print(json.dumps(summary))
        return code
    print(f"{n} flights ({failed} failed) -> {args.out}")
    for k in ("apogee_m", "landing_radius_m"):
        if k in summary:
            s = summary[k]
            print(f"  {k:20s} mean {s['mean']:10.2f}  std {s['std']:8.2f}  p5 {s['p5']:10.2f}  p95 {s['p95']:10.2f}")
    for e in summary.get("landing_ellipses", []):
        print(f"  landing {e['sigma']}-sigma ellipse: centre {e['center_east_m']:.1f} m E {e['center_north_m']:.1f} m N, "
              f"semi-axes {e['semi_major_m']:.1f} x {e['semi_minor_m']:.1f} m, major axis at "
              f"{e['major_axis_bearing_deg']:.1f} deg")
    b = summary.get("airbrakes")
    if b is not None:
        print(f"  {airbrakes_line(b)}")
    for k, v in extra.items():
        print(f"  {k}: {v}")
    return code


def airbrakes_line(b: dict) -> str:
    """The summary's airbrakes block (analysis.studies.airbrake_summary) as one line."""
    if not b.get("n"):
        return "air brakes: no flight with a finite apogee error"
    target = (f"target {b['target_m']:.1f} m" if b["target_std_m"] == 0.0 else
              f"target mean {b['target_m']:.1f} m (std {b['target_std_m']:.1f})")
    line = (f"air brakes: {target}; apogee - target mean {b['mean_error_m']:+.2f} m, std {b['error_std_m']:.2f} m; "
            f"apogee std {b['apogee_std_m']:.2f} m; {100.0 * b['fraction_within']:.1f} % within "
            f"{b['within_m']:g} m of the target ({b['n']} flights)")
    clipped = b.get("clipped_to_zero")
    if clipped:
        line += "; drawn below 0, flown as 0: " + ", ".join(f"{k} {v}" for k, v in clipped.items())
    return line


def run_sweep(args) -> int:
    from dataclasses import replace

    spec = replace(_spec(args), seed=args.seed)
    if not args.param:
        raise ConfigError("give at least one --param NAME=START:STOP:STEP or NAME=V1,V2,...")
    params = {}
    for p in args.param:
        name = p.partition("=")[0]
        params[name] = parse_range(p)
    stream_study(spec, grid_columns(params), args.out, args.workers, args.engine, args.address)
    summary, errors = summarize_table(args.out, SHOW_ERRORS)  # from the table: no rows kept in memory
    return _report(args, summary, errors, {}, spec)


def run_montecarlo(args) -> int:
    from dataclasses import replace

    spec = replace(_spec(args), seed=args.seed)  # the seed of each case's air-brake noise, too
    dists = dict(parse_distribution(d) for d in args.disperse)
    cases = monte_carlo_columns(dists, args.n, args.seed)
    if spec.draw_weather:
        cases = with_weather_times(cases, weather_times(spec), args.seed)
    stream_study(spec, cases, args.out, args.workers, args.engine, args.address)
    del cases  # the draws (8 bytes a flight and input): the summary reads the table
    summary, errors = summarize_table(args.out, SHOW_ERRORS)
    rows = first_rows(args.out, PLOT_FLIGHTS)
    sampled = len(rows) < summary["flights"]
    sample = f" (the first {len(rows)} of {summary['flights']} flights)" if sampled else ""
    png = plot_dispersion(rows, args.plot or args.out.with_suffix(".png"))
    extra = {"plot": str(png)}
    if sampled:
        extra["plot_flights"] = len(rows)
    if args.rrd is not None:
        from ..analysis.compare import site_of
        from ..outputs.rerun import write_dispersion_rrd
        from ..analysis.studies import base_config

        cfg = base_config(spec)
        extra["rrd"] = str(write_dispersion_rrd(rows, args.rrd, site_of(cfg),
                                                title=f"{cfg.name}: {summary['flights']} flights{sample}"))
        if site_of(cfg) is None:
            print(f"rocketfmu: warning: rocket {cfg.name!r} has no launch site ([launch] latitude_deg/longitude_deg): "
                  "the recording shows the landing points in metres only, not on the map", file=sys.stderr)
    return _report(args, summary, errors, extra, spec)
