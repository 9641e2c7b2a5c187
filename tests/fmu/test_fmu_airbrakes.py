"""The Python RocketFMU's air-brake input airbrake_level (issue 24): a host setting the level at
each communication point flies the library's flight with the same level changes (FlightStepper
with Inputs(airbrake_level=...)), and simulate's schedule controller when the host applies its
rules; bad levels are refused in one line; the variable is declared.

The rocket is the irec preset (thesis appendix, 5772 N for 3.95 s) with a made-up brakes table,
Cd 0 closed and 1.2 open on 0.02 m^2 at every Mach (a flat plate's Cd is about 1.2, Hoerner,
Fluid-Dynamic Drag, 1965, ch. 3), as tests/integration/test_airbrakes_flight.py builds it.
"""

from __future__ import annotations

import math

import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from rocketfmu import ConfigError, FlightStepper, build_model, load_rocket
from rocketfmu.core.stepper import Inputs
from rocketfmu.flight.airbrakes import AirbrakeSettings, burnout_time_s
from rocketfmu.flight.simulate import DEFAULT_MAX_STEP_S, DEFAULT_RTOL, Settings, simulate
from rocketfmu.fmu.master import FmuInstance
from rocketfmu.fmu.slaves import RocketModel, RocketParameters

#: The host's schedule (s from ignition, level), linear between points: opens after burnout,
#: partly closes, opens again (each change lands between communication points' samples).
SCHEDULE = ((0.0, 0.0), (5.0, 1.0), (9.0, 0.3), (14.0, 0.8))
#: The FMU's integrator: simulate's defaults (rk45, largest step 0.05 s, rtol = atol = 1e-6).
PARAMS = {"method": 3, "dt": DEFAULT_MAX_STEP_S, "rtol": DEFAULT_RTOL}


@pytest.fixture(scope="module")
def rocket_file(airbrake_irec_file):
    return airbrake_irec_file  # tests/conftest.py: irec with a made-up flat-plate table


@pytest.fixture(scope="module")
def model(rocket_file):
    return build_model(load_rocket(rocket_file))


def host_rules(burnout_s: float, h_s: float, max_rate_per_s: float | None = None):
    """levels(t_k, past_apogee): the host's rules, those of flight.airbrakes.ScheduleController: the
    schedule's level at the sample's instant t_k, 0 before burnout, moved at most max_rate_per_s * h_s
    from the previous sample's level, and 0 from apogee on (the FMU's apogee_time output >= 0)."""
    prev = [0.0]
    step = math.inf if max_rate_per_s is None else max_rate_per_s * h_s

    def levels(t_s: float, past_apogee: bool) -> float:
        if past_apogee:
            return 0.0
        target = 0.0 if t_s < burnout_s - 1e-9 else AirbrakeSettings(SCHEDULE).level_at(t_s)
        prev[0] = min(1.0, max(0.0, prev[0] + max(-step, min(step, target - prev[0]))))
        return prev[0]
    return levels


def fly_fmu(fmu_path, rocket_file, h_s: float, t_end_s: float, levels=None):
    """The FMU flown to t_end_s with communication step h_s, the level set before each step from
    levels(t_k, past_apogee) (default host_rules); returns (apogee m, apogee time s, [(t_k, level)]).
    rocket_file None: the FMU's own rocket (a native FMU's, embedded), levels then given."""
    levels = levels or host_rules(burnout_time_s(build_model(load_rocket(rocket_file))), h_s)
    f = FmuInstance(fmu_path, "brakes")
    try:
        f.initialize(0.0, {"rocket_file": str(rocket_file), **PARAMS} if rocket_file else dict(PARAMS))
        vr_in, vr_out = f.vr("airbrake_level"), [f.vr("apogee"), f.vr("apogee_time")]
        log, n = [], 0
        apogee, apogee_time = f.fmu.getReal(vr_out)
        while n * h_s < t_end_s - 1e-12:
            t = n * h_s
            level = levels(t, apogee_time >= 0.0)
            f.fmu.setReal([vr_in], [level])
            log.append((t, level))
            f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h_s)
            n += 1
            apogee, apogee_time = f.fmu.getReal(vr_out)
        return apogee, apogee_time, log
    finally:
        f.close()


def fly_library(model, h_s: float, log):
    """The library flown with the same level changes at the same instants: FlightStepper.advance
    to each communication point with Inputs(airbrake_level=...) of the step's start."""
    st = FlightStepper(model, "pp", "rk45", DEFAULT_MAX_STEP_S, rtol=DEFAULT_RTOL, atol=DEFAULT_RTOL)
    s, _ = st.start()
    apogee_time = -1.0
    for t, level in log:
        s, events = st.advance(s, t + h_s, Inputs(airbrake_level=level))
        apogee_time = next((e.time_s for e in events if e.kind.value == "apogee"), apogee_time)
    return s.max_altitude_m, apogee_time


@pytest.mark.parametrize("h_s", [0.1, 0.05])
def test_fmu_equals_the_library_with_the_same_level_changes(rocket_fmu, rocket_file, model, h_s):
    apogee, apogee_time, log = fly_fmu(rocket_fmu, rocket_file, h_s, 40.0)
    assert max(lv for _, lv in log) == 1.0 and len({lv for _, lv in log}) > 20  # the brakes did move
    lib_apogee, lib_time = fly_library(model, h_s, log)
    assert apogee == pytest.approx(lib_apogee, rel=1e-9)
    assert apogee_time == pytest.approx(lib_time, abs=1e-9)
    # and the brakes lowered it (measured: 4128.7 m at h = 0.1 s against 6920.6 m closed)
    closed, _, _ = fly_fmu(rocket_fmu, rocket_file, h_s, 40.0, levels=lambda t, past: 0.0)
    assert apogee < 0.8 * closed
    r = simulate(model, Settings(), airbrakes=AirbrakeSettings(((0.0, 0.0),), 1.0 / h_s))
    assert closed == pytest.approx(r.summary.apogee_m, rel=1e-9)


