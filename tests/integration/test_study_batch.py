"""A study's flights in one kernel call a chunk (Model.simulate_batch, issue 27), and the study step.

- The batch flies the cases run_case flies, to the bit: the same kernel, the same launch values
  (studies._launch_changes is the one rule of both), the same summary rules.
- Cases the batch cannot take (a key other than the launch values, a value out of range) fly
  alone, with the same rows (errors included) as run_case's.
- A study's rk45 flight has no largest step unless --dt or the file gives one
  (studies.study_settings); its outputs stay within the stated bounds of a converged flight.
"""

import math
import re

import numpy as np
import pytest

from rocketfmu.analysis import studies
from rocketfmu.analysis.studies import (OUTPUTS, Distribution, StudySpec, monte_carlo_cases, run_case, run_cases,
                                        study_settings)
from rocketfmu.core import accel

pytestmark = pytest.mark.skipif(not accel.AVAILABLE, reason="the batch flights are the compiled kernel's")

NDRT = {"cd_scale": Distribution("normal", 1.0, 0.05), "wind_speed": Distribution("normal", 6.0, 1.5),
        "wind_direction": Distribution("normal", 270.0, 15.0)}


def rows_alone(spec, cases):
    return np.array([[math.nan if r[k] is None else r[k] for k in OUTPUTS] for r in (run_case(spec, c) for c in cases)]).T


def assert_same(a, b):
    assert a.shape == b.shape
    assert np.array_equal(np.isnan(a), np.isnan(b))
    assert np.array_equal(a[~np.isnan(a)], b[~np.isnan(b)])  # to the bit


@pytest.mark.parametrize("options", [{}, {"dt_s": 0.05}, {"recovery": False}, {"frame": "xy", "method": "rk4"},
                                     {"method": "euler", "dt_s": 0.02}])
def test_batch_equals_each_case_alone(options):
    spec = StudySpec("ndrt-2020", **options)
    cases = monte_carlo_cases(NDRT, 12, seed=3)
    assert studies._batch_flight(spec) is not None
    out, errors = run_cases(spec, cases)
    assert errors == []
    assert_same(out, rows_alone(spec, cases))


def test_batch_takes_every_launch_key_and_the_tilted_and_headwind_rules():
    spec = StudySpec("enterprise")
    cases = [{"angle": 84.0, "heading": 370.0, "rail_length": 2.0, "cd_scale": 1.1, "thrust_scale": 0.97,
              "wind_speed": 4.0, "wind_direction": 200.0},
             {"angle": 91.5, "wind_speed": -3.0},  # past vertical: tilted the other way; a negative draw: headwind
             {"wind_speed": 2.0}]
    assert all(studies._case_launch(spec, studies.effective_case(c)) is not None for c in cases)
    out, errors = run_cases(spec, cases)
    assert errors == []
    assert_same(out, rows_alone(spec, cases))


def test_cases_the_batch_cannot_take_fly_alone_with_their_errors():
    spec = StudySpec("enterprise")
    cases = [{"cd_scale": 1.0}, {"wind_speed": 150.0}, {"dry_mass_scale": 1.02, "cd_scale": 0.9}, {"angle": -5.0},
             {"cd_scale": 0.95}]
    assert studies._case_launch(spec, cases[1]) is None  # out of range
    assert studies._case_launch(spec, cases[2]) is None  # not a launch value
    out, errors = run_cases(spec, cases)
    alone = [run_case(spec, c) for c in cases]
    assert [j for j, _ in errors] == [1, 3]
    assert errors == [(j, alone[j]["error"]) for j in (1, 3)]
    assert "wind speed 150 m/s must be between 0 and 100" in errors[0][1]
    assert_same(out, rows_alone(spec, cases))


def test_no_batch_for_air_brakes_fmus_or_without_the_kernel(monkeypatch):
    assert studies._batch_flight(StudySpec("enterprise", fmu=True)) is None
    studies._CACHE.clear()
    monkeypatch.setattr(accel, "AVAILABLE", False)
    assert studies._batch_flight(StudySpec("enterprise")) is None
    studies._CACHE.clear()


def test_study_step_has_no_cap_unless_given(tmp_path):
    cfg = studies.base_config(StudySpec("ndrt-2020"))
    assert cfg.dt_s is None
    assert study_settings(cfg).dt_s is None and study_settings(cfg).method == "rk45"
    assert study_settings(studies._configured(StudySpec("ndrt-2020", dt_s=0.05), {})).dt_s == 0.05
    assert study_settings(studies._configured(StudySpec("ndrt-2020", method="rk4"), {})).dt_s == 0.01  # fixed step
    # a file's own [simulation] dt_s is kept
    from rocketfmu.rocket import preset_path
    text = preset_path("enterprise").read_text()
    assert "[simulation]" not in text
    f = tmp_path / "capped.toml"
    f.write_text(text + "\n[simulation]\ndt_s = 0.02\n")
    assert study_settings(studies.base_config(StudySpec(str(f)))).dt_s == 0.02


