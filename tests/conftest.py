"""Shared fixtures: paths to the repo's data (tests use only what the repo ships)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
FLIGHTLOGS = ROOT / "flightlogs"


@pytest.fixture
def data_dir() -> Path:
    return DATA


@pytest.fixture
def flightlogs() -> Path:
    return FLIGHTLOGS


#: A made-up air-brake table for the tests: Cd 0 closed, 1.2 open at every Mach (a flat plate normal
#: to the flow has Cd about 1.2, Hoerner, Fluid-Dynamic Drag, 1965, ch. 3), RocketPy's CSV layout.
AIRBRAKE_GRID = "deployment_level,mach,cd\n0,0,0\n0,2,0\n1,0,1.2\n1,2,1.2\n"


@pytest.fixture(scope="session")
def airbrake_irec_file(tmp_path_factory) -> Path:
    """The irec preset with that table on 0.02 m^2, open from burnout to apogee ([airbrakes]
    schedule [[0, 1]]): rocket.toml (returned) beside brakes.csv, one per session."""
    from rocketfmu.rocket.config import preset_path

    folder = tmp_path_factory.mktemp("airbrakes")
    (folder / "brakes.csv").write_text(AIRBRAKE_GRID)
    (folder / "rocket.toml").write_text(preset_path("irec").read_text() + '\n[airbrakes]\ndrag_file = "brakes.csv"\n'
                                        'reference_area_m2 = 0.02\nschedule = [[0.0, 1.0]]\n')
    return folder / "rocket.toml"


@pytest.fixture(scope="session")
def psas_export():
    """OpenRocket 13.05's simulation export of PSAS Launch 10 (flightlogs/psas_launch10_2013), as an array."""
    import numpy as np

    text = (FLIGHTLOGS / "psas_launch10_2013" / "launch-output_sim.csv").read_text()
    return np.array([[float(x) for x in ln.split(",")] for ln in text.splitlines() if not ln.startswith("#")])


@pytest.fixture(scope="session")
def psas_rocket_file(tmp_path_factory, psas_export) -> Path:
    """LV2.3.ork imported with OpenRocket's own thrust curve and propellant mass as the motor (the
    export's columns 0 time, 19 mass g, 20 propellant g, 28 thrust N; 22.054 kg is the stage's
    mass override)."""
    import numpy as np

    from rocketfmu.cli import main

    export = psas_export
    d = tmp_path_factory.mktemp("psas")
    t, thrust = export[:, 0], export[:, 28]
    last = int(np.flatnonzero(thrust > 0)[-1]) + 1
    (d / "or_thrust.csv").write_text("time (s),thrust (N)\n" + "".join(f"{t[i]},{max(thrust[i], 0)}\n"
                                                                       for i in range(last + 1)))
    prop = export[0, 20] / 1000
    casing = (export[0, 19] - export[0, 20]) / 1000 - 22.054
    assert main(["import", "ork", str(FLIGHTLOGS / "psas_launch10_2013" / "LV2.3.ork"), "-o", str(d / "lv2.toml"),
                 "--motor", str(d / "or_thrust.csv"), "--propellant-mass", str(prop),
                 "--motor-dry-mass", f"{casing:.6f}"]) == 0
    return d / "lv2.toml"


@pytest.fixture(autouse=True)
def _private_motor_library(tmp_path_factory, monkeypatch):
    """Every test sees an empty motor library of its own (rocket/library.py), never the developer's:
    'import ork' without --motor looks motors up there.  (XDG_CACHE_HOME stays: zig's compiler cache
    lives under it, and a fresh one per test would rebuild its C libraries.)"""
    root = tmp_path_factory.mktemp("xdg")
    monkeypatch.setenv("XDG_DATA_HOME", str(root / "data"))
    monkeypatch.delenv("ROCKETFMU_MOTOR_PATH", raising=False)
