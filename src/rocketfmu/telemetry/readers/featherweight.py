"""Featherweight Raven: the FIP export.

Only the channels chosen at export, each group of columns led by its own time column ('Time
(s)', 'Time-Axial Accel (Gs)'), names with leading spaces; altitude ft AGL (20 Hz), axial
acceleration in g (400 Hz, an accelerometer's specific force: +1 g at rest), bit-string flag
columns ('bILBA').
"""

from __future__ import annotations

import re

import numpy as np

from ...core.errors import DataFileError
from ..record import FT, G0, RawLog, memory_group
from .common import Damage, Source, numbered, parse_rows


def detect(head):
    return bool(head) and "Altitude (Ft-AGL)" in head[0] and "Time" in head[0]


def _slug(name: str) -> str:
    return re.sub(r"[^a-z0-9]+", "_", name.lower()).strip("_") or "group"


def read(path, src: Source) -> RawLog:
    import csv

    lines = src.text.split("\n")
    header = [h.strip() for h in next(csv.reader([lines[0]]))]
    groups = []  # (time index, [channel indices])
    for j, h in enumerate(header):
        if h.startswith("Time"):
            groups.append((j, []))
        elif groups:
            groups[-1][1].append(j)
        else:
            raise DataFileError(path, f"column {h!r} comes before any time column", 1, h)
    # Flag columns hold bit strings ('b0101'): text.  Time columns are essential for their group
    # only; the groups end at different rows (the 20 Hz altitude column is shorter), so empty
    # cells are normal and rows are kept whenever any time cell is there.
    first = next(csv.reader([lines[1]])) if len(lines) > 1 else []
    text = {header[j] for j in range(len(header)) if j < len(first) and re.fullmatch(r"b[01]+", first[j].strip())}
    keys = [f"{h}#{j}" for j, h in enumerate(header)]  # names repeat ('bILBA' twice)
    damage = Damage(path)
    cols = parse_rows(path, numbered(lines, 1), keys, essential=(), text={k for k, h in zip(keys, header) if h in text},
                      short="pad", damage=damage)
    raw_groups = []
    alt = accel = vel = None
    t_alt = t_acc = t_vel = None
    vel_unit = "ft/s"
    for ti, members in groups:
        t = np.array(cols[keys[ti]], dtype=float)
        ok = np.isfinite(t)
        t = t[ok]
        columns, units, texts = {}, {}, set()
        for j in members:
            name = header[j]
            v = cols[keys[j]]
            if name in text:
                columns[name] = [x for x, keep in zip(v, ok) if keep]
                texts.add(name)
                continue
            vals = np.array(v, dtype=float)[ok]
            unit = re.search(r"\(([^)]*)\)", name)
            columns[name] = vals
            units[name] = unit.group(1) if unit else "1"
            low = name.lower()
            if low.startswith("altitude"):
                alt, t_alt = vals, t
            elif low.startswith("velocity"):
                vel, t_vel, vel_unit = vals, t, (unit.group(1).lower() if unit else "ft/s")
            elif "accel" in low and "time" not in low:
                accel, t_acc = vals, t
        # A group is named after its first channel ('altitude_ft_agl', 'axial_accel_gs').
        raw_groups.append(memory_group(_slug(header[members[0]]) if members else f"time_{ti}", t, columns, units,
                                       texts))
    if alt is None:
        raise DataFileError(path, "no 'Altitude (Ft-AGL)' channel", 1)
    acc_on_alt = None
    if accel is not None:
        acc_on_alt = np.interp(t_alt, t_acc, accel, left=np.nan, right=np.nan) * G0  # none outside its span
    vel_on_alt = None
    if vel is not None:  # a velocity channel chosen at export (ft/s unless it says m/s)
        vel_on_alt = np.interp(t_alt, t_vel, vel) * (1.0 if vel_unit.startswith("m") else FT)
    md = {"device": "Featherweight Raven", "format": "raven-fip", "original_units": "s, ft AGL, g",
          "channels": ", ".join(c for g in raw_groups for c in g.columns)}
    return RawLog(str(path), md["format"], t_alt, alt * FT, True, vertical_velocity=vel_on_alt,
                  acceleration=acc_on_alt, raw_groups=raw_groups, metadata=md,
                  liftoff_accel=None if accel is None else (t_acc, accel * G0), acceleration_kind="specific_force",
                  warnings=damage.finish())