@pytest.mark.parametrize("h_s, max_rate", [(0.1, None), (0.05, None), (0.1, 2.0), (0.05, 0.5)])
def test_fmu_equals_simulate_with_the_schedule(rocket_fmu, rocket_file, model, h_s, max_rate):
    """simulate(..., airbrakes=AirbrakeSettings(SCHEDULE, sampling_rate_hz=1/h)) samples at k/rate,
    the same instants as the host's communication points, with the same rules (0 before burnout,
    the rate limit, 0 from apogee on: simulate retracts at the apogee event, the host at the first
    communication point after it; the level after apogee does not change the apogee)."""
    levels = host_rules(burnout_time_s(model), h_s, max_rate)
    apogee, apogee_time, _ = fly_fmu(rocket_fmu, rocket_file, h_s, 40.0, levels)
    r = simulate(model, Settings(), airbrakes=AirbrakeSettings(SCHEDULE, 1.0 / h_s, max_rate, True))
    assert apogee == pytest.approx(r.summary.apogee_m, rel=1e-9)
    assert apogee_time == pytest.approx(r.summary.apogee_time_s, abs=1e-9)


@pytest.mark.parametrize("level", [1.5, -0.1, math.nan, math.inf])
def test_level_outside_0_1_refused(rocket_fmu, rocket_file, level):
    f = FmuInstance(rocket_fmu, "bad")
    try:
        f.initialize(0.0, {"rocket_file": str(rocket_file), **PARAMS})
        f.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=0.1)
        f.fmu.setReal([f.vr("airbrake_level")], [level])
        with pytest.raises(FMICallException):  # fmi2Discard
            f.fmu.doStep(currentCommunicationPoint=0.1, communicationStepSize=0.1)
        assert any(f"airbrake_level = {level!r} must be between 0 (closed) and 1 (open)" in m for m in f.logs), f.logs
        f.fmu.setReal([f.vr("airbrake_level")], [0.5])  # a good level again: it goes on
        f.fmu.doStep(currentCommunicationPoint=0.1, communicationStepSize=0.1)
    finally:
        f.close()


def test_level_without_airbrakes_refused():
    """A rocket without [airbrakes] has no drag table: a level > 0 would be silently ignored, so it
    is refused; 0 flies as before."""
    m = RocketModel(RocketParameters(preset="irec"))
    m.do_step(0.1, 0.0, 0.0, 0.0, 0.0, 0.0)
    with pytest.raises(ConfigError, match=r"airbrake_level = 0\.5 refused: rocket .* has no \[airbrakes\] table"):
        m.do_step(0.2, 0.0, 0.0, 0.0, 0.0, 0.5)
    m.do_step(0.2, 0.0, 0.0, 0.0, 0.0, 0.0)
    assert m.state.t == pytest.approx(0.2, abs=1e-12)


def test_state_save_restore_keeps_the_level(rocket_fmu, rocket_file):
    """getFMUstate at 6 s with level 1 in force; restored after the host set 0, the next step flies
    level 1 again: the restored flight equals the one never interrupted."""
    f = FmuInstance(rocket_fmu, "state")
    try:
        f.initialize(0.0, {"rocket_file": str(rocket_file), **PARAMS})
        vr, alt = f.vr("airbrake_level"), [f.vr("altitude")]
        for n in range(60):
            f.fmu.setReal([vr], [1.0 if n >= 40 else 0.0])
            f.fmu.doStep(currentCommunicationPoint=n * 0.1, communicationStepSize=0.1)
        state = f.fmu.getFMUstate()
        t = 6.0
        f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=1.0)
        braked = f.fmu.getReal(alt)[0]
        f.fmu.setFMUstate(state)
        assert f.fmu.getReal([vr])[0] == 1.0  # the input in force was saved too
        f.fmu.setReal([vr], [0.0])
        f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=1.0)
        closed = f.fmu.getReal(alt)[0]
        f.fmu.setFMUstate(state)
        f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=1.0)
        assert f.fmu.getReal(alt)[0] == braked and closed > braked + 1.0
        f.fmu.freeFMUstate(state)
    finally:
        f.close()


def test_declared(rocket_fmu):
    md = read_model_description(str(rocket_fmu))
    v = {x.name: x for x in md.modelVariables}
    a = v["airbrake_level"]
    assert (a.causality, a.variability, a.type, a.unit, float(a.start)) == ("input", "continuous", "Real", "1", 0.0)
    assert "1" in {u.name for u in md.unitDefinitions}
    # registered after every other variable: the older value references stay put
    assert a.valueReference == max(x.valueReference for x in md.modelVariables)
    assert v["wind_speed"].valueReference < v["x"].valueReference < a.valueReference


def test_coupled_master_refuses_a_rocket_with_airbrakes(rocket_fmu, recovery_fmu, rocket_file):
    """run_coupled (rocketfmu cosim) does not drive airbrake_level: the brakes would fly closed, so
    a rocket_file with [airbrakes] is refused in one line before any FMU is loaded."""
    from rocketfmu.flight.recovery import RecoverySettings
    from rocketfmu.fmu.master import run_coupled

    with pytest.raises(ConfigError, match=r"has \[airbrakes\]; the coupled master does not set the RocketFMU's "
                                          r"airbrake_level input"):
        run_coupled(rocket_fmu, recovery_fmu, {"rocket_file": str(rocket_file)}, RecoverySettings())
