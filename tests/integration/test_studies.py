"""Sweeps and Monte Carlo: grids, reproducibility across workers and engines, distributions,
ellipses, failures and interruptions, the CLI."""

import json
import math
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.cli import main
from rocketfmu.flight.simulate import Settings, simulate
from rocketfmu.analysis import studies
from rocketfmu.analysis.studies import (Distribution, StudySpec, grid_cases, monte_carlo_cases, parse_distribution,
                               parse_range, read_rows, run_case, run_study, sigma_ellipse)
from rocketfmu.core.errors import ConfigError

DISPERSE = {"cd_scale": Distribution("normal", 1.0, 0.05), "angle": Distribution("normal", 85.0, 1.0),
            "wind_speed": Distribution("uniform", 0.0, 8.0), "heading": Distribution("uniform", 0.0, 360.0)}


def test_ranges_and_grid():
    assert parse_range("angle=85:30:-5") == [85.0 - 5 * i for i in range(12)]
    assert parse_range("cd_scale=0.9,1.0,1.1") == [0.9, 1.0, 1.1]
    cases = grid_cases({"angle": [80.0, 70.0], "cd_scale": [0.9, 1.1]})
    assert cases == [{"angle": 80.0, "cd_scale": 0.9}, {"angle": 80.0, "cd_scale": 1.1},
                     {"angle": 70.0, "cd_scale": 0.9}, {"angle": 70.0, "cd_scale": 1.1}]


@pytest.mark.parametrize("spec", ["speed=1,2", "angle=85:30:5", "angle=a:b:c", "angle=", "cd_scale=,"])
def test_bad_ranges(spec):
    with pytest.raises(ConfigError, match="--param"):
        parse_range(spec)


@pytest.mark.parametrize("spec", ["bogus=normal:1,2", "cd_scale=gauss:1,2", "cd_scale=normal:1", "cd_scale=normal:1,-1",
                                  "wind_speed=uniform:5,1"])
def test_bad_distributions(spec):
    with pytest.raises(ConfigError, match="--disperse"):
        parse_distribution(spec)


def test_angle_sweep_matches_single_runs():
    # The thesis' validation sweep (85 to 30 deg, section "Testing and results"): row by row.
    rows = run_study(StudySpec("enterprise", method="rk4"), grid_cases({"angle": parse_range("angle=85:30:-5")}),
                     workers=2, progress=False)
    for row in rows:
        one = simulate(build_model(load_preset("enterprise").with_overrides(angle_deg=row["angle"], method="rk4")),
                       Settings(method="rk4", dt_s=0.01)).summary
        assert row["error"] is None
        assert row["apogee_m"] == one.apogee_m and row["landing_distance_m"] == one.landing_distance_m
        assert row["max_mach"] == one.max_mach


def test_same_rows_for_1_and_2_workers(tmp_path):
    cases = monte_carlo_cases(DISPERSE, 60, seed=42)
    a = run_study(StudySpec("enterprise"), cases, tmp_path / "a.parquet", workers=1, progress=False)
    b = run_study(StudySpec("enterprise"), cases, tmp_path / "b.parquet", workers=2, progress=False)
    assert a == b
    assert read_rows(tmp_path / "a.parquet") == read_rows(tmp_path / "b.parquet") == a
    assert monte_carlo_cases(DISPERSE, 60, seed=42) == cases  # reproducible from the seed


@pytest.mark.slow
def test_ray_engine_gives_the_same_rows():
    ray = pytest.importorskip("ray")  # the 'ray' extra; make test installs it
    cases = monte_carlo_cases(DISPERSE, 40, seed=7)
    local = run_study(StudySpec("enterprise"), cases, workers=2, progress=False)
    ray.init(num_cpus=2, include_dashboard=False, ignore_reinit_error=True, log_to_driver=False)
    try:
        remote = run_study(StudySpec("enterprise"), cases, engine="ray", progress=False)
    finally:
        ray.shutdown()
    assert remote == local


