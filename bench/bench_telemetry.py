"""Telemetry speed (issue: altimeter logs and simulated runs to MCAP).

- ingest of the PSAS TeleMetrum log (100 Hz, 1.9 MB) to MCAP: <= 1.5 s.
- MCAP writing: >= 100,000 state messages per second.
- reading back: at least as fast as mcap's own reader iterates the same file raw, within a factor 2.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from timing import interleaved, median_time

from rocketfmu import build_model, load_preset
from rocketfmu.telemetry import read_log
from rocketfmu.simulate import Settings, simulate
from rocketfmu.telemetry import read_mcap, write_flight_log, write_simulation

ROOT = Path(__file__).resolve().parents[1]
PSAS = ROOT / "flightlogs/psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv"


def run(quick: bool = False):
    tmp = Path(tempfile.mkdtemp(prefix="bench-tel-"))
    n = 3 if quick else 7
    rows = []
    t_ingest = median_time(lambda: write_flight_log(read_log(PSAS), tmp / "psas.mcap"), n)
    rows.append(dict(name="ingest PSAS TeleMetrum log (1.9 MB, 5045 rows) to MCAP", value=t_ingest, unit="s",
                     target="<= 1.5 s", **{"pass": t_ingest <= 1.5}))
    # a long simulated run: enterprise rk4 at 0.5 ms, ~125,000 states
    r = simulate(build_model(load_preset("enterprise")), Settings(method="rk4", dt_s=0.0005))
    n_msg = len(r.t)
    t_write = median_time(lambda: write_simulation(r, tmp / "sim.mcap"), n)
    rate = n_msg / t_write
    rows.append(dict(name="MCAP writing (SimState messages)", value=rate, unit="msg/s", target=">= 100000",
                     note=f"{n_msg} messages in {t_write:.3f} s", **{"pass": rate >= 100_000}))

    def raw():
        from mcap.reader import make_reader
        with open(tmp / "sim.mcap", "rb") as fh:
            for _ in make_reader(fh).iter_messages(log_time_order=False):
                pass

    times = interleaved({"ours": lambda: read_mcap(tmp / "sim.mcap"), "raw": raw}, n)
    ratio = times["ours"] / times["raw"]
    rows.append(dict(name="read_mcap (decoded objects) / mcap raw iteration", value=ratio, unit="x", target="<= 2x",
                     note=f"ours {times['ours'] * 1e3:.0f} ms, raw {times['raw'] * 1e3:.0f} ms for {n_msg} messages",
                     **{"pass": ratio <= 2.0}))
    return rows
