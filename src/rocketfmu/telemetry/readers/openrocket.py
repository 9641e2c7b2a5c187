"""OpenRocket simulation CSV export (read as a prediction).

Optional comment lines ('# <simulation name>', '# N data points written for M variables.'), a
field line '# Time (s),Altitude (m),Vertical velocity (m/s),...' whose units follow the
exporting user's preferences, and event lines between the data such as '# Event APOGEE occurred
at t=27.782 seconds'.
"""

from __future__ import annotations

import re

import numpy as np

from ...core.errors import DataFileError
from ..record import FT, G0, LogEvent, RawLog, memory_group
from .common import Damage, Source, parse_rows

UNIT_SI = {"m": 1.0, "ft": FT, "km": 1000.0, "mi": 1609.344, "m/s": 1.0, "ft/s": FT, "km/h": 1 / 3.6,
           "mph": 0.44704, "m/s²": 1.0, "ft/s²": FT, "G": G0, "mbar": 100.0, "Pa": 1.0, "hPa": 100.0,
           "kPa": 1000.0, "psi": 6894.757, "inHg": 3386.389, "g": 1e-3, "kg": 1.0, "lb": 0.45359237, "oz": 0.0283495}
#: OpenRocket event names -> rocketfmu's (others keep their lower-case name).
EVENTS = {"launch": "launch", "liftoff": "liftoff", "burnout": "burnout", "apogee": "apogee",
          "recovery_device_deployment": "deployment", "ground_hit": "landing"}


def detect(head):
    return any(ln.startswith("# Time (") or ln.startswith("# Event ") for ln in head)


def to_si(values, unit):
    if unit == "°C":
        return values + 273.15
    if unit == "°F":
        return (values - 32.0) * 5.0 / 9.0 + 273.15
    return values * UNIT_SI.get(unit, 1.0)


def read(path, src: Source) -> RawLog:
    lines = src.text.split("\n")
    fields = None
    events = []
    meta = {"device": "OpenRocket simulation", "format": "openrocket-csv"}
    data_lines = []
    for i, ln in enumerate(lines):
        if ln.startswith("#"):
            body = ln[1:].strip()
            m = re.match(r"Event (\w+) occurred at t=([-\d.eE+]+) seconds", body)
            if m:
                name = m.group(1).lower()
                events.append(LogEvent(float(m.group(2)), EVENTS.get(name, name), "device"))
            elif body.startswith("Time (") or body.startswith("Time,"):
                fields = [f.strip() for f in body.split(",")]
            elif i == 0 and body:
                meta["simulation"] = body
            continue
        if ln.strip():
            if fields is None:
                raise DataFileError(path, "data before the '# Time (s),...' field line", i + 1)
            data_lines.append((i + 1, ln))
    if fields is None or not data_lines:
        raise DataFileError(path, "no field line or no data (not an OpenRocket export)")
    damage = Damage(path)
    cols = parse_rows(path, data_lines, fields, essential=(fields[0],), short="pad", damage=damage)
    parsed = []
    for f in fields:
        m = re.match(r"(.*?)\s*\(([^)]*)\)\s*$", f)
        parsed.append((m.group(1), m.group(2).strip("\u200b ")) if m else (f, ""))
    col = {name: (np.array(cols[f], dtype=float), unit) for f, (name, unit) in zip(fields, parsed)}

    def si(name):
        if name not in col:
            return None
        v, u = col[name]
        return to_si(v, u)

    t = si("Time")
    group = memory_group("openrocket", t, {name: col[name][0] for name, _ in parsed if name != "Time"},
                         {name: unit or "1" for name, unit in parsed})
    # Deployments in order: the first is the drogue (or the only parachute), the second the main.
    k = 0
    for i, e in enumerate(events):
        if e.name == "deployment":
            events[i] = LogEvent(e.time_s, ("drogue", "main")[k] if k < 2 else "deployment", "device")
            k += 1
    liftoff = next((e.time_s for e in events if e.name == "liftoff"),
                   next((e.time_s for e in events if e.name == "launch"), 0.0))
    meta["original_units"] = ", ".join(sorted({u for _, u in parsed if u}))
    return RawLog(str(path), meta["format"], t, si("Altitude"), True, vertical_velocity=si("Vertical velocity"),
                  acceleration=si("Vertical acceleration"), pressure=si("Air pressure"),
                  temperature=si("Air temperature"), latitude=si("Latitude"), longitude=si("Longitude"),
                  raw_groups=[group], events=[e for e in events if e.name != "launch"], metadata=meta,
                  liftoff_time=liftoff, is_prediction=True, acceleration_kind="kinematic", warnings=damage.finish(),
                  device_events=True)
