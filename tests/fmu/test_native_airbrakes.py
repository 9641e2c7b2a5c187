"""The native (compiled C) RocketFMU's air brakes (issue 24): the rocket file's [airbrakes] table
travels in the FMU's rocket data (core.blob version 3) and the input airbrake_level flies it.

A schedule flown by a host through the native FMU gives the library's apogee (1e-9) at the same
step, as the Python RocketFMU does (tests/fmu/test_fmu_airbrakes.py, whose host rules and library
flight are reused); bad levels are refused in one line, a level on a rocket without brakes too;
Model Exchange sees a level at once in its derivatives; state save and restore keep the level.

The rocket is tests/conftest.py's airbrake_irec_file: the irec preset (thesis appendix) with a
made-up flat-plate table (Cd 1.2 open on 0.02 m^2, Hoerner, Fluid-Dynamic Drag, 1965, ch. 3).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from rocketfmu import ConfigError, build_model, load_rocket
from rocketfmu.core import blob
from rocketfmu.flight.airbrakes import AirbrakeSettings, burnout_time_s
from rocketfmu.flight.simulate import Settings, simulate
from rocketfmu.fmu.master import FmuInstance
from rocketfmu.fmu.native.rocket_build import build_native_rocket_fmus

from test_fmu_airbrakes import PARAMS, SCHEDULE, fly_fmu, fly_library, host_rules


@pytest.fixture(scope="module")
def rocket_file(airbrake_irec_file):
    return airbrake_irec_file


@pytest.fixture(scope="module")
def model(rocket_file):
    return build_model(load_rocket(rocket_file))


@pytest.fixture(scope="module")
def native(rocket_file, tmp_path_factory):
    """The native FMUs of the air-brake rocket (linux64: the schedule's numbers do not depend on the
    platform; the win64 binary is tried under wine with the other native FMUs)."""
    made = build_native_rocket_fmus(rocket_file, tmp_path_factory.mktemp("native_brakes"), "BrakeRocket",
                                    ("linux64",))
    assert len(made) == 3 and made[2].name == "BrakeRocketAirbrakeController.fmu"  # [airbrakes]: its controller
    return made[0]


@pytest.fixture(scope="module")
def plain_native(tmp_path_factory):
    """The native FMU of a rocket without [airbrakes] (the irec preset)."""
    from rocketfmu.rocket.config import preset_path

    made = build_native_rocket_fmus(preset_path("irec"), tmp_path_factory.mktemp("native_plain"), "Plain",
                                    ("linux64",))
    assert len(made) == 2  # no [airbrakes]: no controller
    return made[0]


def fly(fmu_path, h_s: float, t_end_s: float, levels):
    """The native FMU (its rocket embedded) flown as test_fmu_airbrakes flies the Python one."""
    return fly_fmu(fmu_path, None, h_s, t_end_s, levels)


def test_the_rocket_data_carries_the_table(model):
    """The block is version 3 with the table's numbers (level and Mach knots, Cd rows, area, override)."""
    raw = blob.encode(model, angle_deg=90.0, heading_deg=0.0, rod_radius_m=None, rod_modulus_pa=0.0, name="x")
    assert int.from_bytes(raw[8:12], "little") == blob.VERSION_AIRBRAKES
    b = model.airbrakes
    tail = np.frombuffer(raw[-(8 + 4 + 1 + 4 + 8 + 8 * len(b.cd)):-(8 + 4 + 1 + 4 + 8)], dtype="<f8")
    assert tuple(tail) == b.cd  # the Cd rows just before the area, override, name and end marker


@pytest.mark.parametrize("h_s", [0.1, 0.05])
def test_native_equals_the_library_with_the_same_level_changes(native, model, h_s):
    apogee, apogee_time, log = fly(native, h_s, 40.0, host_rules(burnout_time_s(model), h_s))
    assert max(lv for _, lv in log) == 1.0 and len({lv for _, lv in log}) > 20  # the brakes did move
    lib_apogee, lib_time = fly_library(model, h_s, log)
    assert apogee == pytest.approx(lib_apogee, rel=1e-9)
    assert apogee_time == pytest.approx(lib_time, abs=1e-9)
    closed, _, _ = fly(native, h_s, 40.0, lambda t, past: 0.0)
    assert apogee < 0.8 * closed  # the brakes acted (the Python FMU's test: 4128.7 m against 6920.6 m)


