"""Predicted against recorded: the two sides as Tracks, aligned at liftoff, and the metrics.

A side is an MCAP file of ours (recorded or simulated), a rocket file or preset to simulate on
the spot (with its parachutes when it has recovery settings), or a raw log.  Metrics compare
the prediction interpolated onto the recorded time base over the ascent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError, DataFileError, RocketfmuError


@dataclass(frozen=True)
class Track:
    """One flight on a time axis from liftoff (s), SI: altitude m AGL, vertical velocity m/s,
    acceleration m/s^2 and range m where known (None otherwise)."""

    label: str
    kind: str  # "predicted" or "recorded"
    t: np.ndarray
    altitude: np.ndarray
    vertical_velocity: np.ndarray
    acceleration: np.ndarray | None = None
    x: np.ndarray | None = None
    events: tuple = ()  # (time_s, name)
    landing_time_s: float | None = None
    landing_distance_m: float | None = None
    #: Predictions: axial specific force (what an accelerometer reads, +g0 at rest), m/s^2.
    specific_force: np.ndarray | None = None
    #: What ``acceleration`` is: 'specific_force' (an accelerometer, +1 g at rest),
    #: 'gravity_removed' (1 g subtracted, 0 at rest, as AltosUI) or 'kinematic' (|d2r/dt2|).
    acceleration_kind: str | None = None
    #: Where it flew, per sample (None where unknown): east and north of the pad (m), and
    #: latitude/longitude (deg, WGS84); a log's from its GPS (NaN between and outside fixes),
    #: a prediction's from its 3-D state and its launch site.
    east: np.ndarray | None = None
    north: np.ndarray | None = None
    latitude: np.ndarray | None = None
    longitude: np.ndarray | None = None
    #: The pad: (latitude deg, longitude deg, elevation m MSL), or None when unknown.
    site: tuple | None = None
    #: Liftoff as UTC nanoseconds since 1970 (None where unknown), and the flight's id from the
    #: device (a flight number; None if it gives none): two altimeters of one flight share them.
    utc_liftoff_ns: int | None = None
    flight_id: str | None = None
    #: False for a log that ends before apogee (telemetry's FlightLog.shows_apogee): its highest
    #: sample is no apogee, and nothing is compared with it.
    shows_apogee: bool = True
    #: A prediction with air brakes: the deployment level in force at each sample (0 closed .. 1
    #: open); None without brakes (logs carry none).
    airbrake_level: np.ndarray | None = None

    def shifted(self, dt_s: float) -> "Track":
        """The same track dt_s seconds later: a time offset (s) fitted by calibrate, applied."""
        from dataclasses import replace

        if not dt_s:
            return self
        return replace(self, t=self.t + dt_s, events=tuple((t + dt_s, n) for t, n in self.events),
                       landing_time_s=None if self.landing_time_s is None else self.landing_time_s + dt_s)

    @property
    def apogee_index(self) -> int:
        return int(np.nanargmax(self.altitude))

    @property
    def apogee_m(self) -> float:
        return float(self.altitude[self.apogee_index])

    @property
    def apogee_time_s(self) -> float:
        return float(self.t[self.apogee_index])

    def landing_point(self) -> tuple[float, float] | None:
        """(east, north) of the landing point, m from this track's pad; None where unknown.

        A prediction's at its landing time; a log's from its GPS: the last fix from the landing
        on (the rocket lies where the receiver last saw it), else the last fix of the descent
        when the receiver lost the rocket before it landed.  None without a landing or GPS."""
        if self.landing_time_s is None or self.east is None or self.north is None:
            return None
        e, n = np.asarray(self.east, float), np.asarray(self.north, float)
        ok = np.isfinite(e) & np.isfinite(n)
        if self.kind == "predicted":
            k = np.flatnonzero(ok & (self.t <= self.landing_time_s + 1e-9))
        else:
            k = np.flatnonzero(ok & (self.t >= self.landing_time_s))
            if not len(k):
                k = np.flatnonzero(ok & (self.t >= self.apogee_time_s))
        if not len(k):
            return None
        return float(e[k[-1]]), float(n[k[-1]])


def track_from_log(log, label: str | None = None, kind: str | None = None) -> Track:
    land = log.event("landing")
    t = np.asarray(log.t, float)
    geo = gps_geometry(t, log.latitude, log.longitude, log.gps_altitude, log.metadata)
    flight = str(log.metadata.get("flight", "") or "").strip() or None
    serial = str(log.metadata.get("serial", "") or "").strip()
    return Track(label or log.source_name or "recorded", kind or ("predicted" if log.is_prediction else "recorded"),
                 t, np.asarray(log.altitude, float), np.asarray(log.vertical_velocity, float),
                 None if log.acceleration is None else np.asarray(log.acceleration, float), None,
                 tuple((e.time_s, e.name) for e in log.events), land.time_s if land else None, None,
                 acceleration_kind=log.acceleration_kind, utc_liftoff_ns=log.utc_liftoff_ns,
                 flight_id=f"{serial}/{flight}" if flight and serial else flight,
                 shows_apogee=bool(getattr(log, "shows_apogee", True)), **geo)


#: A GPS fix is used when it is finite, not (0, 0) (a receiver without a fix) and on the globe.
def _good_fix(lat, lon):
    return np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90) & (np.abs(lon) <= 360) & ((lat != 0) | (lon != 0))


def gps_geometry(t, latitude, longitude, gps_altitude=None, metadata=None) -> dict:
    """east/north (m from the pad), latitude/longitude (deg) per sample and the site of a GPS log.

    The pad is the site in the metadata (site_latitude/site_longitude) or else the first good
    fix before liftoff (t < 0), else the first good fix.  Between fixes positions are
    interpolated in time; before the first and after the last they are NaN.  The conversion to
    local east/north is pymap3d's (WGS84).  Empty when the log has fewer than two good fixes.
    """
    if latitude is None or longitude is None:
        return {}
    lat, lon = np.asarray(latitude, float), np.asarray(longitude, float)
    ok = _good_fix(lat, lon)
    # A log repeats its last fix on every row until the next one: one fix is its first row (the
    # repeats would turn the path into a staircase).
    idx = np.flatnonzero(ok)
    if len(idx) > 1:
        same = (lat[idx[1:]] == lat[idx[:-1]]) & (lon[idx[1:]] == lon[idx[:-1]])
        ok[idx[1:][same]] = False
    if ok.sum() < 2:
        return {}
    md = metadata or {}
    alt = np.asarray(gps_altitude, float) if gps_altitude is not None else np.zeros_like(lat)
    try:
        site = (float(md["site_latitude"]), float(md["site_longitude"]), float(md.get("site_elevation_m", 0.0)))
    except (KeyError, TypeError, ValueError):
        before = np.flatnonzero(ok & (t < 0))
        i0 = int(before[0]) if len(before) else int(np.flatnonzero(ok)[0])
        elev = float(alt[i0]) if np.isfinite(alt[i0]) else 0.0
        site = (float(lat[i0]), float(lon[i0]), elev)
    from ..environment.geodesy import Site, to_enu

    pad = Site(*site)
    e, n, _ = to_enu(pad, lat[ok], lon[ok], np.where(np.isfinite(alt[ok]), alt[ok], pad.elevation_m))
    tf = t[ok]
    inside = (t >= tf[0]) & (t <= tf[-1])

    def on_t(v):
        out = np.full_like(t, np.nan)
        out[inside] = np.interp(t[inside], tf, v)
        return out
    return {"east": on_t(np.asarray(e, float)), "north": on_t(np.asarray(n, float)), "latitude": on_t(lat[ok]),
            "longitude": on_t(lon[ok]), "site": site}


def _predicted_geometry(east, north, site) -> dict:
    """latitude/longitude of a prediction's east/north about its site (None without a site)."""
    if site is None:
        return {"east": east, "north": north}
    from ..environment.geodesy import Site, to_geodetic

    lat, lon, _ = to_geodetic(Site(*site), np.asarray(east, float), np.asarray(north, float))
    return {"east": east, "north": north, "latitude": np.asarray(lat, float), "longitude": np.asarray(lon, float),
            "site": tuple(site)}


