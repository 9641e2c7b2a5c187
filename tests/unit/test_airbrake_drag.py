"""The air brakes' drag in the flight model (issue 24, core.model AirbrakeDrag / Params.brake).

The brakes' Cd is bilinear in deployment level and Mach (held past the table's ends) and its drag
area Cd_b A_b adds to the rocket's Cd A (override False) or replaces it (override True).  The
reference values below are computed by hand from the test's own table (numpy.interp in Mach on each
row, then in level: an interpolation written independently of core.model._cd_rows), with the dynamic
pressure and Mach number forces() reports; the atmosphere itself is tested in test_atmosphere.py.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from rocketfmu.core import accel
from rocketfmu.core.errors import ConfigError
from rocketfmu.core.model import AirbrakeDrag, FlightModel, Stage, forces, gravity_m_s2, make_params
from rocketfmu.core.stepper import FlightStepper, Inputs
from rocketfmu.core.tables import Table1D, ThrustCurve
from rocketfmu.flight.simulate import Settings, simulate, simulate_summary

#: A made-up table in RocketPy's air-brake drag CSV layout (deployment_level, mach, cd): three
#: levels, three Mach knots.
LEVELS = (0.0, 0.5, 1.0)
MACHS = (0.1, 0.5, 0.9)
ROWS = ((0.00, 0.00, 0.00),
        (0.30, 0.40, 0.70),
        (0.80, 0.90, 1.40))
BRAKE_AREA_M2 = 0.012
DIAMETER_M = 0.1
ROCKET_AREA_M2 = math.pi / 4.0 * DIAMETER_M ** 2


def _rocket(cd_scale: float = 1.0, brakes: AirbrakeDrag | None = None) -> FlightModel:
    """A single stage: 4 kg dry + 1 kg propellant, 300 N for 2 s, Cd(Mach) its own small table."""
    st = Stage(DIAMETER_M, 4.0, 1.0, ThrustCurve.constant(300.0, 2.0))
    drag = Table1D((0.0, 0.8, 1.2, 3.0), (0.45, 0.50, 0.70, 0.55))
    return FlightModel((st,), drag, math.radians(85.0), 2.0, 1.0, cd_scale=cd_scale, airbrakes=brakes)


def _brakes(override: bool = False) -> AirbrakeDrag:
    return AirbrakeDrag(LEVELS, MACHS, tuple(c for row in ROWS for c in row), BRAKE_AREA_M2, override)


def _cd_brake_by_hand(level: float, mach: float) -> float:
    per_row = [np.interp(mach, MACHS, row) for row in ROWS]  # linear in Mach, held past the ends
    return float(np.interp(level, LEVELS, per_row))            # then linear in level, held


def _cd_rocket(model: FlightModel, mach: float) -> float:
    return float(np.interp(mach, model.drag.x, model.drag.y)) * model.cd_scale


#: (level, speed m/s at 1000 m (sound speed ~336 m/s: Mach 0.045 .. 2.4), vertical speed m/s):
#: levels on the knots, between them and above 1 (held); speeds below, inside and past the Mach knots.
SAMPLES = [(lv, v, vy) for lv in (0.25, 0.5, 0.73, 1.0, 1.3)
           for v in (15.0, 100.0, 168.0, 250.0, 302.4, 420.0, 800.0) for vy in (0.0, -40.0)]


def _drag_acceleration(model, p, v, vy, h=1000.0, m=4.0):
    """(drag acceleration m/s^2 from forces(), its Mach, q Pa, reported cd) of a burnt-out rocket
    moving v m/s downrange and vy up, plus 30 m/s cross-range, without wind: ax, ay + g, ac are
    -drag/m along the velocity."""
    vc = 30.0
    ax, ay, _, thrust, cd, mach, q, ac = forces(10.0, m, v, vy, h, p, vc)
    assert thrust == 0.0
    va = math.sqrt(v * v + vy * vy + vc * vc)
    a_drag = -(ax * v + (ay + gravity_m_s2(model, h)) * vy + ac * vc) / va
    return a_drag, mach, q, cd


@pytest.mark.parametrize("override", [False, True])
@pytest.mark.parametrize("level, v, vy", SAMPLES)
def test_drag_is_the_closed_form(override, level, v, vy):
    """a_drag = q (Cd A + Cd_b(L, M) A_b) / m (override False) or q Cd_b(L, M) A_b / m (override
    True), Cd_b bilinear by hand, to 1e-12 relative; the rocket's cd_scale (1.3) scales its own Cd
    only; the reported Cd is the drag area over the rocket's area."""
    model = _rocket(cd_scale=1.3, brakes=_brakes(override))
    p = make_params(model, model.segments[-1], False, airbrake_level=level)
    assert p.brake is not None
    m = 4.0
    a_drag, mach, q, cd = _drag_acceleration(model, p, v, vy, m=m)
    cda = _cd_brake_by_hand(level, mach) * BRAKE_AREA_M2
    if not override:
        cda += _cd_rocket(model, mach) * ROCKET_AREA_M2
    assert a_drag == pytest.approx(q * cda / m, rel=1e-12)
    assert cd == pytest.approx(cda / ROCKET_AREA_M2, rel=1e-12)


