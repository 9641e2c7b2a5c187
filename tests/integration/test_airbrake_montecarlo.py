"""Monte Carlo of the air brakes (issue 24): the case keys airbrake_target, airbrake_noise,
airbrake_delay and airbrake_cd_scale (analysis.studies), each row's airbrake_target_m and
apogee_error_m, the summary's airbrakes block, and the CLI's one-line refusals.

Rockets: the session fixture ``airbrake_irec_file`` (tests/conftest.py: the irec preset with a
made-up flat-plate table, Cd 1.2 on 0.02 m^2, schedule [[0, 1]]) and the same rocket and table
flying the built-in controller instead (``target_file`` below, target 6770.6 m: 150 m below its
closed-brake apogee 6920.6 m, docs/airbrakes.md).  Few flights, one worker (but one test of two).
"""

from __future__ import annotations

import json
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest

from rocketfmu.analysis.studies import (AIRBRAKE_CASE_KEYS, WITHIN_M, Distribution, StudySpec, airbrake_summary,
                                        case_seed, monte_carlo_columns, parse_distribution, parse_range, read_rows,
                                        run_case, run_study, summarize, summarize_table)
from rocketfmu.cli import main
from rocketfmu.core.errors import ConfigError

#: The closed-brake apogee of the irec preset with that table, m (docs/airbrakes.md, measured there).
CLOSED_APOGEE_M = 6920.6
TARGET_M = CLOSED_APOGEE_M - 150.0


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


@pytest.fixture(scope="module")
def target_file(airbrake_irec_file, tmp_path_factory):
    """airbrake_irec_file's rocket and table, flying the built-in controller (target 6770.6 m,
    max_rate_per_s = 2, exact readings) instead of the schedule."""
    text = airbrake_irec_file.read_text().replace("schedule = [[0.0, 1.0]]\n",
                                                  f"max_rate_per_s = 2.0\ntarget_apogee_m = {TARGET_M!r}\n")
    assert "target_apogee_m" in text and "schedule" not in text.split("[airbrakes]")[1]
    p = airbrake_irec_file.parent / "target.toml"
    p.write_text(text)
    return p


@pytest.fixture(autouse=True)
def _quiet():
    # The brakes open above the table's last Mach (2) at irec's 2.27: a warning per flight.
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        yield


def fly(rocket, cases, **kw):
    return run_study(StudySpec(str(rocket), **kw), cases, workers=1, progress=False)


OUTPUTS_COMPARED = ("apogee_m", "apogee_time_s", "landing_distance_m", "max_speed_m_s")


# ------------------------------------------------------------------ each key does what it says

def test_cd_scale_one_is_the_undispersed_flight_and_more_cd_flies_lower(airbrake_irec_file):
    """A schedule (open from burnout): airbrake_cd_scale 1 is the file's flight to 1e-9, and the
    apogee falls as the brakes' Cd grows (more drag, same level)."""
    rows = fly(airbrake_irec_file, [{}, {"airbrake_cd_scale": 1.0}, {"airbrake_cd_scale": 0.5},
                                    {"airbrake_cd_scale": 1.5}, {"airbrake_cd_scale": 0.0}])
    assert all(r["error"] is None for r in rows)
    for k in OUTPUTS_COMPARED:
        assert rows[1][k] == pytest.approx(rows[0][k], rel=1e-9)
    apogees = [rows[i]["apogee_m"] for i in (4, 2, 1, 3)]  # scale 0, 0.5, 1, 1.5
    assert all(b < a - 50.0 for a, b in zip(apogees, apogees[1:])), apogees
    # scale 0: no brake drag at all, the closed-brake apogee (docs/airbrakes.md: 6920.60 m, rk45 defaults)
    assert apogees[0] == pytest.approx(CLOSED_APOGEE_M, abs=0.1)
    # a schedule's rocket has no target: no target or error columns, no airbrakes block
    assert "apogee_error_m" not in rows[0] and "airbrakes" not in summarize(rows)


