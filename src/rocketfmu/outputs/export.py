"""Time-series export of a SimulationResult: CSV with units in the header, and its reader."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from ..core.errors import DataFileError
from ..files import atomic_open
from ..flight.simulate import SERIES_UNITS, SimulationResult


#: Columns written in another unit than the result's SI one: (unit, from SI, to SI).  Angles
#: are degrees at every edge (the rocket file, the CLI, the FMU's flight_angle), so here too.
CSV_UNITS = {k: ("deg", np.degrees, np.radians) for k in ("flight_angle", "angle_of_attack", "pitch", "yaw")}
#: Columns appended with the attitude (issue 23): files written before have none.
_ATTITUDE_COLUMNS = ("angle_of_attack", "pitch", "yaw")
#: The column appended with the air brakes (issue 24): files written before have none and read
#: as level 0 (no air brakes).
_AIRBRAKE_COLUMNS = ("airbrake_level",)


def csv_header() -> list[str]:
    return [f"{k} [{CSV_UNITS[k][0] if k in CSV_UNITS else u}]" for k, u in SERIES_UNITS.items()]


def _old_header() -> list[str]:
    """The header of files written before flight_angle was in degrees (read as rad), and before
    the attitude columns."""
    return [f"{k} [{u}]" for k, u in SERIES_UNITS.items() if k not in _ATTITUDE_COLUMNS + _AIRBRAKE_COLUMNS]


def _known_headers() -> dict[tuple, tuple[list[str], bool]]:
    """Each header write_csv has written: (its columns, angles in degrees)."""
    full = list(SERIES_UNITS)
    no_brakes = [k for k in full if k not in _AIRBRAKE_COLUMNS]
    before = [k for k in no_brakes if k not in _ATTITUDE_COLUMNS]
    return {tuple(csv_header()): (full, True),
            tuple(h for h, k in zip(csv_header(), full) if k in no_brakes): (no_brakes, True),
            tuple(h for h, k in zip(csv_header(), full) if k in before): (before, True),
            tuple(_old_header()): (before, False)}


def write_csv(result: SimulationResult, path: str | Path) -> Path:
    """Write the time series, one row per sample, columns named 'name [unit]'."""
    path = Path(path)
    cols = [CSV_UNITS[k][1](getattr(result, k)) if k in CSV_UNITS else getattr(result, k) for k in SERIES_UNITS]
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
    known = _known_headers()
    if not rows or tuple(rows[0]) not in known:
        raise DataFileError(path, "not a rocketfmu time-series CSV (header differs)", 1)
    keys, converted = known[tuple(rows[0])]
    try:
        data = np.array([[float(c) for c in r] for r in rows[1:]], dtype=float).reshape(-1, len(keys))
    except ValueError as exc:
        raise DataFileError(path, f"non-numeric cell: {exc}") from None
    out = {k: data[:, i] for i, k in enumerate(keys)}
    if "airbrake_level" not in out:  # written before the air brakes: none flown
        out["airbrake_level"] = np.zeros(len(data))
    if converted:
        for k, (_, _, to_si) in CSV_UNITS.items():
            if k in out:
                out[k] = to_si(out[k])
    return out
