"""The native (C) Recovery FMU: the FMI 2.0 CS API over recovery_model.c, through fmpy's FMU2Slave.

Reference values: rocketfmu.flight.recovery.update / deployed_cd_area (the Python logic the C
model ports) on the same samples, compared with ==.  Every refusal is checked by the status the
call returns and the message the FMU logs.
"""

import ctypes
import math
import random
import re
import shutil
import struct
import subprocess
import zipfile
from ctypes import byref, c_char_p, c_double, c_int, c_size_t, c_void_p, create_string_buffer
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (FMU2Slave, defaultCallbacks, fmi2CallbackFunctions, fmi2CallbackLoggerTYPE, fmi2CoSimulation,
                       fmi2Discard, fmi2DoStepStatus, fmi2Error, fmi2False, fmi2FMUstate, fmi2LastSuccessfulTime,
                       fmi2ModelExchange, fmi2OK, fmi2Terminated, fmi2True)
from fmpy.logging import addLoggerProxy
from fmpy.validation import validate_fmu

from rocketfmu import build_model, load_preset
from rocketfmu.flight.recovery import RecoverySettings, RecoveryState, deployed_cd_area, update
from rocketfmu.flight.simulate import Settings, simulate
from rocketfmu.fmu.master import recovery_from_config
from rocketfmu.fmu.native import description as D
from rocketfmu.fmu.native.build import NATIVE_DIR, build_recovery_fmu
from rocketfmu.fmu.variables import (NATIVE_ROCKET_PARAMETERS, RECOVERY_OUTPUTS, RECOVERY_PARAMETERS,
                                     ROCKET_ATTITUDE_OUTPUTS, ROCKET_INPUTS, ROCKET_OUTPUTS,
                                     ROCKET_PARAMETERS)

STEP = 0.05
VR = {v.name: v.vr for v in D.variables("recovery")}
FIELDS = {n: f for n, _, _, f in RECOVERY_PARAMETERS}  # FMI name -> RecoverySettings field


# ---------------------------------------------------------------------------------------------
# fixtures and a small host

@pytest.fixture(scope="session")
def native_fmu(tmp_path_factory):
    return build_recovery_fmu(tmp_path_factory.mktemp("native_recovery"))


@pytest.fixture(scope="session")
def unpacked(native_fmu, tmp_path_factory):
    d = tmp_path_factory.mktemp("unpacked")
    extract(str(native_fmu), str(d))
    return d, read_model_description(str(native_fmu))


@pytest.fixture(scope="session")
def ndrt_samples():
    """(altitude m, vertical velocity m/s) of the library's NDRT 2020 flight with its parachutes,
    sampled every STEP s (linear interpolation of the simulated series)."""
    cfg = load_preset("ndrt-2020")
    r = simulate(build_model(cfg), Settings(method="rk4", dt_s=STEP), recovery=recovery_from_config(cfg))
    t = np.arange(0.0, float(r.t[-1]), STEP)
    return [(float(a), float(v)) for a, v in zip(np.interp(t, r.t, r.altitude), np.interp(t, r.t, r.vy))]


def status_of(call):
    """The FMI status a call returns (fmpy raises FMICallException above fmi2Warning)."""
    try:
        return call()
    except FMICallException as exc:
        return exc.status


_DEFAULT = object()


class Host:
    """One FMU instance through fmpy's FMU2Slave, with its own logger that keeps the messages."""

    def __init__(self, unzip_dir, md, name="rec", guid=None, uri=_DEFAULT, fmu_type=fmi2CoSimulation, logging_on=False,
                 resources=None, host_memory=True):
        self.messages = []
        self.slave = FMU2Slave(guid=md.guid, unzipDirectory=str(unzip_dir),
                               modelIdentifier=md.coSimulation.modelIdentifier, instanceName=name)
        self.callbacks = fmi2CallbackFunctions()
        self.callbacks.logger = fmi2CallbackLoggerTYPE(self._log)
        if host_memory:  # else NULL: the FMU falls back to calloc/free
            self.callbacks.allocateMemory = defaultCallbacks.allocateMemory
            self.callbacks.freeMemory = defaultCallbacks.freeMemory
        addLoggerProxy(byref(self.callbacks))  # formats the FMU's "%s" + argument for Python
        if uri is _DEFAULT:  # None: a NULL resource location
            uri = Path(resources or Path(unzip_dir, "resources")).as_uri()
        self.c = self.slave.fmi2Instantiate(name.encode("utf-8") if name is not None else None, fmu_type,
                                            (guid or md.guid).encode("utf-8"),
                                            uri.encode("utf-8") if isinstance(uri, str) else uri,
                                            byref(self.callbacks), fmi2False, fmi2True if logging_on else fmi2False)
        self.slave.component = self.c
        self.slave.callbacks = self.callbacks

    def _log(self, env, name, status, category, message):
        self.messages.append((status, category.decode("utf-8"), message.decode("utf-8")))

    def text(self):
        return "\n".join(m for _, _, m in self.messages)

    def start(self, stop=None, params=None):
        s = self.slave
        if params:
            s.setReal([VR[k] for k in params], list(params.values()))
        s.setupExperiment(startTime=0.0, stopTime=stop)
        s.enterInitializationMode()
        s.exitInitializationMode()
        return self

    def outputs(self):
        cd, dt, mt, at = self.slave.getReal([VR["cd_area"], VR["drogue_time"], VR["main_time"], VR["apogee_time"]])
        dd, md = self.slave.getBoolean([VR["drogue_deployed"], VR["main_deployed"]])
        return cd, dt, mt, at, bool(dd), bool(md)

    def step(self, t, alt, vy, h=STEP):
        self.slave.setReal([VR["altitude"], VR["vertical_velocity"]], [alt, vy])
        self.slave.doStep(t, h)
        return self.outputs()

    def free(self):
        if self.c:
            self.slave.fmi2FreeInstance(self.c)
            self.c = None
        self.slave.freeLibrary()


