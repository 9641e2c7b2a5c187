"""The Controller FMU (AirbrakeController.fmu, issue 24): the built-in air-brake controller as an FMU,
coupled with RocketFMU and Recovery.fmu in our master (run_coupled(..., controller_fmu=...), `rocketfmu
cosim --airbrakes`) and in fmu-manipulation-toolbox's container.

The rocket is the irec preset (thesis appendix, 5772 N for 3.95 s) with the made-up flat-plate table of
tests/conftest.py (Cd 1.2 open on 0.02 m^2; a flat plate's Cd is about 1.2, Hoerner, Fluid-Dynamic Drag,
1965, ch. 3): the session's airbrake_irec_file (schedule [[0, 1]]: open from burnout, no [recovery]) and,
made here beside it, a rate-limited schedule, the built-in controller's target (5500 m, between fully open
and closed: 3732.6 and 6920.6 m, docs/airbrakes.md) with exact and noisy readings, each with parachutes.

What matches what exactly.  The in-process flight (simulate(..., recovery=, airbrakes=)) ends a step on
every sampling instant (k / 10 s) and samples there; the coupled flight's controller samples at the
communication points, which are those instants when the communication step divides the sampling period.
The level then changes at the same instants, and the rocket's steps are the same when (1) rk4 with
dt = the communication step = 0.01 s (the fixed grid is the same) or (2) rk45 with the communication step
= the sampling period, 0.1 s (both end their steps on the same instants): the apogee is then the library's
to rounding (measured: within 6e-15 relative, the apogee time within 1.4e-12 s; asserted 1e-9).  At
rk45 and 0.01 s the FMU's steps end every 0.01 s, a different step sequence at rtol 1e-6 (measured
1.3e-6 on the schedule, 1.7e-10 with the target: the feedback works the difference off).  The landing
differs (measured 0.014-0.019 s of 213-260 s at a 0.01 s step, 0.02-0.18 s at 0.1 s): the in-process
recovery opens each parachute at its exact time, the coupled one at the next communication point, and
the in-process brakes retract at the apogee event, the coupled ones at the next communication
point (after apogee: the apogee is not changed).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys

import pytest
from fmpy import read_model_description

from rocketfmu import build_model, load_rocket
from rocketfmu.cli import main
from rocketfmu.core.errors import ConfigError
from rocketfmu.flight.airbrakes import airbrake_settings, burnout_time_s
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import DEFAULT_MAX_STEP_S, DEFAULT_RTOL, Settings, simulate
from rocketfmu.fmu.master import FmuInstance, build_rocket_fmu, controller_fmu_path, recovery_from_config, run_coupled

#: The parachutes of the rockets made here (made up: a drogue at apogee + 1 s, a main at 300 m).
RECOVERY = ("\n[recovery]\ndrogue_cd_area_m2 = 0.5\ndrogue_delay_s = 1.0\nmain_cd_area_m2 = 5.0\n"
            "main_altitude_m = 300.0\nmain_delay_s = 0.5\n")
#: The [airbrakes] controllers of the rockets made here, by name ("open": the session fixture as it is).
CONTROLLERS = {
    "schedule": "max_rate_per_s = 2.0\nschedule = [[0.0, 0.0], [5.0, 1.0], [9.0, 0.3], [14.0, 0.8]]\n",
    "target": "max_rate_per_s = 2.0\ntarget_apogee_m = 5500.0\n",
    "noisy": "max_rate_per_s = 2.0\ntarget_apogee_m = 5500.0\nsensor_noise_m = 0.3\nsensor_delay_s = 0.2\nseed = 7\n",
}
#: The rocket FMU's integrators of the two cases that match the in-process flight step for step (above).
CASES = {"rk4-0.01": ({"frame": 2, "method": 2, "dt": 0.01}, Settings(frame="pp", method="rk4", dt_s=0.01), 0.01),
         "rk45-0.1": ({"frame": 2, "method": 3, "dt": DEFAULT_MAX_STEP_S, "rtol": DEFAULT_RTOL}, Settings(frame="pp"),
                      0.1)}

pytestmark = pytest.mark.filterwarnings("ignore::rocketfmu.core.errors.DataWarning")  # the table ends at Mach 2


@pytest.fixture(scope="module")
def rockets(airbrake_irec_file, tmp_path_factory):
    """name -> rocket file: "open" the session fixture, the others made beside a copy of its table."""
    folder = tmp_path_factory.mktemp("controller_rockets")
    shutil.copy(airbrake_irec_file.parent / "brakes.csv", folder / "brakes.csv")
    text = airbrake_irec_file.read_text().replace("schedule = [[0.0, 1.0]]\n", "")
    out = {"open": airbrake_irec_file}
    for name, table in CONTROLLERS.items():
        (folder / f"{name}.toml").write_text(text + table + RECOVERY)
        out[name] = folder / f"{name}.toml"
    return out


@pytest.fixture(scope="module")
def controller_fmu(fmus):
    """AirbrakeController.fmu, built by build_fmus beside the session's RocketFMU.fmu and Recovery.fmu."""
    path = controller_fmu_path(fmus[0].parent)
    assert path.is_file()
    return path


