"""A flight model as the plain-C stepper reads it (core/native/rkdata.c): one binary block.

The block holds what a :class:`~rocketfmu.core.model.FlightModel` holds, in the numbers the
equations of motion use (the stage schedule, each segment's drag table, the day's air), plus the
core's constants and Butcher tableaux, so the C stepper has one source of each and flies the
library's numbers.  The native FMU carries one per rocket in its resources (``*.rkd``); the
compiled kernel's trajectory-free flight reads the same bytes.  Little-endian IEEE-754 doubles and
uint32 counts, in the order :data:`LAYOUT` gives.  A model without attitude is written as version 1
(the point mass' block, as before attitude existed); one with attitude (FlightModel.attitude) as
version 2, which adds the attitude block; one with air brakes (FlightModel.airbrakes) as version 3,
version 2's layout and the air-brake table (the level flown is the host's input).  Binary rather than text: exact, and independent
of a host's C locale (a decimal comma breaks strtod).  Standard library only.
"""

from __future__ import annotations

import math
import struct

from . import atmosphere as _atm
from . import model as _model
from .integrators import METHODS
from .model import FlightModel, make_params

MAGIC = b"RKFMUDAT"
END = b"RKFMUEND"
VERSION = 1
#: The version of a block with the attitude block (a model with FlightModel.attitude)
VERSION_ATTITUDE = 2
#: The version of a block with the air-brake table (a model with FlightModel.airbrakes)
VERSION_AIRBRAKES = 3
#: Segment kinds and event names in the C stepper's numbering (core/native/rkflight.h)
SEGMENT_KINDS = {"burn": 0, "coast": 1, "wait": 2, "final": 3}
EVENTS = ("ignition", "liftoff", "rail_exit", "hold_end", "burnout", "separation", "apogee", "landing",
          "no_liftoff", "altitude_trigger", "drogue", "main")
METHOD_ORDER = ("euler", "rk4", "rk45")

LAYOUT = """magic, version; constants (11 doubles), layers (count, 5 doubles each); tableaux (count; each: stages,
fsal, has_e, then A by rows, B, C, E with its count); launch (angle deg, heading deg, rail m, structure length m,
site m, cd scale, thrust scale, wind along/east/north m/s, rod radius m (NaN: none), rod modulus Pa, liftoff mass
kg; drag on, constant gravity, thrust along air); drag tables (count; each: Mach count, altitude count, Mach,
altitudes, Cd); segments (count; each: kind, stage, drag table, start events (count, codes), t_start, t_end,
area, mass, t_ignition, propellant per impulse, thrust knots (count, t, F), interior knots (count, t)); air
(present; count, z0, dz, ratio above, density, sound speed, temperature, pressure, wind east, wind north);
versions 2 and 3: attitude (present; Mach count, Mach, S0 1/rad, S1 m/rad, S2 m^2/rad, then A_ref m^2, m_dry
kg, m_dry x_dry kg m, J_dry kg m^2, x_prop m, k_prop + x_prop^2 m^2: core.model.Attitude.params()); version 3
only: air brakes (level count, Mach count, levels, Mach, Cd rows level-major, reference area m^2, override 0/1:
core.model.AirbrakeDrag); name (byte count, UTF-8); end magic"""


class _Writer:
    def __init__(self):
        self.parts: list[bytes] = []

    def u32(self, v: int) -> None:
        self.parts.append(struct.pack("<I", int(v)))

    def f64(self, v: float) -> None:
        self.parts.append(struct.pack("<d", float(v)))

    def arr(self, vs) -> None:
        vs = [float(v) for v in vs]
        self.parts.append(struct.pack(f"<{len(vs)}d", *vs))

    def counted(self, vs) -> None:
        self.u32(len(vs))
        self.arr(vs)


