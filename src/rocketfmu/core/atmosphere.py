"""U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335), lower 86 km.

Pure functions of geometric altitude above mean sea level in metres; standard
library only.  Below 86 km geometric (84.852 km geopotential) the seven layers
of the standard's Table 4 are used with the hydrostatic equations 33a/33b.
Above that the model continues as an isothermal layer at the 84.852 km
molecular-scale temperature (186.946 K), so every quantity stays continuous and
positive up to any altitude a sounding rocket reaches.  (The standard's upper
model changes composition above 86 km; below ~100 km the difference is a few
per cent in density, where the dynamic pressure is already negligible.)

The thesis' SIAtm.m is an older layer table (288.16 K, R = 287, layers to
105 km); the 1976 standard is what the issue and users expect, so it replaces it.
"""

from __future__ import annotations

import math
from typing import NamedTuple

#: Standard sea-level gravity g0, m/s^2 (1976 standard, Table 2).
G0_M_S2 = 9.80665
#: Effective Earth radius r0 used for geopotential altitude, m (1976 standard, eq. 18).
R0_GEOPOTENTIAL_M = 6356766.0
#: Gas constant of air R* / M0, J/(kg K): 8314.32 / 28.9644 (1976 standard, Table 2).
R_AIR_J_KG_K = 8314.32 / 28.9644
#: Ratio of specific heats of air (1976 standard, eq. 50).
GAMMA_AIR = 1.4
#: Sea-level pressure, Pa, and temperature, K (1976 standard, Table 2).
P0_PA = 101325.0
T0_K = 288.15

# Table 4 of the 1976 standard: geopotential base altitude Hb (m') and lapse rate Lb (K/m').
_LAYER_BASES_M = (0.0, 11000.0, 20000.0, 32000.0, 47000.0, 51000.0, 71000.0, 84852.0)
_LAPSE_K_M = (-0.0065, 0.0, 0.001, 0.0028, 0.0, -0.0028, -0.002, 0.0)


def _layer_table():
    """Base temperature (K) and pressure (Pa) at each layer base, integrated upward."""
    temps = [T0_K]
    pressures = [P0_PA]
    g_over_r = G0_M_S2 / R_AIR_J_KG_K
    for i in range(1, len(_LAYER_BASES_M)):
        dh = _LAYER_BASES_M[i] - _LAYER_BASES_M[i - 1]
        tb, pb, lb = temps[-1], pressures[-1], _LAPSE_K_M[i - 1]
        t_top = tb + lb * dh
        if lb == 0.0:
            p_top = pb * math.exp(-g_over_r * dh / tb)
        else:
            p_top = pb * (tb / t_top) ** (g_over_r / lb)
        temps.append(t_top)
        pressures.append(p_top)
    return tuple(temps), tuple(pressures)


_BASE_T_K, _BASE_P_PA = _layer_table()
_G_OVER_R = G0_M_S2 / R_AIR_J_KG_K
_LAYERS = tuple(
    (_LAYER_BASES_M[i], _LAPSE_K_M[i], _BASE_T_K[i], _BASE_P_PA[i],
     (_G_OVER_R / _LAPSE_K_M[i]) if _LAPSE_K_M[i] != 0.0 else 0.0)
    for i in range(len(_LAYER_BASES_M))
)


def geopotential_altitude(z_m: float) -> float:
    """Geopotential altitude H (m') of geometric altitude z (m): H = r0 z / (r0 + z), eq. 18."""
    return R0_GEOPOTENTIAL_M * z_m / (R0_GEOPOTENTIAL_M + z_m)


def _layer(h: float):
    # Linear scan from the top: rockets spend most time in the first layer, checked last,
    # but the scan is at most eight comparisons.
    layers = _LAYERS
    i = 7
    while i > 0 and h < layers[i][0]:
        i -= 1
    return layers[i]


