"""Stepping the flight model from outside: immutable state in, state and events out.

Standard library only (the FMU carries this module to hosts without numpy).

One mechanism serves every method: a step ends at the next grid point (fixed-step
methods) or where the error control puts it (rk45), but never past the next stage
event (burnout, separation, ignition), so discontinuities fall on step boundaries.
State events (rail exit, apogee, ground impact) are located inside a step by
Illinois false position on the step length: the step is recomputed from its start
with the trial length, so the located state is what the method itself gives there
(not "the first sample past zero").
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from bisect import bisect_right
from dataclasses import dataclass
from enum import Enum
from typing import NamedTuple

from . import accel
from .atmosphere import G0_M_S2
from .errors import ConfigError
from .integrators import METHODS
from .model import (DERIVATIVES, DERIVATIVES_AND_FORCES, DERIVATIVES_AND_FORCES_ATTITUDE, DERIVATIVES_ATTITUDE,
                    FRAMES, N_STATE, N_STATE_ATTITUDE, FlightModel, Params, air_at, axial_specific_force,
                    axis_angles, critical_velocity, east_north_from_plane, from_xy, gravity_m_s2, kinematics,
                    make_params, motor_thrust, path_angle_of_attack, to_xy)
from .model import _V_HOLD


class EventKind(str, Enum):
    IGNITION = "ignition"
    LIFTOFF = "liftoff"
    #: The rocket's foot has travelled the rail's length: it leaves the rail (the safety
    #: criterion "speed off the rail").  With no rail (length 0), at liftoff.
    RAIL_EXIT = "rail_exit"
    #: The end of the thesis' critical-velocity hold (section 2.2.1, eq. 2.4): the flight angle
    #: is held at the rail's until the rail is left and the speed exceeds Vcr; here it is released.
    #: At the rail exit itself when Vcr was reached on the rail.
    HOLD_END = "hold_end"
    BURNOUT = "burnout"
    SEPARATION = "separation"
    APOGEE = "apogee"
    LANDING = "landing"
    NO_LIFTOFF = "no_liftoff"
    #: The descending rocket passed a watched altitude (step(..., watch_altitude_m=)): the main
    #: parachute's trigger.  Located exactly like apogee.
    ALTITUDE_TRIGGER = "altitude_trigger"
    DROGUE = "drogue"  # drogue parachute deployed (recorded by the recovery logic)
    MAIN = "main"  # main parachute deployed (recorded by the recovery logic)


class Phase(int, Enum):
    """Flight phase; the integer values are the FMU's `phase` output."""

    PAD = 0
    RAIL = 1
    POWERED = 2
    COAST = 3
    DESCENT = 4
    LANDED = 5


@dataclass(frozen=True)
class FlightEvent:
    """An event with the state at its time (SI: s, m, m/s, kg); stage is 1-based.

    x_m / vx_m_s downrange along the launch azimuth, cross_m / vcross_m_s to its right,
    east_m / north_m the position from the pad.
    """

    kind: EventKind
    time_s: float
    stage: int
    x_m: float
    altitude_m: float
    vx_m_s: float
    vy_m_s: float
    mass_kg: float
    cross_m: float = 0.0
    vcross_m_s: float = 0.0
    east_m: float = 0.0
    north_m: float = 0.0

    @property
    def speed_m_s(self) -> float:
        return math.sqrt(self.vx_m_s ** 2 + self.vy_m_s ** 2 + self.vcross_m_s ** 2)


@dataclass(frozen=True)
class Inputs:
    """Inputs a host may change between steps: wind along +x (m/s), recovery drag area (m^2),
    wind towards the east and north (m/s), the air brakes' deployment level (0 closed .. 1 open;
    FlightModel.airbrakes gives its drag).  The winds add to each other and to the atmosphere's own
    wind profile."""

    wind_speed_m_s: float = 0.0
    chute_cd_area_m2: float = 0.0
    wind_east_m_s: float = 0.0
    wind_north_m_s: float = 0.0
    airbrake_level: float = 0.0


class FlightState(NamedTuple):
    """Complete integrator state; saving this object saves the whole model (FMU get/set state).

    y is the frame's state vector (see core.model).  h_next_s is the rk45 step proposal.
    k1 and fr cache the derivative and forces at this state under ``params``
    (every method evaluates them at the start of its next step; outputs reuse them).
    A NamedTuple, not a dataclass: one is made per step and tuple creation is cheap.
    """

    t: float
    y: tuple
    segment: int
    on_rail: bool = True
    moved: bool = False
    past_apogee: bool = False
    landed: bool = False
    lifted_off: bool = True
    max_altitude_m: float = 0.0
    h_next_s: float = 0.0
    k1: tuple | None = None
    fr: tuple | None = None
    params: Params | None = None


