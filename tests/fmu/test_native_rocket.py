"""The native (compiled C) RocketFMU through fmpy: its flights against the library, its parameters,
its FMU states and its FMI checks.

Reference values: rocketfmu.fmu.slaves.RocketModel (the Python RocketFMU's model) with the same
RocketParameters, stepped at the same communication points (t_k = k * 0.05 s, as fmpy's
simulate_fmu steps); the coupled NDRT flight against the Python FMUs (conftest) through the same
master (rocketfmu.fmu.master.run_coupled).  The C stepper follows the library statement for
statement (tests/fmu/test_native_stepper.py: 1e-12 per step), so 1e-9 relative (absolute below 1)
is the tolerance here, leaving room for another libm only.
"""

from __future__ import annotations

import math
import shutil
from ctypes import byref
from pathlib import Path

import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation, fmi2ModelExchange
from fmpy.validation import validate_fmu

from native_host.native_fixtures import NDRT_ERA5, NDRT_TOML, native_fmus, native_ndrt_fmus  # noqa: F401
from rocketfmu.fmu.master import _capturing_callbacks, recovery_from_config, run_coupled
from rocketfmu.fmu.native.rocket_build import build_native_rocket_fmus, host_platform
from rocketfmu.fmu.slaves import RocketModel, RocketParameters
from rocketfmu.fmu.variables import (NATIVE_ROCKET_PARAMETERS, ROCKET_ATTITUDE_OUTPUTS, ROCKET_INPUTS,
                                     ROCKET_OUTPUTS, ROCKET_PARAMETERS)
from rocketfmu.rocket import build_model, load_preset, load_rocket, preset_names

COMM = 0.05  # s, the communication step
TOL = 1e-9
SUMMARY = ("apogee", "apogee_time", "landing_time", "x", "east", "north")
REAL_OUTPUTS = [n for n, t, _, _ in ROCKET_OUTPUTS + ROCKET_ATTITUDE_OUTPUTS if t == "r"]
AXIS = [n for n, _, _, _ in ROCKET_ATTITUDE_OUTPUTS]  # angle_of_attack, pitch, yaw (deg)
PRESETS_DIR = Path(__file__).resolve().parents[2] / "src" / "rocketfmu" / "rocket" / "presets"
INT_OUTPUTS = [n for n, t, _, _ in ROCKET_OUTPUTS if t == "i"]
BOOL_OUTPUTS = [n for n, t, _, _ in ROCKET_OUTPUTS if t == "b"]


ROCKET_PARAMETERS_NATIVE = [row for row in ROCKET_PARAMETERS if row[0] in NATIVE_ROCKET_PARAMETERS]


def close(a: float, b: float) -> bool:
    return abs(a - b) <= TOL * max(1.0, abs(b))


def assert_summary(got: dict, want: dict, what=""):
    bad = {k: (got[k], want[k]) for k in want if not close(got[k], want[k])}
    assert not bad, (what, bad)


def library_flight(params: RocketParameters, wind=(0.0, 0.0, 0.0), t_max=600.0) -> dict:
    """The library's flight stepped at k * COMM until landing: the summary outputs (SI)."""
    m = RocketModel(params)
    k = 0
    while not m.state.landed and k * COMM < t_max:
        k += 1
        m.do_step(k * COMM, wind[0], 0.0, wind[1], wind[2])
    o = m.outputs()
    assert m.state.landed, "the library flight did not land"
    return {"apogee": o.apogee, "apogee_time": m.apogee_time, "landing_time": m.landing_time, "x": o.x,
            "east": o.east, "north": o.north}


def fmu_flight(fmu, start_values: dict, stop=120.0) -> dict:
    r = simulate_fmu(str(fmu), stop_time=stop, output_interval=COMM, start_values=start_values, output=list(SUMMARY))
    assert r["landing_time"][-1] > 0, "the FMU's flight did not land before the stop time"
    return {k: float(r[k][-1]) for k in SUMMARY}


# ---------------------------------------------------------------------------------------------
# A small host over fmpy's FMU2Slave: the status of each call, the FMU's log lines

