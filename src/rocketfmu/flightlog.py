"""Recorded flights: the FlightLog record, and turning a device's raw columns into one.

Readers (rocketfmu.logreaders) produce a RawLog: the file's columns in their own units, the
device's own events and metadata.  :func:`finalize` converts to SI, finds liftoff (t = 0),
zeroes ground level, derives vertical velocity where the device did not record it (Savitzky-
Golay, marked as derived) and detects burnout, apogee, deployments and landing where the
device did not record them.  Nothing is dropped: every source column stays as a channel.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .core.errors import DataFileError

FT = 0.3048
G0 = 9.80665


@dataclass(frozen=True)
class Channel:
    """One source column on its own time base: t in s from liftoff, values in the file's unit."""

    name: str
    unit: str
    t: np.ndarray
    values: np.ndarray


@dataclass(frozen=True)
class LogEvent:
    """An event at time_s (s from liftoff); source 'device' (recorded) or 'detected' (by rocketfmu)."""

    time_s: float
    name: str
    source: str = "device"


@dataclass(frozen=True)
class FlightLog:
    """A recorded (or, with is_prediction, a predicted) flight, SI units, t = 0 at liftoff.

    t: s; altitude: m above ground; vertical_velocity: m/s (velocity_derived says whether the
    device recorded it or it was differentiated here); acceleration: m/s^2 along the rocket
    where recorded (None otherwise); pressure: Pa; temperature: K; latitude/longitude: deg;
    gps_altitude: m MSL.  channels: every source column (own time base, own unit);
    text_channels: non-numeric columns.  metadata: device, format, serial, firmware, sample
    rates (Hz), original units, site elevation (m), date, liftoff time in device time (s).
    """

    t: np.ndarray
    altitude: np.ndarray
    vertical_velocity: np.ndarray
    velocity_derived: bool
    acceleration: np.ndarray | None = None
    pressure: np.ndarray | None = None
    temperature: np.ndarray | None = None
    latitude: np.ndarray | None = None
    longitude: np.ndarray | None = None
    gps_altitude: np.ndarray | None = None
    events: tuple[LogEvent, ...] = ()
    channels: tuple[Channel, ...] = ()
    text_channels: dict = field(default_factory=dict)
    metadata: dict = field(default_factory=dict)
    source_name: str = ""
    source_bytes: bytes = b""
    is_prediction: bool = False

    @property
    def apogee_m(self) -> float:
        return float(np.nanmax(self.altitude))

    @property
    def apogee_time_s(self) -> float:
        return float(self.t[int(np.nanargmax(self.altitude))])

    def event(self, name: str) -> LogEvent | None:
        return next((e for e in self.events if e.name == name), None)


@dataclass
class RawLog:
    """What a reader found, before alignment: device time (s), SI main series (None = absent).

    altitude_agl: True if altitude is above ground already (else MSL: ground is subtracted).
    """

    path: str
    fmt: str
    t: np.ndarray
    altitude: np.ndarray
    altitude_agl: bool = True
    vertical_velocity: np.ndarray | None = None
    acceleration: np.ndarray | None = None
    pressure: np.ndarray | None = None
    temperature: np.ndarray | None = None
    latitude: np.ndarray | None = None
    longitude: np.ndarray | None = None
    gps_altitude: np.ndarray | None = None
    channels: list = field(default_factory=list)  # Channel with device time
    text_channels: dict = field(default_factory=dict)
    events: list = field(default_factory=list)  # LogEvent with device time
    metadata: dict = field(default_factory=dict)
    liftoff_time: float | None = None  # device time of liftoff, when the device says
    zero_ground: bool = True  # False: the device's altitude is AGL with its own pad calibration
    liftoff_accel: tuple | None = None  # (t, m/s^2) at the accelerometer's own rate, for liftoff
    is_prediction: bool = False
    source_bytes: bytes = b""


def _first_sustained(mask: np.ndarray, n: int) -> int | None:
    """Index of the first run of n True values in mask."""
    if len(mask) < n:
        return None
    run = np.convolve(mask.astype(int), np.ones(n, dtype=int), mode="valid")
    idx = np.flatnonzero(run == n)
    return int(idx[0]) if len(idx) else None


