"""RocketFMU in a C++ host process: the ``ecos`` command-line simulator shipped with ecospy.

A host that is not Python must preload libpython (pythonfmu's binary links against it
dynamically): without LD_PRELOAD the FMU cannot start, with it the run matches the library.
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
from rocketfmu.simulate import Settings, simulate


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


def test_c_host_with_libpython_preloaded(ecos, rocket_fmu, tmp_path):
    r, out = run_ecos(ecos, rocket_fmu, tmp_path, preload=True)
    assert r.returncode == 0, r.stderr
    rows = list(csv.reader(out.open()))
    head = [c.strip() for c in rows[0]]
    last = {h: c.strip() for h, c in zip(head, rows[-1])}
    lib = simulate(build_model(load_preset("enterprise")), Settings(frame="pp", method="rk4", dt_s=0.01)).summary
    # The CSV carries 6 decimals; the FMU's defaults are pp/rk4/dt 0.01 s, as the library run.
    assert float(last["instance::apogee[REAL]"]) == pytest.approx(lib.apogee_m, abs=2e-6)
    assert float(last["instance::landing_time[REAL]"]) == pytest.approx(lib.landing_time_s, abs=2e-6)


def test_c_host_without_preload_produces_nothing(ecos, rocket_fmu, tmp_path):
    r, out = run_ecos(ecos, rocket_fmu, tmp_path, preload=False)
    assert not out.exists() or len(out.read_text().splitlines()) <= 2  # the documented pitfall
