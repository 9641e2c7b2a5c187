"""``rocketfmu sensitivity`` on NDRT 2020: Sobol indices that sum to at most 1 and rank the
inputs as a one-at-a-time finite-difference estimate does; atomic outputs; bad input, exit 2."""

import json
import math

import numpy as np
import pytest

pytest.importorskip("SALib")

from rocketfmu.analysis.sensitivity import read_indices  # noqa: E402
from rocketfmu.analysis.studies import StudySpec, read_rows, run_case  # noqa: E402
from rocketfmu.cli import main  # noqa: E402

#: name -> (--disperse text, mean, standard deviation of the distribution)
DISPERSED = {"cd_scale": ("normal:1,0.05", 1.0, 0.05),
             "wind_speed": ("uniform:0,8", 4.0, 8.0 / math.sqrt(12.0)),
             "angle": ("normal:85,2", 85.0, 2.0)}
N = 128  # 128 (3 + 2) = 640 flights: about 4 core-seconds at ~6 ms a flight


def _oat(output: str) -> dict:
    """One-at-a-time estimate of each input's share of the spread: |d output / d x| sigma_x, the
    derivative a central difference of +-sigma/2 about the means."""
    spec = StudySpec("ndrt-2020")
    centre = {k: m for k, (_, m, _) in DISPERSED.items()}

    def value(case):
        r = run_case(spec, case)
        assert r["error"] is None
        return r[output] if output != "landing_radius_m" else math.hypot(r["landing_east_m"], r["landing_north_m"])

    out = {}
    for k, (_, m, s) in DISPERSED.items():
        hi, lo = value({**centre, k: m + s / 2}), value({**centre, k: m - s / 2})
        out[k] = abs(hi - lo) / s * s  # |d y / d x| (central difference over a step s) times sigma
    return out


def test_sensitivity_on_ndrt(tmp_path, capsys):
    out, png, rrd, flights = tmp_path / "s.parquet", tmp_path / "bars.png", tmp_path / "s.rrd", tmp_path / "f.csv"
    args = ["sensitivity", "--preset", "ndrt-2020", "-n", str(N), "--seed", "3", "--workers", "2",
            "-o", str(out), "--plot", str(png), "--rrd", str(rrd), "--flights", str(flights), "--json"]
    for k, (text, _, _) in DISPERSED.items():
        args += ["--disperse", f"{k}={text}"]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["flights"] == d["cost_flights"] == N * (len(DISPERSED) + 2)
    assert len(read_rows(flights)) == d["flights"]
    table = read_indices(out)
    assert len(table) == 4 * len(DISPERSED)
    assert {r["output"] for r in table} == {"apogee_m", "landing_radius_m", "landing_east_m", "landing_north_m"}
    assert png.read_bytes()[:4] == b"\x89PNG" and rrd.stat().st_size > 10_000
    assert not list(tmp_path.glob("*.part")) and not list(tmp_path.glob(".*"))
    assert [e["k"] for e in d["landing_ellipses"]] == [1.0, 2.0, 3.0]

    for output in ("apogee_m", "landing_radius_m"):
        rows = {r["input"]: r for r in table if r["output"] == output}
        s1 = np.array([rows[k]["S1"] for k in DISPERSED])
        conf = np.array([rows[k]["S1_conf"] for k in DISPERSED])
        st = np.array([rows[k]["ST"] for k in DISPERSED])
        st_conf = np.array([rows[k]["ST_conf"] for k in DISPERSED])
        # the first-order indices sum to at most 1, within their combined 95 % half-width
        assert s1.sum() <= 1.0 + math.sqrt(float((conf ** 2).sum())), (output, s1, conf)
        assert (st >= s1 - conf - st_conf).all()
        # Ranking: the total indices order the inputs as |d y/d x| sigma_x does.  Tolerance: only
        # inputs whose variance contributions (d_i sigma_i)^2 differ by more than a factor 1.5 are
        # ranked (a near-tie is not an ordering), and the order is read off ST, whose half-width
        # is the tighter; here every pair is ranked (apogee: cd_scale > angle >> wind_speed, the
        # first two a factor 2.2 apart; landing radius: wind_speed > angle >> cd_scale).
        oat = _oat(output)
        names = list(DISPERSED)
        ranked = 0
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                big, small = (a, b) if oat[a] > oat[b] else (b, a)
                if oat[big] ** 2 > 1.5 * oat[small] ** 2:
                    ranked += 1
                    assert rows[big]["ST"] > rows[small]["ST"], (output, big, small, oat, st)
        assert ranked == 3, oat
        # for a near-linear model the shares agree too: S1_i ~ (d_i sigma_i)^2 / sum, within 0.15
        lin = np.array([oat[k] ** 2 for k in names]) / sum(oat[k] ** 2 for k in names)
        assert np.abs(st - lin).max() < 0.15, (output, st, lin)


def test_failed_flights_are_refused_and_keep_the_earlier_table(tmp_path, capsys):
    out = tmp_path / "s.csv"
    out.write_text("earlier\n")
    # a launch angle below 0 deg is refused by the flight: some of the sample fails
    rc = main(["sensitivity", "--preset", "ndrt-2020", "-n", "4", "--seed", "1", "--workers", "1",
               "--disperse", "angle=uniform:-30,85", "-o", str(out)])
    assert rc == 1
    err = capsys.readouterr().err
    assert "flights failed; Sobol indices need every flight" in err and "case " in err
    assert out.read_text() == "earlier\n"  # nothing published
    assert not (tmp_path / "s.png").exists()


@pytest.mark.parametrize("extra, match", [
    ([], "--disperse: give at least one"),
    (["--disperse", "cd_scale=normal:1,0"], "constant input"),
    (["--disperse", "bogus=normal:1,0.1"], "unknown parameter 'bogus'"),
    (["--disperse", "cd_scale=uniform:2,1"], "LOW <= HIGH"),
    (["--disperse", "cd_scale=normal:1,0.1", "--allow-failures"], "--allow-failures"),
    (["--disperse", "cd_scale=normal:1,0.1", "--plot", "b.bmp"], "--plot 'b.bmp'"),
    (["--disperse", "cd_scale=normal:1,0.1", "--flights", "f.txt"], "--flights 'f.txt'"),
    (["--disperse", "cd_scale=normal:1,0.1", "--preset", "nope"], "preset 'nope'"),
])
def test_bad_input_is_one_line_exit_2(tmp_path, capsys, monkeypatch, extra, match):
    monkeypatch.chdir(tmp_path)
    args = ["sensitivity", "-n", "8", "-o", "s.parquet"] + extra
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("args, match", [
    (["sensitivity", "-n", "1", "--disperse", "cd_scale=normal:1,0.1", "-o", "s.parquet"], "-n 1"),
    (["sensitivity", "-n", "8", "--disperse", "cd_scale=normal:1,0.1", "-o", "s.txt"], "-o 's.txt'"),
    (["sensitivity", "--disperse", "cd_scale=normal:1,0.1", "-o", "s.parquet"], "-n"),
])
def test_bad_n_and_table_type(tmp_path, capsys, monkeypatch, args, match):
    monkeypatch.chdir(tmp_path)
    assert main(args) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and match in err, err
