"""Rerun side speed (issue: predicted vs recorded in Rerun).

- compare of the PSAS TeleMetrum log against a simulated flight, written to .rrd: <= 3 s.
- logging into Rerun: >= 1,000,000 scalar samples per second (send_columns).
"""

from __future__ import annotations

import tempfile
from pathlib import Path

import numpy as np
from timing import median_time

from rocketfmu.compare import Track, compare_tracks, load_side
from rocketfmu.rerun_view import write_rrd

ROOT = Path(__file__).resolve().parents[1]
PSAS = ROOT / "flightlogs/psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv"


def run(quick: bool = False):
    tmp = Path(tempfile.mkdtemp(prefix="bench-viz-"))
    n = 3 if quick else 5

    def compare_to_rrd():
        pred = load_side("irec", "predicted")
        rec = load_side(str(PSAS), "recorded")
        write_rrd([pred, rec], [(pred.label, compare_tracks(pred, rec))], tmp / "psas.rrd")

    t = median_time(compare_to_rrd, n)
    rows = [dict(name="compare PSAS TeleMetrum log vs a simulated flight, to .rrd", value=t, unit="s",
                 target="<= 3 s", **{"pass": t <= 3.0})]
    m = 400_000
    tt = np.linspace(0.0, 400.0, m)
    big = [Track(f"p{i}", "predicted", tt, np.sin(tt) * 1000 + i, np.cos(tt)) for i in range(3)]
    # 3 tracks x (altitude + vertical velocity) = 2.4 M scalars, plus markers and trajectories
    scalars = sum(2 * len(b.t) for b in big)
    tl = median_time(lambda: write_rrd(big, [], tmp / "big.rrd"), n)
    rate = scalars / tl
    rows.append(dict(name="Rerun logging (send_columns, to .rrd)", value=rate, unit="scalars/s",
                     target=">= 1e6", note=f"{scalars} scalars (+ trajectories and markers) in {tl:.2f} s",
                     **{"pass": rate >= 1e6}))
    return rows
