"""The native FMUs for FMI 3.0 (``rocketfmu fmu build --native --fmi 3``): fmpy validates and runs
both interface types for every preset in both frames; Co-Simulation gives the library's numbers
(1e-9, as test_native_rocket checks for FMI 2.0), Model Exchange with CVode meets test_native_me's
bounds; the C host (native_host/host3.c) flies NDRT in Co-Simulation and, with its own RK4, in Model
Exchange, on Linux and under wine; the FMI 3.0 master (fmu/master3.py) with early return and event
mode lands where the in-process library's coupled flight lands."""

from __future__ import annotations

import re
import zipfile

import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy import read_model_description, simulate_fmu  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from rocketfmu.core.errors import ConfigError  # noqa: E402
from rocketfmu.flight.recovery import RecoverySettings  # noqa: E402
from rocketfmu.fmu.native import description as D  # noqa: E402
from rocketfmu.fmu.slaves import RocketParameters  # noqa: E402
from rocketfmu.rocket import preset_names  # noqa: E402

from test_native_me import (ME_WIND, REL as ME_REL, T_EVENT as ME_T_EVENT, AXIS_CASES as ME_AXIS_CASES,  # noqa: E402
                            assert_axis_matches_the_library, assert_me_summary, library as me_library,
                            me_axis_rows)
from test_native_rocket import (AXIS_CASES, COMM, SUMMARY, assert_axis_rows, library_axis_rows,  # noqa: E402
                                library_flight)

NDRT = RecoverySettings(*(D.NDRT_PARACHUTES[k] for k in ("drogue_cd_area", "drogue_delay", "main_cd_area",
                                                          "main_altitude", "main_delay")))


@pytest.fixture(scope="module")
def fmus3(tmp_path_factory):
    from rocketfmu.fmu.native.rocket_build import build_native_fmus, default_platforms

    return build_native_fmus(tmp_path_factory.mktemp("fmi3"), default_platforms(), fmi=3)


def test_fmpy_validates_both(fmus3):
    for f in fmus3:
        assert validate_fmu(str(f)) == [], f


def test_model_description_and_binary_folders(fmus3):
    from rocketfmu.fmu.native.rocket_build import default_platforms
    from rocketfmu.fmu.native.build import binary_folders

    md = read_model_description(str(fmus3[0]))
    assert md.fmiVersion == "3.0" and md.guid.startswith("{")
    assert md.coSimulation.hasEventMode and md.coSimulation.canGetAndSetFMUstate
    assert md.modelExchange is not None
    assert len(md.derivatives) == len(D.ROCKET_STATES)
    assert len(md.eventIndicators) == D.N_EVENT_INDICATORS["rocket"]
    names = zipfile.ZipFile(fmus3[0]).namelist()
    folders = {n.split("/")[1] for n in names if n.startswith("binaries/")}
    assert folders == set(binary_folders(default_platforms(), 3))
    assert "x86_64-linux" in folders


def fmu_summary(fmu, fmi_type, start_values, **kw) -> dict:
    r = simulate_fmu(str(fmu), fmi_type=fmi_type, stop_time=120.0, output_interval=COMM, start_values=start_values,
                     output=list(SUMMARY), **kw)
    assert r["landing_time"][-1] > 0, "no landing before the stop time"
    return {k: float(r[k][-1]) for k in SUMMARY}


@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("frame", [1, 2])
def test_cosimulation_gives_the_library_numbers(fmus3, preset, frame):
    """fmpy's CoSimulation at COMM against rocketfmu.fmu.slaves.RocketModel stepped at the same
    points (test_native_rocket's reference and its 1e-9 bound)."""
    want = library_flight(RocketParameters(preset=preset, frame=frame))
    got = fmu_summary(fmus3[0], "CoSimulation", {"preset": preset, "frame": frame})
    bad = {k: (got[k], want[k]) for k in want if abs(got[k] - want[k]) > 1e-9 * max(1.0, abs(want[k]))}
    assert not bad