def coupled(fmus, controller, rocket_file, case="rk4-0.01", scheme="gauss-seidel", **kw):
    params, _, step = CASES[case]
    cfg = load_rocket(rocket_file)
    return run_coupled(fmus[0], fmus[1], {"rocket_file": str(rocket_file), **params}, recovery_from_config(cfg),
                       step_s=step, scheme=scheme, controller_fmu=controller, **kw)


def in_process(rocket_file, case="rk4-0.01"):
    cfg = load_rocket(rocket_file)
    rec = RecoverySettings(**cfg.recovery.__dict__) if cfg.recovery is not None else None
    return simulate(build_model(cfg), CASES[case][1], recovery=rec, airbrakes=airbrake_settings(cfg))


# (a) our master against the in-process flight

@pytest.mark.parametrize("case", list(CASES))
@pytest.mark.parametrize("name", ["open", "schedule", "target", "noisy"])
def test_master_equals_the_in_process_flight(fmus, controller_fmu, rockets, name, case):
    """Apogee, its time and the largest level within 1e-9 (relative; s): the same level changes at the
    same instants on the same rocket steps (the module docstring); with noise the same seed gives the
    same readings (one per sampling instant in both)."""
    c = coupled(fmus, controller_fmu, rockets[name], case)
    r = in_process(rockets[name], case)
    assert c.summary.apogee_m == pytest.approx(r.summary.apogee_m, rel=1e-9)
    assert c.summary.apogee_time_s == pytest.approx(r.summary.apogee_time_s, abs=1e-9)
    assert c.airbrake_level.max() == pytest.approx(r.airbrake_level.max(), rel=1e-9, abs=1e-12)
    assert 0.0 < c.airbrake_level.max() <= 1.0  # the brakes opened
    target = load_rocket(rockets[name]).airbrakes.target_apogee_m
    assert c.controller["mode"] == (2 if target else 1)
    assert c.controller["target"] == (target if target else -1.0)
    if target:  # the controller met its target (measured: -0.05 m exact; -6.3 m, -0.11 %, with 0.3 m of noise:
        assert abs(c.summary.apogee_m - target) < 15.0  # noise biases it low, docs/airbrakes.md)
    # the landing: the parachutes and the retraction at communication points (module docstring; measured
    # 0.014-0.019 s at a 0.01 s step, 0.02-0.18 s at 0.1 s): within three communication steps
    assert c.summary.landing_time_s == pytest.approx(r.summary.landing_time_s, abs=3 * CASES[case][2])