@pytest.mark.parametrize("level, mach, cd", [
    (0.5, 0.5, 0.40), (1.0, 0.9, 1.40), (0.5, 0.1, 0.30),   # on knots: the table's own numbers
    (0.5, 0.05, 0.30), (1.0, 2.0, 1.40),                     # past the Mach range: held
    (0.75, 0.5, 0.65), (0.5, 0.7, 0.55),                     # halfway: the means
    (0.75, 0.7, (0.55 + 1.15) / 2), (1.5, 0.3, 0.85),        # bilinear; past level 1: held
    (0.25, 0.3, 0.175)])
def test_cd_at_the_table(level, mach, cd):
    """AirbrakeDrag.cd_at (the flight's interpolation) at hand-computed points of the table."""
    assert _brakes().cd_at(level, mach) == pytest.approx(cd, rel=1e-14, abs=1e-15)


@pytest.mark.parametrize("override", [False, True])
def test_level_zero_is_the_rocket_without_air_brakes_bit_for_bit(override):
    """Closed brakes (level 0, and a negative level) leave no brake term: forces identical to the
    bit to a model without air brakes, and so is a whole flight (simulate at level 0)."""
    plain, braked = _rocket(), _rocket(brakes=_brakes(override))
    for seg in range(len(plain.segments)):
        for on_rail in (True, False):
            pa = make_params(plain, plain.segments[seg], on_rail)
            for level in (0.0, -0.2):
                pb = make_params(braked, braked.segments[seg], on_rail, airbrake_level=level)
                assert pb.brake is None
                for v, vy in ((0.0, 0.0), (50.0, 120.0), (300.0, -30.0)):
                    assert forces(1.0, 4.5, v, vy, 500.0, pb, 3.0) == forces(1.0, 4.5, v, vy, 500.0, pa, 3.0)
    a, b = simulate(plain, Settings()), simulate(braked, Settings())
    assert np.array_equal(a.altitude, b.altitude) and np.array_equal(a.t, b.t)
    assert a.summary.apogee_m == b.summary.apogee_m


def _apogee(model, level):
    return simulate(model, Settings(), controller=lambda outputs, events: Inputs(airbrake_level=level)).summary


def test_open_brakes_lower_the_apogee():
    """A flight with the brakes at a constant level: the higher the level, the lower the apogee, and
    level 0 under the controller is the flight without one."""
    model = _rocket(brakes=_brakes())
    apo = [_apogee(model, lv).apogee_m for lv in (0.0, 0.5, 1.0)]
    assert apo[0] == simulate(model, Settings()).summary.apogee_m
    assert apo[0] > apo[1] > apo[2]
    assert apo[2] < 0.95 * apo[0]  # regression bound: the brakes' area (1.5 A) matters here


def test_flight_with_brakes_pure_python_equals_compiled():
    """The stepper's compiled kernel carries the brakes (Params.brake): a flight with the brakes
    half open, kernel on and off, the same to 1e-9 relative."""
    model = _rocket(brakes=_brakes())
    out = []
    for accelerated in (True, False):
        st = FlightStepper(model, "pp", "rk45", None, accelerated=accelerated)
        s, _ = st.start()
        inputs = Inputs(airbrake_level=0.5)
        while not s.landed:
            s, _ = st.step(s, inputs=inputs)
        out.append((s.t, s.max_altitude_m))
    assert out[0] == pytest.approx(out[1], rel=1e-9)


