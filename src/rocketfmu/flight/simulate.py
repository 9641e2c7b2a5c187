"""simulate(): fly a model launch to landing and return an immutable result.

The stepping happens in the pure core (:mod:`rocketfmu.core.stepper`); this module
only drives it and packs the states it returns into numpy arrays.  No physics here:
thrust, Cd, Mach, dynamic pressure and acceleration are the values the equations of
motion computed at each state.
"""

from __future__ import annotations

import math
from array import array
from dataclasses import dataclass, field, replace

import numpy as np

from ..core.errors import ConfigError
from ..core.model import FlightModel
from ..core.stepper import ROW_FIELDS, EventKind, FlightEvent, FlightState, FlightStepper, Inputs, Phase


#: The one default every command uses (simulate, compare, validate, calibrate, sweep,
#: montecarlo) unless the rocket file's [simulation] or an option says otherwise: adaptive
#: rk45 at rtol 1e-6 with steps of at most 0.05 s (dense enough to plot and compare; every
#: event, parachutes included, is located exactly whatever the step), and 0.01 s steps for
#: the fixed-step methods.
DEFAULT_METHOD = "rk45"
DEFAULT_RTOL = 1e-6
DEFAULT_MAX_STEP_S = 0.05
DEFAULT_FIXED_STEP_S = 0.01
DEFAULTS_TEXT = (f"default: the rocket file's [simulation], else {DEFAULT_METHOD} at rtol {DEFAULT_RTOL:g} with "
                 f"steps of at most {DEFAULT_MAX_STEP_S:g} s; euler/rk4 step {DEFAULT_FIXED_STEP_S:g} s")


def default_step_s(method: str) -> float:
    """The default step of a method, s: rk45's largest step or the fixed step."""
    return DEFAULT_MAX_STEP_S if method == "rk45" else DEFAULT_FIXED_STEP_S


@dataclass(frozen=True)
class Settings:
    """Integrator settings: frame 'xy'|'pp', method 'euler'|'rk4'|'rk45', dt_s (fixed step,
    or rk45's largest step; None = unbounded), rtol/atol (rk45), max_time_s (give up after)."""

    frame: str = "pp"
    method: str = DEFAULT_METHOD
    dt_s: float | None = DEFAULT_MAX_STEP_S
    rtol: float = DEFAULT_RTOL
    atol: float = 1e-6
    max_time_s: float = 3600.0


def settings_for(cfg, *, frame: str | None = None, method: str | None = None, dt_s: float | None = None,
                 rtol: float | None = None) -> Settings:
    """The Settings of a rocket configuration: options given here, else the file's
    [simulation] values, else the project defaults (DEFAULT_METHOD and its step)."""
    method = method or cfg.method or DEFAULT_METHOD
    if dt_s is None:
        dt_s = cfg.dt_s if cfg.dt_s is not None else default_step_s(method)
    return Settings(frame=frame or cfg.frame, method=method, dt_s=dt_s,
                    rtol=rtol if rtol is not None else (cfg.rtol if cfg.rtol is not None else DEFAULT_RTOL))


