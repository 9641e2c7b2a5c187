"""fmu-manipulation-toolbox, a real FMI host and checker (issue 11): fmutool's conformity and
semantic checks, and its FMU container (a C host that loads our FMUs itself) coupling RocketFMU
with Recovery.fmu, run through fmpy in a fresh process."""

import json
import os
import shutil
import subprocess
import sys

import pytest

pytest.importorskip("fmu_manipulation_toolbox")

BIN = os.path.dirname(sys.executable)

CONTAINER = """rule;from_fmu;from_port;to_fmu;to_port
FMU;RocketFMU.fmu;;;
FMU;Recovery.fmu;;;
LINK;RocketFMU.fmu;altitude;Recovery.fmu;altitude
LINK;RocketFMU.fmu;vy;Recovery.fmu;vertical_velocity
LINK;Recovery.fmu;cd_area;RocketFMU.fmu;chute_cd_area
OUTPUT;RocketFMU.fmu;landing_time;;landing_time
OUTPUT;RocketFMU.fmu;apogee;;apogee
START;RocketFMU.fmu;preset;ndrt-2020;
START;Recovery.fmu;drogue_cd_area;0.438;
START;Recovery.fmu;drogue_delay;1.0;
START;Recovery.fmu;main_cd_area;16.05;
START;Recovery.fmu;main_altitude;167.64;
"""

RUN = """
import json, sys
from fmpy import simulate_fmu
r = simulate_fmu(sys.argv[1], stop_time=120, output_interval=0.01, output=["landing_time", "apogee"])
print(json.dumps({"landing_time": float(r["landing_time"][-1]), "apogee": float(r["apogee"][-1])}))
"""

MASTER = """
import json, sys
from rocketfmu import load_preset
from rocketfmu.fmu.master import recovery_from_config, run_coupled
s = run_coupled(sys.argv[1], sys.argv[2], {"preset": "ndrt-2020"}, recovery_from_config(load_preset("ndrt-2020")),
                step_s=0.01, scheme=sys.argv[3]).summary
print(json.dumps({"landing_time": s.landing_time_s, "apogee": s.apogee_m}))
"""


def fresh(script, *args):
    r = subprocess.run([sys.executable, "-c", script, *map(str, args)], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


@pytest.mark.parametrize("which", ["rocket", "recovery"])
def test_fmutool_check(rocket_fmu, recovery_fmu, which):
    fmu = rocket_fmu if which == "rocket" else recovery_fmu
    r = subprocess.run([os.path.join(BIN, "fmutool"), "-input", str(fmu), "-check"], capture_output=True, text=True,
                       timeout=300)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out and "No semantic error" in out, out


@pytest.mark.parametrize("mode, scheme", [(["-sequential"], "gauss-seidel"), ([], "jacobi")])
def test_container_agrees_with_our_master(rocket_fmu, recovery_fmu, tmp_path, mode, scheme):
    """The toolbox's container, sequential (Gauss-Seidel) or parallel (Jacobi, its default), and our
    fmpy master with the same scheme give the same NDRT flight: landing time within 0.05 %."""
    for f in (rocket_fmu, recovery_fmu):
        shutil.copy(f, tmp_path)
    (tmp_path / "ndrt.csv").write_text(CONTAINER)
    r = subprocess.run([os.path.join(BIN, "fmucontainer"), "-container", "ndrt.csv:0.01", "-fmu-directory",
                        str(tmp_path), *mode], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert (tmp_path / "ndrt.fmu").is_file(), r.stdout + r.stderr
    box = fresh(RUN, tmp_path / "ndrt.fmu")
    ours = fresh(MASTER, rocket_fmu, recovery_fmu, scheme)
    assert box["apogee"] == pytest.approx(ours["apogee"], rel=1e-9)
    assert box["landing_time"] == pytest.approx(ours["landing_time"], rel=5e-4)


from native_host.native_fixtures import native_fmus  # noqa: E402,F401  (the session's native FMUs)


@pytest.mark.parametrize("mode, scheme", [(["-sequential"], "gauss-seidel"), ([], "jacobi")])
def test_container_of_the_native_fmus(native_fmus, tmp_path, mode, scheme):
    """The container of the native RocketFMU and Recovery (compiled C, no Python) against our master
    with the same native pair: the same NDRT flight as with the Python FMUs above."""
    for f in native_fmus:
        shutil.copy(f, tmp_path)
    (tmp_path / "ndrt.csv").write_text(CONTAINER)
    r = subprocess.run([os.path.join(BIN, "fmucontainer"), "-container", "ndrt.csv:0.01", "-fmu-directory",
                        str(tmp_path), *mode], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert (tmp_path / "ndrt.fmu").is_file(), r.stdout + r.stderr
    box = fresh(RUN, tmp_path / "ndrt.fmu")
    ours = fresh(MASTER, *native_fmus, scheme)
    assert box["apogee"] == pytest.approx(ours["apogee"], rel=1e-9)
    assert box["landing_time"] == pytest.approx(ours["landing_time"], rel=5e-4)
