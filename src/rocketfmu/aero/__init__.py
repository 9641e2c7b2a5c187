"""Aerodynamics from geometry: drag build-up, centre of pressure, centre of gravity, margin.

Pure functions in SI (``geometry``, ``drag``, ``stability``); :func:`cd_rows` turns a geometry
into the Cd(Mach, altitude) table the core flies (standard library only, so the FMU carries it);
``attitude`` builds what the rocket's axis needs to weathercock (core.model.Attitude).
"""

from __future__ import annotations

import math

from ..core.atmosphere import standard_atmosphere
from .drag import DragBreakdown, drag, dynamic_viscosity
from .geometry import FinSet, Geometry, Nose, Protuberance, Section
from .stability import StabilityPoint, center_of_gravity, center_of_pressure, static_margin_cal, surface_terms

__all__ = ["Geometry", "Nose", "Section", "FinSet", "Protuberance", "DragBreakdown", "StabilityPoint", "drag",
           "analyze", "cd_table", "cd_rows", "air_of", "reynolds_number", "center_of_pressure", "center_of_gravity",
           "static_margin_cal", "surface_terms", "TABLE_MACH", "TABLE_ALTITUDES_M", "attitude_tables",
           "geometry_attitude", "stability_attitude", "MassComponent", "MassLayout", "StabilitySpec"]

#: Mach numbers of the table handed to the core: dense through the transonic rise.
TABLE_MACH = tuple([round(0.01 + 0.05 * i, 4) for i in range(18)] + [0.9, 0.925, 0.95, 0.975, 1.0, 1.025, 1.05,
                                                                      1.1, 1.2, 1.3, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0])


#: Altitudes above the pad (m) of the rows of the core's drag table from geometry: Cd follows the
#: Reynolds numbers of the air along the flight (linear between rows; a polished body's turbulent
#: friction coefficient grows by about 1.5 % per km of climb as the density falls; a roughness-limited
#: one does not change).
TABLE_ALTITUDES_M = (0.0, 1500.0, 3000.0, 6000.0, 10000.0, 15000.0, 25000.0)


def _standard_air(altitude_m: float) -> tuple[float, float, float]:
    t, _, rho, a = standard_atmosphere(altitude_m)
    return t, rho, a


def reynolds_number(g: Geometry, mach: float, altitude_m: float, air=None) -> float:
    """V L / nu of the whole rocket at a Mach number and altitude (m MSL).  air(z) -> (temperature
    K, density kg/m^3, speed of sound m/s) at z m MSL; US 1976 by default."""
    t, rho, a = (air or _standard_air)(altitude_m)
    return rho * mach * a * g.length_m / dynamic_viscosity(t)


def analyze(g: Geometry, mach: float, altitude_m: float = 0.0, air=None) -> tuple[DragBreakdown, StabilityPoint]:
    """The drag breakdown and the centre of pressure at a Mach number and altitude (m MSL)."""
    return drag(g, mach, reynolds_number(g, mach, altitude_m, air)), center_of_pressure(g, mach)


def cd_table(g: Geometry, altitude_m: float = 0.0, mach=TABLE_MACH, air=None) -> tuple[tuple, tuple]:
    """(Mach, Cd) at the Reynolds numbers of one altitude (m MSL)."""
    cds = tuple(analyze(g, m, altitude_m, air)[0].total for m in mach)
    return tuple(mach), cds


def cd_rows(g: Geometry, site_elevation_m: float, air=None, altitudes_agl_m=TABLE_ALTITUDES_M,
            mach=TABLE_MACH) -> tuple[tuple, tuple, tuple]:
    """(Mach, altitudes m AGL, rows of Cd): the flight's table (core.tables.Table2D), each row at
    the Reynolds numbers of its altitude's air (``air`` as in reynolds_number: the day's weather,
    or US 1976)."""
    rows = tuple(cd_table(g, site_elevation_m + z, mach, air)[1] for z in altitudes_agl_m)
    return tuple(mach), tuple(altitudes_agl_m), rows


def air_of(table) -> object:
    """air(z) for reynolds_number from a core AtmosphereTable (None: US 1976)."""
    if table is None:
        return None

    def air(z_m: float) -> tuple[float, float, float]:
        t, _, rho, a, _, _ = table.at(z_m)
        return t, rho, a
    return air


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
    # The geometry's CG is the whole structure's (every stage's); what the flight carries beyond it
    # is motor, placed at the first motor's centre (exact for one stage; for several, the upper
    # motors are lumped there too).
    structure = sum(st.structure_mass_kg for st in cfg.stages) * cfg.dry_mass_scale
    out = {}
    for key, kind in (("stability_margin_rail_exit_cal", "rail_exit"), ("stability_margin_burnout_cal", "burnout")):
        e = result.event(kind)
        if e is None:
            continue
        i = min(range(len(result.t)), key=lambda j: abs(result.t[j] - e.time_s))
        mach = max(0.01, float(result.mach[i]))
        out[key] = margin_cal(g, mach, structure, max(0.0, e.mass_kg - structure))
    return out


# Last: aero.attitude uses TABLE_MACH and motor_cg_m defined above.
from .attitude import (MassComponent, MassLayout, StabilitySpec, attitude_tables,  # noqa: E402
                       geometry_attitude, stability_attitude)
