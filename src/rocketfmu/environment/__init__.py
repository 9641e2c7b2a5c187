"""The launch-day environment: atmosphere models and weather readers.

One interface, several models; each gives temperature, pressure, density, speed of sound and
wind (east, north) against geometric altitude above mean sea level:

- ``standard``: US 1976 (core.atmosphere), the default;
- :func:`adjusted_standard`: US 1976 matched to a measured ground temperature and pressure;
- :func:`~.era5.read_era5`: ECMWF ERA5 reanalysis on pressure levels (netCDF, both layouts);
- :func:`~.sounding.read_wyoming`: a University of Wyoming TEXT:LIST sounding;
- :func:`~.sounding.read_profile_csv`: a CSV profile with units in its header.

All of them become a :class:`~.profile.Profile` and then, once per flight, the core's
:class:`~rocketfmu.core.atmosphere.AtmosphereTable` (:func:`~.profile.table_of`).  Everything
here but the ERA5 reader is standard-library Python, so the FMU reads soundings and CSV
profiles on hosts without numpy.
"""

from __future__ import annotations

from datetime import datetime, timezone
from pathlib import Path

from ..core.atmosphere import AtmosphereTable, standard_atmosphere
from ..core.errors import ConfigError, DataFileError
from .profile import Profile, adjusted_standard, geometric_altitude, standard_profile, table_of
from .sounding import is_wyoming, read_profile_csv, read_wyoming, write_profile_csv

__all__ = ["AtmosphereTable", "Profile", "adjusted_standard", "geometric_altitude", "standard_profile", "table_of",
           "read_wyoming", "read_profile_csv", "write_profile_csv", "load_profile", "atmosphere_kind",
           "parse_time", "standard_atmosphere", "format_time"]


def parse_time(text: str, what: str = "launch time") -> datetime:
    """An ISO 8601 UTC time ('2020-02-23T16:00Z', '2020-02-23 16:00:00+00:00', '2020-02-23T16:00')
    as an aware datetime; a time without zone is UTC."""
    if isinstance(text, datetime):
        t = text
    else:
        s = str(text).strip()
        if s.endswith(("Z", "z")):
            s = s[:-1] + "+00:00"
        try:
            t = datetime.fromisoformat(s)
        except ValueError:
            raise ConfigError(f"{what} {text!r} is not an ISO 8601 time such as 2020-02-23T16:00Z") from None
    if t.tzinfo is None:
        t = t.replace(tzinfo=timezone.utc)
    return t.astimezone(timezone.utc)


def format_time(t: datetime) -> str:
    return t.astimezone(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def atmosphere_kind(path: str | Path) -> str:
    """'era5', 'wyoming' or 'csv', from the file's content (not its name)."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"atmosphere file {str(path)!r} not found")
    with open(path, "rb") as fh:
        head = fh.read(8)
    if head[:3] == b"CDF" or head[:4] == b"\x89HDF":
        return "era5"
    text = path.read_bytes()[:20000].decode("utf-8-sig", errors="replace")
    if is_wyoming(text):
        return "wyoming"
    if "\x00" in text:
        raise DataFileError(path, "a binary file that is not netCDF: an atmosphere is ERA5 netCDF, a University of "
                                  "Wyoming TEXT:LIST sounding or a CSV profile")
    return "csv"


def load_profile(path: str | Path, *, latitude_deg: float | None = None, longitude_deg: float | None = None,
                 time: datetime | None = None) -> Profile:
    """The profile of an atmosphere file of any supported kind (found by content).

    ERA5 needs the site (latitude, longitude) and, when the file has several times, the time.
    """
    kind = atmosphere_kind(path)
    if kind == "era5":
        if latitude_deg is None or longitude_deg is None:
            raise ConfigError(f"{path} is ERA5 reanalysis on a latitude/longitude grid: give the launch site "
                              f"([launch] latitude_deg and longitude_deg, or --latitude/--longitude)")
        from .era5 import read_era5

        return read_era5(path, latitude_deg, longitude_deg, time)
    if kind == "wyoming":
        return read_wyoming(path, latitude_deg)
    return read_profile_csv(path, latitude_deg)
