"""``rocketfmu cosim``: RocketFMU coupled with Recovery.fmu, stepped by an fmpy master."""

from __future__ import annotations

import json
from pathlib import Path

from ..fmu.master import (DEFAULT_FMU_DIR, DEFAULT_NATIVE_FMU_DIR, ensure_fmus, native_fmus_for, recovery_from_config,
                          run_coupled)
from ..rocket import preset_path
from ..core.errors import ConfigError
from .options import add_environment_options, add_rocket_options, environment_overrides, load_config


def add_parser(sub) -> None:
    p = sub.add_parser("cosim", help="coupled flight: RocketFMU + Recovery.fmu in fmpy",
                       description="Fly a rocket with its parachutes: RocketFMU and Recovery.fmu coupled by fmpy. "
                                   "Recovery settings come from the rocket file's [recovery] table unless given.")
    add_rocket_options(p, default_preset="ndrt-2020")
    p.add_argument("--step", type=float, default=0.01, metavar="S", help="communication step (default 0.01 s)")
    p.add_argument("--drogue-cd-area", type=float, metavar="M2", help="drogue drag area Cd*A, m2")
    p.add_argument("--drogue-delay", type=float, metavar="S", help="drogue delay after apogee, s")
    p.add_argument("--main-cd-area", type=float, metavar="M2", help="main drag area Cd*A, m2")
    p.add_argument("--main-altitude", type=float, metavar="M", help="main deployment altitude AGL, m")
    p.add_argument("--main-delay", type=float, metavar="S", help="main delay after main altitude, s")
    p.add_argument("--frame", choices=("xy", "pp"), default="pp", help="RocketFMU frame (default pp)")
    p.add_argument("--method", choices=("euler", "rk4", "rk45"), default="rk4", help="RocketFMU method (default rk4)")
    p.add_argument("--dt", type=float, default=0.01, metavar="S", help="RocketFMU internal step (default 0.01 s)")
    p.add_argument("--fmu-dir", type=Path,
                   help=f"where the FMUs are (built there if missing; default {DEFAULT_FMU_DIR}, with --native "
                        f"{DEFAULT_NATIVE_FMU_DIR})")
    p.add_argument("--native", action="store_true",
                   help="fly the compiled native FMUs (no Python inside; built for this rocket and its options)")
    p.add_argument("--scheme", choices=("gauss-seidel", "jacobi"), default="gauss-seidel",
                   help="coupling: gauss-seidel (default: a deployment acts in the step it is decided) or jacobi "
                        "(both FMUs on each other's last outputs, as parallel masters)")
    add_environment_options(p)
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--out", type=Path, metavar="FILE.mcap", help="write the coupled run as MCAP")
    p.set_defaults(func=run)


def wind_inputs(cfg, flown) -> tuple[float, float, float]:
    """RocketFMU's wind inputs (along the heading, east, north; m/s) that make its flight's constant
    wind the options' (flown) instead of the rocket file's (cfg), which the FMU reads from the file
    itself; the inputs add to it (as in studies' FMU runs).  Zero without wind options."""
    from ..core.model import constant_wind

    mine = constant_wind(flown.wind_speed_m_s, flown.wind_direction_deg)
    file = constant_wind(cfg.wind_speed_m_s, cfg.wind_direction_deg)
    return tuple(a - b for a, b in zip(mine, file))


def flown_environment(flown) -> dict:
    """The launch and environment a coupled flight flew, with the key names of simulate's JSON
    (site, atmosphere, wind_speed_m_s, wind_direction_deg, rail_length_m, launch_angle_deg): the
    launch angle (deg) and rail (m); the constant wind: speed (m/s), the direction it blows from
    (deg clockwise from north; None: a tailwind along the launch heading) and its velocity
    towards east and north (m/s), which adds to the atmosphere's own wind."""
    import math

    from ..core.model import constant_wind
    from ..rocket import build_model

    along, east, north = constant_wind(flown.wind_speed_m_s, flown.wind_direction_deg)
    h = math.radians(flown.heading_deg)
    atm = build_model(flown).atmosphere
    return {"launch_angle_deg": flown.angle_deg, "rail_length_m": flown.rail_length_m,
            "wind_speed_m_s": flown.wind_speed_m_s, "wind_direction_deg": flown.wind_direction_deg,
            "wind_east_m_s": east + along * math.sin(h), "wind_north_m_s": north + along * math.cos(h),
            "site": {"latitude_deg": flown.latitude_deg, "longitude_deg": flown.longitude_deg,
                     "elevation_m": flown.site_elevation_m, "heading_deg": flown.heading_deg,
                     "launch_time": flown.launch_time},
            "atmosphere": atm.description if atm is not None else "US 1976 standard"}


