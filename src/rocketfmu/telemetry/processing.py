"""From a reader's RawLog to a FlightLog: align at liftoff, reject spikes, keep the device's
ground, derive what is missing, detect what the device did not record.

Rules (each a documented choice, tested on real logs):
- Spikes: a sample more than SPIKE_SIGMAS local robust sigmas (and SPIKE_MIN_M) from the median
  of its 11 neighbours (a Hampel filter; the running median of a monotonic climb is the sample
  itself, so a real climb is never touched) is replaced by that median in ``altitude``; the
  raw groups keep the file's value.  Apogee, events and derived velocity use the clean series.
- Ground: a device that zeroes its own altitude on the pad (AltosUI height, PerfectFlite) is
  trusted; otherwise the pad is the median of the samples before liftoff.
- Liftoff: the device's (the first boost of an AltosUI log), else the first sustained 2 g rise
  of an accelerometer, else the first sustained 10 m climb walked back to the pad's noise.
- Velocity: the device's, unless it is missing for more than MISSING_FRACTION of the ascent;
  then it is derived from altitude (Savitzky-Golay) and marked derived.
- Events: the device's states and events first.  Detected ones only from a clear signature:
  apogee (the clean maximum), burnout (the peak climb rate), landing (the ground reached and
  kept) and, only for formats that record no deployments of their own, a 'deployment' where
  the descent rate falls to at most 2/3 from at least 8 m/s and stays there, well above the
  ground (which parachute it was the descent alone cannot tell); a ballistic flight gets none.
"""

from __future__ import annotations

import numpy as np

from ..core.errors import DataFileError
from .record import G0, FlightLog, LogEvent, RawLog

SPIKE_SIGMAS = 6.0
SPIKE_MIN_M = 30.0
SPIKE_WINDOW = 11
NOISE_WINDOW = 51
MAX_RATE_M_S = 1000.0
DEPLOYMENT_GAP_S = 10.0
MISSING_FRACTION = 0.2
#: Where a log knows no UTC: liftoff is put at this instant (2000-01-01T00:00:00Z, ns since
#: 1970) for every file, so that logs of one flight line up on one timeline.
FIXED_LIFTOFF_UTC_NS = 946_684_800 * 1_000_000_000


def _first_sustained(mask: np.ndarray, n: int) -> int | None:
    """Index of the first run of n True values in mask."""
    if len(mask) < n:
        return None
    run = np.convolve(mask.astype(int), np.ones(n, dtype=int), mode="valid")
    idx = np.flatnonzero(run == n)
    return int(idx[0]) if len(idx) else None


def despike(altitude: np.ndarray, t: np.ndarray | None = None,
            window: int = SPIKE_WINDOW) -> tuple[np.ndarray, np.ndarray]:
    """(altitude with spikes replaced by the running median, indices replaced).

    Hampel filter: a sample whose distance to the median of its ``window`` neighbours exceeds
    SPIKE_SIGMAS local robust sigmas (1.4826 x the median absolute residual over the
    surrounding NOISE_WINDOW samples) and at least SPIKE_MIN_M.  The local sigma keeps the
    filter off the noisy stretches (transonic baro errors, the pressure chaos of an ejection),
    where no single sample stands out; a window of 11 lets it remove up to 5 consecutive bad
    rows (AltosUI writes each baro sample twice).  The median pads with the end values (so a
    monotonic climb or descent is untouched up to the ends); the half-windows at either end
    are checked instead against the last good sample toward the inside: a jump faster than
    MAX_RATE_M_S (and above SPIKE_MIN_M) is a spike."""
    from scipy.ndimage import median_filter

    a = np.asarray(altitude, dtype=float)
    ok = np.isfinite(a)
    if ok.sum() < window:
        return a.copy(), np.array([], dtype=int)
    idx = np.flatnonzero(ok)
    v = a[ok]
    tv = np.asarray(t, dtype=float)[ok] if t is not None else np.arange(len(v), dtype=float) * 0.05
    med = median_filter(v, size=window, mode="nearest")
    resid = np.abs(v - med)
    local = 1.4826 * median_filter(resid, size=NOISE_WINDOW, mode="nearest")
    bad = resid > np.maximum(SPIKE_SIGMAS * local, SPIKE_MIN_M)
    h = window // 2
    n = len(v)
    for ends in (range(h - 1, -1, -1), range(n - h, n)):
        ref = None
        for k in ends:
            if ref is None:
                ref = k + 1 if k < h else k - 1
            jump = abs(v[k] - v[ref])
            if jump > max(SPIKE_MIN_M, MAX_RATE_M_S * abs(tv[k] - tv[ref])):
                bad[k] = True
                med[k] = v[ref]
            else:
                bad[k] = False
                ref = k
    out = a.copy()
    out[idx[bad]] = med[bad]
    return out, idx[bad]