def reference(settings, samples, t0=0.0, state=None):
    """The Python logic on the samples, stepped as a host does (t += STEP): each step's outputs."""
    st, t, out = state or RecoveryState(), t0, []
    for alt, vy in samples:
        st = update(settings, st, t, alt, vy)
        none = -1.0
        out.append((deployed_cd_area(settings, st), none if st.drogue_time_s is None else st.drogue_time_s,
                    none if st.main_time_s is None else st.main_time_s,
                    none if st.apogee_time_s is None else st.apogee_time_s,
                    st.drogue_time_s is not None, st.main_time_s is not None))
        t = t + STEP
    return out


def run(host, samples, t0=0.0):
    t, out = t0, []
    for alt, vy in samples:
        out.append(host.step(t, alt, vy))
        t = t + STEP
    return out


NDRT = RecoverySettings(**{FIELDS[k]: v for k, v in D.NDRT_PARACHUTES.items()})


# ---------------------------------------------------------------------------------------------
# the package

def test_fmu_validates_and_packs_what_fmi_asks(native_fmu, capsys):
    assert validate_fmu(str(native_fmu)) == []
    md = read_model_description(str(native_fmu), validate=True)
    import fmpy

    fmpy.dump(str(native_fmu))
    assert "Co-Simulation" in capsys.readouterr().out
    cs = md.coSimulation
    assert cs.modelIdentifier == "Recovery" and cs.canGetAndSetFMUstate and cs.canSerializeFMUstate
    assert cs.canHandleVariableCommunicationStepSize and not cs.canBeInstantiatedOnlyOncePerProcess
    assert md.guid.startswith("{") and md.guid.endswith("}")
    assert [v.name for v in md.modelVariables] == list(VR)
    for v in md.modelVariables:
        assert v.valueReference == VR[v.name]
        if v.causality == "parameter":
            assert (v.variability, v.initial, float(v.start)) == ("fixed", "exact", D.NDRT_PARACHUTES[v.name])
        elif v.causality == "output":
            assert v.variability == ("continuous" if v.type == "Real" else "discrete")
            assert v.initial == "exact"
    assert [u.variable.name for u in md.outputs] == [n for n, _, _, _ in RECOVERY_OUTPUTS]
    assert all(u.dependencies == [] for u in md.outputs)
    with zipfile.ZipFile(native_fmu) as zf:
        names = sorted(zf.namelist())
        assert names == ["binaries/linux64/Recovery.so", "modelDescription.xml", "resources/rocketfmu-native.txt"]
        assert all((i.external_attr >> 16) & 0o777 == 0o644 for i in zf.infolist())
        res = zf.read("resources/rocketfmu-native.txt").decode("utf-8")
    assert native_fmu.stat().st_mode & 0o777 == 0o644
    keys = dict(line.split("=", 1) for line in res.splitlines() if line and not line.startswith("#"))
    assert keys["guid"] == md.guid and keys["model"] == "Recovery"
    assert keys["interface"] == D.interface_hash("recovery")
    for name, value in D.NDRT_PARACHUTES.items():
        assert struct.unpack(">d", bytes.fromhex(keys[f"start.{name}"]))[0] == value
    assert sorted(keys) == sorted(["guid", "interface", "model"] + [f"start.{n}" for n in D.NDRT_PARACHUTES])


def test_one_binary_serves_every_parachute_set(native_fmu, tmp_path):
    other = build_recovery_fmu(tmp_path, name="Recovery", parachutes={**D.NDRT_PARACHUTES, "drogue_delay": 2.5})
    with zipfile.ZipFile(native_fmu) as a, zipfile.ZipFile(other) as b:
        assert a.read("binaries/linux64/Recovery.so") == b.read("binaries/linux64/Recovery.so")
        assert a.read("resources/rocketfmu-native.txt") != b.read("resources/rocketfmu-native.txt")
    d = tmp_path / "u"
    extract(str(other), str(d))
    h = Host(d, read_model_description(str(other)))
    try:
        h.start()
        assert h.slave.getReal([VR["drogue_delay"]]) == [2.5]
    finally:
        h.free()


def test_all_three_platforms_build_and_export_the_fmi_api(tmp_path):
    from rocketfmu.fmu.native import toolchain

    if not toolchain.have_zig():
        pytest.skip("cross-compiling needs zig (pip install ziglang)")
    fmu = build_recovery_fmu(tmp_path, platforms=("linux64", "win64", "darwin64"))
    assert validate_fmu(str(fmu)) == []
    d = tmp_path / "x"
    extract(str(fmu), str(d))
    header = (Path(__import__("fmpy").__file__).parent / "c-code" / "fmi2Functions.h").read_text()
    api = set(re.findall(r"FMI2_Export\s+fmi2\w+TYPE\s+(fmi2\w+)\s*;", header))
    assert len(api) == 44  # every function fmi2Functions.h declares (CS and ME)
    for plat, ext in (("linux64", ".so"), ("win64", ".dll"), ("darwin64", ".dylib")):
        syms = {s.lstrip("_") for s in toolchain.exported_symbols(d / "binaries" / plat / f"Recovery{ext}", plat)}
        assert api <= syms, plat
        assert not {s for s in syms if s.startswith(("rk_", "model_"))}, plat  # only the FMI API is visible


