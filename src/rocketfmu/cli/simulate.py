"""``rocketfmu simulate``: fly one rocket and print its summary (text or --json)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from ..rocket import drag_model_text
from ..flight.airbrakes import airbrake_settings
from ..rocket.config import attitude_source
from ..flight.simulate import simulate
from .options import (add_flight_options, add_recovery_option, add_rocket_options, environment_summary,
                      recovery_from_args, resolve_flight)


def add_parser(sub) -> None:
    p = sub.add_parser("simulate", help="simulate one flight, launch to landing",
                       description="Simulate one flight and print its summary.")
    add_rocket_options(p)
    add_flight_options(p)
    add_recovery_option(p)
    p.add_argument("--json", action="store_true", help="print exactly one JSON object")
    p.add_argument("--csv", type=Path, metavar="FILE", help="write the time series (units in the header)")
    p.add_argument("--plot", type=Path, metavar="FILE.png", help="write trajectory/altitude/speed/acceleration plots")
    p.add_argument("--out", type=Path, metavar="RUN.mcap", help="write the run as MCAP (/sim/state, /sim/events)")
    p.set_defaults(func=run)


def launch_site(cfg):
    """The configuration's launch site (environment.geodesy.Site), or None without latitude/longitude."""
    if cfg.latitude_deg is None or cfg.longitude_deg is None:
        return None
    from ..environment.geodesy import Site

    return Site(cfg.latitude_deg, cfg.longitude_deg, cfg.site_elevation_m)


def landing_geodetic(cfg, s) -> dict:
    """Landing and apogee latitude/longitude (deg) where the launch site is known, else {}."""
    site = launch_site(cfg)
    if site is None or s.landing_east_m is None:
        return {}
    from ..environment.geodesy import to_geodetic

    lat, lon, _ = to_geodetic(site, s.landing_east_m, s.landing_north_m)
    out = {"landing_latitude_deg": float(lat), "landing_longitude_deg": float(lon)}
    if s.apogee_east_m is not None:
        lat, lon, _ = to_geodetic(site, s.apogee_east_m, s.apogee_north_m)
        out.update(apogee_latitude_deg=float(lat), apogee_longitude_deg=float(lon))
    return out


def wind_text(cfg) -> str:
    """The constant wind a configuration flies, in words (beside the atmosphere's own)."""
    if not cfg.wind_speed_m_s:
        return "none beyond the atmosphere's"
    frm = (f"from {cfg.wind_direction_deg:g} deg" if cfg.wind_direction_deg is not None
           else "a tailwind along the heading")
    return f"{cfg.wind_speed_m_s:g} m/s {frm}"


def airbrake_dict(cfg, result) -> dict | None:
    """The air brakes flown, for JSON: the table's settings, the drag's reference area (m^2), the
    largest level, and from when to when they were open (s: the sample that opened them, the last
    row flown open); None without air brakes."""
    a = cfg.airbrakes
    if a is None:
        return None
    import numpy as np

    lv, t = result.airbrake_level, result.t
    opened = np.flatnonzero(lv > 0.0)
    drag = result.model.airbrakes
    target = getattr(a, "target_apogee_m", None)
    out = {"drag_file": str(a.drag_file), "override_rocket_drag": a.override_rocket_drag,
           "reference_area_m2": drag.reference_area_m2 if drag is not None else a.reference_area_m2,
           "sampling_rate_hz": a.sampling_rate_hz, "max_rate_per_s": a.max_rate_per_s,
           "deploy_after_burnout": a.deploy_after_burnout,
           "controller": "target_apogee" if target is not None else "schedule",
           "schedule": [list(p) for p in a.schedule] if target is None else None,
           "max_level": float(lv.max()) if len(lv) else 0.0,
           "open_from_s": float(t[max(opened[0] - 1, 0)]) if len(opened) else None,
           "open_until_s": float(t[opened[-1]]) if len(opened) else None}
    if target is not None:
        # The built-in controller (flight.airbrakes.ApogeeController): its target and sensors, and
        # the apogee flown less the target, m.
        out.update(target_apogee_m=target, sensor_noise_m=a.sensor_noise_m, sensor_delay_s=a.sensor_delay_s,
                   seed=a.seed, apogee_error_m=float(result.summary.apogee_m - target))
    return out


