"""The package's side of the FMUs: parameters in, steps, outputs out (standard library only).

The pythonfmu entry scripts in ``fmu_build/`` only register variables (FMI names) and hand
their calls to these classes, so the FMUs and the library run the same code.  Names here are
snake_case; the FMI variable names are the same strings.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import NamedTuple

from ..core.errors import ConfigError, RocketfmuError
from ..core.stepper import FlightStepper, Inputs, Phase
from ..flight.recovery import RecoverySettings, RecoveryState, deployed_cd_area, update
from ..rocket import DragConfig, build_model, load_preset, load_rocket, preset_names

FRAME_CODES = {1: "xy", 2: "pp"}
METHOD_CODES = {1: "euler", 2: "rk4", 3: "rk45"}
#: Sentinel of the launch parameters: "use the rocket file's own value".
USE_ROCKET = -1.0
_DEG = 180.0 / math.pi
SITE_USE_ROCKET = -1000.0


@dataclass
class RocketParameters:
    """RocketFMU parameters (SI, angles in degrees).  Sentinels: launch_angle and rail_length
    < 0 and site_elevation <= -1000 take the rocket file's values."""

    preset: str = "enterprise"
    rocket_file: str = ""
    frame: int = 2
    method: int = 2
    dt: float = 0.01
    rtol: float = 1e-6
    launch_angle: float = USE_ROCKET
    rail_length: float = USE_ROCKET
    site_elevation: float = SITE_USE_ROCKET
    deflection: bool = False
    thrust_scale: float = 1.0
    cd_scale: float = 1.0
    cd_constant: float = 0.0  # FMI name cd_constant: 'cd' is the output
    dry_mass_scale: float = 1.0
    #: The launch site and day; sentinels take the rocket file's: heading < 0, latitude or
    #: longitude <= -1000, launch_time and atmosphere_file empty.
    heading: float = USE_ROCKET
    latitude: float = SITE_USE_ROCKET
    longitude: float = SITE_USE_ROCKET
    launch_time: str = ""
    atmosphere_file: str = ""
    #: False flies the point mass even when the rocket has attitude data (FMU parameter attitude).
    attitude: bool = True