def detect_liftoff(t: np.ndarray, altitude: np.ndarray, acceleration: np.ndarray | None = None,
                   accel_t: np.ndarray | None = None) -> float:
    """Device time of liftoff (s).

    With acceleration (on its own time base accel_t when given): the start of the first
    sustained (0.1 s) run 2 g above the pad reading (an axial accelerometer at rest reads 1 g,
    a gravity-compensated one 0), walked back to where it rose 0.5 g above the pad reading.  Otherwise from altitude: the first sustained run 10 m
    above the pad level (median of the first second), walked back to the last sample within
    the pad's noise (3 sigma, at least 1 m).
    """
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 0.05
    n = max(2, int(round(0.1 / dt)))
    if acceleration is not None:
        ta = t if accel_t is None else np.asarray(accel_t, dtype=float)
        a = np.nan_to_num(np.asarray(acceleration, dtype=float), nan=0.0)
        na = max(2, int(round(0.1 / (float(np.median(np.diff(ta))) if len(ta) > 1 else dt))))
        if len(a) > na:
            pad_a = float(np.median(a[: max(3, min(len(a) // 20, int(round(0.2 / (ta[1] - ta[0] or dt)))))]))
            i = _first_sustained(a > pad_a + 2 * G0, na)
            if i is not None:
                j = i
                while j > 0 and a[j - 1] > pad_a + 0.5 * G0:
                    j -= 1
                return float(ta[j])
    a0 = altitude[np.isfinite(altitude)][0] if np.isfinite(altitude).any() else 0.0
    pad = altitude[(t <= t[0] + 1.0) & (np.abs(altitude - a0) < 1.0)]  # the first second, before any climb
    pad = pad[np.isfinite(pad)]
    level = float(np.median(pad)) if len(pad) else 0.0
    # Robust spread (MAD): the first second may already hold the start of the climb.
    mad = float(np.median(np.abs(pad - level))) if len(pad) > 2 else 0.0
    noise = max(0.5, 3.0 * 1.4826 * mad)
    i = _first_sustained(np.nan_to_num(altitude - level, nan=0.0) > max(10.0, 2 * noise), n)
    if i is None:
        raise ValueError("no liftoff found: the altitude never rises 10 m above the pad")
    j = i
    while j > 0 and altitude[j - 1] - level > noise:
        j -= 1
    return float(t[j - 1] if j > 0 else t[0])


def savgol_velocity(t: np.ndarray, altitude: np.ndarray, window_s: float = 0.5) -> np.ndarray:
    """Vertical velocity (m/s) by Savitzky-Golay differentiation (quadratic, window_s wide) on
    a uniform resampling of the altitude, then back on the samples' times.

    Isolated glitches (a barometer dropout, an ejection-charge pressure spike) would become huge
    velocities, so samples more than 5 robust sigmas (and 3 m) from a 7-sample running median are
    replaced by that median first (a Hampel filter); the recorded altitude itself is kept as is."""
    from scipy.ndimage import median_filter
    from scipy.signal import savgol_filter

    ok = np.isfinite(altitude)
    tt, aa = t[ok], altitude[ok]
    if len(tt) < 5:
        return np.gradient(altitude, t)
    dt = float(np.median(np.diff(tt)))
    grid = np.arange(tt[0], tt[-1] + 0.5 * dt, dt)
    ag = np.interp(grid, tt, aa)
    med = median_filter(ag, size=7, mode="nearest")
    resid = ag - med
    sigma = 1.4826 * float(np.median(np.abs(resid)))
    bad = np.abs(resid) > max(5.0 * sigma, 3.0)
    ag = np.where(bad, med, ag)
    win = max(5, int(round(window_s / dt)) | 1)
    win = min(win, len(grid) - (1 - len(grid) % 2))
    if win < 5:
        return np.gradient(altitude, t)
    v = savgol_filter(ag, win, 2, deriv=1, delta=dt)
    return np.interp(t, grid, v)


def detect_events(t, altitude, velocity, acceleration=None) -> list[LogEvent]:
    """Burnout, apogee, deployments and landing from the series (times in the series' base)."""
    out = []
    i_apo = int(np.nanargmax(altitude))
    out.append(LogEvent(float(t[i_apo]), "apogee", "detected"))
    asc = slice(0, i_apo + 1)
    v_asc = np.nan_to_num(velocity[asc], nan=-np.inf)
    if len(v_asc):
        out.append(LogEvent(float(t[int(np.argmax(v_asc))]), "burnout", "detected"))
    # Deployments: a parachute shows as a step drop of the descent speed.  The drogue is the
    # first settling after apogee; the main a later sharp deceleration.
    desc_t, desc_v, desc_h = t[i_apo:], velocity[i_apo:], altitude[i_apo:]
    if len(desc_t) > 10:
        speed = -np.nan_to_num(desc_v)
        keep = np.concatenate([[True], np.diff(desc_t) > 0])  # repeated stamps (exports write events twice)
        desc_t, speed, desc_h = desc_t[keep], speed[keep], desc_h[keep]
        dv = np.gradient(speed, desc_t)
        late = desc_t > desc_t[0] + 2.0
        if late.any():
            k = int(np.argmin(np.where(late, dv, np.inf)))
            if dv[k] < -5.0 and desc_h[k] > 5.0:
                out.append(LogEvent(float(desc_t[k]), "main", "detected"))
    # Landing: first time after apogee the rocket is within 3 m of the ground and stays there.
    low = np.nan_to_num(altitude[i_apo:], nan=np.inf) < 3.0
    n = max(2, int(round(0.5 / max(1e-3, float(np.median(np.diff(t)))))))
    k = _first_sustained(low, n)
    if k is not None:
        out.append(LogEvent(float(t[i_apo + k]), "landing", "detected"))
    return sorted(out, key=lambda e: e.time_s)


def finalize(raw: RawLog) -> FlightLog:
    """Align at liftoff, zero the ground, convert, derive and detect (see the module docstring)."""
    t = np.asarray(raw.t, dtype=float)
    if len(t) < 3:
        raise DataFileError(raw.path, f"only {len(t)} samples: not a flight")
    if np.any(np.diff(t) < 0):
        i = int(np.flatnonzero(np.diff(t) < 0)[0])
        raise DataFileError(raw.path, f"time runs backwards at sample {i + 2} ({t[i]} s then {t[i + 1]} s)",
                            column="time")
    alt = np.asarray(raw.altitude, dtype=float)
    try:
        if raw.liftoff_time is not None:
            t0 = raw.liftoff_time
        elif raw.liftoff_accel is not None:
            t0 = detect_liftoff(t, alt, raw.liftoff_accel[1], raw.liftoff_accel[0])
        else:
            t0 = detect_liftoff(t, alt, raw.acceleration)
    except ValueError as exc:
        raise DataFileError(raw.path, str(exc)) from None
    pre = (t < t0) & np.isfinite(alt)
    # Ground level: the pad's reading before liftoff; a log that starts at liftoff keeps its
    # own zero when it is above ground already, else (MSL) its first sample is the pad.
    if not raw.zero_ground:
        ground = 0.0
    elif pre.any():
        ground = float(np.median(alt[pre][-50:]))
    else:
        ground = 0.0 if raw.altitude_agl else float(alt[np.isfinite(alt)][0])
    # MSL altitude: ground is the pad's elevation; AGL altitude: it removes the pad offset.
    alt_agl = alt - ground
    ts = t - t0
    derived = raw.vertical_velocity is None
    vel = savgol_velocity(ts, alt_agl) if derived else np.asarray(raw.vertical_velocity, dtype=float)
    device_events = [LogEvent(e.time_s - t0, e.name, e.source) for e in raw.events]
    names = {e.name for e in device_events}
    detected = [e for e in detect_events(ts, alt_agl, vel, raw.acceleration) if e.name not in names]
    if "liftoff" not in names:
        detected.append(LogEvent(0.0, "liftoff", "detected" if raw.liftoff_time is None else "device"))
    events = tuple(sorted(device_events + detected, key=lambda e: e.time_s))
    md = dict(raw.metadata)
    md.setdefault("format", raw.fmt)
    md["liftoff_device_time_s"] = float(t0)
    if "date" in md and "date_device_time_s" in md:
        # the log's date as the epoch time (ns) of liftoff, the MCAP log times' zero
        from datetime import datetime
        epoch = datetime.fromisoformat(md["date"].replace("Z", "+00:00")).timestamp()
        md["epoch_offset_ns"] = int(round((epoch - (md["date_device_time_s"] - t0)) * 1e9))
    md["ground_level_m"] = ground
    if len(t) > 1:
        md.setdefault("sample_rate_hz", round(1.0 / float(np.median(np.diff(t))), 3))
    channels = tuple(Channel(c.name, c.unit, np.asarray(c.t, dtype=float) - t0, np.asarray(c.values))
                     for c in raw.channels)
    return FlightLog(t=ts, altitude=alt_agl, vertical_velocity=vel, velocity_derived=derived,
                     acceleration=raw.acceleration, pressure=raw.pressure, temperature=raw.temperature,
                     latitude=raw.latitude, longitude=raw.longitude, gps_altitude=raw.gps_altitude,
                     events=events, channels=channels, text_channels=dict(raw.text_channels), metadata=md,
                     source_name=raw.path.rsplit("/", 1)[-1], source_bytes=raw.source_bytes,
                     is_prediction=raw.is_prediction)
