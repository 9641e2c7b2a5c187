"""Weathercocking against rocketpy's 6-DOF flights of the same rockets (issue 23).

References: tests/data/rocketpy_6dof/*.json, rocketpy 1.13.0's 6-DOF flights (parachute noise off)
of RocketPy's published notebooks' rockets (RocketPy @ d41dd11e docs/examples: NDRT 2020 and EPFL
Bella Lui 2020), made by bench/rocketpy_6dof_refs.py: regression values of rocketpy, not
measurements.  Ours fly the presets, whose [geometry] and inertia are the notebooks' (their [drag]
too), with their [recovery].

Bounds (the issue's): apogee within 1 %, the apogee's position within 60 m, the landing point
within 15 % of its distance from the pad and 10 deg of its bearing.  Bella Lui in its ERA5 air
lands 5 m from the pad, where a bearing means nothing: the second flight is Bella Lui in a steady
8 m/s westerly (US standard air), which lands 141 m upwind in rocketpy's 6-DOF and 267 m downwind in
its 3-DOF; in its ERA5 air the apogee and its position are checked, the landing to 15 m.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from rocketfmu import load_preset
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import settings_for, simulate
from rocketfmu.rocket import build_model

ROOT = Path(__file__).resolve().parents[2]
REFS = ROOT / "tests" / "data" / "rocketpy_6dof"
ERA5 = {"ndrt-2020": ROOT / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc",
        "bella-lui-2020": ROOT / "flightlogs" / "bella_lui_2020" / "bella_lui_weather_data_ERA5.nc"}


def _ref(name):
    return json.loads((REFS / f"{name}.json").read_text())["flight_6dof"]


def _config(case, attitude=True):
    if case == "bella_lui_2020_wind":
        cfg = load_preset("bella-lui-2020").with_overrides(wind_speed_m_s=8.0, wind_direction_deg=270.0)
    else:
        pytest.importorskip("netCDF4")
        preset = {"ndrt_2020": "ndrt-2020", "bella_lui_2020": "bella-lui-2020"}[case]
        cfg = load_preset(preset).with_environment(atmosphere_file=ERA5[preset])
    return cfg.with_overrides(attitude=attitude)


def _fly(cfg, method=None, frame=None):
    r = cfg.recovery
    rec = RecoverySettings(drogue_cd_area_m2=r.drogue_cd_area_m2, drogue_delay_s=r.drogue_delay_s,
                           main_cd_area_m2=r.main_cd_area_m2 or 0.0, main_altitude_m=r.main_altitude_m or 0.0,
                           main_delay_s=r.main_delay_s or 0.0)
    settings = settings_for(cfg, method=method, frame=frame)
    return simulate(build_model(cfg), settings, recovery=rec).summary


def _bearing(east, north):
    return math.degrees(math.atan2(east, north))


def _bearing_diff(a, b):
    return abs((a - b + 180.0) % 360.0 - 180.0)


@pytest.mark.parametrize("case", ["ndrt_2020", "bella_lui_2020_wind"])
@pytest.mark.parametrize("method, frame", [("rk45", "pp"), ("rk45", "xy"), ("rk4", "pp")])
def test_against_the_6dof(case, method, frame):
    """Measured (rk45/pp): NDRT apogee +0.44 %, its position 34 m off, landing 11 % farther and 3.5 deg
    off; Bella Lui in the westerly apogee +0.94 %, 9.5 m off, landing 11 % nearer and 0.7 deg off."""
    ref = _ref(case)
    s = _fly(_config(case), method, frame)
    assert s.apogee_m == pytest.approx(ref["apogee_agl_m"], rel=0.01)
    assert math.hypot(s.apogee_east_m - ref["apogee_x_east_m"], s.apogee_north_m - ref["apogee_y_north_m"]) < 60.0
    d_ref = math.hypot(ref["landing_x_east_m"], ref["landing_y_north_m"])
    assert s.landing_radius_m == pytest.approx(d_ref, rel=0.15)
    assert _bearing_diff(_bearing(s.landing_east_m, s.landing_north_m),
                         _bearing(ref["landing_x_east_m"], ref["landing_y_north_m"])) < 10.0


@pytest.mark.parametrize("case", ["ndrt_2020", "bella_lui_2020_wind"])
def test_the_point_mass_misses(case):
    """Without attitude (the thesis' point mass, thrust along its path) the same flights drift
    downwind on the way up: the landing misses the bounds (NDRT 68 % too far; Bella Lui on the wrong
    side of the pad, 168 deg off), which is what the attitude fixes."""
    ref = _ref(case)
    s = _fly(_config(case, attitude=False))
    d_ref = math.hypot(ref["landing_x_east_m"], ref["landing_y_north_m"])
    off = _bearing_diff(_bearing(s.landing_east_m, s.landing_north_m),
                        _bearing(ref["landing_x_east_m"], ref["landing_y_north_m"]))
    assert abs(s.landing_radius_m / d_ref - 1.0) > 0.15 or off > 10.0
    # and its apogee lies downwind of the pad, the 6-DOF's upwind
    along_wind = {"ndrt_2020": (0.0, 1.0), "bella_lui_2020_wind": (1.0, 0.0)}[case]
    assert s.apogee_east_m * along_wind[0] + s.apogee_north_m * along_wind[1] > 0.0
    assert ref["apogee_x_east_m"] * along_wind[0] + ref["apogee_y_north_m"] * along_wind[1] < 0.0


def test_bella_lui_in_its_era5_air():
    """Apogee within 1 % and its position within 60 m (measured: +0.04 %, 2.2 m); the landing, 5 m
    from the pad in rocketpy's 6-DOF, within 15 m (measured 3.2 m)."""
    ref = _ref("bella_lui_2020")
    s = _fly(_config("bella_lui_2020"))
    assert s.apogee_m == pytest.approx(ref["apogee_agl_m"], rel=0.01)
    assert math.hypot(s.apogee_east_m - ref["apogee_x_east_m"], s.apogee_north_m - ref["apogee_y_north_m"]) < 60.0
    assert math.hypot(s.landing_east_m - ref["landing_x_east_m"], s.landing_north_m - ref["landing_y_north_m"]) < 15.0


@pytest.mark.parametrize("case, tol_deg", [("ndrt_2020", 3.0), ("bella_lui_2020", 1.0), ("bella_lui_2020_wind", 3.0)])
def test_largest_angle_of_attack(case, tol_deg):
    """The summary's largest angle of attack (rail exit to apogee, airspeed >= 20 m/s) against
    rocketpy's at the same bound (NDRT 15.9 deg, Bella Lui 3.2 deg; in the westerly 22.6 deg), just
    off the rail where the wind is large against the speed.  Measured: 14.8, 3.2, 21.4 deg."""
    ref = _ref(case)
    s = _fly(_config(case))
    assert s.max_angle_of_attack_deg == pytest.approx(ref["max_angle_of_attack_ascent_airspeed_ge_20_m_s_deg"],
                                                      abs=tol_deg)
    assert s.max_angle_of_attack_time_s == pytest.approx(
        ref["max_angle_of_attack_ascent_airspeed_ge_20_m_s_time_s"], abs=0.2)