def detect_liftoff(t: np.ndarray, altitude: np.ndarray, acceleration: np.ndarray | None = None,
                   accel_t: np.ndarray | None = None, pad_level: float | None = None) -> float:
    """Device time of liftoff (s).

    With acceleration (on its own time base accel_t when given): the start of the first
    sustained (0.1 s) run 2 g above the pad reading (an axial accelerometer at rest reads 1 g,
    a gravity-compensated one 0), walked back to where it rose 0.5 g above the pad reading.
    Otherwise from altitude: the first sustained run 10 m above the pad level (pad_level, the
    device's own zero, else the median of the first second), walked back to the last sample
    within the pad's noise (3 sigma, at least 0.5 m).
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
    if pad_level is None:
        a0 = altitude[np.isfinite(altitude)][0] if np.isfinite(altitude).any() else 0.0
        pad = altitude[(t <= t[0] + 1.0) & (np.abs(altitude - a0) < 1.0)]  # the first second, before any climb
    else:
        pad = altitude[(t <= t[0] + 1.0) & (np.abs(altitude - pad_level) < 1.0)]
    pad = pad[np.isfinite(pad)]
    level = pad_level if pad_level is not None else (float(np.median(pad)) if len(pad) else 0.0)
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
    a uniform resampling of the (despiked) altitude, then back on the samples' times."""
    from scipy.ndimage import median_filter
    from scipy.signal import savgol_filter

    ok = np.isfinite(altitude)
    tt, aa = t[ok], altitude[ok]
    if len(tt) < 5:
        return np.gradient(altitude, t)
    keep = np.concatenate([[True], np.diff(tt) > 0])  # repeated stamps
    tt, aa = tt[keep], aa[keep]
    dt = float(np.median(np.diff(tt)))
    grid = np.arange(tt[0], tt[-1] + 0.5 * dt, dt)
    ag = np.interp(grid, tt, aa)
    # Small glitches below the altitude filter's floor still make velocity blips once
    # differentiated: a stricter Hampel pass here (5 global sigmas, 3 m) for the velocity only.
    med = median_filter(ag, size=7, mode="mirror")
    resid = ag - med
    sigma = 1.4826 * float(np.median(np.abs(resid)))
    ag = np.where(np.abs(resid) > max(5.0 * sigma, 3.0), med, ag)
    win = max(5, int(round(window_s / dt)) | 1)
    win = min(win, len(grid) - (1 - len(grid) % 2))
    if win < 5:
        return np.interp(t, tt, np.gradient(aa, tt))
    v = savgol_filter(ag, win, 2, deriv=1, delta=dt)
    return np.interp(t, grid, v)


def _smooth_rate(t, speed, window_s):
    """Median descent speed over a trailing/leading window, per sample (for the main signature)."""
    out_before = np.full(len(t), np.nan)
    out_after = np.full(len(t), np.nan)
    lo = np.searchsorted(t, t - window_s)
    hi = np.searchsorted(t, t + window_s)
    for k in range(len(t)):
        b = speed[lo[k]:k]
        a = speed[k:hi[k]]
        if len(b) >= 3:
            out_before[k] = np.median(b)
        if len(a) >= 3:
            out_after[k] = np.median(a)
    return out_before, out_after