def run(args) -> int:
    cfg = load_config(args)
    recovery = recovery_from_config(cfg, drogue_cd_area_m2=args.drogue_cd_area, drogue_delay_s=args.drogue_delay,
                                    main_cd_area_m2=args.main_cd_area, main_altitude_m=args.main_altitude,
                                    main_delay_s=args.main_delay)
    ballistic = recovery.drogue_cd_area_m2 == 0.0 and recovery.main_cd_area_m2 == 0.0
    if ballistic:
        import sys
        why = "has no [recovery] table" if cfg.recovery is None else "has no parachute with a drag area > 0"
        print(f"rocketfmu: warning: rocket {cfg.name!r} {why} and no --drogue-cd-area/--main-cd-area was given: "
              f"this is a ballistic flight (no parachutes)", file=sys.stderr)
    params = {"frame": {"xy": 1, "pp": 2}[args.frame], "method": {"euler": 1, "rk4": 2, "rk45": 3}[args.method],
              "dt": args.dt}
    env = environment_overrides(args)
    if args.native:
        return _report(args, cfg, recovery, ballistic, cfg.with_environment(**env), params, native=True)
    rocket_fmu, recovery_fmu = ensure_fmus(args.fmu_dir or DEFAULT_FMU_DIR)
    source = str(Path(args.rocket).resolve()) if args.rocket else str(preset_path(args.preset or args.default_preset))
    params["rocket_file"] = source
    if env["ground_temperature_k"] is not None or env["ground_pressure_pa"] is not None:
        raise ConfigError("--ground-temperature/--ground-pressure: RocketFMU has no such parameters; give them in "
                          "the rocket file's [launch] (ground_temperature_k, ground_pressure_pa)")
    # Every launch option reaches the FMU as its parameter (the rest of [launch] it reads from the file).
    for key, param in (("heading_deg", "heading"), ("latitude_deg", "latitude"), ("longitude_deg", "longitude"),
                       ("launch_time", "launch_time"), ("angle_deg", "launch_angle"), ("rail_length_m", "rail_length"),
                       ("site_elevation_m", "site_elevation")):
        if env.get(key) is not None:
            params[param] = env[key]
    if env["atmosphere_file"] is not None:
        params["atmosphere_file"] = str(Path(env["atmosphere_file"]).resolve())
    if env.get("attitude") is not None:
        params["attitude"] = bool(env["attitude"])
    flown = cfg.with_environment(**env)  # what the FMU flies: the rocket file's [launch] under the options
    return _report(args, cfg, recovery, ballistic, flown, params, fmus=(rocket_fmu, recovery_fmu))


def _report(args, cfg, recovery, ballistic, flown, params, fmus=None, native=False) -> int:
    """Fly the coupled pair and report it.  native: the compiled FMUs of the flown configuration
    (its launch, day and weather embedded, so only frame, method and step are parameters)."""
    if native:
        fmus = native_fmus_for(flown, args.fmu_dir or DEFAULT_NATIVE_FMU_DIR)
        inputs = (0.0, 0.0, 0.0)  # the flown wind is the embedded rocket's own
    else:
        inputs = wind_inputs(cfg, flown)
    result = run_coupled(fmus[0], fmus[1], params, recovery, step_s=args.step, scheme=args.scheme,
                         wind_speed_m_s=inputs[0], wind_east_m_s=inputs[1], wind_north_m_s=inputs[2])
    s = result.summary
    environment = flown_environment(flown)
    if args.out:
        from ..telemetry import write_coupled
        write_coupled(result, args.out, config={"rocket": cfg.name, "recovery": recovery.__dict__, **environment})
    if args.json:
        print(json.dumps({"rocket": cfg.name, "fmu": "native" if native else "python", **s.as_dict(),
                          "step_s": args.step, **environment,
                          "ballistic": ballistic,
                          **{f"recovery_{k}": v for k, v in recovery.__dict__.items()}}))
        return 0
    kind = "native " if native else ""
    print(f"{cfg.name}: coupled flight ({kind}RocketFMU + Recovery, fmpy, step {args.step} s)")
    wind_from = (f"from {environment['wind_direction_deg']:g} deg" if environment["wind_direction_deg"] is not None
                 else "along the launch heading")
    print(f"  wind     {environment['wind_speed_m_s']:10.2f} m/s {wind_from} (added to the atmosphere's)")
    print(f"  atmosphere {environment['atmosphere']}")
    print(f"  apogee   {s.apogee_m:10.2f} m AGL at {s.apogee_time_s if s.apogee_time_s is not None else float('nan'):.3f} s")
    if ballistic:
        print("  parachutes none: ballistic flight")
    for label, value in (("drogue", s.drogue_time_s), ("main", s.main_time_s), ("landing", s.landing_time_s)):
        if value is not None:
            print(f"  {label:8s} {value:.3f} s")
        elif not ballistic and label != "landing":
            print(f"  {label:8s} not deployed")
    if s.landing_time_s is not None:
        print(f"  landing  {s.landing_distance_m:10.2f} m downrange at {s.landing_speed_m_s:.2f} m/s")
    if args.out:
        print(f"  mcap: {args.out}")
    return 0
