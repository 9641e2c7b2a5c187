"""The compiled kernel computes what the pure-Python core computes (to rounding).

The Python functions are the reference; the C file repeats them statement for statement.
"""

import math
import random
from dataclasses import replace
from functools import lru_cache
from pathlib import Path

import numpy as np
import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.core import accel
from rocketfmu.core.atmosphere import AtmosphereTable, standard_atmosphere
from rocketfmu.core.integrators import METHODS
from rocketfmu.core.model import (DERIVATIVES, DERIVATIVES_AND_FORCES, DERIVATIVES_AND_FORCES_ATTITUDE,
                                  DERIVATIVES_ATTITUDE, N_STATE_ATTITUDE, make_params)
from rocketfmu.core.stepper import FlightStepper, Inputs
from rocketfmu.core.tables import Table2D
from array import array

from rocketfmu.flight.simulate import Settings, _pack, simulate

pytestmark = pytest.mark.skipif(not accel.AVAILABLE, reason="compiled kernel not built on this machine")

ROOT = Path(__file__).resolve().parents[2]
#: NDRT 2020's launch-day air (ERA5 reanalysis, flightlogs/ndrt_2020)
ERA5 = ROOT / "flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc"


def _windy_table(rnd):
    """A synthetic atmosphere table (density falling, wind turning with height) up to 20 km."""
    n = 401
    z = [-100.0 + 50.0 * i for i in range(n)]
    std = [standard_atmosphere(v) for v in z]
    return AtmosphereTable(-100.0, 50.0, tuple(s[2] * 0.95 for s in std), tuple(s[3] for s in std),
                           tuple(s[0] for s in std), tuple(s[1] for s in std),
                           tuple(rnd.uniform(-15, 15) for _ in z), tuple(rnd.uniform(-15, 15) for _ in z), 0.95)



def _random_state(rnd, frame: str, alt_max_m: float, mass_min_kg: float) -> tuple:
    """A random 7-component state of a frame (velocities m/s or rad, positions m, mass kg)."""
    if frame == "xy":
        return (rnd.uniform(-300, 300), rnd.uniform(-300, 800), rnd.uniform(0, 5000), rnd.uniform(-50, alt_max_m),
                rnd.uniform(mass_min_kg, 30), rnd.uniform(-30, 30), rnd.uniform(-500, 500))
    return (rnd.uniform(-100, 900), rnd.uniform(-1.6, 1.6), rnd.uniform(0, 5000), rnd.uniform(-50, alt_max_m),
            rnd.uniform(mass_min_kg, 30), rnd.uniform(-3.2, 3.2), rnd.uniform(-500, 500))

def random_cases(n=300, seed=7):
    rnd = random.Random(seed)
    models = [build_model(load_preset(name)) for name in ("enterprise", "ndrt-2020", "bella-lui-2020", "jot-at")]
    table = _windy_table(rnd)
    models += [replace(models[1], atmosphere=table, heading_rad=3.16), replace(models[0], atmosphere=table),
               replace(models[2], atmosphere=table, thrust_along_air=True), replace(models[3], thrust_along_air=True)]
    # Cd against Mach and altitude (a drag table from geometry: core.tables.Table2D)
    mach = (0.01, 0.4, 0.9, 1.0, 1.1, 2.5)
    rows = tuple(tuple(rnd.uniform(0.3, 0.9) for _ in mach) for _ in range(4))
    models += [replace(models[0], drag=Table2D(mach, (0.0, 1500.0, 3000.0, 8000.0), rows)),
               replace(models[1], drag=Table2D(mach, (0.0, 2000.0, 5000.0, 20000.0), rows), atmosphere=table)]
    for _ in range(n):
        m = rnd.choice(models)
        seg = rnd.choice(m.segments)
        p = make_params(m, seg, rnd.random() < 0.3, rnd.uniform(-10, 10), rnd.choice([0.0, 0.5]),
                        rnd.choice([0.0, rnd.uniform(-10, 10)]), rnd.choice([0.0, rnd.uniform(-10, 10)]))
        frame = rnd.choice(["xy", "pp"])
        y = _random_state(rnd, frame, 90000.0, 1.0)
        t = seg.t_start_s + rnd.uniform(0, 3)
        yield frame, p, t, y


@pytest.mark.parametrize("case", list(random_cases()), ids=lambda c: c[0])
def test_derivatives_and_forces_agree(case):
    frame, p, t, y = case
    dy_py, fr_py = DERIVATIVES_AND_FORCES[frame](t, y, p)
    dy_c, fr_c = accel.kernel(p).deriv(accel.FRAME_IDS[frame], t, y)
    assert dy_c == pytest.approx(dy_py, rel=1e-13, abs=1e-13)
    assert fr_c == pytest.approx(fr_py, rel=1e-13, abs=1e-13)


@pytest.mark.parametrize("method", list(METHODS))
def test_steps_agree(method):
    for frame, p, t, y in list(random_cases(60, seed=11)):
        k1 = DERIVATIVES[frame](t, y, p)
        py = METHODS[method].step(DERIVATIVES[frame], t, y, 0.01, p, k1)
        c = accel.kernel(p).step(accel.METHOD_IDS[method], accel.FRAME_IDS[frame], t, y, 0.01, k1)
        assert c[0] == pytest.approx(py[0], rel=1e-12, abs=1e-12)
        if py[2] is not None:
            assert c[2] == pytest.approx(py[2], rel=1e-9, abs=1e-15)


