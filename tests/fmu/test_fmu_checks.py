"""FMI checks of the FMUs' binary (src/rocketfmu/fmu/loader.c), through fmpy's low-level API, and
the pressure/temperature outputs.

Before these checks a negative step was accepted with fmi2OK (a host asking for them looped for
ever).  Each refusal is fmi2Error with one logged line naming the values, and changes nothing: a
correct doStep from the instance's time goes on (FMI 2.0 lets a host continue after fmi2Error only
through fmi2SetFMUstate or fmi2Reset; both work too).
"""

import math
from ctypes import byref
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import FMU2Slave, fmi2CoSimulation

from rocketfmu import FlightStepper, build_model, load_preset
from rocketfmu.core.atmosphere import temperature_pressure
from rocketfmu.fmu.master import FmuInstance, _capturing_callbacks
from rocketfmu.rocket import preset_path

TOL = "tolerance 1e-9 * max(1, |t|) + 1e-12 s"


class Fmu:
    """One instance through fmpy's FMU2Slave, its log lines in self.logs."""

    def __init__(self, unzipped, start=0.0, stop=None, instantiate=True):
        self.md, self.unzip = unzipped
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.logs = []
        self.cb = _capturing_callbacks(self.logs)  # referenced while the instance lives
        self.f = FMU2Slave(guid=self.md.guid, unzipDirectory=self.unzip,
                           modelIdentifier=self.md.coSimulation.modelIdentifier, instanceName="checks")
        if instantiate:
            self.f.instantiate(callbacks=self.cb, loggingOn=False)
            self.f.setupExperiment(startTime=start, stopTime=stop)
            self.f.enterInitializationMode()
            self.f.exitInitializationMode()

    def refused(self, fn, *args):
        """fn(*args) must fail with fmi2Error and log exactly one error line: that line."""
        before = len(self.logs)
        with pytest.raises(FMICallException) as e:
            fn(*args)
        assert e.value.status == 3, e.value  # fmi2Error
        new = [m for m in self.logs[before:] if m.startswith("error: logStatusError: ")]
        assert len(new) == 1, self.logs[before:]
        return new[0]

    def altitude(self):
        return self.f.getReal([self.vr["altitude"]])[0]

    def close(self):
        self.f.freeInstance()


def _instance_time(line):
    """The instance's time (s) a refusal names."""
    import re

    return float(re.search(r"this instance's time (\S+) s", line).group(1))


@pytest.fixture(scope="module")
def rocket(rocket_fmu, tmp_path_factory):
    return read_model_description(str(rocket_fmu)), extract(str(rocket_fmu), str(tmp_path_factory.mktemp("r")))


@pytest.fixture(scope="module")
def recovery(recovery_fmu, tmp_path_factory):
    return read_model_description(str(recovery_fmu)), extract(str(recovery_fmu), str(tmp_path_factory.mktemp("c")))


@pytest.mark.parametrize("h, shown", [(-0.05, "-0.05"), (0.0, "= 0 s"), (math.nan, "nan"), (math.inf, "inf")])
def test_a_step_size_not_finite_and_positive_is_refused(rocket, h, shown):
    u = Fmu(rocket)
    try:
        line = u.refused(u.f.doStep, 0.0, h)
        assert "fmi2DoStep refused: communicationStepSize" in line and shown in line and "> 0" in line, line
        assert u.altitude() == 0.0  # nothing moved
        u.f.doStep(0.0, 0.5)  # a good step from the instance's time still works
        assert u.altitude() > 0.0
    finally:
        u.close()


def test_the_recovery_fmu_refuses_a_negative_step_too(recovery):
    u = Fmu(recovery)
    try:
        assert "communicationStepSize = -1 s" in u.refused(u.f.doStep, 0.0, -1.0)
        u.f.doStep(0.0, 0.05)
    finally:
        u.close()


