"""MCAP: write-then-read round trips (logs and simulations), real clients (rerun mcap check, Rerun's
importer), and the log CLI."""

import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from rocketfmu import build_model, load_preset
from rocketfmu.cli import main
from rocketfmu.logreaders import read_log
from rocketfmu.simulate import Settings, simulate
from rocketfmu.telemetry import mcap_info, read_mcap, write_flight_log, write_simulation

LOGS = ["psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv", "ndrt_2020/ndrt_2020_flight_data.csv",
        "samples/ISSUIUC_20211030_TeleMetrum.csv", "psas_launch10_2013/launch-output_sim.csv"]
RERUN = shutil.which("rerun", path=os.path.dirname(sys.executable)) or shutil.which("rerun") or "rerun"


def same(a, b):
    if a is None or b is None:
        return a is None and b is None
    return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)


@pytest.mark.parametrize("rel", LOGS)
def test_log_round_trip(flightlogs, tmp_path, rel):
    log = read_log(flightlogs / rel)
    back = read_mcap(write_flight_log(log, tmp_path / "f.mcap")).flight
    for name in ("t", "altitude", "vertical_velocity", "acceleration", "pressure", "temperature", "latitude",
                 "longitude", "gps_altitude"):
        assert same(getattr(back, name), getattr(log, name)), name
    assert back.velocity_derived == log.velocity_derived and back.is_prediction == log.is_prediction
    assert back.metadata == log.metadata
    assert back.events == log.events
    assert [c.name for c in back.channels] == [c.name for c in log.channels]
    for a, b in zip(back.channels, log.channels):
        assert a.unit == b.unit and same(a.t, b.t) and same(a.values, b.values)
    assert back.text_channels == log.text_channels
    assert back.source_bytes == log.source_bytes == (flightlogs / rel).read_bytes()


def test_simulation_round_trip(tmp_path):
    cfg = load_preset("mostly-harmless")
    r = simulate(build_model(cfg), Settings(method="rk4", dt_s=0.01), name=cfg.name)
    out = read_mcap(write_simulation(r, tmp_path / "s.mcap", config={"rocket": cfg.name},
                                     attachments={"rocket.toml": cfg.path.read_bytes()}))
    s = out.sim["series"]
    for ours, theirs in (("t", "t_s"), ("x", "x_m"), ("altitude", "altitude_m"), ("mass", "mass_kg"),
                         ("thrust", "thrust_n"), ("mach", "mach"), ("stage", "stage"), ("phase", "phase")):
        assert np.array_equal(s[theirs], getattr(r, ours)), ours
    assert [e["name"] for e in out.sim["events"]] == [e.kind.value for e in r.events]
    assert out.metadata["summary"]["apogee_m"] == r.summary.apogee_m and out.metadata["rocket"] == cfg.name
    assert out.attachments["rocket.toml"] == cfg.path.read_bytes()


def test_info_counts(flightlogs, tmp_path):
    log = read_log(flightlogs / LOGS[0])
    info = mcap_info(write_flight_log(log, tmp_path / "f.mcap"))
    counts = {c["topic"]: c["messages"] for c in info["channels"]}
    assert counts["/flight/state"] == len(log.t) == counts["/flight/raw/0"]
    assert counts["/flight/events"] == len(log.events)
    assert info["apogee_m"] == pytest.approx(log.apogee_m)
    assert info["duration_s"] == pytest.approx(log.t[-1] - log.t[0])


def test_pre_liftoff_samples_offset_not_lost(flightlogs, tmp_path):
    log = read_log(flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv")  # starts at -1.08 s
    assert log.t[0] < 0
    out = read_mcap(write_flight_log(log, tmp_path / "f.mcap"))
    assert out.metadata["log_time_offset_ns"] == int(round(-log.t[0] * 1e9))
    assert np.array_equal(out.flight.t, log.t)


def test_rerun_mcap_check_and_import(flightlogs, tmp_path):
    log_path = write_flight_log(read_log(flightlogs / LOGS[0]), tmp_path / "f.mcap")
    r = simulate(build_model(load_preset("enterprise")), Settings(method="rk4", dt_s=0.05), name="enterprise")
    sim_path = write_simulation(r, tmp_path / "s.mcap")
    for p in (log_path, sim_path):
        check = subprocess.run([RERUN, "mcap", "check", str(p)], capture_output=True, text=True, timeout=120)
        assert check.returncode == 0, check.stdout + check.stderr
        assert "ok" in check.stdout and "error" not in check.stdout.lower()
    rrd = tmp_path / "s.rrd"
    conv = subprocess.run([RERUN, "mcap", "convert", str(sim_path), "-o", str(rrd)], capture_output=True, text=True,
                          timeout=120)
    assert conv.returncode == 0, conv.stderr
    import rerun.chunk as rc

    rows = []
    for chunk in rc.RrdReader(rrd).stream().collect().stream():
        if chunk.entity_path == "/sim/state" and not chunk.is_static:
            col = chunk.to_record_batch().column("rocketfmu.SimState:message")
            rows += [m[0] for m in col.to_pylist()]
    rows.sort(key=lambda m: m["t_s"])
    assert len(rows) == len(r.t)
    assert [m["altitude_m"] for m in rows] == pytest.approx(r.altitude.tolist(), rel=0, abs=0)
    assert [m["stage"] for m in rows] == r.stage.tolist()


def test_cli_ingest_and_info(flightlogs, tmp_path, capsys):
    out = tmp_path / "f.mcap"
    assert main(["log", "ingest", str(flightlogs / LOGS[1]), "-o", str(out), "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["format"] == "raven-fip" and d["samples"] == 1819
    assert main(["log", "info", str(out), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["apogee_m"] == pytest.approx(d["apogee_m"])
    assert main(["log", "ingest", str(flightlogs / "README.md"), "-o", str(tmp_path / "x.mcap")]) == 2
    err = capsys.readouterr().err
    assert "matches no known log format" in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "x.mcap").exists()
    assert main(["log", "ingest", str(flightlogs / LOGS[1]), "--map", "time=nope", "-o", str(tmp_path / "y.mcap")]) == 2
    assert "--map" in capsys.readouterr().err


def test_cli_simulate_out(tmp_path, capsys):
    out = tmp_path / "run.mcap"
    assert main(["simulate", "--preset", "ndrt-2020", "--out", str(out)]) == 0
    c = read_mcap(out)
    assert c.sim is not None and c.metadata["rocket"]["name"] == "ndrt-2020"
    assert set(c.attachments) == {"ndrt-2020.toml", "Cesaroni_4895L1395-P.eng"}
