"""Study speed and memory (issues: sweeps and Monte Carlo; 27, studies at scale).

- a dispersion flight of NDRT 2020 (parachutes, the day's ERA5 air, dispersed Cd, wind speed
  and direction) in core time, side by side with rocketpy 1.13's 3-DOF flight of NDRT
  (bench/rocketpy_ndrt.py) in the same run; issue 27's goal: at most 1/500 of rocketpy's;
- 100,000 such flights' wall time on 2 cores (extrapolated from 10,000: --quick 2,000) and the
  2-worker speedup;
- the same cases through the FMU in fmpy (communication step 0.05 s): <= 2.5x the library time;
- the driver's peak memory at 10^4 flights, and at 10^6 with ROCKETFMU_BENCH_1E6=1 (some
  minutes; bench/study_memory.py runs it alone).
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

from rocketfmu.analysis.studies import (Distribution, StudySpec, monte_carlo_cases, monte_carlo_columns, run_case,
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
    block = 20 if quick else 50  # our flights per timed call
    it = iter(range(10**9))

    def ours():
        for _ in range(block):
            run_case(spec, cases[next(it) % len(cases)])

    # The same cases with rk45's largest step 1 s instead of the default 0.05 s (montecarlo --dt 1):
    # the summary's events are located exactly either way; the flight's numbers move by <= 2e-4
    # (docs/speed.md).  Nine tenths of a default flight is the kernel's own stepping.
    spec_dt1 = StudySpec("ndrt-2020", dt_s=1.0)

    def ours_dt1():
        for _ in range(block):
            run_case(spec_dt1, cases[next(it) % len(cases)])

    rocketpy_fly = build(parachutes=True, weather=True)
    t = interleaved({"ours": ours, "ours_dt1": ours_dt1, "rocketpy": rocketpy_fly}, repeat=3 if quick else 7)
    per_flight, rp, per_dt1 = t["ours"] / block, t["rocketpy"], t["ours_dt1"] / block
    rows = [dict(name="NDRT dispersion flight (chutes, ERA5 + dispersed wind), core time", value=per_flight * 1e3,
                 unit="ms", target="<= rocketpy 3-DOF / 500",
                 note=f"rocketpy 1.13 3-DOF {rp * 1e3:.0f} ms: ratio {rp / per_flight:.0f}x (goal 500x)",
                 **{"pass": rp / per_flight >= 500}),
            dict(name="the same with --dt 1 (rk45's largest step 1 s), core time", value=per_dt1 * 1e3, unit="ms",
                 target="<= rocketpy 3-DOF / 500", note=f"ratio {rp / per_dt1:.0f}x (goal 500x)",
                 **{"pass": rp / per_dt1 >= 500})]
    n = 2000 if quick else 10000
    big = monte_carlo_columns(NDRT_DISPERSE, n, seed=2)
    wall = timed(lambda: stream_study(spec, big, tmp / "big.parquet", workers=2, progress=False))
    rows.append(dict(name="100,000 NDRT dispersion flights on 2 cores (wall)", value=wall * 100000 / n, unit="s",
                     target="<= 25 s (issue 27)", note=f"extrapolated from {n} flights in {wall:.1f} s",
                     **{"pass": wall * 100000 / n <= 25.0}))
    m = 600 if quick else 2000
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
    lib = timed(lambda: run_study(StudySpec("enterprise", method="rk45"), ecases, workers=2, progress=False))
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
