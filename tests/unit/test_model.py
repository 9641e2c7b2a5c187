"""Stage schedule, critical velocity, deflection and the force function."""

import math

import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.core.model import (Stage, critical_velocity, deflected_launch_angle_deg, forces, make_params,
                                  FlightModel)
from rocketfmu.core.atmosphere import standard_atmosphere
from rocketfmu.core.tables import Table1D, ThrustCurve


def test_two_stage_schedule_follows_thesis_mass_function():
    # Mostly Harmless (thesis preset): tb = 2.99 s, 4.301 s; tadd = twait = 3 s (Mass.m, Thrust.m).
    segs = build_model(load_preset("mostly-harmless")).segments
    kinds = [(s.kind, s.t_start_s, s.t_end_s) for s in segs]
    assert kinds == [("burn", 0.0, 2.99), ("coast", 2.99, pytest.approx(5.99)),
                     ("wait", pytest.approx(5.99), pytest.approx(8.99)),
                     ("burn", pytest.approx(8.99), pytest.approx(13.291)),
                     ("final", pytest.approx(13.291), math.inf)]
    # eq. 3.3: mi(1) = all stages; mi(2) = stage 2 only; mf = mi - mp (eq. 3.5)
    assert segs[0].mass_start_kg == pytest.approx(8.362 + 4.452 + 11.013 + 4.349)
    assert segs[1].mass_start_kg == pytest.approx(8.362 + 11.013 + 4.349)
    assert segs[2].mass_start_kg == pytest.approx(11.013 + 4.349)
    assert segs[4].mass_start_kg == pytest.approx(11.013)
    assert [s.start_event for s in segs] == ["ignition", "burnout", "separation", "ignition", "burnout"]


def test_zero_delays_merge_events():
    st = Stage(0.1, 1.0, 0.5, ThrustCurve.constant(100.0, 1.0), separation_delay_s=0.0, ignition_delay_s=0.0)
    m = FlightModel((st, st), Table1D((0.0,), (0.5,)), math.radians(80), 1.0, 1.0)
    assert [s.kind for s in m.segments] == ["burn", "burn", "final"]
    assert m.segments[1].start_event == "burnout+separation+ignition"


def test_area_drops_at_separation():
    # JoT&AT: 157 mm booster under a 108 mm sustainer (thesis preset; eq. 3.1 A = pi D^2 / 4).
    segs = build_model(load_preset("jot-at")).segments
    assert segs[1].area_m2 == pytest.approx(math.pi / 4 * 0.157 ** 2)
    assert segs[2].area_m2 == pytest.approx(math.pi / 4 * 0.108 ** 2)


def test_critical_velocity_eq_2_4():
    # Vcr = sqrt(2 (T/m) Ls): Enterprise at liftoff, T = 1422 N, m = 3.841 kg, Ls = 1.47 m.
    assert critical_velocity(1422.0, 3.841, 1.47) == pytest.approx(math.sqrt(2 * 1422.0 / 3.841 * 1.47))
    assert critical_velocity(0.0, 3.0, 1.0) == 0.0


def test_deflection_eqs_3_8_to_3_11():
    # Intro rocket (thesis preset): m = 0.125 kg, rod 0.758825 m, radius 0.001651 m, E = 1.93e11 Pa, 85 deg.
    inertia = math.pi / 4 * 0.001651 ** 4                    # eq. 3.8
    load = math.cos(math.radians(85.0)) * 0.125 * 9.80665    # eq. 3.9
    delta = load * 0.758825 ** 2 / (2 * 1.93e11 * inertia)    # eq. 3.10 (rad)
    expected = 85.0 - math.degrees(delta)                      # eq. 3.11
    assert expected == pytest.approx(83.43, abs=0.01)  # hand calculation: delta = 1.565 deg
    assert deflected_launch_angle_deg(85.0, 0.125, 0.758825, 0.001651) == pytest.approx(expected, rel=1e-12)
    assert deflected_launch_angle_deg(90.0, 0.125, 0.758825, 0.001651) == 90.0


def test_deflection_negative_angle_is_an_error():
    with pytest.raises(ValueError, match="negative"):
        deflected_launch_angle_deg(5.0, 0.08, 0.7493, 0.001651)


def test_deflection_applied_through_config():
    cfg = load_preset("intro").with_overrides(deflection=True)
    model = build_model(cfg)
    assert math.degrees(model.launch_angle_rad) == pytest.approx(
        deflected_launch_angle_deg(85.0, 0.1142 + 0.0108, 0.758825, 0.001651))


def _model(thrust=100.0, mass=5.0, angle=60.0, cd=0.5):
    st = Stage(0.1, mass - 1.0, 1.0, ThrustCurve.constant(thrust, 2.0))
    return FlightModel((st,), Table1D((0.0,), (cd,)), math.radians(angle), 2.0, 1.0)


def test_forces_on_pad_never_sink():
    m = _model(thrust=10.0, mass=5.0)  # 10 N < 5 kg * g * sin 60
    p = make_params(m, m.segments[0], on_rail=True)
    ax, ay, mdot, thrust, *_ = forces(0.5, 5.0, 0.0, 0.0, 0.0, p)
    assert (ax, ay) == (0.0, 0.0)
    assert thrust == 10.0 and mdot == pytest.approx(1.0 / 2.0)  # mp / tb (thesis eq. 3.6)


def test_forces_free_flight_drag_and_gravity():
    m = _model(thrust=100.0)
    p = make_params(m, m.segments[1], on_rail=False)  # burnt out
    vx, vy, h, mass = 30.0, 40.0, 1000.0, 4.0
    ax, ay, _, thrust, cd, mach, q, ac = forces(10.0, mass, vx, vy, h, p)
    _, _, rho, a = standard_atmosphere(1000.0)
    v = 50.0
    drag = 0.5 * rho * v * v * 0.5 * math.pi / 4 * 0.1 ** 2   # eq. 2.7
    g = 9.80665 * (6371000.0 / (6371000.0 + 1000.0)) ** 2      # eq. 3.19
    assert thrust == 0.0 and cd == 0.5
    assert mach == pytest.approx(v / a)
    assert q == pytest.approx(0.5 * rho * v * v)
    assert ax == pytest.approx(-drag / mass * vx / v)
    assert ay == pytest.approx(-drag / mass * vy / v - g)


def test_forces_wind_acts_on_air_relative_velocity():
    m = _model()
    p = make_params(m, m.segments[1], on_rail=False, wind_speed_m_s=10.0)
    ax, ay, *_ = forces(10.0, 4.0, 10.0, 0.0, 100.0, p)  # moving with the wind: no drag
    assert ax == pytest.approx(0.0, abs=1e-15)
