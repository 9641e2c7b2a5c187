"""The flight model: vehicle, stage schedule and the pure equations of motion.

Standard library only.  All quantities SI: m, s, kg, N, Pa, rad.

Frames (thesis chapter 2.3):
- ``xy``: state (u, v, x, y, m) = horizontal and vertical velocity (m/s), range and
  altitude above ground (m), mass (kg); eqs. 2.18-2.31.
- ``pp``: velocity-aligned, state (V, theta, x, z, m) = speed (m/s), flight angle above
  the horizontal (rad), range and altitude (m), mass (kg); eqs. 2.5-2.17 and
  ode_func_pa_per.m.

Both frames evaluate the same force model (:func:`forces`), so derived outputs (Mach,
dynamic pressure, acceleration) come from one function.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import NamedTuple

from .atmosphere import (G0_M_S2, GAMMA_AIR, P0_PA, R0_GEOPOTENTIAL_M, R_AIR_J_KG_K, T0_K,
                         density_and_sound_speed as _atmosphere)
from .atmosphere import _TROPO_EXP

_R0 = R0_GEOPOTENTIAL_M
_T0 = T0_K
_INV_T0 = 1.0 / T0_K
_P0_RHO = P0_PA / R_AIR_J_KG_K
_A_K = GAMMA_AIR * R_AIR_J_KG_K
from .tables import Table1D, ThrustCurve

#: Mean Earth radius, m (IUGG).  The thesis' Initial_Launch_Conditions.m has 6 376 000 m,
#: which matches no standard radius; the difference changes g by under 2e-6 at 10 km.
EARTH_RADIUS_M = 6371000.0

FRAMES = ("xy", "pp")


@dataclass(frozen=True)
class Stage:
    """One stage, counted from the bottom (stage 1 burns first).

    diameter_m: body diameter giving the reference area pi d^2 / 4 (thesis eq. 3.1), m.
    structure_mass_kg: everything but propellant (airframe, casing, payload), kg.
    propellant_mass_kg: burnt in proportion to delivered impulse, kg.
    thrust: thrust curve against time since this stage's ignition.
    separation_delay_s: burnout to separation (thesis tadd, 3 s), s.
    ignition_delay_s: separation to the next stage's ignition (thesis twait, 3 s), s.
    """

    diameter_m: float
    structure_mass_kg: float
    propellant_mass_kg: float
    thrust: ThrustCurve
    separation_delay_s: float = 3.0
    ignition_delay_s: float = 3.0

    @property
    def area_m2(self) -> float:
        return math.pi / 4.0 * self.diameter_m ** 2


@dataclass(frozen=True)
class Segment:
    """A span of the stage schedule over which the dynamics are smooth.

    kind: 'burn' (a motor burning), 'coast' (burnt out, not yet separated),
    'wait' (separated, next stage not yet lit) or 'final' (last stage burnt out).
    """

    kind: str
    t_start_s: float
    t_end_s: float
    stage: int  # 1-based stage whose motor burns or which is the bottom of the stack
    area_m2: float
    mass_start_kg: float
    motor: ThrustCurve | None
    t_ignition_s: float
    propellant_per_impulse_kg_ns: float  # propellant mass / total impulse, kg/(N s)
    start_event: str | None  # event that opens this segment
    knots: tuple[float, ...] = ()  # interior thrust-curve knots (absolute s): steps end on them too


@dataclass(frozen=True)
class FlightModel:
    """A fully specified flight: vehicle, drag, launch and environment (no simulation runs here).

    launch_angle_rad is the angle after rod deflection, from the horizontal.
    drag: Cd against Mach (a one-point table for constant Cd); with drag_power_on, the
    power-off table, and drag_power_on applies while a motor burns (switched at burnout).
    structure_length_m: the rocket's length for the critical-velocity rule (0: none).
    gravity: 'inverse-square' (g0 (RE/(RE+h))^2, thesis eq. 3.19) or 'constant' (g0).
    """

    stages: tuple[Stage, ...]
    drag: Table1D
    launch_angle_rad: float
    rail_length_m: float
    structure_length_m: float
    site_elevation_m: float = 0.0
    cd_scale: float = 1.0
    thrust_scale: float = 1.0
    drag_enabled: bool = True
    gravity: str = "inverse-square"
    drag_power_on: Table1D | None = None
    segments: tuple[Segment, ...] = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "segments", build_schedule(self.stages))

    @property
    def liftoff_mass_kg(self) -> float:
        return sum(s.structure_mass_kg + s.propellant_mass_kg for s in self.stages)


def build_schedule(stages: tuple[Stage, ...]) -> tuple[Segment, ...]:
    """Stage schedule of the thesis' Mass.m, Thrust.m and Area.m (eqs. 3.3-3.7).

    Stage k ignites, burns for its burn time, coasts separation_delay_s, separates
    (its structure and area are dropped, mass drops to the stack above, eq. 3.3),
    then the next stage ignites ignition_delay_s later.
    """
    segs: list[Segment] = []
    n = len(stages)
    t = 0.0
    for k, st in enumerate(stages):
        stack_mass = sum(s.structure_mass_kg + s.propellant_mass_kg for s in stages[k:])
        impulse = st.thrust.total_impulse_ns
        ppi = st.propellant_mass_kg / impulse if impulse > 0 else 0.0
        burnout = t + st.thrust.burn_time_s
        knots = tuple(t + tk for tk in st.thrust.t[1:-1])
        segs.append(Segment("burn", t, burnout, k + 1, st.area_m2, stack_mass, st.thrust, t, ppi, "ignition",
                            knots))
        dry = stack_mass - st.propellant_mass_kg
        if k == n - 1:
            segs.append(Segment("final", burnout, math.inf, k + 1, st.area_m2, dry, None, t, 0.0, "burnout"))
            break
        sep = burnout + st.separation_delay_s
        segs.append(Segment("coast", burnout, sep, k + 1, st.area_m2, dry, None, t, 0.0, "burnout"))
        nxt = sep + st.ignition_delay_s
        upper = stages[k + 1]
        upper_mass = stack_mass - st.structure_mass_kg - st.propellant_mass_kg
        segs.append(Segment("wait", sep, nxt, k + 2, upper.area_m2, upper_mass, None, t, 0.0, "separation"))
        t = nxt
    # Zero-length spans (a delay of 0 s) carry no dynamics; keep their events on the next span.
    out: list[Segment] = []
    pending: list[str] = []
    for s in segs:
        if s.t_end_s <= s.t_start_s:
            if s.start_event:
                pending.append(s.start_event)
            continue
        if pending:
            ev = "+".join(pending + ([s.start_event] if s.start_event else []))
            s = Segment(s.kind, s.t_start_s, s.t_end_s, s.stage, s.area_m2, s.mass_start_kg, s.motor,
                        s.t_ignition_s, s.propellant_per_impulse_kg_ns, ev, s.knots)
            pending = []
        out.append(s)
    return tuple(out)


class Params(NamedTuple):
    """Everything the equations of motion need over one smooth span (one segment, rail or free).

    A NamedTuple so that :func:`forces` unpacks it in one operation (it runs ~10^5 times a flight).
    motor_t/motor_f: thrust-curve knots (s since ignition, N), empty when no motor burns.
    drag_mach/drag_cd: Cd table knots; a single knot is a constant Cd.
    wind_speed_m_s: horizontal wind along +x, m/s (drag acts on the air-relative velocity).
    extra_cd_area_m2: drag area of a deployed recovery device, m^2.
    """

    on_rail: bool
    motor_t: tuple
    motor_f: tuple
    t_ignition_s: float
    thrust_scale: float
    propellant_per_impulse_kg_ns: float
    drag_mach: tuple
    drag_cd: tuple
    cd_scale: float
    area_m2: float
    extra_cd_area_m2: float
    wind_speed_m_s: float
    site_elevation_m: float
    rail_cos: float
    rail_sin: float
    constant_gravity: bool
    drag_enabled: bool


def make_params(model: FlightModel, seg: Segment, on_rail: bool,
                wind_speed_m_s: float = 0.0, extra_cd_area_m2: float = 0.0) -> Params:
    motor = seg.motor
    drag = model.drag_power_on if (seg.kind == "burn" and model.drag_power_on is not None) else model.drag
    return Params(
        on_rail, motor.t if motor else (), motor.thrust if motor else (), seg.t_ignition_s,
        model.thrust_scale, seg.propellant_per_impulse_kg_ns, drag.x, drag.y,
        model.cd_scale, seg.area_m2, extra_cd_area_m2, wind_speed_m_s, model.site_elevation_m,
        math.cos(model.launch_angle_rad), math.sin(model.launch_angle_rad),
        model.gravity == "constant", model.drag_enabled,
    )


def motor_thrust(p: Params, t: float) -> float:
    """Scaled thrust (N) of the burning motor at time t (s) under params p."""
    mt = p.motor_t
    if not mt:
        return 0.0
    tau = t - p.t_ignition_s
    return _interp_zero(mt, p.motor_f, tau) * p.thrust_scale


def _interp_zero(xs, ys, x):
    # Linear interpolation, zero outside the knots (thrust curves).
    if x < xs[0] or x > xs[-1]:
        return 0.0
    i = _bisect(xs, x)
    if i >= len(xs):
        return ys[-1]
    x0 = xs[i - 1]
    y0 = ys[i - 1]
    return y0 + (ys[i] - y0) * (x - x0) / (xs[i] - x0)


_sqrt = math.sqrt
_bisect = bisect_right


def forces(t: float, m: float, vx: float, vy: float, h: float, p: Params):
    """Accelerations and aerodynamic quantities at one instant.

    Inputs: time s, mass kg, ground velocity components m/s, altitude above ground m.
    Returns (ax, ay, mdot, thrust N, cd, mach, dynamic pressure Pa), ax/ay in m/s^2,
    mdot in kg/s (propellant burnt, >= 0).

    Thrust acts along the air-relative velocity (the point mass weathercocks; with no
    wind this is the thesis' thrust along the flight path), on the rail along the rail.
    Drag D = q Cd A (thesis eq. 2.7) opposes the air-relative velocity; Cd is the
    table interpolated linearly in Mach, held constant past its ends.  Gravity is
    g0 (RE / (RE + z))^2 (thesis eq. 3.19).  On the rail the rocket moves along it
    only and never slides back down (no sinking on the pad).
    """
    (on_rail, mt, mf, t_ig, thrust_scale, ppi, dm, dc, cd_scale, area, cda_extra, wind, site,
     c0, s0, const_g, drag_on) = p
    if mt:
        tau = t - t_ig
        if tau < mt[0] or tau > mt[-1]:
            f = 0.0
        elif len(mt) == 2:
            f = mf[0] + (mf[1] - mf[0]) * (tau - mt[0]) / (mt[1] - mt[0])
        else:
            f = _interp_zero(mt, mf, tau)
        thrust = f * thrust_scale
        mdot = f * ppi
    else:
        thrust = mdot = 0.0
    z = site + h
    if const_g:
        g = G0_M_S2
    else:
        r = EARTH_RADIUS_M / (EARTH_RADIUS_M + z)
        g = G0_M_S2 * r * r
    vax = vx - wind
    va = _sqrt(vax * vax + vy * vy)
    if drag_on:
        # US 1976 atmosphere; its first layer written out here because this is the hot path
        # (same formula as atmosphere.temperature_pressure, checked by the unit tests).
        hg = _R0 * z / (_R0 + z)
        if 0.0 <= hg < 11000.0:
            temp = _T0 - 0.0065 * hg
            rho = _P0_RHO * (temp * _INV_T0) ** _TROPO_EXP / temp
            a = _sqrt(_A_K * temp)
        else:
            rho, a = _atmosphere(z)
        mach = va / a
        if mach <= dm[0]:
            cd = dc[0]
        elif mach >= dm[-1]:
            cd = dc[-1]
        else:
            i = _bisect(dm, mach)
            m0 = dm[i - 1]
            cd = dc[i - 1] + (dc[i] - dc[i - 1]) * (mach - m0) / (dm[i] - m0)
        cd *= cd_scale
        q = 0.5 * rho * va * va
        k = q * (cd * area + cda_extra) / (m * va) if va > 0.0 else 0.0
    else:
        mach = cd = q = k = 0.0
    if on_rail:
        a_along = thrust / m - k * (vax * c0 + vy * s0) - g * s0
        if a_along < 0.0 and vx * c0 + vy * s0 <= 0.0:
            a_along = 0.0
        return a_along * c0, a_along * s0, mdot, thrust, cd, mach, q
    if thrust != 0.0:
        if va > 0.0:
            tm = thrust / (m * va)
            return tm * vax - k * vax, tm * vy - k * vy - g, mdot, thrust, cd, mach, q
        return thrust / m * c0, thrust / m * s0 - g, mdot, thrust, cd, mach, q
    return -k * vax, -k * vy - g, mdot, thrust, cd, mach, q


def gravity_m_s2(model: FlightModel, h: float) -> float:
    """Gravity at altitude h AGL (m) of a model, m/s^2 (the same law as :func:`forces`)."""
    if model.gravity == "constant":
        return G0_M_S2
    r = EARTH_RADIUS_M / (EARTH_RADIUS_M + model.site_elevation_m + h)
    return G0_M_S2 * r * r


def derivatives_xy(t: float, y, p: Params):
    """x-y frame: d/dt (u, v, x, y, m) = (ax, ay, u, v, -mdot) (thesis eqs. 2.27-2.31)."""
    u, v, _, h, m = y
    fr = forces(t, m, u, v, h, p)
    return fr[0], fr[1], u, v, -fr[2]


_cos = math.cos
_sin = math.sin
#: Below this speed (m/s) the pp flight angle is undefined (a vertical flight at apogee):
#: it is held rather than turned at (tiny)/(tiny) rates that stall the integrator.
_V_HOLD = 1e-6


def derivatives_pp(t: float, y, p: Params):
    """Parallel-perpendicular frame: d/dt (V, theta, x, z, m) (thesis eqs. 2.14-2.17).

    dV/dt = a . e_V and dtheta/dt = (a . e_n) / V with e_V = (cos theta, sin theta),
    e_n = (-sin theta, cos theta); with no wind these reduce to the thesis'
    dV/dt = T/m - D/m - g sin(theta), dtheta/dt = -g cos(theta) / V.  On the rail
    theta is held (the launch-rail hold, thesis section 2.2.1), and also at speeds below
    1 um/s, where the angle is undefined.
    """
    speed, theta, _, h, m = y
    c = _cos(theta)
    s = _sin(theta)
    vx = speed * c
    vy = speed * s
    ax, ay, mdot, _, _, _, _ = forces(t, m, vx, vy, h, p)
    if p.on_rail or -_V_HOLD < speed < _V_HOLD:
        return ax * c + ay * s, 0.0, vx, vy, -mdot
    return ax * c + ay * s, (ay * c - ax * s) / speed, vx, vy, -mdot


def _pp_rates(speed, c, s, vx, vy, fr, on_rail):
    ax = fr[0]
    ay = fr[1]
    dtheta = 0.0 if on_rail or -_V_HOLD < speed < _V_HOLD else (ay * c - ax * s) / speed
    return ax * c + ay * s, dtheta, vx, vy, -fr[2]


def derivatives_and_forces_xy(t: float, y, p: Params):
    """(d/dt state, forces tuple) in the x-y frame: the stepper keeps both for the outputs."""
    u, v, _, h, m = y
    fr = forces(t, m, u, v, h, p)
    return (fr[0], fr[1], u, v, -fr[2]), fr


def derivatives_and_forces_pp(t: float, y, p: Params):
    """(d/dt state, forces tuple) in the parallel-perpendicular frame."""
    speed, theta, _, h, m = y
    c = _cos(theta)
    s = _sin(theta)
    vx = speed * c
    vy = speed * s
    fr = forces(t, m, vx, vy, h, p)
    return _pp_rates(speed, c, s, vx, vy, fr, p.on_rail), fr


DERIVATIVES = {"xy": derivatives_xy, "pp": derivatives_pp}
DERIVATIVES_AND_FORCES = {"xy": derivatives_and_forces_xy, "pp": derivatives_and_forces_pp}


def to_xy(frame: str, y) -> tuple[float, float, float, float, float]:
    """(vx, vy, x, altitude, mass) of a state in either frame."""
    if frame == "xy":
        return y[0], y[1], y[2], y[3], y[4]
    speed, theta = y[0], y[1]
    return speed * math.cos(theta), speed * math.sin(theta), y[2], y[3], y[4]


def from_xy(frame: str, vx: float, vy: float, x: float, h: float, m: float, theta_hint: float):
    """State of a frame from x-y quantities; theta_hint is used when the speed is zero."""
    if frame == "xy":
        return (vx, vy, x, h, m)
    speed = math.hypot(vx, vy)
    theta = math.atan2(vy, vx) if speed > 0.0 else theta_hint
    return (speed, theta, x, h, m)


def critical_velocity(thrust_n: float, mass_kg: float, structure_length_m: float) -> float:
    """Vcr = sqrt(2 (T/m) Ls), m/s (thesis eq. 2.4)."""
    return math.sqrt(max(0.0, 2.0 * thrust_n / mass_kg * structure_length_m))


def deflected_launch_angle_deg(angle_deg: float, liftoff_mass_kg: float, rod_length_m: float,
                               rod_radius_m: float, rod_modulus_pa: float = 1.93e11) -> float:
    """Launch angle after launch-rod deflection, deg (thesis eqs. 3.8-3.11, MaxDefl.m).

    I = pi r^4 / 4 (3.8); P = m g0 cos(theta) (3.9); delta = P L^2 / (2 E I) (3.10);
    theta_d = theta - delta (3.11).  The modulus default is MaxDefl.m's 1.93e11 Pa
    (stainless steel; the text's 1.96e11 is not what the program uses).
    Raises ValueError when the deflected angle would be negative.
    """
    inertia = 0.25 * math.pi * rod_radius_m ** 4
    load = math.cos(math.radians(angle_deg)) * liftoff_mass_kg * G0_M_S2
    delta_deg = math.degrees(load * rod_length_m ** 2 / (2.0 * rod_modulus_pa * inertia))
    out = angle_deg - delta_deg
    if out < 0.0:
        raise ValueError(
            f"launch-rod deflection of {delta_deg:.3g} deg makes the launch angle {angle_deg:g} deg negative "
            f"({out:.3g} deg); use a stiffer or shorter rod or a steeper angle")
    return out
