"""The native FMUs' Model Exchange interface (issue 25): fmpy's CVode against the library, the
coupled ME flight against the CS one, the checks and the ME state machine.

Reference values: rocketfmu.flight.simulate.simulate with Settings(frame, method="rk45",
dt_s=None, rtol=1e-9, atol=1e-9) (the library's own adaptive flight, converged well below the
tolerances here), every preset with its attitude where it has one (ndrt-2020, bella-lui-2020), in
a 3 m/s wind towards the east (ME_WIND); the coupled CS flight: rocketfmu.fmu.master.run_coupled
of the native CS pair at 0.01 s.  Tolerances are the issue's: 1e-4 relative for apogee, landing
time and landing place (relative to max(1 m, the landing distance) for the place: a vertical
flight lands at ~0 m), 1 ms for the apogee and rail-exit times, 0.1 % for the coupled landing.

Why the wind: ndrt-2020 launches vertically; in still air its axis stays vertical and, past
apogee, it falls tail first: an unstable equilibrium of the weathercocking axis, which flips when
the rounding's perturbation has grown enough, so where it lands is no property of the equations
(measured, the library's own landing place moves 13.3 -> 13.2 -> 13.3 m in xy and 19.9 -> 14.6 ->
-13.3 m in pp between rtol 1e-8, 1e-9 and 1e-11).  A light wind tilts the axis and the flip is the
wind's: the library's landing then agrees to 1e-4 m over the same rtols, and every preset's flight
is well posed.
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
from rocketfmu.fmu.slaves import RocketModel, RocketParameters
from rocketfmu.fmu.master import _capturing_callbacks, recovery_from_config, run_coupled
from rocketfmu.fmu.me_master import run_coupled_me
from rocketfmu.rocket import build_model, load_preset, preset_names

BIN = os.path.dirname(sys.executable)
REL = 1e-4
T_EVENT = 1e-3  # s
#: The accuracy flights' wind (m/s towards the east): see the module's docstring.
ME_WIND = 3.0
N_STATES = 13  # description.ROCKET_STATES: the point mass' 7, the axis' 3 and its angular velocity's 3


@pytest.fixture(scope="module")
def rocket(native_fmus):
    return native_fmus[0]


def library(preset: str, frame: str, wind_east: float = ME_WIND):
    r = simulate(build_model(load_preset(preset)), Settings(frame=frame, method="rk45", dt_s=None, rtol=1e-9,
                                                            atol=1e-9), wind_east_m_s=wind_east)
    s = r.summary
    assert s.landed
    return {"apogee": s.apogee_m, "apogee_time": s.apogee_time_s, "landing_time": s.landing_time_s,
            "x": s.landing_distance_m, "east": s.landing_east_m, "north": s.landing_north_m,
            "rail_exit": s.rail_exit_time_s}


def assert_me_summary(got: dict, want: dict):
    """The issue's bounds (the module's docstring) on an ME flight's summary."""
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
    # 13 states in their order (the state vector's), whatever the embedded rockets: description.ROCKET_STATES
    states = [u.variable.derivative.name for u in md.derivatives]
    assert states == [f"state_{i}" for i in range(1, N_STATES + 1)]
    assert [u.variable.name for u in md.derivatives] == [f"der_state_{i}" for i in range(1, N_STATES + 1)]
    assert md.numberOfContinuousStates == N_STATES
    units = {v.name: v.unit for v in md.modelVariables}
    assert [units[f"state_{i}"] for i in range(8, 14)] == [None, None, None, "rad/s", "rad/s", "rad/s"]
    assert [units[f"der_state_{i}"] for i in range(8, 14)] == ["1/s"] * 3 + ["rad/s2"] * 3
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
    """Measured: within 3e-5 of the bounds' scales (ndrt-2020's landing place in pp), most 1e-6."""
    want = library(preset, "xy" if frame == 1 else "pp")
    got = me_flight(rocket, {"preset": preset, "frame": frame, "wind_east": ME_WIND})
    assert_me_summary(got, want)


# ---------------------------------------------------------------------------------------------
# the axis' outputs in Model Exchange

AXIS = ("angle_of_attack", "pitch", "yaw")
#: deg: CVode's states at rtol 1e-8 against the library's at 1e-9, through the weathercocking
#: oscillation off the rail and the axis' turn after apogee (measured: 3e-3 deg at most, the yaw of
#: bella-lui-2020's nearly vertical axis just off the rail; the point mass 5e-4 deg).
AXIS_TOL_DEG = 0.01
AXIS_CASES = [("ndrt-2020", 1), ("ndrt-2020", 2), ("bella-lui-2020", 1), ("bella-lui-2020", 2), ("irec", 1),
              ("enterprise", 2)]


def me_axis_rows(fmu, preset: str, frame: int, stop=60.0) -> list:
    """(t, angle of attack, pitch, yaw) of fmpy's ModelExchange with CVode at rtol 1e-8 every 0.05 s
    in ME_WIND, to the landing (an FMI 2.0 or 3.0 FMU)."""
    r = simulate_fmu(str(fmu), fmi_type="ModelExchange", solver="CVode", relative_tolerance=1e-8, output_interval=0.05,
                     stop_time=stop, start_values={"preset": preset, "frame": frame, "wind_east": ME_WIND},
                     output=list(AXIS) + ["landed"])
    return [(row["time"],) + tuple(row[a] for a in AXIS) for row in r[1:] if not row["landed"]]


