"""Missile Works RRC3: the mDACS export.

'time,altitude,pressure,velocity,temperature,events,voltages' in metric units (s, m AGL, Pa,
m/s, degC, -, V); barometer 20 Hz, temperature and voltage once a second (blank between);
events '-' or letters, upper case while active and lower case after.  Real exports end with
rows whose trailing cells shift or go missing (temperature '-', voltage empty): those rows keep
time, altitude, pressure and velocity, and the broken cells become missing values.
"""

from __future__ import annotations

import re

import numpy as np

from ...core.errors import DataFileError
from ..record import FT, LogEvent, RawLog, memory_group
from .common import Damage, Source, numbered, parse_rows

COLUMNS = ["time", "altitude", "pressure", "velocity", "temperature", "events", "voltages"]
EVENT_NAMES = {"A": "apogee", "M": "main", "D": "drogue"}


#: Units an export may write after a column name ('Altitude (ft)') -> factor to SI.
UNIT_SCALE = {"m": 1.0, "ft": FT, "feet": FT, "pa": 1.0, "hpa": 100.0, "mbar": 100.0, "m/s": 1.0, "ft/s": FT,
              "fps": FT, "c": 1.0, "degc": 1.0, "v": 1.0, "s": 1.0, "sec": 1.0}


def _split_header(line: str) -> tuple[list[str], dict]:
    """(column names in lower case without units, {name: unit}) of an mDACS header line."""
    names, units = [], {}
    for cell in line.split(","):
        m = re.match(r"\s*([^(]*?)\s*(?:\(([^)]*)\))?\s*$", cell)
        name = (m.group(1) if m else cell).strip().lower()
        names.append(name)
        if m and m.group(2):
            units[name] = m.group(2).strip().lower()
    return names, units


def detect(head):
    return bool(head) and _split_header(head[0])[0][:6] == COLUMNS[:6]


def read(path, src: Source) -> RawLog:
    lines = src.text.split("\n")
    header, unit_of = _split_header(lines[0])
    if header[:7] != COLUMNS:
        raise DataFileError(path, f"header {header} is not the RRC3 mDACS one {COLUMNS}", 1)
    unknown = {n: u for n, u in unit_of.items() if u not in UNIT_SCALE and n != "events"}
    if unknown:
        raise DataFileError(path, f"unknown unit(s) {unknown} in the header; known: {', '.join(UNIT_SCALE)}", 1)
    if unit_of.get("temperature") in ("f", "degf"):
        raise DataFileError(path, "temperature in F: export the RRC3 data in metric units", 1)
    damage = Damage(path)
    cols = parse_rows(path, numbered(lines, 1), header, essential=("time", "altitude", "pressure", "velocity"),
                      text=("events",), short="pad", damage=damage)
    t = np.array(cols["time"], dtype=float)
    ev_col = cols["events"]
    events = []
    seen = set()
    for ti, ev in zip(t, ev_col):
        for ch in ev:
            if ch.isalpha() and ch.isupper() and ch not in seen:
                seen.add(ch)
                events.append(LogEvent(float(ti), EVENT_NAMES.get(ch, f"event_{ch}"), "device"))
    raw_arr = {h: np.array(v, dtype=float) for h, v in cols.items() if h != "events"}
    arr = {h: a * UNIT_SCALE.get(unit_of.get(h, ""), 1.0) for h, a in raw_arr.items()}
    units = {"altitude": "m", "pressure": "Pa", "velocity": "m/s", "temperature": "degC", "voltages": "V"}
    units.update({h: u for h, u in unit_of.items()})
    group = memory_group("rrc3", t, {h: (ev_col if h == "events" else raw_arr[h]) for h in header if h != "time"},
                         units, {"events"})
    md = {"device": "Missile Works RRC3", "format": "rrc3-mdacs", "original_units": "s, m AGL, Pa, m/s, degC, V"}
    return RawLog(str(path), md["format"], t, arr["altitude"], True, vertical_velocity=arr["velocity"],
                  pressure=arr["pressure"], temperature=arr["temperature"] + 273.15, raw_groups=[group],
                  events=events, metadata=md, warnings=damage.finish(), device_events=True)