def track_from_simulation(result, label: str | None = None, site: tuple | None = None,
                          launch_time_utc_ns: int | None = None) -> Track:
    """A SimulationResult: time from ignition; shifted so that t = 0 is liftoff, like logs.

    site: the pad (latitude deg, longitude deg, elevation m), for latitude/longitude;
    launch_time_utc_ns: ignition as UTC ns since 1970, for a wall-clock timeline."""
    lift = result.event("liftoff")
    t0 = lift.time_s if lift is not None else 0.0
    land = result.event("landing")
    utc = None if launch_time_utc_ns is None else launch_time_utc_ns + int(round(t0 * 1e9))
    return Track(label or result.name or "simulation", "predicted", result.t - t0, result.altitude, result.vy,
                 result.acceleration, result.x, tuple((e.time_s - t0, e.kind.value) for e in result.events),
                 land.time_s - t0 if land else None, land.x_m if land else None,
                 specific_force=result.specific_force, acceleration_kind="kinematic", utc_liftoff_ns=utc,
                 airbrake_level=result.airbrake_level if result.model.airbrakes is not None else None,
                 **_predicted_geometry(result.east, result.north, site))


def site_of(cfg) -> tuple | None:
    """(latitude, longitude, elevation) of a rocket configuration's launch site, or None."""
    if cfg.latitude_deg is None or cfg.longitude_deg is None:
        return None
    return (cfg.latitude_deg, cfg.longitude_deg, cfg.site_elevation_m)