def test_distribution_parameters_honoured():
    n = 20000
    cases = monte_carlo_cases({"cd_scale": Distribution("normal", 1.0, 0.05),
                               "wind_speed": Distribution("uniform", 2.0, 8.0)}, n, seed=3)
    cd = np.array([c["cd_scale"] for c in cases])
    w = np.array([c["wind_speed"] for c in cases])
    # tolerances: 4 standard errors of the mean and of the standard deviation
    assert cd.mean() == pytest.approx(1.0, abs=4 * 0.05 / math.sqrt(n))
    assert cd.std(ddof=1) == pytest.approx(0.05, abs=4 * 0.05 / math.sqrt(2 * n))
    assert w.min() >= 2.0 and w.max() <= 8.0
    assert w.mean() == pytest.approx(5.0, abs=4 * (6 / math.sqrt(12)) / math.sqrt(n))
    assert w.std(ddof=1) == pytest.approx(6 / math.sqrt(12), rel=0.02)


def test_ellipse_of_known_covariance():
    # Points whose sample covariance is exactly C = R diag(9, 1) R^T (rotation 30 deg):
    # the k-sigma semi-axes are 3k and k, the major axis at 30 deg.
    ang = math.radians(30.0)
    R = np.array([[math.cos(ang), -math.sin(ang)], [math.sin(ang), math.cos(ang)]])
    z = np.random.default_rng(0).normal(size=(5000, 2))
    z = (z - z.mean(0)) @ np.linalg.inv(np.linalg.cholesky(np.cov(z.T))).T  # whitened: cov = I exactly
    pts = z @ np.diag([3.0, 1.0]) @ R.T + [100.0, -50.0]
    for k in (1, 2, 3):
        c, (a, b), theta = sigma_ellipse(pts, k)
        assert c == pytest.approx([100.0, -50.0])
        assert a == pytest.approx(3.0 * k) and b == pytest.approx(1.0 * k)
        assert math.tan(theta) == pytest.approx(math.tan(ang))


def test_failing_case_does_not_stop_the_run(tmp_path):
    rows = run_study(StudySpec("enterprise"), [{"angle": 80.0}, {"angle": -5.0}, {"angle": 60.0}],
                     tmp_path / "r.parquet", workers=1, progress=False)
    assert rows[0]["error"] is None and rows[2]["error"] is None
    assert "angle_deg = -5" in rows[1]["error"] and math.isnan(rows[1]["apogee_m"])
    assert [r["error"] is None for r in read_rows(tmp_path / "r.parquet")] == [True, False, True]


def test_interrupted_run_keeps_finished_rows(tmp_path, monkeypatch):
    real = studies.run_case

    def flaky(spec, case):
        if case["angle"] < 70:
            raise KeyboardInterrupt
        return real(spec, case)

    monkeypatch.setattr(studies, "run_case", flaky)
    monkeypatch.setattr(studies, "_batch_flight", lambda spec: None)  # every case through run_case
    cases = [{"angle": a} for a in (85.0, 80.0, 75.0, 65.0, 60.0)]
    with pytest.raises(KeyboardInterrupt):
        run_study(StudySpec("enterprise"), cases, tmp_path / "i.parquet", workers=1, progress=False)
    kept = read_rows(tmp_path / "i.parquet")
    assert 1 <= len(kept) <= 3 and all(r["error"] is None for r in kept)