class Inst:
    def __init__(self, fmu, name="native", init=True, params=None, stop=None, instantiate=True):
        self.md = read_model_description(str(fmu))
        self.dir = _unzip(fmu)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.types = {v.name: v.type for v in self.md.modelVariables}
        self.logs: list[str] = []
        self.cb = _capturing_callbacks(self.logs)  # referenced while the instance lives
        self.f = FMU2Slave(guid=self.md.guid, unzipDirectory=self.dir,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName=name)
        if not instantiate:  # the library loaded, no instance: fmi2Instantiate by hand
            return
        self.f.instantiate(callbacks=self.cb, loggingOn=False)
        if init:
            self.start(params, stop)

    def start(self, params=None, stop=None):
        self.f.setupExperiment(startTime=0.0, stopTime=stop)
        self.f.enterInitializationMode()
        self.set(params or {})
        self.f.exitInitializationMode()
        return self

    def set(self, values: dict):
        for name, v in values.items():
            t, ref = self.types[name], [self.vr[name]]
            {"Real": self.f.setReal, "Integer": self.f.setInteger, "Boolean": self.f.setBoolean,
             "String": self.f.setString}[t](ref, [v])

    def outputs(self) -> tuple:
        return (tuple(self.f.getReal([self.vr[n] for n in REAL_OUTPUTS])),
                tuple(self.f.getInteger([self.vr[n] for n in INT_OUTPUTS])),
                tuple(self.f.getBoolean([self.vr[n] for n in BOOL_OUTPUTS])))

    def run(self, t0: float, k0: int, k1: int) -> list:
        """doStep from k0*COMM to k1*COMM; the outputs after each step."""
        rows = []
        for k in range(k0, k1):
            self.f.doStep(k * COMM, COMM)
            rows.append(self.outputs())
        return rows

    def status(self, fn, *args) -> int:
        try:
            fn(*args)
        except FMICallException as e:
            return e.status
        return 0

    def refused(self, fn, *args) -> str:
        """fn(*args) must return fmi2Error and log one error line: that line."""
        before = len(self.logs)
        assert self.status(fn, *args) == 3  # fmi2Error
        new = [m for m in self.logs[before:] if m.startswith("error: ")]
        assert len(new) == 1, self.logs[before:]
        return new[0]

    def close(self):
        self.f.freeInstance()


_unzips: dict = {}


def _unzip(fmu) -> str:
    key = str(fmu)
    if key not in _unzips:
        _unzips[key] = extract(key)
    return _unzips[key]


@pytest.fixture(scope="module")
def rocket(native_fmus):
    return native_fmus[0]


# ---------------------------------------------------------------------------------------------
# the package

def test_both_fmus_validate(native_fmus):
    for fmu in native_fmus:
        assert validate_fmu(str(fmu)) == [], fmu.name


def test_the_ndrt_fmu_validates(native_ndrt_fmus):
    for fmu in native_ndrt_fmus:
        assert validate_fmu(str(fmu)) == [], fmu.name


def test_parameters_are_the_native_set(rocket):
    md = read_model_description(str(rocket))
    params = [v.name for v in md.modelVariables if v.causality == "parameter"]
    assert sorted(params) == sorted(NATIVE_ROCKET_PARAMETERS)
    outputs = [v.name for v in md.modelVariables if v.causality == "output"]
    assert outputs == [n for n, _, _, _ in ROCKET_OUTPUTS + ROCKET_ATTITUDE_OUTPUTS]
    assert outputs[-5:] == ["pressure", "temperature", "angle_of_attack", "pitch", "yaw"]
    units = {v.name: (v.unit, v.description) for v in md.modelVariables}
    for name, _, unit, text in ROCKET_ATTITUDE_OUTPUTS:  # the Python FMU's names, units, descriptions
        assert units[name] == (unit, text), name