@dataclass(frozen=True)
class Summary:
    """Key figures of a flight (SI; angles in degrees).  None where the flight has no such event."""

    apogee_m: float
    apogee_time_s: float | None
    landing_distance_m: float | None
    landing_time_s: float | None
    max_speed_m_s: float
    max_mach: float
    #: The largest acceleration magnitude (m/s^2) before the first parachute opens: the boost's,
    #: as OpenRocket reports it.  A parachute's opening shock is max_deployment_acceleration_m_s2.
    max_acceleration_m_s2: float
    max_dynamic_pressure_pa: float
    #: Where the rocket's foot leaves the rail (has travelled rail_length_m): the safety
    #: criterion "speed off the rail", m/s and s.
    rail_exit_speed_m_s: float | None
    rail_exit_time_s: float | None
    launch_angle_deg: float
    lifted_off: bool
    landed: bool
    drogue_time_s: float | None = None
    main_time_s: float | None = None
    #: Vertical descent speeds (m/s, positive down) at the end of each phase: under the
    #: drogue just before the main opens (or at landing), under the main at landing.
    descent_rate_drogue_m_s: float | None = None
    descent_rate_main_m_s: float | None = None
    landing_speed_m_s: float | None = None  # ground-relative speed at impact, m/s
    #: Where it lands and where apogee is, m from the pad (east, north; cross-range is to the
    #: right of the launch azimuth).  landing_distance_m above is the downrange component.
    landing_east_m: float | None = None
    landing_north_m: float | None = None
    landing_cross_m: float | None = None
    apogee_east_m: float | None = None
    apogee_north_m: float | None = None
    #: The end of the thesis' critical-velocity hold (the flight angle released), m/s and s: at
    #: the rail exit, or later when Vcr (thesis eq. 2.4) is not yet reached there.
    hold_end_speed_m_s: float | None = None
    hold_end_time_s: float | None = None
    #: The largest acceleration magnitude (m/s^2) from the first parachute's opening on (the
    #: point mass's drag area opens at once, so this is the shock of an instant opening); None
    #: without parachutes.
    max_deployment_acceleration_m_s2: float | None = None
    #: The largest angle of attack (deg) from rail exit to apogee while the airspeed is at least
    #: AOA_MIN_AIRSPEED_M_S (below it, at apogee, the angle is large and means nothing), and where:
    #: time s, altitude m AGL.  None from simulate_summary of a point mass on the compiled kernel (its
    #: angle needs the wind along the trajectory); with attitude the kernel gives them too.
    max_angle_of_attack_deg: float | None = None
    max_angle_of_attack_time_s: float | None = None
    max_angle_of_attack_altitude_m: float | None = None

    @property
    def landing_radius_m(self) -> float | None:
        """Horizontal distance of the landing point from the pad, m."""
        if self.landing_east_m is None:
            return None
        return math.hypot(self.landing_east_m, self.landing_north_m)

    @property
    def landing_bearing_deg(self) -> float | None:
        """Bearing of the landing point from the pad, deg clockwise from north (0-360)."""
        if self.landing_east_m is None:
            return None
        return math.degrees(math.atan2(self.landing_east_m, self.landing_north_m)) % 360.0

    def as_dict(self) -> dict:
        return {**self.__dict__, "landing_radius_m": self.landing_radius_m,
                "landing_bearing_deg": self.landing_bearing_deg}


#: Time-series fields of a result, with their units (for CSV headers and the MCAP layout).
SERIES_UNITS = {
    "t": "s", "x": "m", "altitude": "m", "vx": "m/s", "vy": "m/s", "speed": "m/s",
    "flight_angle": "rad", "mass": "kg", "thrust": "N", "cd": "1", "mach": "1",
    "dynamic_pressure": "Pa", "acceleration": "m/s2", "stage": "1", "phase": "1", "specific_force": "m/s2",
    "cross": "m", "vcross": "m/s", "east": "m", "north": "m",
    "angle_of_attack": "rad", "pitch": "rad", "yaw": "rad",
    "airbrake_level": "1",
}

#: The airspeed (m/s) from which the summary's largest angle of attack counts (rocketpy's flights
#: are compared at the same bound: tests/data/rocketpy_6dof).
AOA_MIN_AIRSPEED_M_S = 20.0


@dataclass(frozen=True)
class SimulationResult:
    """A simulated flight: arrays (read-only numpy, SI units per SERIES_UNITS), events, summary.

    At a stage event (burnout, separation, ignition) two samples share the time: the
    state just before and just after, so thrust and mass show their jumps.
    """

    settings: Settings
    name: str
    t: np.ndarray
    x: np.ndarray
    altitude: np.ndarray
    vx: np.ndarray
    vy: np.ndarray
    speed: np.ndarray
    flight_angle: np.ndarray
    mass: np.ndarray
    thrust: np.ndarray
    cd: np.ndarray
    mach: np.ndarray
    dynamic_pressure: np.ndarray
    acceleration: np.ndarray
    stage: np.ndarray
    phase: np.ndarray
    #: What an axial accelerometer reads, m/s^2: (thrust - drag)/m along the flight direction
    #: (along the rail on it; against the velocity after apogee, the nose up under a parachute).
    #: Reads g0 at rest on the pad; altimeters that subtract 1 g (AltosUI) read this minus g0.
    specific_force: np.ndarray
    #: Cross-range position (m, to the right of the launch azimuth) and velocity (m/s), and the
    #: position east and north of the pad (m).  x and vx are downrange, along the azimuth.
    cross: np.ndarray
    vcross: np.ndarray
    east: np.ndarray
    north: np.ndarray
    #: The angle between the rocket's axis and the air-relative velocity (rad), and the axis'
    #: pitch (above the horizontal) and yaw (clockwise from north), rad.  With attitude
    #: (FlightModel.attitude) the axis is the state's; without, the point mass' thrust direction
    #: (core.model.path_angle_of_attack) in the model's and simulate's winds.  Under a parachute the
    #: axis is not modelled (angle of attack 0).
    angle_of_attack: np.ndarray
    pitch: np.ndarray
    yaw: np.ndarray
    #: The air brakes' deployment level in force at each row (0 closed .. 1 open; the level the
    #: step ending at the row flew with): the controller's samples (flight.airbrakes); 0 without.
    airbrake_level: np.ndarray
    events: tuple[FlightEvent, ...]
    summary: Summary
    model: FlightModel = field(repr=False, compare=False)

    def event(self, kind: EventKind | str) -> FlightEvent | None:
        """The first event of a kind, or None."""
        kind = EventKind(kind)
        return next((e for e in self.events if e.kind is kind), None)

    def series(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in SERIES_UNITS}


