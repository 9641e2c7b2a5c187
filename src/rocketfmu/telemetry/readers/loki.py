"""Loki Research ARTS2: the interpreted CSV '# MET Acc Vel iAlt pAlt' (s, g, ft/s, ft
integrated from the accelerometer, ft barometric), 50 Hz."""

from __future__ import annotations

import numpy as np

from ...core.errors import DataFileError
from ..record import FT, G0, RawLog, memory_group
from .common import Damage, Source, numbered, parse_rows


def detect(head):
    return bool(head) and head[0].lstrip("#").split()[:5] == ["MET", "Acc", "Vel", "iAlt", "pAlt"]


def read(path, src: Source) -> RawLog:
    lines = src.text.split("\n")
    names = lines[0].lstrip("#").split()
    if names[:5] != ["MET", "Acc", "Vel", "iAlt", "pAlt"]:
        raise DataFileError(path, "header is not '# MET Acc Vel iAlt pAlt'", 1)
    damage = Damage(path)
    cols = parse_rows(path, numbered(lines, 1), names, essential=("MET", "pAlt"), damage=damage)
    arr = {n: np.array(v, dtype=float) for n, v in cols.items()}
    met = arr["MET"]
    units = {"MET": "s", "Acc": "g", "Vel": "ft/s", "iAlt": "ft", "pAlt": "ft"}
    group = memory_group("arts2", met, {n: arr[n] for n in names[1:]}, units)
    md = {"device": "Loki ARTS2", "format": "arts2-csv", "original_units": "s, g, ft/s, ft"}
    return RawLog(str(path), md["format"], met, arr["pAlt"] * FT, True, vertical_velocity=arr["Vel"] * FT,
                  acceleration=arr["Acc"] * G0, raw_groups=[group], metadata=md, acceleration_kind=None,
                  warnings=damage.finish())
