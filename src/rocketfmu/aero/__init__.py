"""Aerodynamics from geometry: drag build-up, centre of pressure, centre of gravity, margin.

Pure functions in SI (``geometry``, ``drag``, ``stability``); :func:`cd_table` turns a geometry
into the Cd(Mach) table the core flies (standard library only, so the FMU carries it).
"""

from __future__ import annotations

import math

from ..core.atmosphere import standard_atmosphere
from .drag import DragBreakdown, drag, dynamic_viscosity
from .geometry import FinSet, Geometry, Nose, Protuberance, Section
from .stability import StabilityPoint, center_of_gravity, center_of_pressure, static_margin_cal

__all__ = ["Geometry", "Nose", "Section", "FinSet", "Protuberance", "DragBreakdown", "StabilityPoint", "drag",
           "analyze", "cd_table", "reynolds_number", "center_of_pressure", "center_of_gravity", "static_margin_cal",
           "TABLE_MACH"]

#: Mach numbers of the table handed to the core: dense through the transonic rise.
TABLE_MACH = tuple([round(0.01 + 0.05 * i, 4) for i in range(18)] + [0.9, 0.925, 0.95, 0.975, 1.0, 1.025, 1.05,
                                                                      1.1, 1.2, 1.3, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0])


def reynolds_number(g: Geometry, mach: float, altitude_m: float) -> float:
    """V L / nu of the whole rocket at a Mach number and altitude (m MSL, US 1976 air)."""
    t, p, rho, a = standard_atmosphere(altitude_m)
    return rho * mach * a * g.length_m / dynamic_viscosity(t)


def analyze(g: Geometry, mach: float, altitude_m: float = 0.0) -> tuple[DragBreakdown, StabilityPoint]:
    """The drag breakdown and the centre of pressure at a Mach number and altitude (m MSL)."""
    return drag(g, mach, reynolds_number(g, mach, altitude_m)), center_of_pressure(g, mach)


def cd_table(g: Geometry, altitude_m: float = 0.0, mach=TABLE_MACH) -> tuple[tuple, tuple]:
    """(Mach, Cd) at the Reynolds numbers of an altitude (m MSL): the flight's table.

    The Reynolds number follows the speed along the table; its altitude is the one given (the
    builder passes the site's plus a third of the expected apogee, where the drag matters most:
    between the pad and 3 km the friction coefficient changes by under 4 %)."""
    cds = tuple(analyze(g, m, altitude_m)[0].total for m in mach)
    return tuple(mach), cds


def motor_cg_m(g: Geometry) -> float:
    """The motor's centre, m from the nose tip (its aft end at the body's end by default)."""
    aft = g.motor_position_m if g.motor_position_m is not None else g.length_m
    return aft - 0.5 * (g.motor_length_m or 0.0)


def margin_cal(g: Geometry, mach: float, structure_mass_kg: float, motor_mass_kg: float) -> float | None:
    """Static margin (calibers) at a Mach number with this much motor (casing + propellant) aboard;
    None without the geometry's CG."""
    if g.cg_m is None:
        return None
    cp = center_of_pressure(g, mach).cp_m
    cg = center_of_gravity(structure_mass_kg, g.cg_m, motor_mass_kg, motor_cg_m(g))
    return static_margin_cal(cp, cg, g.max_diameter_m) if math.isfinite(cp) else None


#: Static margins outside these (calibers) draw a warning: under 1 the rocket may tumble or
#: cone, over 4 it weathercocks hard into the wind (the usual rule of thumb, e.g. Niskanen 3.2).
MARGIN_LOW_CAL, MARGIN_HIGH_CAL = 1.0, 4.0


def flight_margins(cfg, result) -> dict:
    """Static margins (calibers) at rail exit and at burnout of a simulated flight of a rocket with
    [geometry] and its CG: at the Mach number and with the mass of each event.  {} otherwise."""
    g = getattr(cfg, "geometry", None)
    if g is None or g.cg_m is None:
        return {}
    structure = cfg.stages[0].structure_mass_kg * cfg.dry_mass_scale
    out = {}
    for key, kind in (("stability_margin_rail_exit_cal", "rail_exit"), ("stability_margin_burnout_cal", "burnout")):
        e = result.event(kind)
        if e is None:
            continue
        i = min(range(len(result.t)), key=lambda j: abs(result.t[j] - e.time_s))
        mach = max(0.01, float(result.mach[i]))
        out[key] = margin_cal(g, mach, structure, max(0.0, e.mass_kg - structure))
    return out
