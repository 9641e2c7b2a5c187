"""The point mass in 3-D: the planar model as its no-crosswind case, crosswind drift, frames and
methods agreeing, and invariance under rotating the launch and the wind together."""

import json
import math
from dataclasses import replace

import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.core.model import wind_from_direction
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import Settings, simulate

CASES = [("rk4", 0.01), ("rk45", 0.05), ("euler", 0.01)]


#: The release's inputs where a preset has since been corrected against its source (RocketPy's
#: effective rail length and burn time for the two real flights; the main's 1 s lag for NDRT):
#: the regression compares the model, so it flies the release's rockets.
RELEASE_INPUTS = {"ndrt-2020": dict(rail_length_m=3.353), "bella-lui-2020": dict(rail_length_m=4.2)}
RELEASE_RECOVERY = {"ndrt-2020": dict(main_delay_s=0.0)}


def _release_config(preset):
    cfg = load_preset(preset)
    if preset in RELEASE_INPUTS:
        cfg = cfg.with_overrides(**RELEASE_INPUTS[preset])
    if preset == "ndrt-2020":
        cfg = cfg.with_overrides(stages=tuple(replace(st, burn_time_s=None) for st in cfg.stages))
    if preset in RELEASE_RECOVERY:
        cfg = replace(cfg, recovery=replace(cfg.recovery, **RELEASE_RECOVERY[preset]))
    return cfg


def _flight(preset, frame, method, dt, wind=0.0, air=False, release=False, **model_changes):
    # The point mass (attitude None): the regression is of its model; weathercocking is
    # tests/acceptance/test_weathercocking.py's.
    cfg = _release_config(preset) if release else load_preset(preset)
    m = replace(build_model(cfg), thrust_along_air=air, attitude=None, **model_changes)
    rec = RecoverySettings(**cfg.recovery.__dict__) if cfg.recovery is not None else None
    return simulate(m, Settings(frame=frame, method=method, dt_s=dt), wind_speed_m_s=wind, recovery=rec)


def _regression():
    from pathlib import Path

    return json.loads((Path(__file__).parents[1] / "data" / "planar_regression.json").read_text())["cases"]