def simulate(model: FlightModel, settings: Settings = Settings(), name: str = "", *,
             recovery=None, wind_speed_m_s: float = 0.0, controller=None, wind_east_m_s: float = 0.0,
             wind_north_m_s: float = 0.0, airbrakes=None, airbrake_belief=None) -> SimulationResult:
    """Fly ``model`` from the pad to landing (or until settings.max_time_s).

    recovery: RecoverySettings (rocketfmu.flight.recovery) to fly the whole flight with parachutes,
    the same logic as the Recovery FMU, in-process.  wind_speed_m_s: constant horizontal
    wind along +x, m/s; wind_east_m_s / wind_north_m_s: a constant wind towards east / north,
    m/s (all add to the model's atmosphere wind).  controller: a flight.control.Controller (or a
    plain function ``f(outputs, events) -> Inputs | None``) that sets the inputs between steps;
    see Controller for what simulate asks of it.  It replaces recovery and wind.  airbrakes:
    flight.airbrakes.AirbrakeSettings to fly the air brakes' schedule or target apogee (the model must have
    FlightModel.airbrakes, their drag) beside the recovery logic or the controller
    (flight.airbrakes.CombinedController); the result's airbrake_level is the level flown.
    airbrake_belief: the FlightModel the built-in apogee controller's predictor believes (default
    model): a Monte Carlo of the brakes' Cd flies a scaled table against the nominal one.
    """
    if not settings.max_time_s > 0:
        raise ConfigError(f"max_time_s {settings.max_time_s!r} must be > 0")
    if controller is None and recovery is not None:
        from .recovery import RecoveryController
        controller = RecoveryController(recovery, wind_speed_m_s, wind_east_m_s, wind_north_m_s)
    elif controller is not None:
        from .control import as_controller
        controller = as_controller(controller)
    from .airbrakes import CombinedController, SampledAirbrakeController, airbrake_controller

    # The air brakes' controller (its log gives the result's airbrake_level): given as airbrakes
    # (a schedule or target_apogee_m: flight.airbrakes.airbrake_controller), or an air-brake
    # controller (ScheduleController, ApogeeController) given as the controller itself.
    brakes = controller if isinstance(controller, SampledAirbrakeController) else None
    if airbrakes is not None:
        if model.airbrakes is None:
            raise ConfigError("simulate: airbrakes given but the model has no air-brake drag table "
                              "(FlightModel.airbrakes, a rocket file's [airbrakes] drag_file): the level would change "
                              "nothing")
        brakes = airbrake_controller(airbrakes, model, wind_speed_m_s, wind_east_m_s, wind_north_m_s,
                                     predictor_model=airbrake_belief)
        controller = brakes if controller is None else CombinedController(
            controller, brakes, Inputs(wind_speed_m_s=wind_speed_m_s, wind_east_m_s=wind_east_m_s,
                                       wind_north_m_s=wind_north_m_s))
    stepper = FlightStepper(model, settings.frame, settings.method, settings.dt_s, settings.rtol, settings.atol)
    state, events = stepper.start()
    inputs = Inputs(wind_speed_m_s=wind_speed_m_s, wind_east_m_s=wind_east_m_s, wind_north_m_s=wind_north_m_s)
    # The trajectory, one row of stepper.ROW_FIELDS per state, packed as it is made.
    rows = array("d")
    extend = rows.extend
    forces_at = stepper.forces_at

    def record(s: FlightState, inp: Inputs) -> None:
        extend((s.t,) + s.y + (s.fr if s.fr is not None else forces_at(s, inp)) + s[2:8])

    record(state, inputs)
    step = stepper.step
    t_max = settings.max_time_s
    if controller is None:
        # The compiled kernel takes the runs of plain steps between events in one call each.
        plain = stepper.run_plain if stepper.accelerated else None
        while not state.landed and state.t < t_max:
            if plain is not None:
                n, state = plain(state, t_max, inputs, None, rows)
                if n:
                    continue
            state, ev = step(state, t_max, inputs)
            record(state, inputs)
            if ev:
                events.extend(ev)
        return _pack(stepper, rows, state, events, settings, name, inputs)
    if brakes is not None:
        inputs = controller.start(state.t)  # the air brakes' first sample, at the start
    next_time = controller.next_time
    watch = controller.watch_altitude_m
    # A controller that needs no Outputs gets sample(t, altitude, vertical velocity, events): the
    # state's cached derivative holds the vertical velocity (dz/dt, index 3 in both frames).
    sample = None if controller.needs_outputs else controller.sample
    # A controller whose inputs change only at events, at next_time() and at the watched altitude
    # (event_driven, as RecoveryController) sees the same states if the kernel takes the plain
    # steps between them in one run and hands it the run's last state.
    plain = stepper.run_plain if stepper.accelerated and controller.event_driven else None
    due_tol = controller.due_tolerance_s
    # A compiled air-brake controller is sampled by the kernel itself, between its steps: a run
    # ends on the other due times only (the same steps and samples as ending it on each instant).
    kb = controller.kernel_brakes() if plain is not None else None
    run_due = controller.next_time_besides_kernel if kb is not None else next_time
    while not state.landed and state.t < t_max:
        t_due = next_time()
        limit = t_max if t_due is None or t_due <= state.t else min(t_max, t_due)
        n = 0
        if plain is not None:
            # The run ends where the controller counts its due time as reached.
            if kb is not None:
                t_run = run_due()
                run_limit = t_max if t_run is None or t_run <= state.t else min(t_max, t_run)
                n, state = plain(state, run_limit, inputs, watch(), rows,
                                 t_stop=run_limit - due_tol if run_limit < t_max else run_limit, brakes=kb)
            else:
                n, state = plain(state, limit, inputs, watch(), rows,
                                 t_stop=limit - due_tol if limit < t_max else limit)
            ev = []
        if not n:
            state, ev = step(state, limit, inputs, watch())
            record(state, inputs)
        if ev:
            # The altitude trigger is the controller's business; its deployments are recorded.
            events.extend(e for e in ev if e.kind is not EventKind.ALTITUDE_TRIGGER)
        if sample is not None and state.k1 is not None:
            new_inputs = sample(state.t, state.y[3], state.k1[3], ev)
        else:
            new_inputs = controller(stepper.outputs(state, inputs), ev)
        deployed = controller.deployed()
        if deployed:
            for kind in deployed:
                events.append(stepper.event_at(kind, state))
        if new_inputs is not None and new_inputs is not inputs and new_inputs != inputs:
            inputs = new_inputs
    return _pack(stepper, rows, state, events, settings, name, inputs, brakes)


