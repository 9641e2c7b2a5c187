"""The launch-site and weather options of the commands, and ``rocketfmu weather``."""

import json
from pathlib import Path

import pytest

from rocketfmu.cli import main
from rocketfmu.outputs.export import read_csv

FLIGHTLOGS = Path(__file__).parents[2] / "flightlogs"
NC = FLIGHTLOGS / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def test_simulate_reports_the_landing_point(capsys):
    code, out, _ = run(capsys, "simulate", "--preset", "ndrt-2020", "--wind-speed", "6", "--wind-direction", "270",
                       "--json")
    d = json.loads(out)
    assert code == 0
    assert d["landing_east_m"] > 100 and abs(d["landing_north_m"]) < 0.02 * d["landing_east_m"]
    assert d["landing_radius_m"] == pytest.approx((d["landing_east_m"] ** 2 + d["landing_north_m"] ** 2) ** 0.5)
    assert 85 < d["landing_bearing_deg"] < 95
    # The preset's site: latitude/longitude of the landing point, east of the pad at its latitude.
    assert d["landing_latitude_deg"] == pytest.approx(41.775447, abs=1e-4)
    assert d["landing_longitude_deg"] > -86.572467
    assert d["site"]["heading_deg"] == 181.0 and d["site"]["launch_time"] == "2020-02-23T16:00:00Z"
    assert d["atmosphere"] == "US 1976 standard"
    assert {"east_m", "north_m"} <= d["events"][0].keys()


def test_without_a_direction_the_wind_is_a_tailwind(capsys):
    """--wind-speed alone keeps its meaning: a wind along the launch heading."""
    a = json.loads(run(capsys, "simulate", "--preset", "enterprise", "--wind-speed", "4", "--json")[1])
    b = json.loads(run(capsys, "simulate", "--preset", "enterprise", "--wind-speed", "4", "--wind-direction", "180",
                       "--json")[1])  # from the south, heading north: the same wind
    assert a["landing_cross_m"] == 0.0
    assert b["landing_north_m"] == pytest.approx(a["landing_north_m"], rel=1e-6)


def test_ground_conditions_change_apogee(capsys):
    std = json.loads(run(capsys, "simulate", "--preset", "ndrt-2020", "--json")[1])
    hot = json.loads(run(capsys, "simulate", "--preset", "ndrt-2020", "--ground-temperature", "310",
                         "--ground-pressure", "97000", "--json")[1])
    assert hot["apogee_m"] > std["apogee_m"] * 1.02
    assert "310 K" in hot["atmosphere"] and "97000 Pa" in hot["atmosphere"]


def test_era5_atmosphere_and_outputs(capsys, tmp_path):
    pytest.importorskip("netCDF4")
    code, out, _ = run(capsys, "simulate", "--preset", "ndrt-2020", "--atmosphere", NC, "--csv", tmp_path / "f.csv",
                       "--out", tmp_path / "f.mcap", "--plot", tmp_path / "f.png", "--json")
    assert code == 0
    d = json.loads(out)
    # rocketpy 1.13's 6-DOF flight of the notebook's NDRT (tests/data/rocketpy_6dof), the issue's 1 %
    assert d["apogee_m"] == pytest.approx(1293.34, rel=0.01)
    assert 0.0 < d["max_angle_of_attack_deg"] < 30.0 and "[geometry]" in d["attitude"]
    series = read_csv(tmp_path / "f.csv")
    assert series["east"][-1] == pytest.approx(d["landing_east_m"], abs=1e-9)
    from rocketfmu.telemetry import read_mcap

    c = read_mcap(tmp_path / "f.mcap")
    assert c.sim["series"]["east_m"][-1] == pytest.approx(d["landing_east_m"], abs=1e-9)
    assert c.sim["series"]["north_m"][-1] == pytest.approx(d["landing_north_m"], abs=1e-9)
    land = [e for e in c.sim["events"] if e["name"] == "landing"][0]
    assert land["east_m"] == pytest.approx(d["landing_east_m"], abs=1e-9)
    from mcap.reader import make_reader

    with open(tmp_path / "f.mcap", "rb") as fh:
        topics = {ch.topic: ch for ch in make_reader(fh).get_summary().channels.values()}
    assert "/sim/gps" in topics  # the predicted path as foxglove.LocationFix (the site is known)


