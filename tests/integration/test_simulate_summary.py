"""The flight without a trajectory (flight.simulate.simulate_summary: the compiled kernel flies the
whole flight, recovery logic included, in one call) against simulate()'s summary.  Models with
attitude (FlightModel.attitude: the presets with geometry) fly on the kernel too.

The C stepper follows the library's compiled path statement for statement (core/native/rkflight.c
rk_simulate mirrors simulate()'s controller loop, rkrecovery.c the recovery logic), so every field
agrees to the bit here; the assertions allow 1e-12 relative (absolute below 1) for another libm.
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from rocketfmu.core import accel
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import Launch, Settings, settings_for, simulate, simulate_summary
from rocketfmu.rocket import build_model, load_preset, load_rocket, preset_names

ROOT = Path(__file__).resolve().parents[2]
TOL = 1e-12
#: Summary fields a point mass takes from the trajectory (its angle of attack needs the wind along
#: the rows), which simulate_summary does not make for it (None there, as the Summary documents);
#: with attitude the kernel takes them as the rows do.
TRAJECTORY_ONLY = ("max_angle_of_attack_deg", "max_angle_of_attack_time_s", "max_angle_of_attack_altitude_m")

pytestmark = pytest.mark.skipif(not accel.AVAILABLE, reason="no compiled kernel: simulate_summary is simulate")


def assert_same(a, b, kernel=True, attitude=False):
    """a: simulate_summary's summary, b: simulate's; kernel: a was flown by the compiled kernel
    (without it simulate_summary is simulate, the trajectory's fields included); attitude: the model
    has attitude (the kernel then gives the angle of attack's fields too)."""
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if kernel and not attitude and f.name in TRAJECTORY_ONLY:
            assert x is None, f.name
        elif x is None or y is None or isinstance(x, bool):
            assert x == y, f.name
        else:
            assert abs(x - y) <= TOL * max(1.0, abs(y)), (f.name, x, y)


def recovery_of(cfg):
    return RecoverySettings(**cfg.recovery.__dict__) if cfg.recovery is not None else None


@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("settings", [None, Settings(frame="xy", method="rk4", dt_s=0.01),
                                      Settings(frame="pp", method="euler", dt_s=0.01)],
                         ids=["rocket's", "xy-rk4", "pp-euler"])
def test_every_preset_with_its_parachutes_in_wind(preset, settings):
    cfg = load_preset(preset)
    model = build_model(cfg)
    s = settings or settings_for(cfg)
    winds = dict(wind_speed_m_s=3.0, wind_east_m_s=1.5, wind_north_m_s=-2.0)
    full = simulate(model, s, recovery=recovery_of(cfg), **winds)
    summary, events = simulate_summary(model, s, recovery=recovery_of(cfg), **winds)
    assert_same(summary, full.summary, attitude=model.attitude is not None)
    assert [e.kind for e in events] == [e.kind for e in full.events]
    for e1, e2 in zip(events, full.events):
        assert e1.time_s == pytest.approx(e2.time_s, rel=TOL, abs=TOL)


def test_ballistic_and_parachutes_of_every_order():
    """No recovery; a drogue only; a main only; the main due before the drogue (a low apogee)."""
    cfg = load_preset("ndrt-2020")
    model = build_model(cfg)
    s = settings_for(cfg)
    for rec in (None, RecoverySettings(0.5, 1.0, 0.0, 0.0, 0.0), RecoverySettings(0.0, 0.0, 10.0, 300.0, 0.5),
                RecoverySettings(0.4, 30.0, 9.0, 2000.0, 0.2)):
        assert_same(simulate_summary(model, s, recovery=rec)[0], simulate(model, s, recovery=rec).summary,
                    attitude=True)


def test_weather_and_geometry_drag():
    """NDRT's rocket file in its ERA5 launch-day air (the weather table)."""
    pytest.importorskip("netCDF4")
    cfg = load_rocket(ROOT / "flightlogs/ndrt_2020/rocket.toml").with_environment(
        atmosphere_file=ROOT / "flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc")
    model = build_model(cfg)
    assert model.atmosphere is not None
    s = settings_for(cfg)
    assert_same(simulate_summary(model, s, recovery=recovery_of(cfg))[0],
                simulate(model, s, recovery=recovery_of(cfg)).summary, attitude=True)


def test_launch_values_fly_as_the_model_with_them():
    """One compiled model, other launch values: the same flight as the model rebuilt with them."""
    cfg = load_preset("ndrt-2020")
    model = build_model(cfg)
    changed = cfg.with_overrides(angle_deg=84.0, heading_deg=123.0, rail_length_m=2.5, thrust_scale=1.03,
                                 wind_speed_m_s=4.0, wind_direction_deg=250.0,
                                 drag=dataclasses.replace(cfg.drag, scale=cfg.drag.scale * 0.95))
    other = build_model(changed)
    s = settings_for(cfg)
    got, _ = simulate_summary(model, s, recovery=recovery_of(cfg), launch=Launch.of(other))
    assert_same(got, simulate(other, s, recovery=recovery_of(cfg)).summary, attitude=True)
    assert got.landing_east_m != simulate(model, s, recovery=recovery_of(cfg)).summary.landing_east_m


def _attitude_model(name):
    cfg = load_preset("ndrt-2020" if name.startswith("ndrt") else "bella-lui-2020")
    if name == "ndrt era5":
        pytest.importorskip("netCDF4")
        cfg = cfg.with_environment(atmosphere_file=ROOT / "flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc")
    return cfg, build_model(cfg)


@pytest.mark.parametrize("name", ["ndrt", "ndrt era5", "bella"])
@pytest.mark.parametrize("settings", [None, Settings(frame="xy", method="rk45", dt_s=None),
                                      Settings(frame="xy", method="rk4", dt_s=0.01),
                                      Settings(frame="pp", method="euler", dt_s=0.01)],
                         ids=["rocket's", "xy-rk45", "xy-rk4", "pp-euler"])
def test_attitude_with_parachutes(name, settings):
    """A model with attitude (the axis a state, held from a parachute's opening on), flown by the
    kernel's whole-flight model with the rocket's parachutes and a crosswind: simulate's summary and
    events."""
    cfg, model = _attitude_model(name)
    assert model.attitude is not None and accel.flight_model(model) is not None
    s = settings or settings_for(cfg)
    winds = dict(wind_east_m_s=2.5, wind_north_m_s=-1.0)
    full = simulate(model, s, recovery=recovery_of(cfg), **winds)
    summary, events = simulate_summary(model, s, recovery=recovery_of(cfg), **winds)
    assert full.summary.max_angle_of_attack_deg > 0.0  # the trajectory's (the axis turned)
    assert_same(summary, full.summary, attitude=True)
    assert [e.kind for e in events] == [e.kind for e in full.events]
    assert "main" in [e.kind.value for e in events] or recovery_of(cfg).main_cd_area_m2 == 0.0
    for e1, e2 in zip(events, full.events):
        assert e1.time_s == pytest.approx(e2.time_s, rel=TOL, abs=TOL)
        assert (e1.x_m, e1.altitude_m, e1.cross_m) == pytest.approx((e2.x_m, e2.altitude_m, e2.cross_m), rel=TOL,
                                                                    abs=1e-9)


def test_attitude_changes_the_flight():
    """The kernel's whole-flight model flies the attitude it is given: the same rocket as a point mass
    (attitude=None, the block without the attitude part) lands elsewhere."""
    cfg, model = _attitude_model("ndrt")
    s = settings_for(cfg)
    with_att, _ = simulate_summary(model, s, recovery=recovery_of(cfg), wind_east_m_s=4.0)
    without, _ = simulate_summary(dataclasses.replace(model, attitude=None), s, recovery=recovery_of(cfg),
                                  wind_east_m_s=4.0)
    assert_same(without, simulate(dataclasses.replace(model, attitude=None), s, recovery=recovery_of(cfg),
                                  wind_east_m_s=4.0).summary)
    assert abs(with_att.apogee_m - without.apogee_m) > 1.0


def test_without_the_kernel_it_is_simulate(monkeypatch):
    monkeypatch.setattr(accel, "AVAILABLE", False)
    cfg = load_preset("intro")
    model = build_model(cfg)
    s = settings_for(cfg)
    got, events = simulate_summary(model, s)
    assert_same(got, simulate(model, s).summary, kernel=False)
    assert math.isfinite(got.apogee_m)
