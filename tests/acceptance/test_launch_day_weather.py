"""Real flights in their launch day's ERA5 weather, against rocketpy 1.13's 3-DOF point mass.

References (rocketpy 1.13.0, simulation_mode="3 DOF", PointMassRocket/PointMassMotor with the
presets' inputs; listed in docs/weather.md and reproduced by bench/rocketpy_ndrt.py):

- NDRT 2020: apogee 1315.54 m AGL (standard atmosphere 1331.80 m); with drogue 0.4378 m2 at
  apogee + 1 s and main 16.05 m2 at 167.64 m AGL + 1 s: lands 532.3 m E, 421.2 m N at 89.64 s.
- Bella Lui 2020: apogee 464.98 m (standard 465.46 m); one chute 0.785 m2 at apogee + 1 s: lands
  30.7 m E, 39.8 m N at 35.52 s.  Its deployment point, measured with the same script: 12.09 m E,
  12.09 m N (the 89 deg launch); NDRT's: the pad.

rocketpy's point mass holds its attitude and puts drag along that axis: before a parachute
opens it does not drift with the wind.  Ours puts drag on the air-relative velocity, so it
drifts during ascent too; the landing points are compared as the drift under the parachutes
(landing minus the deployment point), and the bearing of the whole landing point.
"""

import math
from dataclasses import replace
from pathlib import Path

import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import simulate, settings_for

pytest.importorskip("netCDF4")

FLIGHTLOGS = Path(__file__).parents[2] / "flightlogs"
ERA5 = {"ndrt-2020": FLIGHTLOGS / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc",
        "bella-lui-2020": FLIGHTLOGS / "bella_lui_2020" / "bella_lui_weather_data_ERA5.nc"}
ROCKETPY = {
    "ndrt-2020": dict(apogee=1315.54, std_apogee=1331.80, east=532.3, north=421.2, time=89.64, deploy=(0.0, 0.0)),
    "bella-lui-2020": dict(apogee=464.98, std_apogee=465.46, east=30.7, north=39.8, time=35.52, deploy=(12.09, 12.09)),
}


def _config(preset, layout=""):
    path = ERA5[preset]
    if layout == "new":
        path = path.with_name(path.stem + "_new.nc")
    # The point mass (attitude = false), as rocketpy's 3-DOF references fly; the 6-DOF comparison
    # with attitude is test_weathercocking.py's.
    return replace(load_preset(preset), atmosphere_file=path).with_overrides(attitude=False)


def _recovery(cfg):
    # The reference's inputs: 1 s lag on every parachute, as the presets now carry.
    return RecoverySettings(**cfg.recovery.__dict__)


@pytest.mark.parametrize("layout", ["", "new"])
def test_ndrt_apogee_in_its_weather(layout):
    """Within 0.3 % of rocketpy's 1315.54 m, from either ERA5 layout."""
    cfg = _config("ndrt-2020", layout)
    s = simulate(build_model(cfg), settings_for(cfg)).summary
    assert s.apogee_m == pytest.approx(ROCKETPY["ndrt-2020"]["apogee"], rel=3e-3)


def test_bella_lui_weather_effect_matches():
    """Bella Lui's 89 deg launch: our point mass turns with gravity, rocketpy's keeps its 89 deg
    attitude, which flies 0.84 % higher already in the standard atmosphere (465.46 m against
    461.55 m).  The weather's effect on apogee matches within 0.3 % of apogee; the apogee is
    within 0.3 % of rocketpy's full 3-DOF rocket (Rocket class, 460.80 m in ERA5; the flight
    folder's README)."""
    cfg = _config("bella-lui-2020")
    ref = ROCKETPY["bella-lui-2020"]
    std = simulate(build_model(load_preset("bella-lui-2020")), settings_for(cfg)).summary.apogee_m
    era5 = simulate(build_model(cfg), settings_for(cfg)).summary.apogee_m
    assert (era5 - std) == pytest.approx(ref["apogee"] - ref["std_apogee"], abs=3e-3 * era5)
    assert era5 == pytest.approx(460.80, rel=3e-3)


@pytest.mark.parametrize("preset", ["ndrt-2020", "bella-lui-2020"])
def test_landing_in_the_days_wind(preset):
    """Drift under the parachutes within 10 % of rocketpy's distance and 10 deg of its bearing,
    the landing point's bearing within 10 deg, landing time within 3 %."""
    cfg = _config(preset)
    ref = ROCKETPY[preset]
    r = simulate(build_model(cfg), settings_for(cfg), recovery=_recovery(cfg))
    s = r.summary
    drogue = r.event("drogue")
    ours = (s.landing_east_m - drogue.east_m, s.landing_north_m - drogue.north_m)
    theirs = (ref["east"] - ref["deploy"][0], ref["north"] - ref["deploy"][1])
    assert math.hypot(*ours) == pytest.approx(math.hypot(*theirs), rel=0.10)

    def bearing(v):
        return math.degrees(math.atan2(v[0], v[1]))

    assert abs((bearing(ours) - bearing(theirs) + 180) % 360 - 180) < 10.0
    assert abs((s.landing_bearing_deg - bearing((ref["east"], ref["north"])) + 180) % 360 - 180) < 10.0
    assert s.landing_time_s == pytest.approx(ref["time"], rel=0.03)
