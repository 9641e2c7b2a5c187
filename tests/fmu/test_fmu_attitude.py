"""The Python RocketFMU flies the rocket's attitude (issue 23): its angle of attack, pitch and yaw
outputs equal the library's at every communication point, and the attitude parameter turns it off."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from fmpy import read_model_description, simulate_fmu

from rocketfmu import FlightStepper, build_model, load_preset
from rocketfmu.rocket import preset_path

NC = Path(__file__).parents[2] / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"
OUT = ["altitude", "east", "north", "angle_of_attack", "pitch", "yaw"]


def _library(cfg, times):
    st = FlightStepper(build_model(cfg), "pp", "rk4", 0.01)
    s, _ = st.start()
    rows = []
    for t in times:
        s, _ = st.advance(s, t)
        o = st.outputs(s)
        rows.append((o.altitude_m, o.east_m, o.north_m, math.degrees(o.angle_of_attack_rad),
                     math.degrees(o.pitch_rad), math.degrees(o.yaw_rad)))
    return rows


@pytest.mark.parametrize("attitude", [True, False])
def test_outputs_equal_the_library(rocket_fmu, attitude):
    pytest.importorskip("netCDF4")
    r = simulate_fmu(str(rocket_fmu), stop_time=12.0, output_interval=0.1,
                     start_values={"rocket_file": str(preset_path("ndrt-2020")), "method": 2, "dt": 0.01,
                                   "atmosphere_file": str(NC), "attitude": attitude}, output=OUT)
    cfg = load_preset("ndrt-2020").with_environment(atmosphere_file=NC).with_overrides(attitude=attitude)
    lib = _library(cfg, [float(t) for t in r["time"][1:]])
    for i, row in enumerate(lib, start=1):
        for k, v in zip(OUT, row):
            assert r[k][i] == pytest.approx(v, abs=1e-9), (k, r["time"][i])
    # with attitude the apogee's ascent leans into the south-westerly ERA5 wind: south of the pad
    assert bool(r["north"][-1] < 0.0) == attitude


def test_declared(rocket_fmu):
    v = {x.name: x for x in read_model_description(str(rocket_fmu)).modelVariables}
    for k in ("angle_of_attack", "pitch", "yaw"):
        assert v[k].causality == "output" and v[k].unit == "deg"
    assert v["attitude"].causality == "parameter" and v["attitude"].type == "Boolean"