@pytest.mark.parametrize("ext, failure", [("parquet", "interrupt"), ("csv", "interrupt"), ("parquet", "bad row")])
def test_a_run_that_finishes_nothing_leaves_an_earlier_file_alone(tmp_path, monkeypatch, ext, failure):
    """Interrupted before its first row is written, or failing in the first write (the table was
    already opened): no empty table replaces the earlier result of the same name, and no .part
    file stays behind."""
    out = tmp_path / f"r.{ext}"
    run_study(StudySpec("enterprise"), [{"angle": 85.0}, {"angle": 80.0}], out, workers=1, progress=False)
    before = out.read_bytes()

    def stop(spec, case):
        if failure == "interrupt":
            raise KeyboardInterrupt
        return {"apogee_m": object()}  # no table can hold it

    monkeypatch.setattr(studies, "run_case", stop)
    monkeypatch.setattr(studies, "_batch_flight", lambda spec: None)  # every case through run_case
    with pytest.raises((KeyboardInterrupt, Exception)):
        run_study(StudySpec("enterprise"), [{"angle": 70.0}], out, workers=1, progress=False)
    assert out.read_bytes() == before and len(read_rows(out)) == 2
    assert sorted(p.name for p in tmp_path.iterdir()) == [out.name]


def test_fmu_mode_matches_library(tmp_path):
    cases = [{"angle": 85.0}, {"angle": 60.0, "cd_scale": 1.2},
             {"heading": 30.0, "wind_speed": 5.0, "wind_direction": 250.0}]
    spec = dict(method="rk4")
    lib = run_study(StudySpec("enterprise", **spec), cases, workers=1, progress=False)
    fmu = run_study(StudySpec("enterprise", fmu=True, fmu_dir=str(tmp_path / "fmu"), **spec), cases, workers=1,
                    progress=False)
    for a, b in zip(lib, fmu):
        assert b["error"] is None
        assert b["apogee_m"] == pytest.approx(a["apogee_m"], rel=1e-9)
        assert b["landing_time_s"] == pytest.approx(a["landing_time_s"], rel=1e-9)
        assert b["landing_east_m"] == pytest.approx(a["landing_east_m"], rel=1e-9, abs=1e-9)
        assert b["landing_north_m"] == pytest.approx(a["landing_north_m"], rel=1e-9, abs=1e-9)