def launch_utc_ns(cfg) -> int | None:
    """A configuration's [launch] time as UTC ns since 1970, or None."""
    if not cfg.launch_time:
        return None
    from ..environment import parse_time

    return int(round(parse_time(cfg.launch_time).timestamp() * 1e9))


def track_of_config(cfg, settings=None, label: str | None = None) -> Track:
    """The predicted Track of a rocket configuration, with its site and launch time."""
    return track_from_simulation(simulate_config(cfg, settings), label=label or cfg.name, site=site_of(cfg),
                                 launch_time_utc_ns=launch_utc_ns(cfg))


def track_from_sim_series(series: dict, events: list, label: str, metadata: dict | None = None) -> Track:
    """A simulated run read from MCAP; the site and launch time from its metadata (the rocket's)."""
    lift = next((e["t_s"] for e in events if e["name"] == "liftoff"), 0.0)
    rocket = (metadata or {}).get("rocket") if isinstance((metadata or {}).get("rocket"), dict) else {}
    site = None
    if rocket.get("latitude_deg") is not None and rocket.get("longitude_deg") is not None:
        site = (float(rocket["latitude_deg"]), float(rocket["longitude_deg"]), float(rocket.get("site_elevation_m") or 0))
    utc = None
    if rocket.get("launch_time"):
        from ..environment import parse_time

        utc = int(round(parse_time(rocket["launch_time"]).timestamp() * 1e9 + lift * 1e9))
    east, north = series.get("east_m"), series.get("north_m")
    geo = _predicted_geometry(east, north, site) if east is not None else {}
    land = next((e for e in events if e["name"] == "landing"), None)
    acc = series.get("acceleration_m_s2")
    sf = series.get("specific_force_m_s2")
    if sf is not None and (np.all(np.isnan(sf)) or not np.any(sf)):
        sf = None  # a file written before the field existed reads zeros
    return Track(label, "predicted", series["t_s"] - lift, series["altitude_m"], series["vy_m_s"],
                 None if acc is None or np.all(np.isnan(acc)) else acc, series["x_m"],
                 tuple((e["t_s"] - lift, e["name"]) for e in events),
                 land["t_s"] - lift if land else None, land["x_m"] if land and not math.isnan(land["x_m"]) else None,
                 specific_force=sf, acceleration_kind="kinematic", utc_liftoff_ns=utc, **geo)


