"""Air-brake control flown in-process (issue 24; docs/airbrakes.md): a schedule of the deployment
level (phase 1) or the built-in apogee-targeting controller (phase 2), sampled at the controller's
rate and limited by the actuator's rate.

The level is an input of the flight (core.stepper.Inputs.airbrake_level, 0 closed .. 1 open);
the rocket's FlightModel.airbrakes gives its drag.  SampledAirbrakeController holds the rules both
share (sampling, max rate, closed before burnout, retracted at apogee); ScheduleController follows a
schedule, ApogeeController predicts the apogee from barometric altitude and vertical velocity and
chooses the level that meets a target.  CombinedController flies either beside another controller
(the recovery logic), each setting its own inputs.  Standard library only.
"""

from __future__ import annotations

import math
import random
import struct
from bisect import bisect_left, bisect_right
from dataclasses import dataclass, replace

from ..core import accel
from ..core.atmosphere import density_and_sound_speed
from ..core.errors import ConfigError, warn
from ..core.model import gravity_m_s2
from ..core.stepper import EventKind, Inputs
from .control import Controller
from .recovery import DUE_TOLERANCE_S


@dataclass(frozen=True)
class AirbrakeSettings:
    """The controller part of a rocket file's [airbrakes] table.

    schedule: ((time from ignition s, level 0..1), ...), times strictly ascending; the level is
    linear between its points and held before the first and after the last.
    sampling_rate_hz: the controller samples at t = k / sampling_rate_hz (k = 0, 1, ...) and
    holds the level between samples, Hz.  max_rate_per_s: the actuator's largest change of level
    per second, 1/s (None: it follows the schedule at once).  deploy_after_burnout: the level is
    0 before the last motor's burnout.  From apogee on the level is 0 whatever the settings.

    target_apogee_m: instead of a schedule (one of the two, not both), the built-in controller's
    target apogee, m AGL (ApogeeController).  Its sensors: sensor_noise_m, the standard deviation
    of Gaussian noise on the barometric altitude, m (0: exact; > 0: the vertical velocity is then
    the noisy altitudes' difference over a sampling period); sensor_delay_s, how old the values it
    acts on are, s (the latest sample at least that old); seed, the noise's random seed (None: a
    fresh one each flight).
    """

    schedule: tuple[tuple[float, float], ...] = ()
    sampling_rate_hz: float = 10.0
    max_rate_per_s: float | None = None
    deploy_after_burnout: bool = True
    target_apogee_m: float | None = None
    sensor_noise_m: float = 0.0
    sensor_delay_s: float = 0.0
    seed: int | None = None

    def problems(self) -> list[str]:
        out = []

        def finite(v):
            return isinstance(v, (int, float)) and not isinstance(v, bool) and v == v and abs(v) != float("inf")

        if not (finite(self.sampling_rate_hz) and self.sampling_rate_hz > 0):
            out.append(f"sampling_rate_hz = {self.sampling_rate_hz!r} must be a finite number > 0")
        if self.max_rate_per_s is not None and not (finite(self.max_rate_per_s) and self.max_rate_per_s > 0):
            out.append(f"max_rate_per_s = {self.max_rate_per_s!r} must be a finite number > 0 (or None: unlimited)")
        if self.target_apogee_m is not None:
            if self.schedule:
                out.append("schedule and target_apogee_m both given: one controller only")
            if not (finite(self.target_apogee_m) and self.target_apogee_m > 0):
                out.append(f"target_apogee_m = {self.target_apogee_m!r} must be a finite number > 0 (m AGL)")
        elif not self.schedule:
            out.append("schedule is empty: give ((t_s, level), ...) or target_apogee_m")
        for key in ("sensor_noise_m", "sensor_delay_s"):
            v = getattr(self, key)
            if not (finite(v) and v >= 0):
                out.append(f"{key} = {v!r} must be a finite number >= 0")
        if self.seed is not None and (not isinstance(self.seed, int) or isinstance(self.seed, bool) or self.seed < 0):
            out.append(f"seed = {self.seed!r} must be an integer >= 0 (or None)")
        prev = None
        for i, pt in enumerate(self.schedule, start=1):
            if len(pt) != 2 or not all(finite(v) for v in pt):
                out.append(f"schedule point {i} = {pt!r} must be (t_s, level), two finite numbers")
                continue
            if not 0.0 <= pt[1] <= 1.0:
                out.append(f"schedule point {i}: level = {pt[1]!r} must be between 0 and 1")
            if prev is not None and not pt[0] > prev:
                out.append(f"schedule point {i}: t_s = {pt[0]!r} must be after {prev!r} (times ascending)")
            prev = pt[0]
        return out

    def validated(self) -> "AirbrakeSettings":
        p = self.problems()
        if p:
            raise ConfigError(p, "airbrakes")
        return self

    def level_at(self, t_s: float) -> float:
        """The schedule's level at time t_s (s from ignition): linear between its points, held
        past its ends."""
        sch = self.schedule
        if not sch:
            return 0.0
        if t_s <= sch[0][0]:
            return float(sch[0][1])
        if t_s >= sch[-1][0]:
            return float(sch[-1][1])
        i = bisect_right([p[0] for p in sch], t_s)
        (t0, l0), (t1, l1) = sch[i - 1], sch[i]
        return float(l0 + (l1 - l0) * (t_s - t0) / (t1 - t0))