# The bounds docs/studies.md "Step" states, against a converged flight (rtol 1e-10, steps <= 0.01 s):
# measured 1.3e-7 (apogee, times), 5.2e-6 (points), 2.2e-4 (step-end maxima) over 40 NDRT cases.
BOUNDS = {"apogee_m": 1e-6, "apogee_time_s": 1e-6, "landing_time_s": 1e-6, "landing_distance_m": 2e-5,
          "landing_east_m": 2e-5, "landing_north_m": 2e-5, "apogee_east_m": 2e-5, "apogee_north_m": 2e-5,
          "max_speed_m_s": 1e-3, "max_mach": 1e-3, "max_acceleration_m_s2": 1e-9}


@pytest.mark.slow
def test_study_default_step_is_within_its_bounds_of_a_converged_flight():
    cases = monte_carlo_cases(NDRT, 6, seed=1)
    fast = StudySpec("ndrt-2020")
    ref = StudySpec("ndrt-2020", dt_s=0.01, rtol=1e-10)
    for c in cases:
        a, b = run_case(fast, c), run_case(ref, c)
        for k, bound in BOUNDS.items():
            assert abs(a[k] - b[k]) <= bound * max(abs(b[k]), 1.0), (k, a[k], b[k])


def test_a_study_without_the_kernel_flies_the_same_unbounded_steps(monkeypatch):
    """A host without the compiled kernel flies a study's case through the pure-Python stepper at
    the same study step (rk45 without a largest step): its row equals the kernel's to 1e-9."""
    spec = StudySpec("intro")
    case = {"cd_scale": 1.05, "wind_speed": 3.0, "wind_direction": 200.0}
    fast = run_case(spec, case)
    studies._CACHE.clear()
    monkeypatch.setattr(accel, "AVAILABLE", False)
    slow = run_case(spec, case)
    studies._CACHE.clear()
    assert slow["error"] is None and fast["error"] is None
    for k in OUTPUTS:
        assert slow[k] == pytest.approx(fast[k], rel=1e-9, abs=1e-9), k


@pytest.mark.parametrize("options", [{"rtol": 2.0}, {"dt_s": -1.0}])
def test_a_bad_study_setting_is_every_rows_error_as_without_the_batch(options):
    """A setting no flight can take is reported in each case's row (as run_case does), not raised
    from the batch's set-up."""
    spec = StudySpec("enterprise", **options)
    out, errors = run_cases(spec, [{"cd_scale": 1.0}, {"angle": 80.0}])
    assert [j for j, _ in errors] == [0, 1]
    assert errors[0][1] == run_case(spec, {"cd_scale": 1.0})["error"] and "ConfigError" in errors[0][1]
    assert np.isnan(out).all()


def test_a_case_value_that_is_not_a_number_flies_alone():
    spec = StudySpec("enterprise")
    out, errors = run_cases(spec, [{"cd_scale": None}, {"cd_scale": 1.0}])
    assert studies._case_launch(spec, {"cd_scale": None}) is None
    assert [j for j, _ in errors] == [0] and errors[0][1] == run_case(spec, {"cd_scale": None})["error"]
    assert np.isfinite(out[:, 1]).all()


def test_a_flight_the_kernel_cannot_finish_reports_its_time():
    """An infinite thrust scale passes the range checks; the kernel stops on a step-size
    underflow (status 1) and the case flies alone, its row naming the time as the Python stepper
    does (the kernel's text used to read a literal %.17g)."""
    spec = StudySpec("enterprise")
    out, errors = run_cases(spec, [{"thrust_scale": math.inf}, {"thrust_scale": 1.0}])
    assert [j for j, _ in errors] == [0]
    assert re.fullmatch(r"ArithmeticError: rk45 step size underflow at t = [0-9.e+-]+ s", errors[0][1]), errors[0][1]
    assert np.isfinite(out[:, 1]).all()


def test_at_the_former_step_a_study_equals_the_last_release():
    """Issue 27: at --dt 0.05 (the study default before it) the rows equal the last release's to
    1e-9.  Regression values: tests/data/study_rows_04d22c8.json (run_case rows of commit 04d22c8,
    ndrt-2020, enterprise and irec, five dispersed cases each)."""
    import json
    from pathlib import Path

    ref = json.loads((Path(__file__).parents[1] / "data" / "study_rows_04d22c8.json").read_text())
    assert tuple(ref["outputs"]) == OUTPUTS
    for rocket, rows in ref["rows"].items():
        out, errors = run_cases(StudySpec(rocket, dt_s=0.05), ref["cases"])
        assert errors == []
        for j, row in enumerate(rows):
            for k, want in zip(OUTPUTS, row):
                assert out[OUTPUTS.index(k), j] == pytest.approx(want, rel=1e-9, abs=1e-9), (rocket, j, k)
