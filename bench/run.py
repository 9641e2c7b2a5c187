"""Benchmarks (make bench).  Noisy machine: each figure is the median of repeated runs, and
comparisons are measured side by side, interleaved, in the same process.

Prints a table and writes bench/results/latest.json.
"""

from __future__ import annotations

import argparse
import importlib
import json
import platform
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))

SUITES = ["bench_flight", "bench_weather", "bench_attitude", "bench_airbrakes", "bench_aero", "bench_fmu", "bench_native", "bench_telemetry", "bench_viz", "bench_studies"]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("suites", nargs="*", default=SUITES)
    ap.add_argument("--quick", action="store_true", help="fewer repetitions")
    args = ap.parse_args(argv)
    results = {"python": platform.python_version(), "machine": platform.machine()}
    ok = True
    for name in args.suites:
        mod = importlib.import_module(name)
        rows = mod.run(quick=args.quick)
        results[name] = rows
        print(f"\n== {name}")
        for r in rows:
            status = "ok " if r.get("pass", True) else "MISS"
            ok &= r.get("pass", True)
            print(f"[{status}] {r['name']}: {r['value']:.4g} {r['unit']}  (target {r['target']})  {r.get('note', '')}")
    out = HERE / "results"
    out.mkdir(exist_ok=True)
    (out / "latest.json").write_text(json.dumps(results, indent=2))
    print(f"\nwritten: {out / 'latest.json'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
