"""Any CSV through a column mapping (``--map``), and the EPFL Bella Lui filtered log.

A mapping names, for each field rocketfmu uses, the file's column and its unit:
``time=tick:s,altitude=height:m,vertical_velocity=speed:m/s``.  Only the mapped columns are
read as numbers; every other column is kept as text, so a note, a packet type or a checksum
elsewhere in the file does no harm.
"""

from __future__ import annotations

import csv

import numpy as np

from ...core.errors import DataFileError
from ..record import FT, G0, RawLog, memory_group
from .common import Damage, Source, numbered, parse_rows

UNITS = {"s": 1.0, "ms": 1e-3, "us": 1e-6, "m": 1.0, "km": 1000.0, "ft": FT, "m/s": 1.0, "ft/s": FT, "km/h": 1 / 3.6,
         "mph": 0.44704, "m/s2": 1.0, "ft/s2": FT, "g": G0, "Pa": 1.0, "hPa": 100.0, "mbar": 100.0, "kPa": 1000.0,
         "psi": 6894.757, "inHg": 3386.389, "K": 1.0, "degC": 1.0, "degF": 1.0, "deg": 1.0}
FIELDS = ("time", "altitude", "vertical_velocity", "acceleration", "pressure", "temperature", "latitude",
          "longitude", "gps_altitude")


def parse_map(spec: str) -> dict:
    """'time=COLUMN:UNIT,altitude=COLUMN:UNIT,...' -> {field: (column, unit)}; every problem at once."""
    out, problems = {}, []
    for part in filter(None, (p.strip() for p in spec.split(","))):
        if "=" not in part or ":" not in part:
            problems.append(f"{part!r} is not FIELD=COLUMN:UNIT (fields: {', '.join(FIELDS)})")
            continue
        fld, rest = part.split("=", 1)
        colname, unit = rest.rsplit(":", 1)
        if fld not in FIELDS:
            problems.append(f"field {fld!r} is not one of {', '.join(FIELDS)}")
        elif unit not in UNITS:
            problems.append(f"unit {unit!r} for {fld} is not one of {', '.join(UNITS)}")
        else:
            out[fld] = (colname.strip(), unit)
    for need in ("time", "altitude"):
        if need not in out and not any(need in p for p in problems):
            problems.append(f"the mapping needs {need}=COLUMN:UNIT")
    if problems:
        raise DataFileError("--map", "; ".join(problems))
    return out


def sniff(header_line: str) -> tuple[str, bool]:
    """(delimiter, decimal comma) of a CSV from its header line: ',' unless the line holds more
    ';' or tabs (a spreadsheet in a locale with decimal commas writes ';' and '0,05')."""
    counts = {d: header_line.count(d) for d in (",", ";", "\t")}
    delim = max(counts, key=counts.get) if max(counts.values()) else ","
    return delim, delim == ";"


def read_mapped(path, src: Source, mapping: dict, fmt: str = "mapped-csv", device: str = "CSV") -> RawLog:
    lines = src.text.split("\n")
    while lines and not lines[0].strip():
        lines = lines[1:]
    if not lines:
        raise DataFileError(path, "the file is empty")
    delim, decimal_comma = sniff(lines[0])
    header = [h.strip() for h in next(csv.reader([lines[0]], delimiter=delim))]
    missing = [f"{c!r} (for {f})" for f, (c, _) in mapping.items() if c not in header]
    if missing:
        raise DataFileError(path, f"mapped column(s) {', '.join(missing)} not in the header {header}", 1)
    mapped = {c for c, _ in mapping.values()}
    text = [h for h in header if h not in mapped]
    damage = Damage(path)
    clean = {c: (lambda v: v.replace(",", ".")) for c in mapped} if decimal_comma else None
    cols = parse_rows(path, numbered(lines, 1), header, delimiter=delim,
                      essential=(mapping["time"][0], mapping["altitude"][0]), text=text, short="pad", clean=clean,
                      damage=damage)

    def si(fld):
        if fld not in mapping:
            return None
        colname, unit = mapping[fld]
        v = np.array(cols[colname], dtype=float)
        if fld == "temperature":
            return v + 273.15 if unit == "degC" else ((v - 32) * 5 / 9 + 273.15 if unit == "degF" else v)
        return v * UNITS[unit]

    t = si("time")
    unit_of = {c: u for c, u in mapping.values()}
    group = memory_group("csv", t, {h: cols[h] for h in header}, {h: unit_of.get(h, "1") for h in header},
                         set(text))
    md = {"device": device, "format": fmt,
          "original_units": ", ".join(f"{f}: {c} [{u}]" for f, (c, u) in mapping.items())}
    return RawLog(str(path), fmt, t, si("altitude"), True, vertical_velocity=si("vertical_velocity"),
                  acceleration=si("acceleration"), pressure=si("pressure"), temperature=si("temperature"),
                  latitude=si("latitude"), longitude=si("longitude"), gps_altitude=si("gps_altitude"),
                  raw_groups=[group], metadata=md, warnings=damage.finish())


BELLA_LUI_HEADER = "useless,time(not s),time aprox (s)"


def detect_bella_lui(head):
    return bool(head) and head[0].strip().startswith(BELLA_LUI_HEADER)


def read_bella_lui(path, src: Source) -> RawLog:
    """EPFL Bella Lui filtered log: 'useless,time(not s),time aprox (s),z (m),v (m/s)'."""
    raw = read_mapped(path, src, {"time": ("time aprox (s)", "s"), "altitude": ("z (m)", "m"),
                                  "vertical_velocity": ("v (m/s)", "m/s")}, fmt="bella-lui-filtered",
                      device="EPFL Bella Lui (filtered)")
    raw.liftoff_time = float(raw.t[0])  # the filtered log starts at liftoff (already moving at 5 m/s)
    return raw
