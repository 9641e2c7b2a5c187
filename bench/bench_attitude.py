"""Weathercocking (issue 23): what the attitude costs.

A flight with attitude (13 state components, the axis turning under the normal force and its
damping) against the same flight as the point mass (attitude = false), side by side in one process,
medians: NDRT 2020 in its ERA5 air with its parachutes, the commands' default rk45 (steps <= 0.05 s)
and rk4 at 0.01 s.  Target: with attitude <= 1.5x without, on the compiled kernel (when the kernel
flies attitude) and in the pure-Python core (what a host without the kernel runs).  Also
simulate_summary (the studies' trajectory-free flight).
"""

from __future__ import annotations

from pathlib import Path

from timing import interleaved

from rocketfmu import build_model, load_preset
from rocketfmu.core import accel
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import settings_for, simulate, simulate_summary

ROOT = Path(__file__).resolve().parents[1]
NC = ROOT / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"


def _pure(fn):
    """fn with the compiled kernel switched off (the pure-Python core)."""
    def call():
        was = accel.AVAILABLE
        accel.AVAILABLE = False
        try:
            return fn()
        finally:
            accel.AVAILABLE = was
    return call


def run(quick: bool = False):
    cfg = load_preset("ndrt-2020").with_environment(atmosphere_file=NC)
    with_att, without = build_model(cfg), build_model(cfg.with_overrides(attitude=False))
    assert with_att.attitude is not None and without.attitude is None
    r = cfg.recovery
    rec = RecoverySettings(drogue_cd_area_m2=r.drogue_cd_area_m2, drogue_delay_s=r.drogue_delay_s,
                           main_cd_area_m2=r.main_cd_area_m2, main_altitude_m=r.main_altitude_m,
                           main_delay_s=r.main_delay_s)
    rows = []
    n = 5 if quick else 15
    for label, settings in (("rk45 (default, steps <= 0.05 s)", settings_for(cfg)),
                            ("rk4 at 0.01 s", settings_for(cfg, method="rk4"))):
        for where, wrap in (("compiled kernel", lambda f: f), ("pure Python", _pure)):
            fns = {"with": wrap(lambda s=settings: simulate(with_att, s, recovery=rec)),
                   "without": wrap(lambda s=settings: simulate(without, s, recovery=rec))}
            t = interleaved(fns, n if where == "compiled kernel" else max(3, n // 3))
            ratio = t["with"] / t["without"]
            rows.append(dict(name=f"NDRT ERA5 + parachutes, {label}, {where}: with attitude / without",
                             value=ratio, unit="x", target="<= 1.5x",
                             note=f"{t['with'] * 1e3:.2f} ms with, {t['without'] * 1e3:.2f} ms without",
                             **{"pass": ratio <= 1.5}))
    settings = settings_for(cfg)
    t = interleaved({"with": lambda: simulate_summary(with_att, settings, recovery=rec),
                     "without": lambda: simulate_summary(without, settings, recovery=rec)}, n)
    ratio = t["with"] / t["without"]
    rows.append(dict(name="simulate_summary (studies), rk45: with attitude / without", value=ratio, unit="x",
                     target="<= 1.5x", note=f"{t['with'] * 1e3:.2f} ms with, {t['without'] * 1e3:.2f} ms without",
                     **{"pass": ratio <= 1.5}))
    return rows
