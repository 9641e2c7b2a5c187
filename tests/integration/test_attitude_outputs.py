"""The attitude's outputs (angle of attack, pitch, yaw) in every format we write, written then read."""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.flight.simulate import settings_for, simulate
from rocketfmu.outputs.export import csv_header, read_csv, write_csv

NC = Path(__file__).resolve().parents[2] / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"


@pytest.fixture(scope="module")
def ndrt():
    pytest.importorskip("netCDF4")
    cfg = load_preset("ndrt-2020").with_environment(atmosphere_file=NC)
    return simulate(build_model(cfg), settings_for(cfg), name=cfg.name)


def test_result_arrays(ndrt):
    """On the rail the axis is the rail's (vertical: pitch 90 deg); once off it, it leans into the
    wind; at apogee the summary's largest angle of attack is one of the array's values."""
    r = ndrt
    assert len(r.angle_of_attack) == len(r.pitch) == len(r.yaw) == len(r.t)
    rail = r.event("rail_exit")
    on = r.t < rail.time_s
    assert np.allclose(r.pitch[on], math.pi / 2, atol=1e-12)
    i = int(np.argmin(abs(r.t - r.summary.max_angle_of_attack_time_s)))
    assert math.degrees(r.angle_of_attack[i]) == pytest.approx(r.summary.max_angle_of_attack_deg, abs=1e-9)
    up = (r.t > rail.time_s) & (r.t < r.summary.apogee_time_s)
    assert float(np.degrees(r.pitch[up]).min()) < 89.0  # it does turn
    assert np.all((r.angle_of_attack >= 0) & (r.angle_of_attack <= math.pi))
    assert np.all((r.yaw >= 0) & (r.yaw < 2 * math.pi))


def test_csv_round_trip(ndrt, tmp_path):
    f = write_csv(ndrt, tmp_path / "ndrt.csv")
    header = next(csv.reader(open(f, newline="")))
    assert header[-4:-1] == ["angle_of_attack [deg]", "pitch [deg]", "yaw [deg]"]  # the air brakes' level last
    back = read_csv(f)
    for k in ("angle_of_attack", "pitch", "yaw"):
        assert back[k] == pytest.approx(getattr(ndrt, k), abs=1e-12)


def test_csv_written_before_the_attitude_still_reads(ndrt, tmp_path):
    """A file of the release before (no attitude columns) reads, without them."""
    old = [h for h in csv_header() if not h.split(" [")[0] in ("angle_of_attack", "pitch", "yaw", "airbrake_level")]
    f = tmp_path / "old.csv"
    with open(f, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(old)
        w.writerow(["0.0"] * len(old))
    back = read_csv(f)
    assert "angle_of_attack" not in back and back["t"][0] == 0.0


def test_mcap_round_trip(ndrt, tmp_path):
    from rocketfmu.telemetry import write_simulation
    from rocketfmu.telemetry.mcap_io import read_mcap

    f = write_simulation(ndrt, tmp_path / "ndrt.mcap")
    s = read_mcap(f).sim["series"]
    for k in ("angle_of_attack", "pitch", "yaw"):
        assert s[f"{k}_rad"] == pytest.approx(getattr(ndrt, k), abs=1e-12)
    assert read_mcap(f).sim["metadata"]["summary"]["max_angle_of_attack_deg"] == pytest.approx(
        ndrt.summary.max_angle_of_attack_deg)
