"""Studies at scale (issue 27): cases as columns, the streaming table (the same rows as
run_study's, in case order), a bounded window of chunks, the summary read back from the table,
the progress bar's rate and time left, and the driver's memory flat in the number of flights."""

import json
import math
import os
import subprocess
import sys
import textwrap
from types import SimpleNamespace

import numpy as np
import pyarrow.parquet as pq
import pytest

from rocketfmu.analysis import studies
from rocketfmu.analysis.studies import (Cases, Distribution, StudySpec, first_rows, grid_cases, grid_columns,
                                        monte_carlo_cases, monte_carlo_columns, read_rows, run_case, run_study,
                                        sigma_ellipse, stream_study, summarize, summarize_table, with_weather_times)

#: The issue's dispersion of NDRT 2020 (parachutes and the day's ERA5 air, as the preset flies).
NDRT_DISPERSE = {"cd_scale": Distribution("normal", 1.0, 0.05), "wind_speed": Distribution("normal", 6.0, 1.5),
                 "wind_direction": Distribution("normal", 270.0, 15.0)}


def _old_monte_carlo_cases(dists, n, seed):
    """monte_carlo_cases as it was before the cases became columns (commit b0ad651), copied
    here as the reference of the draws."""
    rng = np.random.default_rng(seed)
    draws = {name: d.draw(rng, n) for name, d in dists.items()}
    return [{name: float(draws[name][i]) for name in dists} for i in range(n)]


def _same(a: dict, b: dict) -> bool:
    """Equal rows, key order included (NaN equal to NaN)."""
    return list(a) == list(b) and all(x == y or (isinstance(x, float) and math.isnan(x) and math.isnan(y))
                                      for x, y in zip(a.values(), b.values()))


def test_draws_are_the_same_as_before():
    dists = {**NDRT_DISPERSE, "angle": Distribution("uniform", 80.0, 90.0)}
    for seed in (0, 11, None):
        cols = monte_carlo_columns(dists, 1000, seed)
        if seed is None:  # unseeded: different each time, but made the same way
            assert len(list(cols)) == 1000
            continue
        assert list(cols) == _old_monte_carlo_cases(dists, 1000, seed) == monte_carlo_cases(dists, 1000, seed)
        # the columns themselves are numpy's draws, 8 bytes a flight and input
        assert all(v.dtype == np.float64 and v.nbytes == 8 * 1000 for v in cols.numbers.values())
    # no dispersion: n empty cases (every flight the rocket's own)
    assert list(monte_carlo_columns({}, 3, 1)) == [{}, {}, {}]


def test_weather_times_are_drawn_as_before():
    times = ["2020-02-23T00:00:00Z", "2020-02-23T06:00:00Z", "2020-02-23T12:00:00Z"]
    cases = with_weather_times(monte_carlo_columns(NDRT_DISPERSE, 50, 4), times, 4)
    # cli/study.py before issue 27: one time per case from default_rng(seed + 1)
    old = _old_monte_carlo_cases(NDRT_DISPERSE, 50, 4)
    for c, i in zip(old, np.random.default_rng(5).integers(0, len(times), 50)):
        c["weather_time"] = times[int(i)]
    assert list(cases) == old
    assert list(cases.chunk(10, 20)) == old[10:20] and len(cases.chunk(45, 60)) == 5


def test_grid_columns_are_grid_cases():
    params = {"angle": [85.0, 80.0, 75.0], "cd_scale": [0.9, 1.1], "wind_speed": [0.0, 2.5, 5.0, 7.5]}
    assert list(grid_columns(params)) == grid_cases(params)
    assert len(grid_columns(params)) == 24
    with pytest.raises(ValueError, match="different lengths"):
        Cases({"a": [1.0, 2.0], "b": [1.0]})