def test_description_tables():
    rec = D.variables("recovery")
    assert [v.vr for v in rec] == list(range(len(rec)))
    rocket = D.variables("rocket")
    # the lists' order (ROCKET_PARAMETERS), only those NATIVE_ROCKET_PARAMETERS names
    assert [v.name for v in rocket if v.causality == "parameter"] == [
        n for n, _, _, _ in ROCKET_PARAMETERS if n in NATIVE_ROCKET_PARAMETERS]
    assert len(NATIVE_ROCKET_PARAMETERS) == sum(v.causality == "parameter" for v in rocket)
    # the air brakes' input last of all (after the attitude's states: older references stay put)
    assert [v.name for v in rocket if v.causality == "input"] == [n for n, _, _ in ROCKET_INPUTS] + ["airbrake_level"]
    assert rocket[-1].name == "airbrake_level"
    assert [v.name for v in rocket if v.causality == "output"] == [
        n for n, _, _, _ in ROCKET_OUTPUTS + ROCKET_ATTITUDE_OUTPUTS]
    text = D.header_text("rocket")
    for v in rocket:
        assert f"#define VR_{v.name} {v.vr} " in text
    assert f'#define MODEL_INTERFACE "{D.interface_hash("rocket")}"' in text
    assert D.interface_hash("rocket") != D.interface_hash("recovery")
    with pytest.raises(ValueError, match="no start value for the parameter"):
        D.model_description_xml("recovery", model_name="R", model_identifier="R", guid="{x}", description="",
                                parameter_starts={})
    with pytest.raises(ValueError, match="drogue_delay = -1.0 must be a finite number >= 0"):
        D.recovery_resources_text("{x}", {**D.NDRT_PARACHUTES, "drogue_delay": -1.0})


def test_rocket_model_description_validates(tmp_path):
    """The XML the lead's RocketFMU will carry: calculated outputs listed in InitialUnknowns."""
    starts = {"preset": "ndrt-2020", "frame": 1, "method": 2, "dt": 0.01, "rtol": 1e-6, "launch_angle": -1.0,
              "rail_length": -1.0, "heading": -1.0, "deflection": False, "thrust_scale": 1.0, "cd_scale": 1.0}
    xml = D.model_description_xml("rocket", model_name="RocketFMU", model_identifier="RocketFMU", guid=D.new_guid(),
                                  description="test", parameter_starts=starts, output_starts={"landed": False},
                                  stop_time_s=300.0)
    (tmp_path / "modelDescription.xml").write_text(xml, encoding="utf-8")
    assert validate_fmu(str(tmp_path)) == []
    md = read_model_description(str(tmp_path))
    calculated = [v.name for v in md.modelVariables if v.causality == "output" and v.initial == "calculated"]
    # FMI 2.0: the Model Exchange states and their derivatives are initial unknowns too (in order)
    states = [f"state_{i}" for i in range(1, 14)] + [f"der_state_{i}" for i in range(1, 14)]
    unknowns = [u.variable.name for u in md.initialUnknowns]
    assert sorted(unknowns) == sorted(calculated + states) and "landed" not in calculated
    # the outputs' units, the inputs' (m/s, m2, the air brakes' level 1), the derivatives' (kg/s; the
    # axis' 1/s, rad/s2) and the angular velocity's (rad/s)
    assert {u.name for u in md.unitDefinitions} == {u for _, _, u, _ in ROCKET_OUTPUTS if u} | {
        "m/s", "m2", "1", "deg", "kg/s", "1/s", "rad/s", "rad/s2"}
    rad_s2 = next(u for u in md.unitDefinitions if u.name == "rad/s2")
    assert rad_s2.baseUnit.rad == 1 and rad_s2.baseUnit.s == -2
    deg = next(u for u in md.unitDefinitions if u.name == "deg")
    assert deg.baseUnit.rad == 1 and deg.baseUnit.factor == math.pi / 180


# ---------------------------------------------------------------------------------------------
# the logic, against Python

def test_outputs_equal_the_python_logic_on_an_ndrt_flight(unpacked, ndrt_samples):
    d, md = unpacked
    h = Host(d, md).start()
    try:
        got = run(h, ndrt_samples)
    finally:
        h.free()
    want = reference(NDRT, ndrt_samples)
    assert got == want  # exact: the C port, statement for statement
    # Not vacuous: apogee, drogue and main all happen in this flight.
    cd, dt, mt, at, dd, mdp = got[-1]
    assert at > 0 and dt >= at + 1.0 - 1e-12 and mt > dt and dd and mdp and cd == 0.438 + 16.05


def test_outputs_equal_the_python_recovery_fmu(native_fmu, recovery_fmu, ndrt_samples, tmp_path):
    """Both FMUs through the same host loop (fmpy, t += STEP, inputs set before each doStep)."""
    out_names = ["cd_area", "drogue_time", "main_time", "apogee_time"]
    results = []
    for fmu in (native_fmu, recovery_fmu):
        md = read_model_description(str(fmu))
        vr = {v.name: v.valueReference for v in md.modelVariables}
        d = tmp_path / Path(fmu).parent.name
        extract(str(fmu), str(d))
        s = FMU2Slave(guid=md.guid, unzipDirectory=str(d), modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName="cmp")
        s.instantiate()
        try:
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.exitInitializationMode()
            t, rows = 0.0, []
            for alt, vy in ndrt_samples:
                s.setReal([vr["altitude"], vr["vertical_velocity"]], [alt, vy])
                s.doStep(t, STEP)
                rows.append((*s.getReal([vr[n] for n in out_names]),
                             *map(bool, s.getBoolean([vr["drogue_deployed"], vr["main_deployed"]]))))
                t = t + STEP
            results.append(rows)
        finally:
            s.terminate()
            s.freeInstance()
    assert results[0] == results[1]
    assert results[0][-1][2] > 0  # the main opened: the whole logic ran


def test_before_initialization_outputs_are_their_start_values(unpacked):
    d, md = unpacked
    h = Host(d, md)
    try:
        h.slave.setupExperiment(startTime=0.0)
        h.slave.enterInitializationMode()
        assert h.outputs() == (0.0, -1.0, -1.0, -1.0, False, False)
        assert h.outputs() == tuple(D.RECOVERY_OUTPUT_STARTS[k] for k in
                                    ("cd_area", "drogue_time", "main_time", "apogee_time", "drogue_deployed",
                                     "main_deployed"))
    finally:
        h.free()