def detect_events(t, altitude, velocity, deployments: bool = True) -> list[LogEvent]:
    """Apogee, burnout, landing and (with deployments) parachute deployments from clean series
    (times in the series' base)."""
    out = []
    i_apo = int(np.nanargmax(altitude))
    out.append(LogEvent(float(t[i_apo]), "apogee", "detected"))
    v_asc = np.nan_to_num(velocity[: i_apo + 1], nan=-np.inf)
    if len(v_asc) and np.isfinite(v_asc).any():
        k = int(np.argmax(v_asc))
        if 0 < k < i_apo:
            out.append(LogEvent(float(t[k]), "burnout", "detected"))
    # Landing: the first time after apogee within 3 m of the ground, staying there 0.5 s.
    low = np.nan_to_num(altitude[i_apo:], nan=np.inf) < 3.0
    n = max(2, int(round(0.5 / max(1e-3, float(np.median(np.diff(t)))))))
    k = _first_sustained(low, n)
    i_land = i_apo + k if k is not None else len(t)
    if k is not None:
        out.append(LogEvent(float(t[i_land]), "landing", "detected"))
    # A deployment: the descent rate (3 s medians) drops to at most 2/3 of what it was, from at
    # least 8 m/s, at least 20 m above the ground and 3 s after apogee; drops less than
    # DEPLOYMENT_GAP_S apart are one deployment.
    if not deployments:
        return sorted(out, key=lambda e: e.time_s)
    sl = slice(i_apo, i_land)
    dt_, dh, dv = t[sl], altitude[sl], -np.asarray(velocity[sl], dtype=float)
    keep = np.isfinite(dv) & np.concatenate([[True], np.diff(dt_) > 0])
    dt_, dh, dv = dt_[keep], dh[keep], dv[keep]
    if len(dt_) > 20:
        before, after = _smooth_rate(dt_, dv, 3.0)
        ok = ((before >= 8.0) & (after <= before * 2.0 / 3.0) & (dh > 20.0) & (dt_ > dt_[0] + 3.0)
              & (dt_ < dt_[-1] - 2.0))
        hits = np.flatnonzero(ok)
        if len(hits):
            # hits closer than DEPLOYMENT_GAP_S in time belong to one deployment
            runs = np.split(hits, np.flatnonzero(np.diff(dt_[hits]) > DEPLOYMENT_GAP_S) + 1)
            for run in runs:  # the sharpest change within each run of hits
                k = run[int(np.argmax(before[run] - after[run]))]
                out.append(LogEvent(float(dt_[k]), "deployment", "detected"))
    return sorted(out, key=lambda e: e.time_s)


def _ascent_missing(t, velocity, t0, t_apo) -> float:
    asc = (t >= t0) & (t <= t_apo)
    if not asc.any():
        return 0.0
    return float(np.mean(~np.isfinite(velocity[asc])))