_PAD, _RAIL, _POWERED, _COAST, _DESCENT, _LANDED = (int(p) for p in (
    Phase.PAD, Phase.RAIL, Phase.POWERED, Phase.COAST, Phase.DESCENT, Phase.LANDED))


def _pack(stepper: FlightStepper, rows, last: FlightState, events, settings: Settings, name: str,
          inputs: Inputs = Inputs(), brakes=None) -> SimulationResult:
    """The result from the trajectory rows (an array.array('d') of stepper.row_fields rows); inputs:
    the last inputs (their winds give a point mass' angle of attack); brakes: the air brakes'
    ScheduleController (its log gives airbrake_level) or None."""
    nrow = len(stepper.row_fields)
    r = np.frombuffer(rows, dtype=float).reshape(-1, nrow)
    ns = 13 if stepper.attitude else 7
    ys, frs = r[:, 1:1 + ns], r[:, 1 + ns:nrow - 6]
    flags = r[:, nrow - 6:]
    if stepper.frame == "xy":
        vx, vy, vc = ys[:, 0].copy(), ys[:, 1].copy(), ys[:, 5].copy()
    else:
        vh = ys[:, 0] * np.cos(ys[:, 1])
        vx, vy, vc = vh * np.cos(ys[:, 5]), ys[:, 0] * np.sin(ys[:, 1]), vh * np.sin(ys[:, 5])
    speed = np.sqrt(vx * vx + vy * vy + vc * vc)
    # In the launch plane the angle may pass 90 deg (atan2(vy, vx)); out of it, above the horizontal.
    angle = np.where(speed > 0, np.arctan2(vy, np.where(vc != 0, np.hypot(vx, vc), vx)),
                     stepper.model.launch_angle_rad)
    heading = stepper.model.heading_rad
    sa, ca = math.sin(heading), math.cos(heading)
    x, cross = ys[:, 2], ys[:, 6]
    east = x * sa + cross * ca
    north = x * ca - cross * sa
    segs = stepper.model.segments
    seg = flags[:, 0].astype(np.int64)
    stage = np.array([sg.stage for sg in segs], dtype=np.int64)[seg]
    thrust = frs[:, 3]
    on_rail, moved, past, landed, lifted = (flags[:, k] != 0 for k in range(1, 6))
    # FlightStepper.phase, vectorized (np.where on int codes: np.select is slower for a short flight)
    flying = np.where(past, _DESCENT, np.where(thrust > 0.0, _POWERED, _COAST))
    phase = np.where(landed, np.where(lifted, _LANDED, _PAD),
                     np.where(on_rail, np.where(moved, _RAIL, _PAD), flying)).astype(np.int64)
    acc = np.sqrt(frs[:, 0] ** 2 + frs[:, 1] ** 2 + frs[:, 7] ** 2)
    specific = _axial_specific_force(stepper.model, ys[:, 3], frs[:, 0], frs[:, 1], frs[:, 7], vx, vy, vc, speed,
                                     on_rail, past)
    if stepper.attitude:
        alpha, airspeed = frs[:, 8].copy(), frs[:, 9]
        pitch, yaw = _axis_angles(heading, ys[:, 7], ys[:, 8], ys[:, 9])
    else:
        alpha, airspeed, pitch, yaw = _path_angles(stepper, ys[:, 3], vx, vy, vc, speed, on_rail, inputs)
    # Columns of the rows are copied out: each result array owns its memory.
    arrays = dict(t=r[:, 0].copy(), x=x.copy(), altitude=ys[:, 3].copy(), vx=vx, vy=vy,
                  speed=speed, flight_angle=angle, mass=ys[:, 4].copy(), thrust=thrust.copy(), cd=frs[:, 4].copy(),
                  mach=frs[:, 5].copy(), dynamic_pressure=frs[:, 6].copy(), acceleration=acc, stage=stage,
                  phase=phase, specific_force=specific, cross=cross.copy(),
                  vcross=vc, east=east, north=north, angle_of_attack=alpha, pitch=pitch, yaw=yaw)
    arrays["airbrake_level"] = _levels(r[:, 0], brakes)
    _warn_brakes_off_table(stepper.model, arrays, name)
    for a in arrays.values():
        a.setflags(write=False)
    events = tuple(events)
    summary = _summary(arrays, events, stepper, last, airspeed)
    return SimulationResult(settings=settings, name=name, events=events, summary=summary, model=stepper.model,
                            **arrays)