def test_simulate_summary_falls_back_for_air_brakes():
    """The whole-flight compiled Model carries no air brakes: accel.flight_model gives None and
    simulate_summary flies simulate's way, with the same summary."""
    model = _rocket(brakes=_brakes())
    assert accel.flight_model(model) is None
    summary, _ = simulate_summary(model, Settings())
    assert summary.apogee_m == simulate(model, Settings()).summary.apogee_m


def test_native_rocket_data_carries_air_brakes():
    """encode_model (the native rocket FMU's build) writes the table (core.blob version 3); the
    compiled kernel reads it back: the brakes' Cd it flies equals the table's (the drag at level 1
    of a whole-flight Model's predictor against the Python one, next test)."""
    from rocketfmu import load_preset
    from rocketfmu.core import blob
    from rocketfmu.fmu.native import rocketdata

    raw = rocketdata.encode_model(_rocket(brakes=_brakes()), load_preset("enterprise"))
    assert int.from_bytes(raw[8:12], "little") == blob.VERSION_AIRBRAKES
    plain = rocketdata.encode_model(_rocket(), load_preset("enterprise"))
    assert int.from_bytes(plain[8:12], "little") == blob.VERSION  # without brakes: the block as before


@pytest.mark.skipif(not accel.AVAILABLE, reason="compiled kernel not built")
@pytest.mark.parametrize("override", [False, True])
@pytest.mark.parametrize("h, v, level", [(0.0, 300.0, 0.0), (500.0, 250.0, 0.3), (1500.0, 600.0, 1.0),
                                         (3000.0, 80.0, 0.55), (100.0, -5.0, 1.0)])
def test_compiled_predictor_equals_python(override, h, v, level):
    """The built-in controller's apogee predictor and level solve in C (core/native/rkbrake.c, the
    kernel's) against the Python statements (ApogeeController.predict_apogee_python, solve without
    the kernel): equal to 1e-12."""
    from rocketfmu.flight.airbrakes import AirbrakeSettings, ApogeeController

    model = _rocket(brakes=_brakes(override))
    c = ApogeeController(AirbrakeSettings((), 10.0, target_apogee_m=1000.0), model)
    assert c._kern is not None
    got = c.predict_apogee_m(h, v, level)
    want = c.predict_apogee_python(h, v, level)
    assert got == pytest.approx(want, rel=1e-12, abs=1e-9)
    target = 0.5 * (c.predict_apogee_python(h, v, 1.0) + c.predict_apogee_python(h, v, 0.0))
    c.target_m = target
    lc, cc, nc = c.solve(h, v, 0.4)
    kern, c._kern = c._kern, None
    lp, cp, np_ = c.solve(h, v, 0.4)
    c._kern = kern
    assert (lc, nc) == pytest.approx((lp, np_), rel=1e-12, abs=1e-12) and cc == pytest.approx(cp, rel=1e-12)


@pytest.mark.parametrize("kwargs, message", [
    (dict(level=(0.0, 0.0), mach=(0.5,), cd=(0.1, 0.2)), "level knots"),
    (dict(level=(0.0, 1.0), mach=(0.9, 0.5), cd=(0.1,) * 4), "Mach knots"),
    (dict(level=(0.0, 1.0), mach=(0.5,), cd=(0.1,) * 3), "3 Cd values"),
    (dict(level=(0.0, 1.0), mach=(0.5,), cd=(0.1, 0.2), reference_area_m2=0.0), "reference_area_m2"),
])
def test_malformed_table_is_refused(kwargs, message):
    kwargs.setdefault("reference_area_m2", 0.01)
    with pytest.raises(ConfigError, match=message):
        AirbrakeDrag(**kwargs)


def test_brake_params_follow_the_level():
    """Params.brake carries the level flown; the stepper's params follow Inputs.airbrake_level."""
    model = _rocket(brakes=_brakes(True))
    st = FlightStepper(model, "pp", "rk45", None)
    s, _ = st.start()
    assert st._make_params(s, Inputs()).brake is None
    b = st._make_params(s, Inputs(airbrake_level=0.4)).brake
    assert b == (LEVELS, MACHS, tuple(c for row in ROWS for c in row), BRAKE_AREA_M2, True, 0.4)
    assert make_params(replace(model, airbrakes=None), model.segments[0], True, airbrake_level=0.4).brake is None