def test_parameters_set_before_init_are_used(unpacked, ndrt_samples):
    d, md = unpacked
    params = {"drogue_cd_area": 1.5, "drogue_delay": 0.0, "main_cd_area": 0.0, "main_altitude": 300.0,
              "main_delay": 2.0}
    h = Host(d, md).start(params=params)
    try:
        got = run(h, ndrt_samples)
    finally:
        h.free()
    settings = RecoverySettings(**{FIELDS[k]: v for k, v in params.items()})
    assert got == reference(settings, ndrt_samples)
    assert got[-1][5] is False  # no main: main_cd_area 0


@pytest.mark.parametrize("setup, expect_events", [
    (lambda h: None, False),                                                         # loggingOn false
    (lambda h: h.slave.fmi2SetDebugLogging(h.c, fmi2True, 1, (c_char_p * 1)(b"logEvents")), True),
    (lambda h: h.slave.fmi2SetDebugLogging(h.c, fmi2True, 1, (c_char_p * 1)(b"logStatusError")), False),
    (lambda h: h.slave.fmi2SetDebugLogging(h.c, fmi2True, 0, None), True),              # every category
    (lambda h: h.slave.fmi2SetDebugLogging(h.c, fmi2True, 1, (c_char_p * 1)(b"logAll")), True),
    (lambda h: (h.slave.fmi2SetDebugLogging(h.c, fmi2True, 0, None),
                h.slave.fmi2SetDebugLogging(h.c, fmi2False, 1, (c_char_p * 1)(b"logEvents")),
                h.slave.fmi2SetDebugLogging(h.c, fmi2False, 1, (c_char_p * 1)(b"logAll"))), False),
])
def test_events_logged_only_when_their_category_is_on(unpacked, ndrt_samples, setup, expect_events):
    d, md = unpacked
    h = Host(d, md)
    try:
        setup(h)
        h.start()
        got = run(h, ndrt_samples)
    finally:
        h.free()
    events = [(st, cat, m) for st, cat, m in h.messages if cat == "logEvents"]
    if expect_events:
        cd, dt, mt, at, _, _ = got[-1]
        assert [m for _, _, m in events] == [f"Recovery: apogee detected at t = {at!r} s",
                                             f"Recovery: drogue deployed at t = {dt!r} s",
                                             next(m for _, _, m in events if "below main_altitude" in m),
                                             f"Recovery: main deployed at t = {mt!r} s"]
        assert all(st == fmi2OK for st, _, _ in events)
    else:
        assert h.messages == []


def test_logging_on_at_instantiation_logs_events(unpacked, ndrt_samples):
    d, md = unpacked
    h = Host(d, md, logging_on=True).start()
    try:
        run(h, ndrt_samples)
    finally:
        h.free()
    assert sum(cat == "logEvents" for _, cat, _ in h.messages) == 4


def test_two_instances_run_independently(unpacked, ndrt_samples):
    d, md = unpacked
    a = Host(d, md, name="a").start()
    b = Host(d, md, name="b").start(params={"drogue_delay": 3.0})
    try:
        t, got_a, got_b = 0.0, [], []
        for alt, vy in ndrt_samples:  # interleaved
            got_a.append(a.step(t, alt, vy))
            got_b.append(b.step(t, alt, vy))
            t = t + STEP
        status_of(lambda: b.slave.setReal([VR["altitude"]], [float("nan")]))  # b's error stays b's
        assert a.step(t, 0.0, -5.0)[0] == 0.438 + 16.05
    finally:
        a.free()
        b.free()
    assert got_a == reference(NDRT, ndrt_samples)
    assert got_b == reference(RecoverySettings(**{**NDRT.__dict__, "drogue_delay_s": 3.0}), ndrt_samples)
    assert got_a != got_b
    assert "altitude = nan" in b.text() and a.text() == ""


def test_works_without_the_hosts_memory_functions(unpacked, ndrt_samples):
    d, md = unpacked
    h = Host(d, md, host_memory=False).start()
    try:
        assert run(h, ndrt_samples[:300]) == reference(NDRT, ndrt_samples[:300])
        st = h.slave.getFMUstate()
        h.slave.setFMUstate(st)
        h.slave.freeFMUstate(st)
    finally:
        h.free()


def test_package_fmu_refuses_bad_input_and_leaves_the_old_file(tmp_path, native_fmu):
    from rocketfmu.core.errors import ConfigError
    from rocketfmu.fmu.native.build import package_fmu

    out = tmp_path / "X.fmu"
    out.write_bytes(b"old")
    lib = tmp_path / "lib.so"
    lib.write_bytes(b"\x7fELF")
    with pytest.raises(ConfigError, match="no such file"):
        package_fmu(out, "X", "<x/>", {"linux64": lib}, {"data.txt": tmp_path / "missing.txt"})
    with pytest.raises(ConfigError, match="relative path inside resources"):
        package_fmu(out, "X", "<x/>", {"linux64": lib}, {"../escape.txt": b"x"})
    with pytest.raises(ConfigError, match="must be a C identifier"):
        package_fmu(out, "not an id", "<x/>", {"linux64": lib}, {})
    assert out.read_bytes() == b"old" and sorted(p.name for p in tmp_path.iterdir()) == ["X.fmu", "lib.so"]
    package_fmu(out, "X", "<x/>", {"linux64": lib}, {"sub/data.txt": "é", "raw.bin": b"\0\1"})
    with zipfile.ZipFile(out) as zf:
        assert sorted(zf.namelist()) == ["binaries/linux64/X.so", "modelDescription.xml", "resources/raw.bin",
                                         "resources/sub/data.txt"]
        assert zf.read("resources/sub/data.txt") == "é".encode()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["X.fmu", "lib.so"]  # no temporary left


