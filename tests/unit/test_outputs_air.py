"""The static air at the rocket (core.model.air_at; Outputs.pressure_pa / temperature_k).

Reference values: U.S. Standard Atmosphere, 1976 (NOAA-S/T 76-1562), Table I, geometric altitude,
SI units (temperature to 6 significant figures, pressure to 5): rtol 1e-5 and 1e-4 allow that
rounding.  11 000 m geometric is 10 981 m' geopotential (eq. 18), still in the first layer: 216.774 K
there, not the 216.650 K of the tropopause (11 000 m', 11 019 m geometric).
"""

import dataclasses
import math

import pytest

from rocketfmu import FlightStepper, Outputs, build_model, load_preset
from rocketfmu.core.atmosphere import AtmosphereTable, geopotential_altitude, temperature_pressure
from rocketfmu.core.model import air_at

# (geometric altitude m above MSL, T K, p Pa) -- Table I of the 1976 standard.
TABLE_I = [
    (0.0, 288.150, 1.01325e5),
    (1000.0, 281.651, 8.9876e4),
    (11000.0, 216.774, 2.2700e4),
    (20000.0, 216.650, 5.5293e3),
]


def _model(site_m):
    return dataclasses.replace(build_model(load_preset("enterprise")), site_elevation_m=site_m)


@pytest.mark.parametrize("z, t_ref, p_ref", TABLE_I)
def test_standard_air_at_site_plus_altitude(z, t_ref, p_ref):
    # The same z reached from two sites: air_at adds site_elevation_m and the altitude AGL.
    for site in (0.0, z / 2.0):
        t, p = air_at(_model(site), z - site)
        assert t == pytest.approx(t_ref, rel=1e-5) and p == pytest.approx(p_ref, rel=1e-4), (site, t, p)


def test_11_km_geometric_is_below_the_tropopause():
    assert geopotential_altitude(11000.0) == pytest.approx(10981.0, abs=0.5)  # Table I's H column
    t, _ = air_at(_model(0.0), 11000.0)
    assert t > 216.65 + 0.1  # not yet the isothermal layer


def test_outputs_carry_the_air_in_the_last_fields():
    """pressure_pa and temperature_k come after every older field, the attitude's angles after them:
    positional uses do not shift."""
    assert Outputs._fields[-5:] == ("pressure_pa", "temperature_k", "angle_of_attack_rad", "pitch_rad", "yaw_rad")
    assert Outputs._fields.index("specific_force_m_s2") == 22  # regression: the index before them
    st = FlightStepper(_model(1000.0), "pp", "rk4", 0.01)
    s0, _ = st.start()
    o = st.outputs(s0)
    assert o.altitude_m == 0.0
    assert o.temperature_k == pytest.approx(281.651, rel=1e-5) and o.pressure_pa == pytest.approx(8.9876e4, rel=1e-4)
    s, _ = st.advance(s0, 8.0)  # climbing, thousands of metres up
    o = st.outputs(s)
    assert o.altitude_m > 1000.0
    assert (o.temperature_k, o.pressure_pa) == temperature_pressure(1000.0 + o.altitude_m)
    assert o.pressure_pa < 8.9876e4


def test_outputs_once_landed_are_the_air_on_the_ground():
    st = FlightStepper(_model(1000.0), "pp", "rk4", 0.05)
    s, _ = st.start()
    s, _ = st.advance(s, 400.0)
    assert s.landed and s.lifted_off
    o = st.outputs(s)
    assert o.speed_m_s == 0.0 and o.altitude_m <= 0.0  # at rest on the ground
    assert (o.temperature_k, o.pressure_pa) == temperature_pressure(1000.0 + o.altitude_m)
    assert o.pressure_pa == pytest.approx(8.9876e4, rel=2e-4)


def _table():
    # Hand-made air, rows at 0, 100 and 200 m above MSL; above 200 m the standard scaled by 0.9.
    return AtmosphereTable(z0_m=0.0, dz_m=100.0, density_kg_m3=(1.2, 1.1, 1.0), sound_speed_m_s=(340.0, 339.0, 338.0),
                           temperature_k=(300.0, 299.0, 297.0), pressure_pa=(100000.0, 98800.0, 97700.0),
                           wind_east_m_s=(0.0, 0.0, 0.0), wind_north_m_s=(0.0, 0.0, 0.0), density_ratio_above=0.9)


def test_the_days_air_is_the_table_interpolated():
    m = dataclasses.replace(_model(50.0), atmosphere=_table())
    # site 50 m + 100 m AGL = 150 m: halfway between the rows at 100 and 200 m (by hand)
    assert air_at(m, 100.0) == pytest.approx((298.0, 98250.0), rel=1e-15)
    assert air_at(m, -50.0) == (300.0, 100000.0)  # the first row at and below it
    assert air_at(m, 25.0) == pytest.approx((299.25, 99100.0), rel=1e-15)  # 75 m: 3/4 of the way
    # above the table: US 1976, pressure scaled as the table says (AtmosphereTable.at)
    t, p = temperature_pressure(1050.0)
    assert air_at(m, 1000.0) == (t, p * 0.9)
    assert not math.isclose(air_at(m, 100.0)[0], temperature_pressure(150.0)[0], rel_tol=1e-3)
