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


@dataclass
class ControllerParameters:
    """AirbrakeController FMU parameters (fmu.variables.CONTROLLER_PARAMETERS; SI).  Sentinels take
    the rocket file's [airbrakes] values: target_apogee and sampling_rate <= 0; max_rate,
    sensor_noise, sensor_delay and seed < 0; deploy_after_burnout None.  max_rate 0: unlimited."""

    preset: str = "enterprise"
    rocket_file: str = ""
    target_apogee: float = -1.0  # m AGL
    sampling_rate: float = -1.0  # Hz
    max_rate: float = -1.0  # 1/s
    sensor_noise: float = -1.0  # m
    sensor_delay: float = -1.0  # s
    seed: int = -1
    deploy_after_burnout: bool | None = None


#: The Controller FMU's modes (its output mode).
MODE_SCHEDULE, MODE_TARGET = 1, 2


def controller_settings(params: ControllerParameters, cfg):
    """(AirbrakeSettings, mode) of the parameters over the rocket configuration's [airbrakes]
    (flight.airbrakes.airbrake_settings); every problem collected into one ConfigError."""
    from ..flight.airbrakes import AirbrakeSettings, airbrake_settings

    base = airbrake_settings(cfg)
    if base is None:
        raise ConfigError(f"rocket {cfg.name!r} has no [airbrakes] table (no brakes to control): set rocket_file "
                          "to a rocket file with one", "AirbrakeController parameters")
    problems = []
    for name in ("target_apogee", "sampling_rate", "max_rate", "sensor_noise", "sensor_delay"):
        if not _finite(getattr(params, name)):
            problems.append(f"{name} = {getattr(params, name)!r} must be a finite number")
    seed = params.seed
    if isinstance(seed, bool) or not isinstance(seed, int):
        problems.append(f"seed = {seed!r} must be an integer (>= 0; < 0: the rocket file's)")
    if problems:
        raise ConfigError(problems, "AirbrakeController parameters")
    changes = {}
    if params.target_apogee > 0:
        changes.update(target_apogee_m=float(params.target_apogee), schedule=())
    if params.sampling_rate > 0:
        changes["sampling_rate_hz"] = float(params.sampling_rate)
    if params.max_rate >= 0:
        changes["max_rate_per_s"] = float(params.max_rate) if params.max_rate > 0 else None
    if params.deploy_after_burnout is not None:
        changes["deploy_after_burnout"] = bool(params.deploy_after_burnout)
    target = changes.get("target_apogee_m", base.target_apogee_m)
    for name, field_ in (("sensor_noise", "sensor_noise_m"), ("sensor_delay", "sensor_delay_s")):
        v = getattr(params, name)
        if v >= 0:
            if target is None and v > 0:
                problems.append(f"{name} = {v!r} applies to the built-in controller only: rocket {cfg.name!r} flies "
                                "a schedule (set target_apogee > 0 to fly the built-in controller)")
            changes[field_] = float(v)
    if seed >= 0:
        changes["seed"] = int(seed)
    if problems:
        raise ConfigError(problems, "AirbrakeController parameters")
    settings = replace(base, **changes)
    if settings.target_apogee_m is not None and settings.seed is None and settings.sensor_noise_m > 0:
        import random

        # A fresh seed, drawn once per initialization: the instance is then deterministic, so a
        # restored FMU state replays the same noise.
        settings = replace(settings, seed=random.SystemRandom().randrange(2**31))
    p = settings.problems()
    if p:
        raise ConfigError(p, "AirbrakeController parameters")
    return settings, MODE_TARGET if settings.target_apogee_m is not None else MODE_SCHEDULE