def temperature_pressure(z_m: float) -> tuple[float, float]:
    """Kinetic temperature (K) and pressure (Pa) at geometric altitude z_m (m above MSL).

    Eqs. 23 (temperature) and 33a/33b (pressure) of the 1976 standard.  Below sea
    level the first layer is extended downward (the standard's table starts at -5 km).
    """
    h = R0_GEOPOTENTIAL_M * z_m / (R0_GEOPOTENTIAL_M + z_m)
    hb, lb, tb, pb, expo = _layer(h)
    if lb == 0.0:
        return tb, pb * math.exp(-_G_OVER_R * (h - hb) / tb)
    t = tb + lb * (h - hb)
    return t, pb * (tb / t) ** expo


_TROPO_EXP = _G_OVER_R / 0.0065
_RHO_K = 1.0 / R_AIR_J_KG_K
_A_K = GAMMA_AIR * R_AIR_J_KG_K


def density_and_sound_speed(z_m: float) -> tuple[float, float]:
    """Air density (kg/m^3) and speed of sound (m/s) at geometric altitude z_m (m above MSL).

    rho = p / (R T) (eq. 42), a = sqrt(gamma R T) (eq. 50).  This is the hot-path
    call of the equations of motion, so the first layer (where rockets spend most
    of their flight) is written out; it is the same formula as temperature_pressure.
    """
    h = R0_GEOPOTENTIAL_M * z_m / (R0_GEOPOTENTIAL_M + z_m)
    if 0.0 <= h < 11000.0:
        t = T0_K - 0.0065 * h
        p = P0_PA * (t / T0_K) ** _TROPO_EXP
    else:
        t, p = temperature_pressure(z_m)
    return p * _RHO_K / t, math.sqrt(_A_K * t)


def standard_atmosphere(z_m: float) -> tuple[float, float, float, float]:
    """(temperature K, pressure Pa, density kg/m^3, speed of sound m/s) at z_m metres above MSL."""
    t, p = temperature_pressure(z_m)
    return t, p, p / (R_AIR_J_KG_K * t), math.sqrt(GAMMA_AIR * R_AIR_J_KG_K * t)


class AtmosphereTable(NamedTuple):
    """The day's air on a uniform altitude grid, as the equations of motion read it.

    Built once per flight by ``rocketfmu.environment`` from a weather file, a sounding or
    adjusted ground conditions; the core interpolates it linearly (no I/O, no numpy here).
    Row i is at z0_m + i dz_m, geometric altitude above mean sea level (m).
    density_kg_m3, sound_speed_m_s, temperature_k, pressure_pa: the air at each row.
    wind_east_m_s, wind_north_m_s: the wind (towards east / north, m/s) at each row.
    density_ratio_above: above the last row the air is the US 1976 atmosphere with its
    density scaled by this ratio (the builder makes the last row standard in temperature
    and windless, so the continuation is continuous).
    description: where the table came from (file, site, time), for reports.
    """

    z0_m: float
    dz_m: float
    density_kg_m3: tuple
    sound_speed_m_s: tuple
    temperature_k: tuple
    pressure_pa: tuple
    wind_east_m_s: tuple
    wind_north_m_s: tuple
    density_ratio_above: float = 1.0
    description: str = ""

    @property
    def top_m(self) -> float:
        """Altitude of the last row, m above MSL."""
        return self.z0_m + self.dz_m * (len(self.density_kg_m3) - 1)

    def at(self, z_m: float) -> tuple[float, float, float, float, float, float]:
        """(temperature K, pressure Pa, density kg/m^3, speed of sound m/s, wind east, wind north m/s)
        at geometric altitude z_m (m above MSL), interpolated as the force model does."""
        last = len(self.density_kg_m3) - 1
        s = (z_m - self.z0_m) / self.dz_m
        if s >= last:
            t, p, rho, a = standard_atmosphere(z_m)
            return t, p * self.density_ratio_above, rho * self.density_ratio_above, a, 0.0, 0.0
        i, f = (int(s), s - int(s)) if s > 0.0 else (0, 0.0)

        def lerp(col):
            return col[i] + (col[i + 1] - col[i]) * f
        return (lerp(self.temperature_k), lerp(self.pressure_pa), lerp(self.density_kg_m3),
                lerp(self.sound_speed_m_s), lerp(self.wind_east_m_s), lerp(self.wind_north_m_s))