def load_side(spec: str, role: str, settings=None, time_offset_s: float | None = None, fmt: str | None = None,
              mapping: str | None = None, environment: dict | None = None) -> Track:
    """A Track from an MCAP file, a rocket TOML or preset name (predicted side), or a raw log.

    environment: RocketConfig changes (the launch site and weather) for a simulated side.
    time_offset_s: shift a predicted side by this many seconds (recorded minus predicted time,
    as calibrate fits it); None = a calibrated rocket file's own [calibration] time_offset_s, else 0.
    fmt, mapping: how to read a log side (see rocketfmu.telemetry.read_log).
    """
    track, own_offset = _load_side(spec, role, settings, fmt, mapping, environment)
    if role != "predicted":
        return track
    return track.shifted(time_offset_s if time_offset_s is not None else own_offset)


def _load_side(spec: str, role: str, settings, fmt=None, mapping=None, environment=None) -> tuple[Track, float]:
    """(track, the time offset its rocket file carries, s)."""
    from ..rocket import preset_names

    path = Path(spec)
    if path.suffix == ".mcap":
        from ..telemetry import read_mcap

        c = read_mcap(path)
        if c.flight is not None:
            return track_from_log(c.flight, label=path.stem), 0.0
        if c.sim is not None:
            return track_from_sim_series(c.sim["series"], c.sim["events"], label=path.stem, metadata=c.metadata), 0.0
        raise DataFileError(path, "holds neither /flight/state nor /sim/state")
    cfg = config_of_side(spec) if role == "predicted" else None
    if cfg is not None:
        if environment:
            cfg = cfg.with_environment(**environment)
        return track_of_config(cfg, settings), cfg.time_offset_s or 0.0
    if path.is_file():
        from ..telemetry import read_log

        log = read_log(path, fmt=fmt, mapping=mapping)
        return track_from_log(log, label=path.stem, kind="predicted" if role == "predicted" else None), 0.0
    if role == "predicted":
        raise ConfigError(f"predicted side {spec!r} is not an .mcap file, a rocket .toml, a preset "
                          f"({', '.join(preset_names())}) or a log file")
    raise ConfigError(f"recorded side {spec!r} is not an .mcap file or a log file")


def config_of_side(spec: str):
    """The RocketConfig a predicted side flies (a rocket .toml or a preset name), or None for an
    MCAP file or a log (which fly nothing: launch and environment options cannot apply)."""
    from ..rocket import load_preset, load_rocket

    path = Path(spec)
    if path.suffix == ".mcap":
        return None
    if path.suffix == ".toml":
        return load_rocket(path)
    if not path.exists() and _is_preset(spec):
        return load_preset(spec)
    return None


def _is_preset(name: str) -> bool:
    from ..rocket import find_preset
    try:
        find_preset(name)
        return True
    except ConfigError:
        return False


G0_M_S2 = 9.80665


def recorded_acceleration_kind(rec: Track) -> str:
    """What a log's acceleration channel measures, from its samples at rest before liftoff:
    a median near +g0 is an accelerometer's specific force, near 0 one with 1 g subtracted
    (AltosUI).  Without pad samples: the track's declared kind, else 'specific_force' (a raw
    accelerometer, as the Raven and ARTS2 exports)."""
    if rec.acceleration is not None:
        pad = (rec.t >= -2.0) & (rec.t <= -0.1) & np.isfinite(rec.acceleration)
        if pad.sum() >= 3:
            med = float(np.median(rec.acceleration[pad]))
            if abs(med - G0_M_S2) < 3.0:
                return "specific_force"
            if abs(med) < 3.0:
                return "gravity_removed"
    return rec.acceleration_kind or "specific_force"


def like_recorded(pred: Track, rec: Track) -> Track:
    """The prediction with the acceleration an accelerometer like the log's would have read:
    its axial specific force, less g0 where the log subtracts 1 g.  Unchanged without a log
    acceleration or a predicted specific force."""
    from dataclasses import replace

    if pred.kind != "predicted" or pred.specific_force is None or rec.acceleration is None:
        return pred
    kind = recorded_acceleration_kind(rec)
    acc = pred.specific_force if kind == "specific_force" else pred.specific_force - G0_M_S2
    return replace(pred, acceleration=acc, acceleration_kind=kind)


