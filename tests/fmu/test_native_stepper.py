"""The C stepper of the native FMU (core/native/rkflight.c) against the library, communication step
by communication step.

The C code follows core/stepper.py statement for statement, with the physics of core/native/rkcore.c
that the library's compiled kernel also runs, so the two agree to the last bit; the assertions
allow 1e-12 (relative, or absolute below 1) to leave room for another libm's last-ulp rounding.
The library side is rocketfmu.fmu.slaves.RocketModel, the Python RocketFMU's model, driven with the
same inputs at the same communication points; the C side is tests/fmu/native_harness/harness.c
through ctypes, reading the rocket resource file the native FMU build writes (rocketdata.py).
"""

from __future__ import annotations

import ctypes
import shutil
import subprocess
from pathlib import Path

import pytest

from rocketfmu.core import accel
from rocketfmu.fmu.native.rocketdata import encode_config
from rocketfmu.fmu.slaves import RocketModel, RocketParameters
from rocketfmu.rocket import load_preset, load_rocket, preset_names

ROOT = Path(__file__).resolve().parents[2]
SRC = ROOT / "src" / "rocketfmu"
TOL = 1e-12
FIELDS = ("t", "x", "altitude", "east", "north", "speed", "mass", "v_east", "v_north", "v_up", "specific_force",
          "pressure", "temperature")

pytestmark = pytest.mark.skipif(not accel.AVAILABLE, reason="the library's compiled kernel is not built: the C "
                                                            "stepper follows the compiled path")


@pytest.fixture(scope="session")
def harness(tmp_path_factory):
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    out = tmp_path_factory.mktemp("harness") / "harness.so"
    sources = [ROOT / "tests/fmu/native_harness/harness.c", SRC / "core/native/rkcore.c",
               SRC / "core/native/rkflight.c", SRC / "core/native/rkrecovery.c", SRC / "core/native/rkdata.c",
               SRC / "fmu/native/rocket_data.c", SRC / "fmu/native/resources.c"]
    subprocess.run([cc, "-std=c99", "-O2", "-ffp-contract=off", "-shared", "-fPIC", f"-I{SRC / 'core/native'}",
                    f"-I{SRC / 'fmu/native'}", *map(str, sources), "-lm", "-o", str(out)], check=True)
    lib = ctypes.CDLL(str(out))
    d = ctypes.POINTER(ctypes.c_double)
    lib.fly.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_int] + [ctypes.c_double] * 7 + [
        d, ctypes.c_int, d, ctypes.c_char_p, ctypes.c_int]
    return lib


def fly_native(lib, data: bytes, tmp_path, frame, method, dt, rtol, comm, t_end, wind=(0.0, 0.0), cda=0.0):
    path = tmp_path / "rocket.rkd"
    path.write_bytes(data)
    n = int(t_end / comm) + 5
    out = (ctypes.c_double * (13 * n))()
    summary = (ctypes.c_double * 5)()
    err = ctypes.create_string_buffer(512)
    rc = lib.fly(str(path).encode(), frame - 1, method - 1, dt, rtol, comm, t_end, wind[0], wind[1], cda, out, n,
                 summary, err, 512)
    assert rc == 0, err.value.decode()
    rows = [tuple(out[13 * i:13 * i + 13]) for i in range(int(summary[4]))]
    return tuple(summary[:4]), rows


def fly_library(params: RocketParameters, comm, t_end, wind=(0.0, 0.0), cda=0.0):
    m = RocketModel(params)
    rows, step, t = [], 0, 0.0
    while t < t_end:
        step += 1
        t = step * comm
        m.do_step(t, 0.0, cda, wind[0], wind[1])
        o = m.outputs()
        rows.append((t, o.x, o.altitude, o.east, o.north, o.speed, o.mass, o.v_east, o.v_north, o.v_up,
                     o.specific_force) + ((o.pressure, o.temperature) if hasattr(o, "pressure") else ()))
        if o.landed:
            break
    o = m.outputs()
    return (o.apogee, m.apogee_time, m.landing_time, m.landing_speed), rows


def assert_same(native, library):
    (sa, ra), (sb, rb) = native, library
    assert len(ra) == len(rb), "communication steps"
    for name, a, b in zip(("apogee", "apogee_time", "landing_time", "landing_speed"), sa, sb):
        assert abs(a - b) <= TOL * max(1.0, abs(b)), (name, a, b)
    for r1, r2 in zip(ra, rb):
        for name, a, b in zip(FIELDS, r1, r2):
            assert abs(a - b) <= TOL * max(1.0, abs(b)), (name, r1[0], a, b)


@pytest.mark.parametrize("preset", preset_names())
@pytest.mark.parametrize("frame", [1, 2])
@pytest.mark.parametrize("method,dt", [(1, 0.01), (2, 0.01), (3, 0.05)])
def test_presets_in_wind_equal_library(harness, tmp_path, preset, frame, method, dt):
    """Every shipped preset, both frames, every method, with a crosswind from the host's inputs."""
    wind = (3.0, -2.0)
    native = fly_native(harness, encode_config(load_preset(preset)), tmp_path, frame, method, dt, 1e-6, 0.05, 600,
                        wind)
    library = fly_library(RocketParameters(preset=preset, frame=frame, method=method, dt=dt), 0.05, 600, wind)
    assert_same(native, library)


@pytest.mark.parametrize("frame,method,dt", [(2, 2, 0.01), (1, 3, 0.05), (2, 3, 0.02)])
def test_weather_and_parachute_equal_library(harness, tmp_path, frame, method, dt):
    """NDRT 2020 in its ERA5 launch-day air (the weather table embedded) under a constant drag area."""
    pytest.importorskip("netCDF4")
    toml = ROOT / "flightlogs/ndrt_2020/rocket.toml"
    era5 = ROOT / "flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc"
    cfg = load_rocket(toml).with_environment(atmosphere_file=era5)
    native = fly_native(harness, encode_config(cfg), tmp_path, frame, method, dt, 1e-6, 0.05, 900, cda=0.4)
    library = fly_library(RocketParameters(rocket_file=str(toml), atmosphere_file=str(era5), frame=frame,
                                           method=method, dt=dt), 0.05, 900, cda=0.4)
    assert_same(native, library)
    # the weather really is in the file: the air at the pad is the day's table, not the standard's
    from rocketfmu.rocket import build_model
    atm = build_model(cfg).atmosphere
    t_pad, p_pad = atm.at(cfg.site_elevation_m)[:2]
    assert native[1][0][12] == pytest.approx(t_pad, rel=1e-3)
    standard = 288.15 - 0.0065 * cfg.site_elevation_m
    assert abs(t_pad - standard) > 0.5, "the day's pad temperature differs from the standard's"