def me3_flight(fmu, start_values: dict, stop=400.0) -> dict:
    """test_native_me.me_flight for FMI 3.0: fmpy's ModelExchange with CVode at rtol 1e-8 on an
    instance of ours (the outputs after landing read from it: fmpy's recorder stops at
    terminateSimulation); the rail exit's time from the FMU's logEvents line."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Model

    md = read_model_description(str(fmu))
    logs: list[str] = []
    inst = FMU3Model(guid=md.guid, unzipDirectory=extract(str(fmu)), modelIdentifier=md.modelExchange.modelIdentifier,
                     instanceName="me3")
    inst.instantiate(loggingOn=True, logMessage=lambda env, status, cat, msg: logs.append(msg.decode()))
    try:
        simulate_fmu(str(fmu), model_description=md, fmu_instance=inst, fmi_type="ModelExchange", solver="CVode",
                     relative_tolerance=1e-8, output_interval=0.05, stop_time=stop, start_values=start_values,
                     output=["altitude"])
        vr = {v.name: v.valueReference for v in md.modelVariables}
        names = ("apogee", "apogee_time", "landing_time", "x", "east", "north")
        out = dict(zip(names, inst.getFloat64([vr[n] for n in names])))
        out["landed"] = inst.getBoolean([vr["landed"]])[0]
    finally:
        inst.freeInstance()
    rail = [float(m.group(1)) for line in logs if (m := re.search(r"rail_exit at t = ([0-9.eE+-]+) s", line))]
    assert len(rail) == 1, logs
    out["rail_exit"] = rail[0]
    return out


@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("frame", [1, 2])
def test_model_exchange_every_preset_matches_the_library(fmus3, preset, frame):
    """fmpy's CVode at rtol 1e-8 against the library's rk45 at rtol = atol = 1e-9
    (test_native_me.library) with test_native_me's bounds: 1e-4 relative for apogee and landing
    time, 1e-4 of max(1 m, landing distance) for the landing place, 1 ms for the apogee and
    rail-exit times."""
    want = me_library(preset, "xy" if frame == 1 else "pp")
    got = me3_flight(fmus3[0], {"preset": preset, "frame": frame, "wind_east": ME_WIND})
    assert_me_summary(got, want)


@pytest.mark.parametrize("preset,frame,method,dt", AXIS_CASES)
def test_cosimulation_axis_outputs_equal_the_library(fmus3, preset, frame, method, dt):
    """FMI 3.0 Co-Simulation: every step's angle of attack, pitch and yaw in a wind, then under a
    parachute, against RocketModel (test_native_rocket.test_axis_outputs_equal_the_library's
    flights and bounds)."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave

    from rocketfmu.rocket import build_model, load_preset
    from test_native_rocket import AXIS, AXIS_WIND, CHUTE_M2, STEP_CHUTE

    md = read_model_description(str(fmus3[0]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    f = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3[0])),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="axis3")
    f.instantiate()
    n, got = 900, []
    try:
        f.setString([vr["preset"]], [preset])
        f.setInt32([vr["frame"], vr["method"]], [frame, method])
        f.setFloat64([vr["dt"]], [dt])
        f.enterInitializationMode(startTime=0.0)
        f.exitInitializationMode()
        f.setFloat64([vr["wind_speed"], vr["wind_east"], vr["wind_north"]], list(AXIS_WIND))
        for k in range(n):
            if k + 1 > STEP_CHUTE:
                f.setFloat64([vr["chute_cd_area"]], [CHUTE_M2])
            f.doStep(k * COMM, COMM)
            got.append(tuple(f.getFloat64([vr[a] for a in AXIS])))
    finally:
        f.freeInstance()
    want = library_axis_rows(RocketParameters(preset=preset, frame=frame, method=method, dt=dt), n)
    assert_axis_rows(got, want, point_mass=build_model(load_preset(preset)).attitude is None, what=preset)