def test_cd_scale_is_unknown_to_the_controller(target_file):
    """airbrake_cd_scale scales the table the flight flies, not the one the built-in controller
    predicts with: it believes the rocket file's nominal rocket (studies._run_library's
    airbrake_belief), so its predictions are off and its feedback works them off, nearly: the
    apogee differs from the nominal case's and still meets the target within 30 m (measured on
    the flat-plate irec, target 6770.6 m: -1.5 m nominal, -0.2 m at Cd 0.7, -3.1 m at 1.3)."""
    rows = fly(target_file, [{}, {"airbrake_cd_scale": 0.7}, {"airbrake_cd_scale": 1.3}])
    assert all(r["error"] is None for r in rows)
    for r in rows[1:]:
        assert r["apogee_error_m"] != rows[0]["apogee_error_m"]  # the flight did fly other brakes
        assert abs(r["apogee_error_m"]) < WITHIN_M


def test_dispersed_targets_are_each_rows_target(target_file):
    """Each row's airbrake_target_m is its drawn airbrake_target, its apogee_error_m the apogee
    minus it; with exact readings the controller meets targets inside its reach within 30 m
    (docs/airbrakes.md: 150 m below the closed apogee, -0.012 %)."""
    cases = monte_carlo_columns({"airbrake_target": Distribution("uniform", 6500.0, 6850.0)}, 6, seed=11)
    rows = fly(target_file, cases)
    drawn = cases.numbers["airbrake_target"].tolist()
    assert [r["airbrake_target_m"] for r in rows] == drawn
    for r in rows:
        assert r["error"] is None
        assert r["apogee_error_m"] == pytest.approx(r["apogee_m"] - r["airbrake_target_m"], abs=1e-9)
        assert abs(r["apogee_error_m"]) < WITHIN_M
    assert np.ptp([r["apogee_m"] for r in rows]) > 150.0  # the apogee follows the target


def test_noise_seeds_come_from_the_study_seed_and_the_case_index(target_file, tmp_path):
    """Dispersed noise: each case's seed is case_seed(study seed, index), in its row; a rerun gives
    the same table bit for bit; the row's seed and noise in the rocket file re-fly that case."""
    dists = {"airbrake_noise": Distribution("uniform", 0.2, 1.0)}
    spec = StudySpec(str(target_file), seed=5)
    a = run_study(spec, monte_carlo_columns(dists, 4, 5), tmp_path / "a.parquet", workers=1, progress=False)
    b = run_study(spec, monte_carlo_columns(dists, 4, 5), workers=1, progress=False)
    assert [r["airbrake_seed"] for r in a] == [float(case_seed(5, i)) for i in range(4)]
    assert a == b and read_rows(tmp_path / "a.parquet") == a
    other = run_study(StudySpec(str(target_file), seed=6), monte_carlo_columns(dists, 4, 5), workers=1,
                      progress=False)
    assert [r["airbrake_seed"] for r in other] != [r["airbrake_seed"] for r in a]
    assert [r["apogee_m"] for r in other] != [r["apogee_m"] for r in a]
    # re-fly case 2 alone with its seed and noise in the file
    r2 = a[2]
    alone = target_file.parent / "alone.toml"
    alone.write_text(target_file.read_text() + f"sensor_noise_m = {r2['airbrake_noise']!r}\n"
                                               f"seed = {int(r2['airbrake_seed'])}\n")
    assert run_case(StudySpec(str(alone)), {})["apogee_m"] == pytest.approx(r2["apogee_m"], rel=1e-12)


def test_noise_zero_is_exact_readings_and_negative_draws_fly_as_zero(target_file):
    rows = fly(target_file, [{}, {"airbrake_noise": 0.0}, {"airbrake_noise": -0.4}, {"airbrake_noise": 1.0}], seed=3)
    for k in OUTPUTS_COMPARED:
        assert rows[1][k] == pytest.approx(rows[0][k], rel=1e-9)
        assert rows[2][k] == pytest.approx(rows[0][k], rel=1e-9)
    # 1 m of noise: the bias low docs/airbrakes.md measures (-1.5 % on this rocket at 150 m below)
    assert rows[3]["apogee_error_m"] < rows[0]["apogee_error_m"] - 20.0
    s = summarize(rows)["airbrakes"]
    assert s["clipped_to_zero"] == {"airbrake_noise": 1}