def test_state_save_restore_and_serialize_round_trip(unpacked, ndrt_samples):
    d, md = unpacked
    h = Host(d, md).start()
    other = Host(d, md, name="other")
    try:
        k = 200  # before apogee (about 15 s) : the logic's memory (t_prev, vy_prev) matters
        first = run(h, ndrt_samples[:k])
        t_k = 0.0
        for _ in range(k):
            t_k = t_k + STEP
        saved = h.slave.getFMUstate()
        rest = run(h, ndrt_samples[k:], t0=t_k)
        assert first + rest == reference(NDRT, ndrt_samples)
        h.slave.setFMUstate(saved)
        assert h.slave.getRealStatus(fmi2LastSuccessfulTime) == t_k
        assert run(h, ndrt_samples[k:], t0=t_k) == rest
        blob = h.slave.serializeFMUstate(saved)
        # Another instance, still instantiated, takes the whole state (time, FMI state included).
        state2 = other.slave.deSerializeFMUstate(blob)
        other.slave.setFMUstate(state2)
        assert run(other, ndrt_samples[k:], t0=t_k) == rest
        # Reusing a state: getFMUstate into an existing one overwrites it.
        h.slave.fmi2GetFMUstate(h.c, byref(saved))
        assert h.slave.serializeFMUstate(saved) != blob
        other.slave.freeFMUstate(state2)
        assert state2.value is None  # *state = NULL
        other.slave.freeFMUstate(state2)  # NULL-safe
        h.slave.freeFMUstate(saved)
    finally:
        h.free()
        other.free()


def test_corrupted_or_truncated_states_are_refused(unpacked):
    d, md = unpacked
    h = Host(d, md).start()
    try:
        h.step(0.0, 10.0, 5.0)
        saved = h.slave.getFMUstate()
        blob = bytearray(h.slave.serializeFMUstate(saved))
        h.slave.freeFMUstate(saved)
        cases = {
            "truncated": (bytes(blob[:-1]), "truncated"),
            "header only part": (bytes(blob[:20]), "fewer than the 96"),
            "flipped payload byte": (bytes(blob[:-8]) + bytes([blob[-8] ^ 1]) + bytes(blob[-7:]), "checksum"),
            "wrong magic": (b"X" + bytes(blob[1:]), "state marker"),
            "other interface": (bytes(blob[:16]) + b"0" * 64 + bytes(blob[80:]), "another build"),
            "padded": (bytes(blob) + b"\0", "truncated or padded"),
        }
        for label, (data, words) in cases.items():
            fresh = Host(d, md, name=label)
            try:
                state = fmi2FMUstate()
                buf = create_string_buffer(data, size=len(data))
                st = status_of(lambda: fresh.slave.fmi2DeSerializeFMUstate(fresh.c, buf, len(data), byref(state)))
                assert st == fmi2Error, label
                assert words in fresh.text(), (label, fresh.text())
                assert state.value is None
            finally:
                fresh.free()
    finally:
        h.free()


def test_reset_returns_to_the_instantiated_state(unpacked, ndrt_samples):
    d, md = unpacked
    h = Host(d, md).start(params={"drogue_delay": 4.0})
    try:
        run(h, ndrt_samples[:400])
        h.slave.reset()  # instantiated again: setupExperiment allowed, parameters back at their starts
        h.start()
        assert h.slave.getReal([VR["drogue_delay"]]) == [1.0]
        assert run(h, ndrt_samples) == reference(NDRT, ndrt_samples)
        h.slave.terminate()
        h.slave.reset()
        h.start()
        assert h.outputs() == (0.0, -1.0, -1.0, -1.0, False, False)
    finally:
        h.free()


def test_status_queries(unpacked):
    d, md = unpacked
    h = Host(d, md).start()
    try:
        h.step(0.0, 1.0, 1.0)
        h.step(STEP, 1.0, 1.0)
        assert h.slave.getRealStatus(fmi2LastSuccessfulTime) == 0.0 + STEP + STEP
        assert h.slave.getBooleanStatus(fmi2Terminated) is False
        assert status_of(lambda: h.slave.getStatus(fmi2DoStepStatus)) == fmi2Discard
        assert "fmi2DoStep never returns fmi2Pending" in h.text()
        h.step(0.1, 1.0, 1.0)  # discard changed no state
        h.slave.terminate()
        assert h.slave.getRealStatus(fmi2LastSuccessfulTime) == 0.1 + STEP  # the host's t + h
        assert h.outputs()[0] == 0.0  # outputs readable after terminate
    finally:
        h.free()


# ---------------------------------------------------------------------------------------------
# refusals: instantiation

def instantiate_fails(unpacked, words, **kw):
    d, md = unpacked
    h = Host(d, md, **kw)
    try:
        assert h.c is None, f"instantiated, expected a refusal saying {words!r}"
        text = h.text()
        assert all(e == fmi2Error for e, _, _ in h.messages) and h.messages
        for w in [words] if isinstance(words, str) else words:
            assert w in text, (w, text)
    finally:
        h.free()


def test_wrong_guid_refused(unpacked):
    instantiate_fails(unpacked, ["fmuGUID '{not-this}' differs", "different builds"], guid="{not-this}")


def test_unknown_fmu_type_refused(unpacked):
    """Model Exchange and Co-Simulation are both this FMU's (tests/fmu/test_native_me.py); another type is not."""
    instantiate_fails(unpacked, "fmuType = 7 refused", fmu_type=7)


@pytest.mark.parametrize("name", ["", None])
def test_empty_or_null_instance_name_refused(unpacked, name):
    instantiate_fails(unpacked, "non-empty name", name=name)