def airbrake_text(cfg, result) -> str | None:
    """The report's line of the air brakes: their schedule (or target apogee and sensors) and rates, when
    they were open, the apogee (and its miss of a target)."""
    d = airbrake_dict(cfg, result)
    if d is None:
        return None
    rate = f", at most {d['max_rate_per_s']:g}/s" if d["max_rate_per_s"] is not None else ""
    when = (f"open {d['open_from_s']:.2f}-{d['open_until_s']:.2f} s (largest level {d['max_level']:.2f})"
            if d["open_from_s"] is not None else "never open")
    apo = result.summary.apogee_m
    if d["controller"] == "target_apogee":
        sensors = []
        if d["sensor_noise_m"]:
            sensors.append(f"altitude noise {d['sensor_noise_m']:g} m" + (f", seed {d['seed']}" if d["seed"] is not None
                                                                          else ""))
        if d["sensor_delay_s"]:
            sensors.append(f"delay {d['sensor_delay_s']:g} s")
        sens = f" ({', '.join(sensors)})" if sensors else ""
        return (f"target apogee {d['target_apogee_m']:.1f} m AGL{sens} at {d['sampling_rate_hz']:g} Hz{rate}; {when}; "
                f"apogee {apo:.2f} m AGL ({d['apogee_error_m']:+.2f} m, "
                f"{100.0 * d['apogee_error_m'] / d['target_apogee_m']:+.2f} %)")
    pts = ", ".join(f"({t:g} s, {lv:g})" for t, lv in d["schedule"])
    return f"schedule {pts} at {d['sampling_rate_hz']:g} Hz{rate}; {when}; apogee {apo:.2f} m AGL"


def summary_dict(cfg, result) -> dict:
    s = result.summary
    atm = result.model.atmosphere
    from ..aero import flight_margins

    env = environment_summary(cfg, atm)
    del env["angle_deg"]  # the summary's launch_angle_deg is the one flown (after deflection)
    d = {"rocket": cfg.name, **s.as_dict(), **landing_geodetic(cfg, s), **flight_margins(cfg, result), **env,
         "drag_model": drag_model_text(cfg), "attitude": attitude_source(cfg),
         "airbrakes": airbrake_dict(cfg, result),
         "frame": result.settings.frame, "method": result.settings.method,
         "dt_s": result.settings.dt_s, "rtol": result.settings.rtol, "samples": int(len(result.t)),
         "stages": [{"stage": i, "total_impulse_ns": st.thrust.total_impulse_ns, "burn_time_s": st.thrust.burn_time_s,
                     "liftoff_mass_kg": st.structure_mass_kg + st.propellant_mass_kg}
                    for i, st in enumerate(result.model.stages, start=1)],
         "events": [{"kind": e.kind.value, "time_s": e.time_s, "stage": e.stage, "altitude_m": e.altitude_m,
                     "x_m": e.x_m, "east_m": e.east_m, "north_m": e.north_m, "speed_m_s": e.speed_m_s}
                    for e in result.events]}
    return d


def run_config(cfg) -> dict:
    """The rocket configuration as plain data, for the MCAP metadata."""
    import dataclasses

    def plain(v):
        if dataclasses.is_dataclass(v):
            return {k: plain(x) for k, x in dataclasses.asdict(v).items()}
        if isinstance(v, (list, tuple)):
            return [plain(x) for x in v]
        if isinstance(v, dict):
            return {k: plain(x) for k, x in v.items()}
        return str(v) if isinstance(v, Path) else v
    return {"rocket": plain(cfg)}


def run_attachments(cfg) -> dict:
    """The rocket TOML and motor files of a configuration."""
    out = {}
    if cfg.path is not None and Path(cfg.path).is_file():
        out[Path(cfg.path).name] = Path(cfg.path).read_bytes()
    for st in cfg.stages:
        if st.motor_file is not None and Path(st.motor_file).is_file():
            out[Path(st.motor_file).name] = Path(st.motor_file).read_bytes()
    if cfg.airbrakes is not None and Path(cfg.airbrakes.drag_file).is_file():
        out[Path(cfg.airbrakes.drag_file).name] = Path(cfg.airbrakes.drag_file).read_bytes()
    return out