@pytest.mark.parametrize("h_s, max_rate", [(0.1, None), (0.05, 0.5)])
def test_native_equals_simulate_with_the_schedule(native, model, h_s, max_rate):
    """The in-process schedule (simulate(..., airbrakes=...)) and the native FMU with a host applying
    the same rules: the same apogee (1e-9) and apogee time."""
    apogee, apogee_time, _ = fly(native, h_s, 40.0, host_rules(burnout_time_s(model), h_s, max_rate))
    r = simulate(model, Settings(), airbrakes=AirbrakeSettings(SCHEDULE, 1.0 / h_s, max_rate, True))
    assert apogee == pytest.approx(r.summary.apogee_m, rel=1e-9)
    assert apogee_time == pytest.approx(r.summary.apogee_time_s, abs=1e-9)


def close_refused(f) -> None:
    """Close an instance a refused call left in the error state (fmi2Terminate then fails; close
    frees it all the same)."""
    try:
        f.close()
    except FMICallException:
        pass


@pytest.mark.parametrize("level", [1.5, -0.1, math.nan, math.inf])
def test_level_outside_0_1_refused(native, level):
    """Refused at fmi2SetReal (fmi2Error) with one line naming the value, as the native FMU's other
    inputs are (the Python RocketFMU refuses at the step; FMI 2.0 allows no setReal after a step's
    fmi2Discard, so either ends the run)."""
    f = FmuInstance(native, "bad")
    try:
        f.initialize(0.0, dict(PARAMS))
        with pytest.raises(FMICallException):
            f.fmu.setReal([f.vr("airbrake_level")], [level])
        assert any("airbrake_level = " in m and "must be between 0 (closed) and 1 (open)" in m for m in f.logs), f.logs
    finally:
        close_refused(f)


@pytest.mark.parametrize("when", ["after initialization", "before"])
def test_level_without_airbrakes_refused(plain_native, when):
    """A rocket without [airbrakes]: a level > 0 would be silently ignored, so it is refused (set
    after initialization: at once; before: at the first step, fmi2Discard); 0 flies."""
    f = FmuInstance(plain_native, "plain")
    try:
        if when == "before":
            f.fmu.setupExperiment(startTime=0.0)
            f.fmu.setReal([f.vr("airbrake_level")], [0.5])
            f.fmu.enterInitializationMode()
            f.fmu.exitInitializationMode()
            with pytest.raises(FMICallException):
                f.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.0)
        else:
            f.initialize(0.0, dict(PARAMS))
            with pytest.raises(FMICallException):
                f.fmu.setReal([f.vr("airbrake_level")], [0.5])
        assert any("airbrake_level = 0.5 refused: rocket" in m and "has no [airbrakes] table" in m for m in f.logs)
    finally:
        close_refused(f)
    f = FmuInstance(plain_native, "plain0")
    try:
        f.initialize(0.0, dict(PARAMS))
        f.fmu.setReal([f.vr("airbrake_level")], [0.0])
        f.fmu.doStep(currentCommunicationPoint=0.0, communicationStepSize=1.0)
        assert f.fmu.getReal([f.vr("altitude")])[0] > 10.0
    finally:
        f.close()


def test_state_save_restore_keeps_the_level(native):
    f = FmuInstance(native, "state")
    try:
        f.initialize(0.0, dict(PARAMS))
        vr, alt = f.vr("airbrake_level"), [f.vr("altitude")]
        for n in range(60):
            f.fmu.setReal([vr], [1.0 if n >= 40 else 0.0])
            f.fmu.doStep(currentCommunicationPoint=n * 0.1, communicationStepSize=0.1)
        state = f.fmu.getFMUstate()
        f.fmu.doStep(currentCommunicationPoint=6.0, communicationStepSize=1.0)
        braked = f.fmu.getReal(alt)[0]
        f.fmu.setFMUstate(state)
        assert f.fmu.getReal([vr])[0] == 1.0
        f.fmu.setReal([vr], [0.0])
        f.fmu.doStep(currentCommunicationPoint=6.0, communicationStepSize=1.0)
        closed = f.fmu.getReal(alt)[0]
        f.fmu.setFMUstate(state)
        f.fmu.doStep(currentCommunicationPoint=6.0, communicationStepSize=1.0)
        assert f.fmu.getReal(alt)[0] == braked and closed > braked + 1.0
        f.fmu.freeFMUstate(state)
    finally:
        f.close()