@pytest.mark.parametrize("uri, words", [
    (b"", "NULL or empty"),
    (None, "NULL or empty"),
    ("http://example.com/resources", "not a file: URI"),
    ("file:relative/resources", "not an absolute file: URI"),
    ("file://otherhost/tmp/resources", "names the host 'otherhost'"),
    ("file:///tmp/bad%zzescape", "malformed percent-escape"),
    ("file:///tmp/a%00b", "%00"),
    ("file:///tmp/res?x=1", "query or fragment"),
    # '%' in the message must reach the host as written (the message is a "%s" argument)
    ("file:///no/such%20folder/res%25ources", ["no/such%20folder/res%25ources", "/no/such folder/res%ources",
                                              "does not exist"]),
])
def test_bad_resource_locations_refused(unpacked, uri, words):
    instantiate_fails(unpacked, words, uri=uri)


def test_resource_location_that_is_a_file_or_lacks_the_file_refused(unpacked, tmp_path):
    f = tmp_path / "afile"
    f.write_text("x")
    instantiate_fails(unpacked, "is not a folder", uri=f.as_uri())
    empty = tmp_path / "empty"
    empty.mkdir()
    instantiate_fails(unpacked, ["rocketfmu-native.txt: cannot be opened", "cannot read the resources"],
                      uri=empty.as_uri())


def test_resources_of_another_interface_refused(unpacked, tmp_path):
    d, _ = unpacked
    res = tmp_path / "res"
    shutil.copytree(Path(d, "resources"), res)
    p = res / "rocketfmu-native.txt"
    p.write_text(p.read_text().replace(D.interface_hash("recovery"), "0" * 64))
    instantiate_fails(unpacked, "resources written for another build", uri=res.as_uri())


@pytest.mark.parametrize("edit, words", [
    (lambda t: t.replace("model=Recovery", "model=RocketFMU"), "this binary is the Recovery model"),
    (lambda t: "\n".join(ln for ln in t.splitlines() if not ln.startswith("start.main_delay")),
     "key 'start.main_delay' is missing"),
    (lambda t: t.replace("start.drogue_delay=3ff0000000000000", "start.drogue_delay=1.0"),
     "start.drogue_delay=1.0 is not a double as 16 hex digits"),
    (lambda t: t.replace("start.drogue_delay=3ff0000000000000", "start.drogue_delay=bff0000000000000"),
     "drogue_delay_s = -1.0 must be a finite number >= 0"),
    (lambda t: t + "guid=again\n", "key 'guid' given twice"),
    (lambda t: t + "no equals sign\n", "is not key=value"),
])
def test_malformed_resources_refused(unpacked, tmp_path, edit, words):
    d, _ = unpacked
    res = tmp_path / "res"
    shutil.copytree(Path(d, "resources"), res)
    p = res / "rocketfmu-native.txt"
    text = p.read_text()
    assert "start.drogue_delay=3ff0000000000000" in text  # 1.0 as hex, the edits' anchor
    p.write_text(edit(text))
    instantiate_fails(unpacked, words, uri=res.as_uri())


def test_resource_location_forms_accepted(unpacked, tmp_path):
    d, md = unpacked
    folder = tmp_path / "with space é" / "resources"
    shutil.copytree(Path(d, "resources"), folder)
    p = str(folder)
    forms = [folder.as_uri(), folder.as_uri() + "/", "file://" + p, "file:" + p, "file:" + p + "//",
             "file://localhost" + p, "file://LOCALHOST" + p + "/", "FILE://" + p,
             "file://" + p.replace(" ", "%20").replace("é", "%C3%A9")]
    for uri in forms:
        h = Host(d, md, uri=uri)
        try:
            assert h.c is not None, (uri, h.text())
            h.start()
            assert h.step(0.0, 1.0, 1.0)[0] == 0.0
        finally:
            h.free()


# ---------------------------------------------------------------------------------------------
# refusals: steps, values, states

def started(unpacked, **kw):
    d, md = unpacked
    return Host(d, md).start(**kw)


def refused(h, call, words):
    assert status_of(call) == fmi2Error
    text = h.text()
    for w in [words] if isinstance(words, str) else words:
        assert w in text, (w, text)
    # fmi2Error puts the instance in the error state: the next step is refused, saying so
    assert status_of(lambda: h.slave.fmi2DoStep(h.c, 0.0, STEP, fmi2True)) == fmi2Error
    assert "fmi2DoStep: not allowed in state error" in h.text()


@pytest.mark.parametrize("h_s, words", [(0.0, "communicationStepSize = 0.0 must be finite and > 0"),
                                        (-0.05, "communicationStepSize = -0.05"),
                                        (math.nan, "communicationStepSize = nan"),
                                        (math.inf, "communicationStepSize = inf")])
def test_bad_step_sizes_refused(unpacked, h_s, words):
    h = started(unpacked)
    try:
        refused(h, lambda: h.slave.fmi2DoStep(h.c, 0.0, h_s, fmi2True), words)
    finally:
        h.free()


def test_wrong_communication_point_refused(unpacked):
    h = started(unpacked)
    try:
        h.step(0.0, 1.0, 1.0)
        h.step(STEP + 1e-12, 1.0, 1.0)  # within the tolerance 1e-9 * max(1, |t|)
        refused(h, lambda: h.slave.fmi2DoStep(h.c, 0.2, STEP, fmi2True),
                ["currentCommunicationPoint = 0.2 differs from the FMU's time", "1e-9 * max(1, |time|)"])
    finally:
        h.free()


def test_step_past_stop_time_refused(unpacked):
    h = started(unpacked, stop=0.1)
    try:
        h.step(0.0, 1.0, 1.0)
        h.step(STEP, 1.0, 1.0)  # ends at 0.1 (0.05 + 0.05 = 0.1 exactly? within the tolerance anyway)
        refused(h, lambda: h.slave.fmi2DoStep(h.c, STEP + STEP, STEP, fmi2True),
                ["the step would end at 0.15000000000000002, past stopTime = 0.1", "1e-9 * max(1, |stopTime|)"])
    finally:
        h.free()