def test_a_step_not_at_the_instance_time_is_refused(rocket):
    u = Fmu(rocket)
    try:
        u.f.doStep(0.0, 0.05)
        u.f.doStep(0.05, 0.05)  # the instance's time is now 0.05 + 0.05
        now = 0.05 + 0.05
        line = u.refused(u.f.doStep, 0.3, 0.05)  # a gap
        assert "currentCommunicationPoint = 0.3 s is not this instance's time 0.1 s" in line and TOL in line, line
        u.refused(u.f.doStep, 0.05, 0.05)  # going back
        u.refused(u.f.doStep, math.nan, 0.05)
        u.refused(u.f.doStep, now + 2e-9, 0.05)  # just past the tolerance (1.001e-9 s at t = 0.1)
        a = u.altitude()
        u.f.doStep(now + 5e-10, 0.05)  # within it: accepted, the host's t + h is the new time
        assert u.altitude() > a
        u.f.doStep(now + 5e-10 + 0.05, 0.05)
    finally:
        u.close()


def test_the_start_time_is_the_first_step_time(rocket):
    u = Fmu(rocket, start=10.0)
    try:
        assert "= 0 s is not this instance's time 10 s" in u.refused(u.f.doStep, 0.0, 0.05)
        u.f.doStep(10.0, 0.05)
    finally:
        u.close()


def test_a_step_past_the_stop_time_is_refused(rocket):
    u = Fmu(rocket, stop=0.1)
    try:
        u.f.doStep(0.0, 0.05)
        line = u.refused(u.f.doStep, 0.05, 0.1)
        assert "ends at 0.15" in line and "past the stopTime 0.1 s" in line and TOL in line, line
        u.f.doStep(0.05, 0.05 + 1e-10)  # to the stop time, within the tolerance
        u.refused(u.f.doStep, 0.1 + 1e-10, 0.05)
    finally:
        u.close()
    free = Fmu(rocket)  # no stop time: the same steps go on
    try:
        for k in range(4):
            free.f.doStep(0.05 * k, 0.05)
    finally:
        free.close()


def test_fmu_states_carry_the_time(rocket):
    u = Fmu(rocket)
    try:
        t = 0.0
        for _ in range(10):
            u.f.doStep(t, 0.05)
            t += 0.05
        saved, at_saved = u.f.getFMUstate(), t
        for _ in range(10):
            u.f.doStep(t, 0.05)
            t += 0.05
        later = u.altitude()
        u.f.setFMUstate(saved)
        assert _instance_time(u.refused(u.f.doStep, t, 0.05)) == pytest.approx(at_saved, abs=1e-12)  # back
        s = at_saved
        for _ in range(10):
            u.f.doStep(s, 0.05)
            s += 0.05
        assert u.altitude() == later
        blob = u.f.serializeFMUstate(saved)  # the time travels in the serialized state as well
        u.f.freeFMUstate(saved)
        restored = u.f.deSerializeFMUstate(blob)
        u.f.setFMUstate(restored)
        assert _instance_time(u.refused(u.f.doStep, t, 0.05)) == pytest.approx(at_saved, abs=1e-12)
        u.f.doStep(at_saved, 0.05)
        u.f.freeFMUstate(restored)
        assert "not a state serialized by this FMU" in u.refused(u.f.deSerializeFMUstate, b"not a state at all")
    finally:
        u.close()


def test_after_a_refusal_reset_or_a_saved_state_go_on(rocket):
    """The FMI 2.0 ways on after fmi2Error: fmi2SetFMUstate to a state saved before, or fmi2Reset."""
    u = Fmu(rocket)
    try:
        saved = u.f.getFMUstate()
        u.f.doStep(0.0, 0.05)
        u.refused(u.f.doStep, 0.05, -0.05)
        u.f.setFMUstate(saved)
        u.f.freeFMUstate(saved)
        u.f.doStep(0.0, 0.05)
        u.refused(u.f.doStep, 7.0, 0.05)
        u.f.reset()
        u.f.setupExperiment(startTime=0.0)
        u.f.enterInitializationMode()
        u.f.exitInitializationMode()
        assert u.altitude() == 0.0
        u.f.doStep(0.0, 0.05)
    finally:
        u.close()