def test_rk45_at_a_finer_step_differs_by_its_tolerance(fmus, controller_fmu, rockets):
    """rk45 at a 0.01 s communication step: the FMU's steps end every 0.01 s, the in-process ones at
    the samples (0.1 s) and at most 0.05 s apart, so the two differ by the integrator's tolerance
    (rtol 1e-6; measured 1.3e-6 relative on the schedule), not by rounding."""
    params, _, _ = CASES["rk45-0.1"]
    cfg = load_rocket(rockets["schedule"])
    c = run_coupled(fmus[0], fmus[1], {"rocket_file": str(rockets["schedule"]), **params}, recovery_from_config(cfg),
                    step_s=0.01, controller_fmu=controller_fmu)
    r = in_process(rockets["schedule"], "rk45-0.1")
    rel = abs(c.summary.apogee_m / r.summary.apogee_m - 1.0)
    assert 1e-9 < rel < 1e-5


def test_level_series_is_the_level_flown(fmus, controller_fmu, rockets):
    """CoupledResult.airbrake_level: 0 before burnout, changes only on sampling instants (every 10th
    point at 0.01 s), at most max_rate / rate = 0.2 a sample, 0 after apogee."""
    c = coupled(fmus, controller_fmu, rockets["schedule"])
    lv, t = c.airbrake_level, c.t
    assert len(lv) == len(t) and lv[0] == 0.0
    burnout = burnout_time_s(build_model(load_rocket(rockets["schedule"])))
    assert lv[t <= burnout + 1e-9].max() == 0.0
    for i in range(1, len(lv)):
        if lv[i] != lv[i - 1]:
            # the level flown from point i - 1 on was decided there: a sampling instant (or apogee's retraction)
            k = round(t[i - 1] * 10)
            assert abs(t[i - 1] - k / 10) < 1e-9 or lv[i] == 0.0, (t[i - 1], lv[i - 1], lv[i])
            assert abs(lv[i] - lv[i - 1]) <= 0.2 + 1e-12 or lv[i] == 0.0
    assert lv[t > c.summary.apogee_time_s + 0.011].max() == 0.0


# (b) the toolbox's container against our master

BIN = os.path.dirname(sys.executable)


@pytest.fixture
def toolbox():
    pytest.importorskip("fmu_manipulation_toolbox")

#: The container of the three FMUs: Recovery and the Controller before the rocket, so that its
#: sequential mode (each FMU on the outputs just computed by the ones before) is our Gauss-Seidel order.
CONTAINER = """rule;from_fmu;from_port;to_fmu;to_port
FMU;Recovery.fmu;;;
FMU;AirbrakeController.fmu;;;
FMU;RocketFMU.fmu;;;
LINK;RocketFMU.fmu;altitude;Recovery.fmu;altitude
LINK;RocketFMU.fmu;vy;Recovery.fmu;vertical_velocity
LINK;Recovery.fmu;cd_area;RocketFMU.fmu;chute_cd_area
LINK;RocketFMU.fmu;altitude;AirbrakeController.fmu;altitude
LINK;RocketFMU.fmu;vy;AirbrakeController.fmu;vertical_velocity
LINK;AirbrakeController.fmu;airbrake_level;RocketFMU.fmu;airbrake_level
OUTPUT;RocketFMU.fmu;landing_time;;landing_time
OUTPUT;RocketFMU.fmu;apogee;;apogee
OUTPUT;AirbrakeController.fmu;airbrake_level;;airbrake_level
START;RocketFMU.fmu;rocket_file;{rocket};
START;RocketFMU.fmu;method;2;
START;RocketFMU.fmu;dt;0.01;
START;AirbrakeController.fmu;rocket_file;{rocket};
START;Recovery.fmu;drogue_cd_area;0.5;
START;Recovery.fmu;drogue_delay;1.0;
START;Recovery.fmu;main_cd_area;5.0;
START;Recovery.fmu;main_altitude;300.0;
START;Recovery.fmu;main_delay;0.5;
"""