def test_fixed_parameter_after_initialization_refused(unpacked):
    h = started(unpacked)
    try:
        refused(h, lambda: h.slave.setReal([VR["main_altitude"]], [100.0]),
                "main_altitude = 100.0 refused: a fixed parameter cannot be set after initialization")
    finally:
        h.free()


@pytest.mark.parametrize("value, words", [(-1.0, "recovery: drogue_cd_area_m2 = -1.0 must be a finite number >= 0"),
                                          (math.nan, "drogue_cd_area_m2 = nan must be"),
                                          (math.inf, "drogue_cd_area_m2 = inf must be")])
def test_invalid_parameter_refused_with_the_python_message(unpacked, value, words):
    d, md = unpacked
    h = Host(d, md)
    try:
        assert status_of(lambda: h.slave.setReal([VR["drogue_cd_area"]], [value])) == fmi2Error
        assert words in h.text()
        # As RecoverySettings.problems says it:
        assert RecoverySettings(drogue_cd_area_m2=value).problems()[0] in h.text()
    finally:
        h.free()


@pytest.mark.parametrize("name", ["altitude", "vertical_velocity"])
@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_inputs_refused(unpacked, name, value):
    h = started(unpacked)
    try:
        refused(h, lambda: h.slave.setReal([VR[name]], [value]), f"{name} = {value!r} refused: an input must be finite")
    finally:
        h.free()


@pytest.mark.parametrize("call, words", [
    (lambda s: s.setReal([VR["cd_area"]], [1.0]), "cd_area is an output; it cannot be set"),
    (lambda s: s.setBoolean([VR["main_deployed"]], [True]), "main_deployed is an output"),
    (lambda s: s.getReal([99]), "no variable has valueReference 99"),
    (lambda s: s.getInteger([VR["cd_area"]]), "cd_area (valueReference 7) is not a Integer"),
    (lambda s: s.getBoolean([VR["cd_area"]]), "is not a Boolean"),
    (lambda s: s.getString([VR["altitude"]]), "is not a String"),
    (lambda s: s.fmi2GetReal(s.component, None, 2, (c_double * 2)()), "fmi2GetReal: vr is NULL with 2 values"),
    (lambda s: s.fmi2SetReal(s.component, (ctypes.c_uint * 1)(5), 1, None), "fmi2SetReal: value is NULL"),
    (lambda s: s.fmi2GetFMUstate(s.component, None), "fmi2GetFMUstate: FMUstate is NULL"),
    (lambda s: s.fmi2SetFMUstate(s.component, None), "fmi2SetFMUstate: FMUstate is NULL"),
    (lambda s: s.fmi2SetDebugLogging(s.component, fmi2True, 1, (c_char_p * 1)(b"logNothing")),
     "unknown log category 'logNothing'"),
    (lambda s: s.fmi2GetDirectionalDerivative(s.component, None, 0, None, 0, None, None),
     "providesDirectionalDerivative = false"),
    (lambda s: s.fmi2SetRealInputDerivatives(s.component, (ctypes.c_uint * 1)(5), 1, (c_int * 1)(1),
                                              (c_double * 1)(1.0)), "canInterpolateInputs = false"),
    (lambda s: s.fmi2CancelStep(s.component), "fmi2CancelStep: not allowed in state stepComplete"),
])
def test_bad_calls_refused(unpacked, call, words):
    h = started(unpacked)
    try:
        refused(h, lambda: call(h.slave), words)
    finally:
        h.free()


def test_empty_transfers_with_null_arrays_are_fine(unpacked):
    h = started(unpacked)
    try:
        s = h.slave
        assert s.fmi2GetReal(h.c, None, 0, None) == fmi2OK
        assert s.fmi2SetReal(h.c, None, 0, None) == fmi2OK
        assert s.fmi2GetBoolean(h.c, None, 0, None) == fmi2OK
        assert s.fmi2SetString(h.c, None, 0, None) == fmi2OK
        assert s.fmi2SetDebugLogging(h.c, fmi2True, 0, None) == fmi2OK
        assert h.messages == []
    finally:
        h.free()


def test_model_exchange_functions_refused(unpacked):
    h = started(unpacked)
    try:
        f = h.slave.dll.fmi2SetTime
        f.argtypes, f.restype = [c_void_p, c_double], c_int
        assert f(h.c, 1.0) == fmi2Error
        assert "fmi2SetTime: a Model Exchange function; this instance was instantiated as fmi2CoSimulation" \
            in h.text()
    finally:
        h.free()


# The calls a fresh (instantiated) instance must refuse, each naming the call and the state.
@pytest.mark.parametrize("call, fn, state", [
    (lambda s: s.fmi2DoStep(s.component, 0.0, STEP, fmi2True), "fmi2DoStep", "instantiated"),
    (lambda s: s.fmi2ExitInitializationMode(s.component), "fmi2ExitInitializationMode", "instantiated"),
    (lambda s: s.getReal([VR["cd_area"]]), "fmi2GetReal", "instantiated"),
    (lambda s: s.fmi2Terminate(s.component), "fmi2Terminate", "instantiated"),
    (lambda s: s.getRealStatus(fmi2LastSuccessfulTime), "fmi2GetRealStatus", "instantiated"),
])
def test_wrong_state_calls_refused_when_instantiated(unpacked, call, fn, state):
    d, md = unpacked
    h = Host(d, md)
    try:
        assert status_of(lambda: call(h.slave)) == fmi2Error
        assert f"{fn}: not allowed in state {state} (allowed in: " in h.text()
        # now in error: only reset (or a saved state) brings it back
        assert status_of(lambda: h.slave.fmi2EnterInitializationMode(h.c)) == fmi2Error
        assert "fmi2EnterInitializationMode: not allowed in state error" in h.text()
        h.slave.reset()
        h.start()
        assert h.step(0.0, 1.0, 1.0)[0] == 0.0
    finally:
        h.free()