class AirbrakeControllerModel:
    """The Controller FMU's model instance: flight.airbrakes' controller of the rocket file's
    [airbrakes] (ScheduleController, or ApogeeController with a target; airbrake_controller),
    sampled at communication points.

    do_step(t, altitude, vertical_velocity): the controller samples every sampling instant
    t_k <= t (within TIME_TOLERANCE) with the inputs at t, exactly as simulate calls
    SampledAirbrakeController.sample at the end of a step that ends on t_k; the level then holds
    for the communication step.  A communication point within the tolerance of an instant is that
    instant (a host's accumulated n * h is not exactly k / rate).  With a communication step that
    divides the sampling period every instant is a communication point and the controller sees what
    the in-process one sees; a coarser step samples each instant late, with the inputs at t (with
    noise, two instants sampled at one t give a velocity of pure noise: keep the step a divisor).
    Apogee: the first sample with the vertical velocity < 0 after a positive one (simulate's
    controller retracts at the apogee event itself, up to a communication step earlier).
    """

    #: s, relative to max(1, |t|): a communication point this close to a sampling instant is that instant.
    TIME_TOLERANCE = 1e-9

    def __init__(self, params: ControllerParameters, presets_dir: str | Path | None = None, search=None):
        from ..flight.airbrakes import airbrake_controller

        self.params = params
        rp = RocketParameters(preset=params.preset, rocket_file=params.rocket_file)
        try:
            self.config, stepper = build_rocket(rp, presets_dir, search)
        except ConfigError as exc:
            raise ConfigError(exc.problems, "AirbrakeController parameters") from None
        self.model = stepper.model
        self.settings, self.mode = controller_settings(params, self.config)
        self._make = lambda: airbrake_controller(self.settings, self.model)
        self.warnings: list[str] = []
        self.reset()

    def reset(self) -> None:
        self.controller = self._make()
        self._calls: list[tuple[float, float, float]] = []  # every sample taken (get_state)

    @property
    def level(self) -> float:
        """The level in force (1: 0 closed .. 1 open)."""
        return self.controller.level

    @property
    def target(self) -> float:
        """The target apogee flown (m AGL), -1 with a schedule."""
        return self.settings.target_apogee_m if self.mode == MODE_TARGET else -1.0

    @property
    def predicted_apogee(self) -> float:
        """The apogee predicted with the brakes closed at the last sample (m AGL), -1 before one."""
        p = getattr(self.controller, "predictions", None)
        return float(p[-1][4]) if p else -1.0

    @property
    def retracted(self) -> bool:
        return self.controller.retracted

    def sample_time(self, t: float) -> float:
        """t (s) snapped to the sampling instant k / rate within TIME_TOLERANCE * max(1, |t|)."""
        rate = self.settings.sampling_rate_hz
        k = round(t * rate)
        tk = k / rate
        return tk if abs(t - tk) <= self.TIME_TOLERANCE * max(1.0, abs(t)) else t

    def do_step(self, t: float, altitude: float, vertical_velocity: float) -> None:
        """Sample at the communication point t (s) with the inputs there (m AGL, m/s, + up); the
        controller's warnings (a target out of reach) are kept in ``warnings`` for the host."""
        if not (math.isfinite(altitude) and math.isfinite(vertical_velocity)):
            raise ConfigError(f"inputs altitude = {altitude!r} m, vertical_velocity = {vertical_velocity!r} m/s: need "
                              "finite numbers")
        import warnings

        call = (self.sample_time(t), float(altitude), float(vertical_velocity))
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            self.controller.sample(*call, ())
        self._calls.append(call)
        self.warnings.extend(str(w.message) for w in caught)

    def outputs(self) -> tuple:
        """(airbrake_level, predicted_apogee, target, mode, retracted): CONTROLLER_OUTPUTS' order."""
        return (self.level, self.predicted_apogee, self.target, self.mode, self.retracted)

    def get_state(self) -> tuple:
        """The controller's state as the samples it took: ((t s, altitude m, vertical velocity m/s),
        ...).  The controller is deterministic (its noise from a fixed seed: one is drawn at
        initialization when the file has none), so replaying them rebuilds it whatever its internals
        (its predictor may hold compiled objects that cannot be copied)."""
        return tuple(self._calls)

    def set_state(self, saved: tuple) -> None:
        """Rebuild the controller of a saved state: a fresh one replaying its samples (or only the
        samples past the current ones when the saved state continues them), warnings silenced (they
        were given the first time).  Costs one sample's time per sample replayed."""
        import warnings

        saved = tuple(saved)
        n = len(self._calls)
        if len(saved) >= n and saved[:n] == tuple(self._calls):
            todo = saved[n:]
        else:
            self.reset()
            todo = saved
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            for t, altitude, vertical_velocity in todo:
                self.controller.sample(t, altitude, vertical_velocity, ())
        self._calls = list(saved)

__all__ = ["RocketParameters", "RocketModel", "RocketOutputs", "RecoveryModel", "ControllerParameters",
           "AirbrakeControllerModel", "controller_settings", "MODE_SCHEDULE", "MODE_TARGET", "build_rocket",
           "find_file", "search_places", "Phase"]