def _fly(st, plain: bool):
    """A whole flight by FlightStepper.step alone, or with run_plain between (as simulate does);
    returns (trajectory rows, events, last state)."""
    rows = array("d")
    s, ev = st.start()
    taken = 0

    def rec(s_):
        rows.extend((s_.t,) + s_.y + (s_.fr if s_.fr is not None else st._rates(s_, Inputs())[1]) + s_[2:8])

    rec(s)
    while not s.landed:
        if plain:
            n, s = st.run_plain(s, record=rows)
            if n:
                taken += n
                continue
        s, e = st.step(s)
        rec(s)
        ev += e
    assert taken or not (plain and st.accelerated)  # the compiled runs did take steps
    return rows, ev, s


@pytest.mark.parametrize("preset", ["enterprise", "mostly-harmless", "ndrt-2020"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None), ("euler", 0.01)])
def test_whole_flight_pure_equals_accelerated(preset, method, dt):
    # the point mass (a preset with geometry has attitude: test_whole_flight_with_attitude_pure_equals_accelerated)
    model = replace(build_model(load_preset(preset)), attitude=None)
    out = []
    for accelerated in (True, False):
        st = FlightStepper(model, "pp", method, dt, accelerated=accelerated)
        assert st.accelerated is accelerated
        rows, ev, last = _fly(st, plain=False)
        out.append(_pack(st, rows, last, ev, Settings(method=method, dt_s=dt), preset))
    a, b = out
    assert len(a.t) == len(b.t)
    assert a.summary.apogee_m == pytest.approx(b.summary.apogee_m, rel=1e-10)
    assert a.summary.landing_time_s == pytest.approx(b.summary.landing_time_s, rel=1e-10)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    assert max(abs(x - y) for x, y in zip(a.altitude, b.altitude)) < 1e-6
    assert math.isfinite(a.summary.max_mach)


def _windy_models():
    rnd = random.Random(3)
    table = _windy_table(rnd)
    ndrt = build_model(load_preset("ndrt-2020"))
    # ndrt and bella have attitude (their presets' geometry), the others are point masses
    return {"enterprise": build_model(load_preset("enterprise")), "jot-at": build_model(load_preset("jot-at")),
            "ndrt windy": replace(ndrt, atmosphere=table, heading_rad=0.7),
            "ndrt windy point mass": replace(ndrt, atmosphere=table, heading_rad=0.7, attitude=None),
            "bella windy": replace(build_model(load_preset("bella-lui-2020")), atmosphere=table)}


@pytest.mark.parametrize("name", list(_windy_models()))
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None), ("rk45", 0.05), ("euler", 0.02)])
def test_compiled_runs_of_steps_equal_single_steps(name, frame, method, dt):
    """run_plain (the C loop of plain steps) and the C event search give the states that
    step() alone gives, to rounding: the same arithmetic in the same order (tolerance 1e-12)."""
    model = _windy_models()[name]
    st = FlightStepper(model, frame, method, dt)
    single, ev1, last1 = _fly(st, plain=False)
    runs, ev2, last2 = _fly(FlightStepper(model, frame, method, dt), plain=True)
    assert len(single) == len(runs)
    np.testing.assert_allclose(np.frombuffer(runs), np.frombuffer(single), rtol=1e-12, atol=1e-12)
    assert [(e.kind, e.time_s) for e in ev2] == [(e.kind, pytest.approx(e.time_s, rel=1e-12)) for e in ev1]
    assert last2.landed and last1.landed


@pytest.mark.parametrize("name", ["ndrt windy", "ndrt windy point mass"])
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None)])
def test_compiled_event_search_equals_python(frame, method, dt, name):
    """The C event search (Kernel.locate) against stepper._locate in Python, kernel off for it,
    on the same steps: liftoff, rail exit, apogee, landing all agree to 1e-12 s."""
    model = _windy_models()[name]
    fast = FlightStepper(model, frame, method, dt)
    slow = FlightStepper(model, frame, method, dt)
    slow.accelerated = False  # pure-Python steps and event search
    a, b = _fly(fast, plain=True)[1], _fly(slow, plain=False)[1]
    assert [e.kind for e in a] == [e.kind for e in b]
    for ea, eb in zip(a, b):
        assert ea.time_s == pytest.approx(eb.time_s, rel=1e-10, abs=1e-12)
        assert ea.altitude_m == pytest.approx(eb.altitude_m, rel=1e-9, abs=1e-9)


def test_simulate_uses_the_compiled_runs():
    """simulate's result equals the step-by-step flight (the runs are an optimisation only)."""
    model = _windy_models()["ndrt windy"]
    res = simulate(model, Settings(dt_s=None))
    st = FlightStepper(model, "pp", "rk45", None)
    rows, ev, last = _fly(st, plain=False)
    ref = _pack(st, rows, last, ev, Settings(dt_s=None), "")
    assert len(res.t) == len(ref.t)
    assert res.altitude == pytest.approx(ref.altitude, rel=1e-12, abs=1e-12)
    assert res.summary.apogee_m == pytest.approx(ref.summary.apogee_m, rel=1e-12)