def test_the_first_release_value_references_stay_put(rocket):
    """Regression values: the value references of the native RocketFMU's first release (before the
    axis' outputs and states): parameters, inputs, outputs from 0 on, then state_1 .. state_7 and
    their derivatives; what came later is after them."""
    md = read_model_description(str(rocket))
    vr = {v.name: v.valueReference for v in md.modelVariables}
    first = ([n for n, _, _, _ in ROCKET_PARAMETERS_NATIVE] + [n for n, _, _ in ROCKET_INPUTS]
             + [n for n, _, _, _ in ROCKET_OUTPUTS] + [f"state_{i}" for i in range(1, 8)]
             + [f"der_state_{i}" for i in range(1, 8)])
    assert [vr[n] for n in first] == list(range(len(first)))
    later = AXIS + [f"state_{i}" for i in range(8, 14)] + [f"der_state_{i}" for i in range(8, 14)]
    assert [vr[n] for n in later] == list(range(len(first), len(first) + len(later)))


# ---------------------------------------------------------------------------------------------
# flights against the library

@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("frame", [1, 2])
def test_every_preset_rk4_equals_the_library(rocket, preset, frame):
    sv = {"preset": preset, "frame": frame, "method": 2, "dt": 0.01}
    assert_summary(fmu_flight(rocket, sv), library_flight(RocketParameters(**sv)))


@pytest.mark.parametrize("preset,frame,method,dt", [("enterprise", 2, 1, 0.01), ("enterprise", 1, 3, 0.05),
                                                    ("ndrt-2020", 1, 1, 0.01), ("ndrt-2020", 2, 3, 0.05)])
def test_euler_and_rk45_equal_the_library(rocket, preset, frame, method, dt):
    sv = {"preset": preset, "frame": frame, "method": method, "dt": dt}
    assert_summary(fmu_flight(rocket, sv), library_flight(RocketParameters(**sv)))


def test_wind_inputs_equal_the_library(rocket):
    wind = (2.0, 3.0, -2.0)  # wind_speed, wind_east, wind_north (m/s)
    sv = {"preset": "irec", "wind_speed": wind[0], "wind_east": wind[1], "wind_north": wind[2]}
    got = fmu_flight(rocket, sv)
    want = library_flight(RocketParameters(preset="irec"), wind)
    assert_summary(got, want)
    assert abs(want["east"]) > 10.0  # the crosswind drifted the rocket (irec flies north)


def test_the_ndrt_fmu_flies_its_rocket_in_its_era5_air(native_ndrt_fmus):
    """Ndrt2020.fmu: flightlogs/ndrt_2020/rocket.toml in its ERA5 air, embedded; the library reads the
    same two files."""
    got = fmu_flight(native_ndrt_fmus[0], {})
    want = library_flight(RocketParameters(rocket_file=str(NDRT_TOML), atmosphere_file=str(NDRT_ERA5)))
    assert_summary(got, want)
    std = library_flight(RocketParameters(rocket_file=str(NDRT_TOML)))
    assert abs(std["apogee"] - want["apogee"]) > 1.0  # the day's air is not US 1976


def test_coupled_ndrt_flight_equals_the_python_fmus(native_fmus, rocket_fmu, recovery_fmu):
    rec = recovery_from_config(load_preset("ndrt-2020"))
    params = {"preset": "ndrt-2020"}
    native = run_coupled(native_fmus[0], native_fmus[1], params, rec, step_s=0.01).summary
    python = run_coupled(rocket_fmu, recovery_fmu, params, rec, step_s=0.01).summary
    for name in ("apogee_m", "apogee_time_s", "drogue_time_s", "main_time_s", "landing_time_s", "landing_distance_m",
                 "landing_east_m", "landing_north_m", "landing_speed_m_s"):
        a, b = getattr(native, name), getattr(python, name)
        assert a is not None and b is not None, name
        assert close(a, b), (name, a, b)
    assert native.main_time_s > native.drogue_time_s > native.apogee_time_s > 0  # both parachutes opened


# ---------------------------------------------------------------------------------------------
# the axis' outputs (angle_of_attack, pitch, yaw; deg), step by step against the library

#: The angle of attack of a point mass whose axis is its air-relative velocity (thrust along the
#: path in still air, thrust along the air always): the angle between two parallel vectors,
#: atan2(sqrt(va^2 - vd^2), vd), which resolves only about sqrt(2^-52) rad = 8.5e-7 deg, so a
#: last-ulp difference of another libm moves it by about 1e-6 deg (measured: 2e-7 deg): a point
#: mass' is allowed an absolute 1e-5 deg besides TOL.
AOA_RESOLUTION_DEG = 1e-5
#: The host's inputs of the axis flights: a wind (wind_speed, wind_east, wind_north, m/s) from the
#: pad on, then from STEP_CHUTE on a parachute's drag area (m2), under which the axis is held.
AXIS_WIND = (2.0, 3.0, -2.0)
STEP_CHUTE, CHUTE_M2 = 500, 0.5


