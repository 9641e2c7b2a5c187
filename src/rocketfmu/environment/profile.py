"""Atmosphere profiles and the altitude tables the core flies through (standard library only).

A :class:`Profile` is the air at a few altitudes, as a weather file or a sounding gives it.
:func:`table_of` turns it, once per flight, into the uniform-grid
:class:`~rocketfmu.core.atmosphere.AtmosphereTable` that the equations of motion read:

- between levels, temperature and wind are linear in altitude and pressure is linear in
  log-pressure (exact for an isothermal layer, within 1e-4 of the hydrostatic pressure for
  the lapse rates of the lower atmosphere over ERA5's 25 hPa spacing);
- below the lowest level, the lowest layer's temperature gradient and log-pressure slope
  continue and the wind is held;
- above the highest level, the temperature's difference from US 1976 and the wind fade to
  zero over ``blend_m`` (a cosine ramp, so values and slopes are continuous), pressure is
  integrated hydrostatically; above the table the core continues with US 1976 scaled to
  meet its last row.

Density is p / (R T) and the speed of sound sqrt(gamma R T) with the 1976 standard's dry-air
constants (humidity is not modelled: it changes density by under 1 % at ground level).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ..core.atmosphere import (G0_M_S2, GAMMA_AIR, R0_GEOPOTENTIAL_M, R_AIR_J_KG_K, AtmosphereTable,
                               standard_atmosphere)
from ..core.errors import ConfigError

#: Table spacing, m: linear interpolation of density over 20 m is within 1e-6 of the exponential.
TABLE_STEP_M = 20.0
#: Distance over which a profile blends into US 1976 above its top level, m.
BLEND_M = 10000.0


@dataclass(frozen=True)
class Profile:
    """The air at levels of increasing geometric altitude above mean sea level.

    altitude_m (m MSL), temperature_k (K), pressure_pa (Pa), wind_east_m_s and
    wind_north_m_s (m/s, the direction the air moves towards).  source: where it came from.
    """

    altitude_m: tuple[float, ...]
    temperature_k: tuple[float, ...]
    pressure_pa: tuple[float, ...]
    wind_east_m_s: tuple[float, ...]
    wind_north_m_s: tuple[float, ...]
    source: str = ""

    def __post_init__(self):
        problems = []
        n = len(self.altitude_m)
        cols = (self.temperature_k, self.pressure_pa, self.wind_east_m_s, self.wind_north_m_s)
        if any(len(c) != n for c in cols):
            problems.append("every column needs one value per level")
        elif n < 2:
            problems.append(f"{n} level(s): a profile needs at least two")
        else:
            for name, col in zip(("altitude", "temperature", "pressure", "wind east", "wind north"),
                                 (self.altitude_m,) + cols):
                bad = [v for v in col if not math.isfinite(v)]
                if bad:
                    problems.append(f"{name} has non-finite values ({bad[0]!r})")
            for a, b in zip(self.altitude_m, self.altitude_m[1:]):
                if not b > a:
                    problems.append(f"altitudes must increase: {a:g} m then {b:g} m")
                    break
            t_bad = [v for v in self.temperature_k if not 150.0 <= v <= 350.0]
            if t_bad:
                problems.append(f"temperature {t_bad[0]:g} K is outside 150-350 K (are the units right?)")
            if any(not v > 0 for v in self.pressure_pa):
                problems.append("pressures must be > 0 Pa")
            elif any(not b < a for a, b in zip(self.pressure_pa, self.pressure_pa[1:])):
                problems.append("pressure must fall as altitude rises")
        if problems:
            raise ConfigError(problems, self.source or "atmosphere profile")

    @property
    def top_m(self) -> float:
        return self.altitude_m[-1]

    def at(self, z_m: float) -> tuple[float, float, float, float]:
        """(temperature K, pressure Pa, wind east, wind north m/s) at z_m (m MSL) inside the levels
        (held/extrapolated as :func:`table_of` does below the lowest one)."""
        zs = self.altitude_m
        if z_m <= zs[0]:
            i = 0
        elif z_m >= zs[-1]:
            i = len(zs) - 2
        else:
            lo, hi = 0, len(zs) - 1
            while hi - lo > 1:
                mid = (lo + hi) // 2
                if zs[mid] <= z_m:
                    lo = mid
                else:
                    hi = mid
            i = lo
        z0, z1 = zs[i], zs[i + 1]
        f = (z_m - z0) / (z1 - z0)
        below = z_m < zs[0]
        t = self.temperature_k[i] + (self.temperature_k[i + 1] - self.temperature_k[i]) * f
        lp0, lp1 = math.log(self.pressure_pa[i]), math.log(self.pressure_pa[i + 1])
        p = math.exp(lp0 + (lp1 - lp0) * f)
        if below:
            return t, p, self.wind_east_m_s[0], self.wind_north_m_s[0]
        fw = min(f, 1.0)
        we = self.wind_east_m_s[i] + (self.wind_east_m_s[i + 1] - self.wind_east_m_s[i]) * fw
        wn = self.wind_north_m_s[i] + (self.wind_north_m_s[i + 1] - self.wind_north_m_s[i]) * fw
        return t, p, we, wn


def gravity_at_sea_level(latitude_deg: float) -> float:
    """Normal gravity on the WGS84 ellipsoid, m/s^2 (Somigliana's formula, NIMA TR8350.2 eq. 4-1)."""
    s2 = math.sin(math.radians(latitude_deg)) ** 2
    return 9.7803253359 * (1.0 + 0.00193185265241 * s2) / math.sqrt(1.0 - 0.00669437999013 * s2)


def earth_radius_at(latitude_deg: float) -> float:
    """Geocentric radius of the WGS84 ellipsoid at a latitude, m."""
    a, b = 6378137.0, 6356752.314245
    c, s = math.cos(math.radians(latitude_deg)), math.sin(math.radians(latitude_deg))
    return math.sqrt(((a * a * c) ** 2 + (b * b * s) ** 2) / ((a * c) ** 2 + (b * s) ** 2))


def geometric_altitude(geopotential_height_m: float, latitude_deg: float | None = None) -> float:
    """Geometric altitude above MSL (m) of a geopotential height H = Phi / g0 (m').

    With gravity g(z) = g_phi (R / (R + z))^2 (normal gravity g_phi at the latitude, R the
    ellipsoid's radius there), g0 H = integral of g dz = g_phi R z / (R + z), so
    z = R H' / (R - H') with H' = H g0 / g_phi.  Without a latitude, the 1976 standard's
    r0 = 6 356 766 m and g0 (its eq. 18).
    """
    if latitude_deg is None:
        r, hp = R0_GEOPOTENTIAL_M, geopotential_height_m
    else:
        r = earth_radius_at(latitude_deg)
        hp = geopotential_height_m * G0_M_S2 / gravity_at_sea_level(latitude_deg)
    return r * hp / (r - hp)


def _smooth_fade(u: float) -> float:
    """1 at u <= 0 falling to 0 at u >= 1 with zero slope at both ends (cosine ramp)."""
    if u <= 0.0:
        return 1.0
    if u >= 1.0:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * u))


