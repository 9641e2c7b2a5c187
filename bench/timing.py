"""Median timing helpers."""

from __future__ import annotations

import statistics
import time


def median_time(fn, repeat: int, warmup: int = 1) -> float:
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def interleaved(fns: dict, repeat: int, block: dict | None = None) -> dict:
    """Median seconds per call of each callable, measured side by side in one process.

    The callables take turns in blocks (``block[name]`` calls in a row, default 1), so slow
    drifts of a noisy machine hit all alike while each block runs with its own caches warm
    (a fast call right after a slow library's call would otherwise pay for the cold cache).
    """
    block = block or {}
    for fn in fns.values():
        fn()
    times = {k: [] for k in fns}
    for _ in range(repeat):
        for k, fn in fns.items():
            for _ in range(block.get(k, 1)):
                t0 = time.perf_counter()
                fn()
                times[k].append(time.perf_counter() - t0)
    return {k: statistics.median(v) for k, v in times.items()}
