"""Altus Metrum: AltosUI CSV, versions 5 and 6 (TeleMetrum, TeleMega, EasyMega, EasyMini;
flight-computer memory or radio).

Layout: an optional '# key: value' block (v5), a '#version,...' header, then one row per sample:
time s from boost, height m AGL (pad-calibrated), altitude m MSL (a second 'altitude' is GPS),
pressure Pa, acceleration m/s^2 with 1 g subtracted (0 on the pad), speed m/s (v5:
accel_speed, baro_speed), temperature degC, the flight state as a number and a name, optional
IMU, pyro and GPS groups.  AltosUI writes 2147483647 for a value the device did not measure.

The file is read twice, line by line: once for the series rocketfmu uses, once (when the raw
group is written) for every column, so a log of hundreds of megabytes never sits in memory.
"""

from __future__ import annotations

import math

import numpy as np

from ...core.errors import DataFileError
from ..record import LogEvent, RawGroup, RawLog
from .common import Damage, Source, header_block, number

ALTOS_INVALID = 2147483647.0
#: AltosLib's flight states (ao_flight_*), by the number in the 'state' column.
STATES = {0: "startup", 1: "idle", 2: "pad", 3: "boost", 4: "fast", 5: "coast", 6: "drogue", 7: "main",
          8: "landed", 9: "invalid", 10: "stateless"}
STATE_NUMBERS = {v: k for k, v in STATES.items()}
UNITS = {"time": "s", "acceleration": "m/s2", "pressure": "Pa", "altitude": "m", "height": "m", "speed": "m/s",
         "accel_speed": "m/s", "baro_speed": "m/s", "temperature": "degC", "battery_voltage": "V",
         "drogue_voltage": "V", "main_voltage": "V", "latitude": "deg", "longitude": "deg", "gps_altitude": "m",
         "tilt": "deg", "rssi": "dBm", "accel_x": "m/s2", "accel_y": "m/s2", "accel_z": "m/s2",
         "gyro_roll": "deg/s", "gyro_pitch": "deg/s", "gyro_yaw": "deg/s", "pad_dist": "m", "pad_range": "m",
         "pad_az": "deg", "pad_el": "deg"}
KNOWN_TEXT = {"call", "state_name"}
#: The series rocketfmu uses (its own names), read in the first pass.
MAIN = ("time", "height", "altitude", "speed", "baro_speed", "acceleration", "pressure", "temperature", "state",
        "latitude", "longitude", "gps_altitude", "locked", "nsat", "year", "month", "day", "hour", "minute",
        "second")


def detect(head: list[str]) -> bool:
    return any(ln.startswith("#version,") for ln in head)


def _names(header: str) -> list[str]:
    names = [h.strip() for h in header.lstrip("#").split(",")]
    if "main_voltageaccel_x" in names:  # AltosUI 1.x: a missing comma
        k = names.index("main_voltageaccel_x")
        if names[k + 1:k + 6] == ["accel_y", "accel_z", "gyro_x", "gyro_y", "gyro_z"]:
            names[k:k + 6] = ["main_voltage", "imu"]
    seen: dict[str, int] = {}
    for j, n in enumerate(names):  # the second 'altitude' is the GPS one
        if n in seen:
            names[j] = "gps_" + n if n == "altitude" else f"{n}_{seen[n] + 1}"
        seen[n] = seen.get(n, 0) + 1
    return names