def test_delay_is_flown(target_file):
    """airbrake_delay 0 is the file's flight; a 2 s delay (no reading for the first 2 s of the
    coast) changes the apogee (measured: by 0.44 m)."""
    rows = fly(target_file, [{}, {"airbrake_delay": 0.0}, {"airbrake_delay": 2.0}])
    assert rows[1]["apogee_m"] == pytest.approx(rows[0]["apogee_m"], rel=1e-9)
    assert abs(rows[2]["apogee_m"] - rows[0]["apogee_m"]) > 0.05


def test_same_rows_for_one_and_two_workers(target_file):
    cases = monte_carlo_columns({"airbrake_noise": Distribution("normal", 0.5, 0.2)}, 8, seed=2)
    spec = StudySpec(str(target_file), seed=2)
    one = run_study(spec, cases, workers=1, progress=False)
    two = run_study(spec, cases, workers=2, progress=False)
    assert one == two


# ------------------------------------------------------------------ the summary

def test_summary_is_the_rows_statistics(target_file, tmp_path):
    """The airbrakes block of summarize_table (read back from the table) and of summarize equals the
    statistics recomputed here from the rows, to 1e-9: mean error, standard deviations (ddof 1),
    the fraction within 30 m, n."""
    dists = {"airbrake_target": Distribution("normal", 6700.0, 40.0), "airbrake_noise": Distribution("normal", 0.4, 0.3),
             "cd_scale": Distribution("normal", 1.0, 0.03)}
    out = tmp_path / "mc.parquet"
    rows = run_study(StudySpec(str(target_file), seed=1), monte_carlo_columns(dists, 20, 1), out, workers=1,
                     progress=False)
    ok = [r for r in rows if r["error"] is None]
    e = np.array([r["apogee_m"] - r["airbrake_target_m"] for r in ok])
    a = np.array([r["apogee_m"] for r in ok])
    t = np.array([r["airbrake_target_m"] for r in ok])
    within = np.mean(np.abs(e) <= 30.0)
    assert 0.0 < within < 1.0  # the band is tested on both sides
    from_table, _ = summarize_table(out)
    for s in (from_table["airbrakes"], summarize(rows)["airbrakes"]):
        assert s["n"] == len(ok) == 20
        assert s["target_m"] == pytest.approx(t.mean(), abs=1e-9)
        assert s["mean_error_m"] == pytest.approx(e.mean(), abs=1e-9)
        assert s["error_std_m"] == pytest.approx(e.std(ddof=1), abs=1e-9)
        assert s["apogee_std_m"] == pytest.approx(a.std(ddof=1), abs=1e-9)
        assert s["target_std_m"] == pytest.approx(t.std(ddof=1), abs=1e-9)
        assert s["fraction_within"] == pytest.approx(within, abs=1e-12)
        assert s["within_m"] == 30.0
        assert s.get("clipped_to_zero", {}) == {"airbrake_noise": sum(1 for r in ok if r["airbrake_noise"] < 0)}


def test_undispersed_target_is_the_target():
    s = airbrake_summary([6769.0, 6801.0, math.nan], [6770.6] * 3, [-1.6, 30.4, math.nan])
    assert s["target_m"] == 6770.6 and s["target_std_m"] == 0.0 and s["n"] == 2
    assert s["fraction_within"] == 0.5  # 30.4 m is outside the band


def test_cli_montecarlo_prints_and_writes_the_airbrakes_block(target_file, tmp_path, capsys):
    out = tmp_path / "mc.csv"
    args = ["montecarlo", "--rocket", target_file, "-n", "5", "--seed", "4", "--workers", "1", "--disperse",
            "airbrake_noise=normal:0.3,0.1", "--disperse", "airbrake_cd_scale=normal:1,0.1", "-o", out]
    code, text, _ = run(capsys, *args)
    assert code == 0 and "air brakes: target 6770.6 m" in text and "within 30 m of the target (5 flights)" in text
    code, js, _ = run(capsys, *args, "--json")
    b = json.loads(js)["airbrakes"]
    rows = read_rows(out)
    assert b["n"] == 5 and b["mean_error_m"] == pytest.approx(np.mean([r["apogee_error_m"] for r in rows]), abs=1e-9)
    assert [r["airbrake_seed"] for r in rows] == [float(case_seed(4, i)) for i in range(5)]


# ------------------------------------------------------------------ refusals

