"""Altimeter log readers, chosen by content (not by file name).

Formats: Altus Metrum AltosUI CSV (versions 5 and 6; TeleMetrum, TeleMega, EasyMega, EasyMini;
flight-computer memory or radio), PerfectFlite StratoLogger (DataCap CSV, tab-separated text
export), Featherweight Raven FIP export, Missile Works RRC3 mDACS export, Loki ARTS2
interpreted CSV, OpenRocket simulation CSV export (read as a prediction), the Bella Lui
filtered CSV, and any CSV through a column mapping.  Each converts to SI at this edge and
hands a RawLog to rocketfmu.flightlog.finalize.  Errors name the file, line and column.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

import numpy as np

from .core.errors import DataFileError
from .flightlog import FT, G0, Channel, FlightLog, LogEvent, RawLog, finalize

ALTOS_INVALID = 2147483647.0  # AltosUI writes this for a value the device did not measure


def _num(path, text, line, column):
    s = text.strip()
    if s == "" or s.lower() == "nan":
        return math.nan
    try:
        return float(s)
    except ValueError:
        raise DataFileError(path, f"{s!r} is not a number", line, column) from None


def _rows(path, lines, start, delimiter=","):
    """(line number, fields) of the data lines from index start, skipping blank ones."""
    for i in range(start, len(lines)):
        ln = lines[i]
        if not ln.strip():
            continue
        yield i + 1, next(csv.reader([ln], delimiter=delimiter))


def _header_block(lines, start: int, marker: str, key_re: str):
    """('key: value' metadata, index of the first line starting with marker) of a header block;
    the index is None when no such line exists."""
    meta = {}
    for i in range(start, len(lines)):
        if lines[i].startswith(marker):
            return meta, i
        m = re.match(key_re, lines[i])
        if m:
            meta[m.group(1).strip()] = m.group(2).strip()
    return meta, None


# ---------------------------------------------------------------- Altus Metrum AltosUI CSV

_ALTOS_UNITS = {"time": "s", "acceleration": "m/s2", "pressure": "Pa", "altitude": "m", "height": "m",
                "speed": "m/s", "accel_speed": "m/s", "baro_speed": "m/s", "temperature": "degC",
                "battery_voltage": "V", "drogue_voltage": "V", "main_voltage": "V", "latitude": "deg",
                "longitude": "deg", "gps_altitude": "m", "tilt": "deg"}


def read_altos(path: Path, text: str) -> RawLog:
    """AltosUI CSV: optional '# key: value' block (v5), a '#version,...' header, then rows.

    time is seconds from boost; height m AGL; altitude m MSL (the second 'altitude' is GPS);
    pressure Pa; acceleration m/s2; temperature degC.  The device's flight states
    (state_name) become events.  AltosUI 1.x writes 'main_voltageaccel_x' (a missing comma)
    and one empty cell for the IMU columns of a device without an IMU: both are repaired.
    """
    lines = text.splitlines()
    meta, hi = _header_block(lines, 0, "#version", r"#\s*([^:]+):\s*(.*)$")
    if hi is None:
        raise DataFileError(path, "no '#version,...' header line (not an AltosUI CSV)")
    names = [h.strip() for h in lines[hi].lstrip("#").split(",")]
    if "main_voltageaccel_x" in names:
        k = names.index("main_voltageaccel_x")
        imu = ["accel_y", "accel_z", "gyro_x", "gyro_y", "gyro_z"]
        if names[k + 1:k + 6] == imu:
            names[k:k + 6] = ["main_voltage", "imu"]
    seen = {}
    for j, n in enumerate(names):  # the second 'altitude' is the GPS one
        if n in seen:
            names[j] = "gps_" + n if n == "altitude" else f"{n}_{seen[n] + 1}"
        seen[n] = seen.get(n, 0) + 1
    cols: dict[str, list] = {n: [] for n in names}
    for ln_no, row in _rows(path, lines, hi + 1):
        if row and row[0].startswith("#"):
            continue
        if len(row) != len(names):
            raise DataFileError(path, f"{len(row)} fields where the header has {len(names)} (truncated or "
                                      "malformed row)", ln_no)
        for n, v in zip(names, row):
            cols[n].append((v, ln_no))
    if not cols.get("time"):
        raise DataFileError(path, "no data rows after the header")
    text_cols = {"call", "state_name"}
    # Columns this reader does not know (other devices, newer AltosUI) are text when their first
    # value is not a number; a later non-number in a numeric column is an error.
    for n in names:
        if n not in text_cols and cols[n]:
            first = cols[n][0][0].strip()
            try:
                if first:
                    float(first)
            except ValueError:
                text_cols.add(n)

    def series(name):
        return np.array([_num(path, v, ln, name) for v, ln in cols[name]], dtype=float)

    numeric = {}
    texts = {}
    for n in names:
        if n in text_cols or n == "imu":
            texts[n] = tuple(v.strip() for v, _ in cols[n])
            continue
        arr = series(n)
        arr[arr == ALTOS_INVALID] = math.nan
        numeric[n] = arr
    t = numeric["time"]
    if "height" not in numeric:
        raise DataFileError(path, "no 'height' column", column="height")
    events = []
    liftoff = None
    states = texts.get("state_name", ())
    prev = None
    for ti, st in zip(t, states):
        if st != prev:
            if prev is not None:
                events.append(LogEvent(float(ti), st, "device"))
                if st == "boost" and liftoff is None:
                    liftoff = float(ti)
            prev = st
    version = cols["version"][0][0].strip()
    meta.update({"device": meta.get("Product", "Altus Metrum"), "format": f"altos-csv-v{version}",
                 "serial": cols["serial"][0][0].strip(), "flight": cols["flight"][0][0].strip(),
                 "firmware": meta.get("Software version", ""),
                 "original_units": "s, m (height AGL, altitude MSL), m/s, m/s2, Pa, degC"})
    if "year" in numeric:
        ok = np.flatnonzero(numeric["year"] > 1990)
        if len(ok):
            k = ok[0]
            meta["date"] = "%04d-%02d-%02dT%02d:%02d:%02dZ" % tuple(
                int(numeric[c][k]) for c in ("year", "month", "day", "hour", "minute", "second"))
            meta["date_device_time_s"] = float(numeric["time"][k])  # the row the GPS date comes from
    if "altitude" in numeric and "height" in numeric:
        pad = numeric["altitude"] - numeric["height"]
        if np.isfinite(pad).any():
            meta["site_elevation_m"] = float(np.nanmedian(pad[: max(1, min(len(pad), 50))]))
    speed = numeric.get("speed", numeric.get("baro_speed"))
    channels = [Channel(n, _ALTOS_UNITS.get(n, "1"), t, a) for n, a in numeric.items() if n != "time"]
    if liftoff is None and len(t) and t[0] <= 0.0 <= t[-1]:
        liftoff = 0.0  # time is from boost
    return RawLog(str(path), meta["format"], t, numeric["height"], True, vertical_velocity=speed,
                  acceleration=numeric.get("acceleration"), pressure=numeric.get("pressure"),
                  temperature=(numeric["temperature"] + 273.15) if "temperature" in numeric else None,
                  latitude=numeric.get("latitude"), longitude=numeric.get("longitude"),
                  gps_altitude=numeric.get("gps_altitude"), channels=channels, text_channels=texts, events=events,
                  metadata=meta, liftoff_time=liftoff, zero_ground=False)  # height: AGL, pad-calibrated


# ---------------------------------------------------------------- PerfectFlite StratoLogger

def read_stratologger_datacap(path: Path, text: str) -> RawLog:
    """DataCap CSV: 'Key: value' header block (apogee ft AGL, ground elevation ft MSL, drogue and
    main times), then 'Data: (Time, Altitude, Velocity, Temperature (F), Voltage)' and rows in s,
    ft, ft/s, degF (or degC when the header says '(C)'), V.  The column list is read from the
    'Data:' line, so exports without velocity or temperature read too."""
    lines = text.splitlines()
    meta, di = _header_block(lines, 1, "Data:", r"\s*([^:]+):\s*(.*)$")
    meta["device"] = lines[0].strip() if lines else "PerfectFlite"
    if di is None:
        raise DataFileError(path, "no 'Data:' line (not a StratoLogger DataCap export)")
    m = re.search(r"\((.*)\)\s*$", lines[di])
    names = [n.strip() for n in re.split(r",\s*(?![^()]*\))", m.group(1))] if m else []
    key = {n: n.split(" ")[0].lower() for n in names}
    if not names or "time" not in key.values() or "altitude" not in key.values():
        raise DataFileError(path, f"the 'Data:' line {lines[di]!r} does not list Time and Altitude", di + 1)
    cols = {n: [] for n in names}
    for ln_no, row in _rows(path, lines, di + 1):
        if len(row) != len(names):
            raise DataFileError(path, f"{len(row)} fields where the 'Data:' line lists {len(names)} ({', '.join(names)})",
                                ln_no)
        for n, v in zip(names, row):
            cols[n].append(_num(path, v, ln_no, key[n]))
    by = {key[n]: np.array(v) for n, v in cols.items()}
    t = by["time"]
    temp_name = next((n for n in names if key[n] == "temperature"), None)
    celsius = temp_name is not None and "(C)" in temp_name
    events = []
    for hkey, name in (("Drogue At", "drogue"), ("Main At", "main")):
        m = re.match(r"([-\d.]+)", meta.get(hkey, ""))
        if m:
            events.append(LogEvent(float(m.group(1)), name, "device"))
    md = {"device": meta["device"], "format": "stratologger-datacap", "serial": meta.get("Serial Number", ""),
          "firmware": meta.get("Firmware", ""), "flight": meta.get("Flight Number", ""),
          "original_units": "s, ft AGL, ft/s, " + ("degC" if celsius else "degF") + ", V"}
    m = re.match(r"([-\d.]+)", meta.get("Ground Elevation", ""))
    if m:
        md["site_elevation_m"] = float(m.group(1)) * FT
    m = re.match(r"([-\d.]+)", meta.get("Apogee", ""))
    if m:
        md["device_apogee_m"] = float(m.group(1)) * FT
    units = {"altitude": "ft", "velocity": "ft/s", "temperature": "degC" if celsius else "degF", "voltage": "V"}
    channels = [Channel(key[n], units.get(key[n], "1"), t, by[key[n]]) for n in names if key[n] != "time"]
    temp = by.get("temperature")
    temp_k = None if temp is None else (temp + 273.15 if celsius else (temp - 32.0) * 5.0 / 9.0 + 273.15)
    vel = by.get("velocity")
    return RawLog(str(path), md["format"], t, by["altitude"] * FT, True,
                  vertical_velocity=None if vel is None else vel * FT, temperature=temp_k, channels=channels,
                  events=events, metadata=md)


def read_stratologger_txt(path: Path, text: str) -> RawLog:
    """Tab-separated text export: 'Time Altitude Temp. Voltage' (s, ft AGL, e.g. '58.7F', V)."""
    lines = text.splitlines()
    header = [h.strip() for h in lines[0].split("\t")]
    if header[:2] != ["Time", "Altitude"]:
        raise DataFileError(path, "first line is not 'Time<TAB>Altitude...'", 1)
    cols = {h: [] for h in header}
    for ln_no, row in _rows(path, lines, 1, delimiter="\t"):
        if len(row) != len(header):
            raise DataFileError(path, f"{len(row)} fields where the header has {len(header)}", ln_no)
        for h, v in zip(header, row):
            v = v.strip()
            if h.startswith("Temp") and v[-1:] in ("F", "C"):
                v = v[:-1]
            cols[h].append(_num(path, v, ln_no, h))
    t = np.array(cols["Time"])
    alt_ft = np.array(cols["Altitude"])
    md = {"device": "PerfectFlite StratoLogger", "format": "stratologger-txt", "original_units": "s, ft AGL, degF, V"}
    channels = [Channel(h, {"Time": "s", "Altitude": "ft"}.get(h, "degF" if h.startswith("Temp") else "V"), t,
                        np.array(v)) for h, v in cols.items() if h != "Time"]
    temp = next((np.array(v) for h, v in cols.items() if h.startswith("Temp")), None)
    return RawLog(str(path), md["format"], t, alt_ft * FT, True,
                  temperature=None if temp is None else (temp - 32.0) * 5.0 / 9.0 + 273.15,
                  channels=channels, metadata=md)


# ---------------------------------------------------------------- Featherweight Raven FIP

def read_raven(path: Path, text: str) -> RawLog:
    """FIP export: only the channels chosen at export, each group led by its own time column
    ('Time (s)', 'Time-Axial Accel (Gs)'), names with leading spaces; altitude ft AGL, accel g."""
    lines = text.splitlines()
    header = [h.strip() for h in next(csv.reader([lines[0]]))]
    groups = []  # (time index, [channel indices])
    for j, h in enumerate(header):
        if h.startswith("Time"):
            groups.append((j, []))
        elif groups:
            groups[-1][1].append(j)
        else:
            raise DataFileError(path, f"column {h!r} comes before any time column", 1, h)
    data = [[] for _ in header]
    for ln_no, row in _rows(path, lines, 1):
        if len(row) != len(header):
            raise DataFileError(path, f"{len(row)} fields where the header has {len(header)}", ln_no)
        for j, v in enumerate(row):
            data[j].append((v.strip(), ln_no))
    channels, texts = [], {}
    alt = accel = vel = None
    t_alt = t_acc = t_vel = None
    vel_unit = "ft/s"
    for ti, members in groups:
        t = np.array([_num(path, v, ln, header[ti]) for v, ln in data[ti]])
        for j in members:
            name = header[j]
            raw = [v for v, _ in data[j]]
            if raw and all(re.fullmatch(r"b[01]+", v) or v == "" for v in raw):
                texts[f"{name}@{header[ti]}"] = tuple(raw)  # flag bit-strings (bILBA)
                continue
            vals = np.array([_num(path, v, ln, name) for v, ln in data[j]])
            unit = re.search(r"\(([^)]*)\)", name)
            channels.append(Channel(name, unit.group(1) if unit else "1", t, vals))
            if name.lower().startswith("altitude"):
                alt, t_alt = vals, t
            elif name.lower().startswith("velocity"):
                vel, t_vel, vel_unit = vals, t, (unit.group(1).lower() if unit else "ft/s")
            elif "accel" in name.lower() and "time" not in name.lower():
                accel, t_acc = vals, t
    if alt is None:
        raise DataFileError(path, "no 'Altitude (Ft-AGL)' channel", 1)
    acc_on_alt = None
    if accel is not None:
        acc_on_alt = np.interp(t_alt, t_acc, accel, left=np.nan, right=np.nan) * G0  # none outside its span
    vel_on_alt = None
    if vel is not None:  # a velocity channel chosen at export (ft/s unless it says m/s)
        vel_on_alt = np.interp(t_alt, t_vel, vel) * (1.0 if vel_unit.startswith("m") else FT)
    md = {"device": "Featherweight Raven", "format": "raven-fip",
          "original_units": "s, ft AGL, g", "channels": ", ".join(c.name for c in channels)}
    return RawLog(str(path), md["format"], t_alt, alt * FT, True, vertical_velocity=vel_on_alt,
                  acceleration=acc_on_alt, channels=channels,
                  text_channels=texts, metadata=md,
                  liftoff_accel=None if accel is None else (t_acc, accel * G0))


# ---------------------------------------------------------------- Missile Works RRC3

def read_rrc3(path: Path, text: str) -> RawLog:
    """mDACS export: 'time,altitude,pressure,velocity,temperature,events,voltages' in metric
    units (s, m AGL, Pa, m/s, degC, -, V); temperature and voltage only every second (blank
    between); events '-' or letters, upper case while active, lower case after."""
    lines = text.splitlines()
    header = [h.strip().lower() for h in lines[0].split(",")]
    need = ["time", "altitude", "pressure", "velocity", "temperature", "events", "voltages"]
    if header[:7] != need:
        raise DataFileError(path, f"header {header} is not the RRC3 mDACS one {need}", 1)
    cols = {h: [] for h in header}
    ev_col = []
    for ln_no, row in _rows(path, lines, 1):
        if len(row) != len(header):
            raise DataFileError(path, f"{len(row)} fields where the header has {len(header)}", ln_no)
        for h, v in zip(header, row):
            if h == "events":
                ev_col.append(v.strip())
            else:
                cols[h].append(_num(path, v, ln_no, h))
    t = np.array(cols["time"])
    events = []
    seen = set()
    for ti, ev in zip(t, ev_col):
        for ch in ev:
            if ch.isalpha() and ch.isupper() and ch not in seen:
                seen.add(ch)
                events.append(LogEvent(float(ti), {"A": "apogee", "M": "main", "D": "drogue"}.get(ch, f"event_{ch}"),
                                       "device"))
    arr = {h: np.array(v) for h, v in cols.items()}
    channels = [Channel(h, {"altitude": "m", "pressure": "Pa", "velocity": "m/s", "temperature": "degC",
                            "voltages": "V"}.get(h, "1"), t, a) for h, a in arr.items() if h != "time"]
    md = {"device": "Missile Works RRC3", "format": "rrc3-mdacs", "original_units": "s, m AGL, Pa, m/s, degC, V"}
    return RawLog(str(path), md["format"], t, arr["altitude"], True, vertical_velocity=arr["velocity"],
                  pressure=arr["pressure"], temperature=arr["temperature"] + 273.15, channels=channels,
                  text_channels={"events": tuple(ev_col)}, events=events, metadata=md)


# ---------------------------------------------------------------- Loki ARTS2

def read_arts2(path: Path, text: str) -> RawLog:
    """Interpreted CSV '# MET Acc Vel iAlt pAlt': s, g, ft/s, ft (accel-integrated), ft (baro)."""
    lines = text.splitlines()
    names = lines[0].lstrip("#").split()
    if names[:5] != ["MET", "Acc", "Vel", "iAlt", "pAlt"]:
        raise DataFileError(path, "header is not '# MET Acc Vel iAlt pAlt'", 1)
    cols = [[] for _ in names]
    for ln_no, row in _rows(path, lines, 1):
        if len(row) != len(names):
            raise DataFileError(path, f"{len(row)} fields where the header has {len(names)}", ln_no)
        for k, v in enumerate(row):
            cols[k].append(_num(path, v, ln_no, names[k]))
    met, acc, vel, ialt, palt = (np.array(c) for c in cols[:5])
    units = {"MET": "s", "Acc": "g", "Vel": "ft/s", "iAlt": "ft", "pAlt": "ft"}
    channels = [Channel(n, units.get(n, "1"), met, np.array(c)) for n, c in zip(names[1:], cols[1:])]
    md = {"device": "Loki ARTS2", "format": "arts2-csv", "original_units": "s, g, ft/s, ft"}
    return RawLog(str(path), md["format"], met, palt * FT, True, vertical_velocity=vel * FT, acceleration=acc * G0,
                  channels=channels, metadata=md)


# ---------------------------------------------------------------- OpenRocket export

_UNIT_SI = {"m": 1.0, "ft": FT, "km": 1000.0, "mi": 1609.344, "m/s": 1.0, "ft/s": FT, "km/h": 1 / 3.6,
            "mph": 0.44704, "m/s²": 1.0, "ft/s²": FT, "G": G0, "mbar": 100.0, "Pa": 1.0, "hPa": 100.0,
            "kPa": 1000.0, "psi": 6894.757, "inHg": 3386.389, "g": 1e-3, "kg": 1.0, "lb": 0.45359237, "oz": 0.0283495}


def _to_si(values, unit):
    if unit == "°C":
        return values + 273.15
    if unit == "°F":
        return (values - 32.0) * 5.0 / 9.0 + 273.15
    return values * _UNIT_SI.get(unit, 1.0)


def read_openrocket(path: Path, text: str) -> RawLog:
    """OpenRocket simulation export: '# <name>', '# N data points...', a field line '# Time (s),
    Altitude (m),...' (units as the user chose), '# Event X occurred at t=T seconds' lines between
    the data.  Read as a prediction."""
    lines = text.splitlines()
    fields = None
    events = []
    meta = {"device": "OpenRocket simulation", "format": "openrocket-csv"}
    rows = []
    for i, ln in enumerate(lines):
        if ln.startswith("#"):
            body = ln[1:].strip()
            m = re.match(r"Event (\w+) occurred at t=([-\d.eE+]+) seconds", body)
            if m:
                events.append(LogEvent(float(m.group(2)), m.group(1).lower(), "device"))
            elif body.startswith("Time (") or body.startswith("Time,"):
                fields = [f.strip() for f in body.split(",")]
            elif i == 0 and body:
                meta["simulation"] = body
            continue
        if not ln.strip():
            continue
        if fields is None:
            raise DataFileError(path, "data before the '# Time (s),...' field line", i + 1)
        row = ln.split(",")
        if len(row) != len(fields):
            raise DataFileError(path, f"{len(row)} fields where the field line has {len(fields)}", i + 1)
        rows.append([_num(path, v, i + 1, fields[k]) for k, v in enumerate(row)])
    if fields is None or not rows:
        raise DataFileError(path, "no field line or no data (not an OpenRocket export)")
    data = np.array(rows)
    parsed = []
    for f in fields:
        m = re.match(r"(.*?)\s*\(([^)]*)\)\s*$", f)
        parsed.append((m.group(1), m.group(2).strip("\u200b ")) if m else (f, ""))
    col = {name: (data[:, k], unit) for k, (name, unit) in enumerate(parsed)}

    def si(name):
        if name not in col:
            return None
        v, u = col[name]
        return _to_si(v, u)

    t = si("Time")
    channels = [Channel(name, unit or "1", t, data[:, k]) for k, (name, unit) in enumerate(parsed) if name != "Time"]
    ev = [e for e in events]
    liftoff = next((e.time_s for e in ev if e.name == "liftoff"), next((e.time_s for e in ev if e.name == "launch"), 0.0))
    meta["original_units"] = ", ".join(sorted({u for _, u in parsed if u}))
    return RawLog(str(path), meta["format"], t, si("Altitude"), True, vertical_velocity=si("Vertical velocity"),
                  acceleration=si("Vertical acceleration"), pressure=si("Air pressure"), temperature=si("Air temperature"),
                  latitude=si("Latitude"), longitude=si("Longitude"), channels=channels, events=ev, metadata=meta,
                  liftoff_time=liftoff, is_prediction=True)


# ---------------------------------------------------------------- Bella Lui and mapped CSV

def read_bella_lui(path: Path, text: str) -> RawLog:
    """EPFL Bella Lui filtered log: 'useless,time(not s),time aprox (s),z (m),v (m/s)'."""
    raw = read_mapped(path, text, {"time": ("time aprox (s)", "s"), "altitude": ("z (m)", "m"),
                                   "vertical_velocity": ("v (m/s)", "m/s")}, fmt="bella-lui-filtered",
                      device="EPFL Bella Lui (filtered)")
    raw.liftoff_time = float(raw.t[0])  # the filtered log starts at liftoff (already moving at 5 m/s)
    return raw


_MAP_UNITS = {"s": 1.0, "ms": 1e-3, "m": 1.0, "ft": FT, "m/s": 1.0, "ft/s": FT, "m/s2": 1.0, "g": G0, "Pa": 1.0,
              "hPa": 100.0, "mbar": 100.0, "kPa": 1000.0, "K": 1.0, "degC": 1.0, "degF": 1.0}
MAP_FIELDS = ("time", "altitude", "vertical_velocity", "acceleration", "pressure", "temperature")


def parse_map(spec: str) -> dict:
    """'time=COLUMN:UNIT,altitude=COLUMN:UNIT,...' -> {field: (column, unit)}."""
    out = {}
    for part in filter(None, (p.strip() for p in spec.split(","))):
        if "=" not in part or ":" not in part:
            raise DataFileError("--map", f"{part!r} is not FIELD=COLUMN:UNIT (fields: {', '.join(MAP_FIELDS)})")
        fld, rest = part.split("=", 1)
        colname, unit = rest.rsplit(":", 1)
        if fld not in MAP_FIELDS:
            raise DataFileError("--map", f"field {fld!r} is not one of {', '.join(MAP_FIELDS)}")
        if unit not in _MAP_UNITS:
            raise DataFileError("--map", f"unit {unit!r} for {fld} is not one of {', '.join(_MAP_UNITS)}")
        out[fld] = (colname, unit)
    for need in ("time", "altitude"):
        if need not in out:
            raise DataFileError("--map", f"the mapping needs {need}=COLUMN:UNIT")
    return out


def read_mapped(path: Path, text: str, mapping: dict, fmt: str = "mapped-csv", device: str = "CSV") -> RawLog:
    """Any CSV with a header line, through {field: (column, unit)} (see parse_map)."""
    lines = text.splitlines()
    header = [h.strip() for h in next(csv.reader([lines[0]]))]
    for fld, (colname, _) in mapping.items():
        if colname not in header:
            raise DataFileError(path, f"mapped column {colname!r} (for {fld}) is not in the header {header}", 1)
    cols = {h: [] for h in header}
    for ln_no, row in _rows(path, lines, 1):
        if len(row) != len(header):
            raise DataFileError(path, f"{len(row)} fields where the header has {len(header)}", ln_no)
        for h, v in zip(header, row):
            cols[h].append(_num(path, v, ln_no, h))
    arr = {h: np.array(v) for h, v in cols.items()}

    def si(fld):
        if fld not in mapping:
            return None
        colname, unit = mapping[fld]
        v = arr[colname]
        if fld == "temperature":
            return v + 273.15 if unit == "degC" else ((v - 32) * 5 / 9 + 273.15 if unit == "degF" else v)
        return v * _MAP_UNITS[unit]

    t = si("time")
    unit_of = {c: u for c, u in mapping.values()}
    channels = [Channel(h, unit_of.get(h, "1"), t, a) for h, a in arr.items()]
    md = {"device": device, "format": fmt,
          "original_units": ", ".join(f"{f}: {c} [{u}]" for f, (c, u) in mapping.items())}
    return RawLog(str(path), fmt, t, si("altitude"), True, vertical_velocity=si("vertical_velocity"),
                  acceleration=si("acceleration"), pressure=si("pressure"), temperature=si("temperature"),
                  channels=channels, metadata=md)


# ---------------------------------------------------------------- detection

FORMATS = {
    "altos": (read_altos, lambda head: any(ln.startswith("#version,") for ln in head)),
    "stratologger-datacap": (read_stratologger_datacap,
                             lambda head: bool(head) and (head[0].startswith("PerfectFlite")
                                                          or any(ln.startswith("Data: (Time, Altitude") for ln in head))),
    "stratologger-txt": (read_stratologger_txt, lambda head: bool(head) and head[0].startswith("Time\tAltitude")),
    "raven": (read_raven, lambda head: bool(head) and "Altitude (Ft-AGL)" in head[0] and "Time" in head[0]),
    "rrc3": (read_rrc3, lambda head: bool(head) and head[0].lower().replace(" ", "").startswith(
        "time,altitude,pressure,velocity,temperature,events")),
    "arts2": (read_arts2, lambda head: bool(head) and head[0].lstrip("#").split()[:5] == ["MET", "Acc", "Vel", "iAlt",
                                                                                         "pAlt"]),
    "openrocket": (read_openrocket, lambda head: any(ln.startswith("# Time (") or ln.startswith("# Event ")
                                                     for ln in head)),
    "bella-lui": (read_bella_lui, lambda head: bool(head) and head[0].strip().startswith(
        "useless,time(not s),time aprox (s)")),
}


def read_log(path: str | Path, fmt: str | None = None, mapping: str | dict | None = None) -> FlightLog:
    """Read a log file into a FlightLog; the format is found from the content unless given."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataFileError(path, f"cannot read: {exc.strerror}") from None
    text = data.decode("utf-8", errors="replace").replace("\r\n", "\n").replace("\r", "\n")
    if mapping is not None:
        raw = read_mapped(path, text, parse_map(mapping) if isinstance(mapping, str) else mapping)
    else:
        head = text.split("\n", 60)[:60]
        if fmt is not None:
            if fmt not in FORMATS:
                raise DataFileError(path, f"format {fmt!r} is not one of {', '.join(FORMATS)}")
            reader = FORMATS[fmt][0]
        else:
            reader = next((r for r, probe in FORMATS.values() if probe(head)), None)
            if reader is None:
                raise DataFileError(path, "matches no known log format (tried: " + ", ".join(FORMATS)
                                    + "); give --format or --map FIELD=COLUMN:UNIT,...")
        raw = reader(path, text)
    raw.source_bytes = data
    return finalize(raw)
