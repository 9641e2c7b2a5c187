"""RocketFMU in 3-D: wind inputs, site and weather parameters, east/north outputs."""

import math

import pytest
from fmpy import read_model_description, simulate_fmu

from rocketfmu import build_model, load_preset
from rocketfmu.environment import Profile, write_profile_csv
from rocketfmu.fmu.master import FmuError, FmuInstance
from rocketfmu.rocket import preset_path
from rocketfmu.flight.simulate import Settings, simulate


def test_new_variables_are_declared(rocket_fmu):
    v = {x.name: x for x in read_model_description(str(rocket_fmu)).modelVariables}
    for name, unit in (("wind_east", "m/s"), ("wind_north", "m/s")):
        assert v[name].causality == "input" and v[name].unit == unit
    for name in ("heading", "latitude", "longitude", "launch_time", "atmosphere_file"):
        assert v[name].causality == "parameter" and v[name].variability == "fixed", name
    assert v["launch_time"].type == "String" and v["atmosphere_file"].type == "String"
    for name in ("east", "north"):
        assert v[name].causality == "output" and v[name].unit == "m"


def _fly(fmu_path, params, inputs, t_end=40.0, step=0.01):
    f = FmuInstance(fmu_path, "wind")
    try:
        f.initialize(0.0, params)
        f.fmu.setReal([f.vr(k) for k in inputs], list(inputs.values()))
        names = ["x", "altitude", "east", "north"]
        t, n = 0.0, 0
        while t < t_end - 1e-12:
            f.fmu.doStep(t, step)
            n += 1
            t = n * step
        return dict(zip(names, f.fmu.getReal([f.vr(k) for k in names])))
    finally:
        f.close()


def test_wind_inputs_and_heading_equal_the_library(rocket_fmu):
    """A 6 m/s wind towards the east on enterprise launched towards the north-east: the FMU's
    east/north outputs are the library's, step for step (rk4, communication step = dt)."""
    params = {"preset": "enterprise", "method": 2, "dt": 0.01, "heading": 45.0}
    got = _fly(rocket_fmu, params, {"wind_east": 6.0, "wind_north": 0.0})
    from dataclasses import replace

    m = replace(build_model(load_preset("enterprise")), heading_rad=math.radians(45.0))
    lib = simulate(m, Settings(method="rk4", dt_s=0.01), wind_east_m_s=6.0)
    i = int(round(40.0 / 0.01))
    k = min(range(len(lib.t)), key=lambda j: abs(lib.t[j] - 40.0))
    assert abs(lib.t[k] - 40.0) < 1e-9 or lib.summary.landing_time_s < 40.0, i
    for name, arr in (("east", lib.east), ("north", lib.north), ("altitude", lib.altitude)):
        assert got[name] == pytest.approx(float(arr[k]), rel=1e-9, abs=1e-9), name
    assert got["east"] > got["north"]  # pushed east of the north-east line


def test_atmosphere_file_parameter_reads_a_csv_profile(rocket_fmu, tmp_path):
    """A CSV profile (standard library only: any host's Python reads it) changes the flight as it
    changes the library's."""
    z = [0.0, 1000.0, 3000.0, 6000.0]
    std = [__import__("rocketfmu.core.atmosphere", fromlist=["x"]).standard_atmosphere(v) for v in z]
    hot = Profile(tuple(z), tuple(s[0] + 15.0 for s in std), tuple(s[1] for s in std), (3.0,) * 4, (0.0,) * 4,
                  "a hot day")
    f = write_profile_csv(hot, tmp_path / "hot.csv")
    r = simulate_fmu(str(rocket_fmu), stop_time=60.0, output_interval=0.01,
                     start_values={"method": 2, "dt": 0.01, "atmosphere_file": str(f)}, output=["apogee", "east"])
    from dataclasses import replace

    cfg = replace(load_preset("enterprise"), atmosphere_file=f)
    lib = simulate(build_model(cfg), Settings(method="rk4", dt_s=0.01))
    assert r["apogee"][-1] == pytest.approx(lib.summary.apogee_m, rel=1e-9)
    base = simulate(build_model(load_preset("enterprise")), Settings(method="rk4", dt_s=0.01)).summary.apogee_m
    assert r["apogee"][-1] > base  # thinner air


