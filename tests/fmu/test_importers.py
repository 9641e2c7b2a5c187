"""The same two FMUs, coupled the same way, in libcosim (libcosimpy) and ecos (ecospy).

Each importer runs in a fresh process: pythonfmu imports an FMU's entry script once per process,
and libcosim/ecos load the FMU binaries themselves.  Agreement with the fmpy master: apogee,
landing time and landing distance within 0.5 % (issue), distance within 1 m as it is ~0.
"""

import json
import subprocess
import sys

import pytest

from rocketfmu import load_preset
from rocketfmu.fmu.master import recovery_from_config, run_coupled

RUN = """
import json, sys
from rocketfmu.fmu import importers
from rocketfmu.fmu.master import recovery_from_config
from rocketfmu import load_preset
rec = recovery_from_config(load_preset("ndrt-2020"))
fn = {"libcosim": importers.run_libcosim, "ecos": importers.run_ecos}[sys.argv[1]]
print(json.dumps(fn(sys.argv[2], sys.argv[3], {"preset": "ndrt-2020"}, rec, 0.01).as_dict()))
"""


@pytest.fixture(scope="module")
def fmpy_summary(rocket_fmu, recovery_fmu):
    rec = recovery_from_config(load_preset("ndrt-2020"))
    return run_coupled(rocket_fmu, recovery_fmu, {"preset": "ndrt-2020"}, rec, step_s=0.01).summary


@pytest.mark.parametrize("importer", ["libcosim", "ecos"])
def test_importer_agrees_with_fmpy(importer, rocket_fmu, recovery_fmu, fmpy_summary):
    r = subprocess.run([sys.executable, "-c", RUN, importer, str(rocket_fmu), str(recovery_fmu)],
                       capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr[-2000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    ref = fmpy_summary
    assert got["apogee_m"] == pytest.approx(ref.apogee_m, rel=5e-3)
    assert got["landing_time_s"] == pytest.approx(ref.landing_time_s, rel=5e-3)
    assert abs(got["landing_distance_m"] - ref.landing_distance_m) <= max(1.0, 5e-3 * abs(ref.landing_distance_m))
    assert got["drogue_time_s"] == pytest.approx(ref.drogue_time_s, abs=0.011)
    assert got["main_time_s"] == pytest.approx(ref.main_time_s, abs=0.011)