RUN = """
import json, sys
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=300, output_interval=0.01, output=["landing_time", "apogee", "airbrake_level"])
print(json.dumps({"landing_time": float(r["landing_time"][-1]), "apogee": float(r["apogee"][-1]),
                  "max_level": float(r["airbrake_level"].max())}))
"""


@pytest.mark.parametrize("name", ["schedule", "noisy"])
@pytest.mark.parametrize("mode, scheme", [(["-sequential"], "gauss-seidel"), ([], "jacobi")])
def test_container_agrees_with_our_master(toolbox, fmus, controller_fmu, rockets, tmp_path, name, mode, scheme):
    """The container of RocketFMU, Recovery and AirbrakeController (a C host loading the three itself),
    run by fmpy in a fresh process, sequential (Gauss-Seidel) or parallel (Jacobi, its default), against
    run_coupled with the same scheme: apogee, landing time and the largest level within 1e-6 relative
    (measured: equal to the last bit in both schemes)."""
    for f in (*fmus, controller_fmu):
        shutil.copy(f, tmp_path)
    (tmp_path / "three.csv").write_text(CONTAINER.format(rocket=rockets[name]))
    r = subprocess.run([os.path.join(BIN, "fmucontainer"), "-container", "three.csv:0.01", "-fmu-directory",
                        str(tmp_path), *mode], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert (tmp_path / "three.fmu").is_file(), r.stdout + r.stderr
    p = subprocess.run([sys.executable, "-c", RUN, str(tmp_path / "three.fmu")], capture_output=True, text=True,
                       timeout=600)
    assert p.returncode == 0, p.stderr[-3000:]
    box = json.loads(p.stdout.strip().splitlines()[-1])
    ours = coupled(fmus, controller_fmu, rockets[name], scheme=scheme)
    assert box["apogee"] == pytest.approx(ours.summary.apogee_m, rel=1e-6)
    assert box["landing_time"] == pytest.approx(ours.summary.landing_time_s, rel=1e-6)
    assert box["max_level"] == pytest.approx(float(ours.airbrake_level.max()), rel=1e-6)
    assert 0.0 < box["max_level"] <= 1.0


def test_schemes_differ(fmus, controller_fmu, rockets):
    """Jacobi flies each level one communication step late: a different flight (so the comparison above
    tells the schemes apart; measured: apogee 0.6 mm lower, landing 0.028 s earlier on "target")."""
    gs = coupled(fmus, controller_fmu, rockets["target"])
    jc = coupled(fmus, controller_fmu, rockets["target"], scheme="jacobi")
    assert gs.summary.landing_time_s != pytest.approx(jc.summary.landing_time_s, rel=1e-6)


# (c) the Controller FMU alone, driven by fmpy

def coast_inputs(t: float, burnout_s: float):
    """A synthetic flight: a climb at 100 m/s^2 to burnout, then a drag-free vertical coast (g = 9.81
    m/s^2) from 395 m/s; (altitude m, vertical velocity m/s)."""
    if t <= burnout_s:
        return 50.0 * t * t, 100.0 * t
    s = t - burnout_s
    h0, v0 = 50.0 * burnout_s ** 2, 100.0 * burnout_s
    return h0 + v0 * s - 4.905 * s * s, v0 - 9.81 * s


def drive(controller_fmu, params, h_s=0.02, t_end_s=50.0, restore_at=None):
    """The FMU stepped at h_s with the coast's inputs; [(t, level, predicted_apogee, retracted)] after
    each step.  restore_at: save the FMU state (serialized) there, fly on, restore and fly on again."""
    f = FmuInstance(controller_fmu, "alone")
    try:
        f.initialize(0.0, params)
        vin = [f.vr("altitude"), f.vr("vertical_velocity")]
        vout = [f.vr("airbrake_level"), f.vr("predicted_apogee")]
        vret = [f.vr("retracted")]
        out, n, saved = [], 0, None
        while n * h_s < t_end_s - 1e-9:
            t = n * h_s
            if restore_at is not None and saved is None and t >= restore_at - 1e-9:
                saved = (f.fmu.serializeFMUstate(f.fmu.getFMUstate()), n, len(out))
            f.fmu.setReal(vin, list(coast_inputs(t, 3.95)))
            f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h_s)
            out.append((t, *f.fmu.getReal(vout), f.fmu.getBoolean(vret)[0]))
            n += 1
        if saved is not None:
            state, n, keep = saved
            f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(state))
            replay = out[:keep]
            while n * h_s < t_end_s - 1e-9:
                t = n * h_s
                f.fmu.setReal(vin, list(coast_inputs(t, 3.95)))
                f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h_s)
                replay.append((t, *f.fmu.getReal(vout), f.fmu.getBoolean(vret)[0]))
                n += 1
            return out, replay, f.logs
        return out, None, f.logs
    finally:
        f.close()