def encode(model: FlightModel, *, angle_deg: float, heading_deg: float, rod_radius_m: float | None,
           rod_modulus_pa: float, name: str) -> bytes:
    """The resource file of one rocket.

    model: the rocket's FlightModel as the Python FMU builds it with its default parameters
    (no deflection); angle_deg, heading_deg: the rocket file's launch angle above the horizontal
    and azimuth clockwise from north (deg; the C side turns them into radians as build_model
    does, so a host's own values go the same way); rod_radius_m (None: deflection unavailable) and
    rod_modulus_pa for the launch-rod deflection (thesis eqs. 3.8-3.11).
    """
    w = _Writer()
    w.parts.append(MAGIC)
    att = model.attitude_params
    brakes = model.airbrakes
    w.u32(VERSION_AIRBRAKES if brakes is not None else VERSION if att is None else VERSION_ATTITUDE)
    w.arr((_atm.G0_M_S2, _model.EARTH_RADIUS_M, _atm.R0_GEOPOTENTIAL_M, _atm.T0_K, _model._INV_T0,
           _model._P0_RHO, _model._A_K, _atm._TROPO_EXP, _atm._G_OVER_R, _atm._RHO_K, _model._V_HOLD))
    layers = _atm._LAYERS
    w.u32(len(layers))
    for row in layers:
        w.arr(row)
    w.u32(len(METHOD_ORDER))
    for name_ in METHOD_ORDER:
        m = METHODS[name_]
        s = len(m.B)
        w.u32(s)
        w.u32(1 if m.fsal else 0)
        w.u32(0 if m.E is None else 1)
        for i in range(s):
            row = [float(a) for a in m.A[i]] if i < len(m.A) else []
            w.arr((row + [0.0] * s)[:s])
        w.arr(m.B)
        w.arr((list(m.C) + [0.0] * s)[:s])
        w.counted([] if m.E is None else m.E)
    liftoff = sum(st.structure_mass_kg + st.propellant_mass_kg for st in model.stages)
    w.arr((angle_deg, heading_deg, model.rail_length_m, model.structure_length_m, model.site_elevation_m,
           model.cd_scale, model.thrust_scale, model.wind_along_m_s, model.wind_east_m_s, model.wind_north_m_s,
           math.nan if rod_radius_m is None else rod_radius_m, rod_modulus_pa, liftoff))
    w.u32(1 if model.drag_enabled else 0)
    w.u32(1 if model.gravity == "constant" else 0)
    w.u32(1 if model.thrust_along_air else 0)
    # each segment's drag table as make_params picks it (power-on while burning, a stage's own stack)
    tables: list[tuple] = []
    seg_table = []
    for seg in model.segments:
        p = make_params(model, seg, True)
        key = (tuple(p.drag_mach), tuple(p.drag_alt), tuple(p.drag_cd))
        if key not in tables:
            tables.append(key)
        seg_table.append(tables.index(key))
    w.u32(len(tables))
    for mach, alt, cd in tables:
        w.u32(len(mach))
        w.u32(len(alt))
        w.arr(mach)
        w.arr(alt)
        w.arr(cd)
    w.u32(len(model.segments))
    for seg, table in zip(model.segments, seg_table):
        w.u32(SEGMENT_KINDS[seg.kind])
        w.u32(seg.stage)
        w.u32(table)
        starts = [k for k in (seg.start_event or "").split("+") if k]
        w.u32(len(starts))
        for k in starts:
            w.u32(EVENTS.index(k))
        w.arr((seg.t_start_s, seg.t_end_s, seg.area_m2, seg.mass_start_kg, seg.t_ignition_s,
               seg.propellant_per_impulse_kg_ns))
        motor = seg.motor
        mt, mf = (motor.t, motor.thrust) if motor else ((), ())
        w.u32(len(mt))
        w.arr(mt)
        w.arr(mf)
        w.counted(seg.knots)
    atm = model.atmosphere
    w.u32(0 if atm is None else 1)
    if atm is not None:
        w.u32(len(atm.density_kg_m3))
        w.arr((atm.z0_m, atm.dz_m, atm.density_ratio_above))
        for col in (atm.density_kg_m3, atm.sound_speed_m_s, atm.temperature_k, atm.pressure_pa, atm.wind_east_m_s,
                    atm.wind_north_m_s):
            w.arr(col)
    if att is not None:
        mach, s0, s1, s2 = att[:4]
        w.u32(1)
        w.u32(len(mach))
        for col in (mach, s0, s1, s2):
            w.arr(col)
        w.arr(att[4:])
    elif brakes is not None:
        w.u32(0)  # version 3 carries the attitude flag of version 2
    if brakes is not None:
        w.u32(len(brakes.level))
        w.u32(len(brakes.mach))
        w.arr(brakes.level)
        w.arr(brakes.mach)
        w.arr(brakes.cd)
        w.f64(brakes.reference_area_m2)
        w.u32(1 if brakes.override else 0)
    raw = name.encode("utf-8")
    w.u32(len(raw))
    w.parts.append(raw)
    w.parts.append(END)
    return b"".join(w.parts)