@pytest.mark.slow
def test_streamed_table_is_run_cases_rows(tmp_path):
    """200 seeded NDRT flights (parachutes, wind): the streamed table (2 workers, Parquet and
    CSV) holds, row for row and bit for bit, the rows of run_case flown one by one (what
    run_study's chunks held before issue 27), in case order; run_study's list is the same; the
    summary read back from the table is summarize's of those rows."""
    spec = StudySpec("ndrt-2020")
    cases = monte_carlo_cases(NDRT_DISPERSE, 200, seed=11)
    reference = [{"case": i, **run_case(spec, c)} for i, c in enumerate(cases)]
    assert all(r["error"] is None for r in reference)
    rows = run_study(spec, cases, workers=2, progress=False)
    assert all(_same(a, b) for a, b in zip(rows, reference)) and len(rows) == 200
    for ext in ("parquet", "csv"):
        out = tmp_path / f"mc.{ext}"
        assert stream_study(spec, monte_carlo_columns(NDRT_DISPERSE, 200, seed=11), out, workers=2,
                            progress=False) == 200
        table = read_rows(out)
        assert len(table) == 200 and all(_same(a, b) for a, b in zip(table, reference))
        summary, errors = summarize_table(out)
        assert summary == summarize([dict(r) for r in reference]) and errors == []
    # written in case order, whatever the order the chunks finished in
    assert pq.read_table(tmp_path / "mc.parquet", columns=["case"])["case"].to_pylist() == list(range(200))


def test_summary_of_a_table_with_failures(tmp_path):
    """Failed flights: counted, their first errors in case order, left out of the statistics;
    the landing ellipses are sigma_ellipse's of the other flights' landing points (to rounding)."""
    cases = monte_carlo_cases({"dry_mass_scale": Distribution("normal", 0.2, 0.5),
                               "wind_direction": Distribution("uniform", 0.0, 360.0)}, 40, seed=3)
    out = tmp_path / "f.csv"
    stream_study(StudySpec("model"), Cases({k: [c[k] for c in cases] for k in cases[0]}), out, workers=2,
                 progress=False)
    rows = read_rows(out)
    failed = [r for r in rows if r["error"] is not None]
    assert 0 < len(failed) < 40
    summary, errors = summarize_table(out, show_errors=3)
    assert summary["failed"] == len(failed) and summary["flights"] == 40
    assert errors == [{"case": r["case"], "error": r["error"]} for r in failed[:3]]
    ok = [r for r in rows if r["error"] is None]
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in ok])
    for e in summary["landing_ellipses"]:
        c, (a, b), ang = sigma_ellipse(pts, e["sigma"])
        # the same covariance summed in another order: equal to rounding
        assert [e["center_east_m"], e["center_north_m"], e["semi_major_m"], e["semi_minor_m"]] == \
            pytest.approx([c[0], c[1], a, b], rel=1e-12)
        # the bearing (clockwise from north) of the axis at ang (counter-clockwise from east)
        # (east, north) = (sin, cos) of the bearing is parallel to (cos, sin) of ang
        bearing = math.radians(e["major_axis_bearing_deg"])
        assert math.sin(bearing) * math.sin(ang) - math.cos(bearing) * math.cos(ang) == pytest.approx(0, abs=1e-12)
        assert 0 <= e["major_axis_bearing_deg"] < 180
    assert summary["apogee_m"]["mean"] == pytest.approx(np.mean([r["apogee_m"] for r in ok]), rel=1e-15)
    # the plot's sample: the first cases only, in case order, with what the plot reads
    first = first_rows(out, 10)
    assert [r["case"] for r in first] == list(range(10))
    assert set(first[0]) == {"case", "error", "apogee_m", "landing_east_m", "landing_north_m"}
    assert all(_same({k: r[k] for k in f}, f) for r, f in zip(rows, first))


def test_window_bounds_what_waits():
    """Task k starts only once every task before k - window has finished, and every result
    comes out; here the first task finishes last of its window."""
    started, running = [], []

    def submit(k, task):
        started.append(k)
        running.append(k)

    def wait():
        # finish the newest running task unless all of the window is running: then the oldest
        k = running.pop(0) if len(running) == 4 or len(started) == 20 else running.pop()
        assert max(started) < min(running + [k]) + 4  # never more than the window past the first unfinished
        return k, k

    results = list(studies._windowed(range(20), submit, wait, window=4))
    assert sorted(results) == list(range(20)) and started == list(range(20))
    assert results[:3] == [0, 1, 2] or results != sorted(results)


def test_an_interrupted_stream_keeps_the_chunks_that_finished_out_of_turn(tmp_path, monkeypatch):
    """Chunk 1 finishes, chunk 0 never does (interrupted): chunk 1's rows are in the table."""
    cases = Cases({"angle": [85.0, 80.0, 75.0, 70.0]})

    def results(spec, tasks, workers, engine, address):
        tasks = list(tasks)
        start, part = tasks[1]
        yield studies._run_chunk((spec, start, part))
        raise KeyboardInterrupt

    monkeypatch.setattr(studies, "_iter_results", results)
    out = tmp_path / "i.parquet"
    with pytest.raises(KeyboardInterrupt):
        stream_study(StudySpec("model"), cases, out, workers=2, progress=False)
    kept = read_rows(out)
    assert [r["case"] for r in kept] == [1] and kept[0]["angle"] == 80.0 and kept[0]["error"] is None