def _finite(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def find_file(name: str, value: str, search=None) -> tuple[Path | None, str | None]:
    """(path, None) of the file a path parameter names, or (None, the problem: every place looked in).

    search: (label, folder) pairs a relative path is tried against, in order (default: the
    working directory alone).  An absolute path is taken as it is.
    """
    p = Path(value)
    if p.is_absolute():
        return (p, None) if p.is_file() else (None, f"{name} = {value!r}: no such file")
    places = list(search) if search is not None else [("the working directory", Path.cwd())]
    tried = []
    for label, folder in places:
        cand = Path(folder) / p
        if cand.is_file():
            return cand, None
        tried.append(f"{cand} ({label})")
    return None, f"{name} = {value!r}: no such file; looked for it as " + ", ".join(tried)


def search_places(resources: str | None) -> list[tuple[str, Path]]:
    """Where the FMU looks for a relative rocket_file or atmosphere_file: the host process's
    working directory first (where a user's relative path means something), then the FMU's
    unpacked resources (files packed into it)."""
    places = [("the working directory", Path.cwd())]
    if resources:
        places.append(("the FMU's resources", Path(resources)))
    return places


def build_rocket(params: RocketParameters, presets_dir: str | Path | None = None, search=None):
    """(config, stepper) for the parameters; every problem collected into one ConfigError.

    presets_dir: the presets folder to read (the FMU passes the copy in its own resources: in a
    host process the rocketfmu package may have been imported from another FMU's unpacked,
    and since deleted, folder).  search: where relative rocket_file / atmosphere_file paths
    are looked for (see find_file, search_places; default the working directory).
    """
    problems = []
    if params.frame not in FRAME_CODES:
        problems.append(f"frame = {params.frame!r} is not allowed: 1 = xy, 2 = pp")
    if params.method not in METHOD_CODES:
        problems.append(f"method = {params.method!r} is not allowed: 1 = euler, 2 = rk4, 3 = rk45")
    for name in ("dt", "rtol"):
        v = getattr(params, name)
        if not (_finite(v) and v > 0):
            problems.append(f"{name} = {v!r} must be > 0")
    if _finite(params.rtol) and params.rtol >= 1:
        problems.append(f"rtol = {params.rtol!r} must be < 1")
    for name in ("thrust_scale", "cd_scale", "dry_mass_scale", "cd_constant"):
        v = getattr(params, name)
        if not (_finite(v) and v >= 0):
            problems.append(f"{name} = {v!r} must be a finite number >= 0")
    for name in ("cd_scale", "dry_mass_scale"):
        v = getattr(params, name)
        if _finite(v) and v == 0:
            problems.append(f"{name} = 0 must be > 0")
    if not (_finite(params.launch_angle) and (params.launch_angle == USE_ROCKET or 0 <= params.launch_angle <= 90)):
        problems.append(f"launch_angle = {params.launch_angle!r} deg must be between 0 and 90 (or -1: the rocket's)")
    if not (_finite(params.rail_length) and (params.rail_length == USE_ROCKET or params.rail_length >= 0)):
        problems.append(f"rail_length = {params.rail_length!r} m must be >= 0 (or -1: the rocket's)")
    if not (_finite(params.heading) and (params.heading == USE_ROCKET or 0 <= params.heading <= 360)):
        problems.append(f"heading = {params.heading!r} deg must be between 0 and 360 (or -1: the rocket's)")
    for name, lim in (("latitude", 90.0), ("longitude", 360.0)):
        v = getattr(params, name)
        if not (_finite(v) and (v <= SITE_USE_ROCKET or -180.0 <= v <= lim and (name != "latitude" or v >= -90))):
            problems.append(f"{name} = {v!r} deg is out of range (or -1000: the rocket's)")
    atmosphere_file = rocket_file = None
    if params.atmosphere_file:
        atmosphere_file, problem = find_file("atmosphere_file", params.atmosphere_file, search)
        if problem:
            problems.append(problem)
    cfg = None
    try:
        if params.rocket_file:
            rocket_file, problem = find_file("rocket_file", params.rocket_file, search)
            if problem:
                raise ConfigError(problem)
            cfg = load_rocket(rocket_file)
        else:
            folder = Path(presets_dir) if presets_dir is not None and Path(presets_dir).is_dir() else None
            names = sorted(p.stem for p in folder.glob("*.toml")) if folder else preset_names()
            name = {n.casefold(): n for n in names}.get(str(params.preset).strip().casefold())
            if name is None:
                raise ConfigError(f"preset = {params.preset!r} is unknown; allowed: {', '.join(names)}")
            cfg = load_rocket(folder / f"{name}.toml") if folder else load_preset(name)
    except RocketfmuError as exc:
        problems.append(str(exc))
    if problems:
        raise ConfigError(problems, "RocketFMU parameters")
    changes = dict(deflection=params.deflection, thrust_scale=cfg.thrust_scale * params.thrust_scale,
                   dry_mass_scale=cfg.dry_mass_scale * params.dry_mass_scale,
                   drag=replace(cfg.drag, scale=cfg.drag.scale * params.cd_scale))
    if params.cd_constant > 0:
        changes["drag"] = DragConfig("constant", cd=params.cd_constant, scale=params.cd_scale)
        cfg = replace(cfg, drag_power_on=None)  # one constant Cd for the whole flight
    if not params.attitude:
        changes["attitude"] = False
    if params.launch_angle != USE_ROCKET:
        changes["angle_deg"] = float(params.launch_angle)
    if params.rail_length != USE_ROCKET:
        changes["rail_length_m"] = float(params.rail_length)
    if params.site_elevation > SITE_USE_ROCKET:
        changes["site_elevation_m"] = float(params.site_elevation)
    if params.heading != USE_ROCKET:
        changes["heading_deg"] = float(params.heading)
    if params.latitude > SITE_USE_ROCKET:
        changes["latitude_deg"] = float(params.latitude)
    if params.longitude > SITE_USE_ROCKET:
        changes["longitude_deg"] = float(params.longitude)
    try:
        if params.launch_time:
            from ..environment import format_time, parse_time

            changes["launch_time"] = format_time(parse_time(params.launch_time, "launch_time"))
        if atmosphere_file is not None:
            changes["atmosphere_file"] = atmosphere_file
        cfg = cfg.with_environment(**changes)
        model = build_model(cfg)
    except RocketfmuError as exc:
        raise ConfigError(str(exc), "RocketFMU parameters") from None
    method = METHOD_CODES[params.method]
    stepper = FlightStepper(model, FRAME_CODES[params.frame], method, params.dt, rtol=params.rtol,
                            atol=params.rtol)
    return cfg, stepper


class RocketOutputs(NamedTuple):
    """RocketFMU outputs (SI; flight_angle in degrees); a NamedTuple, made every step.

    x, vx: along the launch heading (downrange); east, north, v_east, v_north, v_up: the pad's
    east-north-up axes; specific_force: what an axial accelerometer reads (core.stepper.Outputs).
    Once landed every velocity and acceleration is 0 (at rest); landing_speed keeps the
    ground-relative speed at impact (m/s, -1 before).  pressure (Pa) and temperature (K): the static
    air at the rocket, what a barometer reads (core.model.air_at).  angle_of_attack, pitch, yaw: the
    axis (deg; core.stepper.Outputs).
    """

    x: float = 0.0
    altitude: float = 0.0
    vx: float = 0.0
    vy: float = 0.0
    speed: float = 0.0
    flight_angle: float = 0.0
    acceleration: float = 0.0
    mass: float = 0.0
    thrust: float = 0.0
    cd: float = 0.0
    mach: float = 0.0
    dynamic_pressure: float = 0.0
    stage: int = 1
    phase: int = 0
    landed: bool = False
    apogee: float = 0.0
    apogee_time: float = -1.0
    landing_time: float = -1.0
    east: float = 0.0
    north: float = 0.0
    # Appended after the first release's outputs, so their value references stay put.
    v_east: float = 0.0
    v_north: float = 0.0
    v_up: float = 0.0
    specific_force: float = 0.0
    landing_speed: float = -1.0
    # The static air at the rocket (core.model.air_at), appended likewise.
    pressure: float = 0.0  # Pa
    temperature: float = 0.0  # K
    # The axis (fmu.variables.ROCKET_ATTITUDE_OUTPUTS), deg, appended likewise.
    angle_of_attack: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0


class RocketModel:
    """The RocketFMU's model instance: configure once, then step; state save/restore is free.

    All flight state lives in one immutable FlightState, so get/set FMU state stores that
    object (with the inputs in force), and reset returns to the initial one.
    """

    def __init__(self, params: RocketParameters, presets_dir: str | Path | None = None, start_time_s: float = 0.0,
                 search=None):
        """start_time_s: the host's time at ignition (FMI startTime); event-time outputs are in host time.
        search: where relative file parameters are looked for (build_rocket)."""
        self.params = params
        self.start_time_s = start_time_s
        self.config, self.stepper = build_rocket(params, presets_dir, search)
        self.reset()

    def reset(self) -> None:
        self.state, events = self.stepper.start()
        self.apogee_time = -1.0
        self.landing_time = -1.0
        self.landing_speed = -1.0
        self.inputs = Inputs()

    def do_step(self, t_end: float, wind_speed: float, chute_cd_area: float, wind_east: float = 0.0,
                wind_north: float = 0.0, airbrake_level: float = 0.0) -> None:
        """Advance to t_end (s) with internal steps of at most dt; frozen once landed.  Winds in m/s
        (wind_speed along the launch heading, wind_east/wind_north towards east/north), chute_cd_area m2,
        airbrake_level the air brakes' deployment level (1: 0 closed .. 1 open, the drag of the rocket's
        [airbrakes] table, core.stepper.Inputs.airbrake_level), all held from the step's start to t_end."""
        i = self.inputs
        if (wind_speed != i.wind_speed_m_s or chute_cd_area != i.chute_cd_area_m2 or wind_east != i.wind_east_m_s
                or wind_north != i.wind_north_m_s or airbrake_level != i.airbrake_level):
            if not (math.isfinite(wind_speed) and math.isfinite(chute_cd_area) and chute_cd_area >= 0
                    and math.isfinite(wind_east) and math.isfinite(wind_north)):
                raise ConfigError(f"inputs wind_speed = {wind_speed!r} m/s, wind_east = {wind_east!r} m/s, "
                                  f"wind_north = {wind_north!r} m/s, chute_cd_area = {chute_cd_area!r} m2: "
                                  "need finite numbers, chute_cd_area >= 0")
            if not (math.isfinite(airbrake_level) and 0.0 <= airbrake_level <= 1.0):
                raise ConfigError(f"input airbrake_level = {airbrake_level!r} must be between 0 (closed) and 1 (open)")
            if airbrake_level > 0.0 and self.stepper.model.airbrakes is None:
                # Flown without a drag table the level would be silently ignored.
                raise ConfigError(f"input airbrake_level = {airbrake_level!r} refused: rocket {self.config.name!r} "
                                  "has no [airbrakes] table (no drag to fly it with); keep it 0")
            self.inputs = Inputs(wind_speed, chute_cd_area, wind_east, wind_north, float(airbrake_level))
        if self.state.landed:
            return
        self.state, events = self.stepper.advance(self.state, t_end, self.inputs)
        for e in events:
            if e.kind.value == "apogee":
                self.apogee_time = e.time_s + self.start_time_s
            elif e.kind.value == "landing":
                self.landing_time = e.time_s + self.start_time_s
                self.landing_speed = e.speed_m_s  # the state's velocity at impact (outputs are then 0)

    def outputs(self) -> RocketOutputs:
        o = self.stepper.outputs(self.state, self.inputs)
        # tuple.__new__: made once per communication step, the NamedTuple constructor is slower
        return tuple.__new__(RocketOutputs, (o[1], o[2], o[3], o[4], o[5], o[6] * _DEG, o[12], o[7], o[8], o[9],
                                             o[10], o[11], o[13], int(o[14]), self.state.landed,
                                             self.state.max_altitude_m, self.apogee_time, self.landing_time,
                                             o[17], o[18], o[19], o[20], o[21], o[22], self.landing_speed,
                                             o[23], o[24], o[25] * _DEG, o[26] * _DEG, o[27] * _DEG))

    def get_state(self):
        return (self.state, self.inputs, self.apogee_time, self.landing_time, self.landing_speed)

    def set_state(self, saved) -> None:
        self.state, self.inputs, self.apogee_time, self.landing_time, self.landing_speed = saved


class RecoveryModel:
    """The Recovery FMU's model instance (see rocketfmu.flight.recovery)."""

    def __init__(self, settings: RecoverySettings):
        self.settings = settings.validated()
        self.reset()

    def reset(self) -> None:
        self.state = RecoveryState()

    def do_step(self, current_time: float, altitude: float, vertical_velocity: float) -> None:
        """Take the inputs at the step's start (current_time, s) and decide what is open from
        then on: the deployment is stamped with current_time."""
        self.state = update(self.settings, self.state, current_time, altitude, vertical_velocity)

    @property
    def cd_area(self) -> float:
        return deployed_cd_area(self.settings, self.state)

    def get_state(self):
        return self.state

    def set_state(self, saved) -> None:
        self.state = saved


__all__ = ["RocketParameters", "RocketModel", "RocketOutputs", "RecoveryModel", "build_rocket", "find_file",
           "search_places", "Phase"]