@pytest.mark.parametrize("name, max_rate, step, at_4s", [
    ("target", -1.0, 0.2, 0.0), ("target", 0.5, 0.05, 0.0),
    ("open", -1.0, 1.0, 1.0), ("open", 0.0, 1.0, 1.0), ("open", 0.5, 0.05, 0.05)])
def test_alone_levels_respect_the_rate(controller_fmu, rockets, name, max_rate, step, at_4s):
    """The Controller FMU on a synthetic coast: levels in 0..1, changed only at the 10 Hz instants (every
    5th point at 0.02 s), by at most max_rate / 10 a sample (-1: the file's, 2/s on "target", none on
    "open"; 0: unlimited), 0 before burnout, 0 from the first sample with a negative vertical velocity on.
    "target": the built-in controller, whose predictor (with drag) finds the drag-free coast's apogee
    ever higher, so it opens more and more (measured: from 8.5 s on, fully open at 13.5 s); "open": the
    schedule [[0, 1]], fully open at the first sample after burnout (4.0 s) unless the rate limits it."""
    out, _, _ = drive(controller_fmu, {"rocket_file": str(rockets[name]), "max_rate": max_rate})
    levels = [o[1] for o in out]
    assert all(0.0 <= x <= 1.0 for x in levels)
    assert max(levels) == 1.0  # it did open fully
    prev = 0.0
    for t, level, predicted, retracted in out:
        if level != prev and not retracted:
            assert abs(t * 10 - round(t * 10)) < 1e-6, t  # a sampling instant
            assert abs(level - prev) <= step + 1e-12, (t, prev, level)
        if t < 3.95:
            assert level == 0.0 and predicted == -1.0
        prev = level
    assert next(o[1] for o in out if o[0] >= 4.0 - 1e-9) == pytest.approx(at_4s, abs=1e-12)
    apex = 3.95 + 395.0 / 9.81
    assert all(o[1] == 0.0 and o[3] for o in out if o[0] > apex + 0.1)
    assert not any(o[3] for o in out if o[0] < apex)
    if name == "target":
        assert all(o[2] > 0 for o in out if 4.0 <= o[0] <= apex)
    else:
        assert all(o[2] == -1.0 for o in out)