def simulate_config(cfg, settings=None):
    """The whole flight of a rocket file: with its parachutes where it has [recovery]."""
    from ..flight.recovery import RecoverySettings
    from ..rocket import build_model
    from ..flight.simulate import settings_for, simulate

    settings = settings or settings_for(cfg)
    from ..flight.airbrakes import airbrake_settings

    rec = RecoverySettings(**cfg.recovery.__dict__) if cfg.recovery is not None else None
    return simulate(build_model(cfg), settings, name=cfg.name, recovery=rec, airbrakes=airbrake_settings(cfg))


@dataclass(frozen=True)
class Metrics:
    """How far a prediction is from a recorded flight (prediction minus recording)."""

    apogee_error_m: float
    apogee_error_pct: float
    apogee_time_error_s: float
    max_speed_error_pct: float
    altitude_rmse_m: float
    altitude_max_abs_error_m: float
    landing_time_error_s: float | None
    #: Distance between the predicted and the recorded landing points (m, >= 0), each taken
    #: from its own pad: the prediction's east/north at landing against the log's GPS landing
    #: point.  None without a GPS track or a predicted landing.
    landing_distance_error_m: float | None
    predicted_apogee_m: float
    recorded_apogee_m: float
    ascent_samples: int
    #: The miss's components, prediction minus recording (m, + east / + north).
    landing_east_error_m: float | None = None
    landing_north_error_m: float | None = None

    def as_dict(self) -> dict:
        return dict(self.__dict__)


def require_apogee(rec: Track) -> None:
    """A log that ends before apogee has no apogee to compare or fit with: one clear error."""
    if not rec.shows_apogee:
        ok = np.isfinite(rec.altitude)
        raise RocketfmuError(f"{rec.label}: the log ends before apogee ({float(rec.t[ok][-1]):.2f} s after liftoff, "
                             f"{float(rec.altitude[ok][-1]):.1f} m AGL and climbing): there is no recorded apogee to "
                             f"compare with")


def compare_tracks(pred: Track, rec: Track) -> Metrics:
    """Metrics of pred against rec; the ascent is the recorded liftoff-to-apogee span.

    Max speed is the peak vertical speed of the ascent on both sides (logs record vertical
    velocity only).
    """
    require_apogee(rec)
    i_apo = rec.apogee_index
    asc = (rec.t >= 0.0) & (rec.t <= rec.t[i_apo]) & np.isfinite(rec.altitude)
    if asc.sum() < 2:
        raise RocketfmuError("the recorded side has no ascent samples after liftoff")
    tt = rec.t[asc]
    inside = (tt >= pred.t[0]) & (tt <= pred.t[-1])
    p_alt = np.interp(tt[inside], pred.t, pred.altitude)
    err = p_alt - rec.altitude[asc][inside]
    pv = float(np.nanmax(pred.vertical_velocity[(pred.t >= 0) & (pred.t <= pred.apogee_time_s)]))
    rv = float(np.nanmax(rec.vertical_velocity[asc]))
    land_t = (pred.landing_time_s - rec.landing_time_s
              if pred.landing_time_s is not None and rec.landing_time_s is not None else None)
    p_land, r_land = pred.landing_point(), rec.landing_point()
    miss = None if p_land is None or r_land is None else (p_land[0] - r_land[0], p_land[1] - r_land[1])
    land_x = None if miss is None else math.hypot(*miss)
    return Metrics(
        apogee_error_m=pred.apogee_m - rec.apogee_m,
        apogee_error_pct=(pred.apogee_m - rec.apogee_m) / rec.apogee_m * 100.0,
        apogee_time_error_s=pred.apogee_time_s - rec.apogee_time_s,
        max_speed_error_pct=(pv - rv) / rv * 100.0,
        altitude_rmse_m=float(np.sqrt(np.mean(err ** 2))) if len(err) else math.nan,
        altitude_max_abs_error_m=float(np.max(np.abs(err))) if len(err) else math.nan,
        landing_time_error_s=land_t, landing_distance_error_m=land_x,
        predicted_apogee_m=pred.apogee_m, recorded_apogee_m=rec.apogee_m, ascent_samples=int(inside.sum()),
        landing_east_error_m=None if miss is None else miss[0], landing_north_error_m=None if miss is None else miss[1])
