"""Air-brake control flown in-process (issue 24, phase 1; docs/airbrakes.md): a schedule of the
deployment level, sampled at the controller's rate and limited by the actuator's rate.

The level is an input of the flight (core.stepper.Inputs.airbrake_level, 0 closed .. 1 open);
the rocket's FlightModel.airbrakes gives its drag.  ScheduleController sets it between steps;
CombinedController flies it beside another controller (the recovery logic), each setting its
own inputs.  Standard library only.
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass, replace

from ..core.errors import ConfigError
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
    """

    schedule: tuple[tuple[float, float], ...]
    sampling_rate_hz: float = 10.0
    max_rate_per_s: float | None = None
    deploy_after_burnout: bool = True

    def problems(self) -> list[str]:
        out = []

        def finite(v):
            return isinstance(v, (int, float)) and not isinstance(v, bool) and v == v and abs(v) != float("inf")

        if not (finite(self.sampling_rate_hz) and self.sampling_rate_hz > 0):
            out.append(f"sampling_rate_hz = {self.sampling_rate_hz!r} must be a finite number > 0")
        if self.max_rate_per_s is not None and not (finite(self.max_rate_per_s) and self.max_rate_per_s > 0):
            out.append(f"max_rate_per_s = {self.max_rate_per_s!r} must be a finite number > 0 (or None: unlimited)")
        if not self.schedule:
            out.append("schedule is empty: give ((t_s, level), ...)")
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
    return AirbrakeSettings(a.schedule, a.sampling_rate_hz, a.max_rate_per_s, a.deploy_after_burnout)


def burnout_time_s(model) -> float:
    """The time (s from ignition) the last motor burns out: the start of the model's 'final'
    segment (core.model.Segment), 0 when it has none."""
    return next((s.t_start_s for s in model.segments if s.kind == "final"), 0.0)


class ScheduleController(Controller):
    """The air brakes following AirbrakeSettings.schedule, for ``simulate(..., airbrakes=...)``.

    At each sampling instant t_k = k / sampling_rate_hz (next_time() returns it, so a step ends
    there) the level becomes the schedule's value at t_k, moved at most max_rate_per_s / rate from
    the previous sample's level; 0 before burnout_time_s when deploy_after_burnout.  At apogee (its
    event) the brakes retract to 0 at once (not rate-limited: nothing after apogee changes the
    apogee) and stay closed; sampling stops there.  ``log`` holds (t s, level) of every sample,
    the level set at t for the steps after it.  One instance flies one flight (it keeps its state);
    simulate(..., controller=ScheduleController(...)) flies it alone and takes its log too.
    """

    #: The level changes only at next_time() and at apogee: simulate may let the kernel run between.
    event_driven = True
    due_tolerance_s = DUE_TOLERANCE_S
    needs_outputs = False

    def __init__(self, settings: AirbrakeSettings, burnout_time_s: float = 0.0, wind_speed_m_s: float = 0.0,
                 wind_east_m_s: float = 0.0, wind_north_m_s: float = 0.0):
        self.settings = settings.validated()
        self.burnout_time_s = float(burnout_time_s)
        self.level = 0.0
        self.retracted = False  # apogee seen
        self.log: list[tuple[float, float]] = []
        self._k = 0  # the next sampling instant's index
        self._period = 1.0 / settings.sampling_rate_hz
        self._step = (settings.max_rate_per_s * self._period if settings.max_rate_per_s is not None
                      else float("inf"))
        self._vy_seen = 0.0
        self._inputs = Inputs(wind_speed_m_s, 0.0, wind_east_m_s, wind_north_m_s, 0.0)

    def _instant(self, k: int) -> float:
        return k / self.settings.sampling_rate_hz

    def next_time(self) -> float | None:
        """The next sampling instant, s; None once the brakes have retracted at apogee."""
        return None if self.retracted else self._instant(self._k)

    def start(self, t: float = 0.0) -> Inputs:
        """The first sample, at the flight's start (simulate calls it before the first step; the
        other hooks are called after steps only); returns the inputs from then on."""
        return self.sample(t, 0.0, 0.0, ())

    def __call__(self, outputs, events) -> Inputs:
        return self.sample(outputs.t, outputs.altitude_m, outputs.vy_m_s, events)

    def sample(self, t: float, altitude_m: float, vertical_velocity_m_s: float, events) -> Inputs:
        """The level for the steps after this state (time s, altitude m AGL, vertical velocity m/s)."""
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
            if s.deploy_after_burnout and tk < self.burnout_time_s - self.due_tolerance_s:
                target = 0.0
            else:
                target = s.level_at(tk)
            # The actuator's rate: at most max_rate_per_s * period from the previous sample's level.
            new = self.level + max(-self._step, min(self._step, target - self.level))
            self._set(t, min(1.0, max(0.0, new)))
            self._k += 1
        return self._inputs

    def _set(self, t: float, level: float) -> None:
        self.log.append((t, level))
        if level != self.level:
            self.level = level
            self._inputs = replace(self._inputs, airbrake_level=level)

    def levels_at(self, times) -> list[float]:
        """The level in force at each of these times (s): the level of the last sample strictly
        before it (a trajectory row at a sampling instant holds the state the step before flew
        to), 0 before the first."""
        ts = [p[0] for p in self.log]
        lv = [p[1] for p in self.log]
        out = []
        from bisect import bisect_left

        for t in times:
            i = bisect_left(ts, t)
            out.append(lv[i - 1] if i > 0 else 0.0)
        return out


class CombinedController(Controller):
    """Another controller (the recovery logic, a team's own) and the air brakes flown together:
    the first sets every input but the level (winds, the parachutes' drag area), the air brakes
    set Inputs.airbrake_level.  Event-driven when both are; the earlier of their next_time()s;
    the first's watched altitude and deployments."""

    def __init__(self, base: Controller, airbrakes: ScheduleController, inputs: Inputs = Inputs()):
        self.base, self.airbrakes = base, airbrakes
        self.event_driven = base.event_driven and airbrakes.event_driven
        self.due_tolerance_s = max(base.due_tolerance_s, airbrakes.due_tolerance_s)
        self.needs_outputs = base.needs_outputs or airbrakes.needs_outputs
        self._base_inputs = inputs
        self._inputs = inputs

    def next_time(self) -> float | None:
        a, b = self.base.next_time(), self.airbrakes.next_time()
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
        """The air brakes' first sample (ScheduleController.start) with the first's inputs."""
        return self._merge(None, self.airbrakes.start(t))

    def __call__(self, outputs, events) -> Inputs:
        return self._merge(self.base(outputs, events), self.airbrakes(outputs, events))

    def sample(self, t: float, altitude_m: float, vertical_velocity_m_s: float, events) -> Inputs:
        return self._merge(self.base.sample(t, altitude_m, vertical_velocity_m_s, events),
                           self.airbrakes.sample(t, altitude_m, vertical_velocity_m_s, events))


__all__ = ["AirbrakeSettings", "ScheduleController", "CombinedController", "burnout_time_s"]