def angle_gap(name: str, a: float, b: float) -> float:
    """|a - b| in deg; yaw's on the circle (0 and 360 are one azimuth)."""
    return abs((a - b + 180.0) % 360.0 - 180.0) if name == "yaw" else abs(a - b)


def assert_axis_rows(got: list, want: list, point_mass=False, what=""):
    assert len(got) == len(want), what
    worst = {}
    for k, (g, w) in enumerate(zip(got, want)):
        for name, a, b in zip(AXIS, g, w):
            allowed = TOL * max(1.0, abs(b))
            if name == "angle_of_attack" and point_mass:
                allowed += AOA_RESOLUTION_DEG
            gap = angle_gap(name, a, b)
            assert gap <= allowed, (what, name, (k + 1) * COMM, a, b)
            worst[name] = max(worst.get(name, 0.0), gap)
    return worst


def library_axis_rows(params: RocketParameters, n: int, wind=AXIS_WIND, chute=True) -> list:
    """RocketModel's axis outputs after each of n steps of COMM, with AXIS_WIND and the parachute
    from STEP_CHUTE on."""
    m = RocketModel(params)
    rows = []
    for k in range(1, n + 1):
        cda = CHUTE_M2 if chute and k > STEP_CHUTE else 0.0
        m.do_step(k * COMM, wind[0], cda, wind[1], wind[2])
        o = m.outputs()
        rows.append(tuple(getattr(o, name) for name in AXIS))
    return rows


def fmu_axis_rows(u: Inst, n: int, wind=AXIS_WIND, chute=True) -> list:
    rows = []
    u.set({"wind_speed": wind[0], "wind_east": wind[1], "wind_north": wind[2]})
    for k in range(n):
        if chute and k + 1 > STEP_CHUTE:
            u.set({"chute_cd_area": CHUTE_M2})
        u.f.doStep(k * COMM, COMM)
        rows.append(tuple(u.f.getReal([u.vr[name] for name in AXIS])))
    return rows


AXIS_CASES = [("ndrt-2020", 1, 2, 0.01), ("bella-lui-2020", 2, 3, 0.05), ("ndrt-2020", 2, 3, 0.05),
              ("irec", 1, 2, 0.01), ("enterprise", 2, 3, 0.05)]


@pytest.mark.parametrize("preset,frame,method,dt", AXIS_CASES)
def test_axis_outputs_equal_the_library(rocket, preset, frame, method, dt):
    """Co-Simulation: every step's angle of attack, pitch and yaw in a wind, then under a parachute;
    ndrt-2020 and bella-lui-2020 with attitude (the state's axis), irec and enterprise the point
    mass (the rail's axis, then the path's)."""
    sv = {"preset": preset, "frame": frame, "method": method, "dt": dt}
    n = 900
    u = Inst(rocket, params=sv)
    try:
        got = fmu_axis_rows(u, n)
    finally:
        u.close()
    want = library_axis_rows(RocketParameters(**sv), n)
    assert_axis_rows(got, want, point_mass=build_model(load_preset(preset)).attitude is None, what=preset)
    # not vacuous: the axis moved off the vertical and the air came at an angle
    assert max(r[0] for r in want) > 1.0 and min(r[1] for r in want) < 80.0, preset


# ---------------------------------------------------------------------------------------------
# an attitude rocket flown as the point mass: [simulation] attitude = false