@pytest.mark.parametrize("method, dt", [("rk45", 0.05), ("rk45", None), ("rk4", 0.01), ("euler", 0.01)])
@pytest.mark.parametrize("delays, main_altitude_m", [((1.0, 1.0), 200.0), ((0.0, 0.0), 200.0),
                                                     ((1.0, 0.5), 5000.0)])  # the last: main due at apogee
def test_recovery_flight_with_compiled_runs_equals_step_by_step(method, dt, delays, main_altitude_m, monkeypatch):
    """With parachutes, simulate hands the recovery logic only the last state of each compiled run
    (RecoveryController.event_driven); its deployments are due at apogee + delay and at the main
    altitude's crossing, which end runs, so the flight equals the one sampled every step."""
    from rocketfmu.flight.recovery import RecoveryController, RecoverySettings

    model = _windy_models()["ndrt windy"]
    rec = RecoverySettings(drogue_cd_area_m2=0.44, drogue_delay_s=delays[0], main_cd_area_m2=16.0,
                           main_altitude_m=main_altitude_m, main_delay_s=delays[1])
    settings = Settings(method=method, dt_s=dt)
    fast = simulate(model, settings, recovery=rec)
    monkeypatch.setattr(RecoveryController, "event_driven", False)
    slow = simulate(model, settings, recovery=rec)
    assert [e.kind for e in fast.events] == [e.kind for e in slow.events]
    assert "main" in [e.kind.value for e in fast.events]
    assert len(fast.t) == len(slow.t)
    np.testing.assert_allclose(fast.t, slow.t, rtol=1e-12)
    np.testing.assert_allclose(fast.altitude, slow.altitude, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(fast.east, slow.east, rtol=1e-12, atol=1e-9)


# ---- attitude (FlightModel.attitude: 13 state components, 10 forces; core.model forces_attitude) ----

@lru_cache(maxsize=None)
def _attitude_model(name: str):
    """Models with attitude: the presets with geometry, NDRT in its ERA5 launch-day air, NDRT in the
    synthetic windy table turned off the wind, a single-knot Mach table, no drag (q = 0: no moment)."""
    ndrt_cfg = load_preset("ndrt-2020")
    ndrt = build_model(ndrt_cfg)
    if name == "ndrt":
        return ndrt
    if name == "bella":
        return build_model(load_preset("bella-lui-2020"))
    if name == "ndrt era5":
        pytest.importorskip("netCDF4")
        return build_model(ndrt_cfg.with_environment(atmosphere_file=ERA5))
    if name == "ndrt windy":
        return replace(ndrt, atmosphere=_windy_table(random.Random(3)), heading_rad=0.7)
    if name == "one knot":
        a = ndrt.attitude
        return replace(ndrt, attitude=replace(a, mach=a.mach[:1], cn_alpha=a.cn_alpha[:1], cn_alpha_x=a.cn_alpha_x[:1],
                                              cn_alpha_x2=a.cn_alpha_x2[:1]), wind_east_m_s=5.0)
    if name == "no drag":
        return replace(ndrt, drag_enabled=False, wind_east_m_s=5.0)
    raise KeyError(name)


ATTITUDE_MODELS = ("ndrt", "bella", "ndrt era5", "ndrt windy", "one knot", "no drag")


def attitude_cases(n=240, seed=17):
    """Random (frame, params, t, 13-component state): on the rail (the axis held, its angle of attack
    read), in free flight (the axis turning), under a parachute (held, both read 0); the axis of any
    length and direction (the equations normalize it), the angular velocity up to 3 rad/s."""
    rnd = random.Random(seed)
    for i in range(n):
        name = ATTITUDE_MODELS[i % len(ATTITUDE_MODELS)]
        if name == "ndrt era5":
            try:
                import netCDF4  # noqa: F401
            except ImportError:
                continue
        m = _attitude_model(name)
        seg = rnd.choice(m.segments)
        kind = rnd.choice(["rail", "free", "free", "chute"])
        p = make_params(m, seg, kind == "rail", rnd.uniform(-10, 10), 0.5 if kind == "chute" else 0.0,
                        rnd.choice([0.0, rnd.uniform(-10, 10)]), rnd.choice([0.0, rnd.uniform(-10, 10)]))
        frame = rnd.choice(["xy", "pp"])
        y = _random_state(rnd, frame, 9000.0, 15.0)
        if i % 40 == 0:
            y = (0.0, y[1] if frame == "pp" else 0.0, 0.0, 0.0) + y[4:]  # at rest: no airspeed without wind
        axis = tuple(rnd.uniform(-1.2, 1.2) for _ in range(3))
        spin = tuple(rnd.uniform(-3, 3) for _ in range(3))
        yield name, frame, p, seg.t_start_s + rnd.uniform(0, 3), y + axis + spin


def _case_id(c):
    return f"{c[0]}-{c[1]}-{'rail' if c[2].on_rail else ('free' if c[2].att else 'held')}"


@pytest.mark.parametrize("case", list(attitude_cases()), ids=_case_id)
def test_attitude_derivatives_and_forces_agree(case):
    """Kernel.deriv of a 13-component state against core.model's derivatives_and_forces_*_attitude
    (the same statements in C): 13 rates and 10 forces to 1e-13."""
    _, frame, p, t, y = case
    dy_py, fr_py = DERIVATIVES_AND_FORCES_ATTITUDE[frame](t, y, p)
    dy_c, fr_c = accel.kernel(p, N_STATE_ATTITUDE).deriv(accel.FRAME_IDS[frame], t, y)
    assert len(dy_c) == 13 and len(fr_c) == 10
    assert dy_c == pytest.approx(dy_py, rel=1e-13, abs=1e-13)
    assert fr_c == pytest.approx(fr_py, rel=1e-13, abs=1e-13)


def test_attitude_cases_cover_every_branch():
    """The random cases above reach each branch of the attitude equations: a turning axis with and
    without a moment, a held axis on the rail (angle of attack read) and under a parachute."""
    seen = set()
    for _, frame, p, t, y in attitude_cases():
        fr = DERIVATIVES_AND_FORCES_ATTITUDE[frame](t, y, p)[1]
        if p.att is not None:
            seen.add("moment" if fr[6] > 0.0 and fr[9] > 0.0 else "no moment")
        else:
            seen.add("rail" if p.on_rail else "chute")
    assert seen == {"moment", "no moment", "rail", "chute"}


@pytest.mark.parametrize("method", list(METHODS))
def test_attitude_steps_agree(method):
    """Kernel.step of a 13-component state against the tableau's step_attitude (core.integrators):
    the new state and the error estimate to 1e-12; for rk45 the error norm against
    FlightStepper._error_norm (with its two attitude terms) and the forces at the new state."""
    for name, frame, p, t, y in list(attitude_cases(90, seed=23)):
        kern = accel.kernel(p, N_STATE_ATTITUDE)
        f = DERIVATIVES_ATTITUDE[frame]
        k1 = f(t, y, p)
        h = 0.01
        py = METHODS[method].step_attitude(f, t, y, h, p, k1)
        c = kern.step(accel.METHOD_IDS[method], accel.FRAME_IDS[frame], t, y, h, k1)
        assert c[0] == pytest.approx(py[0], rel=1e-12, abs=1e-12)
        if py[1] is not None:
            assert c[1] == pytest.approx(py[1], rel=1e-12, abs=1e-12)
        if py[2] is not None:
            assert c[2] == pytest.approx(py[2], rel=1e-9, abs=1e-15)
            st = FlightStepper(_attitude_model(name), frame, method, None, rtol=1e-6, atol=1e-6, accelerated=False)
            yn, kl, norm, fr = kern.step(accel.METHOD_IDS[method], accel.FRAME_IDS[frame], t, y, h, k1, 1e-6, 1e-6)
            assert norm == pytest.approx(st._error_norm(y, py[0], py[2]), rel=1e-12)
            assert fr == pytest.approx(DERIVATIVES_AND_FORCES_ATTITUDE[frame](t + h, py[0], p)[1], rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("name", ["ndrt era5", "ndrt windy"])
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None), ("euler", 0.01)])
def test_attitude_event_search_per_call(name, frame, method, dt, monkeypatch):
    """Each event search of a pure-Python flight with attitude (stepper._locate) repeated by the C
    search (Kernel.locate) on the same step: the same step length and state to 1e-12."""
    model = _attitude_model(name)
    pure = FlightStepper(model, frame, method, dt, accelerated=False)
    fast = FlightStepper(model, frame, method, dt)
    assert fast.accelerated and not pure.accelerated
    original = FlightStepper._locate
    compared = []

    def both(self, st, g, t, y, h, p, k1, g0, g1, yn, kn, kind=-1, watch_m=0.0):
        hc, yc = original(self, st, g, t, y, h, p, k1, g0, g1, yn, kn, kind, watch_m)
        if self is pure and kind >= 0:
            hk, yk = fast._kernel(p).locate(kind, fast._mid, fast._fid, t, y, h, k1, g0, g1, yn, kn,
                                            model.rail_length_m, model.structure_length_m, watch_m)
            assert hk == pytest.approx(hc, rel=1e-12, abs=1e-15)
            assert yk == pytest.approx(yc, rel=1e-12, abs=1e-12)
            compared.append(kind)
        return hc, yc

    monkeypatch.setattr(FlightStepper, "_locate", both)
    _fly(pure, plain=False)
    assert len(compared) >= 3  # liftoff or rail exit, hold end, apogee, landing


