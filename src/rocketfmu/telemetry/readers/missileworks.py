"""Missile Works RRC3: the mDACS export.

'time,altitude,pressure,velocity,temperature,events,voltages' in metric units (s, m AGL, Pa,
m/s, degC, -, V); barometer 20 Hz, temperature and voltage once a second (blank between);
events '-' or letters, upper case while active and lower case after.  Real exports end with
rows whose trailing cells shift or go missing (temperature '-', voltage empty): those rows keep
time, altitude, pressure and velocity, and the broken cells become missing values.
"""

from __future__ import annotations

import numpy as np

from ...core.errors import DataFileError
from ..record import LogEvent, RawLog, memory_group
from .common import Damage, Source, numbered, parse_rows

COLUMNS = ["time", "altitude", "pressure", "velocity", "temperature", "events", "voltages"]
EVENT_NAMES = {"A": "apogee", "M": "main", "D": "drogue"}


def detect(head):
    return bool(head) and head[0].lower().replace(" ", "").startswith(
        "time,altitude,pressure,velocity,temperature,events")


def read(path, src: Source) -> RawLog:
    lines = src.text.split("\n")
    header = [h.strip().lower() for h in lines[0].split(",")]
    if header[:7] != COLUMNS:
        raise DataFileError(path, f"header {header} is not the RRC3 mDACS one {COLUMNS}", 1)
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
    arr = {h: np.array(v, dtype=float) for h, v in cols.items() if h != "events"}
    units = {"altitude": "m", "pressure": "Pa", "velocity": "m/s", "temperature": "degC", "voltages": "V"}
    group = memory_group("rrc3", t, {h: (ev_col if h == "events" else arr[h]) for h in header if h != "time"},
                         units, {"events"})
    md = {"device": "Missile Works RRC3", "format": "rrc3-mdacs", "original_units": "s, m AGL, Pa, m/s, degC, V"}
    return RawLog(str(path), md["format"], t, arr["altitude"], True, vertical_velocity=arr["velocity"],
                  pressure=arr["pressure"], temperature=arr["temperature"] + 273.15, raw_groups=[group],
                  events=events, metadata=md, warnings=damage.finish(), device_events=True)
