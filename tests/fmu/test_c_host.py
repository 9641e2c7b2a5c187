"""RocketFMU in a C++ host process: the ``ecos`` command-line simulator shipped with ecospy.

pythonfmu's binary needs libpython's symbols, which a C++ host does not have; rocketfmu's FMI binary
(src/rocketfmu/fmu/loader.c) finds and loads libpython itself, so the host needs no LD_PRELOAD (issue 11).
"""

import csv
import os
import shutil
import stat
import subprocess
import sysconfig
from pathlib import Path

import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.flight.simulate import Settings, simulate


def libpython() -> str:
    return os.path.join(sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("LDLIBRARY"))


@pytest.fixture
def ecos(tmp_path):
    import ecospy

    src = Path(ecospy.__file__).parent / "binaries" / "ecos"
    exe = tmp_path / "ecos"
    shutil.copy(src, exe)  # the wheel ships it without the execute bit
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def run_ecos(exe, fmu, cwd, preload):
    env = dict(os.environ)
    env.pop("PYTHONPATH", None)
    if preload:
        env["LD_PRELOAD"] = libpython()
    r = subprocess.run([str(exe), "simulate", "--path", str(fmu), "--stopTime", "70", "--stepSize", "0.05",
                        "-l", "warn"], cwd=cwd, env=env, capture_output=True, text=True, timeout=300)
    return r, cwd / "RocketFMU.csv"


def check_run(r, out):
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(out.open()))
    head = [c.strip() for c in rows[0]]
    last = {h: c.strip() for h, c in zip(head, rows[-1])}
    lib = simulate(build_model(load_preset("enterprise")), Settings(frame="pp", method="rk4", dt_s=0.01)).summary
    # The CSV carries 6 decimals; the FMU's defaults are pp/rk4/dt 0.01 s, as the library run.
    assert float(last["instance::apogee[REAL]"]) == pytest.approx(lib.apogee_m, abs=2e-6)
    assert float(last["instance::landing_time[REAL]"]) == pytest.approx(lib.landing_time_s, abs=2e-6)


def test_c_host_without_preload(ecos, rocket_fmu, tmp_path):
    check_run(*run_ecos(ecos, rocket_fmu, tmp_path, preload=False))


def test_c_host_with_libpython_preloaded_still_works(ecos, rocket_fmu, tmp_path):
    check_run(*run_ecos(ecos, rocket_fmu, tmp_path, preload=True))


def moved_python_fmu(rocket_fmu, tmp_path):
    """The FMU as on a host without the build interpreter: its libpython path leads nowhere."""
    import zipfile

    fmu = tmp_path / "RocketFMU.fmu"
    with zipfile.ZipFile(rocket_fmu) as zin, zipfile.ZipFile(fmu, "w") as zout:
        for item in zin.infolist():
            data = zin.read(item.filename)
            if item.filename == "resources/rocketfmu_loader.cfg":
                data = b"".join(line for line in data.splitlines(keepends=True)
                                if not line.startswith((b"libpython=", b"pythonhome=")))
                data += b"libpython=/nowhere/libpython3.11.so.1.0\npythonhome=/nowhere\n"
            zout.writestr(item, data)
    return fmu


def test_host_python_found_on_the_library_path(ecos, rocket_fmu, tmp_path):
    """Without the build interpreter the loader takes a Python 3.11+ of the host (here Debian's)."""
    import ctypes.util

    if not any((ctypes.util.find_library(f"python3.{m}") for m in (11, 12, 13))):
        pytest.skip("this host has no libpython 3.11+ on its library path")
    check_run(*run_ecos(ecos, moved_python_fmu(rocket_fmu, tmp_path), tmp_path, preload=False))


PROBE_HOST = r"""
#include <dlfcn.h>
#include <stdarg.h>
#include <stdio.h>
typedef struct { void (*logger)(void*, const char*, int, const char*, const char*, ...);
                 void* (*alloc)(size_t, size_t); void (*free)(void*); void* step_finished; void* env; } Callbacks;
static void logger(void* env, const char* name, int status, const char* category, const char* fmt, ...)
{
    va_list ap;
    va_start(ap, fmt);
    printf("[%d %s] ", status, category ? category : "(null)");
    vprintf(fmt, ap);
    printf("\n");
    va_end(ap);
}
int main(int argc, char** argv)
{
    void* lib = dlopen(argv[1], RTLD_NOW | RTLD_LOCAL);
    if (!lib) { printf("dlopen failed: %s\n", dlerror()); return 1; }
    void* (*instantiate)(const char*, int, const char*, const char*, const Callbacks*, int, int) =
        dlsym(lib, "fmi2Instantiate");
    Callbacks cb = {logger, 0, 0, 0, 0};
    void* c = instantiate("probe", 1, argv[3], argv[2], &cb, 0, 0);
    printf("instance %s\n", c ? "made" : "NULL");
    return 0;
}
"""


def probe(rocket_fmu, tmp_path, env_extra):
    """Instantiate the FMU in a minimal C host (ecos itself crashes on a NULL instance)."""
    import zipfile

    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler for the probe host")
    (tmp_path / "host.c").write_text(PROBE_HOST)
    subprocess.run([cc, "-o", str(tmp_path / "host"), str(tmp_path / "host.c"), "-ldl"], check=True)
    unz = tmp_path / "fmu"
    zipfile.ZipFile(rocket_fmu).extractall(unz)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"} | env_extra
    from fmpy import read_model_description

    guid = read_model_description(str(rocket_fmu)).guid  # the loader refuses another GUID
    r = subprocess.run([str(tmp_path / "host"), str(unz / "binaries/linux64/RocketFMU.so"),
                        (unz / "resources").as_uri(), guid], env=env, capture_output=True, text=True, timeout=120)
    return r.stdout + r.stderr