@pytest.mark.parametrize("key", sorted(_regression()))
def test_planar_cases_equal_the_planar_release(key):
    """Regression (tests/data/planar_regression.json, the release before the 3-D model): every
    planar flight (no crosswind) gives the same numbers to 1e-9, with the compiled kernel too.
    The wind cases fly with thrust along the air-relative velocity, that release's model."""
    preset, frame, method, wind = key.split("/")
    wind = float(wind[4:])
    dt = dict(CASES)[method]
    ref = _regression()[key]
    r = _flight(preset, frame, method, dt, wind, air=wind != 0.0, release=True)
    s = r.summary
    got = {"apogee_m": s.apogee_m, "apogee_time_s": s.apogee_time_s, "landing_time_s": s.landing_time_s,
           "landing_distance_m": s.landing_distance_m, "max_speed_m_s": s.max_speed_m_s, "samples": len(r.t),
           "x_mid_m": float(r.x[len(r.x) // 2]), "altitude_mid_m": float(r.altitude[len(r.x) // 2])}
    for k, v in ref.items():
        if v is None:
            assert got[k] is None
        else:
            assert got[k] == pytest.approx(v, rel=1e-9, abs=1e-9), k
    assert max(abs(c) for c in r.cross) == 0.0 and max(abs(v) for v in r.vcross) == 0.0


@pytest.mark.parametrize("heading_deg", [0.0, 45.0, 181.0, 300.0])
def test_heading_only_turns_a_windless_flight(heading_deg):
    """Without wind the heading changes nothing but where east and north are (exactly)."""
    a = _flight("enterprise", "pp", "rk45", 0.05)
    b = _flight("enterprise", "pp", "rk45", 0.05, heading_rad=math.radians(heading_deg))
    assert list(b.altitude) == list(a.altitude) and list(b.x) == list(a.x)
    h = math.radians(heading_deg)
    assert b.summary.landing_east_m == pytest.approx(a.summary.landing_distance_m * math.sin(h), abs=1e-9)
    assert b.summary.landing_north_m == pytest.approx(a.summary.landing_distance_m * math.cos(h), abs=1e-9)


def _windy(frame, method, dt, preset="ndrt-2020", heading=181.0, wind=(5.0, 270.0), attitude=True):
    """The preset in a constant wind, with its attitude (NDRT and Bella Lui have one) or as the point mass."""
    cfg = load_preset(preset)
    east, north = wind_from_direction(*wind)
    m = replace(build_model(cfg), heading_rad=math.radians(heading), wind_east_m_s=east, wind_north_m_s=north)
    if not attitude:
        m = replace(m, attitude=None)
    rec = RecoverySettings(**cfg.recovery.__dict__)
    return simulate(m, Settings(frame=frame, method=method, dt_s=dt), recovery=rec)


@pytest.mark.parametrize("frame", ["xy", "pp"])
def test_a_crosswind_carries_the_rocket_downwind(frame):
    """A 5 m/s westerly (blowing east) across NDRT's southward launch: the point mass drifts east
    during ascent (with attitude it turns west, into the wind: test_weathercocking), and under the
    parachutes it drifts at nearly the wind speed."""
    r = _windy(frame, "rk45", 0.05, attitude=False)
    s = r.summary
    assert s.apogee_east_m > 1.0  # drag on the air-relative velocity moves it during ascent
    assert s.landing_east_m > s.apogee_east_m
    # Under the main (about 36 s from 168 m) the horizontal velocity is the wind's within 2 %.
    main = r.event("main")
    land = r.event("landing")
    drift_speed = (land.east_m - main.east_m) / (land.time_s - main.time_s)
    assert drift_speed == pytest.approx(5.0, rel=0.02)
    assert abs(s.landing_north_m) < 0.02 * s.landing_east_m  # no wind component north: little motion north


def test_frames_and_methods_agree_in_a_crosswind():
    """xy and pp, rk4 and rk45 give the same 3-D flight (the vertical launch starts on the pp
    frame's pole: its heading angle is aligned with the crosswind there).  Unbounded rk45 too,
    whose step control measures the drift against the distance from the pad (stepper._error_norm)."""
    ref = _windy("xy", "rk4", 0.001).summary
    for frame, method, dt in (("pp", "rk4", 0.001), ("xy", "rk45", 0.05), ("pp", "rk45", 0.05), ("pp", "rk45", None),
                              ("xy", "rk45", None)):
        s = _windy(frame, method, dt).summary
        assert s.apogee_m == pytest.approx(ref.apogee_m, rel=2e-6), (frame, method)
        assert s.landing_east_m == pytest.approx(ref.landing_east_m, rel=1e-4), (frame, method)
        assert s.landing_north_m == pytest.approx(ref.landing_north_m, abs=0.05), (frame, method)
        assert s.landing_time_s == pytest.approx(ref.landing_time_s, rel=1e-5), (frame, method)


@pytest.mark.parametrize("turn_deg", [37.0, 180.0])
def test_turning_launch_and_wind_together_turns_the_landing_point(turn_deg):
    """Physics has no preferred azimuth: launch heading and wind direction both turned by an angle
    give the same flight turned by that angle (Bella Lui's 89 deg launch, a 7 m/s wind)."""
    a = _windy("pp", "rk45", 0.05, "bella-lui-2020", heading=45.0, wind=(7.0, 300.0)).summary
    b = _windy("pp", "rk45", 0.05, "bella-lui-2020", heading=45.0 + turn_deg, wind=(7.0, 300.0 + turn_deg)).summary
    t = math.radians(turn_deg)
    # Turning clockwise by t: east' = e cos t + n sin t, north' = -e sin t + n cos t.
    east = a.landing_east_m * math.cos(t) + a.landing_north_m * math.sin(t)
    north = -a.landing_east_m * math.sin(t) + a.landing_north_m * math.cos(t)
    assert b.apogee_m == pytest.approx(a.apogee_m, rel=1e-9)
    assert b.landing_east_m == pytest.approx(east, abs=1e-6)
    assert b.landing_north_m == pytest.approx(north, abs=1e-6)


def test_thrust_along_the_air_velocity_turns_into_the_wind():
    """The weathercocking limit (thrust_direction = 'air') turns a vertical launch into the wind:
    the rocket goes upwind (west, against a westerly) and loses height; along the flight path it
    goes downwind.  Both with a 6 m/s westerly on NDRT."""
    cfg = load_preset("ndrt-2020")
    east, north = wind_from_direction(6.0, 270.0)
    out = {}
    for air in (False, True):
        m = replace(build_model(cfg), wind_east_m_s=east, wind_north_m_s=north, thrust_along_air=air, attitude=None)
        out[air] = simulate(m, Settings()).summary
    assert out[False].apogee_east_m > 0 > out[True].apogee_east_m
    assert out[True].apogee_m < 0.95 * out[False].apogee_m