@pytest.mark.parametrize("name", ["ndrt", "ndrt era5", "ndrt windy", "one knot", "no drag"])
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None), ("rk45", 0.05), ("euler", 0.01)])
def test_attitude_compiled_runs_equal_pure_steps(name, frame, method, dt):
    """A flight with attitude by the pure-Python stepper, step by step, against the kernel's runs of
    plain steps (Kernel.run, rows of 30 numbers) with its event search: every row (t, 13 states,
    10 forces, 6 flags) to 1e-12, the same events at the same times."""
    model = _attitude_model(name)
    pure, ev1, last1 = _fly(FlightStepper(model, frame, method, dt, accelerated=False), plain=False)
    fast = FlightStepper(model, frame, method, dt)
    runs, ev2, last2 = _fly(fast, plain=True)
    assert len(fast.row_fields) == 30 and len(runs) % 30 == 0
    assert len(runs) == len(pure)
    np.testing.assert_allclose(np.frombuffer(runs), np.frombuffer(pure), rtol=1e-12, atol=1e-12)
    assert [(e.kind, e.time_s) for e in ev2] == [(e.kind, pytest.approx(e.time_s, rel=1e-12)) for e in ev1]
    assert last1.landed and last2.landed


@pytest.mark.parametrize("preset", ["ndrt-2020", "bella-lui-2020"])
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None), ("euler", 0.01)])
def test_whole_flight_with_attitude_pure_equals_accelerated(preset, frame, method, dt):
    """As test_whole_flight_pure_equals_accelerated, with the presets' attitude: the kernel's flight
    (Kernel.deriv/step/locate, step by step) is the pure core's, its angle of attack included."""
    model = build_model(load_preset(preset))
    assert model.attitude is not None
    out = []
    for accelerated in (True, False):
        st = FlightStepper(model, frame, method, dt, accelerated=accelerated)
        assert st.accelerated is accelerated
        rows, ev, last = _fly(st, plain=False)
        out.append(_pack(st, rows, last, ev, Settings(frame=frame, method=method, dt_s=dt), preset))
    a, b = out
    assert len(a.t) == len(b.t)
    assert a.summary.apogee_m == pytest.approx(b.summary.apogee_m, rel=1e-12)
    assert a.summary.landing_time_s == pytest.approx(b.summary.landing_time_s, rel=1e-12)
    assert a.summary.max_angle_of_attack_deg == pytest.approx(b.summary.max_angle_of_attack_deg, rel=1e-10)
    assert [e.kind for e in a.events] == [e.kind for e in b.events]
    np.testing.assert_allclose(a.altitude, b.altitude, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(a.angle_of_attack, b.angle_of_attack, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.pitch, b.pitch, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("method, dt", [("rk45", None), ("rk4", 0.01)])
def test_simulate_with_attitude_and_parachutes_on_the_kernel_equals_pure(method, dt, monkeypatch):
    """simulate() of NDRT in its ERA5 air with its parachutes: on the kernel (compiled runs between
    the recovery's events) the same trajectory as the pure core's, the axis and angle of attack too."""
    from rocketfmu.flight.recovery import RecoverySettings

    model = _attitude_model("ndrt era5")
    cfg = load_preset("ndrt-2020")
    rec = RecoverySettings(**cfg.recovery.__dict__)
    assert FlightStepper(model).accelerated
    fast = simulate(model, Settings(method=method, dt_s=dt), recovery=rec)
    monkeypatch.setattr(accel, "AVAILABLE", False)
    assert not FlightStepper(model).accelerated
    slow = simulate(model, Settings(method=method, dt_s=dt), recovery=rec)
    assert [e.kind for e in fast.events] == [e.kind for e in slow.events]
    assert "main" in [e.kind.value for e in fast.events]
    assert len(fast.t) == len(slow.t)
    for key in ("t", "altitude", "east", "north", "speed", "mass", "pitch", "yaw", "angle_of_attack", "acceleration"):
        np.testing.assert_allclose(getattr(fast, key), getattr(slow, key), rtol=1e-12, atol=1e-9, err_msg=key)
    assert fast.summary.max_angle_of_attack_deg == pytest.approx(slow.summary.max_angle_of_attack_deg, rel=1e-12)


def test_blob_attitude_block_is_optional():
    """core.blob: a model without attitude is the version 1 block (the point mass' format, which the
    native FMU reads); with attitude, version 2: the same bytes with the attitude part (Attitude.params())
    before the name.  The kernel's whole-flight model reads both and refuses a damaged attitude part."""
    import struct

    from rocketfmu.core import blob

    model = build_model(load_preset("ndrt-2020"))
    kw = dict(angle_deg=90.0, heading_deg=0.0, rod_radius_m=None, rod_modulus_pa=0.0, name="ndrt")
    with_att = blob.encode(model, **kw)
    without = blob.encode(replace(model, attitude=None), **kw)
    assert struct.unpack_from("<I", without, 8) == (1,) and struct.unpack_from("<I", with_att, 8) == (2,)
    mach, s0, s1, s2 = model.attitude_params[:4]
    part = struct.pack("<II", 1, len(mach)) + struct.pack(f"<{4 * len(mach) + 6}d", *mach, *s0, *s1, *s2,
                                                          *model.attitude_params[4:])
    tail = struct.pack("<I", 4) + b"ndrt" + blob.END
    assert with_att == without[:8] + struct.pack("<I", 2) + without[12:-len(tail)] + part + tail
    accel._kernel.Model(with_att)
    accel._kernel.Model(without)
    at = len(with_att) - len(tail) - len(part)
    nan_s0 = with_att[:at + 8 + 8 * len(mach)] + struct.pack("<d", math.nan) + with_att[at + 16 + 8 * len(mach):]
    with pytest.raises(ValueError, match="attitude values"):
        accel._kernel.Model(nan_s0)
    with pytest.raises(ValueError, match="damaged or truncated"):
        accel._kernel.Model(with_att[:at + 20])
    with pytest.raises(ValueError, match="version 4"):  # versions 1 to 3 only (3: with air brakes)
        accel._kernel.Model(with_att[:8] + struct.pack("<I", 4) + with_att[12:])
    with pytest.raises(ValueError, match="damaged or truncated"):  # version 3 needs its air-brake part
        accel._kernel.Model(with_att[:8] + struct.pack("<I", 3) + with_att[12:])


VALGRIND_SCRIPT = """
from dataclasses import replace
from rocketfmu import build_model, load_preset
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import Settings, simulate, simulate_summary
cfg = load_preset("ndrt-2020")
m = build_model(cfg)  # with attitude (its geometry)
assert m.attitude is not None
rec = RecoverySettings(**cfg.recovery.__dict__)
for s in (Settings(dt_s=None), Settings(method="rk4", dt_s=0.05), Settings(frame="xy", method="euler", dt_s=0.05)):
    for mm in (m, replace(m, attitude=None)):
        assert simulate(mm, s, recovery=rec).summary.landed
        assert simulate(replace(mm, heading_rad=1.0, wind_east_m_s=4.0), s).summary.landed
        assert simulate_summary(mm, s, recovery=rec, wind_east_m_s=4.0)[0].landed
print("flown")
"""


@pytest.mark.skipif(__import__("shutil").which("valgrind") is None, reason="valgrind is not installed")
def test_valgrind_finds_nothing_in_the_compiled_runs_and_event_search():
    """Under valgrind's memcheck (Python's own allocator off), flights in every method with the
    compiled runs and event search, with parachutes and a crosswind, with attitude and without, and
    the kernel's whole-flight model (simulate_summary): no invalid access and no use
    of an uninitialised value whose stack passes through the kernel."""
    import os
    import re
    import subprocess
    import sys

    r = subprocess.run(["valgrind", "--error-limit=no", "--num-callers=40", sys.executable, "-c", VALGRIND_SCRIPT],
                       capture_output=True, text=True, timeout=900, env=dict(os.environ, PYTHONMALLOC="malloc"))
    assert r.returncode == 0 and "flown" in r.stdout, r.stderr[-3000:]
    blocks = re.split(r"\n==\d+== ?\n", r.stderr)
    ours = [b for b in blocks if "_kernel" in b and ("Invalid" in b or "uninitialised" in b or "free'd" in b)]
    assert not ours, ours[:2]


def test_params_and_kernels_are_shared_per_model_and_dropped_with_it():
    """Steppers of one model share its Params and compiled kernels (a study or an FMU reset does
    not rebuild them); another model, even an equal one, has its own; a model's cache goes with it."""
    import gc

    from rocketfmu.core import stepper as stepper_mod

    model = build_model(load_preset("enterprise"))
    a, b = FlightStepper(model), FlightStepper(model)
    sa, sb = a.start()[0], b.start()[0]
    pa, pb = a._make_params(sa, Inputs()), b._make_params(sb, Inputs())
    assert pa is pb and a._kernel(pa) is b._kernel(pb)
    other = replace(model)
    c = FlightStepper(other)
    assert c._make_params(c.start()[0], Inputs()) is not pa
    key = id(model)
    assert key in stepper_mod._CACHES
    del a, b, sa, sb, pa, pb, model
    gc.collect()
    assert key not in stepper_mod._CACHES


# ---- air brakes (FlightModel.airbrakes; Params.brake, the 24th field; core.model._aero) ----

def _brake_table(rnd, override: bool):
    """A random air-brake Cd table: 4 levels (row 0 closed: Cd 0), 5 Mach knots, A_b 2..20 cm^2 x 10."""
    from rocketfmu.core.model import AirbrakeDrag

    mach = (0.05, 0.4, 0.8, 1.2, 2.0)
    cd = tuple(0.0 if k == 0 else rnd.uniform(0.1, 1.5) for k in range(4) for _ in mach)
    return AirbrakeDrag((0.0, 0.3, 0.7, 1.0), mach, cd, rnd.uniform(0.002, 0.02), override)


def _brake_level(rnd):
    # mostly inside the table, some on its last row, past it (held) and closed (no brake term)
    return rnd.choice([rnd.uniform(0.0, 1.0), rnd.uniform(0.0, 1.0), rnd.uniform(0.0, 1.0), 1.0, 1.4, 0.0])


def airbrake_cases(n=240, seed=31):
    """Random (name, frame, params, t, state) of point masses with air brakes: adding to the rocket's
    drag and overriding it, in the standard and a windy table's air, a 2-D Cd table, a one-point
    brake table; on the rail, free, under a parachute."""
    from rocketfmu.core.model import AirbrakeDrag

    rnd = random.Random(seed)
    table = _windy_table(rnd)
    ent = build_model(load_preset("enterprise"))
    ndrt = replace(build_model(load_preset("ndrt-2020")), attitude=None)
    mach = (0.01, 0.4, 0.9, 1.0, 1.1, 2.5)
    rows = tuple(tuple(rnd.uniform(0.3, 0.9) for _ in mach) for _ in range(4))
    models = {"enterprise add": replace(ent, airbrakes=_brake_table(rnd, False)),
              "enterprise override": replace(ent, airbrakes=_brake_table(rnd, True), cd_scale=1.2),
              "ndrt windy add": replace(ndrt, atmosphere=table, heading_rad=0.7, airbrakes=_brake_table(rnd, False)),
              "ndrt windy override": replace(ndrt, atmosphere=table, airbrakes=_brake_table(rnd, True)),
              "enterprise 2-D": replace(ent, drag=Table2D(mach, (0.0, 1500.0, 3000.0, 8000.0), rows),
                                        airbrakes=_brake_table(rnd, False)),
              "one point": replace(ent, airbrakes=AirbrakeDrag((0.5,), (0.6,), (0.9,), 0.01, False))}
    names = list(models)
    for i in range(n):
        name = names[i % len(names)]
        m = models[name]
        seg = rnd.choice(m.segments)
        p = make_params(m, seg, rnd.random() < 0.3, rnd.uniform(-10, 10), rnd.choice([0.0, 0.0, 0.5]),
                        rnd.choice([0.0, rnd.uniform(-10, 10)]), rnd.choice([0.0, rnd.uniform(-10, 10)]),
                        airbrake_level=_brake_level(rnd))
        frame = rnd.choice(["xy", "pp"])
        y = _random_state(rnd, frame, 20000.0, 1.0)
        yield name, frame, p, seg.t_start_s + rnd.uniform(0, 3), y


def airbrake_attitude_cases(n=180, seed=37):
    """As attitude_cases, the models with air brakes (adding, overriding) and a random level."""
    rnd = random.Random(seed)
    models = {name + (" override" if ov else " add"): replace(_attitude_model(name), airbrakes=_brake_table(rnd, ov))
              for name in ("ndrt", "bella", "ndrt windy") for ov in (False, True)}
    names = list(models)
    for i in range(n):
        name = names[i % len(names)]
        m = models[name]
        seg = rnd.choice(m.segments)
        kind = rnd.choice(["rail", "free", "free", "chute"])
        p = make_params(m, seg, kind == "rail", rnd.uniform(-10, 10), 0.5 if kind == "chute" else 0.0,
                        rnd.choice([0.0, rnd.uniform(-10, 10)]), rnd.choice([0.0, rnd.uniform(-10, 10)]),
                        airbrake_level=_brake_level(rnd))
        frame = rnd.choice(["xy", "pp"])
        y = _random_state(rnd, frame, 9000.0, 15.0)
        axis = tuple(rnd.uniform(-1.2, 1.2) for _ in range(3))
        spin = tuple(rnd.uniform(-3, 3) for _ in range(3))
        yield name, frame, p, seg.t_start_s + rnd.uniform(0, 3), y + axis + spin


def _brake_id(c):
    return f"{c[0]}-{c[1]}-{'closed' if c[2].brake is None else 'open'}"


@pytest.mark.parametrize("case", list(airbrake_cases()), ids=_brake_id)
def test_airbrake_derivatives_and_forces_agree(case):
    """Kernel.deriv with air brakes (the 24th field read by _kernel.c) against the pure core: the
    rates and the 8 forces (the effective Cd among them) to 1e-12."""
    _, frame, p, t, y = case
    dy_py, fr_py = DERIVATIVES_AND_FORCES[frame](t, y, p)
    dy_c, fr_c = accel.kernel(p).deriv(accel.FRAME_IDS[frame], t, y)
    assert dy_c == pytest.approx(dy_py, rel=1e-12, abs=1e-12)
    assert fr_c == pytest.approx(fr_py, rel=1e-12, abs=1e-12)


@pytest.mark.parametrize("case", list(airbrake_attitude_cases()), ids=_brake_id)
def test_airbrake_attitude_derivatives_and_forces_agree(case):
    """As above with attitude: 13 rates and 10 forces to 1e-12."""
    _, frame, p, t, y = case
    dy_py, fr_py = DERIVATIVES_AND_FORCES_ATTITUDE[frame](t, y, p)
    dy_c, fr_c = accel.kernel(p, N_STATE_ATTITUDE).deriv(accel.FRAME_IDS[frame], t, y)
    assert dy_c == pytest.approx(dy_py, rel=1e-12, abs=1e-12)
    assert fr_c == pytest.approx(fr_py, rel=1e-12, abs=1e-12)


def test_airbrake_cases_cover_every_branch():
    """The random cases reach open and closed brakes, adding and overriding, both frames, with and
    without attitude, a turning and a held axis, the Mach range's inside and both its ends."""
    seen = set()
    for name, frame, p, t, y in airbrake_cases():
        fr = DERIVATIVES_AND_FORCES[frame](t, y, p)[1]
        b = p.brake
        seen.add((frame, "closed" if b is None else ("override" if b[4] else "add")))
        if b is not None and fr[6] > 0.0:
            seen.add("below" if fr[5] <= b[1][0] else ("past" if fr[5] >= b[1][-1] else "inside"))
    for name, frame, p, t, y in airbrake_attitude_cases():
        if p.brake is not None:
            seen.add(("attitude", frame, "turning" if p.att is not None else "held"))
    assert seen >= {(f, k) for f in ("xy", "pp") for k in ("closed", "override", "add")}
    assert seen >= {"below", "inside", "past"}
    assert seen >= {("attitude", f, k) for f in ("xy", "pp") for k in ("turning", "held")}


@pytest.mark.parametrize("method", list(METHODS))
def test_airbrake_steps_agree(method):
    """Kernel.step with air brakes against the tableau's step, point mass and attitude: to 1e-12."""
    for _, frame, p, t, y in list(airbrake_cases(60, seed=41)):
        k1 = DERIVATIVES[frame](t, y, p)
        py = METHODS[method].step(DERIVATIVES[frame], t, y, 0.01, p, k1)
        c = accel.kernel(p).step(accel.METHOD_IDS[method], accel.FRAME_IDS[frame], t, y, 0.01, k1)
        assert c[0] == pytest.approx(py[0], rel=1e-12, abs=1e-12)
    for _, frame, p, t, y in list(airbrake_attitude_cases(60, seed=43)):
        f = DERIVATIVES_ATTITUDE[frame]
        k1 = f(t, y, p)
        py = METHODS[method].step_attitude(f, t, y, 0.01, p, k1)
        c = accel.kernel(p, N_STATE_ATTITUDE).step(accel.METHOD_IDS[method], accel.FRAME_IDS[frame], t, y, 0.01, k1)
        assert c[0] == pytest.approx(py[0], rel=1e-12, abs=1e-12)


def _fly_inputs(st, inputs, plain: bool, to_apogee: bool):
    """(rows, events) of a flight under constant inputs, step by step or with run_plain between;
    to the landing or to the first state past apogee."""
    rows = array("d")
    s, ev = st.start()
    rows.extend((s.t,) + s.y + st._rates(s, inputs)[1] + s[2:8])
    while not (s.landed or (to_apogee and s.past_apogee)):
        if plain:
            n, s = st.run_plain(s, inputs=inputs, record=rows)
            if n:
                continue
        s, e = st.step(s, inputs=inputs)
        rows.extend((s.t,) + s.y + (s.fr if s.fr is not None else st._rates(s, inputs)[1]) + s[2:8])
        ev += e
    return rows, ev


def _brake_flight_model(name, attitude):
    model = replace(_attitude_model(name), airbrakes=_brake_table(random.Random(5), False))
    return model if attitude else replace(model, attitude=None)


@pytest.mark.parametrize("name, attitude", [("ndrt windy", True), ("ndrt windy", False), ("bella", True)])
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None)])
def test_airbrake_flight_kernel_equals_pure_to_apogee(name, attitude, frame, method, dt):
    """The ascent with the brakes at a constant level 0.6 (Inputs.airbrake_level): the pure stepper
    step by step against the kernel's runs of plain steps, every row to 1e-12, the same events.  (To
    apogee: in these descents under open brakes rk45's step control wanders, and rounding-level
    differences grow to mm over the fall; the kernel's own single steps against its runs are
    compared over the whole flight below.)"""
    model = _brake_flight_model(name, attitude)
    inputs = Inputs(airbrake_level=0.6)
    pure, ev1 = _fly_inputs(FlightStepper(model, frame, method, dt, accelerated=False), inputs, False, True)
    runs, ev2 = _fly_inputs(FlightStepper(model, frame, method, dt), inputs, True, True)
    assert len(runs) == len(pure)
    np.testing.assert_allclose(np.frombuffer(runs), np.frombuffer(pure), rtol=1e-12, atol=1e-12)
    assert [(e.kind, e.time_s) for e in ev2] == [(e.kind, pytest.approx(e.time_s, rel=1e-12)) for e in ev1]


@pytest.mark.parametrize("name, attitude", [("ndrt windy", True), ("ndrt windy", False)])
@pytest.mark.parametrize("frame", ["pp", "xy"])
@pytest.mark.parametrize("method, dt", [("rk4", 0.01), ("rk45", None)])
def test_airbrake_flight_compiled_runs_equal_single_steps(name, attitude, frame, method, dt):
    """The whole flight with the brakes at 0.6: the kernel's runs of plain steps (Kernel.run) give the
    kernel's single steps' rows to 1e-12 (the same arithmetic), the same events, both land."""
    model = _brake_flight_model(name, attitude)
    inputs = Inputs(airbrake_level=0.6)
    single, ev1 = _fly_inputs(FlightStepper(model, frame, method, dt), inputs, False, False)
    runs, ev2 = _fly_inputs(FlightStepper(model, frame, method, dt), inputs, True, False)
    assert len(runs) == len(single)
    np.testing.assert_allclose(np.frombuffer(runs), np.frombuffer(single), rtol=1e-12, atol=1e-12)
    assert [(e.kind, e.time_s) for e in ev2] == [(e.kind, pytest.approx(e.time_s, rel=1e-12)) for e in ev1]