def test_alone_flies_a_schedule_by_time(controller_fmu, rockets):
    """A rocket file with a schedule: the FMU flies it by time (mode 1); with target_apogee > 0 it flies
    the built-in controller instead (mode 2) on the same file."""
    out, _, _ = drive(controller_fmu, {"rocket_file": str(rockets["schedule"])}, t_end_s=8.0)
    level_at = dict((round(o[0], 6), o[1]) for o in out)
    # closed at the samples before burnout (3.95 s); at 4.0 s the schedule's 0.8 limited to 0.2 (2/s at
    # 10 Hz), then 0.4, 0.6, 0.8; at 4.4 s the schedule's 0.88 (within the rate), at 4.5 s 0.9
    assert level_at[3.9] == 0.0 and level_at[4.0] == pytest.approx(0.2, abs=1e-12)
    assert level_at[4.2] == pytest.approx(0.6, abs=1e-12) and level_at[4.4] == pytest.approx(0.88, abs=1e-12)
    assert level_at[4.5] == pytest.approx(0.9, abs=1e-12) and level_at[4.58] == level_at[4.5]
    f = FmuInstance(controller_fmu, "mode")
    try:
        f.initialize(0.0, {"rocket_file": str(rockets["schedule"]), "target_apogee": 5000.0})
        assert f.fmu.getInteger([f.vr("mode")])[0] == 2 and f.fmu.getReal([f.vr("target")])[0] == 5000.0
    finally:
        f.close()


def test_alone_state_restore_replays(controller_fmu, rockets):
    """Serialized FMU state at 6 s with noisy readings (its random generator's state inside): restored
    and flown again, the same levels to the last bit."""
    out, replay, _ = drive(controller_fmu, {"rocket_file": str(rockets["noisy"])}, t_end_s=20.0, restore_at=6.0)
    assert replay == out
    assert len({o[1] for o in out}) > 10


@pytest.mark.parametrize("params, message", [
    ({"preset": "irec"}, r"rocket 'irec' has no \[airbrakes\] table"),
    ({"target_apogee": math.inf}, r"target_apogee = inf must be a finite number"),
    ({"sensor_noise": 0.3}, r"sensor_noise = 0\.3 applies to the built-in controller only"),
])
def test_alone_bad_parameters_refused(controller_fmu, rockets, params, message):
    """One line naming the parameter and its value; the schedule rocket is the default rocket_file."""
    from rocketfmu.fmu.master import FmuError

    f = FmuInstance(controller_fmu, "bad")
    try:
        with pytest.raises(FmuError, match=message):
            f.initialize(0.0, {"rocket_file": "" if "preset" in params else str(rockets["schedule"]), **params})
        assert len([m for m in f.logs if m.startswith("error:")]) == 1, f.logs  # one line
    finally:
        f.fmu.freeInstance()  # after an fmi2Error: free only (fmi2Terminate is refused)
        shutil.rmtree(f.unzip_dir, ignore_errors=True)


def test_alone_warns_a_target_out_of_reach(controller_fmu, rockets):
    """A target above the reach: the controller's warning reaches the host as an fmi2Warning message."""
    _, _, logs = drive(controller_fmu, {"rocket_file": str(rockets["target"]), "target_apogee": 50000.0},
                       t_end_s=5.0)
    assert any(m.startswith("warning:") and "out of reach" in m for m in logs), logs


def test_declared(controller_fmu):
    md = read_model_description(str(controller_fmu))
    v = {x.name: x for x in md.modelVariables}
    assert (v["airbrake_level"].causality, v["airbrake_level"].unit) == ("output", "1")
    assert {(n, v[n].causality) for n in ("altitude", "vertical_velocity")} == {("altitude", "input"),
                                                                               ("vertical_velocity", "input")}
    assert (v["max_rate"].unit, v["sampling_rate"].unit, v["target_apogee"].unit) == ("1/s", "Hz", "m")
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    assert "schedule" in md.description and "target" in md.description


# (d) fmutool's checks

