"""``rocketfmu cosim``: RocketFMU coupled with Recovery.fmu (and, with --airbrakes, the Controller
FMU AirbrakeController.fmu), stepped by an fmpy master."""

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
    p.add_argument("--airbrakes", action="store_true",
                   help="couple AirbrakeController.fmu too (the built-in air-brake controller as an FMU, flying the "
                        "rocket file's [airbrakes]: its schedule or target apogee); a rocket with [airbrakes] needs it")
    p.add_argument("--controller-fmu", type=Path, metavar="FILE.fmu",
                   help="with --airbrakes: this Controller FMU instead of ours (a team's own: inputs altitude and "
                        "vertical_velocity, output airbrake_level; its rocket_file parameter, if it has one, is set "
                        "to the rocket's); default AirbrakeController.fmu (the Python one beside --native's FMUs)")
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
    if args.controller_fmu is not None:
        if not args.airbrakes:
            raise ConfigError(f"--controller-fmu {str(args.controller_fmu)!r} goes with --airbrakes")
        if not args.controller_fmu.is_file():
            raise ConfigError(f"--controller-fmu {str(args.controller_fmu)!r}: no such file")
    if args.airbrakes:
        if cfg.airbrakes is None:
            where = args.rocket if args.rocket else f"preset {args.preset or args.default_preset}"
            raise ConfigError(f"--airbrakes: rocket {cfg.name!r} ({where}) has no [airbrakes] table: nothing for the "
                              "Controller FMU to control")
    elif cfg.airbrakes is not None:
        how = "give --airbrakes to couple the Controller FMU (AirbrakeController.fmu) that sets them"
        raise ConfigError(f"rocket {cfg.name!r} has [airbrakes]: its brakes would fly closed; {how}")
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
    source = str(Path(args.rocket).resolve()) if args.rocket else str(preset_path(args.preset or args.default_preset))
    if args.native:
        # The native rocket flies its embedded [airbrakes] table at its airbrake_level input, the
        # native AirbrakeController (built with them) sets it, or --controller-fmu's.
        controller = (args.controller_fmu, source) if args.airbrakes and args.controller_fmu else None
        return _report(args, cfg, recovery, ballistic, cfg.with_environment(**env), params, native=True,
                       controller=controller, airbrakes=args.airbrakes)
    fmus = ensure_fmus(args.fmu_dir or DEFAULT_FMU_DIR, controller=args.airbrakes and args.controller_fmu is None)
    if args.controller_fmu is not None:
        fmus = (*fmus[:2], args.controller_fmu)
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
    return _report(args, cfg, recovery, ballistic, flown, params, fmus=fmus)


def _report(args, cfg, recovery, ballistic, flown, params, fmus=None, native=False, controller=None,
            airbrakes=False) -> int:
    """Fly the coupled pair (with --airbrakes, and the Controller FMU) and report it.  native: the
    compiled FMUs of the flown configuration (its launch, day and weather embedded, so only frame,
    method and step are parameters; with airbrakes its native AirbrakeController); controller:
    (Controller FMU, its rocket_file) instead."""
    if native:
        built = native_fmus_for(flown, args.fmu_dir or DEFAULT_NATIVE_FMU_DIR)
        inputs = (0.0, 0.0, 0.0)  # the flown wind is the embedded rocket's own
        fmus = built[:2]
        if controller is not None:
            fmus = (*fmus, controller[0])
        elif airbrakes:
            fmus = (*fmus, built[2])
    else:
        inputs = wind_inputs(cfg, flown)
    brakes = {}
    if len(fmus) > 2:  # --airbrakes: the Controller FMU knows the same rocket file, its [airbrakes] as written
        from fmpy import read_model_description

        has_file = any(v.name == "rocket_file" for v in read_model_description(str(fmus[2])).modelVariables)
        rocket_file = controller[1] if controller is not None else params.get("rocket_file")
        brakes = {"controller_fmu": fmus[2], "controller_params": {"rocket_file": rocket_file} if has_file else {}}
    result = run_coupled(fmus[0], fmus[1], params, recovery, step_s=args.step, scheme=args.scheme,
                         wind_speed_m_s=inputs[0], wind_east_m_s=inputs[1], wind_north_m_s=inputs[2], **brakes)
    s = result.summary
    airbrakes = None
    if result.controller is not None:
        c = result.controller
        target = c.get("target", -1.0)
        airbrakes = {"controller": "target_apogee" if c.get("mode") == 2 else "schedule",
                     "target_apogee_m": target if target is not None and target > 0 else None,
                     "apogee_error_m": s.apogee_m - target if target is not None and target > 0 else None,
                     "max_level": float(result.airbrake_level.max()),
                     "predicted_apogee_m": c.get("predicted_apogee") if c.get("predicted_apogee", -1.0) >= 0 else None,
                     "sampling_rate_hz": cfg.airbrakes.sampling_rate_hz, "max_rate_per_s": cfg.airbrakes.max_rate_per_s}
    environment = flown_environment(flown)
    if args.out:
        from ..telemetry import write_coupled
        write_coupled(result, args.out, config={"rocket": cfg.name, "recovery": recovery.__dict__, **environment})
    if args.json:
        print(json.dumps({"rocket": cfg.name, "fmu": "native" if native else "python", **s.as_dict(),
                          "step_s": args.step, **environment,
                          "ballistic": ballistic,
                          **{f"recovery_{k}": v for k, v in recovery.__dict__.items()},
                          **({"airbrakes": airbrakes} if airbrakes is not None else {})}))
        return 0
    kind = "native " if native else ""
    ctl = " + AirbrakeController" if airbrakes is not None else ""
    print(f"{cfg.name}: coupled flight ({kind}RocketFMU + Recovery{ctl}, fmpy, step {args.step} s)")
    wind_from = (f"from {environment['wind_direction_deg']:g} deg" if environment["wind_direction_deg"] is not None
                 else "along the launch heading")
    print(f"  wind     {environment['wind_speed_m_s']:10.2f} m/s {wind_from} (added to the atmosphere's)")
    print(f"  atmosphere {environment['atmosphere']}")
    print(f"  apogee   {s.apogee_m:10.2f} m AGL at {s.apogee_time_s if s.apogee_time_s is not None else float('nan'):.3f} s")
    if airbrakes is not None:
        if airbrakes["target_apogee_m"] is not None:
            what = (f"target {airbrakes['target_apogee_m']:.1f} m AGL (apogee {airbrakes['apogee_error_m']:+.2f} m, "
                    f"{100 * airbrakes['apogee_error_m'] / airbrakes['target_apogee_m']:+.2f} %)")
        else:
            what = "the rocket file's schedule"
        print(f"  air brakes {what}; largest level {airbrakes['max_level']:.3f}")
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