def test_cli_sweep_and_montecarlo(tmp_path, capsys):
    out = tmp_path / "s.parquet"
    assert main(["sweep", "--param", "angle=85:75:-5", "--param", "cd_scale=0.9,1.1", "-o", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["flights"] == 6 and len(read_rows(out)) == 6
    assert {"angle", "cd_scale", "apogee_m", "apogee_time_s", "landing_distance_m", "landing_time_s",
            "max_speed_m_s", "max_mach", "max_acceleration_m_s2", "error"} <= set(read_rows(out)[0])
    mc = tmp_path / "m.parquet"
    assert main(["montecarlo", "-n", "50", "--seed", "1", "--disperse", "cd_scale=normal:1,0.05", "--disperse",
                 "heading=uniform:0,360", "-o", str(mc), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["flights"] == 50 and set(d["apogee_m"]) >= {"mean", "std", "p5", "p50", "p95"}
    assert (tmp_path / "m.png").read_bytes()[:4] == b"\x89PNG"


@pytest.mark.parametrize("args, match", [
    (["sweep", "--param", "bogus=1,2", "-o", "x.parquet"], "--param 'bogus=1,2'"),
    (["sweep", "--param", "angle=85:30:5", "-o", "x.parquet"], "malformed range"),
    (["montecarlo", "-n", "0", "-o", "x.parquet"], "-n 0"),
    (["montecarlo", "-n", "5", "--disperse", "cd_scale=normal:1", "-o", "x.parquet"], "--disperse"),
    (["sweep", "--preset", "nope", "--param", "angle=80", "-o", "x.parquet"], "preset 'nope'"),
])
def test_cli_bad_input(tmp_path, capsys, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert match in err and len(err.strip().splitlines()) == 1


class _Tty:
    def __init__(self):
        self.text = ""

    def isatty(self):
        return True

    def write(self, s):
        self.text += s

    def flush(self):
        pass


def test_progress_bar_after_one_second(monkeypatch):
    clock = iter([0.0, 0.5, 2.0, 2.5, 3.0])
    # The module's own clock only: patching time.perf_counter itself would hand this clock's five
    # readings to any other thread of the process that reads the time meanwhile.
    monkeypatch.setattr(studies, "time", SimpleNamespace(perf_counter=lambda: next(clock)))
    tty = _Tty()
    bar = studies.Progress(10, stream=tty)
    bar.update(3)  # 0.5 s: not yet
    assert tty.text == ""
    bar.update(7)  # 2.0 s
    assert "10/10 flights" in tty.text and "#" * 30 in tty.text
    bar.close()
    assert tty.text.endswith("\n")
    quiet = studies.Progress(10, stream=type("P", (), {"isatty": lambda self: False})())
    assert not quiet.enabled


def test_dispersed_wind_gives_an_elongated_ellipse_downwind():
    """Wind speed and direction dispersed about a 6 m/s westerly (sigma 0.5 m/s and 15 deg): the
    landing cloud lies east of the pad, its 1-sigma ellipse elongated across the wind (15 deg
    of the drift across it, 0.5/6 of it along it), not a ring around the pad as a random heading
    drew."""
    spec = StudySpec("ndrt-2020")
    cases = monte_carlo_cases({"wind_speed": Distribution("normal", 6.0, 0.5),
                               "wind_direction": Distribution("normal", 270.0, 15.0)}, 60, seed=3)
    rows = run_study(spec, cases, workers=1, progress=False)
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in rows])
    assert all(r["error"] is None for r in rows)
    assert (pts[:, 0] > 0).all()  # all downwind
    center, (a, b), angle = sigma_ellipse(pts, 1.0)
    # 177 m: NDRT's attitude leans its ascent into the wind (the point mass drifted ~480 m)
    assert center[0] > 100 and a > 2.0 * b
    assert abs(abs(math.degrees(angle)) % 180.0 - 90.0) < 15.0  # the long axis runs north-south
    # The mean drift matches one flight in the mean wind within the spread.
    one = run_case(spec, {"wind_speed": 6.0, "wind_direction": 270.0})
    assert abs(center[0] - one["landing_east_m"]) < a


def test_heading_is_the_launch_azimuth():
    spec = StudySpec("enterprise")
    r0 = run_case(spec, {"heading": 0.0})
    r90 = run_case(spec, {"heading": 90.0})
    assert r90["landing_east_m"] == pytest.approx(r0["landing_north_m"], rel=1e-9)
    assert abs(r90["landing_north_m"]) < 1e-6


@pytest.mark.parametrize("ext", ["csv", "parquet"])  # the weather time is a text column in both
def test_draw_weather_uses_the_files_times(tmp_path, capsys, ext):
    pytest.importorskip("netCDF4")
    from rocketfmu.cli import main

    nc = Path(__file__).parents[2] / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"
    out = tmp_path / f"mc.{ext}"
    assert main(["montecarlo", "--preset", "ndrt-2020", "-n", "12", "--seed", "2", "--atmosphere", str(nc),
                 "--draw-weather", "-o", str(out), "--workers", "1", "--json"]) == 0
    rows = read_rows(out)
    times = {r["weather_time"] for r in rows}
    assert len(times) >= 3 and times <= {"2020-02-23T00:00:00Z", "2020-02-23T06:00:00Z", "2020-02-23T12:00:00Z",
                                         "2020-02-23T16:00:00Z", "2020-02-23T18:00:00Z"}
    assert len({round(r["apogee_m"], 6) for r in rows}) == len(times)  # each time its own air
    assert main(["montecarlo", "--preset", "ndrt-2020", "-n", "2", "--draw-weather", "-o", str(out)]) == 2
    assert "--draw-weather needs a reanalysis" in capsys.readouterr().err
    # a file of one time (the NDRT netCDF4 download): the study runs, and says the air is not dispersed
    one = nc.with_name("ndrt_2020_weather_data_ERA5_new.nc")
    assert main(["montecarlo", "--preset", "ndrt-2020", "-n", "3", "--atmosphere", str(one), "--draw-weather",
                 "-o", str(out), "--workers", "1"]) == 0
    assert "holds one time (2020-02-23T16:00:00Z); every case flies that air" in capsys.readouterr().err