@pytest.mark.parametrize("call, fn, state", [
    (lambda s: s.fmi2SetupExperiment(s.component, 0, 0.0, 0.0, 0, 0.0), "fmi2SetupExperiment", "stepComplete"),
    (lambda s: s.fmi2EnterInitializationMode(s.component), "fmi2EnterInitializationMode", "stepComplete"),
    (lambda s: s.fmi2ExitInitializationMode(s.component), "fmi2ExitInitializationMode", "stepComplete"),
])
def test_wrong_state_calls_refused_after_initialization(unpacked, call, fn, state):
    h = started(unpacked)
    try:
        refused(h, lambda: call(h.slave), f"{fn}: not allowed in state {state}")
    finally:
        h.free()


def test_terminated_refuses_steps_and_sets(unpacked):
    h = started(unpacked)
    try:
        h.slave.terminate()
        assert status_of(lambda: h.slave.setReal([VR["altitude"]], [1.0])) == fmi2Error
        assert "fmi2SetReal: not allowed in state terminated" in h.text()
    finally:
        h.free()


def test_a_saved_state_recovers_from_error(unpacked, ndrt_samples):
    h = started(unpacked)
    try:
        saved = h.slave.getFMUstate()
        assert status_of(lambda: h.slave.fmi2DoStep(h.c, 5.0, STEP, fmi2True)) == fmi2Error
        h.slave.setFMUstate(saved)  # allowed in error; back to stepComplete at t = 0
        assert run(h, ndrt_samples) == reference(NDRT, ndrt_samples)
        h.slave.freeFMUstate(saved)
    finally:
        h.free()


def test_free_instance_null_safe(unpacked):
    d, md = unpacked
    h = Host(d, md)
    try:
        h.slave.fmi2FreeInstance(None)  # no crash
        assert h.slave.fmi2GetVersion() == b"2.0" and h.slave.fmi2GetTypesPlatform() == b"default"
    finally:
        h.free()


# ---------------------------------------------------------------------------------------------
# resources.c on its own: the URI forms (both platforms' rules) and Python's float repr

@pytest.fixture(scope="module")
def resources_lib(tmp_path_factory):
    gcc = shutil.which("gcc") or shutil.which("cc")
    if not gcc:
        pytest.skip("no C compiler")
    d = tmp_path_factory.mktemp("reslib")
    stub = d / "stub.c"
    stub.write_text('#include "model.h"\nvoid rk_logf(const RkLogger *lg, int s, const char *c, const char *f, ...)'
                    ' { (void)lg; (void)s; (void)c; (void)f; }\n')
    out = d / "libres.so"
    subprocess.run([gcc, "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", f"-I{NATIVE_DIR}",
                    str(NATIVE_DIR / "resources.c"), str(stub), "-o", str(out), "-lm"], check=True)
    lib = ctypes.CDLL(str(out))
    lib.rk_uri_to_path.argtypes = [c_char_p, c_int, c_char_p, c_size_t]
    lib.rk_uri_to_path.restype = c_void_p
    lib.rk_format_double.argtypes = [c_double, c_char_p, c_size_t]
    lib.free.argtypes = [c_void_p]
    return lib


def uri_to_path(lib, uri, windows):
    why = create_string_buffer(1200)
    p = lib.rk_uri_to_path(uri.encode("utf-8"), windows, why, len(why))
    if not p:
        return None, why.value.decode("utf-8")
    out = ctypes.string_at(p).decode("utf-8")
    lib.free(p)
    return out, ""


@pytest.mark.parametrize("uri, windows, path", [
    ("file:///abs/path", 0, "/abs/path"),
    ("file:/abs/path", 0, "/abs/path"),
    ("file://localhost/abs/path", 0, "/abs/path"),
    ("file:///abs/path/", 0, "/abs/path"),
    ("file:///with%20space/%C3%A9t%C3%A9", 0, "/with space/été"),
    ("file:///raw space/été/", 0, "/raw space/été"),
    ("file:///", 0, "/"),
    ("file:///C:/dir/res", 1, "C:/dir/res"),
    ("file:///C:/dir/res/", 1, "C:/dir/res"),
    ("file:/C:/dir/res", 1, "C:/dir/res"),
    ("file://localhost/c:/Program%20Files/res", 1, "c:/Program Files/res"),
    ("file:///C|/dir", 1, "C:/dir"),
    ("file:///C:/", 1, "C:/"),
    ("file:///C:", 1, "C:/"),
    ("file://server/share/res", 1, "//server/share/res"),
    ("file:///C:/dir/res", 0, "/C:/dir/res"),  # on POSIX that is a path like any other
])
def test_uri_forms(resources_lib, uri, windows, path):
    assert uri_to_path(resources_lib, uri, windows) == (path, "")


def test_uri_to_path_agrees_with_pathlib_as_uri(resources_lib, tmp_path):
    for name in ["a b", "été", "100%", "x#y", "q?z", "semi;colon", "日本"]:
        p = tmp_path / name / "resources"
        assert uri_to_path(resources_lib, p.as_uri(), 0) == (str(p), "")


def test_format_double_is_python_repr(resources_lib):
    rng = random.Random(1)
    values = [0.0, -0.0, 1.0, -1.0, 0.1, 0.438, 16.05, 167.64, 1e-5, 1e-4, 1e15, 1e16, 123456789012345678.0,
              1.5e300, 5e-324, 2.0 ** 0.5, math.nan, math.inf, -math.inf, 0.15000000000000002]
    values += [struct.unpack("<d", struct.pack("<Q", rng.getrandbits(64)))[0] for _ in range(2000)]
    values += [rng.uniform(-1e4, 1e4) for _ in range(2000)] + [float(rng.randint(-10**6, 10**6)) for _ in range(200)]
    buf = create_string_buffer(32)
    for x in values:
        resources_lib.rk_format_double(x, buf, len(buf))
        assert buf.value.decode() == repr(x), x
