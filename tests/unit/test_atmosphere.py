"""US Standard Atmosphere 1976 against the standard's own tables.

Reference values: U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335),
Table I, geometric altitude, SI units (temperature to 6, pressure and density to 5
significant figures; speed of sound to 5).  Rounding to 5 figures allows 5e-5 relative,
so rtol 1e-4 is used (the issue asks 1e-3 or better).
"""

import math

import pytest

from rocketfmu.core.atmosphere import (density_and_sound_speed, geopotential_altitude, standard_atmosphere,
                                       temperature_pressure)

# (geometric altitude m, T K, p Pa, rho kg/m3, a m/s) -- Table I of the 1976 standard.
TABLE_I = [
    (-5000.0, 320.676, 1.7776e5, 1.9311, 358.99),   # layer 0 extended below sea level
    (0.0, 288.150, 1.01325e5, 1.2250, 340.29),      # layer 0
    (5000.0, 255.676, 5.4048e4, 7.3643e-1, 320.55),  # layer 0
    (15000.0, 216.650, 1.2111e4, 1.9476e-1, 295.07),  # layer 1 (isothermal)
    (25000.0, 221.552, 2.5492e3, 4.0084e-2, 298.39),  # layer 2
    (40000.0, 250.350, 2.8714e2, 3.9957e-3, 317.19),  # layer 3
    (50000.0, 270.650, 7.9779e1, 1.0269e-3, 329.80),  # layer 4 (isothermal)
    (60000.0, 247.021, 2.1958e1, 3.0968e-4, 315.07),  # layer 5
    (75000.0, 208.399, 2.3881, 3.9921e-5, 289.40),    # layer 6
]


@pytest.mark.parametrize("z, t_ref, p_ref, rho_ref, a_ref", TABLE_I)
def test_matches_1976_table(z, t_ref, p_ref, rho_ref, a_ref):
    t, p, rho, a = standard_atmosphere(z)
    assert t == pytest.approx(t_ref, rel=1e-5)
    assert p == pytest.approx(p_ref, rel=1e-4)
    assert rho == pytest.approx(rho_ref, rel=1e-4)
    assert a == pytest.approx(a_ref, rel=1e-4)


def test_85_km_pressure_and_density():
    # Table I at 85 km: p = 4.4568e-1 Pa, rho = 8.2196e-6 kg/m3; molecular-scale temperature 188.893 K
    # (the table's kinetic temperature differs by the M/M0 ratio above 80 km, which this model omits).
    t, p, rho, _ = standard_atmosphere(85000.0)
    assert t == pytest.approx(188.893, rel=1e-5)
    assert p == pytest.approx(4.4568e-1, rel=1e-4)
    assert rho == pytest.approx(8.2196e-6, rel=1e-4)


def test_geopotential_altitude():
    # Eq. 18 of the standard; 85.5 km geometric -> 84.365 km geopotential (rounded to the metre).
    assert round(geopotential_altitude(85500.0)) == 84365


@pytest.mark.parametrize("z_break", [11019.1, 20063.1, 32161.9, 47350.1, 51412.5, 71802.0, 86000.0])
def test_continuous_at_layer_boundaries(z_break):
    # Geometric altitudes of the geopotential layer bases (Table 4 of the standard).
    lo = temperature_pressure(z_break - 1e-3)
    hi = temperature_pressure(z_break + 1e-3)
    assert hi[0] == pytest.approx(lo[0], rel=1e-6)
    assert hi[1] == pytest.approx(lo[1], rel=1e-6)


def test_continues_above_86_km():
    # Above 86 km the model is isothermal at the molecular-scale temperature of 84.852 km
    # geopotential, 186.946 K (Table 4 of the standard); pressure keeps falling, stays positive.
    ps = [temperature_pressure(z)[1] for z in (86000.0, 100000.0, 150000.0, 300000.0)]
    assert all(b < a for a, b in zip(ps, ps[1:]))
    assert ps[-1] > 0.0
    assert temperature_pressure(120000.0)[0] == pytest.approx(186.946, rel=1e-5)


@pytest.mark.parametrize("z", [-300.0, 0.0, 1234.5, 10999.0, 11500.0, 30000.0, 90000.0])
def test_fast_path_equals_general(z):
    t, p, rho, a = standard_atmosphere(z)
    rho2, a2 = density_and_sound_speed(z)
    assert rho2 == pytest.approx(rho, rel=1e-13)
    assert a2 == pytest.approx(a, rel=1e-13)
    assert math.isfinite(t)