def run(args) -> int:
    from ..files import refuse_overwriting_inputs
    from ..outputs.plots import image_format

    if args.plot:
        image_format(args.plot)
    cfg, model, settings = resolve_flight(args)
    inputs = ([("rocket", cfg.path)] + [("motor", st.motor_file) for st in cfg.stages] + [("drag", cfg.drag.file)]
              + [("atmosphere", cfg.atmosphere_file)]
              + [("air-brake drag", cfg.airbrakes.drag_file if cfg.airbrakes is not None else None)])
    refuse_overwriting_inputs(inputs, [("--csv", args.csv), ("--plot", args.plot), ("--out", args.out)])
    recovery = recovery_from_args(cfg, args)
    result = simulate(model, settings, name=cfg.name, recovery=recovery, airbrakes=airbrake_settings(cfg))
    site = launch_site(cfg)
    outputs = []
    if args.csv:
        from ..outputs.export import write_csv
        outputs.append(("time series", write_csv(result, args.csv)))
    if args.plot:
        from ..outputs.plots import plot_flight
        outputs.append(("plot", plot_flight(result, args.plot)))
    if args.out:
        from ..telemetry import write_simulation
        outputs.append(("mcap", write_simulation(result, args.out, config=run_config(cfg),
                                                 attachments=run_attachments(cfg), site=site)))
    s = result.summary
    from ..aero import MARGIN_HIGH_CAL, MARGIN_LOW_CAL, flight_margins

    margins = flight_margins(cfg, result)
    for key, value in margins.items():
        where = "rail exit" if "rail_exit" in key else "burnout"
        if value is not None and value < MARGIN_LOW_CAL:
            print(f"rocketfmu: warning: {cfg.name}: static margin {value:.2f} calibers at {where} is below "
                  f"{MARGIN_LOW_CAL:g}: the rocket may be unstable (move the CG forward or enlarge the fins)",
                  file=sys.stderr)
        elif value is not None and value > MARGIN_HIGH_CAL:
            print(f"rocketfmu: warning: {cfg.name}: static margin {value:.2f} calibers at {where} is above "
                  f"{MARGIN_HIGH_CAL:g}: overstable, it will weathercock strongly into the wind", file=sys.stderr)
    if not s.lifted_off:
        print(f"rocketfmu: warning: {cfg.name} stays on the pad: its thrust never exceeds its weight along the rail",
              file=sys.stderr)
    if args.json:
        print(json.dumps(summary_dict(cfg, result)))
        return 0
    print(f"{cfg.name}: {settings.frame}/{settings.method}, launch angle {s.launch_angle_deg:.2f} deg, "
          f"heading {cfg.heading_deg:g} deg")
    print(f"  atmosphere      {model.atmosphere.description if model.atmosphere is not None else 'US 1976 standard'}")
    print(f"  wind            {wind_text(cfg)}")
    print(f"  drag            {drag_model_text(cfg)}")
    print(f"  attitude        {attitude_source(cfg).removeprefix(cfg.name + ': ')}")
    for i, st in enumerate(model.stages, start=1):
        print(f"  stage {i} motor   {st.thrust.total_impulse_ns:10.1f} N s over {st.thrust.burn_time_s:.3f} s")
    if s.apogee_time_s is not None:
        print(f"  apogee          {s.apogee_m:10.2f} m AGL at {s.apogee_time_s:.3f} s")
    brake_line = airbrake_text(cfg, result)
    if brake_line is not None:
        print(f"  air brakes      {brake_line}")
    if s.drogue_time_s is not None:
        print(f"  drogue          {s.drogue_time_s:10.3f} s, descent {s.descent_rate_drogue_m_s:.2f} m/s")
    if s.main_time_s is not None:
        print(f"  main            {s.main_time_s:10.3f} s, descent {s.descent_rate_main_m_s:.2f} m/s")
    if s.landing_time_s is not None:
        chutes = "" if recovery is not None else " (ballistic: no parachutes)"
        print(f"  landing         {s.landing_radius_m:10.2f} m from the pad at {s.landing_time_s:.3f} s, "
              f"{s.landing_speed_m_s:.2f} m/s{chutes}")
        bearing = f" (bearing {s.landing_bearing_deg:.1f} deg)" if s.landing_radius_m >= 0.5 else ""
        print(f"                  {s.landing_east_m:.1f} m east, {s.landing_north_m:.1f} m north{bearing}")
        d = landing_geodetic(cfg, s)
        if d:
            from ..environment.geodesy import format_lat_lon
            print(f"                  {format_lat_lon(d['landing_latitude_deg'], d['landing_longitude_deg'])}")
    print(f"  max speed       {s.max_speed_m_s:10.2f} m/s (Mach {s.max_mach:.3f})")
    chute_note = " (before the first parachute opens)" if s.max_deployment_acceleration_m_s2 is not None else ""
    print(f"  max accel.      {s.max_acceleration_m_s2:10.2f} m/s2{chute_note}")
    if s.max_deployment_acceleration_m_s2 is not None and s.max_deployment_acceleration_m_s2 > s.max_acceleration_m_s2:
        print(f"  opening shock   {s.max_deployment_acceleration_m_s2:10.2f} m/s2 (a parachute opening at once)")
    print(f"  max q           {s.max_dynamic_pressure_pa:10.1f} Pa")
    if s.rail_exit_speed_m_s is not None:
        print(f"  rail exit       {s.rail_exit_speed_m_s:10.2f} m/s at {s.rail_exit_time_s:.3f} s "
              f"({cfg.rail_length_m:g} m rail)")
    if s.hold_end_time_s is not None and s.rail_exit_time_s is not None and s.hold_end_time_s > s.rail_exit_time_s:
        print(f"  hold end        {s.hold_end_speed_m_s:10.2f} m/s at {s.hold_end_time_s:.3f} s (the angle held "
              f"past the rail until Vcr, thesis eq. 2.4)")
    if s.max_angle_of_attack_deg is not None:
        print(f"  max AoA         {s.max_angle_of_attack_deg:10.2f} deg at {s.max_angle_of_attack_time_s:.3f} s, "
              f"{s.max_angle_of_attack_altitude_m:.1f} m AGL (rail exit to apogee, airspeed >= 20 m/s)")
    if margins:
        parts = [f"{v:.2f} cal at {'rail exit' if 'rail_exit' in k else 'burnout'}" for k, v in margins.items()
                 if v is not None]
        print(f"  static margin   {', '.join(parts)}")
    for what, path in outputs:
        print(f"  {what}: {path}")
    return 0