def point_mass_file(folder: Path, extra: str = "") -> Path:
    """The ndrt-2020 preset's file with [simulation] attitude = false (and extra lines), beside a
    copy of the presets' motors folder it names its motor from."""
    folder.mkdir(parents=True, exist_ok=True)
    if not (folder / "motors").exists():
        shutil.copytree(PRESETS_DIR / "motors", folder / "motors")
    path = folder / "ndrt-2020.toml"
    path.write_text((PRESETS_DIR / "ndrt-2020.toml").read_text(encoding="utf-8")
                    + f"\n[simulation]\nattitude = false\n{extra}", encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def point_mass_fmus(tmp_path_factory):
    """The native FMUs of ndrt-2020 with [simulation] attitude = false (this machine's binary)."""
    d = tmp_path_factory.mktemp("point-mass")
    path = point_mass_file(d)
    assert build_model(load_rocket(path)).attitude is None and build_model(load_preset("ndrt-2020")).attitude
    return path, build_native_rocket_fmus(path, d / "fmu", platforms=(host_platform(),))


def test_point_mass_rocket_file_flies_as_the_python_fmu_without_attitude(point_mass_fmus, rocket_fmu,
                                                                         recovery_fmu):
    """The coupled flight of the native FMUs of a rocket file with [simulation] attitude = false
    against the Python FMUs flying the same rocket (the ndrt-2020 preset) with attitude = false."""
    _, (native_rocket, native_recovery) = point_mass_fmus
    rec = recovery_from_config(load_preset("ndrt-2020"))
    tilt = {"launch_angle": 85.0}  # off the vertical: the attitude changes the flight
    native = run_coupled(native_rocket, native_recovery, tilt, rec, step_s=0.01).summary
    python = run_coupled(rocket_fmu, recovery_fmu, {"preset": "ndrt-2020", "attitude": False, **tilt}, rec,
                         step_s=0.01).summary
    with_attitude = run_coupled(rocket_fmu, recovery_fmu, {"preset": "ndrt-2020", **tilt}, rec, step_s=0.01).summary
    for name in ("apogee_m", "apogee_time_s", "drogue_time_s", "main_time_s", "landing_time_s", "landing_distance_m",
                 "landing_east_m", "landing_north_m", "landing_speed_m_s"):
        a, b = getattr(native, name), getattr(python, name)
        assert a is not None and b is not None, name
        assert close(a, b), (name, a, b)
    # not vacuous: with its attitude the rocket flies otherwise
    assert abs(with_attitude.landing_distance_m - python.landing_distance_m) > 1.0, (with_attitude, python)


@pytest.mark.parametrize("extra", ["", 'thrust_direction = "air"\n'], ids=["thrust-along-path", "thrust-along-air"])
def test_point_mass_axis_outputs_equal_the_library(point_mass_fmus, tmp_path, extra):
    """The point mass' axis (core.model.path_angle_of_attack): the rail's, then the path's, or the
    air's with thrust along the air; in a wind, then under a parachute, and in still air."""
    path, (fmu, _) = point_mass_fmus
    if extra:
        path = point_mass_file(tmp_path, extra)
        assert build_model(load_rocket(path)).thrust_along_air
        fmu = build_native_rocket_fmus(path, tmp_path / "fmu", platforms=(host_platform(),))[0]
    for wind, still in ((AXIS_WIND, False), ((0.0, 0.0, 0.0), True)):
        u = Inst(fmu, params={})
        try:
            got = fmu_axis_rows(u, 800, wind)
        finally:
            u.close()
        want = library_axis_rows(RocketParameters(rocket_file=str(path)), 800, wind)
        assert_axis_rows(got, want, point_mass=True, what=(extra, wind))
        if not still and not extra:
            assert max(r[0] for r in want) > 1.0  # the wind's angle of attack: the path is not the air's


# ---------------------------------------------------------------------------------------------
# parameters

PARAMETER_CASES = [
    ("enterprise", {"launch_angle": 75.0}),
    ("enterprise", {"heading": 30.0}),
    ("irec", {"rail_length": 1.0}),
    ("jot-at", {"thrust_scale": 0.9}),
    ("mostly-harmless", {"cd_scale": 1.3}),
    ("intro", {"deflection": True}),  # intro and model give [launch] rod_radius_m
    ("model", {"deflection": True, "launch_angle": 80.0}),
    ("ndrt-2020", {"launch_angle": 80.0, "heading": 120.0, "thrust_scale": 1.05, "cd_scale": 0.9, "method": 3,
                   "dt": 0.05, "rtol": 1e-8}),
]


@pytest.mark.parametrize("preset,changes", PARAMETER_CASES, ids=[f"{p}-{'-'.join(c)}" for p, c in PARAMETER_CASES])
def test_parameters_change_the_flight_as_the_library(rocket, preset, changes):
    got = fmu_flight(rocket, {"preset": preset, **changes})
    want = library_flight(RocketParameters(preset=preset, **changes))
    assert_summary(got, want)
    base = library_flight(RocketParameters(preset=preset))
    assert any(abs(want[k] - base[k]) > 1e-6 * max(1.0, abs(base[k])) for k in SUMMARY), "no change: vacuous"


@pytest.mark.parametrize("name", NATIVE_ROCKET_PARAMETERS)
def test_a_fixed_parameter_set_after_initialization_is_refused(rocket, name):
    value = {"preset": "irec", "frame": 1, "method": 3, "deflection": True}.get(name, 0.5)
    u = Inst(rocket)
    try:
        before = u.outputs()
        get = {"Real": u.f.getReal, "Integer": u.f.getInteger, "Boolean": u.f.getBoolean,
               "String": u.f.getString}[u.types[name]]
        old = get([u.vr[name]])
        line = u.refused(u.set, {name: value})
        assert name in line, line
        assert get([u.vr[name]]) == old  # the value stayed
        assert u.outputs() == before
    finally:
        u.close()


def test_parameters_set_in_initialization_mode_are_taken(rocket):
    u = Inst(rocket, params={"preset": "irec", "launch_angle": 80.0})
    try:
        assert u.f.getString([u.vr["preset"]]) == [b"irec"]
        assert u.f.getReal([u.vr["launch_angle"]]) == [80.0]
        rows = u.run(0.0, 0, 200)  # 10 s
    finally:
        u.close()
    m = RocketModel(RocketParameters(preset="irec", launch_angle=80.0))
    m.do_step(200 * COMM, 0.0, 0.0)
    assert close(rows[-1][0][REAL_OUTPUTS.index("altitude")], m.outputs().altitude)


def test_a_wrong_preset_is_refused_naming_the_allowed_ones(rocket):
    u = Inst(rocket, init=False)
    try:
        line = u.refused(u.set, {"preset": "nope"})
        assert "'nope'" in line and all(p in line for p in preset_names()), line
    finally:
        u.close()


@pytest.mark.parametrize("changes, words", [
    ({"preset": "enterprise", "deflection": True}, ["deflection", "rod_radius_m"]),
    ({"thrust_scale": -1.0}, ["thrust_scale = -1"]), ({"launch_angle": 100.0}, ["launch_angle = 100"]),
    ({"frame": 3}, ["frame = 3"]), ({"method": 0}, ["method = 0"]), ({"dt": math.nan}, ["dt = nan"]),
    ({"cd_scale": 0.0}, ["cd_scale = 0"]), ({"heading": 400.0}, ["heading = 400"]),
    ({"rail_length": -2.0}, ["rail_length = -2"]), ({"rtol": 0.0}, ["rtol = 0"]),
])
def test_bad_parameter_values_are_refused_like_the_library(rocket, changes, words):
    with pytest.raises(Exception, match=words[0].split(" =")[0]):  # the library: ConfigError naming it
        RocketModel(RocketParameters(**changes))
    u = Inst(rocket, init=False)
    try:
        u.f.setupExperiment(startTime=0.0)
        u.f.enterInitializationMode()
        before = len(u.logs)
        statuses = []
        for k, v in changes.items():
            statuses.append(u.status(u.set, {k: v}))
            if statuses[-1]:
                break
        if not any(statuses):  # a combination: refused when it is checked, at exitInitializationMode
            statuses.append(u.status(u.f.exitInitializationMode))
        assert statuses[-1] == 3, statuses
        text = "\n".join(u.logs[before:])
        assert all(w in text for w in words), text
    finally:
        u.close()


def test_a_rocket_fmu_refuses_other_presets_and_takes_its_name(native_ndrt_fmus):
    fmu = native_ndrt_fmus[0]
    ident = read_model_description(str(fmu)).coSimulation.modelIdentifier
    u = Inst(fmu, init=False)
    try:
        line = u.refused(u.set, {"preset": "irec"})
        assert "'irec'" in line and ident in line, line
    finally:
        u.close()
    flights = []
    for name in (ident, "ndrt-2020"):  # its identifier and its rocket's name
        u = Inst(fmu, params={"preset": name})
        try:
            flights.append(u.run(0.0, 0, 100))
        finally:
            u.close()
    assert flights[0] == flights[1]


# ---------------------------------------------------------------------------------------------
# FMU states

def test_get_and_set_fmu_state_replays_bit_identically(rocket):
    u = Inst(rocket, params={"preset": "ndrt-2020"})
    try:
        u.run(0.0, 0, 200)  # to 10 s: powered flight over, coasting
        saved = u.f.getFMUstate()
        first = u.run(0.0, 200, 500)  # past apogee (16.9 s)
        u.f.setFMUstate(saved)
        again = u.run(0.0, 200, 500)
        u.f.freeFMUstate(saved)
    finally:
        u.close()
    assert first == again
    assert first[-1][0][REAL_OUTPUTS.index("apogee_time")] > 0


def test_serialized_state_round_trip_and_into_another_instance(rocket):
    u = Inst(rocket, params={"preset": "irec"})
    v = Inst(rocket, name="same", params={"preset": "irec"})
    w = Inst(rocket, name="other", params={"preset": "enterprise"})
    try:
        u.run(0.0, 0, 100)
        s = u.f.getFMUstate()
        blob = u.f.serializeFMUstate(s)
        u.f.freeFMUstate(s)
        first = u.run(0.0, 100, 300)
        back = u.f.deSerializeFMUstate(blob)
        u.f.setFMUstate(back)
        u.f.freeFMUstate(back)
        assert u.run(0.0, 100, 300) == first
        # another instance with the same parameters continues the same flight from the bytes
        x = v.f.deSerializeFMUstate(bytes(blob))
        v.f.setFMUstate(x)
        v.f.freeFMUstate(x)
        assert v.run(0.0, 100, 300) == first
        # one with other parameters refuses it, naming both (its rocket data is not in the state)
        y = w.f.deSerializeFMUstate(bytes(blob))
        line = w.refused(w.f.setFMUstate, y)
        assert "'irec'" in line and "'enterprise'" in line, line
        w.f.freeFMUstate(y)
        assert u.status(u.f.deSerializeFMUstate, bytes(blob[: len(blob) // 2])) == 3  # truncated
        assert u.status(u.f.deSerializeFMUstate, b"not a state at all") == 3
    finally:
        u.close()
        v.close()
        w.close()


def test_two_instances_are_independent(rocket):
    def alone(params):
        w = Inst(rocket, params=params)
        try:
            return w.run(0.0, 0, 400)
        finally:
            w.close()

    pa, pb = {"preset": "ndrt-2020"}, {"preset": "jot-at", "frame": 1}
    a, b = Inst(rocket, "a", params=pa), Inst(rocket, "b", params=pb)
    ra, rb = [], []
    try:
        for k in range(400):  # interleaved, step by step
            a.f.doStep(k * COMM, COMM)
            ra.append(a.outputs())
            b.f.doStep(k * COMM, COMM)
            rb.append(b.outputs())
        b.refused(b.f.doStep, 0.0, COMM)  # b's error stays b's
        a.f.doStep(400 * COMM, COMM)
    finally:
        a.close()
        b.close()
    assert ra == alone(pa) and rb == alone(pb) and ra != rb


def test_reset_then_rerun_equals_the_first_run(rocket):
    u = Inst(rocket, params={"preset": "mostly-harmless"})
    try:
        first = u.run(0.0, 0, 600)
        u.f.reset()
        # after fmi2Reset the parameters are back at their start values: set them again
        u.f.setupExperiment(startTime=0.0)
        u.f.enterInitializationMode()
        assert u.f.getString([u.vr["preset"]]) == [b"enterprise"]
        u.set({"preset": "mostly-harmless"})
        u.f.exitInitializationMode()
        assert u.run(0.0, 0, 600) == first
        assert first[-1][0][REAL_OUTPUTS.index("apogee")] > 5000.0  # a real flight was replayed
    finally:
        u.close()


# ---------------------------------------------------------------------------------------------
# FMI checks

@pytest.mark.parametrize("t, h, words", [
    (0.0, 0.0, ["communicationStepSize = 0"]), (0.0, -0.05, ["communicationStepSize = -0.05"]),
    (0.0, math.nan, ["communicationStepSize = nan"]), (0.0, math.inf, ["communicationStepSize = inf"]),
    (math.nan, 0.05, ["currentCommunicationPoint = nan"]), (0.3, 0.05, ["currentCommunicationPoint = 0.3"]),
    (-0.05, 0.05, ["currentCommunicationPoint = -0.05"]),
])
def test_bad_do_step_is_refused(rocket, t, h, words):
    u = Inst(rocket)
    try:
        saved = u.f.getFMUstate()
        before = u.outputs()
        line = u.refused(u.f.doStep, t, h)
        assert all(w in line for w in words), line
        assert u.outputs() == before  # nothing moved
        u.f.setFMUstate(saved)  # FMI 2.0's way on after fmi2Error
        u.f.freeFMUstate(saved)
        u.f.doStep(0.0, 0.5)
        assert u.f.getReal([u.vr["altitude"]])[0] > 0.0
    finally:
        u.close()


def test_a_step_past_the_stop_time_is_refused(rocket):
    u = Inst(rocket, stop=0.1)
    try:
        u.f.doStep(0.0, 0.05)
        line = u.refused(u.f.doStep, 0.05, 0.1)
        assert "past stopTime = 0.1" in line, line
    finally:
        u.close()
    u = Inst(rocket, stop=0.1)
    try:
        u.f.doStep(0.0, 0.05)
        u.f.doStep(0.05, 0.05 + 1e-10)  # to the stop time, within its tolerance
        u.refused(u.f.doStep, 0.1 + 1e-10, 0.05)
    finally:
        u.close()


def test_within_the_time_tolerance_a_step_is_taken(rocket):
    u = Inst(rocket)
    try:
        u.f.doStep(0.0, 0.1)
        u.f.doStep(0.1 + 5e-10, 0.1)  # 1e-9 * max(1, |t|) tolerance
        u.refused(u.f.doStep, 0.2 + 5e-9, 0.1)
    finally:
        u.close()


def _instantiate(u: Inst, guid, location, kind=fmi2CoSimulation):
    return u.f.fmi2Instantiate(b"checks", kind, guid, location, byref(u.cb), 0, 0)


@pytest.mark.parametrize("case", ["wrong_guid", "null_guid", "null_location", "http_location", "other_host",
                                  "missing_folder", "unknown_type"])
def test_instantiate_refuses_a_wrong_guid_or_resource_location(rocket, case, tmp_path):
    u = Inst(rocket, instantiate=False)
    md = u.md
    good = Path(u.dir, "resources").as_uri().encode()
    guid, location, kind = {
        "wrong_guid": (b"{not-this-one}", good, fmi2CoSimulation),
        "null_guid": (None, good, fmi2CoSimulation),
        "null_location": (md.guid.encode(), None, fmi2CoSimulation),
        "http_location": (md.guid.encode(), b"http://example.org/resources", fmi2CoSimulation),
        "other_host": (md.guid.encode(), b"file://elsewhere/tmp/resources", fmi2CoSimulation),
        "missing_folder": (md.guid.encode(), (tmp_path / "gone").as_uri().encode(), fmi2CoSimulation),
        "unknown_type": (md.guid.encode(), good, 7),  # neither fmi2ModelExchange nor fmi2CoSimulation
    }[case]
    before = len(u.logs)
    try:
        assert _instantiate(u, guid, location, kind) is None
        errors = [m for m in u.logs[before:] if m.startswith("error: ")]
        assert len(errors) >= 1, u.logs[before:]
    finally:
        u.f.freeLibrary()


def test_instantiate_takes_the_uri_forms(rocket):
    u = Inst(rocket, instantiate=False)
    folder = str(Path(u.dir, "resources"))
    for location in (f"file://localhost{folder}/", f"file:{folder}", Path(folder).as_uri()):
        c = _instantiate(u, u.md.guid.encode(), location.encode())
        assert c is not None, (location, u.logs)
        u.f.fmi2FreeInstance(c)
    u.f.freeLibrary()