def read(path, src: Source) -> RawLog:
    head = src.head
    meta, hi = header_block(head, 0, "#version", r"#\s*([^:]+):\s*(.*)$")
    if hi is None:
        raise DataFileError(path, "no '#version,...' header line (not an AltosUI CSV)")
    names = _names(head[hi])
    n = len(names)
    idx = {c: names.index(c) for c in MAIN if c in names}
    if "time" not in idx or "height" not in idx:
        raise DataFileError(path, "no 'time' and 'height' columns in the '#version' header", hi + 1)
    speed_col = "speed" if "speed" in idx else ("baro_speed" if "baro_speed" in idx else None)
    i_state_name = names.index("state_name") if "state_name" in names else None
    damage = Damage(path)
    cols: dict[str, list] = {c: [] for c in idx}
    state_names: list[str] = []
    text_cols = set(KNOWN_TEXT) | ({"imu"} if "imu" in names else set())
    first_row = None
    dropped: set[int] = set()
    lines = src.lines()
    hdr_seen = False
    ln = 0
    for ln, line in enumerate(lines, start=1):
        if not hdr_seen:
            hdr_seen = line.startswith("#version")
            continue
        if not line.strip() or line.startswith("#"):
            continue
        damage.total += 1
        cells = line.split(",")
        if len(cells) != n:
            damage.drop_row(ln, f"{len(cells)} fields where the header has {n} (cut off or garbled)")
            dropped.add(ln)
            continue
        try:
            vals = {c: number(cells[i]) for c, i in idx.items()}
        except ValueError:
            bad = next(c for c, i in idx.items() if not _isnum(cells[i]))
            damage.drop_row(ln, f"{bad} {cells[idx[bad]].strip()!r} is not a number")
            dropped.add(ln)
            continue
        if math.isnan(vals["time"]) or math.isnan(vals["height"]):
            damage.drop_row(ln, "no time or height")
            dropped.add(ln)
            continue
        if first_row is None:
            first_row = cells
        for c, v in vals.items():
            cols[c].append(v)
        state_names.append(cells[i_state_name].strip() if i_state_name is not None else "")
    warnings = damage.finish()
    if not cols["time"]:
        raise DataFileError(path, "no data rows after the '#version' header")
    if src.undecodable:
        warnings.append(f"{path}: {src.undecodable} byte(s) that are not UTF-8 replaced; no event is taken from "
                        "text that did not decode")
    # Columns this reader does not know are text when their first value is not a number.
    for j, c in enumerate(names):
        if c not in text_cols and first_row[j].strip() and not _isnum(first_row[j]):
            text_cols.add(c)
    arr = {c: np.array(v, dtype=float) for c, v in cols.items()}
    for c in arr:
        arr[c][arr[c] == ALTOS_INVALID] = math.nan
    t = arr["time"]
    states = _states(arr.get("state"), state_names)
    events, liftoff, notes = _events(t, states)
    warnings += notes
    version = first_row[names.index("version")].strip() if "version" in names else "?"
    md = {"device": meta.get("Product", "Altus Metrum"), "format": f"altos-csv-v{version}",
          "serial": first_row[names.index("serial")].strip() if "serial" in names else "",
          "flight": first_row[names.index("flight")].strip() if "flight" in names else "",
          "firmware": meta.get("Software version", ""),
          "original_units": "s, m (height AGL, altitude MSL), m/s, m/s2 (1 g subtracted), Pa, degC"}
    md.update({f"header_{k}": v for k, v in meta.items()})
    if "altitude" in arr:
        pad = arr["altitude"] - arr["height"]
        if np.isfinite(pad).any():
            md["site_elevation_m"] = float(np.nanmedian(pad[: max(1, min(len(pad), 50))]))
    utc = _gps_utc(arr)
    source = _row_source(src, names, text_cols, dropped)
    group = RawGroup("altos", tuple(names), tuple(UNITS.get(c, "1") for c in names),
                     tuple(c in text_cols for c in names), source, 0.0, len(t))
    return RawLog(str(path), md["format"], t, arr["height"], True,
                  vertical_velocity=arr.get(speed_col) if speed_col else None,
                  acceleration=arr.get("acceleration"), pressure=arr.get("pressure"),
                  temperature=(arr["temperature"] + 273.15) if "temperature" in arr else None,
                  latitude=arr.get("latitude"), longitude=arr.get("longitude"),
                  gps_altitude=arr.get("gps_altitude"), raw_groups=[group], events=events, metadata=md,
                  liftoff_time=liftoff, zero_ground=False, acceleration_kind="gravity_removed",
                  utc_at_device_time=utc, warnings=warnings, device_events=True)