@pytest.mark.parametrize("params, words", [
    ({"atmosphere_file": "/no/such/weather.nc"}, ["atmosphere_file", "/no/such/weather.nc"]),
    ({"heading": 400.0}, ["heading = 400.0", "0 and 360"]),
    ({"launch_time": "yesterday"}, ["launch_time", "'yesterday'", "ISO 8601"]),
])
def test_bad_site_parameters_fail_initialization_with_a_message(rocket_fmu, params, words):
    f = FmuInstance(rocket_fmu, "bad")
    try:
        with pytest.raises(FmuError) as e:
            f.initialize(0.0, {"preset": "enterprise", **params})
        for w in words:
            assert w in str(e.value), w
    finally:
        f.fmu.freeInstance()


def test_era5_in_the_fmu_equals_the_library(rocket_fmu):
    pytest.importorskip("netCDF4")
    from pathlib import Path

    nc = Path(__file__).parents[2] / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"
    r = simulate_fmu(str(rocket_fmu), stop_time=40.0, output_interval=0.05,
                     start_values={"rocket_file": str(preset_path("ndrt-2020")), "method": 3, "dt": 0.05,
                                   "atmosphere_file": str(nc)}, output=["apogee", "east", "north"])
    from dataclasses import replace

    cfg = replace(load_preset("ndrt-2020"), atmosphere_file=nc)
    model = build_model(cfg)
    # The FMU is an adapter: the same stepper, advanced to the same communication points, to
    # rounding.  simulate's own rk45 steps end elsewhere (no communication points): within its
    # tolerance (rtol 1e-6; measured 1.1e-8 since NDRT's curve is cut at 3.433 s).
    from rocketfmu import FlightStepper

    st = FlightStepper(model, "pp", "rk45", 0.05)
    state, _ = st.start()
    for k in range(1, 801):
        state = st.advance(state, 0.05 * k)[0]
    assert r["apogee"][-1] == pytest.approx(state.max_altitude_m, rel=1e-12)
    lib = simulate(model, Settings(method="rk45", dt_s=0.05))
    assert r["apogee"][-1] == pytest.approx(lib.summary.apogee_m, rel=1e-6)
    # rocketpy 1.13's 6-DOF flight of the same rocket (tests/data/rocketpy_6dof), the issue's 1 %
    assert r["apogee"][-1] == pytest.approx(1293.34, rel=0.01)


SECOND_INSTANCE = """
import json, sys
from fmpy import simulate_fmu
from rocketfmu.fmu.master import FmuInstance
first = FmuInstance(sys.argv[1], "first")
first.initialize(0.0, {"preset": "enterprise"})
first.fmu.doStep(0.0, 0.1)
first.close()  # frees it and deletes its unpacked folder; the bundled package stays imported
r = simulate_fmu(sys.argv[1], stop_time=60.0, output_interval=0.05,
                 start_values={"method": 3, "dt": 0.05, "atmosphere_file": sys.argv[2]}, output=["apogee"])
print(json.dumps({"apogee": float(r["apogee"][-1])}))
"""


def test_second_instance_after_the_first_folder_is_deleted(rocket_fmu, tmp_path):
    """A host that frees an instance and deletes its folder, then instantiates the FMU again: the
    weather readers (imported only by the second instance) load from the new folder."""
    import json
    import subprocess
    import sys

    z = (0.0, 2000.0, 8000.0)
    from rocketfmu.core.atmosphere import standard_atmosphere
    f = write_profile_csv(Profile(z, tuple(standard_atmosphere(v)[0] for v in z),
                                  tuple(standard_atmosphere(v)[1] for v in z), (0.0,) * 3, (0.0,) * 3), tmp_path / "p.csv")
    r = subprocess.run([sys.executable, "-c", SECOND_INSTANCE, str(rocket_fmu), str(f)], capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    apogee = json.loads(r.stdout.strip().splitlines()[-1])["apogee"]
    from dataclasses import replace
    lib = simulate(build_model(replace(load_preset("enterprise"), atmosphere_file=f)), Settings(method="rk45", dt_s=0.05))
    # rk45 steps also end on the FMU's communication points: agreement to the tolerance, not to rounding
    assert apogee == pytest.approx(lib.summary.apogee_m, rel=1e-5)
