"""The axis' equations (core.model.forces_attitude) against their analytic solutions.

A rocket coasting straight up at 300 m/s through a steady crosswind, so heavy that the normal force
does not bend its path, is a damped oscillator in the angle of attack:
I alpha'' + (q A C2 / V) alpha' + q A CNa (x_cp - x_cg) alpha = 0 (small angles), with
C2 = sum CNa_i (x_i - x_cg)^2 (Barrowman's damping moment coefficient; Mandell et al., *Topics in
Advanced Model Rocketry*, 1973).  Its natural frequency is omega_n = sqrt(CNa q A (x_cp - x_cg) / I)
and its amplitude decays as exp(-sigma t), sigma = q A C2 / (2 V I).  The record here lumps the lift
at the CP (C2 = CNa (x_cp - x_cg)^2), so both are known in closed form.
"""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from rocketfmu.core.atmosphere import standard_atmosphere
from rocketfmu.core.model import Attitude, FlightModel, Stage
from rocketfmu.core.stepper import FlightState, FlightStepper
from rocketfmu.core.tables import Table1D, ThrustCurve

CN_ALPHA = 10.0  # 1/rad
ARM_M = 0.3  # x_cp - x_cg, m
INERTIA = 0.5  # kg m^2
AREA = 0.01  # m^2
SPEED = 300.0  # m/s, straight up
WIND = 10.0  # m/s crosswind (towards the east; the launch heading is north)
MASS = 1.0e6  # kg: the normal force's acceleration ~1e-4 m/s^2, the path stays straight


def _model(wind_east=WIND, attitude=True, drag_cd=0.0, angle_deg=90.0):
    att = Attitude(mach=(0.0,), cn_alpha=(CN_ALPHA,), cn_alpha_x=(CN_ALPHA * ARM_M,),
                   cn_alpha_x2=(CN_ALPHA * ARM_M ** 2,), reference_area_m2=AREA, dry_mass_kg=MASS, dry_cg_m=0.0,
                   dry_inertia_kg_m2=INERTIA, propellant_cg_m=0.0)
    stage = Stage(0.1, MASS, 1.0, ThrustCurve.constant(1.0, 0.1))
    return FlightModel(stages=(stage,), drag=Table1D((0.0,), (drag_cd,)), launch_angle_rad=math.radians(angle_deg),
                       rail_length_m=0.0, structure_length_m=0.0, wind_east_m_s=wind_east,
                       attitude=att if attitude else None)


def _coast(frame: str, method: str, dt: float, t_end: float):
    """(t, signed angle of attack in the cross-range/up plane rad, airspeed m/s, dynamic pressure Pa)
    sampled every step from a vertical coast at SPEED with the axis vertical and not turning."""
    model = _model()
    st = FlightStepper(model, frame, method, dt, rtol=1e-10, atol=1e-10)
    seg = len(model.segments) - 1
    y = (0.0, SPEED, 0.0, 1000.0, MASS, 0.0, 0.0) if frame == "xy" else (SPEED, math.pi / 2, 0.0, 1000.0, MASS, 0.0, 0.0)
    state = FlightState(t=1.0, y=y + (0.0, 1.0, 0.0, 0.0, 0.0, 0.0), segment=seg, on_rail=False, moved=True)
    out = []
    while state.t < 1.0 + t_end:
        state, _ = st.step(state, 1.0 + t_end)
        vy = state.y[1] if frame == "xy" else state.y[0] * math.sin(state.y[1])
        nx, ny, nc = state.y[7:10]
        o = st.outputs(state)
        # signed angle: the axis' lean towards +cross minus the air-relative velocity's
        signed = math.atan2(nc, ny) - math.atan2(-WIND, vy)
        out.append((state.t - 1.0, signed, math.hypot(vy, WIND), o.dynamic_pressure_pa, o.angle_of_attack_rad))
    return out


def _crossings(rows):
    ts = []
    for (t0, a0, *_), (t1, a1, *_) in zip(rows, rows[1:]):
        if a0 > 0.0 >= a1 or a0 < 0.0 <= a1:
            ts.append(t0 + (t1 - t0) * a0 / (a0 - a1))
    return ts


def _at(rows, t):
    return min(rows, key=lambda r: abs(r[0] - t))


