"""The native AirbrakeController (issue 24; fmu/native/controller_model.c over core/native/rkbrake.c):
the built-in air-brake controller compiled, no Python on the host, built by `rocketfmu fmu build
--native --rocket F` beside F's RocketFMU and Recovery when F has [airbrakes].

What is shown: the three native FMUs coupled in our master fly the Python FMUs' flight to the bit
(the same C controller and noise source: flight.airbrakes.NoiseSource), with noise and delay; alone
in fmpy it gives the Python Controller FMU's levels at the same communication points, in
Co-Simulation and Model Exchange; its Windows binary under wine gives the Linux binary's numbers
(the C host, tests/fmu/native_host); the fuzzing host finds no crash nor bad status (valgrind,
wine); state save and restore continue exactly; bad parameters are refused in one line; fmpy's
validation and fmutool's check pass.

The rocket: tests/conftest.py's airbrake_irec_file (the irec preset with a made-up flat-plate table,
Cd 1.2 open on 0.02 m^2; Hoerner, Fluid-Dynamic Drag, 1965, ch. 3) flying the built-in controller
to 5500 m with 0.3 m of barometer noise (seed 7), a 0.2 s reading delay, and parachutes.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.fmi1 import FMICallException

from rocketfmu import load_rocket
from rocketfmu.fmu.master import FmuInstance, controller_fmu_path, recovery_from_config, run_coupled
from rocketfmu.fmu.native import description as D
from rocketfmu.fmu.native.rocket_build import build_native_rocket_fmus
from rocketfmu.fmu.native.toolchain import have_zig

from native_host.fixtures import run_host, wine_env
from native_host.native_fixtures import identity, unzipped

pytestmark = pytest.mark.filterwarnings("ignore::rocketfmu.core.errors.DataWarning")  # the table ends at Mach 2

PARAMS = {"frame": 2, "method": 2, "dt": 0.01}


@pytest.fixture(scope="module")
def noisy_file(airbrake_irec_file, tmp_path_factory):
    d = tmp_path_factory.mktemp("native_controller")
    shutil.copy(airbrake_irec_file.parent / "brakes.csv", d / "brakes.csv")
    text = airbrake_irec_file.read_text().replace(
        "schedule = [[0.0, 1.0]]\n", "max_rate_per_s = 2.0\ntarget_apogee_m = 5500.0\nsensor_noise_m = 0.3\n"
        "sensor_delay_s = 0.2\nseed = 7\n")
    text += ("\n[recovery]\ndrogue_cd_area_m2 = 0.5\ndrogue_delay_s = 1.0\nmain_cd_area_m2 = 5.0\n"
             "main_altitude_m = 300.0\nmain_delay_s = 0.5\n")
    (d / "noisy.toml").write_text(text)
    return d / "noisy.toml"


@pytest.fixture(scope="module")
def trio(noisy_file, tmp_path_factory):
    """The native rocket, recovery and controller (linux64, and win64 with zig for the wine tests)."""
    platforms = ("linux64", "win64") if have_zig() else ("linux64",)
    made = build_native_rocket_fmus(noisy_file, tmp_path_factory.mktemp("native_trio"), "Noisy", platforms)
    assert [p.name for p in made] == ["Noisy.fmu", "NoisyRecovery.fmu", "NoisyAirbrakeController.fmu"]
    return made


def test_the_native_trio_flies_the_python_trios_flight(fmus, trio, noisy_file):
    """Rocket + Recovery + Controller, all native, in our master against the Python FMUs with the
    Python AirbrakeController: the same flight to the bit (apogee, landing, every step's level),
    noise and delay included; in both coupling schemes."""
    rec = recovery_from_config(load_rocket(noisy_file))
    py_ctl = controller_fmu_path(fmus[0].parent)
    for scheme in ("gauss-seidel", "jacobi"):
        nat = run_coupled(trio[0], trio[1], dict(PARAMS), rec, step_s=0.01, scheme=scheme, controller_fmu=trio[2],
                          controller_params={})
        py = run_coupled(fmus[0], fmus[1], {"rocket_file": str(noisy_file), **PARAMS}, rec, step_s=0.01,
                         scheme=scheme, controller_fmu=py_ctl)
        assert nat.summary.apogee_m == py.summary.apogee_m, scheme
        assert nat.summary.landing_time_s == py.summary.landing_time_s, scheme
        assert np.array_equal(nat.airbrake_level, py.airbrake_level), scheme
        assert nat.controller["predicted_apogee"] == py.controller["predicted_apogee"]
        assert nat.airbrake_level.max() > 0.1 and abs(nat.summary.apogee_m - 5500.0) < 0.01 * 5500.0


def fly_alone(fmu, steps, h, start=None, params=None):
    """The controller alone in fmpy: the inputs (t s, altitude m, vertical velocity m/s) of each
    communication point set before its step; returns [(level, predicted apogee)] after each step."""
    f = FmuInstance(fmu, "alone")
    try:
        f.initialize(0.0, dict(params or {}))
        vr = [f.vr("altitude"), f.vr("vertical_velocity")]
        out = [f.vr("airbrake_level"), f.vr("predicted_apogee")]
        rows = []
        for t, alt, vy in steps:
            f.fmu.setReal(vr, [alt, vy])
            f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=h)
            rows.append(tuple(f.fmu.getReal(out)))
        return rows
    finally:
        f.close()


def coast(n=400, h=0.01):
    """Made-up inputs: a climb to burnout (irec's 3.95 s), then a coast decelerating at 20 m/s^2
    (gravity and drag) from 1500 m and 600 m/s, past its apogee at 33.95 s."""
    rows = []
    for k in range(n):
        t = k * h
        tau = t - 3.95
        if tau <= 0.0:
            rows.append((t, 1500.0 * (t / 3.95) ** 2, 2.0 * 1500.0 * t / 3.95 ** 2))
        else:
            rows.append((t, 1500.0 + 600.0 * tau - 10.0 * tau * tau, 600.0 - 20.0 * tau))
    return rows


def test_alone_equals_the_python_controller_fmu(fmus, trio, noisy_file):
    """The same inputs at the same communication points: the native and the Python controller FMU
    give the same levels and predictions, to the bit."""
    steps = coast(4000, 0.01)
    nat = fly_alone(trio[2], steps, 0.01)
    py = fly_alone(controller_fmu_path(fmus[0].parent), steps, 0.01, params={"rocket_file": str(noisy_file)})
    assert nat == py
    levels = [lv for lv, _ in nat]
    assert max(levels) > 0.1 and levels[-1] == 0.0  # opened, then retracted past the made-up apogee


def test_model_exchange_samples_at_its_time_events(trio):
    """Model Exchange: no states, a time event at each sampling instant where the level is decided
    from the inputs then; with inputs held the levels are Co-Simulation's at the same instants."""
    from fmpy import simulate_fmu

    held = {"altitude": 2500.0, "vertical_velocity": 450.0, "sensor_noise": 0.0}  # exact: the held velocity counts
    me = simulate_fmu(str(trio[2]), fmi_type="ModelExchange", solver="Euler", stop_time=6.0, output_interval=0.1,
                      start_values=held, output=["airbrake_level"])
    cs = simulate_fmu(str(trio[2]), fmi_type="CoSimulation", stop_time=6.0, output_interval=0.1,
                      start_values=held, output=["airbrake_level"])
    t_me, t_cs = me["time"], cs["time"]
    for t in (4.5, 5.0, 5.5, 6.0):
        lv_me = me["airbrake_level"][np.argmin(np.abs(t_me - t))]
        lv_cs = cs["airbrake_level"][np.argmin(np.abs(t_cs - t))]
        assert lv_me == pytest.approx(lv_cs, abs=1e-12), t
    assert me["airbrake_level"][-1] > 0.0 and me["airbrake_level"][0] == 0.0  # closed before burnout


def test_state_save_and_restore_continue_exactly(trio):
    f = FmuInstance(trio[2], "state")
    try:
        f.initialize(0.0, {})
        vr, out = [f.vr("altitude"), f.vr("vertical_velocity")], [f.vr("airbrake_level"), f.vr("predicted_apogee")]
        steps = coast(900, 0.01)
        for t, alt, vy in steps[:500]:
            f.fmu.setReal(vr, [alt, vy])
            f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
        state = f.fmu.getFMUstate()
        raw = f.fmu.serializeFMUstate(state)

        def rest():
            got = []
            for t, alt, vy in steps[500:]:
                f.fmu.setReal(vr, [alt, vy])
                f.fmu.doStep(currentCommunicationPoint=t, communicationStepSize=0.01)
                got.append(tuple(f.fmu.getReal(out)))
            return got
        first = rest()
        f.fmu.setFMUstate(state)
        assert rest() == first
        f.fmu.setFMUstate(f.fmu.deSerializeFMUstate(raw))
        assert rest() == first
        f.fmu.freeFMUstate(state)
    finally:
        f.close()


@pytest.mark.parametrize("params, words", [
    ({"sampling_rate": math.nan}, "sampling_rate = nan must be a finite number"),
    ({"sensor_delay": 1000.0}, "keeps more than 4092 readings"),
])
def test_bad_parameters_refused_in_one_line(trio, params, words):
    from rocketfmu.fmu.master import FmuError

    f = FmuInstance(trio[2], "bad")
    try:
        with pytest.raises((FmuError, FMICallException)):
            f.initialize(0.0, params)
        assert any(words in m for m in f.logs), f.logs
    finally:
        f.fmu.freeInstance()


def test_declared_as_the_python_controller(fmus, trio):
    """The Python AirbrakeController's variables but preset and rocket_file (its rocket is embedded),
    in the same order, types, causalities and units; FMI 2.0 CS and ME, no states or indicators."""
    nat = read_model_description(str(trio[2]))
    py = read_model_description(str(controller_fmu_path(fmus[0].parent)))
    key = [(v.name, v.type, v.causality, v.unit) for v in py.modelVariables if v.name not in ("preset", "rocket_file")]
    assert [(v.name, v.type, v.causality, v.unit) for v in nat.modelVariables] == key
    assert nat.coSimulation is not None and nat.modelExchange is not None
    assert nat.numberOfEventIndicators == 0 and not nat.derivatives
    assert "compiled (no Python needed)" in nat.description and "5500 m" in nat.description
    assert [v.vr for v in D.variables("controller")] == list(range(len(D.variables("controller"))))


def test_fmpy_validation_and_fmutool_check(trio, tmp_path):
    import os
    import subprocess
    import sys

    from fmpy.validation import validate_fmu

    assert validate_fmu(str(trio[2])) == []
    exe = os.path.join(os.path.dirname(sys.executable), "fmutool")
    if not os.path.exists(exe):
        pytest.skip("fmu-manipulation-toolbox is not installed")
    r = subprocess.run([exe, "-input", str(trio[2]), "-check"], capture_output=True, text=True, timeout=300,
                       cwd=tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode == 0 and "compliant with FMI-2.0" in out and "No semantic error" in out, out


# ---------------------------------------------------------------------------------------------
# the C host: Linux, and the Windows binary under wine

def host_levels(platform, fmu):
    ident, guid, vr = identity(fmu)
    args = ["--stop", "8", "--step", "0.01", "--every", "10", "--real", f"{vr['altitude']}=2500",
            "--real", f"{vr['vertical_velocity']}=450", "--real", f"{vr['sensor_noise']}=0", "--out", f"{vr['airbrake_level']},{vr['predicted_apogee']}"]
    r = run_host(platform, unzipped(fmu), ident, guid, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    return r.stdout


def test_windows_binary_under_wine_gives_the_linux_numbers(trio):
    """The controller's win64 DLL (zig) under wine and its linux64 library in the C host, the
    inputs held: the same CSV to the last digit (levels and predictions every 0.1 s)."""
    if not have_zig():
        pytest.skip("no zig: no win64 binary")
    wine_env()  # skips without wine
    lin = host_levels("linux64", trio[2])
    win = host_levels("win64", trio[2])
    assert win == lin
    last = [float(x) for x in lin.strip().splitlines()[-1].split(",")]
    assert last[1] > 0.0 and last[2] > 2500.0  # the brakes open, a prediction above the reading


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_fuzz(trio, platform):
    """The fuzzing host (bad values, wrong states, FMU states corrupted and truncated, two
    instances): no crash, no status that is none; under valgrind on Linux (no memory error, no
    leak), under wine on Windows with the same statuses."""
    from test_native_hosts import check_fuzz, fuzz_args

    ident, guid, _ = identity(trio[2])
    if platform == "win64":
        if not have_zig():
            pytest.skip("no zig: no win64 binary")
        wine_env()
        r = run_host("win64", unzipped(trio[2]), ident, guid, *fuzz_args("controller"), timeout=900)
        check_fuzz(r, "controller under wine")
        lin = run_host("linux64", unzipped(trio[2]), ident, guid, *fuzz_args("controller"))
        assert r.stdout == lin.stdout
    else:
        r = run_host("linux64", unzipped(trio[2]), ident, guid, *fuzz_args("controller"), valgrind=True,
                     timeout=900)
        assert r.returncode != 99, f"valgrind found a memory error or a definite leak:\n{r.stderr[-4000:]}"
        check_fuzz(r, "controller under valgrind")


def test_a_freed_instance_leaves_fmpy_logging_sound(trio):
    """fmpy formats an FMU's message in C and hands it to the last logger given to its
    addLoggerProxy: our FmuInstance's callbacks once left that pointing at a freed logger, and the
    next FMU to log through fmpy's own callbacks crashed the process (a warning of this controller in
    simulate_fmu did).  In a fresh process: an instance made and freed, then simulate_fmu of an FMU
    that warns (a target out of reach: the held, noisy readings give no climb) exits cleanly, its
    message printed by fmpy's own logger; and two live instances each keep their own messages."""
    import subprocess
    import sys

    script = f"""
import gc
from fmpy import simulate_fmu
from rocketfmu.fmu.master import FmuInstance
a, b = FmuInstance({str(trio[2])!r}, "a"), FmuInstance({str(trio[2])!r}, "b")
a.initialize(0.0, {{}})
try:
    b.initialize(0.0, {{"sampling_rate": -5.0, "max_rate": float("nan")}})
except Exception:
    pass
assert not any("max_rate" in m for m in a.logs), a.logs  # b's refusal is b's
assert any("max_rate = nan" in m for m in b.logs), b.logs
a.close(); b.fmu.freeInstance()
del a, b
gc.collect()
simulate_fmu({str(trio[2])!r}, stop_time=6.0, output_interval=0.1, start_values={{"altitude": 2500.0}},
             output=["airbrake_level"], debug_logging=True)
print("done")
"""
    r = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, (r.returncode, r.stderr[-3000:])
    assert "done" in r.stdout and "is out of reach" in r.stdout + r.stderr


def test_fmi3_flies_the_fmi2_levels(trio, noisy_file, tmp_path):
    """--fmi 3: the same controller in FMI 3.0 Co-Simulation and Model Exchange (fmpy) gives the FMI
    2.0 binary's levels, the inputs held (exact readings)."""
    from fmpy import simulate_fmu

    made = build_native_rocket_fmus(noisy_file, tmp_path, "Noisy3", ("linux64",), fmi=3)
    held = {"altitude": 2500.0, "vertical_velocity": 450.0, "sensor_noise": 0.0}
    want = simulate_fmu(str(trio[2]), stop_time=6.0, output_interval=0.1, start_values=held,
                        output=["airbrake_level"])["airbrake_level"]
    for kind in ("CoSimulation", "ModelExchange"):
        got = simulate_fmu(str(made[2]), fmi_type=kind, stop_time=6.0, output_interval=0.1, start_values=held,
                           output=["airbrake_level"], **({"solver": "Euler"} if kind == "ModelExchange" else {}))
        assert got["airbrake_level"][-1] == want[-1] > 0.0, kind


def test_a_schedule_too_long_for_the_native_controller_is_refused_before_writing(airbrake_irec_file, tmp_path,
                                                                                  capsys):
    """The native controller holds at most 256 schedule points: a longer schedule is one line,
    exit 2, and no FMU written (not the rocket's and recovery's without their controller)."""
    from rocketfmu.cli import main

    shutil.copy(airbrake_irec_file.parent / "brakes.csv", tmp_path / "brakes.csv")
    points = ", ".join(f"[{i * 0.1:.1f}, {min(1.0, i / 300):.4f}]" for i in range(300))
    (tmp_path / "long.toml").write_text(airbrake_irec_file.read_text().replace(
        "schedule = [[0.0, 1.0]]", f"schedule = [{points}]"))
    out = tmp_path / "out"
    assert main(["fmu", "build", "--native", "--rocket", str(tmp_path / "long.toml"), "--out", str(out),
                 "--platform", "linux64"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert "schedule has 300 points; the native AirbrakeController takes at most 256" in err[-1]
    assert not out.exists() or not any(out.iterdir())


# ---------------------------------------------------------------------------------------------
# found in review: each failed before its fix

def test_steps_longer_than_the_period_keep_the_delayed_reading(noisy_file, monkeypatch):
    """A host stepping 0.5 or 1 s with a 10 Hz controller and a 0.2 s delay: the compiled controller
    gives the pure-Python one's levels (its readings ring once filled with one step's readings and
    found none old enough, closing the brakes)."""
    from rocketfmu import build_model
    from rocketfmu.flight import airbrakes as ab

    cfg = load_rocket(noisy_file)
    model = build_model(cfg)
    settings = ab.airbrake_settings(cfg)

    def levels(h):
        c = ab.airbrake_controller(settings, model)
        out = []
        for t, alt, vy in coast(int(40 / h), h):
            c.sample(t, alt, vy, ())
            out.append(c.level)
        return out, c.kernel_brakes() is not None

    for h in (0.5, 1.0):
        compiled, used = levels(h)
        assert used
        with monkeypatch.context() as mp:
            mp.setattr(ab.SampledAirbrakeController, "_make_compiled", lambda self, *a, **k: None)
            python, used = levels(h)
        assert not used and compiled == python and max(compiled) > 0.5, h


def test_a_seed_beyond_32_bits_flies_the_python_controllers_noise(fmus, noisy_file, tmp_path):
    """A rocket file's seed of 3e9 (studies' case seeds reach 2^32 - 1): the native controller's noise
    is the Python FMU's (the seed was cast to a 32-bit integer, then drawn afresh)."""
    text = noisy_file.read_text().replace("seed = 7", "seed = 3000000000")
    (tmp_path / "brakes.csv").write_text((noisy_file.parent / "brakes.csv").read_text())
    (tmp_path / "big_seed.toml").write_text(text)
    made = build_native_rocket_fmus(tmp_path / "big_seed.toml", tmp_path / "fmus", "BigSeed", ("linux64",))
    steps = coast(3000, 0.01)
    nat = fly_alone(made[2], steps, 0.01)
    py = fly_alone(controller_fmu_path(fmus[0].parent), steps, 0.01, params={"rocket_file": str(tmp_path / "big_seed.toml")})
    assert nat == py


@pytest.mark.parametrize("which", ["native", "python"])
def test_an_experiment_starting_later_flies_the_same_levels(fmus, trio, noisy_file, which):
    """startTime 10 s: the controller's times (instants, burnout, schedule) count from the start, as
    the RocketFMU's model time: the levels are those of startTime 0, 10 s later (before, the brakes
    saw burnout long past at the first step and opened at ignition)."""
    from fmpy import simulate_fmu

    fmu = trio[2] if which == "native" else controller_fmu_path(fmus[0].parent)
    held = {"altitude": 2500.0, "vertical_velocity": 450.0, "sensor_noise": 0.0}
    if which == "python":
        held["rocket_file"] = str(noisy_file)
    a = simulate_fmu(str(fmu), start_time=0.0, stop_time=6.0, output_interval=0.1, start_values=held,
                     output=["airbrake_level"])
    b = simulate_fmu(str(fmu), start_time=10.0, stop_time=16.0, output_interval=0.1, start_values=held,
                     output=["airbrake_level"])
    assert np.array_equal(a["airbrake_level"], b["airbrake_level"]) and a["airbrake_level"][-1] > 0.0
    assert a["airbrake_level"][int(3.9 / 0.1)] == 0.0  # closed until burnout (3.95 s) in both