@pytest.mark.parametrize("key", AIRBRAKE_CASE_KEYS)
def test_keys_need_a_rocket_with_airbrakes(key, tmp_path, capsys):
    code, _, err = run(capsys, "montecarlo", "--preset", "irec", "-n", "2", "--workers", "1", "--disperse",
                       f"{key}=normal:1,0.1", "-o", tmp_path / "x.parquet")
    assert code == 2 and err.count("\n") == 1
    assert f"error: {key}: rocket 'irec' has no [airbrakes] table" in err
    assert not (tmp_path / "x.parquet").exists()


@pytest.mark.parametrize("key", ["airbrake_target", "airbrake_noise", "airbrake_delay"])
def test_controller_keys_refused_for_a_schedule(key, airbrake_irec_file, tmp_path):
    """Through the console script: exit 2, one line naming the key and the schedule."""
    r = subprocess.run([sys.executable, "-m", "rocketfmu.cli", "montecarlo", "--rocket", str(airbrake_irec_file),
                        "-n", "2", "--workers", "1", "--disperse", f"{key}=normal:5,0.1", "-o",
                        str(tmp_path / "x.parquet")], capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "Traceback" not in r.stderr
    assert f"{key}: rocket" in r.stderr and "flies its air brakes on a schedule" in r.stderr


def test_a_schedule_may_disperse_its_cd(airbrake_irec_file, tmp_path, capsys):
    code, text, _ = run(capsys, "sweep", "--rocket", airbrake_irec_file, "--workers", "1", "--param",
                        "airbrake_cd_scale=0.5,1.5", "-o", tmp_path / "s.parquet")
    assert code == 0 and "air brakes" not in text
    a, b = (r["apogee_m"] for r in read_rows(tmp_path / "s.parquet"))
    assert b < a


@pytest.mark.parametrize("spec, match", [
    ("airbrake_noise=uniform:-0.1,0.5", "LOW must be >= 0"),
    ("airbrake_cd_scale=uniform:-1,1", "LOW must be >= 0"),
    ("airbrake_target=normal:-5,1", "MEAN must be a finite number > 0"),
    ("airbrake_target=uniform:0,100", "LOW must be a finite number > 0"),
])
def test_distributions_out_of_the_keys_range_refused(spec, match):
    with pytest.raises(ConfigError, match=match):
        parse_distribution(spec)


@pytest.mark.parametrize("spec, match", [("airbrake_delay=-1,0,1", ">= 0"), ("airbrake_target=0,100", "> 0")])
def test_sweep_values_out_of_range_refused(spec, match):
    with pytest.raises(ConfigError, match=match):
        parse_range(spec)


@pytest.mark.parametrize("workers", [1, 2])
def test_a_warning_every_flight_gives_is_shown_once_a_process(target_file, tmp_path, workers):
    """Every flight of this rocket opens its brakes past the table's last Mach (a warning with its
    own numbers each time): the study shows the first of the kind once per process (the driver
    with 1 worker, each worker with 2), saying the others are not repeated, instead of a line a
    flight.  In a fresh process: the test's own warning filters would hide them."""
    import subprocess
    import sys

    r = subprocess.run([sys.executable, "-m", "rocketfmu.cli", "montecarlo", "--rocket", str(target_file), "-n", "12",
                        "--seed", "1", "--workers", str(workers), "--disperse", "cd_scale=normal:1,0.05",
                        "-o", str(tmp_path / "mc.parquet")], capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    lines = [ln for ln in r.stderr.splitlines() if "the air brakes flew open at Mach" in ln]
    assert 1 <= len(lines) <= workers, r.stderr
    assert all("the study's other warnings of this kind are not repeated" in ln for ln in lines)


@pytest.mark.parametrize("native", [False, True])
def test_fmu_studies_refuse_an_air_brake_rocket_in_one_line(target_file, native):
    """A study's FMU cases do not drive airbrake_level: refused before any flight, one line (the
    native path once failed unpacking the three FMUs of an air-brake rocket)."""
    with pytest.raises(ConfigError, match=r"has \[airbrakes\]; a study's FMU cases do not drive"):
        run_study(StudySpec(str(target_file), fmu=True, native=native), [{}], workers=1, progress=False)
