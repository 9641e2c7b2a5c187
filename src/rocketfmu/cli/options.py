"""Options shared by subcommands, defined once: the rocket to fly and how to integrate it."""

from __future__ import annotations

import argparse
from pathlib import Path

from ..core.errors import ConfigError
from ..rocket import RocketConfig, build_model, load_preset, load_rocket, parse_drag_option
from ..flight.simulate import DEFAULTS_TEXT, settings_for


def add_rocket_options(p: argparse.ArgumentParser, default_preset: str | None = "enterprise") -> None:
    g = p.add_mutually_exclusive_group()
    g.add_argument("--preset", metavar="NAME", help=f"a shipped rocket (see 'rocketfmu presets'; default "
                                                    f"{default_preset})")
    g.add_argument("--rocket", metavar="FILE.toml", type=Path, help="a rocket definition file")
    p.set_defaults(default_preset=default_preset)


def add_flight_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--frame", choices=("xy", "pp"), help="x-y or velocity-aligned frame (default: the rocket's, else pp)")
    add_method_options(p)
    p.add_argument("--drag", metavar="SPEC", help="constant:CD, no-fins, small-fins, large-fins, delta-fins or a Mach,Cd CSV")
    p.add_argument("--thrust", metavar="average|FILE", help="'average' (each motor's average thrust over its burn) "
                                                           "or a motor file (.eng, .rse, CSV s,N) for stage 1; "
                                                           "comma-separated files for several stages")
    p.add_argument("--deflection", action=argparse.BooleanOptionalAction, default=None,
                   help="account for launch-rod deflection (needs the rocket's rod_radius_m)")
    add_environment_options(p)


def add_environment_options(p: argparse.ArgumentParser) -> None:
    """The launch (angle, rail, site) and the day's weather: one set of options for every command
    that flies (simulate, compare, sweep, montecarlo, cosim)."""
    g = p.add_argument_group("launch site, rail and weather")
    g.add_argument("--angle", type=float, metavar="DEG", help="launch angle above the horizontal, 0-90 deg")
    g.add_argument("--rail-length", type=float, metavar="M",
                   help="launch rail (rod) length, m: the rocket's foot travels this far before it leaves the rail")
    g.add_argument("--site-elevation", type=float, metavar="M", help="launch-site elevation above sea level, m")
    g.add_argument("--atmosphere", type=Path, metavar="FILE",
                   help="the day's air: ERA5 reanalysis netCDF, a University of Wyoming TEXT:LIST sounding or a CSV "
                        "profile (found by content; default: the rocket's [launch] atmosphere, else US 1976)")
    g.add_argument("--launch-time", metavar="UTC", help="launch time, ISO 8601, e.g. 2020-02-23T16:00Z (picks the "
                                                        "reanalysis time; default: the rocket's [launch] time)")
    g.add_argument("--ground-temperature", type=float, metavar="K",
                   help="measured air temperature at the pad, K: US 1976 adjusted to it")
    g.add_argument("--ground-pressure", type=float, metavar="PA",
                   help="measured air pressure at the pad, Pa (station pressure, not sea-level QNH)")
    g.add_argument("--wind-speed", type=float, metavar="M_S",
                   help="a constant wind, m/s, added to the atmosphere's (default: the rocket's, else 0)")
    g.add_argument("--wind-direction", type=float, metavar="DEG",
                   help="where that wind blows from, deg clockwise from north (270: a westerly); default: a "
                        "tailwind along the launch heading")
    g.add_argument("--heading", type=float, metavar="DEG", help="launch azimuth, deg clockwise from north")
    g.add_argument("--latitude", type=float, metavar="DEG", help="launch-site latitude, deg north")
    g.add_argument("--longitude", type=float, metavar="DEG", help="launch-site longitude, deg east")
    p.add_argument("--attitude", action=argparse.BooleanOptionalAction, default=None,
                   help="fly the rocket's attitude, its axis turning into the wind (default: on when the rocket has "
                        "the data: [geometry] with a CG, or [stability]); --no-attitude: the point mass whose thrust "
                        "follows its path")


#: The dests of add_environment_options (for messages naming the options given).
ENVIRONMENT_OPTIONS = ("angle", "rail_length", "site_elevation", "atmosphere", "launch_time", "ground_temperature",
                       "ground_pressure", "wind_speed", "wind_direction", "heading", "latitude", "longitude",
                       "attitude")


def given_environment_options(args) -> list[str]:
    """The launch and environment options given on the command line, as '--name'."""
    return [f"--{o.replace('_', '-')}" for o in ENVIRONMENT_OPTIONS if getattr(args, o, None) is not None]


def environment_overrides(args) -> dict:
    """RocketConfig changes of the environment options (None where an option is not given)."""
    import math

    from ..environment import format_time, parse_time

    for opt in ("angle", "rail_length", "site_elevation", "wind_speed", "wind_direction", "heading", "latitude",
                "longitude", "ground_temperature", "ground_pressure"):
        v = getattr(args, opt, None)
        if v is not None and not math.isfinite(v):
            raise ConfigError(f"--{opt.replace('_', '-')} {v!r}: must be a finite number")
    atm = getattr(args, "atmosphere", None)
    if atm is not None and not Path(atm).is_file():
        raise ConfigError(f"--atmosphere {str(atm)!r}: file not found")
    t = getattr(args, "launch_time", None)
    out = dict(angle_deg=getattr(args, "angle", None), rail_length_m=getattr(args, "rail_length", None),
               site_elevation_m=getattr(args, "site_elevation", None), atmosphere_file=atm, launch_time=format_time(parse_time(t, "--launch-time")) if t else None,
               ground_temperature_k=getattr(args, "ground_temperature", None),
               ground_pressure_pa=getattr(args, "ground_pressure", None),
               wind_speed_m_s=getattr(args, "wind_speed", None), wind_direction_deg=getattr(args, "wind_direction", None),
               heading_deg=getattr(args, "heading", None), latitude_deg=getattr(args, "latitude", None),
               longitude_deg=getattr(args, "longitude", None), attitude=getattr(args, "attitude", None))
    return out


def environment_summary(cfg: RocketConfig, atmosphere=None) -> dict:
    """The launch and environment a configuration flies, for every command's summary (JSON keys
    as simulate's): site, atmosphere (the model's table when given, else the configuration's),
    the constant wind, launch angle and rail length."""
    from ..rocket import atmosphere_table

    atm = atmosphere if atmosphere is not None else atmosphere_table(cfg)
    return {"site": {"latitude_deg": cfg.latitude_deg, "longitude_deg": cfg.longitude_deg,
                     "elevation_m": cfg.site_elevation_m, "heading_deg": cfg.heading_deg,
                     "launch_time": cfg.launch_time},
            "atmosphere": atm.description if atm is not None else "US 1976 standard",
            "wind_speed_m_s": cfg.wind_speed_m_s, "wind_direction_deg": cfg.wind_direction_deg,
            "angle_deg": cfg.angle_deg, "rail_length_m": cfg.rail_length_m}


def apply_environment(cfg: RocketConfig, args) -> RocketConfig:
    """The configuration with the environment options applied (RocketConfig.with_environment)."""
    return cfg.with_environment(**environment_overrides(args))


def add_method_options(p: argparse.ArgumentParser, study: bool = False) -> None:
    """--method, --dt, --rtol: one default for every command (simulate.DEFAULT_*); a study's rk45
    flights have no largest step by default (analysis.studies.study_settings)."""
    p.add_argument("--method", choices=("euler", "rk4", "rk45"), help=f"integration method ({DEFAULTS_TEXT})")
    p.add_argument("--dt", type=float, metavar="S", help="the step of euler/rk4 (default 0.01 s), rk45's largest "
                                                         + ("step (default 0.05 s, but none in a study's library "
                                                            "flights, whose steps rk45's error control alone sets; "
                                                            "--dt 0.05 caps them as elsewhere)"
                                                            if study else "step (default 0.05 s)"))
    p.add_argument("--rtol", type=float, metavar="R", help="rk45 relative tolerance (default 1e-6)")


def settings_from_args(cfg: RocketConfig, args):
    """Settings of the shared options over the rocket's own (simulate.settings_for)."""
    return settings_for(cfg, frame=getattr(args, "frame", None), method=getattr(args, "method", None),
                        dt_s=getattr(args, "dt", None), rtol=getattr(args, "rtol", None))


def add_recovery_option(p: argparse.ArgumentParser) -> None:
    p.add_argument("--recovery", action=argparse.BooleanOptionalAction, default=None,
                   help="fly with the rocket's parachutes ([recovery]); on by default when the rocket has them, "
                        "--no-recovery for a ballistic flight")


def recovery_from_args(cfg: RocketConfig, args):
    """RecoverySettings of the rocket unless --no-recovery; --recovery on a rocket without them is an error."""
    from ..flight.recovery import RecoverySettings

    if args.recovery is False:
        return None
    if cfg.recovery is None:
        if args.recovery:
            raise ConfigError(f"--recovery: rocket {cfg.name!r} has no [recovery] table")
        return None
    return RecoverySettings(**cfg.recovery.__dict__)


def add_log_format_options(p) -> None:
    from ..telemetry import FORMATS, MAP_FIELDS

    p.add_argument("--format", choices=sorted(FORMATS),
                   help="read the log as this format (default: found from its content)")
    p.add_argument("--map", metavar="FIELD=COLUMN:UNIT,...",
                   help=f"read the log as any CSV through a column mapping (fields: {', '.join(MAP_FIELDS)}),"
                        " e.g. time=t:s,altitude=alt:ft; a date-and-time column: "
                        "time=COLUMN:datetime[Z|+HH:MM][:STRPTIME_FORMAT] (default ISO 8601); "
                        "pressure=COLUMN:UNIT alone gives the altitude")


def load_config(args) -> RocketConfig:
    if getattr(args, "rocket", None) is not None:
        return load_rocket(args.rocket)
    return load_preset(args.preset or args.default_preset)


def resolve_flight(args):
    """(config, model, settings) from the shared options; every problem raised as ConfigError."""
    cfg = load_config(args)
    changes = dict(frame=args.frame, method=args.method, rtol=args.rtol, deflection=args.deflection, dt_s=args.dt)
    if args.drag is not None:
        drag = parse_drag_option(args.drag)
        changes["drag"] = type(drag)(**{**drag.__dict__, "scale": cfg.drag.scale})
    thrust_mode = "curve"
    if args.thrust is not None:
        if args.thrust == "average":
            thrust_mode = "average"
        else:
            files = [Path(f) for f in args.thrust.split(",")]
            if len(files) > len(cfg.stages):
                raise ConfigError(f"--thrust gives {len(files)} motor files for {len(cfg.stages)} stage(s)")
            missing = [str(f) for f in files if not f.is_file()]
            if missing:
                raise ConfigError(f"--thrust motor file {', '.join(missing)} not found")
            stages = list(cfg.stages)
            for i, f in enumerate(files):
                stages[i] = type(stages[i])(**{**stages[i].__dict__, "motor_file": f})
            changes["stages"] = tuple(stages)
    if args.drag is not None:
        from dataclasses import replace
        cfg = replace(cfg, drag_power_on=None)  # --drag is one table for the whole flight
    cfg = apply_environment(cfg.with_overrides(**changes), args)
    model = build_model(cfg, thrust=thrust_mode)
    return cfg, model, settings_for(cfg)
