"""The flight model: vehicle, stage schedule and the pure equations of motion.

Standard library only.  All quantities SI: m, s, kg, N, Pa, rad.

The point mass moves in three dimensions, in the launch's own axes: x downrange along the
launch azimuth (heading_rad, clockwise from north), c cross-range (to the right of the
azimuth, i.e. towards heading + 90 deg) and the altitude above ground.  The thesis'
planar model is the case with no cross-range wind: c, its velocity and the heading angle
then stay exactly zero and every other number is the thesis' (the components are appended,
indices 0-4 keep their meaning).

Frames (thesis chapter 2.3):
- ``xy``: state (u, v, x, y, m, w, c) = horizontal and vertical velocity (m/s), range and
  altitude above ground (m), mass (kg), cross-range velocity (m/s) and position (m);
  eqs. 2.18-2.31 plus dw/dt = a_c, dc/dt = w.
- ``pp``: velocity-aligned, state (V, theta, x, z, m, psi, c) = speed (m/s), flight angle
  above the horizontal (rad), range and altitude (m), mass (kg), heading of the velocity
  relative to the launch azimuth (rad, positive to the right) and cross-range (m);
  eqs. 2.5-2.17 and ode_func_pa_per.m, with the heading equation
  dpsi/dt = (a . e_psi) / (V cos theta), e_psi = (-sin psi, cos psi, 0).

Both frames evaluate the same force model (:func:`forces`), so derived outputs (Mach,
dynamic pressure, acceleration) come from one function.  The air is the US 1976 standard
atmosphere written out in the hot path, or an :class:`~.atmosphere.AtmosphereTable` of the
day's weather (built once per flight by ``rocketfmu.environment``) with its wind profile.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass, field
from typing import NamedTuple

from .atmosphere import (G0_M_S2, GAMMA_AIR, P0_PA, R0_GEOPOTENTIAL_M, R_AIR_J_KG_K, T0_K, AtmosphereTable,
                         density_and_sound_speed as _atmosphere, temperature_pressure)
from .atmosphere import _TROPO_EXP

_R0 = R0_GEOPOTENTIAL_M
_T0 = T0_K
_INV_T0 = 1.0 / T0_K
_P0_RHO = P0_PA / R_AIR_J_KG_K
_A_K = GAMMA_AIR * R_AIR_J_KG_K
from .errors import ConfigError
from .tables import Table1D, Table2D, ThrustCurve

#: Mean Earth radius, m (IUGG).  The thesis' Initial_Launch_Conditions.m has 6 376 000 m,
#: which matches no standard radius; the difference changes g by under 2e-6 at 10 km.
EARTH_RADIUS_M = 6371000.0

FRAMES = ("xy", "pp")
#: Components of the state vector in both frames (see the module docstring).
N_STATE = 7


def plane_from_east_north(heading_rad: float, east: float, north: float) -> tuple[float, float]:
    """(along, cross) components of an east/north vector in the launch axes (heading clockwise
    from north; cross is towards heading + 90 deg)."""
    sa, ca = math.sin(heading_rad), math.cos(heading_rad)
    return east * sa + north * ca, east * ca - north * sa


def east_north_from_plane(heading_rad: float, along: float, cross: float) -> tuple[float, float]:
    """(east, north) of a vector given in the launch axes (the inverse of plane_from_east_north)."""
    sa, ca = math.sin(heading_rad), math.cos(heading_rad)
    return along * sa + cross * ca, along * ca - cross * sa


def constant_wind(speed_m_s: float, from_deg: float | None) -> tuple[float, float, float]:
    """(along the heading, east, north) m/s of a constant wind: without a direction, the thesis'
    planar wind along the launch heading (kept as 'along', so no cross-range component appears
    by rounding); with one, east/north of a wind blowing from from_deg."""
    if from_deg is None:
        return speed_m_s, 0.0, 0.0
    east, north = wind_from_direction(speed_m_s, from_deg)
    return 0.0, east, north


def wind_from_direction(speed_m_s: float, from_deg: float) -> tuple[float, float]:
    """(east, north) wind, m/s, of a wind of this speed blowing FROM from_deg (meteorological:
    clockwise from north; 270 = a westerly, blowing towards the east)."""
    d = math.radians(from_deg)
    return -speed_m_s * math.sin(d), -speed_m_s * math.cos(d)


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
class Attitude:
    """What the rocket's axis needs to turn under its aerodynamic moments (weathercocking).

    Positions are m from the nose tip.  The normal-force slopes are per radian, referred to
    reference_area_m2, summed over the rocket's lifting components i (nose, transitions, fins;
    Barrowman's method, aero.stability) as three Mach tables on the knots ``mach``:
    cn_alpha = S0 = sum CNa_i (1/rad), cn_alpha_x = S1 = sum CNa_i x_i (m/rad) and
    cn_alpha_x2 = S2 = sum CNa_i x_i^2 (m^2/rad), x_i each component's centre of pressure.  The CP is
    S1 / S0; about a CG at x_cg the restoring moment's arm is S1/S0 - x_cg and the damping sum
    sum CNa_i (x_i - x_cg)^2 = S2 - 2 x_cg S1 + x_cg^2 S0 (see core.model.forces_attitude).

    The mass layout: dry_mass_kg (everything but propellant, the stage's structure and motor
    casing) with its CG dry_cg_m and its transverse (pitch = yaw) moment of inertia
    dry_inertia_kg_m2 about that CG; the propellant's CG propellant_cg_m and its own transverse
    inertia per kg, propellant_gyration_m2 (m^2; L^2/12 + R^2/4 for a solid cylinder).  The CG and
    inertia follow the propellant burnt (the mass state) by the parallel-axis theorem.
    """

    mach: tuple
    cn_alpha: tuple
    cn_alpha_x: tuple
    cn_alpha_x2: tuple
    reference_area_m2: float
    dry_mass_kg: float
    dry_cg_m: float
    dry_inertia_kg_m2: float
    propellant_cg_m: float
    propellant_gyration_m2: float = 0.0

    def cg_and_inertia(self, mass_kg: float) -> tuple[float, float]:
        """(CG m from the nose tip, transverse inertia kg m^2 about it) with mass_kg aboard."""
        return _cg_inertia(self.params(), mass_kg)

    def params(self) -> tuple:
        """The tuple Params.att carries: (mach, S0, S1, S2, A_ref, m_dry, m_dry x_dry,
        I_dry + m_dry x_dry^2 (the dry mass' second moment about the nose tip), x_prop,
        k_prop + x_prop^2)."""
        md, xd = self.dry_mass_kg, self.dry_cg_m
        xp = self.propellant_cg_m
        return (tuple(self.mach), tuple(self.cn_alpha), tuple(self.cn_alpha_x), tuple(self.cn_alpha_x2),
                self.reference_area_m2, md, md * xd, self.dry_inertia_kg_m2 + md * xd * xd, xp,
                self.propellant_gyration_m2 + xp * xp)


def _cg_inertia(att: tuple, m: float) -> tuple[float, float]:
    # x_cg = (m_d x_d + m_p x_p) / m; I = J_d + m_p (k_p + x_p^2) - m x_cg^2 (parallel axes about the tip)
    mp = m - att[5]
    if mp < 0.0:
        mp = 0.0
    xcg = (att[6] + mp * att[8]) / m
    return xcg, att[7] + mp * att[9] - m * xcg * xcg


@dataclass(frozen=True)
class AirbrakeDrag:
    """Air brakes' drag coefficient against deployment level and Mach (issue 24).

    level: the deployment levels of the table's rows, ascending, 0 (closed) .. 1 (fully open);
    mach: its Mach knots, ascending; cd: the rows concatenated (len(level) * len(mach) values,
    row k the Cd at level[k] for every Mach), interpolated bilinearly, held past the ends;
    reference_area_m2: the area the Cd refers to, m^2; override: True when this Cd replaces the
    rocket's while the brakes are open (level > 0), False when it adds to it.  The level flown is an
    input (core.stepper.Inputs.airbrake_level), set by a controller between steps.
    """

    level: tuple
    mach: tuple
    cd: tuple
    reference_area_m2: float
    override: bool = False

    def __post_init__(self):
        lv = tuple(float(v) for v in self.level)
        mk = tuple(float(v) for v in self.mach)
        cd = tuple(float(v) for v in self.cd)
        problems = []
        if not lv or any(b <= a for a, b in zip(lv, lv[1:])):
            problems.append(f"level knots {lv} must be one or more, strictly ascending")
        if not mk or any(b <= a for a, b in zip(mk, mk[1:])):
            problems.append(f"Mach knots {mk} must be one or more, strictly ascending")
        if len(cd) != len(lv) * len(mk):
            problems.append(f"{len(cd)} Cd values, need len(level) * len(mach) = {len(lv) * len(mk)}")
        if not self.reference_area_m2 > 0.0:
            problems.append(f"reference_area_m2 = {self.reference_area_m2!r} must be > 0")
        if problems:
            raise ConfigError(problems, source="AirbrakeDrag")
        object.__setattr__(self, "level", lv)
        object.__setattr__(self, "mach", mk)
        object.__setattr__(self, "cd", cd)
        object.__setattr__(self, "reference_area_m2", float(self.reference_area_m2))
        object.__setattr__(self, "override", bool(self.override))

    def cd_at(self, level: float, mach: float) -> float:
        """The brakes' Cd (referred to reference_area_m2) at a deployment level and a Mach number:
        linear in Mach within the two rows about the level, then linear in the level; held past the
        ends of both (the same interpolation as the flight's, core.model._aero)."""
        return _cd_rows(self.mach, self.cd, self.level, mach, level)

    def params(self, level: float) -> tuple | None:
        """Params.brake at a deployment level: None when closed (level <= 0, or NaN), else
        (level knots, Mach knots, Cd rows concatenated, A_brake m^2, override, level)."""
        if not level > 0.0:
            return None
        return (self.level, self.mach, self.cd, self.reference_area_m2, self.override, float(level))


@dataclass(frozen=True)
class FlightModel:
    """A fully specified flight: vehicle, drag, launch and environment (no simulation runs here).

    launch_angle_rad is the angle after rod deflection, from the horizontal.
    drag: Cd against Mach (a one-point table for constant Cd), or against Mach and altitude
    (Table2D, from geometry: each altitude's Reynolds numbers); with drag_power_on, the
    power-off table, and drag_power_on applies while a motor burns (switched at burnout).
    structure_length_m: the rocket's length for the critical-velocity rule (0: none).
    gravity: 'inverse-square' (g0 (RE/(RE+h))^2, thesis eq. 3.19) or 'constant' (g0).
    heading_rad: the launch azimuth, rad clockwise from north (x points there).
    atmosphere: the day's air as a table (None: US 1976 standard, no wind of its own).
    wind_along_m_s: a constant wind along the azimuth, m/s (the thesis' planar wind);
    wind_east_m_s / wind_north_m_s: a constant wind towards east / north, m/s.  Both add to
    the atmosphere's wind and to a host's wind inputs.
    thrust_along_air: thrust along the air-relative velocity (a body that weathercocks at once)
    instead of along the flight path (see :func:`forces`).
    stage_drag: per stage, the drag of the stack above the spent stages (see the field).
    """

    stages: tuple[Stage, ...]
    drag: Table1D | Table2D
    launch_angle_rad: float
    rail_length_m: float
    structure_length_m: float
    site_elevation_m: float = 0.0
    cd_scale: float = 1.0
    thrust_scale: float = 1.0
    drag_enabled: bool = True
    gravity: str = "inverse-square"
    drag_power_on: Table1D | Table2D | None = None
    heading_rad: float = 0.0
    atmosphere: AtmosphereTable | None = None
    wind_along_m_s: float = 0.0
    wind_east_m_s: float = 0.0
    wind_north_m_s: float = 0.0
    thrust_along_air: bool = False
    #: Per stage (bottom first), the drag table of the stack flying with that stage at its bottom
    #: (a multistage rocket's geometry: the spent stages' bodies and fins gone); empty: drag (and
    #: drag_power_on) for the whole flight.
    stage_drag: tuple = ()
    #: The axis' dynamics (weathercocking, core.model.forces_attitude); None: the point mass whose
    #: thrust follows its path (the thesis' model).  One stage only.
    attitude: Attitude | None = None
    #: The air brakes' drag table (AirbrakeDrag); None: no air brakes.  The deployment level is an
    #: input (Inputs.airbrake_level), 0 when not set.
    airbrakes: AirbrakeDrag | None = None
    segments: tuple[Segment, ...] = field(init=False, repr=False, compare=False)
    #: The atmosphere table as the force function reads it, winds turned into the launch axes.
    plane_atmosphere: tuple | None = field(init=False, repr=False, compare=False)
    #: attitude.params(), made once (Params.att).
    attitude_params: tuple | None = field(init=False, repr=False, compare=False)

    def __post_init__(self):
        object.__setattr__(self, "segments", build_schedule(self.stages))
        object.__setattr__(self, "attitude_params", self.attitude.params() if self.attitude is not None else None)
        object.__setattr__(self, "plane_atmosphere", _plane_table(self.atmosphere, self.heading_rad))

    @property
    def liftoff_mass_kg(self) -> float:
        return sum(s.structure_mass_kg + s.propellant_mass_kg for s in self.stages)


def _plane_table(atm: AtmosphereTable | None, heading_rad: float):
    """(z0, 1/dz, last index, density, sound speed, wind along, wind cross, density ratio above)."""
    if atm is None:
        return None
    sa, ca = math.sin(heading_rad), math.cos(heading_rad)
    along = tuple(e * sa + n * ca for e, n in zip(atm.wind_east_m_s, atm.wind_north_m_s))
    cross = tuple(e * ca - n * sa for e, n in zip(atm.wind_east_m_s, atm.wind_north_m_s))
    return (atm.z0_m, 1.0 / atm.dz_m, float(len(atm.density_kg_m3) - 1), atm.density_kg_m3,
            atm.sound_speed_m_s, along, cross, atm.density_ratio_above)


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
    wind_speed_m_s: constant horizontal wind along +x, m/s (drag acts on the air-relative velocity);
    wind_cross_m_s: its cross-range component, m/s.  Both add to the atmosphere table's wind.
    extra_cd_area_m2: drag area of a deployed recovery device, m^2.
    atm: FlightModel.plane_atmosphere (None: the US 1976 atmosphere without wind of its own).
    inputs: the host inputs these params were made from (the stepper's cache key; unused here).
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
    wind_cross_m_s: float = 0.0
    atm: tuple | None = None
    thrust_along_air: bool = False
    #: Altitudes (m AGL) of the drag table's rows when it is a Table2D (drag_cd then holds the
    #: rows concatenated); empty for a Cd(Mach) table.
    drag_alt: tuple = ()
    inputs: object = None
    #: Attitude.params() while the axis turns (off the rail, no parachute open); None: the axis is
    #: held (the rail's on it; under a parachute it no longer matters) or the model has none.
    att: tuple | None = None
    #: The air brakes at the deployment level of these params (AirbrakeDrag.params): (level knots,
    #: Mach knots, Cd rows concatenated, A_brake m^2, override, level); None: the model has no air
    #: brakes or they are closed (level 0), and the drag is the rocket's alone.
    brake: tuple | None = None


def make_params(model: FlightModel, seg: Segment, on_rail: bool,
                wind_speed_m_s: float = 0.0, extra_cd_area_m2: float = 0.0,
                wind_east_m_s: float = 0.0, wind_north_m_s: float = 0.0, inputs=None,
                airbrake_level: float = 0.0) -> Params:
    """Params of one span; the constant wind is wind_speed_m_s along the azimuth plus an
    east/north wind (m/s), turned into the launch axes here.  airbrake_level: the air brakes'
    deployment level (0 closed .. 1 open; levels past the table's rows are held at its ends, a level
    <= 0 is closed), used when the model has air brakes (FlightModel.airbrakes)."""
    motor = seg.motor
    if model.stage_drag:
        drag = model.stage_drag[seg.stage - 1]
    else:
        drag = model.drag_power_on if (seg.kind == "burn" and model.drag_power_on is not None) else model.drag
    along, cross = wind_speed_m_s + model.wind_along_m_s, 0.0
    east, north = wind_east_m_s + model.wind_east_m_s, wind_north_m_s + model.wind_north_m_s
    if east or north:
        a, c = plane_from_east_north(model.heading_rad, east, north)
        along, cross = along + a, c
    return Params(
        on_rail, motor.t if motor else (), motor.thrust if motor else (), seg.t_ignition_s,
        model.thrust_scale, seg.propellant_per_impulse_kg_ns, drag.x, drag.y,
        model.cd_scale, seg.area_m2, extra_cd_area_m2, along, model.site_elevation_m,
        math.cos(model.launch_angle_rad), math.sin(model.launch_angle_rad),
        model.gravity == "constant", model.drag_enabled, cross, model.plane_atmosphere, model.thrust_along_air,
        getattr(drag, "z", ()), inputs,
        model.attitude_params if (not on_rail and not extra_cd_area_m2) else None,
        model.airbrakes.params(airbrake_level) if model.airbrakes is not None else None,
    )


def _cd_rows(dm: tuple, dc: tuple, dalt: tuple, mach: float, h: float) -> float:
    """Cd of a 2-D table (tables.Table2D, rows concatenated in dc) at a Mach number and an
    altitude h (m AGL): linear in Mach within the two rows about h, then linear in h."""
    nm = len(dm)
    if mach <= dm[0]:
        j, fm = 0, 0.0
    elif mach >= dm[-1]:
        j, fm = nm - 1, 0.0
    else:
        j = _bisect(dm, mach) - 1
        fm = (mach - dm[j]) / (dm[j + 1] - dm[j])
    if h <= dalt[0]:
        r, fz = 0, 0.0
    elif h >= dalt[-1]:
        r, fz = len(dalt) - 1, 0.0
    else:
        r = _bisect(dalt, h) - 1
        fz = (h - dalt[r]) / (dalt[r + 1] - dalt[r])
    o = r * nm + j
    lo = dc[o] + (dc[o + 1] - dc[o]) * fm if fm else dc[o]
    if not fz:
        return lo
    o += nm
    hi = dc[o] + (dc[o + 1] - dc[o]) * fm if fm else dc[o]
    return lo + (hi - lo) * fz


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
_atan2 = math.atan2
_bisect = bisect_right


def forces(t: float, m: float, vx: float, vy: float, h: float, p: Params, vc: float = 0.0):
    """Accelerations and aerodynamic quantities at one instant.

    Inputs: time s, mass kg, ground velocity downrange, up and cross-range (vc) m/s, altitude
    above ground m.  Returns (ax, ay, mdot, thrust N, cd, mach, dynamic pressure Pa, ac) (cd with
    the air brakes open: the effective Cd on the rocket's area, see _aero):
    ax/ay/ac in m/s^2 (downrange, up, cross-range), mdot in kg/s (propellant burnt, >= 0).

    Thrust acts along the flight path, the ground-relative velocity (thesis eqs. 2.5-2.6), on
    the rail along the rail.  Drag D = q Cd A (thesis eq. 2.7) opposes the air-relative
    velocity, so a wind pushes the rocket downwind and turns its path slowly.  (Thrust along
    the air-relative velocity, an instantly weathercocking body, turned NDRT 2020's vertical
    launch 15 deg into its launch-day wind at rail exit and lost 13 % of apogee; the real
    flight reached 1316.7 m, this model 1319 m: see docs/weather.md.  Params.thrust_along_air
    chooses that limit, the model of the previous release.)  Cd is the
    table interpolated linearly in Mach, held constant past its ends.  Gravity is
    g0 (RE / (RE + z))^2 (thesis eq. 3.19).  On the rail the rocket moves along it
    only and never slides back down (no sinking on the pad).  The wind is the constant
    wind of the params plus the atmosphere table's wind at this altitude.
    """
    thrust, mdot, g, vax, vac, va, cd, mach, q, k = _aero(t, m, vx, vy, h, p, vc)
    if p.on_rail:
        c0 = p.rail_cos
        s0 = p.rail_sin
        # The rail lies in the launch plane: no cross-range motion on it.
        a_along = thrust / m - k * (vax * c0 + vy * s0) - g * s0
        if a_along < 0.0 and vx * c0 + vy * s0 <= 0.0:
            a_along = 0.0
        return a_along * c0, a_along * s0, mdot, thrust, cd, mach, q, 0.0
    if thrust != 0.0:
        if p.thrust_along_air:
            if va > 0.0:
                tm = thrust / (m * va)
                return tm * vax - k * vax, tm * vy - k * vy - g, mdot, thrust, cd, mach, q, tm * vac - k * vac
        else:
            vg = _sqrt(vx * vx + vy * vy + vc * vc)
            if vg > 0.0:
                tm = thrust / (m * vg)
                return tm * vx - k * vax, tm * vy - k * vy - g, mdot, thrust, cd, mach, q, tm * vc - k * vac
        return thrust / m * p.rail_cos, thrust / m * p.rail_sin - g, mdot, thrust, cd, mach, q, 0.0
    return -k * vax, -k * vy - g, mdot, thrust, cd, mach, q, -k * vac


def _att_sums(mk: tuple, t0: tuple, t1: tuple, t2: tuple, mach: float) -> tuple[float, float, float]:
    # Attitude's S0, S1, S2 at a Mach number: linear between knots, held past the ends.
    if mach <= mk[0]:
        return t0[0], t1[0], t2[0]
    if mach >= mk[-1]:
        return t0[-1], t1[-1], t2[-1]
    i = _bisect(mk, mach)
    f = (mach - mk[i - 1]) / (mk[i] - mk[i - 1])
    j = i - 1
    return (t0[j] + (t0[i] - t0[j]) * f, t1[j] + (t1[i] - t1[j]) * f, t2[j] + (t2[i] - t2[j]) * f)


def forces_attitude(t: float, m: float, vx: float, vy: float, h: float, p: Params, vc: float,
                    nx: float, ny: float, nc: float, wx: float, wy: float, wc: float):
    """The forces with the rocket's axis n = (nx, ny, nc) (downrange, up, cross-range; normalized
    here) turning at the angular velocity w = (wx, wy, wc) rad/s.  Returns forces' 8 numbers, then
    the angle of attack alpha (rad, between the axis and the air-relative velocity v_a, 0 .. pi),
    the airspeed va (m/s) and the angular acceleration dw/dt (3 components, rad/s^2).

    Off the rail with no parachute open (Params.att set):
    - thrust acts along the axis; drag D = q Cd A against v_a (thesis eq. 2.7, as the point mass);
    - the normal force N = -q A CNa v_perp / va (magnitude q A CNa sin alpha), v_perp the part of
      v_a across the axis, at the centre of pressure (Barrowman's linear normal force, CNa and CP
      from the Attitude's sums S0 = sum CNa_i, S1 = sum CNa_i x_i);
    - its moment about the CG, q A (S1 - S0 x_cg) (n x v_a) / va, turns the nose into v_a
      (weathercocking): the restoring moment CNa q A (x_cp - x_cg) sin alpha;
    - the aerodynamic pitch-damping moment -(q A / va) sum CNa_i (x_i - x_cg)^2 w: each lifting
      surface at x_i sees the extra angle of attack w (x_i - x_cg) / va of the rotation (Barrowman's
      damping moment coefficient C2A = rho va A / 2 sum CNa_i (x_i - x_cg)^2; G. Mandell et al.,
      *Topics in Advanced Model Rocketry*, MIT Press 1973, ch. 2); jet damping is left out;
    - dw/dt = M / I with I the transverse inertia about the CG at this mass (Attitude); the
      axis turns as dn/dt = w x n (no roll: an axisymmetric body, w across the axis).
    With Params.att None (on the rail, under a parachute) these are forces' and the axis is held.
    """
    thrust, mdot, g, vax, vac, va, cd, mach, q, k = _aero(t, m, vx, vy, h, p, vc)
    inv = 1.0 / _sqrt(nx * nx + ny * ny + nc * nc)
    nx *= inv
    ny *= inv
    nc *= inv
    mk, t0, t1, t2, aref, md, m1d, jd, xp, kp = p.att
    if len(mk) == 1:
        s0, s1, s2 = t0[0], t1[0], t2[0]
    else:
        s0, s1, s2 = _att_sums(mk, t0, t1, t2, mach)
    mp = m - md
    if mp < 0.0:
        mp = 0.0
    xcg = (m1d + mp * xp) / m
    inertia = jd + mp * kp - m * xcg * xcg
    tm = thrust / m
    if va > 0.0 and q > 0.0:
        vd = nx * vax + ny * vy + nc * vac
        px = vax - vd * nx
        py = vy - vd * ny
        pc = vac - vd * nc
        alpha = _atan2(_sqrt(px * px + py * py + pc * pc), vd)
        qa = q * aref
        fn = qa * s0 / (m * va)
        cr = qa * (s1 - s0 * xcg) / (va * inertia)
        cw = qa * (s2 - 2.0 * xcg * s1 + xcg * xcg * s0) / (va * inertia)
        return (tm * nx - k * vax - fn * px, tm * ny - k * vy - fn * py - g, mdot, thrust, cd, mach, q,
                tm * nc - k * vac - fn * pc, alpha, va,
                cr * (ny * vac - nc * vy) - cw * wx, cr * (nc * vax - nx * vac) - cw * wy,
                cr * (nx * vy - ny * vax) - cw * wc)
    return (tm * nx - k * vax, tm * ny - k * vy - g, mdot, thrust, cd, mach, q, tm * nc - k * vac, 0.0, va,
            0.0, 0.0, 0.0)


def _aero(t: float, m: float, vx: float, vy: float, h: float, p: Params, vc: float):
    """What forces and forces_attitude share: (thrust N, mdot kg/s, gravity m/s^2, air-relative
    velocity downrange and cross-range m/s (its vertical component is vy), airspeed m/s, Cd
    (scaled), Mach, dynamic pressure Pa, k = q (Cd A + CdA_extra) / (m va) 1/s, the drag
    acceleration per m/s of airspeed).

    With the air brakes open (Params.brake, level L > 0) the rocket's drag area Cd A becomes
    Cd A + Cd_b(L, M) A_b (override False: the brakes add to the rocket) or Cd_b(L, M) A_b alone
    (override True: the table is the whole vehicle's with the brakes at L); Cd_b is bilinear in the
    level and Mach (linear in Mach within the two rows about L, then in L; held past the ends;
    RocketPy's air-brake drag CSV layout: deployment_level, mach, cd), not scaled by cd_scale.  The
    Cd returned is then the effective one referred to the rocket's area, (drag area) / A, so
    q Cd A is still the drag.  Closed (brake None) the rocket's drag alone, as without air brakes.
    Open brakes act wherever the params carry them (on the rail, under a parachute too): closing
    them is the controller's business."""
    (on_rail, mt, mf, t_ig, thrust_scale, ppi, dm, dc, cd_scale, area, cda_extra, wind, site,
     c0, s0, const_g, drag_on, windc, atm, thrust_air, dalt, _, _, brake) = p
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
    if atm is None:
        vax = vx - wind
        vac = vc - windc
    else:
        # Uniform-grid table: linear interpolation; below it its first row, above it the
        # standard atmosphere scaled to meet it (environment.table_of).
        z0, inv_dz, last, rt, at, wxt, wct, ratio = atm
        sidx = (z - z0) * inv_dz
        if sidx >= last:
            i = -1
        elif sidx > 0.0:
            i = int(sidx)
            fi = sidx - i
        else:
            i = 0
            fi = 0.0
        if i >= 0:
            w0 = wxt[i]
            vax = vx - wind - (w0 + (wxt[i + 1] - w0) * fi)
            w0 = wct[i]
            vac = vc - windc - (w0 + (wct[i + 1] - w0) * fi)
        else:
            vax = vx - wind
            vac = vc - windc
    va = _sqrt(vax * vax + vy * vy + vac * vac)
    if drag_on:
        if atm is None:
            # US 1976 atmosphere; its first layer written out here because this is the hot path
            # (same formula as atmosphere.temperature_pressure, checked by the unit tests).
            hg = _R0 * z / (_R0 + z)
            if 0.0 <= hg < 11000.0:
                temp = _T0 - 0.0065 * hg
                rho = _P0_RHO * (temp * _INV_T0) ** _TROPO_EXP / temp
                a = _sqrt(_A_K * temp)
            else:
                rho, a = _atmosphere(z)
        elif i >= 0:
            r0 = rt[i]
            rho = r0 + (rt[i + 1] - r0) * fi
            a0 = at[i]
            a = a0 + (at[i + 1] - a0) * fi
        else:
            rho, a = _atmosphere(z)
            rho *= ratio
        mach = va / a
        if dalt:
            cd = _cd_rows(dm, dc, dalt, mach, h)
        elif mach <= dm[0]:
            cd = dc[0]
        elif mach >= dm[-1]:
            cd = dc[-1]
        else:
            i = _bisect(dm, mach)
            m0 = dm[i - 1]
            cd = dc[i - 1] + (dc[i] - dc[i - 1]) * (mach - m0) / (dm[i] - m0)
        cd *= cd_scale
        q = 0.5 * rho * va * va
        if brake is None:
            k = q * (cd * area + cda_extra) / (m * va) if va > 0.0 else 0.0
        else:
            bl, bm, bc, ab, override, level = brake
            cda = _cd_rows(bm, bc, bl, mach, level) * ab
            if not override:
                cda = cd * area + cda
            cd = cda / area
            k = q * (cda + cda_extra) / (m * va) if va > 0.0 else 0.0
    else:
        mach = cd = q = k = 0.0
    return thrust, mdot, g, vax, vac, va, cd, mach, q, k


def path_angle_of_attack(model: FlightModel, t: float, m: float, vx: float, vy: float, vc: float, h: float,
                         p: Params, on_rail: bool) -> tuple[float, float, float]:
    """(angle of attack, pitch, yaw), rad, of a point mass without attitude: its axis is taken as
    its thrust direction, the rail's on the rail, else its path's (the air-relative velocity's
    with thrust along the air, where the angle of attack is 0).  Velocities m/s in the launch axes
    (downrange, up, cross-range), altitude m AGL; pitch above the horizontal, yaw clockwise from
    north (as axis_angles)."""
    vax, vac, va = _aero(t, m, vx, vy, h, p, vc)[3:6]
    vg = _sqrt(vx * vx + vy * vy + vc * vc)
    if on_rail or vg <= 0.0:
        nx, ny, nc = p.rail_cos, p.rail_sin, 0.0
    elif model.thrust_along_air and va > 0.0:
        nx, ny, nc = vax / va, vy / va, vac / va
    else:
        nx, ny, nc = vx / vg, vy / vg, vc / vg
    pitch, yaw = axis_angles(model.heading_rad, nx, ny, nc)
    if va <= 0.0:
        return 0.0, pitch, yaw
    vd = nx * vax + ny * vy + nc * vac
    return _atan2(_sqrt(max(0.0, va * va - vd * vd)), vd), pitch, yaw


def air_at(model: FlightModel, h: float) -> tuple[float, float]:
    """Static air at altitude h AGL (m) of a model: (temperature K, pressure Pa), what a barometer reads.

    The day's air when the model has an atmosphere table (interpolated as AtmosphereTable.at), else
    the US 1976 standard atmosphere, at geometric altitude site_elevation_m + h above MSL.  Nothing
    more is computed here: the native FMU reproduces these values bit for bit.
    """
    z = model.site_elevation_m + h
    if model.atmosphere is None:
        return temperature_pressure(z)
    return model.atmosphere.at(z)[:2]


def gravity_m_s2(model: FlightModel, h: float) -> float:
    """Gravity at altitude h AGL (m) of a model, m/s^2 (the same law as :func:`forces`)."""
    if model.gravity == "constant":
        return G0_M_S2
    r = EARTH_RADIUS_M / (EARTH_RADIUS_M + model.site_elevation_m + h)
    return G0_M_S2 * r * r


def axial_specific_force(ax: float, ay: float, ac: float, g: float, vx: float, vy: float, vc: float,
                         speed: float, rail_cs: tuple, on_rail: bool, past_apogee: bool) -> float:
    """What an accelerometer along the rocket's axis reads, m/s^2: (a - g_vector) . axis.

    ax, ay, ac: the kinematic acceleration (downrange, up, cross-range, m/s^2); g: gravity
    (m/s^2) at the altitude; vx, vy, vc, speed: ground velocity (m/s); rail_cs: (cos, sin) of the
    launch angle.  The axis of a point mass: the rail's on the rail (so +g sin(angle) at rest),
    else the velocity's, reversed after apogee (the nose up under a parachute), the rail's at
    zero speed.  The same rule as simulate's vectorized SimulationResult.specific_force."""
    fy = ay + g
    if on_rail or speed <= 0.0:
        return ax * rail_cs[0] + fy * rail_cs[1]
    along = (ax * vx + fy * vy + ac * vc) / speed
    return -along if past_apogee else along


_cos = math.cos
_sin = math.sin
#: Below this speed (m/s) the pp flight angle is undefined (a vertical flight at apogee):
#: it is held rather than turned at (tiny)/(tiny) rates that stall the integrator.  Likewise
#: the heading angle below this horizontal speed (a vertical flight), see core.stepper.
_V_HOLD = 1e-6


def derivatives_and_forces_xy(t: float, y, p: Params):
    """(d/dt state, forces tuple) in the x-y frame: d/dt (u, v, x, y, m, w, c) =
    (ax, ay, u, v, -mdot, ac, w) (thesis eqs. 2.27-2.31 and the cross-range axis)."""
    u, v, _, h, m, w, _ = y
    fr = forces(t, m, u, v, h, p, w)
    return (fr[0], fr[1], u, v, -fr[2], fr[7], w), fr


def derivatives_and_forces_pp(t: float, y, p: Params):
    """(d/dt state, forces tuple) in the parallel-perpendicular frame, d/dt (V, theta, x, z, m, psi, c).

    With e_V = (cos theta cos psi, cos theta sin psi, sin theta) in (x, c, up):
    dV/dt = a . e_V, dtheta/dt = (a_up cos theta - a_h sin theta) / V with a_h the horizontal
    acceleration along the heading, dpsi/dt = (a_c cos psi - a_x sin psi) / (V cos theta).
    With no cross-range motion (psi = 0) these are the thesis' eqs. 2.14-2.17,
    dV/dt = T/m - D/m - g sin(theta), dtheta/dt = -g cos(theta) / V.  On the rail the angles are
    held (the launch-rail hold, thesis section 2.2.1); theta also at speeds below 1 um/s, psi
    at horizontal speeds below that (a vertical flight, where the heading is undefined).
    """
    speed, theta, _, h, m, psi, _ = y
    c, s, cp, sp, vh, vx, vy, vc = _pp_velocity(speed, theta, psi)
    fr = forces(t, m, vx, vy, h, p, vc)
    return _pp_rates(speed, c, s, cp, sp, vh, vx, vy, vc, fr, p.on_rail), fr


def _pp_velocity(speed, theta, psi) -> tuple:
    # (cos theta, sin theta, cos psi, sin psi, horizontal speed, velocity downrange, up, cross) of a pp state
    c = _cos(theta)
    s = _sin(theta)
    cp = _cos(psi)
    sp = _sin(psi)
    vh = speed * c
    return c, s, cp, sp, vh, vh * cp, speed * s, vh * sp


def _pp_rates(speed, c, s, cp, sp, vh, vx, vy, vc, fr, on_rail) -> tuple:
    # d/dt (V, theta, x, z, m, psi, c) from the accelerations fr (derivatives_and_forces_pp)
    ax = fr[0]
    ay = fr[1]
    ac = fr[7]
    ah = ax * cp + ac * sp
    if on_rail:
        return (ah * c + ay * s, 0.0, vx, vy, -fr[2], 0.0, vc)
    dtheta = 0.0 if -_V_HOLD < speed < _V_HOLD else (ay * c - ah * s) / speed
    dpsi = 0.0 if -_V_HOLD < vh < _V_HOLD else (ac * cp - ax * sp) / vh
    return (ah * c + ay * s, dtheta, vx, vy, -fr[2], dpsi, vc)


#: State components with attitude: the frame's 7, then the axis (downrange, up, cross-range; a
#: unit vector) and the angular velocity (rad/s, same axes).
N_STATE_ATTITUDE = 13
_HELD = (0.0, 0.0, 0.0, 0.0, 0.0, 0.0)


def _held_alpha(t, m, vx, vy, h, p: Params, vc, nx, ny, nc) -> tuple[float, float]:
    # (angle of attack rad, airspeed m/s) of a held axis: the rail's on the rail; under a
    # parachute the axis is not modelled: both read 0 (not computed: the descent is most steps).
    if not p.on_rail:
        return 0.0, 0.0
    vax, vac, va = _aero(t, m, vx, vy, h, p, vc)[3:6]
    if va <= 0.0:
        return 0.0, va
    vd = (nx * vax + ny * vy + nc * vac) / _sqrt(nx * nx + ny * ny + nc * nc)
    return _atan2(_sqrt(max(0.0, va * va - vd * vd)), vd), va


def _attitude_rates(t, y, m, vx, vy, vc, h, p: Params):
    # (forces with the angle of attack and the airspeed (10), the axis' 6 rates) of an attitude state
    nx, ny, nc, ox, oy, oc = y[7:]
    if p.att is None:
        return forces(t, m, vx, vy, h, p, vc) + _held_alpha(t, m, vx, vy, h, p, vc, nx, ny, nc), _HELD
    fr = forces_attitude(t, m, vx, vy, h, p, vc, nx, ny, nc, ox, oy, oc)
    return fr[:10], (oy * nc - oc * ny, oc * nx - ox * nc, ox * ny - oy * nx, fr[10], fr[11], fr[12])


def derivatives_and_forces_xy_attitude(t: float, y, p: Params):
    """x-y frame with attitude: d/dt (u, v, x, y, m, w, c, n (3), omega (3)); the forces tuple
    ends with the angle of attack (rad) and the airspeed (m/s).  See forces_attitude."""
    u, v, _, h, m, w = y[:6]
    fr, rates = _attitude_rates(t, y, m, u, v, w, h, p)
    return (fr[0], fr[1], u, v, -fr[2], fr[7], w) + rates, fr


def derivatives_and_forces_pp_attitude(t: float, y, p: Params):
    """Parallel-perpendicular frame with attitude: d/dt (V, theta, x, z, m, psi, c, n (3),
    omega (3)); the forces tuple ends with the angle of attack (rad) and the airspeed (m/s).  See forces_attitude."""
    speed, theta, _, h, m, psi = y[:6]
    c, s, cp, sp, vh, vx, vy, vc = _pp_velocity(speed, theta, psi)
    fr, rates = _attitude_rates(t, y, m, vx, vy, vc, h, p)
    return _pp_rates(speed, c, s, cp, sp, vh, vx, vy, vc, fr, p.on_rail) + rates, fr


def derivatives_xy(t: float, y, p: Params):
    """x-y frame: d/dt (u, v, x, y, m, w, c) (see derivatives_and_forces_xy)."""
    return derivatives_and_forces_xy(t, y, p)[0]


def derivatives_pp(t: float, y, p: Params):
    """Parallel-perpendicular frame: d/dt (V, theta, x, z, m, psi, c) (see derivatives_and_forces_pp)."""
    return derivatives_and_forces_pp(t, y, p)[0]


def derivatives_xy_attitude(t: float, y, p: Params):
    return derivatives_and_forces_xy_attitude(t, y, p)[0]


def derivatives_pp_attitude(t: float, y, p: Params):
    return derivatives_and_forces_pp_attitude(t, y, p)[0]


DERIVATIVES = {"xy": derivatives_xy, "pp": derivatives_pp}
DERIVATIVES_AND_FORCES = {"xy": derivatives_and_forces_xy, "pp": derivatives_and_forces_pp}
DERIVATIVES_ATTITUDE = {"xy": derivatives_xy_attitude, "pp": derivatives_pp_attitude}
DERIVATIVES_AND_FORCES_ATTITUDE = {"xy": derivatives_and_forces_xy_attitude, "pp": derivatives_and_forces_pp_attitude}


def axis_angles(heading_rad: float, nx: float, ny: float, nc: float) -> tuple[float, float]:
    """(pitch, yaw) of an axis given in the launch axes (downrange, up, cross-range), rad: pitch
    the elevation above the horizontal (pi/2 vertical), yaw its azimuth clockwise from north (the
    launch heading when the axis is vertical)."""
    hor = math.hypot(nx, nc)
    pitch = math.atan2(ny, hor)
    if hor == 0.0:
        return pitch, heading_rad % (2.0 * math.pi)
    return pitch, (heading_rad + math.atan2(nc, nx)) % (2.0 * math.pi)


def kinematics(frame: str, y) -> tuple[float, float, float, float, float, float, float]:
    """(vx, vy, vc, x, altitude, c, mass) of a state in either frame: velocity downrange, up and
    cross-range (m/s), position downrange, altitude and cross-range (m), mass (kg)."""
    if frame == "xy":
        return y[0], y[1], y[5], y[2], y[3], y[6], y[4]
    speed, theta, psi = y[0], y[1], y[5]
    vh = speed * math.cos(theta)
    return vh * math.cos(psi), speed * math.sin(theta), vh * math.sin(psi), y[2], y[3], y[6], y[4]


def to_xy(frame: str, y) -> tuple[float, float, float, float, float]:
    """(vx, vy, x, altitude, mass) of a state in either frame (the launch-plane components)."""
    vx, vy, _, x, h, _, m = kinematics(frame, y)
    return vx, vy, x, h, m


def from_xy(frame: str, vx: float, vy: float, x: float, h: float, m: float, theta_hint: float,
            vc: float = 0.0, c: float = 0.0, psi_hint: float = 0.0):
    """State of a frame from launch-axes quantities; the hints are used when the speed is zero."""
    if frame == "xy":
        return (vx, vy, x, h, m, vc, c)
    vh = math.hypot(vx, vc)
    speed = math.hypot(vh, vy)
    if vc == 0.0:
        # In the launch plane: theta may pass 90 deg (a wind from ahead leans the path back).
        theta = math.atan2(vy, vx) if speed > 0.0 else theta_hint
        return (speed, theta, x, h, m, psi_hint if speed == 0.0 else 0.0, c)
    return (speed, math.atan2(vy, vh), x, h, m, math.atan2(vc, vx), c)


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