def test_setup_experiment_refuses_bad_times(rocket):
    u = Fmu(rocket, instantiate=False)
    u.f.instantiate(callbacks=u.cb)
    try:
        line = u.refused(u.f.setupExperiment, None, 5.0, 1.0)
        assert "startTime = 5 s, stopTime = 1 s" in line and ">= startTime" in line, line
        u.refused(u.f.setupExperiment, None, math.nan, None)
        u.f.setupExperiment(startTime=0.0, stopTime=1.0)
    finally:
        u.close()


def _instantiate(u, guid, location):
    """fmi2Instantiate with these arguments (bytes or None); the component or None."""
    c = u.f.fmi2Instantiate(b"checks", fmi2CoSimulation, guid, location, byref(u.cb), 0, 0)
    return c


@pytest.mark.parametrize("case", ["wrong_guid", "null_guid", "null_location", "http_location", "other_host",
                                  "missing_folder"])
def test_instantiate_refuses_a_wrong_guid_or_resource_location(rocket, case, tmp_path):
    u = Fmu(rocket, instantiate=False)
    md, unzip = rocket
    good = Path(unzip, "resources").as_uri().encode()
    guid, location, words = {
        "wrong_guid": (b"{not-this-one}", good, ["fmuGUID = '{not-this-one}' is not this FMU's guid", md.guid]),
        "null_guid": (None, good, ["fmuGUID is NULL"]),
        "null_location": (md.guid.encode(), None, ["fmuResourceLocation is NULL"]),
        "http_location": (md.guid.encode(), b"http://example.org/resources", ["'http://example.org/resources'",
                                                                             "not a file: URI"]),
        "other_host": (md.guid.encode(), b"file://elsewhere/tmp/resources", ["names another host"]),
        "missing_folder": (md.guid.encode(), (tmp_path / "gone").as_uri().encode(), ["no folder", str(tmp_path)]),
    }[case]
    try:
        assert _instantiate(u, guid, location) is None
        errors = [m for m in u.logs if m.startswith("error: logStatusError: rocketfmu: fmi2Instantiate refused")]
        assert len(errors) == 1, u.logs
        for w in words:
            assert w in errors[0], (w, errors[0])
    finally:
        u.f.freeLibrary()


def test_instantiate_takes_the_right_guid_and_the_uri_forms(rocket):
    md, unzip = rocket
    folder = str(Path(unzip, "resources"))
    for location in (f"file://localhost{folder}/", f"file:{folder}"):
        u = Fmu(rocket, instantiate=False)
        c = _instantiate(u, md.guid.encode(), location.encode())
        assert c is not None, (location, u.logs)
        u.f.fmi2FreeInstance(c)
        u.f.freeLibrary()


# -- pressure and temperature: US 1976 Table I (NOAA-S/T 76-1562), geometric altitude; T to 6 and p to
# 5 significant figures (rtol 1e-5, 1e-4).  Sites go up to 8000 m (the rocket files' limit); higher
# altitudes (11 000 m geometric = 10 981 m' geopotential) in tests/unit/test_outputs_air.py.
@pytest.mark.parametrize("site, t_ref, p_ref", [(0.0, 288.150, 1.01325e5), (1000.0, 281.651, 8.9876e4),
                                                (5000.0, 255.676, 5.4048e4)])
def test_pressure_and_temperature_outputs_on_the_pad_are_the_standard(rocket_fmu, site, t_ref, p_ref):
    f = FmuInstance(rocket_fmu, "air")
    try:
        f.initialize(0.0, {"preset": "enterprise", "site_elevation": site})
        p, t, h = f.fmu.getReal([f.vr("pressure"), f.vr("temperature"), f.vr("altitude")])
        assert h == 0.0
        assert t == pytest.approx(t_ref, rel=1e-5) and p == pytest.approx(p_ref, rel=1e-4)
    finally:
        f.close()


def test_pressure_and_temperature_are_declared(rocket_fmu):
    v = {x.name: x for x in read_model_description(str(rocket_fmu)).modelVariables}
    names = [x.name for x in read_model_description(str(rocket_fmu)).modelVariables if x.causality == "output"]
    # after every older output (references kept), before the attitude's
    assert names[-5:] == ["pressure", "temperature", "angle_of_attack", "pitch", "yaw"]
    assert v["pressure"].unit == "Pa" and v["temperature"].unit == "K"
    assert "barometer" in v["pressure"].description and v["temperature"].initial == "calculated"