def _warn_brakes_off_table(model: FlightModel, arrays: dict, name: str) -> None:
    """One warning when the air brakes flew open (level > 0) at Mach numbers outside their drag
    table's, saying by how far: the table's Cd is held at its edge there (core.model._aero)."""
    table = model.airbrakes
    if table is None:
        return
    open_ = arrays["airbrake_level"] > 0.0
    if not open_.any():
        return
    mach = arrays["mach"][open_]
    lo, hi = float(mach.min()), float(mach.max())
    t_lo, t_hi = table.mach[0], table.mach[-1]
    if lo >= t_lo and hi <= t_hi:
        return
    from ..core.errors import warn

    past = [f"Mach {hi:.3f}, {hi - t_hi:.3f} above its last Mach {t_hi:g}"] if hi > t_hi else []
    if lo < t_lo:
        past.append(f"Mach {lo:.3f}, {t_lo - lo:.3f} below its first Mach {t_lo:g}")
    warn(f"{name or 'flight'}: the air brakes flew open at {' and '.join(past)} of their drag table: their Cd was "
         f"held at the table's edge there")


def _levels(t: np.ndarray, brakes) -> np.ndarray:
    """The air brakes' level in force at each row time (s): the level of the controller's last
    sample strictly before it (ScheduleController.levels_at, vectorized); zeros without brakes."""
    if brakes is None or not brakes.log:
        return np.zeros(len(t))
    log = np.asarray(brakes.log, dtype=float)
    i = np.searchsorted(log[:, 0], t, side="left")
    return np.where(i > 0, log[np.maximum(i - 1, 0), 1], 0.0)