from test_studies import _Tty  # noqa: E402  (a fake terminal: the progress bar writes only to a TTY)


def test_progress_shows_rate_and_time_left(monkeypatch):
    clock = iter([0.0, 2.0, 10.0, 200.0, 200.5, 201.0])
    # the module's own clock only (as test_studies' progress test)
    monkeypatch.setattr(studies, "time", SimpleNamespace(perf_counter=lambda: next(clock)))
    tty = _Tty()
    bar = studies.Progress(20000, stream=tty)
    bar.update(500)  # 2 s: 250 flights/s, 19,500 left: 78 s
    assert tty.text == "\r[" + " " * 30 + "] 500/20000 flights, 2.0 s, 250 flights/s, 1 min 18 s left"
    bar.update(500)  # 10 s: 100 flights/s, 19,000 left: 190 s; the longer line overwrites
    line = tty.text.split("\r")[-1]
    second = "[#" + " " * 29 + "] 1000/20000 flights, 10.0 s, 100 flights/s, 3 min 10 s left"
    assert line == second
    bar.update(19000)  # 200 s: done; the shorter line is padded over the longer one before it
    last = "[" + "#" * 30 + "] 20000/20000 flights, 200.0 s, 100 flights/s, 0 s left"
    assert len(last) < len(second) and tty.text.split("\r")[-1] == last.ljust(len(second))
    bar.close()
    assert tty.text.endswith("\n")
    assert [studies.duration_text(s) for s in (0.4, 59.6, 61, 3599, 7260, math.inf)] == \
        ["0 s", "1 min 00 s", "1 min 01 s", "59 min 59 s", "2 h 01 min", "? s"]
    quiet = studies.Progress(10, stream=type("P", (), {"isatty": lambda self: False})())
    assert not quiet.enabled


#: The driver of a montecarlo run in its own process: its peak resident memory (kB).
_MEASURE = textwrap.dedent("""
    import json, resource, sys
    from rocketfmu.cli import main
    if __name__ == "__main__":
        n, out = sys.argv[1], sys.argv[2]
        code = main(["montecarlo", "--preset", "intro", "-n", n, "--seed", "1", "--workers", "2",
                     "--disperse", "cd_scale=normal:1,0.05", "--disperse", "wind_speed=uniform:0,8",
                     "-o", out, "--json"])
        print(json.dumps({"code": code, "maxrss_kb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss}))
""")


def peak_rss_mb(tmp_path, n: int, ext: str = "parquet") -> float:
    """Peak RSS (MB) of a process that runs `rocketfmu montecarlo` of n intro flights (2 workers)."""
    script = tmp_path / "measure.py"
    script.write_text(_MEASURE)
    env = {**os.environ, "MPLBACKEND": "Agg"}
    r = subprocess.run([sys.executable, str(script), str(n), str(tmp_path / f"mc{n}.{ext}")], capture_output=True,
                       text=True, timeout=600, env=env)
    assert r.returncode == 0, r.stderr
    res = json.loads(r.stdout.strip().splitlines()[-1])
    assert res["code"] == 0
    return res["maxrss_kb"] / 1024


@pytest.mark.slow
def test_memory_is_flat_in_the_number_of_flights(tmp_path):
    """20,000 and 60,000 intro flights through `rocketfmu montecarlo` (streaming, 2 workers): the
    driver's peak RSS grows by less than 10 MB + 64 bytes a flight.  The draws are 16 bytes a
    flight here, the summary reads the table back at some 40 bytes a flight, the plot draws at
    most PLOT_FLIGHTS = 10,000 flights; below ~20,000 flights the row groups and the plot still
    grow.  Before issue 27 (every row kept as a dict) the driver grew by 1.3 kB a flight
    (measured on this machine: 173.7 MB at 2,000 flights, 197.0 MB at 20,000), 52 MB here."""
    small = peak_rss_mb(tmp_path, 20000)
    large = peak_rss_mb(tmp_path, 60000)
    bound = 10.0 + 64 * 40000 / 2**20  # MB
    assert large - small < bound, f"peak RSS {small:.1f} MB at 20,000 flights, {large:.1f} MB at 60,000"
    assert len(read_rows(tmp_path / "mc60000.parquet")) == 60000