@pytest.mark.parametrize("preset,frame", ME_AXIS_CASES)
def test_model_exchange_axis_outputs_match_the_library(fmus3, preset, frame):
    """FMI 3.0 Model Exchange in CVode: test_native_me.test_axis_outputs_in_cvode_match_the_library."""
    assert_axis_matches_the_library(me_axis_rows(fmus3[0], preset, frame), preset, frame)


def test_master3_lands_at_the_in_process_landing_time(fmus3):
    """The in-process coupled flight (simulate with recovery, rk45 at the FMU's rtol = atol = 1e-6)
    locates apogee, apogee + delay and the main's altitude exactly; the FMI 3.0 master gets the
    same landing time (measured: 3e-6 s apart of 90.84 s) and drogue time; without locating the
    main's altitude it is 0.16 s off (the main triggers at the next 0.05 s communication point)."""
    from rocketfmu.flight.simulate import Settings, simulate
    from rocketfmu.fmu.master3 import run_coupled3
    from rocketfmu.rocket import build_model, load_preset

    lib = simulate(build_model(load_preset("ndrt-2020")), Settings(frame="pp", method="rk45", rtol=1e-6),
                   recovery=NDRT).summary
    got = run_coupled3(fmus3[0], fmus3[1], {"preset": "ndrt-2020"}, NDRT, step_s=0.05)
    assert abs(got.landing_time_s - lib.landing_time_s) <= 1e-5 * lib.landing_time_s, (got, lib.landing_time_s)
    assert abs(got.apogee_time_s - lib.apogee_time_s) <= 1e-8
    assert abs(got.drogue_time_s - (lib.apogee_time_s + NDRT.drogue_delay_s)) <= 1e-8
    assert got.early_returns >= 2  # at least the rail exit and apogee ended a step early
    late = run_coupled3(fmus3[0], fmus3[1], {"preset": "ndrt-2020"}, NDRT, step_s=0.05, locate_main=False)
    assert abs(late.landing_time_s - lib.landing_time_s) > 10 * abs(got.landing_time_s - lib.landing_time_s)


def test_wrong_token_refused(fmus3):
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmus3[1]))
    d = extract(str(fmus3[1]))
    logs = []
    f = FMU3Slave(guid="{not-this-one}", unzipDirectory=d, modelIdentifier=md.coSimulation.modelIdentifier,
                  instanceName="x")
    with pytest.raises(Exception):
        f.instantiate(logMessage=lambda env, status, cat, msg: logs.append(msg.decode()))
    assert any("instantiationToken '{not-this-one}' differs" in m for m in logs), logs


def test_fmi_option_values():
    from rocketfmu.fmu.native.build import check_fmi

    assert check_fmi(3) == 3
    with pytest.raises(ConfigError, match="fmi = 4"):
        check_fmi(4)