def table_of(profile: Profile, bottom_m: float | None = None, *, step_m: float = TABLE_STEP_M,
             blend_m: float = BLEND_M, description: str = "") -> AtmosphereTable:
    """The core's table of a profile, from bottom_m (m MSL; default: the lowest level) to
    blend_m above the top level.  See the module docstring for the interpolation."""
    if not step_m > 0:
        raise ConfigError(f"table step {step_m!r} m must be > 0")
    z0 = profile.altitude_m[0] if bottom_m is None else min(bottom_m, profile.altitude_m[0])
    z0 = math.floor(z0 / step_m) * step_m
    top = profile.top_m
    n = int(math.ceil((top + blend_m - z0) / step_m)) + 1
    t_top, p_top, we_top, wn_top = profile.at(top)
    dt_top = t_top - standard_atmosphere(top)[0]
    temps, press, east, north = [], [], [], []
    p_prev = z_prev = t_prev = None
    for i in range(n):
        z = z0 + i * step_m
        if z <= top:
            t, p, we, wn = profile.at(z)
        else:
            w = _smooth_fade((z - top) / blend_m)
            t = standard_atmosphere(z)[0] + dt_top * w
            we, wn = we_top * w, wn_top * w
            za = top if z_prev < top else z_prev
            pa = p_top if z_prev < top else p_prev
            ta = t_top if z_prev < top else t_prev
            p = pa * math.exp(-_hydro(za, z, ta, t))
        temps.append(t)
        press.append(p)
        east.append(we)
        north.append(wn)
        p_prev, z_prev, t_prev = p, z, t
    rho = tuple(p / (R_AIR_J_KG_K * t) for p, t in zip(press, temps))
    sound = tuple(math.sqrt(GAMMA_AIR * R_AIR_J_KG_K * t) for t in temps)
    z_last = z0 + (n - 1) * step_m
    t_std, _, rho_std, _ = standard_atmosphere(z_last)
    # The last row is standard in temperature and windless (the fade has ended): make it
    # exactly so, so that the continuation above it is continuous.
    temps[-1] = t_std
    east[-1] = north[-1] = 0.0
    ratio = press[-1] / (R_AIR_J_KG_K * t_std) / rho_std
    rho = rho[:-1] + (press[-1] / (R_AIR_J_KG_K * t_std),)
    sound = sound[:-1] + (math.sqrt(GAMMA_AIR * R_AIR_J_KG_K * t_std),)
    return AtmosphereTable(z0, step_m, rho, sound, tuple(temps), tuple(press), tuple(east), tuple(north), ratio,
                           description or profile.source)


