"""Study speed and memory (issues: sweeps and Monte Carlo; 27, studies at scale).

- a dispersion flight of NDRT 2020 (parachutes, US 1976 air, dispersed Cd, wind speed and
  direction) in core time, as a study flies it (a worker's chunk of cases in one kernel call,
  studies.run_cases), side by side with rocketpy 1.13's 3-DOF flight of NDRT with its ERA5
  weather (bench/rocketpy_ndrt.py) in the same run; issue 27's goal: at most 1/500 of rocketpy's.
  Also the same flights with the other commands' 0.05 s largest rk45 step (--dt 0.05, the study
  default before issue 27) and on the day's ERA5 air;
- 100,000 such flights' wall time on 2 cores (--quick: extrapolated from 10,000) and the 2-worker
  speedup (20,000 flights);
- the same cases through the FMU in fmpy (communication step 0.05 s): <= 2.5x the library time;
- the driver's peak memory at 10^4 flights, and at 10^6 with ROCKETFMU_BENCH_1E6=1 (some
  minutes; bench/study_memory.py runs it alone).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from rocketfmu.analysis.studies import (Distribution, StudySpec, monte_carlo_cases, monte_carlo_columns, run_cases,
                                        run_study, stream_study)

NDRT_DISPERSE = {"cd_scale": Distribution("normal", 1.0, 0.05), "wind_speed": Distribution("normal", 6.0, 1.5),
                 "wind_direction": Distribution("normal", 270.0, 15.0)}


def timed(fn):
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def run(quick: bool = False):
    from rocketpy_ndrt import build
    from timing import interleaved

    tmp = Path(tempfile.mkdtemp(prefix="bench-studies-"))
    spec = StudySpec("ndrt-2020")
    cases = monte_carlo_cases(NDRT_DISPERSE, 2000, seed=1)
    block = 100 if quick else 250  # our flights per timed call: one chunk (studies.MAX_CHUNK)
    it = iter(range(10**9))

    def chunk_of(s):
        def fly():
            k = next(it) % (len(cases) // block)
            run_cases(s, cases[k * block:(k + 1) * block])
        return fly

    # The other commands' 0.05 s largest rk45 step (the study default before issue 27; docs/studies.md
    # "Step"), and the day's ERA5 air (the notebook's; rocketpy flies it).
    spec_dt = StudySpec("ndrt-2020", dt_s=0.05)
    era5 = Path(__file__).resolve().parents[1] / "flightlogs/ndrt_2020/ndrt_2020_weather_data_ERA5.nc"
    spec_era5 = StudySpec("ndrt-2020", environment=(("atmosphere_file", era5),))
    for s in (spec, spec_dt, spec_era5):
        run_cases(s, cases[:2])  # the compiled models built outside the timing

    rocketpy_fly = build(parachutes=True, weather=True)
    t = interleaved({"ours": chunk_of(spec), "ours_dt": chunk_of(spec_dt), "ours_era5": chunk_of(spec_era5),
                     "rocketpy": rocketpy_fly}, repeat=3 if quick else 7)
    rp = t["rocketpy"]
    per_flight, per_dt, per_era5 = t["ours"] / block, t["ours_dt"] / block, t["ours_era5"] / block
    rows = [dict(name="NDRT dispersion flight (chutes, US 1976 air + dispersed wind), core time", value=per_flight * 1e3,
                 unit="ms", target="<= rocketpy 3-DOF / 500",
                 note=f"rocketpy 1.13 3-DOF (ERA5) {rp * 1e3:.0f} ms: ratio {rp / per_flight:.0f}x (goal 500x)",
                 **{"pass": rp / per_flight >= 500}),
            dict(name="the same with --dt 0.05 (the other commands' rk45 step), core time", value=per_dt * 1e3,
                 unit="ms", target="(information)", note=f"ratio {rp / per_dt:.0f}x; {per_dt / per_flight:.1f}x "
                                                         f"the study default", **{"pass": True}),
            dict(name="the same on the day's ERA5 air (as rocketpy's), core time", value=per_era5 * 1e3, unit="ms",
                 target="(information)", note=f"ratio {rp / per_era5:.0f}x", **{"pass": True})]
    n = 10000 if quick else 100000
    big = monte_carlo_columns(NDRT_DISPERSE, n, seed=2)
    wall = timed(lambda: stream_study(spec, big, tmp / "big.parquet", workers=2, progress=False))
    rows.append(dict(name="100,000 NDRT dispersion flights on 2 cores (wall)", value=wall * 100000 / n, unit="s",
                     target="<= 25 s (issue 27)", note=f"{n} flights in {wall:.1f} s" if n == 100000 else f"extrapolated from {n} flights in {wall:.1f} s",
                     **{"pass": wall * 100000 / n <= 25.0}))
    # enough flights that the workers' start (imports, the compiled model) does not dominate: a
    # study flight is now a fifth of a millisecond
    m = 4000 if quick else 20000
    few = monte_carlo_columns(NDRT_DISPERSE, m, seed=3)
    t1, t2 = [], []
    for _ in range(1 if quick else 2):  # alternating
        t1.append(timed(lambda: stream_study(spec, few, tmp / "a.parquet", workers=1, progress=False)))
        t2.append(timed(lambda: stream_study(spec, few, tmp / "b.parquet", workers=2, progress=False)))
    t1m, t2m = min(t1), min(t2)
    rows.append(dict(name="speedup 2 workers / 1 worker", value=t1m / t2m, unit="x", target=">= 1.7x",
                     note=f"{m} NDRT flights: 1 worker {t1m:.2f} s, 2 workers {t2m:.2f} s",
                     **{"pass": t1m / t2m >= 1.7}))
    fspec = StudySpec("enterprise", method="rk45", fmu=True, fmu_dir=str(tmp / "fmu"))
    ecases = monte_carlo_cases({"cd_scale": Distribution("normal", 1.0, 0.05), "angle": Distribution("normal", 85, 1),
                                "wind_speed": Distribution("uniform", 0, 8)}, 200, seed=1)
    # the library at the FMU's 0.05 s (its communication step), not the study default's unbounded rk45
    lib = timed(lambda: run_study(StudySpec("enterprise", method="rk45", dt_s=0.05), ecases, workers=2, progress=False))
    run_study(fspec, ecases[:4], workers=2, progress=False)  # build the FMUs outside the timing
    fmu = timed(lambda: run_study(fspec, ecases[:40], workers=2, progress=False)) * 5
    rows.append(dict(name="same cases through RocketFMU in fmpy (comm 0.05 s) / library", value=fmu / lib, unit="x",
                     target="<= 2.5x", note=f"FMU {fmu:.1f} s (extrapolated from 40 cases), library {lib:.2f} s "
                                            "(200 enterprise flights)", **{"pass": fmu / lib <= 2.5}))
    from study_memory import measure

    sizes = [10000] + ([1000000] if os.environ.get("ROCKETFMU_BENCH_1E6") else [])
    for size in sizes:
        r = measure(size, tmp)
        rows.append(dict(name=f"peak memory of montecarlo, {size:.0e} intro flights (driver RSS)",
                         value=r["maxrss_mb"], unit="MB", target="flat in N (< 400 MB)",
                         note=f"{r['wall_s']:.0f} s on 2 workers", **{"pass": r["maxrss_mb"] < 400}))
    return rows