class Outputs(NamedTuple):
    """Derived quantities at one state (SI; angles in rad).  A NamedTuple: hosts read one per
    communication step.

    x_m, vx_m_s: downrange along the launch heading (m, m/s), not the horizontal speed;
    cross_m, vcross_m_s: to the right of the heading; east_m/north_m and v_east_m_s/
    v_north_m_s/v_up_m_s: the same motion in the pad's east-north-up axes (m, m/s).
    acceleration_m_s2: magnitude of the kinematic acceleration (m/s^2).  specific_force_m_s2:
    what an accelerometer along the rocket's axis reads (a - g along the axis, +g sin(angle)
    at rest on the rail; see core.model.axial_specific_force).  Once landed the rocket is at
    rest: every velocity and acceleration is 0.  pressure_pa, temperature_k: the static air at the
    rocket (Pa, K; core.model.air_at), what a barometer reads.
    """

    t: float
    x_m: float
    altitude_m: float
    vx_m_s: float
    vy_m_s: float
    speed_m_s: float
    flight_angle_rad: float
    mass_kg: float
    thrust_n: float
    cd: float
    mach: float
    dynamic_pressure_pa: float
    acceleration_m_s2: float
    stage: int
    phase: Phase
    cross_m: float = 0.0
    vcross_m_s: float = 0.0
    east_m: float = 0.0
    north_m: float = 0.0
    v_east_m_s: float = 0.0
    v_north_m_s: float = 0.0
    v_up_m_s: float = 0.0
    specific_force_m_s2: float = 0.0
    pressure_pa: float = 0.0
    temperature_k: float = 0.0
    #: The angle between the rocket's axis and the air-relative velocity (rad, 0 .. pi), and the
    #: axis' pitch (elevation above the horizontal) and yaw (azimuth clockwise from north), rad.
    #: With attitude (FlightModel.attitude) the axis is the state's (the rail's on it, held from a
    #: parachute's opening on, where the angle of attack reads 0); without, the point mass' thrust
    #: direction: the rail's, then its path's (the air's with thrust along the air).
    angle_of_attack_rad: float = 0.0
    pitch_rad: float = 0.0
    yaw_rad: float = 0.0


_NO_INPUTS = Inputs()

#: The state events' numbers in the compiled kernel (core/_kernel.c g_event)
_G_LIFTOFF, _G_RAIL, _G_APOGEE, _G_LANDING, _G_WATCH, _G_LEAVE = range(6)

#: The numbers of one trajectory row (FlightStepper.run_plain's record, simulate's trajectory):
#: t (s), the state y (7, see core.model), the forces (8, see core.model.forces), then segment,
#: on_rail, moved, past_apogee, landed, lifted_off (0 or 1).
ROW_FIELDS = ("t",) + tuple(f"y{i}" for i in range(7)) + tuple(f"f{i}" for i in range(8)) + (
    "segment", "on_rail", "moved", "past_apogee", "landed", "lifted_off")
#: A trajectory row of a model with attitude: the state has 13 components (core.model
#: N_STATE_ATTITUDE) and the forces 10 (the angle of attack, rad, and the airspeed, m/s, last).
ROW_FIELDS_ATTITUDE = ("t",) + tuple(f"y{i}" for i in range(13)) + tuple(f"f{i}" for i in range(10)) + (
    "segment", "on_rail", "moved", "past_apogee", "landed", "lifted_off")


def _vy_xy(t, y, p) -> float:
    return y[1]


def _vy_pp(t, y, p) -> float:
    return y[0] * math.sin(y[1])


def _stale(p, inputs) -> bool:
    """True when cached params were made for other inputs (or there are none)."""
    return p is None or (p.inputs is not inputs and p.inputs != inputs)


def _altitude(t, y, p) -> float:
    return y[3]


def _illinois(fn, a, b, ga, gb, after, tol, payload_b=None, first=None):
    """Illinois false position on [a, b] with not after(ga) and after(gb).

    fn(c) -> (g(c), payload).  Returns (c, payload) of the first point found on the "after"
    side once the bracket is narrower than tol.  ``first`` is an optional first trial point.  After each trial point the point tol
    beyond it, on the other side, is tried too: a good secant then closes the bracket at
    once instead of creeping in from one side.
    """
    side = 0
    for _ in range(100):
        if b - a <= tol:
            break
        if first is not None and a < first < b:
            c, first = first, None  # a caller's good guess goes first
        else:
            c = b - gb * (b - a) / (gb - ga) if gb != ga else 0.5 * (a + b)
        if not (a < c < b):
            c = 0.5 * (a + b)
        gc, pc = fn(c)
        if after(gc):
            b, gb, payload_b = c, gc, pc
            if side == -1:
                ga *= 0.5
            side = -1
            if c - tol > a:
                gn, _ = fn(c - tol)
                if not after(gn):
                    break  # root in [c - tol, c]
                b, gb = c - tol, gn
                payload_b = None
        else:
            a, ga = c, gc
            if side == 1:
                gb *= 0.5
            side = 1
            if c + tol < b:
                gn, pn = fn(c + tol)
                if after(gn):
                    return c + tol, pn  # root in [c, c + tol]
                a, ga = c + tol, gn
    if payload_b is None:
        payload_b = fn(b)[1]
    return b, payload_b


#: id(model) -> (weak reference to the model, its shared cache): see _model_cache
_CACHES: dict[int, tuple] = {}


def _model_cache(model: FlightModel) -> dict:
    """A cache of derived data shared by every stepper of one model, dropped with the model.

    The model is immutable, so Params made from it (keyed by segment, rail and inputs) and the
    compiled kernels made from those Params stay valid across flights: a study or an FMU reset
    does not rebuild them (a kernel with a weather table takes ~15 us to build).
    """
    key = id(model)
    hit = _CACHES.get(key)
    if hit is not None and hit[0]() is model:
        return hit[1]

    def gone(ref, key=key):
        if _CACHES.get(key, (None,))[0] is ref:
            del _CACHES[key]

    try:
        entry = (weakref.ref(model, gone), {})
    except TypeError:  # a model object that takes no weak reference: a cache of this stepper's own
        return {}
    _CACHES[key] = entry
    return entry[1]


def _new_state(fields: tuple) -> "FlightState":
    # tuple.__new__ directly: a state is made every step and the generated __new__ is slower.
    return tuple.__new__(FlightState, fields)