def airbrake_settings(cfg) -> AirbrakeSettings | None:
    """The AirbrakeSettings of a rocket configuration's [airbrakes] table (rocket.RocketConfig), or
    None without one: what every command passes to simulate(..., airbrakes=) for a rocket file."""
    a = getattr(cfg, "airbrakes", None)
    if a is None:
        return None
    return AirbrakeSettings(a.schedule, a.sampling_rate_hz, a.max_rate_per_s, a.deploy_after_burnout,
                            getattr(a, "target_apogee_m", None), getattr(a, "sensor_noise_m", 0.0),
                            getattr(a, "sensor_delay_s", 0.0), getattr(a, "seed", None))


def burnout_time_s(model) -> float:
    """The time (s from ignition) the last motor burns out: the start of the model's 'final'
    segment (core.model.Segment), 0 when it has none."""
    return next((s.t_start_s for s in model.segments if s.kind == "final"), 0.0)


class NoiseSource:
    """The sensors' Gaussian noise: splitmix64 (Steele, Lea and Flood, "Fast splittable
    pseudorandom number generators", OOPSLA 2014) for uniforms in (0, 1), Box-Muller for a standard
    normal from two of them.  The compiled controller (core/native/rkbrake.c rk_noise_gauss) draws
    the same numbers, so a seed flies the same flight with and without the kernel, and in the FMUs."""

    _MASK = (1 << 64) - 1

    def __init__(self, seed: int):
        self.state = int(seed) & self._MASK

    def _next(self) -> float:
        self.state = z = (self.state + 0x9E3779B97F4A7C15) & self._MASK
        z = ((z ^ (z >> 30)) * 0xBF58476D1CE4E5B9) & self._MASK
        z = ((z ^ (z >> 27)) * 0x94D049BB133111EB) & self._MASK
        z ^= z >> 31
        return ((z >> 11) + 0.5) * 2.0 ** -53

    def gauss(self) -> float:
        """A standard normal draw."""
        u1 = self._next()
        u2 = self._next()
        return math.sqrt(-2.0 * math.log(u1)) * math.cos(6.283185307179586 * u2)


def fresh_seed() -> int:
    """A seed for a flight whose settings give none (seed None): from the operating system."""
    return random.SystemRandom().getrandbits(64)


