"""Time-series export of a SimulationResult: CSV with units in the header, and its reader."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from .core.errors import DataFileError
from .fileio import atomic_open
from .simulate import SERIES_UNITS, SimulationResult


def csv_header() -> list[str]:
    return [f"{k} [{u}]" for k, u in SERIES_UNITS.items()]


def write_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write the time series, one row per sample, columns named 'name [unit]'."""
    path = Path(path)
    cols = [getattr(result, k) for k in SERIES_UNITS]
    with atomic_open(path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(csv_header())
        for row in zip(*cols):
            w.writerow([repr(float(v)) if isinstance(v, (float, np.floating)) else int(v) for v in row])
    return path


def read_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a file written by write_csv back into {name: array} (SI units)."""
    path = Path(path)
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows or rows[0] != csv_header():
        raise DataFileError(path, "not a rocketfmu time-series CSV (header differs)", 1)
    try:
        data = np.array([[float(c) for c in r] for r in rows[1:]], dtype=float).reshape(-1, len(SERIES_UNITS))
    except ValueError as exc:
        raise DataFileError(path, f"non-numeric cell: {exc}") from None
    return {k: data[:, i] for i, k in enumerate(SERIES_UNITS)}
