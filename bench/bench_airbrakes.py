"""Air brakes (issue 24): what a flight with air brakes costs against the same flight without.

The irec preset with RocketPy's Calisto air-brake table (tests/data/airbrakes), rk45 at the
commands' defaults, no parachutes, medians side by side in one process:
- a schedule (level 1 from burnout to apogee) sampled at 10 Hz;
- the built-in apogee controller (target 150 m below the closed-brake apogee), 10 Hz.
Target (the issue's): with air brakes and the built-in controller <= 2x without.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from timing import interleaved

from rocketfmu import build_model, load_rocket
from rocketfmu.flight.airbrakes import AirbrakeSettings
from rocketfmu.flight.simulate import settings_for, simulate
from rocketfmu.rocket.config import preset_path

ROOT = Path(__file__).resolve().parents[1]
TABLE = ROOT / "tests" / "data" / "airbrakes" / "calisto_air_brakes_cd.csv"


def run(quick: bool = False):
    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "rocket.toml"
        f.write_text(preset_path("irec").read_text() + f'\n[airbrakes]\ndrag_file = "{TABLE.as_posix()}"\n'
                     'reference_area_m2 = 0.012668\nschedule = [[0.0, 1.0]]\n')
        cfg = load_rocket(f)
    model = build_model(cfg)
    settings = settings_for(cfg)
    closed = simulate(model, settings).summary.apogee_m
    schedule = AirbrakeSettings(((0.0, 1.0),), 10.0)
    target = AirbrakeSettings((), 10.0, target_apogee_m=closed - 150.0)
    n = 3 if quick else 9
    t = interleaved({"without": lambda: simulate(model, settings),
                     "schedule": lambda: simulate(model, settings, airbrakes=schedule),
                     "target": lambda: simulate(model, settings, airbrakes=target)}, n)
    rows = []
    for key, label in (("schedule", "a schedule at 10 Hz"), ("target", "the built-in apogee controller at 10 Hz")):
        ratio = t[key] / t["without"]
        rows.append(dict(name=f"irec + Calisto air brakes, {label}: with / without", value=ratio, unit="x",
                         target="<= 2x", note=f"{t[key] * 1e3:.1f} ms with, {t['without'] * 1e3:.2f} ms without",
                         **{"pass": ratio <= 2.0}))
    return rows