def test_declared(native):
    md = read_model_description(str(native))
    v = {x.name: x for x in md.modelVariables}
    a = v["airbrake_level"]
    assert (a.causality, a.variability, a.type, a.unit, float(a.start)) == ("input", "continuous", "Real", "1", 0.0)
    assert a.valueReference == max(x.valueReference for x in md.modelVariables)  # older references stay put
    assert "air brakes at the input airbrake_level" in md.description


@pytest.mark.parametrize("level", [0.0, 1.0])
def test_model_exchange_flies_the_level(native, model, level):
    """Model Exchange (fmpy's CVode, rtol 1e-8) with the level held from the start: the library's
    flight with Inputs(airbrake_level=level) (rk45 at 1e-9) to 1e-6 of the apogee (the native ME
    tests' bound is 1e-4, tests/fmu/test_native_me.py); open and closed differ by far more."""
    from fmpy import extract, simulate_fmu
    from fmpy.fmi2 import FMU2Model

    from rocketfmu import FlightStepper
    from rocketfmu.core.stepper import Inputs

    md = read_model_description(str(native))
    vr = {x.name: x.valueReference for x in md.modelVariables}
    inst = FMU2Model(guid=md.guid, unzipDirectory=extract(str(native)),
                     modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    inst.instantiate()
    try:
        simulate_fmu(str(native), model_description=md, fmu_instance=inst, fmi_type="ModelExchange", solver="CVode",
                     relative_tolerance=1e-8, output_interval=0.05, stop_time=40.0, output=["altitude"],
                     start_values={"airbrake_level": level})
        apogee = inst.getReal([vr["apogee"]])[0]
    finally:
        inst.freeInstance()
    st = FlightStepper(model, "pp", "rk45", None, rtol=1e-9, atol=1e-9)
    s, _ = st.start()
    s, _ = st.advance(s, 40.0, Inputs(airbrake_level=level))
    assert apogee == pytest.approx(s.max_altitude_m, rel=1e-6)
    closed = 6920.6  # the closed-brake apogee (the Python FMU's test above)
    assert (apogee > closed - 1.0) if level == 0.0 else (apogee < 0.7 * closed)


# ---------------------------------------------------------------------------------------------
# coupled: the native rocket with the Controller FMU

@pytest.fixture(scope="module")
def target_file(rocket_file, tmp_path_factory):
    """The air-brake rocket flying the built-in controller (target 5500 m, between its fully open
    3732.6 m and closed 6920.6 m) with parachutes (made up: a drogue at apogee + 1 s, a main at 300 m)."""
    import shutil

    d = tmp_path_factory.mktemp("native_target")
    shutil.copy(rocket_file.parent / "brakes.csv", d / "brakes.csv")
    text = rocket_file.read_text().replace("schedule = [[0.0, 1.0]]\n", "max_rate_per_s = 2.0\ntarget_apogee_m = 5500.0\n")
    text += ("\n[recovery]\ndrogue_cd_area_m2 = 0.5\ndrogue_delay_s = 1.0\nmain_cd_area_m2 = 5.0\n"
             "main_altitude_m = 300.0\nmain_delay_s = 0.5\n")
    (d / "target.toml").write_text(text)
    return d / "target.toml"


@pytest.fixture(scope="module")
def native_target(target_file, tmp_path_factory):
    return build_native_rocket_fmus(target_file, tmp_path_factory.mktemp("native_target_fmus"), "TargetRocket",
                                    ("linux64",))


def test_native_rocket_with_the_controller_fmu_flies_the_python_fmus_flight(fmus, native_target, target_file):
    """Rocket + Recovery + Controller in our master: the native rocket and recovery with the
    Python AirbrakeController.fmu fly the Python FMUs' coupled flight: the apogee to 1e-9, the
    landing time to 1e-9, the level series the same (the native controller:
    tests/fmu/test_native_controller.py)."""
    from rocketfmu.fmu.master import controller_fmu_path, recovery_from_config, run_coupled

    ctl = controller_fmu_path(fmus[0].parent)
    rec = recovery_from_config(load_rocket(target_file))
    params = {"frame": 2, "method": 2, "dt": 0.01}
    nat = run_coupled(*native_target[:2], dict(params), rec, step_s=0.01, controller_fmu=ctl,
                      controller_params={"rocket_file": str(target_file)})
    py = run_coupled(fmus[0], fmus[1], {"rocket_file": str(target_file), **params}, rec, step_s=0.01,
                     controller_fmu=ctl)
    assert nat.summary.apogee_m == pytest.approx(py.summary.apogee_m, rel=1e-9)
    assert nat.summary.landing_time_s == pytest.approx(py.summary.landing_time_s, rel=1e-9)
    assert np.allclose(nat.airbrake_level, py.airbrake_level, rtol=0, atol=1e-9)
    assert abs(nat.summary.apogee_m - 5500.0) < 0.01 * 5500.0 and nat.airbrake_level.max() > 0.1


def test_native_rocket_with_brakes_refused_without_a_controller(native_target):
    """The native FMU of an air-brake rocket flies its embedded table: our master without a
    Controller FMU would fly it closed, so it refuses, naming the FMU and the rocket."""
    from rocketfmu.flight.recovery import RecoverySettings
    from rocketfmu.fmu.master import packed_airbrakes, run_coupled

    assert packed_airbrakes(native_target[0]) == "TargetRocket"
    with pytest.raises(ConfigError, match=r"TargetRocket\.fmu: its rocket 'TargetRocket' has \[airbrakes\]"):
        run_coupled(*native_target[:2], {}, RecoverySettings())


def test_cosim_native_airbrakes(fmus, target_file, tmp_path, capsys):
    """rocketfmu cosim --native --airbrakes: the native rocket, recovery and controller, or with
    --controller-fmu the Python one: the same apogee as cosim --airbrakes with the Python FMUs."""
    import json

    from rocketfmu.cli import main
    from rocketfmu.fmu.master import controller_fmu_path

    ctl = controller_fmu_path(fmus[0].parent)
    assert main(["cosim", "--rocket", str(target_file), "--airbrakes", "--native", "--fmu-dir", str(tmp_path),
                 "--controller-fmu", str(ctl), "--json"]) == 0
    nat = json.loads(capsys.readouterr().out)
    assert main(["cosim", "--rocket", str(target_file), "--airbrakes", "--native", "--fmu-dir", str(tmp_path),
                 "--json"]) == 0
    all_native = json.loads(capsys.readouterr().out)
    assert main(["cosim", "--rocket", str(target_file), "--airbrakes", "--fmu-dir", str(fmus[0].parent),
                 "--json"]) == 0
    py = json.loads(capsys.readouterr().out)
    assert nat["fmu"] == "native" and py["fmu"] == "python"
    assert nat["apogee_m"] == pytest.approx(py["apogee_m"], rel=1e-9)
    assert nat["airbrakes"]["max_level"] == pytest.approx(py["airbrakes"]["max_level"], abs=1e-9)
    assert all_native["apogee_m"] == pytest.approx(py["apogee_m"], rel=1e-9)
    assert all_native["airbrakes"]["max_level"] == pytest.approx(py["airbrakes"]["max_level"], abs=1e-9)


def test_model_exchange_refuses_a_level_on_a_rocket_without_brakes(plain_native):
    """A level > 0 set before initialization on a rocket without [airbrakes]: Model Exchange refuses
    it when it starts, as Co-Simulation's first step does (it was flown closed, silently)."""
    from fmpy import extract
    from fmpy.fmi2 import FMU2Model

    from rocketfmu.fmu.master import _capturing_callbacks

    md = read_model_description(str(plain_native))
    vr = {x.name: x.valueReference for x in md.modelVariables}
    logs: list[str] = []
    cb = _capturing_callbacks(logs)
    inst = FMU2Model(guid=md.guid, unzipDirectory=extract(str(plain_native)),
                     modelIdentifier=md.modelExchange.modelIdentifier, instanceName="me")
    inst.instantiate(callbacks=cb, loggingOn=True)
    try:
        inst.setupExperiment(startTime=0.0)
        inst.enterInitializationMode()
        inst.setReal([vr["airbrake_level"]], [0.7])
        with pytest.raises(FMICallException):
            inst.exitInitializationMode()
        assert any("airbrake_level = 0.7 refused: rocket" in m for m in logs), logs
    finally:
        inst.freeInstance()