def assert_axis_matches_the_library(rows: list, preset: str, frame: int):
    """The rows against rocketfmu.fmu.slaves.RocketModel (rk45, rtol 1e-9, steps of at most 0.01 s)
    stepped to the same times in the same wind, within AXIS_TOL_DEG (yaw on the circle)."""
    m = RocketModel(RocketParameters(preset=preset, frame=frame, method=3, dt=0.01, rtol=1e-9))
    bad, n, top = [], 0, 0.0
    for t, *got in rows:
        m.do_step(t, 0.0, 0.0, ME_WIND, 0.0)
        o = m.outputs()
        if o.landed:
            break
        n += 1
        top = max(top, o.angle_of_attack)
        for name, g in zip(AXIS, got):
            w = getattr(o, name)
            gap = abs((g - w + 180.0) % 360.0 - 180.0) if name == "yaw" else abs(g - w)
            if gap > AXIS_TOL_DEG:
                bad.append((name, t, g, w))
    assert not bad, bad[:5]
    assert n > 100 and top > 1.0, (n, top)  # a flight, in a wind that the axis meets at an angle


@pytest.mark.parametrize("preset,frame", AXIS_CASES)
def test_axis_outputs_in_cvode_match_the_library(rocket, preset, frame):
    assert_axis_matches_the_library(me_axis_rows(rocket, preset, frame), preset, frame)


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
        x = (c_double * N_STATES)()
        assert _status(m.enterContinuousTimeMode) == 3  # instantiated
        assert "fmi2EnterContinuousTimeMode: not allowed in state instantiated" in logs[-1]
        m.reset()
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()  # -> eventMode
        assert _status(m.setContinuousStates, x, N_STATES) == 3  # continuousTimeMode only
        m.reset()
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.exitInitializationMode()
        m.newDiscreteStates()
        m.enterContinuousTimeMode()
        m.getContinuousStates(x, N_STATES)
        assert x[4] > 0.0  # the liftoff mass
        assert list(x[7:]) == [0.0] * 6  # enterprise, the default preset: the point mass holds the axis' 6 at 0
        assert _status(m.getContinuousStates, x, 7) == 3
        assert "nx = 7, this FMU has 13" in logs[-1]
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
        dx = (c_double * N_STATES)()
        m.getDerivatives(dx, N_STATES)
        z = (c_double * 5)()
        m.getEventIndicators(z, 5)
        if z[0] < 0:  # still held on the pad at t = 0
            assert [dx[i] for i in range(N_STATES) if i != 4] == [0.0] * (N_STATES - 1) and dx[4] < 0.0
        assert info[4] and info[5] > 0.0  # a time event: a thrust knot or the burnout
    finally:
        m.freeInstance()


def test_attitude_states_start_along_the_rail_and_a_zero_axis_is_refused(rocket):
    """ndrt-2020 (attitude): states 8-10 start as the rail's axis (cos, sin of the launch angle in
    the launch plane), 11-13 at rest, all held (derivative 0) on the pad; in free flight, 4 s later
    in a wind, the axis turns (nonzero derivatives).  A zero axis is refused, naming it."""
    m, md, logs, _cb = _model(rocket)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    try:
        m.setupExperiment(startTime=0.0)
        m.enterInitializationMode()
        m.setString([vr["preset"]], ["ndrt-2020"])
        m.setReal([vr["launch_angle"]], [80.0])
        m.setReal([vr["wind_east"]], [ME_WIND])
        m.exitInitializationMode()
        m.newDiscreteStates()
        m.enterContinuousTimeMode()
        x, dx = (c_double * N_STATES)(), (c_double * N_STATES)()
        m.getContinuousStates(x, N_STATES)
        m.getDerivatives(dx, N_STATES)
        a = math.radians(80.0)
        assert list(x[7:]) == [math.cos(a), math.sin(a), 0.0, 0.0, 0.0, 0.0]
        assert list(dx[7:]) == [0.0] * 6
        bad = (c_double * N_STATES)(*x)
        bad[7] = bad[8] = bad[9] = 0.0
        assert _status(m.setContinuousStates, bad, N_STATES) == 3
        assert "the axis x[7..9] = (0, 0, 0) refused" in logs[-1], logs[-1]
    finally:
        m.freeInstance()
    # in flight (fmpy's CVode to 4 s, then the instance's own derivative): the axis turns
    inst = FMU2Model(guid=md.guid, unzipDirectory=extract(str(rocket)),
                     modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    inst.instantiate()
    try:
        simulate_fmu(str(rocket), model_description=md, fmu_instance=inst, fmi_type="ModelExchange", solver="CVode",
                     relative_tolerance=1e-8, stop_time=4.0, start_values={"preset": "ndrt-2020", "launch_angle": 80.0,
                                                                           "wind_east": ME_WIND},
                     terminate=False, output=["altitude"])
        d = inst.getReal([vr[f"der_state_{i}"] for i in range(8, 14)])
        n = inst.getReal([vr[f"state_{i}"] for i in range(8, 11)])
        assert max(map(abs, d)) > 1e-3 and abs(math.hypot(*n) - 1.0) < 1e-4, (d, n)
    finally:
        inst.freeInstance()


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
        x, dx0, dx1 = (c_double * N_STATES)(), (c_double * N_STATES)(), (c_double * N_STATES)()
        m.getContinuousStates(x, N_STATES)
        m.getDerivatives(dx0, N_STATES)
        saved = m.getFMUstate()
        m.setTime(3.0)
        y = (c_double * N_STATES)(*x)
        y[3] = 50.0
        m.setContinuousStates(y, N_STATES)
        m.setFMUstate(saved)
        m.getDerivatives(dx1, N_STATES)  # continuousTimeMode again, at t = 0.5 and the saved states
        assert list(dx1) == list(dx0)
        m.freeFMUstate(saved)
    finally:
        m.freeInstance()