def test_pressure_and_temperature_in_flight_equal_the_library(rocket_fmu):
    r = simulate_fmu(str(rocket_fmu), stop_time=30.0, output_interval=0.05,
                     start_values={"method": 2, "dt": 0.05, "site_elevation": 1400.0},
                     output=["altitude", "pressure", "temperature"])
    assert r["altitude"].max() > 2000.0
    for h, p, t in zip(r["altitude"], r["pressure"], r["temperature"]):
        assert (t, p) == temperature_pressure(1400.0 + h)


def test_weather_flight_reads_the_days_air(rocket_fmu):
    """NDRT 2020 with its launch day's ERA5 file: pressure and temperature are the table's, interpolated
    linearly in geometric altitude (numpy's interp here, an independent formula), and the day's air
    is not the standard's."""
    pytest.importorskip("netCDF4")
    from dataclasses import replace

    nc = Path(__file__).parents[2] / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"
    r = simulate_fmu(str(rocket_fmu), stop_time=30.0, output_interval=0.05,
                     start_values={"rocket_file": str(preset_path("ndrt-2020")), "method": 2, "dt": 0.05,
                                   "atmosphere_file": str(nc)}, output=["altitude", "pressure", "temperature"])
    model = build_model(replace(load_preset("ndrt-2020"), atmosphere_file=nc))
    a = model.atmosphere
    zs = a.z0_m + a.dz_m * np.arange(len(a.pressure_pa))
    z = model.site_elevation_m + r["altitude"]
    assert r["altitude"].max() > 1000.0 and z.max() < a.top_m
    np.testing.assert_allclose(r["pressure"], np.interp(z, zs, a.pressure_pa), rtol=1e-12)
    np.testing.assert_allclose(r["temperature"], np.interp(z, zs, a.temperature_k), rtol=1e-12)
    std_t = np.array([temperature_pressure(v)[0] for v in z])
    assert np.max(np.abs(r["temperature"] - std_t)) > 1.0  # the day's air, not US 1976
    # The stepper's own Outputs at the same points (the FMU is an adapter over it).
    st = FlightStepper(model, "pp", "rk4", 0.05)
    s, _ = st.start()
    s, _ = st.advance(s, 10.0)
    o = st.outputs(s)
    k = int(round(10.0 / 0.05))
    assert r["time"][k] == pytest.approx(10.0)
    assert (o.pressure_pa, o.temperature_k) == pytest.approx((r["pressure"][k], r["temperature"][k]), rel=1e-12)


def test_the_guid_is_checked_where_only_binaries_and_resources_are_unzipped(rocket, tmp_path):
    """fmpy's simulate_fmu unzips binaries/ and resources/ only: the guid then comes from
    resources/rocketfmu_loader.cfg (written at build); without that line, from the modelDescription."""
    import shutil

    md, unzip = rocket
    part = tmp_path / "part"
    for d in ("binaries", "resources"):
        shutil.copytree(Path(unzip, d), part / d)
    cfg = part / "resources" / "rocketfmu_loader.cfg"
    assert f"guid={md.guid}\n" in cfg.read_text()
    for stage in ("cfg", "model_description"):
        if stage == "model_description":  # an older build's cfg: the guid from the modelDescription
            cfg.write_text("".join(line for line in cfg.read_text().splitlines(True) if not line.startswith("guid=")))
            shutil.copy(Path(unzip, "modelDescription.xml"), part / "modelDescription.xml")
        u = Fmu((md, str(part)), instantiate=False)
        location = (part / "resources").as_uri().encode()
        assert _instantiate(u, b"another-guid", location) is None, stage
        assert any("'another-guid' is not this FMU's guid" in m for m in u.logs), (stage, u.logs)
        c = _instantiate(u, md.guid.encode(), location)
        assert c is not None, (stage, u.logs)
        assert not any(m.startswith("warning:") for m in u.logs), u.logs  # the guid was checked
        u.f.fmi2FreeInstance(c)
        u.f.freeLibrary()