def finalize(raw: RawLog) -> FlightLog:
    """Align at liftoff, reject spikes, zero the ground, derive and detect (see the module docstring)."""
    warnings = list(raw.warnings)
    t = np.asarray(raw.t, dtype=float)
    if len(t) < 3:
        raise DataFileError(raw.path, f"only {len(t)} samples: not a flight")
    if np.any(np.diff(t) < 0):
        i = int(np.flatnonzero(np.diff(t) < 0)[0])
        raise DataFileError(raw.path, f"time runs backwards at sample {i + 2} ({t[i]} s then {t[i + 1]} s)",
                            column="time")
    alt_raw = np.asarray(raw.altitude, dtype=float)
    alt, spikes = despike(alt_raw, t)
    if len(spikes):
        where = ", ".join(f"{t[i]:.2f} s ({alt_raw[i]:.0f} m)" for i in spikes[:5])
        warnings.append(f"{raw.path}: {len(spikes)} altitude spike(s) replaced by their neighbours' median "
                        f"(device time {where}{' ...' if len(spikes) > 5 else ''}); the raw column keeps them")
    try:
        if raw.liftoff_time is not None:
            t0 = raw.liftoff_time
        elif raw.liftoff_accel is not None:
            t0 = detect_liftoff(t, alt, raw.liftoff_accel[1], raw.liftoff_accel[0])
        else:
            t0 = detect_liftoff(t, alt, raw.acceleration, pad_level=None if raw.zero_ground else 0.0)
    except ValueError as exc:
        raise DataFileError(raw.path, str(exc)) from None
    pre = (t < t0) & np.isfinite(alt)
    if not raw.zero_ground:
        ground = 0.0
    elif pre.any():
        ground = float(np.median(alt[pre][-50:]))
    else:
        ground = 0.0 if raw.altitude_agl else float(alt[np.isfinite(alt)][0])
    alt_agl = alt - ground
    ts = t - t0
    t_apo = float(ts[int(np.nanargmax(alt_agl))])
    derived = raw.vertical_velocity is None
    if not derived:
        vel = np.asarray(raw.vertical_velocity, dtype=float)
        miss = _ascent_missing(ts, vel, 0.0, t_apo)
        if miss > MISSING_FRACTION:
            warnings.append(f"{raw.path}: the device's velocity is missing for {miss:.0%} of the ascent: derived "
                            "from altitude instead (marked derived)")
            derived = True
    if derived:
        vel = savgol_velocity(ts, alt_agl)
    device_events = [LogEvent(e.time_s - t0, e.name, e.source) for e in raw.events]
    names = {e.name for e in device_events}
    detected = [e for e in detect_events(ts, alt_agl, vel, deployments=not raw.device_events)
                if e.name not in names]
    if "liftoff" not in names:
        detected.append(LogEvent(0.0, "liftoff", "detected" if raw.liftoff_time is None else "device"))
    events = tuple(sorted(device_events + detected, key=lambda e: e.time_s))
    md = dict(raw.metadata)
    md.setdefault("format", raw.fmt)
    md["liftoff_device_time_s"] = float(t0)
    md["ground_level_m"] = ground
    md["altitude_spikes_replaced"] = int(len(spikes))
    if len(t) > 1:
        md.setdefault("sample_rate_hz", round(1.0 / float(np.median(np.diff(t))), 3))
    apogee = float(np.nanmax(alt_agl))
    if raw.device_apogee_m:
        diff = (apogee - raw.device_apogee_m) / raw.device_apogee_m
        if abs(diff) > 0.01:
            warnings.append(f"{raw.path}: apogee {apogee:.1f} m from the data differs by {diff:+.1%} from the "
                            f"{raw.device_apogee_m:.1f} m the file states")
    utc = None
    if raw.utc_at_device_time is not None:
        ns, t_dev = raw.utc_at_device_time
        utc = int(round(ns + (t0 - t_dev) * 1e9))
        from datetime import datetime, timezone
        md["liftoff_utc"] = datetime.fromtimestamp(utc / 1e9, tz=timezone.utc).isoformat().replace("+00:00", "Z")
    md["warnings"] = warnings
    groups = tuple(g.shifted(t0) for g in raw.raw_groups)
    return FlightLog(t=ts, altitude=alt_agl, vertical_velocity=vel, velocity_derived=derived,
                     acceleration=raw.acceleration, pressure=raw.pressure, temperature=raw.temperature,
                     latitude=raw.latitude, longitude=raw.longitude, gps_altitude=raw.gps_altitude,
                     events=events, raw_groups=groups, metadata=md,
                     source_name=str(raw.path).rsplit("/", 1)[-1], source_path=str(raw.path),
                     is_prediction=raw.is_prediction, acceleration_kind=raw.acceleration_kind,
                     utc_liftoff_ns=utc)