def _axial_specific_force(model, altitude, ax, ay, ac, vx, vy, vc, speed, on_rail, past) -> np.ndarray:
    """Specific force (a - g) along the rocket's axis, m/s^2 (see SimulationResult.specific_force).

    The axis is the rail's on the rail, else the velocity's (reversed after apogee, the nose up
    under a parachute; the launch direction at zero speed)."""
    from ..core.atmosphere import G0_M_S2
    from ..core.model import EARTH_RADIUS_M

    if model.gravity == "constant":  # the law of core.model.gravity_m_s2, vectorized
        g = G0_M_S2
    else:
        r = EARTH_RADIUS_M / (EARTH_RADIUS_M + model.site_elevation_m + altitude)
        g = G0_M_S2 * (r * r)
    fy = ay + g  # a - g_vector, with g_vector = (0, -g)
    along_rail = ax * math.cos(model.launch_angle_rad) + fy * math.sin(model.launch_angle_rad)
    moving = speed > 0
    along_v = np.where(moving, (ax * vx + fy * vy + ac * vc) / np.where(moving, speed, 1.0), along_rail)
    return np.where(on_rail, along_rail, np.where(past, -along_v, along_v))


def _axis_angles(heading: float, nx, ny, nc):
    """(pitch, yaw) arrays of axes in the launch axes (core.model.axis_angles, vectorized), rad."""
    hor = np.hypot(nx, nc)
    pitch = np.arctan2(ny, hor)
    yaw = np.mod(heading + np.where(hor > 0, np.arctan2(nc, nx), 0.0), 2 * math.pi)
    return pitch, yaw


def _path_angles(stepper: FlightStepper, altitude, vx, vy, vc, speed, on_rail, inputs: Inputs):
    """(angle of attack, airspeed m/s, pitch, yaw) of a point mass along its rows: its axis the
    rail's on the rail, else its path's (the air's with thrust along the air), the air-relative
    velocity in the model's and these inputs' winds (core.model.path_angle_of_attack, vectorized)."""
    from ..core.model import make_params

    model = stepper.model
    p = make_params(model, model.segments[0], False, inputs.wind_speed_m_s, 0.0, inputs.wind_east_m_s,
                    inputs.wind_north_m_s)
    wx = np.full_like(altitude, p.wind_speed_m_s)
    wc = np.full_like(altitude, p.wind_cross_m_s)
    atm = model.plane_atmosphere
    if atm is not None:
        z0, inv_dz, last, _, _, wxt, wct, _ = atm
        sidx = (model.site_elevation_m + altitude - z0) * inv_dz
        grid = np.arange(len(wxt), dtype=float)
        inside = sidx < last  # above the table the table has no wind (core.model._aero)
        wx = wx + np.where(inside, np.interp(sidx, grid, wxt), 0.0)
        wc = wc + np.where(inside, np.interp(sidx, grid, wct), 0.0)
    vax, vac = vx - wx, vc - wc
    va = np.sqrt(vax * vax + vy * vy + vac * vac)
    c0, s0 = math.cos(model.launch_angle_rad), math.sin(model.launch_angle_rad)
    rail = on_rail | (speed <= 0)
    if model.thrust_along_air:
        base = np.where(va > 0, va, 1.0)
        nx, ny, nc = vax / base, vy / base, vac / base
        rail = rail | (va <= 0)
    else:
        base = np.where(speed > 0, speed, 1.0)
        nx, ny, nc = vx / base, vy / base, vc / base
    nx, ny, nc = np.where(rail, c0, nx), np.where(rail, s0, ny), np.where(rail, 0.0, nc)
    vd = nx * vax + ny * vy + nc * vac
    alpha = np.where(va > 0, np.arctan2(np.sqrt(np.maximum(0.0, va * va - vd * vd)), vd), 0.0)
    pitch, yaw = _axis_angles(model.heading_rad, nx, ny, nc)
    return alpha, va, pitch, yaw


def _max_aoa(a: dict, events, airspeed) -> tuple:
    """(deg, time s, altitude m) of the largest angle of attack from rail exit to apogee at airspeeds
    of at least AOA_MIN_AIRSPEED_M_S; Nones when no row qualifies."""
    rail = next((e for e in events if e.kind is EventKind.RAIL_EXIT), None)
    if rail is None:
        return None, None, None
    apo = next((e for e in events if e.kind is EventKind.APOGEE), None)
    t = a["t"]
    sel = (t >= rail.time_s) & (airspeed >= AOA_MIN_AIRSPEED_M_S)
    if apo is not None:
        sel &= t <= apo.time_s
    if not sel.any():
        return None, None, None
    idx = np.flatnonzero(sel)
    i = idx[int(np.argmax(a["angle_of_attack"][idx]))]
    return math.degrees(float(a["angle_of_attack"][i])), float(t[i]), float(a["altitude"][i])