@pytest.mark.parametrize("args, words", [
    (["--atmosphere", "/no/such.nc"], ["--atmosphere", "/no/such.nc", "not found"]),
    (["--launch-time", "tomorrow"], ["--launch-time", "'tomorrow'", "ISO 8601"]),
    (["--atmosphere", NC, "--launch-time", "2020-02-25T12:00Z"], ["2020-02-25T12:00Z", "outside the file's times"]),
    (["--preset", "enterprise", "--atmosphere", NC], ["launch site", "--latitude"]),
    (["--wind-speed", "-3"], ["wind speed -3", "0 and 100"]),
    (["--heading", "nan"], ["--heading", "finite"]),
    (["--latitude", "95", "--longitude", "0"], ["latitude_deg = 95", "-90 and 90"]),
])
def test_bad_weather_options_are_one_line(capsys, args, words):
    if any(str(a).endswith(".nc") and Path(a).exists() for a in args):
        pytest.importorskip("netCDF4")
    if "--preset" not in args:
        args = ["--preset", "ndrt-2020"] + args
    code, out, err = run(capsys, "simulate", *args)
    assert code == 2 and err.startswith("rocketfmu: error: ") and err.count("\n") == 1, err
    for w in words:
        assert w in err, (w, err)


def test_weather_command_prints_and_exports(capsys, tmp_path):
    pytest.importorskip("netCDF4")
    out_csv = tmp_path / "ndrt.csv"
    code, out, _ = run(capsys, "weather", NC, "--preset", "ndrt-2020", "-o", out_csv)
    assert code == 0 and "ERA5" in out and "1000.0" in out
    # The exported profile flies like the netCDF file itself.
    a = json.loads(run(capsys, "simulate", "--preset", "ndrt-2020", "--atmosphere", NC, "--json")[1])
    b = json.loads(run(capsys, "simulate", "--preset", "ndrt-2020", "--atmosphere", out_csv, "--json")[1])
    assert b["apogee_m"] == a["apogee_m"] and b["landing_east_m"] == a["landing_east_m"]
    d = json.loads(run(capsys, "weather", NC, "--latitude", "41.775447", "--longitude", "-86.572467",
                       "--launch-time", "2020-02-23T16:00Z", "--json")[1])
    lvl = d["levels"][0]
    assert lvl["pressure_pa"] == 100000.0 and 0 <= lvl["wind_from_deg"] < 360


def test_compare_and_validate_fly_the_days_weather(capsys, tmp_path):
    pytest.importorskip("netCDF4")
    log = FLIGHTLOGS / "ndrt_2020" / "ndrt_2020_flight_data.csv"
    std = json.loads(run(capsys, "compare", "ndrt-2020", log, "--json", "--no-attitude")[1])
    day = json.loads(run(capsys, "compare", "ndrt-2020", log, "--atmosphere", NC, "--json", "--no-attitude")[1])
    # Regression (measured here): as the point mass, the day's air brings NDRT's apogee error from
    # +0.88 % to -0.04 %.
    assert abs(day["apogee_error_pct"]) < abs(std["apogee_error_pct"]) and abs(day["apogee_error_pct"]) < 0.3
    # With its attitude NDRT weathercocks into the day's wind and climbs less: -1.3 % (measured; rocketpy's
    # 6-DOF flight of the same rocket, -1.8 %)
    att = json.loads(run(capsys, "compare", "ndrt-2020", log, "--atmosphere", NC, "--json")[1])
    assert -2.0 < att["apogee_error_pct"] < day["apogee_error_pct"]
    import shutil

    root = tmp_path / "flights"
    shutil.copytree(FLIGHTLOGS / "ndrt_2020", root / "ndrt_2020")
    assert run(capsys, "validate", root, "--out", tmp_path / "out", "--no-rrd")[0] == 0
    report = (tmp_path / "out" / "report.md").read_text()
    assert "launch-day weather" in report