def run_host3(platform: str, fmu, *args: str):
    """tests/fmu/native_host/host3.c built for platform (win64: run under wine) on the unzipped fmu
    with args after DIR ID TOKEN: (CSV header, rows); skips without a win64 binary or wine."""
    import subprocess

    from native_host import fixtures as F
    from native_host.native_fixtures import unzipped

    from rocketfmu.fmu.native.build import binary_folders

    if "x86_64-windows" not in binary_folders(default_platforms_(), 3) and platform == "win64":
        pytest.skip("no win64 binary in this build (zig missing)")
    env = None
    exe = F._build.build_host3(platform, F._BUILD_DIR / platform)
    cmd = [str(exe)]
    if platform == "win64":
        env = F.wine_env()
        cmd = F.wine_command(exe)
    md = read_model_description(str(fmu))
    cmd += [str(unzipped(fmu)), md.coSimulation.modelIdentifier, md.guid, *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    return F.csv_rows(r.stdout.replace("\r\n", "\n"))


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_c_host3_flies_ndrt_to_the_library_numbers(fmus3, platform):
    """tests/fmu/native_host/host3.c (fmi3InstantiateCoSimulation without event mode or early
    return, fmi3DoStep at COMM, one fmi3GetFloat64 of the outputs) on Linux and, for win64, under
    wine: NDRT's apogee and landing time equal the library's to 1e-9 (test_native_rocket's bound)."""
    vr = {v.name: v.valueReference for v in read_model_description(str(fmus3[0])).modelVariables}
    names = ["apogee", "landing_time"]
    _, rows = run_host3(platform, fmus3[0], "--stop", "120", "--step", repr(COMM), "--every", "0", "--string",
                        f"{vr['preset']}=ndrt-2020", "--out", ",".join(str(vr[n]) for n in names))
    got = dict(zip(names, rows[-1][1:]))
    want = library_flight(RocketParameters(preset="ndrt-2020"))
    assert rows[-1][0] < 120.0  # the host stopped at terminateSimulation (landed), not at --stop
    for n in names:
        assert abs(got[n] - want[n]) <= 1e-9 * max(1.0, abs(want[n])), (n, got[n], want[n])


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_c_host3_model_exchange_rk4_lands_with_the_library(fmus3, platform):
    """host3 --me: fmi3InstantiateModelExchange integrated by the host's own fixed-step RK4 at
    h = 1e-3 s, state events bisected to 1e-10 s, time events ending the step, event iteration
    by fmi3UpdateDiscreteStates.  Against the library's rk45 at rtol = atol = 1e-9
    (test_native_me.library, with its attitude and ME_WIND): apogee and landing time within 1e-4
    relative (the ME bound), and the apogee and landing times within 1e-6 s, which only the
    located events meet (measured on Linux: 5.4e-9 s and 3.9e-7 s; the point mass, before the
    attitude, with the step ending at the first grid point past the crossing, no bisection:
    6.8e-4 s and 3.0e-5 s)."""
    vr = {v.name: v.valueReference for v in read_model_description(str(fmus3[0])).modelVariables}
    names = ["apogee", "apogee_time", "landing_time"]
    _, rows = run_host3(platform, fmus3[0], "--me", "--stop", "400", "--step", "1e-3", "--every", "0", "--string",
                        f"{vr['preset']}=ndrt-2020", "--real", f"{vr['wind_east']}={ME_WIND!r}",
                        "--out", ",".join(str(vr[n]) for n in names))
    got = dict(zip(names, rows[-1][1:]))
    want = me_library("ndrt-2020", "pp")
    assert rows[-1][0] < 400.0  # stopped at terminateSimulation (landed), not at --stop
    assert rows[-1][0] == got["landing_time"]  # and there: the landing is the last event handled
    for n in ("apogee", "landing_time"):
        assert abs(got[n] - want[n]) <= ME_REL * abs(want[n]), (n, got[n], want[n])
    for n in ("apogee_time", "landing_time"):
        assert abs(got[n] - want[n]) <= 1e-6, (n, got[n], want[n])


@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("frame", [1, 2])
def test_c_host3_model_exchange_every_preset(fmus3, preset, frame):
    """host3 --me (Linux, h = 1e-3 s) for every preset in both frames within test_native_me's
    bounds of the library's rk45 at 1e-9 (with attitude where the preset has it, in ME_WIND): 1e-4
    relative for apogee and landing time, 1 ms for the apogee time (measured worst: 1.8e-7
    relative, apogee time 4.3e-6 s and landing 9.8e-6 s off, mostly-harmless in pp)."""
    vr = {v.name: v.valueReference for v in read_model_description(str(fmus3[0])).modelVariables}
    names = ["apogee", "apogee_time", "landing_time"]
    _, rows = run_host3("linux64", fmus3[0], "--me", "--stop", "400", "--step", "1e-3", "--every", "0",
                        "--string", f"{vr['preset']}={preset}", "--int", f"{vr['frame']}={frame}",
                        "--real", f"{vr['wind_east']}={ME_WIND!r}", "--out", ",".join(str(vr[n]) for n in names))
    got = dict(zip(names, rows[-1][1:]))
    want = me_library(preset, "xy" if frame == 1 else "pp")
    assert rows[-1][0] < 400.0
    bad = {n: (got[n], want[n]) for n in ("apogee", "landing_time") if abs(got[n] - want[n]) > ME_REL * abs(want[n])}
    if abs(got["apogee_time"] - want["apogee_time"]) > ME_T_EVENT:
        bad["apogee_time"] = (got["apogee_time"], want["apogee_time"])
    assert not bad, bad


def default_platforms_():
    from rocketfmu.fmu.native.rocket_build import default_platforms

    return default_platforms()


def test_serialized_state_round_trip(fmus3):
    """fmi3SerializeFMUState / fmi3DeserializeFMUState: a flight restored from the bytes of its
    state at 2 s continues exactly (bit for bit) as it did; damaged bytes are refused."""
    from fmpy import extract
    from fmpy.fmi3 import FMU3Slave

    md = read_model_description(str(fmus3[0]))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    outs = [vr[n] for n in ("altitude", "vx", "vy", "mass", "apogee")]
    f = FMU3Slave(guid=md.guid, unzipDirectory=extract(str(fmus3[0])),
                  modelIdentifier=md.coSimulation.modelIdentifier, instanceName="ser")
    f.instantiate()
    try:
        f.setString([vr["preset"]], ["ndrt-2020"])
        f.enterInitializationMode(startTime=0.0, stopTime=120.0)
        f.exitInitializationMode()
        t = 0.0
        for _ in range(40):
            f.doStep(t, COMM)
            t += COMM
        blob = f.serializeFMUState(f.getFMUState())
        t_saved = t
        for _ in range(60):
            f.doStep(t, COMM)
            t += COMM
        first = f.getFloat64(outs)
        f.setFMUState(f.deserializeFMUState(blob))
        t = t_saved
        for _ in range(60):
            f.doStep(t, COMM)
            t += COMM
        assert f.getFloat64(outs) == first
        bad = bytearray(blob)
        bad[-1] ^= 0xFF
        with pytest.raises(Exception):
            f.deserializeFMUState(bytes(bad))
    finally:
        f.freeInstance()


def test_file_uri_as_resource_path_refused(fmus3):
    """FMI 3.0 passes resourcePath as a plain path; a file: URI (FMI 2.0's form) is refused, saying so."""
    import ctypes
    from pathlib import Path

    from native_host.native_fixtures import unzipped

    md = read_model_description(str(fmus3[1]))
    d = unzipped(fmus3[1])
    lib = ctypes.CDLL(str(d / "binaries" / "x86_64-linux" / f"{md.coSimulation.modelIdentifier}.so"))
    LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
    logs = []
    cb = LOG(lambda env, status, cat, msg: logs.append(msg.decode()))
    inst = lib.fmi3InstantiateCoSimulation
    inst.restype = ctypes.c_void_p
    inst.argtypes = [ctypes.c_char_p, ctypes.c_char_p, ctypes.c_char_p, ctypes.c_bool, ctypes.c_bool, ctypes.c_bool,
                     ctypes.c_bool, ctypes.c_void_p, ctypes.c_size_t, ctypes.c_void_p, LOG, ctypes.c_void_p]
    uri = Path(d, "resources").as_uri().encode()
    assert inst(b"x", md.guid.encode(), uri, False, False, False, False, None, 0, None, cb, None) is None
    assert any("is a URI; FMI 3.0 passes a plain path" in m for m in logs), logs
    # the same folder as a path is accepted (the refusal is about the form alone)
    ok = inst(b"x", md.guid.encode(), (str(Path(d, "resources")) + "/").encode(), False, False, False, False, None, 0,
              None, cb, None)
    assert ok
    lib.fmi3FreeInstance.argtypes = [ctypes.c_void_p]
    lib.fmi3FreeInstance(ok)