class SampledAirbrakeController(Controller):
    """The rules every air-brake controller here shares, for ``simulate(..., airbrakes=...)``.

    At each sampling instant t_k = k / sampling_rate_hz (next_time() returns it, so a step ends
    there) the controller sees the state (observe()) and the level moves towards its demand()
    (the subclass' choice), at most max_rate_per_s / rate from the previous sample's level; 0
    before burnout_time_s when deploy_after_burnout.  At apogee (its event, or the vertical
    velocity turning negative) the brakes retract to 0 at once (not rate-limited: nothing after
    apogee changes the apogee) and stay closed; sampling stops there.  ``log`` holds (t s, level)
    of every sample, the level set at t for the steps after it.  One instance flies one flight (it
    keeps its state); simulate(..., controller=<one of these>) flies it alone and takes its log too.

    Given the flight's model (with air brakes) and the compiled kernel, the controller is the
    kernel's (core/native/rkbrake.c, the same statements): these methods delegate to it, and
    simulate lets the kernel sample it between its steps (kernel_brakes()), so a controller costs
    little more than the flight.  Without them it runs here, with the same numbers.
    """

    #: The level changes only at next_time() and at apogee: simulate may let the kernel run between.
    event_driven = True
    due_tolerance_s = DUE_TOLERANCE_S
    needs_outputs = False

    #: The controller's kind in the compiled kernel (rkbrake.h RK_BRAKE_SCHEDULE, RK_BRAKE_APOGEE)
    KIND = 0

    def __init__(self, settings: AirbrakeSettings, burnout_time_s: float = 0.0, wind_speed_m_s: float = 0.0,
                 wind_east_m_s: float = 0.0, wind_north_m_s: float = 0.0, model=None):
        self.settings = settings.validated()
        self.burnout_time_s = float(burnout_time_s)
        self.level = 0.0
        self.retracted = False  # apogee seen
        self._log: list[tuple[float, float]] = []
        self._k = 0  # the next sampling instant's index
        self._c = None  # the compiled controller (make_compiled)
        self._period = 1.0 / settings.sampling_rate_hz
        self._step = (settings.max_rate_per_s * self._period if settings.max_rate_per_s is not None
                      else float("inf"))
        self._vy_seen = 0.0
        self._inputs = Inputs(wind_speed_m_s, 0.0, wind_east_m_s, wind_north_m_s, 0.0)

    def _compiled_ok(self) -> bool:
        # a subclass of a team's own (its own demand()) runs here
        return type(self).demand in (ScheduleController.demand, ApogeeController.demand) and \
            type(self).observe in (SampledAirbrakeController.observe, ApogeeController.observe)

    def _make_compiled(self, model, predictor_model, target_m: float = 0.0, noise_m: float = 0.0,
                       delay_s: float = 0.0, seed: int = 0) -> None:
        """The kernel's controller of these settings, flying model's table and predicting with
        predictor_model's (None without the kernel: this one runs in Python)."""
        flown = accel.brake_model(model)
        believed = accel.brake_model(predictor_model)
        if flown is None or believed is None:
            return
        s = self.settings
        self._c = accel.brake_controller(
            flown, believed, self.KIND, s.sampling_rate_hz, s.max_rate_per_s or 0.0, self.burnout_time_s,
            self.due_tolerance_s, s.deploy_after_burnout, tuple(p[0] for p in s.schedule),
            tuple(p[1] for p in s.schedule), target_m, noise_m, delay_s, int(seed) & NoiseSource._MASK,
            ApogeeController.LAYER_M,
            ApogeeController.LEVEL_TOL, ApogeeController.APOGEE_TOL_M, ApogeeController.MAX_ITERATIONS)

    def kernel_brakes(self):
        """The compiled controller simulate hands the kernel's runs, or None (this one runs here)."""
        return self._c

    def next_time_besides_kernel(self) -> float | None:
        """next_time() but for what the kernel samples itself: None with the compiled controller."""
        return None if self._c is not None else self.next_time()

    @property
    def log(self) -> list[tuple[float, float]]:
        """(t s, level) of every sample, the level set at t for the steps after it."""
        if self._c is not None:
            raw = self._c.log()
            v = struct.unpack(f"<{len(raw) // 8}d", raw)
            return list(zip(v[0::2], v[1::2]))
        return self._log

    def demand(self, tk: float, t: float, altitude_m: float, vertical_velocity_m_s: float) -> float:
        """The level (0..1) the controller wants at the sampling instant tk (s) from the state at t
        (s, altitude m AGL, vertical velocity m/s); the rate limit and the burnout rule apply after."""
        raise NotImplementedError

    def observe(self, t: float, altitude_m: float, vertical_velocity_m_s: float) -> None:
        """The sensors' reading at a sampling instant (before demand()); nothing by default."""

    def _instant(self, k: int) -> float:
        return k / self.settings.sampling_rate_hz

    def next_time(self) -> float | None:
        """The next sampling instant, s; None once the brakes have retracted at apogee."""
        if self._c is not None:
            return self._c.next_time()
        return None if self.retracted else self._instant(self._k)

    def start(self, t: float = 0.0) -> Inputs:
        """The first sample, at the flight's start (simulate calls it before the first step; the
        other hooks are called after steps only); returns the inputs from then on."""
        return self.sample(t, 0.0, 0.0, ())

    def __call__(self, outputs, events) -> Inputs:
        return self.sample(outputs.t, outputs.altitude_m, outputs.vy_m_s, events)

    def sample(self, t: float, altitude_m: float, vertical_velocity_m_s: float, events) -> Inputs:
        """The level for the steps after this state (time s, altitude m AGL, vertical velocity m/s)."""
        if self._c is not None:
            return self._synced(self._c.sample(t, altitude_m, vertical_velocity_m_s,
                                               any(e.kind is EventKind.APOGEE for e in events)))
        if self.retracted:
            return self._inputs
        apogee = any(e.kind is EventKind.APOGEE for e in events) or (
            self._vy_seen > 0.0 and vertical_velocity_m_s < 0.0)
        self._vy_seen = max(self._vy_seen, vertical_velocity_m_s)
        if apogee:
            self.retracted = True
            self._set(t, 0.0)
            return self._inputs
        s = self.settings
        while t >= self._instant(self._k) - self.due_tolerance_s:
            tk = self._instant(self._k)
            self.observe(t, altitude_m, vertical_velocity_m_s)
            if s.deploy_after_burnout and tk < self.burnout_time_s - self.due_tolerance_s:
                target = 0.0
            else:
                target = self.demand(tk, t, altitude_m, vertical_velocity_m_s)
            # The actuator's rate: at most max_rate_per_s * period from the previous sample's level.
            new = self.level + max(-self._step, min(self._step, target - self.level))
            self._set(t, min(1.0, max(0.0, new)))
            self._k += 1
        return self._inputs

    def _synced(self, level: float) -> Inputs:
        """The inputs after the compiled controller set level (its state mirrored here)."""
        if level != self.level:
            self.level = level
            i = self._inputs
            self._inputs = Inputs(i.wind_speed_m_s, i.chute_cd_area_m2, i.wind_east_m_s, i.wind_north_m_s, level)
        self.retracted = bool(self._c.state()[1]) if not self.retracted else True
        return self._inputs

    def _set(self, t: float, level: float) -> None:
        self._log.append((t, level))
        if level != self.level:
            self.level = level
            i = self._inputs  # Inputs(...) directly: dataclasses.replace costs as much again
            self._inputs = Inputs(i.wind_speed_m_s, i.chute_cd_area_m2, i.wind_east_m_s, i.wind_north_m_s, level)

    def levels_at(self, times) -> list[float]:
        """The level in force at each of these times (s): the level of the last sample strictly
        before it (a trajectory row at a sampling instant holds the state the step before flew
        to), 0 before the first."""
        log = self.log
        ts = [p[0] for p in log]
        lv = [p[1] for p in log]
        out = []
        for t in times:
            i = bisect_left(ts, t)
            out.append(lv[i - 1] if i > 0 else 0.0)
        return out