def _summary(a: dict, events, stepper: FlightStepper, last: FlightState, airspeed=None) -> Summary:
    """The summary of a flight's arrays and events (its maxima from the arrays)."""
    acc, t = a["acceleration"], a["t"]
    opened = [e.time_s for e in events if e.kind is EventKind.DROGUE or e.kind is EventKind.MAIN]
    shock = None
    boost_max = float(acc.max())
    if opened:
        # The row at the opening instant still holds the state before it (the drag area changes
        # for the steps after): the boost's maximum is up to and including that row.
        before = t <= min(opened)
        boost_max = float(acc[before].max())
        shock = float(acc[~before].max()) if (~before).any() else None
    s = _summary_of(events, stepper.model.launch_angle_rad, last.lifted_off, last.landed, float(a["speed"].max()),
                    float(a["mach"].max()), float(a["dynamic_pressure"].max()), float(a["altitude"].max()),
                    boost_max, shock)
    if airspeed is None:
        return s
    deg, t_aoa, alt_aoa = _max_aoa(a, events, airspeed)
    return replace(s, max_angle_of_attack_deg=deg, max_angle_of_attack_time_s=t_aoa,
                   max_angle_of_attack_altitude_m=alt_aoa)


def _summary_of(events, launch_angle_rad: float, lifted_off: bool, landed: bool, max_speed: float, max_mach: float,
                max_q: float, max_altitude: float, boost_max: float, shock: float | None) -> Summary:
    """Summary from a flight's events and its trajectory's maxima (speed m/s, Mach, dynamic pressure
    Pa, altitude m AGL, acceleration m/s^2 up to the first opening and after it): one rule for the
    full flight (simulate) and the trajectory-free one (simulate_summary)."""
    def first(kind):
        return next((e for e in events if e.kind is kind), None)

    apo = first(EventKind.APOGEE)
    land = first(EventKind.LANDING)
    rail = first(EventKind.RAIL_EXIT)
    hold = first(EventKind.HOLD_END)
    drogue = first(EventKind.DROGUE)
    main = first(EventKind.MAIN)
    rate_drogue = rate_main = None
    if drogue is not None:
        end = main if main is not None and main.time_s >= drogue.time_s else land
        rate_drogue = -end.vy_m_s if end is not None else None
    if main is not None and land is not None:
        rate_main = -land.vy_m_s
    return Summary(
        apogee_m=float(apo.altitude_m) if apo else max_altitude,
        apogee_time_s=apo.time_s if apo else None,
        landing_distance_m=land.x_m if land else None,
        landing_time_s=land.time_s if land else None,
        max_speed_m_s=max_speed,
        max_mach=max_mach,
        max_acceleration_m_s2=boost_max,
        max_dynamic_pressure_pa=max_q,
        rail_exit_speed_m_s=rail.speed_m_s if rail else None,
        rail_exit_time_s=rail.time_s if rail else None,
        launch_angle_deg=math.degrees(launch_angle_rad),
        lifted_off=lifted_off,
        landed=landed and lifted_off,
        drogue_time_s=drogue.time_s if drogue else None,
        main_time_s=main.time_s if main else None,
        descent_rate_drogue_m_s=rate_drogue,
        descent_rate_main_m_s=rate_main,
        landing_speed_m_s=land.speed_m_s if land else None,
        landing_east_m=land.east_m if land else None,
        landing_north_m=land.north_m if land else None,
        landing_cross_m=land.cross_m if land else None,
        apogee_east_m=apo.east_m if apo else None,
        apogee_north_m=apo.north_m if apo else None,
        hold_end_speed_m_s=hold.speed_m_s if hold else None,
        hold_end_time_s=hold.time_s if hold else None,
        max_deployment_acceleration_m_s2=shock,
    )


_EVENT_KINDS = tuple(EventKind)  # the C stepper's event numbers (core/native/rkflight.h) in this order


@dataclass(frozen=True)
class Launch:
    """A flight's launch values that the kernel's whole-flight model takes per flight, as
    FlightModel holds them (rad, m, scale factors, m/s): one compiled model serves flights that
    differ only in these (a study's dispersed angle, heading, rail, Cd and thrust scales, wind)."""

    launch_angle_rad: float
    heading_rad: float
    rail_length_m: float
    cd_scale: float
    thrust_scale: float
    wind_along_m_s: float
    wind_east_m_s: float
    wind_north_m_s: float

    @classmethod
    def of(cls, model: FlightModel) -> "Launch":
        return cls(model.launch_angle_rad, model.heading_rad, model.rail_length_m, model.cd_scale, model.thrust_scale,
                   model.wind_along_m_s, model.wind_east_m_s, model.wind_north_m_s)