@pytest.mark.parametrize("frame", ["xy", "pp"])
@pytest.mark.parametrize("method, dt", [("rk4", 1e-4), ("rk45", 1e-3)])
def test_pitch_oscillation_frequency(frame, method, dt):
    """Half-periods between zero crossings of the angle of attack equal pi / omega_d, omega_d =
    omega_n sqrt(1 - zeta^2), at the dynamic pressure of each half-period (within 0.3 %)."""
    rows = _coast(frame, method, dt, 0.6)
    zs = _crossings(rows)
    assert len(zs) >= 8
    for a, b in zip(zs, zs[1:]):
        _, _, v, q, _ = _at(rows, 0.5 * (a + b))
        wn = math.sqrt(CN_ALPHA * q * AREA * ARM_M / INERTIA)
        sigma = q * AREA * CN_ALPHA * ARM_M ** 2 / (2.0 * v * INERTIA)
        wd = math.sqrt(wn * wn - sigma * sigma)
        assert b - a == pytest.approx(math.pi / wd, rel=3e-3)


@pytest.mark.parametrize("frame", ["xy", "pp"])
def test_angle_of_attack_decays_with_the_stated_damping(frame):
    """Successive peaks of |alpha| fall by exp(-sigma dt), sigma = q A C2 / (2 V I) (within 2 %);
    the output's angle of attack is the angle's magnitude."""
    rows = _coast(frame, "rk4", 1e-4, 0.8)
    peaks = [r for r0, r, r1 in zip(rows, rows[1:], rows[2:]) if abs(r[1]) > abs(r0[1]) and abs(r[1]) >= abs(r1[1])]
    assert len(peaks) >= 10
    for p0, p1 in zip(peaks, peaks[1:]):
        _, _, v, q, _ = _at(rows, 0.5 * (p0[0] + p1[0]))
        sigma = q * AREA * CN_ALPHA * ARM_M ** 2 / (2.0 * v * INERTIA)
        measured = math.log(abs(p0[1]) / abs(p1[1])) / (p1[0] - p0[0])
        assert measured == pytest.approx(sigma, rel=2e-2)
    for t, signed, _, _, alpha in rows[::500]:
        assert alpha == pytest.approx(abs(signed), abs=1e-7)  # the path's own small lean aside
    # the first swing starts from the wind's angle, atan(10 / 300)
    assert abs(rows[0][1]) == pytest.approx(math.atan2(WIND, SPEED), rel=1e-3)


@pytest.mark.parametrize("frame", ["xy", "pp"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None), ("euler", 0.01)])
def test_no_wind_no_angle_of_attack_is_the_point_mass(frame, method, dt):
    """Straight up in still air the axis never leaves the path: the flight with attitude is the point
    mass' to rounding up to apogee (the same steps for the fixed-step methods), and its angle of attack
    stays 0 (to rounding)."""
    from rocketfmu import build_model, load_preset

    base = build_model(load_preset("ndrt-2020"))
    assert base.attitude is not None
    with_att = replace(base, atmosphere=None, wind_east_m_s=0.0, wind_north_m_s=0.0, wind_along_m_s=0.0,
                       launch_angle_rad=math.pi / 2)
    without = replace(with_att, attitude=None)
    from rocketfmu.flight.simulate import Settings, simulate

    s = Settings(frame=frame, method=method, dt_s=dt)
    a, b = simulate(with_att, s), simulate(without, s)
    # The ascent: after apogee a ballistic body with attitude falls tail first and turns over (the
    # point mass cannot), so the descents differ by design.
    up_a, up_b = a.t <= a.summary.apogee_time_s, b.t <= b.summary.apogee_time_s
    assert a.summary.apogee_m == pytest.approx(b.summary.apogee_m, rel=1e-9)
    assert a.summary.apogee_time_s == pytest.approx(b.summary.apogee_time_s, rel=1e-9)
    moving = up_a & (a.speed > 1.0)  # at apogee the airspeed vanishes and the angle means nothing
    if method == "rk45":
        # rk45's step control sees the axis' rounding-level motion (1e-5 rad by apogee in xy): its
        # steps may differ from the point mass', not its apogee
        assert float(abs(a.angle_of_attack[moving]).max()) < 1e-4
        return
    assert up_a.sum() == up_b.sum()
    assert abs(a.altitude[up_a] - b.altitude[up_b]).max() < 1e-9 * a.summary.apogee_m
    assert float(abs(a.angle_of_attack[moving]).max()) < 1e-9


def test_attitude_on_the_rail_is_the_rails():
    """On the rail the axis is the rail's and does not turn; the angle of attack there is the
    angle between the rail and the air-relative velocity."""
    model = _model(angle_deg=80.0)
    st = FlightStepper(model, "xy", "rk4", 1e-3)
    s, _ = st.start()
    o = st.outputs(s)
    assert o.pitch_rad == pytest.approx(math.radians(80.0), abs=1e-12)
    assert s.y[7:] == (math.cos(math.radians(80.0)), math.sin(math.radians(80.0)), 0.0, 0.0, 0.0, 0.0)
    # at rest in a 10 m/s wind from the west, the air comes across the rail: 90 deg
    assert o.angle_of_attack_rad == pytest.approx(math.pi / 2, abs=1e-12)