class ScheduleController(SampledAirbrakeController):
    """The air brakes following AirbrakeSettings.schedule: at each sample the demand is the
    schedule's level at the sampling instant (SampledAirbrakeController's rules apply).  Settings
    with target_apogee_m are ApogeeController's (airbrake_controller picks it) and refused here."""

    def __init__(self, settings: AirbrakeSettings, *args, **kw):
        if settings.target_apogee_m is not None:
            raise ConfigError(f"ScheduleController: target_apogee_m = {settings.target_apogee_m!r} is flown by "
                              f"ApogeeController (flight.airbrakes.airbrake_controller picks it)", "airbrakes")
        super().__init__(settings, *args, **kw)
        model = kw.get("model")
        if model is not None and self._compiled_ok():
            self._make_compiled(model, model)

    def demand(self, tk, t, altitude_m, vertical_velocity_m_s):
        return self.settings.level_at(tk)


class ApogeeController(SampledAirbrakeController):
    """The built-in apogee-targeting controller (AirbrakeSettings.target_apogee_m; issue 24 phase 2).

    What it knows is what a flight computer with a barometer has: at each sample the altitude
    (m AGL) and the vertical velocity (m/s), exact, or with sensor_noise_m the altitude plus
    Gaussian noise of that standard deviation and the velocity the difference of two successive
    noisy altitudes over the sampling period (a barometric altimeter's rate); with sensor_delay_s
    it acts on the latest reading at least that old, and on none taken before burnout.  Besides it knows its rocket: the mass after
    burnout (the model's last segment), the rocket's Cd(Mach) and area, the brakes' table, the
    atmosphere and gravity of the model.

    The predictor: a vertical coast with quadratic drag, m dv/dt = -m g - k v^2, whose closed form
    (integrate v dv / dh = -(g + k v^2 / m) at constant k and g; the ballistic coast with drag,
    e.g. McCoy, Modern Exterior Ballistics, 1999, or any text's maximum height with quadratic
    drag) gives the height gained

        h_apo - h = (m / (2 k)) ln(1 + k v^2 / (m g)),   k = 0.5 rho (Cd(M) A + Cd_b(L, M) A_b)

    and, over a layer dh, v^2(h + dh) = (v^2 + m g / k) exp(-2 k dh / m) - m g / k.  One closed
    form from the current state misses most of what matters: measured on the irec preset at
    burnout (Mach 2.25) it predicted the apogee 358 m (5 %) high with rho at the start and 1520 m
    high with rho at mid-climb, because Cd(M) falls from its supersonic value and the air thins
    over the climb.  So it is applied layer by layer, LAYER_M thick, with k (rho, Cd at the Mach of
    the vertical speed) and g taken at each layer's middle (its speed from the start's k): the
    same at burnout within +24 m (0.35 %), +14 m at 10 s, +2 m at 20 s (200 m and 100 m layers
    agree within 2 m), about 70 us a prediction in Python, about 1 us in the compiled kernel
    (core/native/rkbrake.c, the same statements; used when the kernel is built, as the flight's
    kernel is, and equal to the Python predictor to rounding).  It is chosen over the library's own
    coast (FlightStepper) for being what a flight computer can run at 10 Hz, and over a single
    closed form for the numbers above.  With override_rocket_drag the brakes' Cd_b A_b replaces
    Cd A for L > 0.  Its known biases, which the feedback (a new prediction each sample, the
    remaining coast ever shorter) works off: the velocity is the vertical one only, so the drag of
    a tilted path's horizontal speed is missed (prediction high), and Cd is held constant within
    a layer.

    The level demanded is the one whose predicted apogee meets target_apogee_m, found on the
    bracket [0, 1] (level_for; the predicted apogee falls as the level rises when the table's Cd_b
    grows with the level), the last sample's demand tried first (it moves little from one sample to
    the next: about 3 predictions a sample instead of 12); 0 when even closed brakes fall short, 1
    when even full brakes overshoot.  At the first
    sample after burnout, a target outside the predicted reach [apogee fully open, apogee closed]
    gets one warning (core.errors.warn) naming that range (``reach_m`` keeps it; measured from the
    first reading taken after burnout).  ``predictions``
    keeps (t s, measured altitude m, measured vertical velocity m/s, level demanded, predicted
    apogee closed m) of every sample after burnout.
    """

    #: The predictor's layer thickness, m (measured: 100 m and 200 m predict within 2 m of each other).
    LAYER_M = 200.0
    #: The level's root is found to this, or the predicted apogee to APOGEE_TOL_M of the target.
    LEVEL_TOL = 1e-6
    #: m: far below the predictor's own error (metres), a prediction less a sample than 1 mm
    APOGEE_TOL_M = 0.01
    MAX_ITERATIONS = 60

    KIND = 1

    def __init__(self, settings: AirbrakeSettings, model, wind_speed_m_s: float = 0.0,
                 wind_east_m_s: float = 0.0, wind_north_m_s: float = 0.0, predictor_model=None):
        """model: the flight's FlightModel (its brakes' table is flown); predictor_model: what the
        flight computer believes of the rocket, for its predictor (default model): a Monte Carlo
        that disperses the brakes' Cd flies a scaled table and predicts with the nominal one."""
        super().__init__(settings, burnout_time_s(model), wind_speed_m_s, wind_east_m_s, wind_north_m_s)
        if settings.target_apogee_m is None:
            raise ConfigError("ApogeeController needs AirbrakeSettings.target_apogee_m", "airbrakes")
        believed = predictor_model if predictor_model is not None else model
        for m in (model, believed):
            if m.airbrakes is None:
                raise ConfigError("ApogeeController: the model has no air-brake drag table (FlightModel.airbrakes)",
                                  "airbrakes")
        self.model = believed
        self.target_m = float(settings.target_apogee_m)
        last = next((s for s in believed.segments if s.kind == "final"), believed.segments[-1])
        self.mass_kg = last.mass_start_kg
        self.area_m2 = last.area_m2
        self._drag = believed.stage_drag[last.stage - 1] if believed.stage_drag else believed.drag
        self.seed = settings.seed if settings.seed is not None else fresh_seed()
        self._rng = NoiseSource(self.seed)
        self._readings: list[tuple[float, float, float]] = []  # (t s, altitude m, vertical velocity m/s)
        self._reading_times: list[float] = []
        self._last_alt = None
        self._last_demand = 0.0
        self._kern = accel.brake_model(believed)  # the compiled predictor, or None (pure Python)
        self._reach_m: tuple[float, float] | None = None
        self._predictions: list[tuple[float, float, float, float, float]] = []
        self._warned = False
        if self._compiled_ok():
            self._make_compiled(model, believed, self.target_m, settings.sensor_noise_m, settings.sensor_delay_s,
                                self.seed)

    @property
    def reach_m(self) -> tuple[float, float] | None:
        """(predicted apogee fully open, closed), m, from the first reading after burnout; None before."""
        if self._c is not None:
            r = self._c.state()[3]
            return None if r is None else (r[0], r[1])
        return self._reach_m

    @property
    def predictions(self) -> list[tuple[float, float, float, float, float]]:
        """(t s, measured altitude m, measured vertical velocity m/s, level demanded, predicted
        apogee closed m) of every sample after burnout."""
        if self._c is not None:
            raw = self._c.predictions()
            v = struct.unpack(f"<{len(raw) // 8}d", raw)
            return [tuple(v[i:i + 5]) for i in range(0, len(v), 5)]
        return self._predictions

    def _synced(self, level: float) -> Inputs:
        inputs = super()._synced(level)
        if not self._warned:
            r = self._c.state()[3]
            if r is not None:
                self._warn_reach(r[0], r[1], r[2])
        return inputs

    def _warn_reach(self, lo: float, hi: float, t: float) -> None:
        self._warned = True
        if not lo <= self.target_m <= hi:
            warn(f"[airbrakes] target_apogee_m = {self.target_m:g} m is out of reach: at burnout ({t:.2f} s) "
                 f"the predicted apogee is {lo:.1f} m with the brakes fully open and {hi:.1f} m closed "
                 f"(reachable {lo:.1f}..{hi:.1f} m AGL); the brakes stay "
                 f"{'fully open' if self.target_m < lo else 'closed'}")

    def observe(self, t, altitude_m, vertical_velocity_m_s):
        s = self.settings
        if s.sensor_noise_m > 0.0:
            h = altitude_m + s.sensor_noise_m * self._rng.gauss()
            v = 0.0 if self._last_alt is None else (h - self._last_alt) / self._period
            self._last_alt = h
        else:
            h, v = altitude_m, vertical_velocity_m_s
        self._readings.append((t, h, v))
        self._reading_times.append(t)

    def reading(self, t: float) -> tuple[float, float, float] | None:
        """The (time taken s, altitude m, vertical velocity m/s) the controller acts on at t: the
        latest reading at least sensor_delay_s old; None before the first."""
        r = self._readings
        cut = t - self.settings.sensor_delay_s + self.due_tolerance_s
        i = bisect_right(self._reading_times, cut) if self.settings.sensor_delay_s > 0.0 else len(r)
        return r[i - 1] if i > 0 else None

    def _air(self, h: float) -> tuple[float, float]:
        z = self.model.site_elevation_m + h
        if self.model.atmosphere is None:
            return density_and_sound_speed(z)
        return self.model.atmosphere.at(z)[2:4]

    def _rocket_cd(self, mach: float, h: float) -> float:
        d = self._drag
        cd = d(mach, h) if hasattr(d, "z") else d(mach)
        return cd * self.model.cd_scale

    def _k_g(self, h: float, v2: float, level: float) -> tuple[float, float]:
        """k = 0.5 rho (drag area), kg/m, and g, m/s^2, at altitude h (m AGL) and vertical speed^2
        v2 (m^2/s^2; its Mach gives Cd and Cd_b) with the brakes at level."""
        rho, a = self._air(h)
        mach = math.sqrt(v2) / a if v2 > 0.0 else 0.0
        cda = self._rocket_cd(mach, h) * self.area_m2
        if level > 0.0:
            b = self.model.airbrakes
            cdb = b.cd_at(level, mach) * b.reference_area_m2
            cda = cdb if b.override else cda + cdb
        return 0.5 * rho * cda, gravity_m_s2(self.model, h)

    def predict_apogee_m(self, altitude_m: float, vertical_velocity_m_s: float, level: float) -> float:
        """The apogee (m AGL) of a vertical coast with quadratic drag from this altitude (m AGL) and
        vertical velocity (m/s) with the brakes held at level: the closed form layer by layer
        (LAYER_M thick, k and g at each layer's middle; see the class docstring)."""
        if self._kern is not None:
            return self._kern.brake_predict(self.LAYER_M, altitude_m, vertical_velocity_m_s, level)
        return self.predict_apogee_python(altitude_m, vertical_velocity_m_s, level)

    def predict_apogee_python(self, altitude_m: float, vertical_velocity_m_s: float, level: float) -> float:
        """predict_apogee_m in Python (the compiled kernel's twin, and the path without it)."""
        h, v2 = altitude_m, vertical_velocity_m_s * vertical_velocity_m_s
        if not vertical_velocity_m_s > 0.0:
            return h
        m, dh = self.mass_kg, self.LAYER_M
        while True:
            k, g = self._k_g(h, v2, level)
            if k > 0.0:
                c = m * g / k  # the terminal speed squared, m^2/s^2
                v2_mid = (v2 + c) * math.exp(-k * dh / m) - c
                if v2_mid > 0.0:
                    k, g = self._k_g(h + 0.5 * dh, v2_mid, level)
            if not k > 0.0:
                gain = v2 / (2.0 * g)
                if gain <= dh:
                    return h + gain
                v2 -= 2.0 * g * dh
            else:
                c = m * g / k
                gain = m / (2.0 * k) * math.log1p(v2 / c)
                if gain <= dh:
                    return h + gain
                v2 = (v2 + c) * math.exp(-2.0 * k * dh / m) - c
            h += dh

    def level_for(self, altitude_m: float, vertical_velocity_m_s: float, guess: float = 0.0) -> float:
        """The level in [0, 1] whose predicted apogee meets the target: 0 when even closed brakes
        fall short, 1 when even full brakes overshoot, else the root of predicted - target on the
        bracket by regula falsi with the Illinois modification (Dowell and Jarratt, BIT 11, 1971: a
        bisection's guarantee, a secant's speed), to LEVEL_TOL or APOGEE_TOL_M of the target.  guess
        (inside (0, 1): the last sample's level) is tried first: the apogee below the target there
        gives the bracket [0, guess] without a prediction at 1, above it [guess, 1] (measured on irec
        with the Calisto table: 821 predictions over a flight's 270 samples, against 1122 from the
        bracket [0, 1] to 1 mm)."""
        return self.solve(altitude_m, vertical_velocity_m_s, guess)[0]

    def solve(self, altitude_m: float, vertical_velocity_m_s: float, guess: float = 0.0) -> tuple[float, float, int]:
        """(level_for's level, the predicted apogee with the brakes closed m, the predictions made):
        in the compiled kernel when built (core/native/rkbrake.c rk_brake_level_for), else here."""
        if self._kern is not None:
            return self._kern.brake_level_for(self.LAYER_M, altitude_m, vertical_velocity_m_s, self.target_m, guess,
                                              self.LEVEL_TOL, self.APOGEE_TOL_M, self.MAX_ITERATIONS)
        predict, target, tol = self.predict_apogee_python, self.target_m, self.APOGEE_TOL_M
        h, v = altitude_m, vertical_velocity_m_s
        closed = predict(h, v, 0.0)
        f0 = closed - target
        if f0 <= 0.0:
            return 0.0, closed, 1
        n = 1
        bracket = None
        if 0.0 < guess < 1.0:
            # the last sample's level first: below it the bracket [0, guess] needs no prediction at 1
            fg = predict(h, v, guess) - target
            n += 1
            if abs(fg) < tol:
                return guess, closed, n
            if fg < 0.0:
                bracket = (0.0, guess, f0, fg)
            else:
                a, fa = guess, fg
        else:
            a, fa = 0.0, f0
        if bracket is None:
            f1 = predict(h, v, 1.0) - target
            n += 1
            if f1 >= 0.0:
                return 1.0, closed, n
            bracket = (a, 1.0, fa, f1)
        a, b, fa, fb = bracket
        side = 0
        x = 0.5
        for _ in range(self.MAX_ITERATIONS):
            x = (a * fb - b * fa) / (fb - fa)
            fx = predict(h, v, x) - target
            n += 1
            if fx > 0.0:
                a, fa = x, fx
                if side == -1:
                    fb *= 0.5
                side = -1
            else:
                b, fb = x, fx
                if side == 1:
                    fa *= 0.5
                side = 1
            if b - a < self.LEVEL_TOL or abs(fx) < tol:
                break
        return min(1.0, max(0.0, x)), closed, n

    def demand(self, tk, t, altitude_m, vertical_velocity_m_s):
        if tk < self.burnout_time_s - self.due_tolerance_s:
            return 0.0  # its predictor is a coast's: nothing before burnout, whatever deploy_after_burnout
        r = self.reading(t)
        if r is None or r[0] < self.burnout_time_s - self.due_tolerance_s:
            return 0.0  # a reading from the burn (a delay's) is no coast to predict from
        _, h, v = r
        if self._reach_m is None:
            self._reach_m = (self.predict_apogee_m(h, v, 1.0), self.predict_apogee_m(h, v, 0.0))
            self._warn_reach(*self._reach_m, t)
        level, closed, _ = self.solve(h, v, self._last_demand)
        self._last_demand = level
        self._predictions.append((t, h, v, level, closed))
        return level