def _norm2(a: float, b: float) -> float:
    """|(a, b)| as sqrt(a^2 + b^2), the compiled kernel's arithmetic (rkcore.c norm2): the error
    norm's components are far from overflow."""
    return math.sqrt(a * a + b * b)


class FlightStepper:
    """Integrator settings bound to a model.  Holds no flight state; see :class:`FlightState`.

    frame: 'xy' or 'pp'; method: 'euler', 'rk4' or 'rk45'.
    dt_s: the fixed step (euler, rk4), and for rk45 the largest step (None: unbounded).
    rtol, atol: rk45 tolerances (relative, absolute in state units).
    accelerated: use the compiled kernel when it is installed (same results to rounding).
    """

    def __init__(self, model: FlightModel, frame: str = "pp", method: str = "rk45",
                 dt_s: float | None = 0.01, rtol: float = 1e-6, atol: float = 1e-6,
                 accelerated: bool = True):
        problems = []
        if frame not in FRAMES:
            problems.append(f"frame {frame!r} is not one of {', '.join(FRAMES)}")
        if method not in METHODS:
            problems.append(f"method {method!r} is not one of {', '.join(METHODS)}")
        if dt_s is not None and not (dt_s > 0.0 and math.isfinite(dt_s)):
            problems.append(f"dt {dt_s!r} s must be a positive number of seconds")
        if method in ("euler", "rk4") and dt_s is None:
            problems.append(f"method {method} needs a step dt")
        if not (0.0 < rtol < 1.0):
            problems.append(f"rtol {rtol!r} must be between 0 and 1")
        if not atol > 0.0:
            problems.append(f"atol {atol!r} must be positive")
        if problems:
            raise ConfigError(problems)
        self.model = model
        self.frame = frame
        self.method = METHODS[method]
        self.dt_s = dt_s
        self.rtol = rtol
        self.atol = atol
        #: True when the rocket's axis is a state (FlightModel.attitude): 13 state components.
        self.attitude = model.attitude is not None
        self._f = (DERIVATIVES_ATTITUDE if self.attitude else DERIVATIVES)[frame]
        self._df = (DERIVATIVES_AND_FORCES_ATTITUDE if self.attitude else DERIVATIVES_AND_FORCES)[frame]
        self._vy = _vy_xy if frame == "xy" else _vy_pp
        self._pp = frame == "pp"
        self._step = self.method.step_attitude if self.attitude else self.method.step
        self._adaptive = self.method.adaptive
        #: The fields of this stepper's trajectory rows (ROW_FIELDS or ROW_FIELDS_ATTITUDE).
        self.row_fields = ROW_FIELDS_ATTITUDE if self.attitude else ROW_FIELDS
        # The compiled kernel (core/accel.py) computes the same functions; pure Python otherwise.
        self.accelerated = bool(accelerated and accel.AVAILABLE)
        #: The state's length the kernel is told (core.model N_STATE or N_STATE_ATTITUDE).
        self._ns = N_STATE_ATTITUDE if self.attitude else N_STATE
        self._fid = accel.FRAME_IDS[frame]
        self._mid = accel.METHOD_IDS[method]
        self._ops_cache: dict = {}
        self._last_ops: tuple = (None, None, None, None)
        self._rail_len = model.rail_length_m
        self._ls = model.structure_length_m
        self._shared = _model_cache(model)
        self._heading_sc = (math.sin(model.heading_rad), math.cos(model.heading_rad))
        self._rail_cs = (math.cos(model.launch_angle_rad), math.sin(model.launch_angle_rad))
        self._stages = tuple(sg.stage for sg in model.segments)

    # -- setup -----------------------------------------------------------------
    def initial_state(self) -> FlightState:
        """At rest at the foot of the rail at t = 0 (the thesis starts at 0.447 m/s only to
        avoid a division by zero, which the rail constraint here does not have)."""
        m = self.model.segments[0].mass_start_kg
        y = from_xy(self.frame, 0.0, 0.0, 0.0, 0.0, m, self.model.launch_angle_rad)
        if self.attitude:
            # the axis along the rail, not turning
            y = y + (self._rail_cs[0], self._rail_cs[1], 0.0, 0.0, 0.0, 0.0)
        return FlightState(t=0.0, y=y, segment=0)

    def start(self) -> tuple[FlightState, list[FlightEvent]]:
        """The initial state and the events at t = 0 (the first stage's ignition)."""
        state = self.initial_state()
        kinds = (self.model.segments[0].start_event or "").split("+")
        return state, [self._event(EventKind(k), state) for k in kinds if k]

    def _make_params(self, state: FlightState, inputs: Inputs) -> Params:
        key = (state.segment, state.on_rail, inputs)
        try:
            return self._shared[key]
        except (KeyError, TypeError):  # TypeError: inputs of a host's own unhashable kind
            pass
        p = make_params(self.model, self.model.segments[state.segment], state.on_rail,
                        inputs.wind_speed_m_s, inputs.chute_cd_area_m2, inputs.wind_east_m_s,
                        inputs.wind_north_m_s, inputs, getattr(inputs, "airbrake_level", 0.0))
        if len(self._shared) > 256:  # a host varying its inputs every step
            self._shared.clear()
        try:
            self._shared[key] = p
        except TypeError:
            pass
        return p

    def _kernel(self, p: Params):
        """The compiled kernel of p (for this stepper's state length), from the model's shared cache."""
        key = ("kernel", id(p), self._ns)
        hit = self._shared.get(key)
        if hit is not None and hit[0] is p:
            return hit[1]
        kern = accel.kernel(p, self._ns)
        self._shared[key] = (p, kern)  # p kept alive with it: its id stays unique
        return kern

    def _ops(self, p: Params):
        """(df(t, y) -> (dy, forces), st(t, y, h, k1) -> (y_new, k_last, err)) bound to params p;
        for rk45 st returns (y_new, k_last, error norm (see _error_norm), forces at y_new)."""
        if p is self._last_ops[0]:
            return self._last_ops[1], self._last_ops[2]
        hit = self._ops_cache.get(id(p))
        if hit is not None and hit[0] is p:
            self._last_ops = hit
            return hit[1], hit[2]
        if len(self._ops_cache) > 64:
            self._ops_cache.clear()
        kern = None
        if self.accelerated:
            kern = self._kernel(p)
            fid, mid = self._fid, self._mid
            kd, ks = kern.deriv, kern.step

            def df(t, y):
                return kd(fid, t, y)

            if self._adaptive:
                rtol, atol = self.rtol, self.atol

                def st(t, y, h, k1):
                    return ks(mid, fid, t, y, h, k1, rtol, atol)
            else:
                def st(t, y, h, k1):
                    return ks(mid, fid, t, y, h, k1)
        else:
            d, f, step = self._df, self._f, self._step

            def df(t, y):
                return d(t, y, p)

            if self._adaptive:
                norm = self._error_norm

                def st(t, y, h, k1):
                    yn, kl, err = step(f, t, y, h, p, k1)
                    return yn, kl, norm(y, yn, err), d(t + h, yn, p)[1]
            else:
                def st(t, y, h, k1):
                    return step(f, t, y, h, p, k1)
        self._ops_cache[id(p)] = self._last_ops = (p, df, st, kern)  # p kept alive: its id stays unique
        return df, st

    def run_plain(self, state: FlightState, t_limit: float = math.inf, inputs: Inputs = _NO_INPUTS,
                  watch_altitude_m: float | None = None, record=None, max_steps: int = 1 << 30,
                  t_stop: float | None = None, brakes=None) -> tuple[int, FlightState]:
        """As many consecutive plain steps from ``state`` as the compiled kernel takes in one call:
        the steps :meth:`step` would take, their states equal to its states.  Returns (number of
        steps, last state); (0, state) when there is no kernel or nothing plain to take.

        Plain means inside one stage segment, with these inputs, and no event: the loop stops before
        a step holding liftoff, rail exit, apogee, landing or the watched altitude's crossing, and
        after one reaching the segment's end or t_limit, so the caller's next :meth:`step` takes
        what is special.  record: an ``array.array('d')`` that receives each step's trajectory row
        (:attr:`row_fields`: ROW_FIELDS, with attitude ROW_FIELDS_ATTITUDE), or None.  t_stop: stop
        once a step ends at or after it (s; default t_limit), for a caller that treats t_limit as
        reached a little before it.  brakes: a compiled air-brake controller
        (flight.airbrakes' kernel_brakes()) the kernel samples at its instants between the steps,
        the level it sets flown at once; the last state's params are then those of the inputs with
        the controller's last level.
        """
        p = state.params
        if not self.accelerated or state.landed or state.k1 is None:
            return 0, state
        if _stale(p, inputs):
            # New inputs (a controller's sample): the rates at the state under them, as step()
            # computes them first; the plain steps from there are the kernel's.
            p = self._make_params(state, inputs)
            k1, fr = self._ops(p)[0](state.t, state.y)
            state = state._replace(k1=k1, fr=fr, params=p)
        else:
            self._ops(p)
        seg_i = state.segment
        seg = self.model.segments[seg_i]
        out = self._last_ops[3].run(
            self._mid, self._fid, state.t, state.y, state.k1, state.fr, state.h_next_s, seg.t_end_s, t_limit,
            t_limit if t_stop is None else t_stop, seg.knots, self.dt_s or 0.0, self.rtol, self.atol, state.moved,
            state.past_apogee, math.nan if watch_altitude_m is None else watch_altitude_m, state.max_altitude_m,
            self._rail_len, self._ls, seg_i, max_steps, record, brakes)
        if out is None:
            return 0, state
        n, (t, y, ma, hn, k, fr) = out
        if brakes is not None:
            level = brakes.state()[0]
            if level != getattr(inputs, "airbrake_level", 0.0):
                # the kernel's rates are for the controller's last level: so are the params
                i = inputs
                p = self._make_params(state, Inputs(i.wind_speed_m_s, i.chute_cd_area_m2, i.wind_east_m_s,
                                                    i.wind_north_m_s, level))
        return n, tuple.__new__(FlightState, (t, y, seg_i, state.on_rail, state.moved, state.past_apogee, False, True,
                                              ma, hn, k, fr, p))

    def forces_at(self, state: FlightState, inputs: Inputs = _NO_INPUTS) -> tuple:
        """The forces tuple (core.model.forces: ax, ay, mdot, thrust, cd, mach, q, ac) at a state under
        these inputs: the state's cache when it was made for them (a trajectory row's numbers)."""
        if state.fr is not None and not _stale(state.params, inputs):
            return state.fr
        return self._rates(state, inputs)[1]

    def _rates(self, state: FlightState, inputs: Inputs):
        """(k1, forces, params) at the state, from its cache when valid for these inputs."""
        p = state.params
        if _stale(p, inputs):
            p = self._make_params(state, inputs)
            k1, fr = self._ops(p)[0](state.t, state.y)
            return k1, fr, p
        return state.k1, state.fr, p

    # -- outputs ---------------------------------------------------------------
    def outputs(self, state: FlightState, inputs: Inputs = _NO_INPUTS) -> Outputs:
        """Derived outputs from the same force function as the equations of motion."""
        fr = self.forces_at(state, inputs)
        ax, ay, _, thrust, cd, mach, q, ac = fr[:8]
        vx, vy, vc, x, h, c, m = kinematics(self.frame, state.y)
        sa, ca = self._heading_sc  # core.model.east_north_from_plane, with the heading's sine and cosine kept
        temp, pres = air_at(self.model, h)
        speed = math.sqrt(vx * vx + vy * vy + vc * vc)
        if speed > 0.0:
            angle = math.atan2(vy, math.hypot(vx, vc)) if vc else math.atan2(vy, vx)
        else:
            angle = self.model.launch_angle_rad
        p = state.params if not _stale(state.params, inputs) else self._make_params(state, inputs)
        if self.attitude:
            alpha = fr[8]
            pitch, yaw = axis_angles(self.model.heading_rad, *state.y[7:10])
        else:
            alpha, pitch, yaw = path_angle_of_attack(self.model, state.t, m, vx, vy, vc, h, p, state.on_rail)
        if state.landed and state.lifted_off:
            # On the ground: at rest (the state keeps the impact velocity for the record only).
            return tuple.__new__(Outputs, (state.t, x, h, 0.0, 0.0, 0.0, 0.0, m, thrust, cd, 0.0, 0.0, 0.0,
                                           self._stages[state.segment], Phase.LANDED, c, 0.0,
                                           x * sa + c * ca, x * ca - c * sa, 0.0, 0.0, 0.0, 0.0, pres, temp,
                                           0.0, pitch, yaw))
        sf = axial_specific_force(ax, ay, ac, gravity_m_s2(self.model, h), vx, vy, vc, speed, self._rail_cs,
                                  state.on_rail, state.past_apogee)
        # tuple.__new__: hosts read one per communication step, the NamedTuple constructor is slower
        return tuple.__new__(Outputs, (state.t, x, h, vx, vy, speed, angle, m, thrust, cd, mach, q,
                                       math.sqrt(ax * ax + ay * ay + ac * ac), self._stages[state.segment],
                                       self.phase(state, thrust), c, vc, x * sa + c * ca, x * ca - c * sa,
                                       vx * sa + vc * ca, vx * ca - vc * sa, vy, sf, pres, temp, alpha, pitch, yaw))

    def phase(self, state: FlightState, thrust_n: float) -> Phase:
        if state.landed:
            return Phase.LANDED if state.lifted_off else Phase.PAD
        if state.on_rail:
            return Phase.RAIL if state.moved else Phase.PAD
        if state.past_apogee:
            return Phase.DESCENT
        return Phase.POWERED if thrust_n > 0.0 else Phase.COAST

    # -- stepping --------------------------------------------------------------
    def _event(self, kind: EventKind, state: FlightState) -> FlightEvent:
        vx, vy, vc, x, h, c, m = kinematics(self.frame, state.y)
        east, north = east_north_from_plane(self.model.heading_rad, x, c)
        return FlightEvent(kind, state.t, self.model.segments[state.segment].stage, x, h, vx, vy, m,
                           c, vc, east, north)

    def _refresh(self, state: FlightState, inputs: Inputs) -> FlightState:
        """Recompute the state's cached derivative and forces after a jump or mode change."""
        p = self._make_params(state, inputs)
        k1, fr = self._ops(p)[0](state.t, state.y)
        return state._replace(k1=k1, fr=fr, params=p)

    def _transition(self, state: FlightState, inputs: Inputs) -> tuple[FlightState, list[FlightEvent]]:
        """Cross a stage-schedule boundary: mass and area jump, events recorded."""
        segs = self.model.segments
        nxt = segs[state.segment + 1]
        # Mass is reset to the schedule's exact value: the dry mass at burnout, the upper
        # stack at separation (thesis eq. 3.3), so no quadrature error carries over.
        y = state.y[:4] + (nxt.mass_start_kg,) + state.y[5:]
        new = self._refresh(state._replace(y=y, segment=state.segment + 1), inputs)
        events = [self._event(EventKind(k), new) for k in (nxt.start_event or "").split("+") if k]
        if new.on_rail and not new.moved and segs[state.segment].kind == "burn":
            # The motor burnt out and the rocket never moved: it stays on the pad.
            new = new._replace(landed=True, lifted_off=False)
            events.append(self._event(EventKind.NO_LIFTOFF, new))
        return new, events

    def _g_liftoff(self, t: float, y, p: Params) -> float:
        """Net along-rail acceleration of the resting rocket (m/s^2): >= 0 once thrust beats weight."""
        m = y[4]
        return motor_thrust(p, t) / m - G0_M_S2 * p.rail_sin

    def _g_leave(self, t: float, y, p: Params) -> float:
        """Distance travelled along the rail beyond its length (m): >= 0 once the rail is left."""
        return y[2] * p.rail_cos + y[3] * p.rail_sin - self._rail_len  # y[2], y[3]: x, h in both frames

    def _g_rail(self, t: float, y, p: Params) -> float:
        """>= 0 once the rail length is travelled and the speed exceeds Vcr (thesis eq. 2.4)."""
        vx, vy, x, h, m = to_xy(self.frame, y)
        travelled = x * p.rail_cos + h * p.rail_sin
        vcr = critical_velocity(motor_thrust(p, t), m, self._ls)
        return min(travelled - self._rail_len, vx * p.rail_cos + vy * p.rail_sin - vcr)

    def event_at(self, kind: EventKind, state: FlightState) -> FlightEvent:
        """A typed event stamped with a state (for event kinds decided outside the stepper)."""
        return self._event(kind, state)

    def step(self, state: FlightState, t_limit: float = math.inf,
             inputs: Inputs = _NO_INPUTS, watch_altitude_m: float | None = None
             ) -> tuple[FlightState, list[FlightEvent]]:
        """One internal step (or one stage-schedule transition) from ``state``; never past t_limit.

        watch_altitude_m: an altitude AGL (m) whose crossing on the way down (after apogee) ends
        the step exactly there with an ALTITUDE_TRIGGER event (a main parachute's trigger).
        """
        if state.landed:
            return state, []
        seg = self.model.segments[state.segment]
        t = state.t
        if t >= seg.t_end_s:
            return self._transition(state, inputs)
        p = state.params
        if _stale(p, inputs):
            p = self._make_params(state, inputs)
            df, st = self._ops(p)
            k1, fr = df(t, state.y)
        else:
            k1, fr = state.k1, state.fr
            df, st = self._ops(p)
        y = state.y
        if self._pp and not state.on_rail and fr[7] != 0.0:
            vh = y[0] * math.cos(y[1])
            if -_V_HOLD < vh < _V_HOLD and (y[0] > _V_HOLD or y[0] < -_V_HOLD):
                y, k1 = self._align_heading(t, y, fr, df)
        t_cap = seg.t_end_s if seg.t_end_s < t_limit else t_limit
        knots = seg.knots
        if knots:
            # Thrust-curve knots are kinks of the right-hand side: end a step on each.
            i = bisect_right(knots, t + 1e-12 * (t if t > 1.0 else 1.0))
            if i < len(knots) and knots[i] < t_cap:
                t_cap = knots[i]
        h_next = state.h_next_s
        # The derivative at the new state is the next step's k1 and gives the outputs' forces
        # (rk45 has them from its last stage).
        if self._adaptive:
            h, yn, h_next, k_new, fr_new = self._adaptive_step(st, t, y, k1, t_cap, h_next)
            t_new = t + h
        else:
            dt = self.dt_s
            t_grid = (int(t / dt + 1e-7) + 1) * dt
            if t_grid - t < 1e-9 * dt:
                t_grid += dt
            h = (t_grid if t_grid < t_cap else t_cap) - t
            yn = st(t, y, h, k1)[0]
            t_new = t + h
            k_new, fr_new = df(t_new, yn)

        # State events inside (t, t + h]; the earliest ends the step there.  k[3] is dz/dt,
        # the vertical velocity, in both frames.
        fired = None
        liftoff_now = None
        moved = state.moved
        if state.on_rail and not moved:
            if k_new[2] * p.rail_cos + k_new[3] * p.rail_sin <= 0.0:
                # Still held on the pad (thrust below weight): only propellant changes.
                yn = y[:4] + (yn[4],) + y[5:]
                k_new, fr_new = df(t_new, yn)
            else:
                moved = True
                g0 = self._g_liftoff(t, y, p)
                if g0 < 0.0:
                    # Thrust overcame weight inside the step: locate that instant; until
                    # then the rocket rests, so the state there is at rest with its mass.
                    hc, yc = self._locate(st, self._g_liftoff, t, y, h, p, k1, g0,
                                          self._g_liftoff(t_new, yn, p), yn, k_new, _G_LIFTOFF)
                    fired = (EventKind.LIFTOFF, hc, y[:4] + (yc[4],) + y[5:])
                else:
                    # Euler: at rest at the step start, moving at its end; thrust beat weight at t.
                    vx, vy, x, hh, m = to_xy(self.frame, y)
                    liftoff_now = FlightEvent(EventKind.LIFTOFF, t, seg.stage, x, hh, vx, vy, m)
        elif state.on_rail:
            l0 = self._g_leave(t, y, p)
            l1 = self._g_leave(t_new, yn, p)
            if l0 < 0.0 <= l1:
                # The rail is left inside the step; the hold (if any) goes on from there.
                fired = (EventKind.RAIL_EXIT,) + self._locate(st, self._g_leave, t, y, h, p, k1, l0, l1, yn, k_new,
                                                              _G_LEAVE)
            else:
                g1 = self._g_rail(t_new, yn, p)
                if g1 >= 0.0:
                    g0 = self._g_rail(t, y, p)
                    fired = (EventKind.HOLD_END, 0.0, y) if g0 >= 0.0 else \
                        (EventKind.HOLD_END,) + self._locate(st, self._g_rail, t, y, h, p, k1, g0, g1, yn, k_new,
                                                             _G_RAIL)
        else:
            if not state.past_apogee and k1[3] > 0.0 and k_new[3] <= 0.0:
                fired = (EventKind.APOGEE,) + self._locate(st, self._vy, t, y, h, p, k1, k1[3], k_new[3],
                                                           yn, k_new, _G_APOGEE)
            if (watch_altitude_m is not None and state.past_apogee
                    and y[3] > watch_altitude_m >= yn[3]):
                def g_watch(t_, y_, p_, _w=watch_altitude_m):
                    return y_[3] - _w
                trig = (EventKind.ALTITUDE_TRIGGER,) + self._locate(st, g_watch, t, y, h, p, k1, g_watch(t, y, p),
                                                                    g_watch(t_new, yn, p), yn, k_new, _G_WATCH,
                                                                    watch_altitude_m)
                if fired is None or trig[1] < fired[1]:
                    fired = trig
            if yn[3] < 0.0 <= y[3]:
                land = (EventKind.LANDING,) + self._locate(st, _altitude, t, y, h, p, k1, y[3], yn[3], yn, k_new,
                                                           _G_LANDING)
                if fired is None or land[1] < fired[1]:
                    fired = land
        if fired is not None:
            kind, h, yn = fired
            t_new = t + h
            k_new, fr_new = df(t_new, yn)
        if seg.t_end_s - t_new < 1e-12 * (t_new if t_new > 1.0 else 1.0):
            t_new = seg.t_end_s  # land exactly on the stage event
        alt = yn[3]
        new = _new_state((t_new, yn, state.segment, state.on_rail, moved, state.past_apogee, False, True,
                          alt if alt > state.max_altitude_m else state.max_altitude_m, h_next,
                          k_new, fr_new, p))
        if fired is None:
            if liftoff_now is None:
                return new, []
            if self._rail_len <= 0.0:
                return new, [liftoff_now, dataclasses.replace(liftoff_now, kind=EventKind.RAIL_EXIT)]
            return new, [liftoff_now]
        if kind is EventKind.LIFTOFF and self._rail_len <= 0.0:
            return new, [self._event(kind, new), self._event(EventKind.RAIL_EXIT, new)]
        if kind is EventKind.RAIL_EXIT:
            if self._g_rail(t_new, yn, p) < 0.0:
                return new, [self._event(kind, new)]  # held on: Vcr not reached yet
            # Vcr reached on the rail: the hold ends where the rail does (one step, one row).
            new = self._refresh(new._replace(on_rail=False), inputs)
            return new, [self._event(kind, new), self._event(EventKind.HOLD_END, new)]
        if kind is EventKind.LIFTOFF or kind is EventKind.ALTITUDE_TRIGGER:
            return new, [self._event(kind, new)]
        if kind is EventKind.HOLD_END:
            new = self._refresh(new._replace(on_rail=False), inputs)
        elif kind is EventKind.APOGEE:
            new = new._replace(past_apogee=True)
        else:
            y_land = yn[:3] + (0.0,) + yn[4:]  # located to ~1e-13 s; remove the residual
            new = self._refresh(new._replace(y=y_land, landed=True, past_apogee=True), inputs)
        return new, [self._event(kind, new)]

    def _error_norm(self, y, yn, err) -> float:
        """RMS of err / (atol + rtol max(|y|, |y_new|)) over the 5 planar quantities (as scipy's RK45),
        plus with attitude the axis' and the angular velocity's errors (added to the same sum).

        Each cross-range component joins its planar partner as a vector (xy: (u, w) and (x, c);
        pp: (theta, psi) and (x, c)), so the step control does not depend on the launch azimuth,
        and without cross-range motion the norm is the planar model's exactly.  With cross-range
        motion the horizontal position's error is measured against the distance from the pad
        (x, c and the altitude), and in xy the horizontal velocity's against the speed: a
        crosswind drifting a vertical launch a few metres would otherwise ask micrometres of the
        drift (1e-6 of it) and a third more steps, for nothing the trajectory shows.
        """
        rtol, atol = self.rtol, self.atol
        e = list(err[:5])
        a = list(y[:5])
        b = list(yn[:5])
        j = 0 if self.frame == "xy" else 1
        e[j], a[j], b[j] = _norm2(e[j], err[5]), _norm2(a[j], y[5]), _norm2(b[j], yn[5])
        e[2], a[2], b[2] = _norm2(e[2], err[6]), _norm2(a[2], y[6]), _norm2(b[2], yn[6])
        if y[5] or y[6] or yn[5] or yn[6]:
            a[2], b[2] = _norm2(a[2], y[3]), _norm2(b[2], yn[3])
            if j == 0:
                a[0], b[0] = _norm2(a[0], y[1]), _norm2(b[0], yn[1])
        if len(y) > 7:
            # Attitude: the axis' error as one vector against its unit length, the angular
            # velocity's as one vector against its magnitude (so the norm does not depend on the
            # axes).  They add to the planar sum, still divided by 5: with the axis at rest the
            # norm, hence every step, is the point mass' exactly.
            e.append(math.sqrt(err[7] * err[7] + err[8] * err[8] + err[9] * err[9]))
            a.append(1.0)
            b.append(1.0)
            e.append(math.sqrt(err[10] * err[10] + err[11] * err[11] + err[12] * err[12]))
            a.append(math.sqrt(y[10] * y[10] + y[11] * y[11] + y[12] * y[12]))
            b.append(math.sqrt(yn[10] * yn[10] + yn[11] * yn[11] + yn[12] * yn[12]))
        acc = 0.0
        for ei, ai, bi in zip(e, a, b):
            sc = atol + rtol * (abs(ai) if abs(ai) > abs(bi) else abs(bi))
            acc += (ei / sc) ** 2
        return math.sqrt(acc / 5.0)

    def _align_heading(self, t, y, fr, df):
        """pp frame, flying vertically: the heading angle is undefined there, so point it along the
        horizontal acceleration (a crosswind acting on a vertical launch).  The state is the same
        motion in other coordinates; without a cross-range force nothing changes.  fr: the forces
        at (t, y)."""
        ax, ac = fr[0], fr[7]
        cp, sp = math.cos(y[5]), math.sin(y[5])
        if ac * cp - ax * sp == 0.0:
            return y, df(t, y)[0]
        y = y[:5] + (math.atan2(ac, ax),) + y[6:]
        return y, df(t, y)[0]

    def _adaptive_step(self, st, t, y, k1, t_cap, h):
        """Dormand-Prince step with error control (RMS norm, as scipy).

        Returns (h, y_new, h_next, derivative at y_new, forces at y_new)."""
        if not h:
            h = self._initial_step(t, y, k1)
        if self.dt_s is not None and h > self.dt_s:
            h = self.dt_s
        while True:
            clipped = t + h >= t_cap
            h_try = t_cap - t if clipped else h
            yn, k_last, norm, fr = st(t, y, h_try, k1)
            if norm <= 1.0:
                factor = 10.0 if norm == 0.0 else min(10.0, 0.9 * norm ** -0.2)
                # A step shortened to land on a stage event says nothing against the longer one.
                return h_try, yn, max(h_try * factor, h if clipped else 0.0), k_last, fr
            h = h_try * max(0.2, 0.9 * norm ** -0.2)
            if h < 1e-12 * max(1.0, abs(t)):
                raise ArithmeticError(f"rk45 step size underflow at t = {t} s")

    def advance(self, state: FlightState, t_target: float,
                inputs: Inputs = _NO_INPUTS, watch_altitude_m: float | None = None
                ) -> tuple[FlightState, list[FlightEvent]]:
        """Step until t_target (or landing); stage transitions due at t_target are applied.
        With watch_altitude_m, stop early at its crossing (see :meth:`step`)."""
        events: list[FlightEvent] = []
        segs = self.model.segments
        plain = self.run_plain if self.accelerated else None
        while not state.landed:
            if state.t >= t_target and state.t < segs[state.segment].t_end_s:
                break
            if plain is not None:
                n, state = plain(state, t_target, inputs, watch_altitude_m)
                if n:
                    continue
            state, ev = self.step(state, t_target, inputs, watch_altitude_m)
            if ev:
                events.extend(ev)
                if any(e.kind is EventKind.ALTITUDE_TRIGGER for e in ev):
                    break
        return state, events

    def _locate(self, st, g, t, y, h, p, k1, g0, g1, yn, kn, kind: int = -1, watch_m: float = 0.0):
        """First time in (t, t+h] where g has left g0's side; returns (step length, state there).

        "Left" means g >= 0 when g0 < 0, g <= 0 when g0 > 0 and g < 0 when g0 == 0.
        The root is first found on the cubic Hermite interpolant of the step (no model
        evaluations), then bracketed tightly and polished by Illinois false position on the
        method's own steps of trial length, so the located state is the method's state.
        kind: g's number in the compiled kernel (_G_LIFTOFF ...), which then does the same search
        in C (tests/unit/test_kernel.py); -1 for a g it does not know.
        """
        if kind >= 0 and self.accelerated:
            self._ops(p)
            return self._last_ops[3].locate(kind, self._mid, self._fid, t, y, h, k1, g0, g1, yn, kn,
                                            self._rail_len, self._ls, watch_m)
        if g0 < 0.0:
            after = lambda v: v >= 0.0  # noqa: E731
        elif g0 > 0.0:
            after = lambda v: v <= 0.0  # noqa: E731
        else:
            after = lambda v: v < 0.0  # noqa: E731

        # The interpolant only guesses the root (the true steps then find it): its planar
        # components suffice, the cross-range pair is taken from the step's start.
        y5, k5, yn5, kn5, tail = y[:5], k1[:5], yn[:5], kn[:5], y[5:]

        def hermite(c):
            s_ = c / h
            s2, s3 = s_ * s_, s_ * s_ * s_
            h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s_) * h, -2 * s3 + 3 * s2, (s3 - s2) * h
            return tuple([h00 * a + h10 * fa + h01 * b + h11 * fb for a, fa, b, fb in zip(y5, k5, yn5, kn5)]) + tail

        def g_herm(c):
            return g(t + c, hermite(c), p)

        def true_g(c):
            yc = st(t, y, c, k1)[0]
            return g(t + c, yc, p), yc

        tol = 1e-13 * max(1.0, abs(t))
        c0 = _illinois(lambda c: (g_herm(c), None), 0.0, h, g0, g1, after, 1e-7 * h)[0]
        # One true evaluation there, then a Newton step on the interpolant's slope as the first
        # trial of the true search: both are close, so the search needs a few steps only.
        gc0, yc0 = true_g(c0)
        a, ga, b, gb, yb = (0.0, g0, c0, gc0, yc0) if after(gc0) else (c0, gc0, h, g1, yn)
        eps = 1e-6 * h
        slope = (g_herm(min(h, c0 + eps)) - g_herm(max(0.0, c0 - eps))) / (min(h, c0 + eps) - max(0.0, c0 - eps))
        first = c0 - gc0 / slope if slope != 0.0 else None
        return _illinois(true_g, a, b, ga, gb, after, tol, yb, first)

    def _initial_step(self, t, y, k1) -> float:
        """Hairer-Norsett-Wanner starting step (as scipy's select_initial_step, first guess)."""
        d0 = math.sqrt(sum((a / (self.atol + self.rtol * abs(a))) ** 2 for a in y) / 5.0)
        d1 = math.sqrt(sum((k / (self.atol + self.rtol * abs(a))) ** 2 for a, k in zip(y, k1)) / 5.0)
        h0 = 1e-6 if d0 < 1e-5 or d1 < 1e-5 else 0.01 * d0 / d1
        return min(max(h0, 1e-6), 1.0)