def test_no_usable_python_is_a_clear_message(rocket_fmu, tmp_path):
    """No libpython 3.11+ to be had (ROCKETFMU_LIBPYTHON forces the one path to try): fmi2Instantiate
    returns NULL after naming what it searched, with a category."""
    out = probe(rocket_fmu, tmp_path, {"ROCKETFMU_LIBPYTHON": "/nowhere/else/libpython3.11.so.1.0"})
    assert "[3 logStatusError] rocketfmu loader: no usable Python 3.11+ library" in out, out
    assert "searched: /nowhere/else/libpython3.11.so.1.0" in out and "instance NULL" in out


def test_probe_host_instantiates(rocket_fmu, tmp_path):
    out = probe(rocket_fmu, tmp_path, {})
    assert "instance made" in out and "(null)" not in out, out


def test_old_python_is_named(rocket_fmu, tmp_path):
    """A host whose only libpython is 3.10: the loader names what it found and what is needed (the
    'Failed to instantiate model' of pythonfmu alone said neither).  The 3.10 library is a stand-in
    exporting Py_GetVersion, as a real one does, before anything else is called."""
    cc = shutil.which("cc") or shutil.which("gcc")
    if cc is None:
        pytest.skip("no C compiler")
    src = tmp_path / "fake.c"
    src.write_text('const char* Py_GetVersion(void) { return "3.10.12 (main, Jun 11 2023)"; }\n')
    lib = tmp_path / "libpython3.10.so.1.0"
    subprocess.run([cc, "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    out = probe(rocket_fmu, tmp_path, {"ROCKETFMU_LIBPYTHON": str(lib)})
    assert "(found Python 3.10, too old)" in out and "instance NULL" in out, out


def test_c_host_flies_era5_weather_with_the_build_environments_packages(ecos, tmp_path):
    """An FMU of NDRT carrying its ERA5 file, in ecos without LD_PRELOAD: the interpreter the FMU
    starts is the build interpreter's, which lacks netCDF4 itself; the FMU adds the build
    environment's site-packages (named in rocketfmu_loader.cfg, where they still exist), so the
    weather is read and the flight equals the library's in that weather (pp, rk4, 0.01 s)."""
    pytest.importorskip("netCDF4")
    from rocketfmu import load_rocket
    from rocketfmu.cli import main

    root = Path(__file__).resolve().parents[2] / "flightlogs" / "ndrt_2020"
    for name in ("rocket.toml", "Cesaroni_4895L1395-P.eng", "ndrt_2020_weather_data_ERA5.nc"):
        shutil.copy(root / name, tmp_path / name)
    toml = tmp_path / "rocket.toml"
    text = toml.read_text().replace("[launch]\n", '[launch]\natmosphere = "ndrt_2020_weather_data_ERA5.nc"\n', 1)
    toml.write_text(text.split("[recovery]")[0])  # ballistic: the apogee is the check
    assert main(["fmu", "build", "--rocket", str(toml), "--name", "NdrtWeather", "--out", str(tmp_path / "out")]) == 0
    fmu = tmp_path / "out" / "NdrtWeather.fmu"
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    r = subprocess.run([str(ecos), "simulate", "--path", str(fmu), "--stopTime", "25", "--stepSize", "0.05",
                        "-l", "warn"], cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = list(csv.reader((tmp_path / "NdrtWeather.csv").open()))
    head = [c.strip() for c in rows[0]]
    last = {h: c.strip() for h, c in zip(head, rows[-1])}
    lib = simulate(build_model(load_rocket(toml)), Settings(frame="pp", method="rk4", dt_s=0.01)).summary
    std = simulate(build_model(load_rocket(root / "rocket.toml")), Settings(frame="pp", method="rk4", dt_s=0.01),
                   recovery=None).summary
    assert float(last["instance::apogee[REAL]"]) == pytest.approx(lib.apogee_m, abs=2e-6)
    assert abs(lib.apogee_m - std.apogee_m) > 5.0  # the day's air, not US 1976


def test_c_host_that_reads_after_a_failed_instantiation_does_not_crash(ecos, rocket_fmu, tmp_path):
    """An FMU whose model cannot be made (here its class name in rocketfmu_loader.cfg is wrong):
    fmi2Instantiate fails, and ecos goes on reading String variables all the same.  The binary
    hands back empty strings with its error status, so the host process survives (before, ecos
    died in strlen on the array it passed)."""
    import zipfile

    broken = tmp_path / "Broken.fmu"
    with zipfile.ZipFile(rocket_fmu) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename.endswith("rocketfmu_loader.cfg"):
                data = b"\n".join(b"slave_class=Nope" if ln.startswith(b"slave_class=") else ln
                                  for ln in data.splitlines()) + b"\n"
            dst.writestr(item, data)
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "LD_PRELOAD")}
    r = subprocess.run([str(ecos), "simulate", "--path", str(broken), "--stopTime", "0.1", "--stepSize", "0.01"],
                       cwd=tmp_path, env=env, capture_output=True, text=True, timeout=300)
    assert r.returncode >= 0, f"ecos died of signal {-r.returncode}: {r.stderr[-1500:]}"