def airbrake_controller(settings: AirbrakeSettings, model, wind_speed_m_s: float = 0.0,
                        wind_east_m_s: float = 0.0, wind_north_m_s: float = 0.0,
                        predictor_model=None) -> SampledAirbrakeController:
    """The controller of these settings for this model: ApogeeController with target_apogee_m
    (predictor_model: what its predictor believes, default model), else ScheduleController."""
    if settings.target_apogee_m is not None:
        return ApogeeController(settings, model, wind_speed_m_s, wind_east_m_s, wind_north_m_s,
                                predictor_model=predictor_model)
    return ScheduleController(settings, burnout_time_s(model), wind_speed_m_s, wind_east_m_s, wind_north_m_s,
                              model=model if model.airbrakes is not None else None)


class CombinedController(Controller):
    """Another controller (the recovery logic, a team's own) and the air brakes flown together:
    the first sets every input but the level (winds, the parachutes' drag area), the air brakes
    set Inputs.airbrake_level.  Event-driven when both are; the earlier of their next_time()s;
    the first's watched altitude and deployments."""

    def __init__(self, base: Controller, airbrakes: SampledAirbrakeController, inputs: Inputs = Inputs()):
        self.base, self.airbrakes = base, airbrakes
        self.event_driven = base.event_driven and airbrakes.event_driven
        self.due_tolerance_s = max(base.due_tolerance_s, airbrakes.due_tolerance_s)
        self.needs_outputs = base.needs_outputs or airbrakes.needs_outputs
        self._base_inputs = inputs
        self._inputs = inputs

    def next_time(self) -> float | None:
        a, b = self.base.next_time(), self.airbrakes.next_time()
        return b if a is None else a if b is None else min(a, b)

    def kernel_brakes(self):
        return self.airbrakes.kernel_brakes()

    def next_time_besides_kernel(self) -> float | None:
        a, b = self.base.next_time_besides_kernel(), self.airbrakes.next_time_besides_kernel()
        return b if a is None else a if b is None else min(a, b)

    def watch_altitude_m(self) -> float | None:
        return self.base.watch_altitude_m()

    def deployed(self):
        return list(self.base.deployed()) + list(self.airbrakes.deployed())

    def _merge(self, base_inputs: Inputs | None, brake_inputs: Inputs) -> Inputs:
        if base_inputs is not None:
            self._base_inputs = base_inputs
        level = brake_inputs.airbrake_level
        b = self._base_inputs
        new = b if b.airbrake_level == level else replace(b, airbrake_level=level)
        if new != self._inputs:
            self._inputs = new
        return self._inputs

    def start(self, t: float = 0.0) -> Inputs:
        """The air brakes' first sample (SampledAirbrakeController.start) with the first's inputs."""
        return self._merge(None, self.airbrakes.start(t))

    def __call__(self, outputs, events) -> Inputs:
        return self._merge(self.base(outputs, events), self.airbrakes(outputs, events))

    def sample(self, t: float, altitude_m: float, vertical_velocity_m_s: float, events) -> Inputs:
        return self._merge(self.base.sample(t, altitude_m, vertical_velocity_m_s, events),
                           self.airbrakes.sample(t, altitude_m, vertical_velocity_m_s, events))


__all__ = ["AirbrakeSettings", "NoiseSource", "SampledAirbrakeController", "ScheduleController", "ApogeeController",
           "CombinedController", "airbrake_controller", "airbrake_settings", "burnout_time_s"]