def _isnum(cell: str) -> bool:
    try:
        number(cell)
        return True
    except ValueError:
        return False


def _states(numbers, names) -> list[str | None]:
    """The state of each row: the 'state' number where there is one (robust to garbled text),
    else the name when it is a known AltosLib state; None where neither is readable."""
    out: list[str | None] = []
    for k, name in enumerate(names):
        s = None
        if numbers is not None and math.isfinite(numbers[k]):
            s = STATES.get(int(numbers[k]))
        if s is None and name in STATE_NUMBERS:
            s = name
        out.append(s)
    return out


#: Device state -> rocketfmu event (the first boost is liftoff; a later one a sustainer's ignition).
_EVENT_OF_STATE = {"fast": "burnout", "coast": "burnout", "drogue": "drogue", "main": "main", "landed": "landing"}
_FLIGHT = ("boost", "fast", "coast", "drogue", "main", "landed")


def _events(t, states):
    """(events in device time, liftoff device time, notes) from the state sequence.

    Liftoff is the first boost in the file: the transition into boost from pad/idle, or, for a
    log that starts in flight (memory logs start 0.3 s before boost, in 'boost'), time 0 (AltosUI
    time is seconds from boost).  A later boost (a sustainer lit after staging) is 'ignition'.
    """
    events, notes = [], []
    liftoff = None
    prev = None
    boosts = 0
    burnt = False
    for ti, st in zip(t, states):
        if st is None or st == prev:
            continue
        if st == "boost":
            boosts += 1
            if boosts == 1:
                if prev is not None:
                    liftoff = float(ti)
            else:
                events.append(LogEvent(float(ti), "ignition", "device"))
                burnt = False
        elif prev is not None and st in _EVENT_OF_STATE:
            name = _EVENT_OF_STATE[st]
            if name == "burnout":
                if prev == "boost" and not burnt:
                    events.append(LogEvent(float(ti), "burnout", "device"))
                    burnt = True
            else:
                events.append(LogEvent(float(ti), name, "device"))
        prev = st
    first_state = next((s for s in states if s is not None), None)
    if liftoff is None and first_state in _FLIGHT and len(t) and t[0] <= 0.0 <= t[-1]:
        liftoff = 0.0
    return events, liftoff, notes


def _gps_utc(arr) -> tuple | None:
    """(UTC ns since 1970, device time s) of the first row with a locked GPS fix and a date."""
    need = ("year", "month", "day", "hour", "minute", "second")
    if not all(c in arr for c in need):
        return None
    from datetime import datetime, timezone

    ok = np.isfinite(arr["year"]) & (arr["year"] > 2000)
    if "locked" in arr:
        ok &= arr["locked"] == 1
    if "nsat" in arr:
        ok &= arr["nsat"] >= 4
    hits = np.flatnonzero(ok)
    if not len(hits):
        return None
    k = int(hits[0])
    try:
        dt = datetime(*(int(arr[c][k]) for c in need), tzinfo=timezone.utc)
    except ValueError:
        return None
    return int(dt.timestamp()) * 1_000_000_000, float(arr["time"][k])


def _row_source(src: Source, names, text_cols, dropped: set[int]):
    """Rows (time, every column) re-read from the file; the rows dropped in the first pass are
    skipped, a cell that is not a number in a numeric column is NaN."""
    is_text = [c in text_cols for c in names]
    i_time = names.index("time")

    def rows():
        hdr_seen = False
        for ln, line in enumerate(src.lines(), start=1):
            if not hdr_seen:
                hdr_seen = line.startswith("#version")
                continue
            if ln in dropped or not line.strip() or line.startswith("#"):
                continue
            cells = line.split(",")
            out = []
            for j, cell in enumerate(cells):
                if is_text[j]:
                    out.append(cell.strip())
                else:
                    try:
                        out.append(float(cell))
                    except ValueError:
                        out.append(_float_or_nan(cell))
            yield (out[i_time], *out)

    return rows


def _float_or_nan(cell: str) -> float:
    try:
        return number(cell)
    except ValueError:
        return math.nan