def _hydro(za: float, zb: float, ta: float, tb: float) -> float:
    """ln(p_a / p_b) across [za, zb] (m MSL) with temperatures ta, tb (K): the hydrostatic
    integral of g(z) / (R T(z)) by the trapezoid rule (gravity as the 1976 standard's)."""
    def g(z):
        r = R0_GEOPOTENTIAL_M / (R0_GEOPOTENTIAL_M + z)
        return G0_M_S2 * r * r
    return 0.5 * (zb - za) * (g(za) / ta + g(zb) / tb) / R_AIR_J_KG_K


def standard_profile(bottom_m: float = -500.0, top_m: float = 11000.0, step_m: float = 100.0,
                     temperature_offset_k: float = 0.0, pressure_at: tuple[float, float] | None = None,
                     wind: tuple[float, float] = (0.0, 0.0), source: str = "US 1976") -> Profile:
    """US 1976 with a temperature offset (K), optionally re-anchored to a pressure (altitude m
    MSL, pressure Pa) by hydrostatic integration, with a constant wind (east, north m/s)."""
    zs = [bottom_m + i * step_m for i in range(int(round((top_m - bottom_m) / step_m)) + 1)]
    temps = [standard_atmosphere(z)[0] + temperature_offset_k for z in zs]
    if pressure_at is None and temperature_offset_k == 0.0:
        press = [standard_atmosphere(z)[1] for z in zs]
    else:
        z_ref, p_ref = pressure_at if pressure_at is not None else (zs[0], standard_atmosphere(zs[0])[1])
        # Cumulative hydrostatic integral on a 10 m grid (trapezoid error below 1e-7), then
        # shifted so that the pressure at z_ref is p_ref.
        sub = 10
        n_levels = len(zs)
        fine = [zs[0] + k * step_m / sub for k in range(n_levels * sub - sub + 1)]
        lnp = [0.0]
        t_prev = standard_atmosphere(fine[0])[0] + temperature_offset_k
        for za, zb in zip(fine, fine[1:]):
            tb = standard_atmosphere(zb)[0] + temperature_offset_k
            lnp.append(lnp[-1] - _hydro(za, zb, t_prev, tb))
            t_prev = tb
        k = min(len(fine) - 2, max(0, int((z_ref - fine[0]) / (step_m / sub))))
        f = (z_ref - fine[k]) / (fine[k + 1] - fine[k])
        shift = math.log(p_ref) - (lnp[k] + (lnp[k + 1] - lnp[k]) * f)
        press = [math.exp(lnp[i * sub] + shift) for i in range(n_levels)]
    n = len(zs)
    return Profile(tuple(zs), tuple(temps), tuple(press), (wind[0],) * n, (wind[1],) * n, source)


def adjusted_standard(site_elevation_m: float, ground_temperature_k: float | None = None,
                      ground_pressure_pa: float | None = None) -> Profile:
    """US 1976 made to match a measured ground temperature (K) and/or pressure (Pa) at the site.

    The temperature offset at the ground holds through the troposphere (to 11 km), then fades
    into the standard over BLEND_M; the pressure is integrated hydrostatically from the
    ground value (the standard's own at the site when only the temperature is given).
    """
    problems = []
    if ground_temperature_k is not None and not 200.0 <= ground_temperature_k <= 340.0:
        problems.append(f"ground temperature {ground_temperature_k!r} K must be between 200 and 340 K "
                        f"(-73 to 67 C)")
    if ground_pressure_pa is not None and not 30000.0 <= ground_pressure_pa <= 110000.0:
        problems.append(f"ground pressure {ground_pressure_pa!r} Pa must be between 30000 and 110000 Pa "
                        f"(300 to 1100 hPa)")
    if problems:
        raise ConfigError(problems)
    t_std, p_std, _, _ = standard_atmosphere(site_elevation_m)
    dt = (ground_temperature_k - t_std) if ground_temperature_k is not None else 0.0
    p = ground_pressure_pa if ground_pressure_pa is not None else p_std
    parts = []
    if ground_temperature_k is not None:
        parts.append(f"{ground_temperature_k:g} K")
    if ground_pressure_pa is not None:
        parts.append(f"{ground_pressure_pa:g} Pa")
    return standard_profile(min(-500.0, site_elevation_m - 500.0), 11000.0, 100.0, dt, (site_elevation_m, p),
                            source=f"US 1976 adjusted to {' and '.join(parts) or 'itself'} at {site_elevation_m:g} m")
