"""The native FMUs' Model Exchange interface (issue 25): fmpy's CVode against the library, the
coupled ME flight against the CS one, the checks and the ME state machine.

Reference values: rocketfmu.flight.simulate.simulate with Settings(frame, method="rk45",
dt_s=None, rtol=1e-9, atol=1e-9) (the library's own adaptive flight, converged well below the
tolerances here); the coupled CS flight: rocketfmu.fmu.master.run_coupled of the native CS pair
at 0.01 s.  Tolerances are the issue's: 1e-4 relative for apogee, landing time and landing place
(relative to max(1 m, the landing distance) for the place: a vertical flight lands at ~0 m), 1 ms
for the apogee and rail-exit times, 0.1 % for the coupled landing.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys
from ctypes import c_double, c_int, c_void_p

import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Model, FMU2Slave
from fmpy.validation import validate_fmu

from native_host.native_fixtures import native_fmus  # noqa: F401
from rocketfmu.flight.simulate import Settings, simulate
from rocketfmu.fmu.master import _capturing_callbacks, recovery_from_config, run_coupled
from rocketfmu.fmu.me_master import run_coupled_me
from rocketfmu.rocket import build_model, load_preset, preset_names

BIN = os.path.dirname(sys.executable)
REL = 1e-4
T_EVENT = 1e-3  # s


@pytest.fixture(scope="module")
def rocket(native_fmus):
    return native_fmus[0]


def library(preset: str, frame: str):
    # the point mass: the native FMU has no attitude yet
    r = simulate(build_model(load_preset(preset).with_overrides(attitude=False)), Settings(frame=frame, method="rk45", dt_s=None, rtol=1e-9,
                                                            atol=1e-9))
    s = r.summary
    assert s.landed
    return {"apogee": s.apogee_m, "apogee_time": s.apogee_time_s, "landing_time": s.landing_time_s,
            "x": s.landing_distance_m, "east": s.landing_east_m, "north": s.landing_north_m,
            "rail_exit": s.rail_exit_time_s}


def me_flight(fmu, start_values: dict, stop=400.0) -> dict:
    """fmpy's simulate_fmu, ModelExchange with CVode at rtol 1e-8, on an instance of ours (its
    outputs after landing read from it: fmpy's recorder stops at terminateSimulation); the rail
    exit's time from the FMU's logEvents line."""
    md = read_model_description(str(fmu))
    d = extract(str(fmu))
    logs: list[str] = []
    cb = _capturing_callbacks(logs)
    inst = FMU2Model(guid=md.guid, unzipDirectory=d, modelIdentifier=md.modelExchange.modelIdentifier,
                     instanceName="me")
    inst.instantiate(callbacks=cb, loggingOn=True)
    try:
        simulate_fmu(str(fmu), model_description=md, fmu_instance=inst, fmi_type="ModelExchange", solver="CVode",
                     relative_tolerance=1e-8, output_interval=0.05, stop_time=stop, start_values=start_values,
                     output=["altitude"])
        vr = {v.name: v.valueReference for v in md.modelVariables}
        names = ("apogee", "apogee_time", "landing_time", "x", "east", "north")
        out = dict(zip(names, inst.getReal([vr[n] for n in names])))
        out["landed"] = inst.getBoolean([vr["landed"]])[0]
    finally:
        inst.freeInstance()
    rail = [float(m.group(1)) for line in logs if (m := re.search(r"rail_exit at t = ([0-9.eE+-]+) s", line))]
    assert len(rail) == 1, logs
    out["rail_exit"] = rail[0]
    return out


# ---------------------------------------------------------------------------------------------
# the model description

def test_one_description_holds_both_interfaces(native_fmus):
    for fmu, nz in zip(native_fmus, (5, 2)):
        assert validate_fmu(str(fmu)) == [], fmu.name
        md = read_model_description(str(fmu))
        assert md.modelExchange.modelIdentifier == md.coSimulation.modelIdentifier
        assert md.numberOfEventIndicators == nz
        assert md.modelExchange.canGetAndSetFMUstate and md.modelExchange.canSerializeFMUstate
    md = read_model_description(str(native_fmus[0]))
    states = [u.variable.derivative.name for u in md.derivatives]
    assert states == [f"state_{i}" for i in range(1, 8)]
    assert [u.variable.name for u in md.derivatives] == [f"der_state_{i}" for i in range(1, 8)]
    assert read_model_description(str(native_fmus[1])).numberOfContinuousStates == 0


@pytest.mark.parametrize("which", [0, 1])
def test_fmutool_check(native_fmus, which):
    r = subprocess.run([os.path.join(BIN, "fmutool"), "-input", str(native_fmus[which]), "-check"],
                       capture_output=True, text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out and "No semantic error" in out, out


# ---------------------------------------------------------------------------------------------
# accuracy: fmpy's CVode against the library's rk45

@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("frame", [1, 2])
def test_every_preset_in_cvode_matches_the_library(rocket, preset, frame):
    want = library(preset, "xy" if frame == 1 else "pp")
    got = me_flight(rocket, {"preset": preset, "frame": frame})
    assert got["landed"]
    scale = max(1.0, math.hypot(want["x"], math.hypot(want["east"], want["north"])))
    bad = {}
    for k in ("apogee", "landing_time"):
        if abs(got[k] - want[k]) > REL * abs(want[k]):
            bad[k] = (got[k], want[k])
    for k in ("x", "east", "north"):
        if abs(got[k] - want[k]) > REL * scale:
            bad[k] = (got[k], want[k])
    for k in ("apogee_time", "rail_exit"):
        if abs(got[k] - want[k]) > T_EVENT:
            bad[k] = (got[k], want[k])
    assert not bad, bad


# ---------------------------------------------------------------------------------------------
# the coupled ME flight (our master over fmpy's FMU2Model and CVode) against the CS one

@pytest.mark.parametrize("frame", [1, 2])
def test_coupled_me_flight_lands_with_the_cs_flight(native_fmus, frame):
    rec = recovery_from_config(load_preset("ndrt-2020"))
    params = {"preset": "ndrt-2020", "frame": frame}
    cs = run_coupled(native_fmus[0], native_fmus[1], params, rec, step_s=0.01).summary
    me, stats = run_coupled_me(native_fmus[0], native_fmus[1], params, rec)
    assert me.landing_time_s is not None and stats["events"] > 5
    assert abs(me.landing_time_s - cs.landing_time_s) <= 1e-3 * cs.landing_time_s, (me, cs)
    assert abs(me.apogee_m - cs.apogee_m) <= 1e-3 * cs.apogee_m
    scale = max(1.0, math.hypot(cs.landing_east_m, cs.landing_north_m))
    assert abs(me.landing_east_m - cs.landing_east_m) <= 1e-3 * scale
    assert abs(me.landing_north_m - cs.landing_north_m) <= 1e-3 * scale
    # the parachutes open at their time events: the delays after the event instants exactly
    assert me.drogue_time_s == pytest.approx(me.apogee_time_s + rec.drogue_delay_s, abs=1e-9)
    assert me.main_time_s > me.drogue_time_s
    # CS opens at the first communication point at or after the due time
    assert 0.0 <= cs.drogue_time_s - me.drogue_time_s <= 0.01 + 1e-9


# ---------------------------------------------------------------------------------------------
# the ME state machine

def _model(fmu):
    md = read_model_description(str(fmu))
    logs: list[str] = []
    cb = _capturing_callbacks(logs)
    m = FMU2Model(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.modelExchange.modelIdentifier,
                  instanceName="me")
    m.instantiate(callbacks=cb, loggingOn=False)
    return m, md, logs, cb


def _status(fn, *args) -> int:
    try:
        fn(*args)
    except FMICallException as e:
        return e.status
    return 0


def test_me_calls_follow_the_state_machine(rocket):
    m, md, logs, _cb = _model(rocket)
    try:
        x = (c_double * 7)()
        assert _status(m.enterContinuousTimeMode) == 3  # instantiated
        assert "fmi2EnterContinuousTimeMode: not allowed in state instantiated" in logs[-1]
        m.reset()
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()  # -> eventMode
        assert _status(m.setContinuousStates, x, 7) == 3  # continuousTimeMode only
        m.reset()
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.newDiscreteStates()
        m.enterContinuousTimeMode()
        m.getContinuousStates(x, 7)
        assert x[4] > 0.0  # the liftoff mass
        assert _status(m.getContinuousStates, x, 6) == 3
        assert "nx = 6, this FMU has 7" in logs[-1]
    finally:
        m.freeInstance()


def test_pad_hold_moves_only_the_mass_and_the_stage_schedule_is_timed(rocket):
    m, md, logs, _cb = _model(rocket)
    try:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.setString([next(v.valueReference for v in md.modelVariables if v.name == "preset")], ["jot-at"])
        m.exitInitializationMode()
        info = m.newDiscreteStates()
        m.enterContinuousTimeMode()
        dx = (c_double * 7)()
        m.getDerivatives(dx, 7)
        z = (c_double * 5)()
        m.getEventIndicators(z, 5)
        if z[0] < 0:  # still held on the pad at t = 0
            assert [dx[i] for i in (0, 1, 2, 3, 5, 6)] == [0.0] * 6 and dx[4] < 0.0
        assert info[4] and info[5] > 0.0  # a time event: a thrust knot or the burnout
    finally:
        m.freeInstance()


def test_me_functions_refused_on_a_co_simulation_instance(rocket):
    md = read_model_description(str(rocket))
    logs: list[str] = []
    cb = _capturing_callbacks(logs)
    s = FMU2Slave(guid=md.guid, unzipDirectory=extract(str(rocket)), modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="cs")
    s.instantiate(callbacks=cb)
    try:
        f = s.dll.fmi2SetTime
        f.argtypes, f.restype = [c_void_p, c_double], c_int
        assert f(s.component, 1.0) == 3
        assert "fmi2SetTime: a Model Exchange function; this instance was instantiated as fmi2CoSimulation" in logs[-1]
    finally:
        s.freeInstance()


def test_an_me_fmu_state_restores_time_states_and_mode(rocket):
    m, md, logs, _cb = _model(rocket)
    try:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.newDiscreteStates()
        m.enterContinuousTimeMode()
        m.setTime(0.5)
        x, dx0, dx1 = (c_double * 7)(), (c_double * 7)(), (c_double * 7)()
        m.getContinuousStates(x, 7)
        m.getDerivatives(dx0, 7)
        saved = m.getFMUstate()
        m.setTime(3.0)
        y = (c_double * 7)(*x)
        y[3] = 50.0
        m.setContinuousStates(y, 7)
        m.setFMUstate(saved)
        m.getDerivatives(dx1, 7)  # continuousTimeMode again, at t = 0.5 and the saved states
        assert list(dx1) == list(dx0)
        m.freeFMUstate(saved)
    finally:
        m.freeInstance()