def simulate_summary(model: FlightModel, settings: Settings = Settings(), *, recovery=None,
                     wind_speed_m_s: float = 0.0, wind_east_m_s: float = 0.0, wind_north_m_s: float = 0.0,
                     launch: Launch | None = None, airbrakes=None, airbrake_belief=None) -> tuple[Summary, tuple]:
    """``simulate(...).summary`` and its events without the trajectory: the compiled kernel flies the
    whole flight, parachutes and attitude (FlightModel.attitude) included, in one call
    (core/native/rkflight.c rk_simulate, the same steps as simulate's; equal to its summary to
    rounding, tests/integration/test_simulate_summary.py), except the largest angle of attack and
    where it was (max_angle_of_attack_*: from the trajectory's arrays, None here).
    Without the compiled kernel, simulate() itself.  recovery: RecoverySettings or None; winds m/s
    as simulate's.  launch: the model with these launch values instead (FlightModel's fields, the
    rest unchanged; dataclasses.replace of the model flies the same).  airbrakes: AirbrakeSettings
    and airbrake_belief as simulate's (the whole-flight kernel has no air brakes: simulate() flies
    them, its kernel sampling the compiled controller).  Returns (summary, events)."""
    from ..core import accel

    kern = accel.flight_model(model) if accel.AVAILABLE and airbrakes is None else None
    if kern is None:
        if launch is not None:
            model = replace(model, launch_angle_rad=launch.launch_angle_rad, heading_rad=launch.heading_rad,
                            rail_length_m=launch.rail_length_m, cd_scale=launch.cd_scale,
                            thrust_scale=launch.thrust_scale, wind_along_m_s=launch.wind_along_m_s,
                            wind_east_m_s=launch.wind_east_m_s, wind_north_m_s=launch.wind_north_m_s)
        r = simulate(model, settings, recovery=recovery, wind_speed_m_s=wind_speed_m_s, wind_east_m_s=wind_east_m_s,
                     wind_north_m_s=wind_north_m_s, airbrakes=airbrakes, airbrake_belief=airbrake_belief)
        return r.summary, r.events
    if not settings.max_time_s > 0:
        raise ConfigError(f"max_time_s {settings.max_time_s!r} must be > 0")
    stepper = FlightStepper(model, settings.frame, settings.method, settings.dt_s, settings.rtol, settings.atol)
    la = launch or Launch.of(model)
    rec = None
    if recovery is not None:
        rs = recovery.validated()
        rec = (rs.drogue_cd_area_m2, rs.drogue_delay_s, rs.main_cd_area_m2, rs.main_altitude_m, rs.main_delay_s)
    raw, stats, (landed, lifted_off) = kern.simulate(
        accel.FRAME_IDS[stepper.frame], accel.METHOD_IDS[settings.method], settings.dt_s or 0.0, stepper.rtol,
        stepper.atol, la.launch_angle_rad, la.heading_rad, la.rail_length_m, la.cd_scale, la.thrust_scale, rec,
        wind_speed_m_s, wind_east_m_s, wind_north_m_s, settings.max_time_s, la.wind_along_m_s, la.wind_east_m_s,
        la.wind_north_m_s)
    events = tuple(FlightEvent(_EVENT_KINDS[k], t, stage, x, h, vx, vy, m, c, vc, east, north)
                   for k, stage, t, x, h, vx, vy, m, c, vc, east, north in raw)
    max_speed, max_mach, max_q, max_alt, acc_before, acc_after, n_after, _, aoa, aoa_t, aoa_h = stats
    opened = any(e.kind is EventKind.DROGUE or e.kind is EventKind.MAIN for e in events)
    shock = acc_after if opened and n_after else None
    s = _summary_of(events, la.launch_angle_rad, bool(lifted_off), bool(landed), max_speed, max_mach, max_q,
                    max_alt, acc_before, shock)
    if aoa > -math.inf:
        # With attitude the kernel takes the largest angle of attack as _max_aoa does from the rows (a point
        # mass' angle needs the trajectory's wind: None here, as documented on Summary).
        s = replace(s, max_angle_of_attack_deg=math.degrees(aoa), max_angle_of_attack_time_s=aoa_t,
                    max_angle_of_attack_altitude_m=aoa_h)
    return s, events


__all__ = ["Settings", "Summary", "SimulationResult", "simulate", "simulate_summary", "Launch", "settings_for", "SERIES_UNITS", "Phase",
           "DEFAULT_METHOD", "DEFAULT_RTOL", "DEFAULT_MAX_STEP_S", "DEFAULT_FIXED_STEP_S"]