def test_fmutool_check(toolbox, controller_fmu):
    r = subprocess.run([os.path.join(BIN, "fmutool"), "-input", str(controller_fmu), "-check"], capture_output=True,
                       text=True, timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out and "No semantic error" in out, out


# the FMUs of one rocket (fmu build --rocket F)

def test_fmu_build_rocket_adds_its_controller(fmus, controller_fmu, rockets, tmp_path):
    """fmu build --rocket F with [airbrakes]: NAMEAirbrakeController.fmu beside NAME.fmu and
    NAMERecovery.fmu, F and its brakes' table packed (no parameter set: the packed rocket), flying the
    generic three's flight to the last bit; the description says what it flies."""
    made = build_rocket_fmu(rockets["target"], tmp_path, "Braked")
    assert [p.name for p in made] == ["Braked.fmu", "BrakedRecovery.fmu", "BrakedAirbrakeController.fmu"]
    assert "built-in apogee-targeting controller to 5500 m AGL" in read_model_description(str(made[2])).description
    cfg = load_rocket(rockets["target"])
    packed = run_coupled(made[0], made[1], {"method": 2, "dt": 0.01}, recovery_from_config(cfg), step_s=0.01,
                         controller_fmu=made[2], controller_params={})
    generic = coupled(fmus, controller_fmu, rockets["target"])
    assert packed.summary.apogee_m == generic.summary.apogee_m
    assert packed.summary.landing_time_s == generic.summary.landing_time_s


# (e) the CLI

def _one_error_line(capsys, argv, expected):
    assert main(argv) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("rocketfmu: error:") and expected in err[0], err


def test_cosim_airbrakes_without_airbrakes_table(capsys):
    _one_error_line(capsys, ["cosim", "--preset", "irec", "--airbrakes"], "has no [airbrakes] table")


def test_cosim_controller_fmu_needs_airbrakes(capsys, rockets, tmp_path):
    _one_error_line(capsys, ["cosim", "--rocket", str(rockets["target"]), "--controller-fmu", str(tmp_path / "x.fmu")],
                    "goes with --airbrakes")
    _one_error_line(capsys, ["cosim", "--rocket", str(rockets["target"]), "--airbrakes", "--controller-fmu",
                             str(tmp_path / "x.fmu")], "no such file")


def test_cosim_refuses_airbrakes_rocket_without_the_option(capsys, rockets):
    _one_error_line(capsys, ["cosim", "--rocket", str(rockets["target"])], "give --airbrakes")


def test_cosim_airbrakes_json(capsys, fmus, controller_fmu, rockets):
    """cosim --airbrakes --json: the apogee, the target, the largest level, as run_coupled's flight."""
    assert main(["cosim", "--rocket", str(rockets["target"]), "--airbrakes", "--json", "--fmu-dir",
                 str(fmus[0].parent)]) == 0
    out = json.loads(capsys.readouterr().out)
    a = out["airbrakes"]
    assert a["controller"] == "target_apogee" and a["target_apogee_m"] == 5500.0
    assert a["apogee_error_m"] == pytest.approx(out["apogee_m"] - 5500.0, abs=1e-9)
    c = run_coupled(fmus[0], fmus[1], {"rocket_file": str(rockets["target"].resolve()), "frame": 2, "method": 2,
                                       "dt": 0.01}, recovery_from_config(load_rocket(rockets["target"])),
                    controller_fmu=controller_fmu)
    assert out["apogee_m"] == c.summary.apogee_m and a["max_level"] == float(c.airbrake_level.max())


def test_refuse_without_controller_names_the_option(fmus, rockets):
    with pytest.raises(ConfigError, match=r"cosim --airbrakes"):
        run_coupled(fmus[0], fmus[1], {"rocket_file": str(rockets["target"])}, RecoverySettings())


def test_master_reports_bad_controller_parameters(fmus, controller_fmu, rockets):
    """A Controller FMU that refuses its parameters: run_coupled raises one FmuError naming the FMU, the
    parameter and its value (not fmi2Terminate's refusal after the error)."""
    from rocketfmu.fmu.master import FmuError

    with pytest.raises(FmuError, match=r"AirbrakeController\.fmu rejected its parameters: .*max_rate = nan must be a "
                                       r"finite number"):
        run_coupled(fmus[0], fmus[1], {"rocket_file": str(rockets["target"])}, RecoverySettings(),
                    controller_fmu=controller_fmu, controller_params={"rocket_file": str(rockets["target"]),
                                                                      "max_rate": math.nan})
