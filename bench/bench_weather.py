"""Launch-day weather (issue: weather and wind in three dimensions).

- reading an ERA5 file (the NDRT netCDF3 file and the 2.4 MB netCDF4 one) and building the
  core's table: target <= 0.5 s;
- an rk45 flight of the point mass in an ERA5 atmosphere, after that one-time read: target <= 1 ms (measured
  unbounded, rtol 1e-6, ballistic, as the target's "an rk45 flight"; also with the commands'
  default 0.05 s largest step and with parachutes, for the record);
- NDRT 2020 with its ERA5 weather and parachutes, against rocketpy 1.13's 3-DOF mode with the same
  weather and inputs, side by side: >= 20x faster.
"""

from __future__ import annotations

import math
from dataclasses import replace
from datetime import datetime, timezone
from pathlib import Path

from timing import interleaved, median_time

from rocketfmu import build_model, load_preset
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import Settings, settings_for, simulate

ROOT = Path(__file__).resolve().parents[1]
NC = ROOT / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"
NC_NEW = NC.with_name("ndrt_2020_weather_data_ERA5_new.nc")


def run(quick: bool = False):
    from rocketfmu.environment import load_profile, table_of

    n = 5 if quick else 11
    rows = []
    site = dict(latitude_deg=41.775447, longitude_deg=-86.572467, time=datetime(2020, 2, 23, 16, tzinfo=timezone.utc))
    load_profile(NC, **site)  # import netCDF4 once: its import is not the file's read
    for label, f in (("netCDF3", NC), ("netCDF4, 2.4 MB", NC_NEW)):
        t = median_time(lambda f=f: table_of(load_profile(f, **site), 106.0), n)
        rows.append(dict(name=f"read ERA5 ({label}) and build the table", value=t, unit="s", target="<= 0.5 s",
                         **{"pass": t <= 0.5}))
    # The point mass (attitude = false): the targets below predate the attitude (bench_attitude.py has its cost).
    cfg = replace(load_preset("ndrt-2020"), atmosphere_file=NC).with_overrides(attitude=False)
    model = build_model(cfg)
    rec = RecoverySettings(**{**cfg.recovery.__dict__, "main_delay_s": 1.0})
    t = median_time(lambda: simulate(model, Settings(dt_s=None)), 5 * n)
    rows.append(dict(name="NDRT in ERA5, rk45 rtol 1e-6 unbounded, launch to impact", value=t * 1e3, unit="ms",
                     target="<= 1 ms", **{"pass": t <= 1e-3}))
    t_def = median_time(lambda: simulate(model, settings_for(cfg)), n)
    t_chutes = median_time(lambda: simulate(model, Settings(dt_s=None), recovery=rec), n)
    t_def_chutes = median_time(lambda: simulate(model, settings_for(cfg), recovery=rec), n)
    rows.append(dict(name="the same: default 0.05 s steps / unbounded with parachutes / default with parachutes",
                     value=t_def * 1e3, unit="ms", target="(record)",
                     note=f"{t_def * 1e3:.1f} / {t_chutes * 1e3:.1f} / {t_def_chutes * 1e3:.1f} ms"))
    rows.extend(_rocketpy_rows(quick, model, rec))
    return rows


def _rocketpy_rows(quick, model, rec):
    try:
        from rocketpy_ndrt import build

        fly = build(parachutes=True, weather=True)
    except ImportError:
        return [dict(name="NDRT in ERA5 with parachutes vs rocketpy 3-DOF", value=math.nan, unit="x",
                     target=">= 20x", note="rocketpy not installed (pip install -e .[bench])", **{"pass": False})]
    out = []
    for label, settings in (("unbounded rk45 (rocketpy's own default has no largest step)", Settings(dt_s=None)),
                            ("our commands' default, steps <= 0.05 s", Settings())):
        ours = lambda s=settings: simulate(model, s, recovery=rec)  # noqa: E731
        times = interleaved({"ours": ours, "rocketpy": fly}, 3 if quick else 7, block={"ours": 5, "rocketpy": 1})
        ratio = times["rocketpy"] / times["ours"]
        r, f = ours(), fly()
        out.append(dict(name=f"NDRT in ERA5 with parachutes, {label}: rocketpy time / ours", value=ratio, unit="x",
                        target=">= 20x", note=f"ours {times['ours'] * 1e3:.1f} ms, rocketpy "
                        f"{times['rocketpy'] * 1e3:.0f} ms; landing ours {r.summary.landing_time_s:.2f} s, rocketpy "
                        f"{f.t_final:.2f} s", **{"pass": ratio >= 20}))
    return out
