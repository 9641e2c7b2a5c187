"""Predicted and recorded flights in one Rerun recording (rerun-sdk, optional extra ``viz``).

Entities, per flight: ``/sim`` for the prediction (``/sim/<label>`` when there are several) and
``/flight`` for the recording (``/flight/<label>`` for several; two altimeters of one flight,
the same flight id or the same UTC liftoff within 2 s, share ``/flight/<flight>/<label>``):

- ``altitude``, ``vertical_velocity``, ``acceleration``: scalars against time;
- ``airbrake_level``: the air brakes' deployment level (0 closed .. 1 open) against time, for a
  flight with air brakes only (a Track whose ``airbrake_level`` is set; :func:`airbrake_level`);
- ``path`` (the flight path in 3-D, east/north/up in m about the pad), ``marker`` (a point moving
  with the time cursor), ``event_points`` (burnout, apogee, deployments, landing, labelled);
- ``geo/path``, ``geo/marker``, ``geo/events``: the same on the map (WGS84), where the flight has
  latitude/longitude (a log's GPS, a prediction's launch site);
- ``events``: a text log.  ``/metrics`` is a Markdown document (with notes on what a view
  cannot show: a log without GPS, a prediction without a launch site).

Timelines: ``flight_time`` (s from liftoff: every flight lines up at liftoff) and, where a
flight's UTC liftoff is known, ``utc`` (wall clock).  Every bulk stream goes through
``send_columns``; the blueprint (:func:`blueprint`) is built apart from the data.  Colours are the
figures' (:mod:`rocketfmu.outputs.plots`): predictions in blues, recordings in oranges, the n-th of each
always the same shade.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..analysis.compare import Metrics, Track
from ..files import atomic_path

TIMELINE = "flight_time"
WALL_CLOCK = "utc"
#: Two recordings whose UTC liftoffs differ by less than this are one flight, s.
SAME_FLIGHT_S = 2.0
#: Events labelled on the paths and the map.
PATH_EVENTS = ("burnout", "apogee", "drogue", "main", "deployment", "landing")


def _rgb(hexcolor: str) -> tuple[int, int, int]:
    h = hexcolor.lstrip("#")
    return int(h[0:2], 16), int(h[2:4], 16), int(h[4:6], 16)


def track_rgb(tracks: list[Track]) -> list[tuple[int, int, int]]:
    """The colour of every track: the figures' palette (plots.track_colors) as RGB."""
    from .plots import track_colors

    return [_rgb(c) for c in track_colors(tracks)]


def _slug(text: str) -> str:
    return "".join(c if c.isalnum() or c in "-_" else "_" for c in text) or "flight"


def flight_groups(tracks: list[Track]) -> list[int | None]:
    """For each recorded track the index of its flight (None for predictions): recordings with
    the same flight id, or UTC liftoffs within SAME_FLIGHT_S, are one flight."""
    out: list[int | None] = []
    firsts: list[Track] = []
    for t in tracks:
        if t.kind != "recorded":
            out.append(None)
            continue
        for k, f in enumerate(firsts):
            same_id = t.flight_id is not None and t.flight_id == f.flight_id
            same_utc = (t.utc_liftoff_ns is not None and f.utc_liftoff_ns is not None
                        and abs(t.utc_liftoff_ns - f.utc_liftoff_ns) < SAME_FLIGHT_S * 1e9)
            if same_id or same_utc:
                out.append(k)
                break
        else:
            firsts.append(t)
            out.append(len(firsts) - 1)
    return out


def entity_roots(tracks: list[Track]) -> list[str]:
    preds = [t for t in tracks if t.kind == "predicted"]
    recs = [t for t in tracks if t.kind == "recorded"]
    groups = flight_groups(tracks)
    sizes = {g: groups.count(g) for g in set(groups) if g is not None}
    names = {}
    for t, g in zip(tracks, groups):
        if g is not None and g not in names:
            names[g] = _slug(t.label) if sizes[g] == 1 else f"flight{g + 1}_{_slug(t.label)}"
    roots, used = [], set()
    for t, g in zip(tracks, groups):
        if t.kind == "predicted":
            root = "/sim" if len(preds) == 1 else "/sim/" + _slug(t.label)
        elif len(recs) == 1:
            root = "/flight"
        elif sizes[g] == 1:
            root = "/flight/" + _slug(t.label)
        else:
            root = f"/flight/{names[g]}/{_slug(t.label)}"
        while root in used:
            root += "_"
        used.add(root)
        roots.append(root)
    return roots


#: The entity (under a flight's root) and the view title of the air brakes' level.
AIRBRAKE_ENTITY = "airbrake_level"
AIRBRAKE_VIEW = "Air-brake level (0 closed, 1 open)"


def airbrake_level(track: Track) -> np.ndarray | None:
    """A track's air-brake deployment level per sample (0..1), or None for a flight without air
    brakes: the track's ``airbrake_level`` (None, or absent, when it has none); nothing is logged or
    laid out for a flight without brakes."""
    level = getattr(track, "airbrake_level", None)
    return None if level is None else np.asarray(level, dtype=float)


def _has_geo(t: Track) -> bool:
    return t.latitude is not None and t.longitude is not None and bool(np.isfinite(t.latitude).any())


def map_zoom(lat_lons, panel_px: float = 400.0) -> float:
    """A web-map zoom level at which points spanning these latitudes/longitudes (deg) fit in about
    panel_px pixels: metres per pixel at zoom z are 156 543 cos(lat) / 2^z for 256-pixel tiles;
    Rerun's map draws them at twice that size (measured), hence one level less."""
    lat = np.concatenate([np.asarray(a, float).ravel() for a, _ in lat_lons] or [np.zeros(1)])
    lon = np.concatenate([np.asarray(b, float).ravel() for _, b in lat_lons] or [np.zeros(1)])
    ok = np.isfinite(lat) & np.isfinite(lon)
    if not ok.any():
        return 14.0
    mid = float(np.mean(lat[ok]))
    span_m = max(float(np.ptp(lat[ok])) * 111_000.0,
                 float(np.ptp(lon[ok])) * 111_000.0 * math.cos(math.radians(mid)), 50.0)
    return float(np.clip(math.log2(156_543.0 * math.cos(math.radians(mid)) * panel_px / span_m) - 1.0, 2.0, 18.0))


def blueprint(tracks: list[Track], cursor_s: float | None = None, airbrakes: bool | None = None):
    """Plots, the 3-D flight paths, the map, the events and the metrics, in one layout.

    cursor_s: hold the time cursor near this time (s from liftoff) by looping playback over a
    0.4 s selection there (for pictures taken headless: the viewer has no "go to time").
    airbrakes: add a time plot of the air brakes' level under the others (None: when a track has
    a level, airbrake_level).
    """
    import rerun as rr
    import rerun.blueprint as rrb

    roots = entity_roots(tracks)

    def series(name):
        return [f"{r}/{name}" for r in roots]

    # The time plots open on the whole flight: 2 s before liftoff to the last landing.
    t_end = max(float(t.t[-1]) for t in tracks)
    full = rrb.archetypes.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(seconds=-2.0),
                                                           end=rr.TimeRangeBoundary.absolute(seconds=t_end)))

    def plot(name, what):
        return rrb.TimeSeriesView(name=name, contents=series(what), axis_x=full,
                                  plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop))

    panel = {"timeline": TIMELINE}
    if cursor_s is not None:
        from rerun.blueprint.components import AbsoluteTimeRange

        # Playback runs fast (40x) to the selection, then loops inside it (1 s wide).
        ns = int(round(cursor_s * 1e9))
        panel.update(time_selection=AbsoluteTimeRange(ns, ns + 1_000_000_000), loop_mode="Selection",
                     play_state="Playing", playback_speed=40.0)
    geo = [r for r, t in zip(roots, tracks) if _has_geo(t)]
    plots = [plot("Altitude (m AGL)", "altitude"),
             plot("Vertical velocity (m/s)", "vertical_velocity"),
             plot("Acceleration as the altimeter measures it (m/s²)", "acceleration")]
    if airbrakes is None:
        airbrakes = any(airbrake_level(t) is not None for t in tracks)
    if airbrakes:
        plots.append(airbrake_view(tracks, full))
    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(*plots, row_shares=[3, 3, 3, 2] if airbrakes else None),
            rrb.Vertical(
                rrb.Horizontal(
                    rrb.Spatial3DView(name="Flight paths: m east, north, up from the pad", origin="/",
                                      contents=series("path") + series("marker") + series("event_points")),
                    rrb.MapView(name="Map", origin="/", contents=[f"{r}/geo/**" for r in geo] or ["/nothing"],
                                zoom=map_zoom([(t.latitude, t.longitude) for t in tracks if _has_geo(t)])),
                ),
                rrb.Horizontal(
                    rrb.TextLogView(name="Events", contents=series("events")),
                    rrb.TextDocumentView(name="Metrics", contents=["/metrics"]),
                ),
                row_shares=[3, 2],
            ),
            column_shares=[2, 3],
        ),
        rrb.TimePanel(**panel),
        collapse_panels=True,
    )


def airbrake_view(tracks: list[Track], axis_x=None):
    """The time plot of the air brakes' level of every track's root (0..1 on its own axis)."""
    import rerun.blueprint as rrb

    kw = {} if axis_x is None else {"axis_x": axis_x}
    return rrb.TimeSeriesView(name=AIRBRAKE_VIEW, contents=[f"{r}/{AIRBRAKE_ENTITY}" for r in entity_roots(tracks)],
                              axis_y=rrb.ScalarAxis(range=(-0.05, 1.05), zoom_lock=True),
                              plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop), **kw)


def flights_markdown(tracks: list[Track]) -> str:
    """Key figures of each flight (for a recording without a prediction to compare)."""
    lines = ["# Flights", "", "| flight | apogee (m AGL) | at (s) | landing (s) | lands from the pad (m) |",
             "|---|---|---|---|---|"]
    for t in tracks:
        land = "–" if t.landing_time_s is None else f"{t.landing_time_s:.1f}"
        dist = "–"
        if t.east is not None and np.isfinite(t.east).any():
            i = np.flatnonzero(np.isfinite(t.east) & np.isfinite(t.north))[-1]
            dist = f"{float(np.hypot(t.east[i], t.north[i])):.0f}"
        apo = (f"{t.apogee_m:.1f} | {t.apogee_time_s:.2f}" if t.shows_apogee else "– (the log ends before apogee) | –")
        lines.append(f"| {t.label} | {apo} | {land} | {dist} |")
    return "\n".join(lines)


def metrics_markdown(pairs: list[tuple[str, Metrics]]) -> str:
    lines = ["# Predicted vs recorded", "",
             "| prediction | apogee error (m) | (%) | apogee time error (s) | max speed error (%) | ascent RMSE (m) "
             "| ascent max abs (m) | landing time error (s) |", "|" + "---|" * 8]
    for label, m in pairs:
        land = "–" if m.landing_time_error_s is None else f"{m.landing_time_error_s:+.2f}"
        lines.append(f"| {label} | {m.apogee_error_m:+.1f} | {m.apogee_error_pct:+.2f} | {m.apogee_time_error_s:+.2f} "
                     f"| {m.max_speed_error_pct:+.2f} | {m.altitude_rmse_m:.1f} | {m.altitude_max_abs_error_m:.1f} "
                     f"| {land} |")
    return "\n".join(lines)


def notes_markdown(tracks: list[Track]) -> str:
    """What the 3-D view and the map cannot show, said plainly."""
    lines = []
    for t in tracks:
        if t.east is None:
            why = ("no GPS in this log" if t.kind == "recorded" else "no east/north in this prediction")
            lines.append(f"- **{t.label}**: {why}; its path in 3-D is its altitude above the pad.")
        elif not _has_geo(t):
            lines.append(f"- **{t.label}**: no launch site (give the rocket's [launch] latitude_deg and "
                         f"longitude_deg, or --latitude/--longitude): not on the map.")
    return "## Notes\n\n" + "\n".join(lines) if lines else ""


def _time_indexes(track: Track, t: np.ndarray):
    import rerun as rr

    idx = [rr.TimeColumn(TIMELINE, duration=t)]
    if track.utc_liftoff_ns is not None:
        # integer nanoseconds: seconds since 1970 as floats would lose the sub-microsecond part
        idx.append(rr.TimeColumn(WALL_CLOCK, timestamp=np.datetime64(int(track.utc_liftoff_ns), "ns")
                                 + np.round(t * 1e9).astype("timedelta64[ns]")))
    return idx


def log_tracks(rec, tracks: list[Track], pairs: list[tuple[str, Metrics]]) -> int:
    """Send every track in bulk (send_columns) to the recording stream; returns scalars sent."""
    import rerun as rr

    rec.log("/", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
    n_scalars = 0
    for track, root, color in zip(tracks, entity_roots(tracks), track_rgb(tracks)):
        t = np.asarray(track.t, dtype=float)
        idx = _time_indexes(track, t)
        for name, values in (("altitude", track.altitude), ("vertical_velocity", track.vertical_velocity),
                             ("acceleration", track.acceleration), (AIRBRAKE_ENTITY, airbrake_level(track))):
            if values is None:
                continue
            v = np.asarray(values, dtype=float)
            rec.log(f"{root}/{name}", rr.SeriesLines(colors=[color], names=[f"{track.label} ({track.kind})"]),
                    static=True)
            rec.send_columns(f"{root}/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=v))
            n_scalars += len(v)
        up = np.asarray(track.altitude, dtype=float)
        if track.east is not None:
            east, north = np.asarray(track.east, dtype=float), np.asarray(track.north, dtype=float)
        else:
            east = north = np.zeros_like(up)
        pos = np.column_stack([east, north, up])
        ok = np.all(np.isfinite(pos), axis=1)
        label = track.label if track.east is not None else f"{track.label} (altitude only)"
        rec.log(f"{root}/path", rr.LineStrips3D([pos[ok]], colors=[color], radii=[-1.5], labels=[label]), static=True)
        rec.log(f"{root}/marker", rr.Points3D.from_fields(colors=[color], radii=[-7.0]), static=True)
        rec.send_columns(f"{root}/marker", indexes=[c for c in _time_indexes(track, t[ok])],
                         columns=rr.Points3D.columns(positions=pos[ok]))
        events = [(te, n) for te, n in track.events if n in PATH_EVENTS and t[0] <= te <= t[-1]]
        if events:
            te = np.array([e[0] for e in events])
            ev_pos = np.column_stack([np.interp(te, t[ok], pos[ok, 0]), np.interp(te, t[ok], pos[ok, 1]),
                                      np.interp(te, t[ok], pos[ok, 2])])
            rec.log(f"{root}/event_points", rr.Points3D(ev_pos, labels=[e[1] for e in events], colors=[color],
                                                        radii=[-4.0], show_labels=True), static=True)
        if track.events:
            times = np.array([e[0] for e in track.events], dtype=float)
            names = [f"{track.label}: {e[1]} at {e[0]:.2f} s" for e in track.events]
            rec.send_columns(f"{root}/events", indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                             columns=rr.TextLog.columns(text=names, level=["INFO"] * len(names)))
        if _has_geo(track):
            _log_geo(rec, root, track, t, color, events)
    notes = notes_markdown(tracks)
    doc = metrics_markdown(pairs) if pairs else flights_markdown(tracks)
    rec.log("/metrics", rr.TextDocument(doc + ("\n\n" + notes if notes else ""), media_type="text/markdown"),
            static=True)
    return n_scalars


def _log_geo(rec, root: str, track: Track, t: np.ndarray, color, events) -> None:
    """The track on the map: its path (GeoLineStrings), a marker over time, its pad and events."""
    import rerun as rr

    lat, lon = np.asarray(track.latitude, dtype=float), np.asarray(track.longitude, dtype=float)
    ok = np.isfinite(lat) & np.isfinite(lon)
    ll = np.column_stack([lat[ok], lon[ok]])
    rec.log(f"{root}/geo/path", rr.GeoLineStrings(lat_lon=[ll], colors=[color], radii=[-2.0]), static=True)
    rec.log(f"{root}/geo/marker", rr.GeoPoints.from_fields(colors=[color], radii=[-7.0]), static=True)
    rec.send_columns(f"{root}/geo/marker", indexes=_time_indexes(track, t[ok]),
                     columns=rr.GeoPoints.columns(positions=ll))
    # Pad and events as labelled points: class ids name them (the map draws the colours; the
    # labels show on hover and in the selection panel).
    names = ["pad"] + [n for _, n in events]
    points = [track.site[:2] if track.site else (float(ll[0, 0]), float(ll[0, 1]))]
    for te, _ in events:
        points.append((float(np.interp(te, t[ok], lat[ok])), float(np.interp(te, t[ok], lon[ok]))))
    rec.log(f"{root}/geo/events", rr.AnnotationContext([rr.AnnotationInfo(i, n, color) for i, n in enumerate(names)]),
            static=True)
    rec.log(f"{root}/geo/events", rr.GeoPoints(lat_lon=points, class_ids=list(range(len(points))), radii=[-5.0],
                                               colors=[color]), static=True)


def write_rrd(tracks: list[Track], pairs: list[tuple[str, Metrics]], path: str | Path,
              application_id: str = "rocketfmu", cursor_s: float | None = None) -> Path:
    """Save the comparison as an .rrd with its blueprint (atomically)."""
    import rerun as rr

    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(application_id)
        rec.save(tmp, default_blueprint=blueprint(tracks, cursor_s))
        log_tracks(rec, tracks, pairs)
        rec.flush()
        rec.disconnect()
    return path


WEB_PORT = 9090


def open_viewer(tracks: list[Track], pairs, mode: str, application_id: str = "rocketfmu",
                web_port: int = WEB_PORT) -> str | None:
    """mode 'spawn': the native viewer; 'web': a web viewer served on 127.0.0.1:web_port, fed by a
    gRPC server of this process (returns the viewer's URL; the caller keeps the process alive)."""
    import rerun as rr

    rec = rr.RecordingStream(application_id)
    bp = blueprint(tracks)
    if mode == "spawn":
        rec.spawn(default_blueprint=bp)
        log_tracks(rec, tracks, pairs)
        rec.flush()
        return None
    # Rerun's default gRPC port (9876) may be held by a viewer the user has open: a free one.
    grpc_url = rec.serve_grpc(grpc_port=_free_port(), default_blueprint=bp)
    log_tracks(rec, tracks, pairs)
    try:
        rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=grpc_url)
    except RuntimeError as exc:
        from ..core.errors import ConfigError
        raise ConfigError(f"--web-port {web_port}: {exc}") from None
    from urllib.parse import quote
    return f"http://127.0.0.1:{web_port}/?url={quote(grpc_url, safe='')}"


def _free_port() -> int:
    """A TCP port free on this machine now (the OS's choice)."""
    import socket

    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


# -- Monte Carlo on the map -----------------------------------------------------------------

def dispersion_blueprint(has_site: bool, zoom: float = 14.0, bounds=None):
    import rerun.blueprint as rrb

    # The summary sits in the middle: a headless screenshot's pointer (the screen's centre) then
    # rests on text, not on a point whose tooltip would cover the picture.
    kw = {}
    if bounds is not None:  # the points, the ellipses and the pad, with a margin
        kw["visual_bounds"] = rrb.VisualBounds2D(x_range=bounds[0], y_range=bounds[1])
    ground = rrb.Spatial2DView(name="Landing points: m east (right), north (up) of the pad", origin="/dispersion/ground",
                               **kw)
    summary = rrb.TextDocumentView(name="Summary", origin="/dispersion/summary")
    if has_site:
        views = [rrb.MapView(name="Landing zone", origin="/dispersion/geo", zoom=zoom), summary, ground]
        shares = [3, 2, 3]
    else:
        views, shares = [summary, ground], [2, 3]
    return rrb.Blueprint(rrb.Horizontal(*views, column_shares=shares), collapse_panels=True)


def write_dispersion_rrd(rows: list[dict], path: str | Path, site: tuple | None, title: str = "Monte Carlo",
                         application_id: str = "rocketfmu") -> Path:
    """A Monte Carlo study's landing points and their 1/2/3-sigma ellipses: on the map (with a
    site: latitude, longitude, elevation) and in metres about the pad, with a summary."""
    import rerun as rr

    from ..analysis.studies import sigma_ellipse

    ok = [r for r in rows if r.get("error") is None and np.isfinite(r.get("landing_east_m", np.nan))]
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in ok], dtype=float).reshape(-1, 2)
    rings = landing_rings(pts)
    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(application_id)
        zoom, bounds = _landing_view(pts, rings, site)
        rec.save(tmp, default_blueprint=dispersion_blueprint(site is not None, zoom, bounds))
        log_landing_zone(rec, pts, rings, site)
        lines = [f"# {title}", "", f"{len(ok)} landing points of {len(rows)} flights; ellipses 1, 2, 3 sigma."]
        if rings:
            c, (a, b), ang = sigma_ellipse(pts, 1.0)
            lines.append(f"\nCentre {c[0]:.0f} m east, {c[1]:.0f} m north of the pad; 1-sigma semi-axes "
                         f"{a:.0f} m and {b:.0f} m.")
        if site is None:
            lines.append("\n**No launch site**: give the rocket's [launch] latitude_deg and longitude_deg (or "
                         "--latitude/--longitude) to see the landing zone on the map.")
        rec.log("/dispersion/summary", rr.TextDocument("\n".join(lines), media_type="text/markdown"), static=True)
        rec.flush()
        rec.disconnect()
    return path


# -- Sensitivity beside the landing zone ------------------------------------------------------

def landing_rings(pts: np.ndarray) -> list[tuple[float, np.ndarray]]:
    """The 1/2/3-sigma ellipses of landing points (m east, m north) as closed rings of points."""
    from ..analysis.studies import sigma_ellipse

    rings = []
    if len(pts) >= 3:
        for k in (1.0, 2.0, 3.0):
            c, (a, b), ang = sigma_ellipse(pts, k)
            u = np.linspace(0.0, 2.0 * np.pi, 121)
            ex = c[0] + a * np.cos(u) * np.cos(ang) - b * np.sin(u) * np.sin(ang)
            ey = c[1] + a * np.cos(u) * np.sin(ang) + b * np.sin(u) * np.cos(ang)
            rings.append((k, np.column_stack([ex, ey])))
    return rings


def log_landing_zone(rec, pts: np.ndarray, rings, site: tuple | None) -> None:
    """Landing points, the pad and the ellipse rings under /dispersion (as write_dispersion_rrd
    logs them): in metres about the pad, and on the map with a site."""
    import rerun as rr

    from .plots import PREDICTED_COLORS, RECORDED_COLORS

    point_rgb = _rgb(PREDICTED_COLORS[1])
    ring_rgb = [_rgb(c) for c in (PREDICTED_COLORS[0], PREDICTED_COLORS[4], PREDICTED_COLORS[2])]
    pad_rgb = _rgb(RECORDED_COLORS[0])
    # 2-D views draw y downward: north is up when y = -north.
    rec.log("/dispersion/ground/landings", rr.Points2D(pts * [1.0, -1.0], colors=[point_rgb], radii=[-2.0]),
            static=True)
    rec.log("/dispersion/ground/pad", rr.Points2D([[0.0, 0.0]], colors=[pad_rgb], radii=[-6.0], labels=["pad"]),
            static=True)
    for (k, ring), rgb in zip(rings, ring_rgb):
        rec.log(f"/dispersion/ground/sigma{int(k)}", rr.LineStrips2D([ring * [1.0, -1.0]], colors=[rgb],
                                                                    labels=[f"{int(k)} sigma"]), static=True)
    if site is not None and len(pts):
        from ..environment.geodesy import Site, to_geodetic

        pad = Site(*site)
        lat, lon, _ = to_geodetic(pad, pts[:, 0], pts[:, 1])
        rec.log("/dispersion/geo/landings", rr.GeoPoints(lat_lon=np.column_stack([lat, lon]), colors=[point_rgb],
                                                         radii=[-2.0]), static=True)
        rec.log("/dispersion/geo/pad", rr.GeoPoints(lat_lon=[site[:2]], colors=[pad_rgb], radii=[-6.0]), static=True)
        for (k, ring), rgb in zip(rings, ring_rgb):
            la, lo, _ = to_geodetic(pad, ring[:, 0], ring[:, 1])
            rec.log(f"/dispersion/geo/sigma{int(k)}", rr.GeoLineStrings(lat_lon=[np.column_stack([la, lo])],
                                                                        colors=[rgb], radii=[-2.0]), static=True)


def _landing_view(pts: np.ndarray, rings, site: tuple | None):
    """(zoom, bounds) of the landing-zone views: the points, the ellipses and the pad, with a margin."""
    zoom, bounds = 14.0, None
    if len(pts):
        ext = np.vstack([pts, [[0.0, 0.0]]] + [r for _, r in rings]) * [1.0, -1.0]
        lo, hi = ext.min(axis=0), ext.max(axis=0)
        pad_m = 0.08 * max(float(np.max(hi - lo)), 10.0)
        bounds = ([float(lo[0] - pad_m), float(hi[0] + pad_m)], [float(lo[1] - pad_m), float(hi[1] + pad_m)])
        if site is not None:
            from ..environment.geodesy import Site, to_geodetic

            extent = np.vstack([pts, [[0.0, 0.0]]] + [r for _, r in rings])
            la, lo_, _ = to_geodetic(Site(*site), extent[:, 0], extent[:, 1])
            zoom = map_zoom([(la, lo_)])
    return zoom, bounds


def sensitivity_blueprint(has_site: bool, outputs: list[str], zoom: float = 14.0, bounds=None):
    """The landing-zone layout of dispersion_blueprint with a column of bar charts at the right,
    one view per output (its S1 and ST bars per input)."""
    import rerun.blueprint as rrb

    kw = {}
    if bounds is not None:
        kw["visual_bounds"] = rrb.VisualBounds2D(x_range=bounds[0], y_range=bounds[1])
    ground = rrb.Spatial2DView(name="Landing points: m east (right), north (up) of the pad", origin="/dispersion/ground",
                               **kw)
    summary = rrb.TextDocumentView(name="Summary", origin="/dispersion/summary")
    bars = rrb.Vertical(*[rrb.BarChartView(name=f"Sobol indices of {o}: S1 (blue), ST (orange)",
                                           origin=f"/sensitivity/{o}") for o in outputs])
    if has_site:
        views = [rrb.MapView(name="Landing zone", origin="/dispersion/geo", zoom=zoom), summary, ground, bars]
        shares = [3, 2, 3, 3]
    else:
        views, shares = [summary, ground, bars], [2, 3, 3]
    return rrb.Blueprint(rrb.Horizontal(*views, column_shares=shares), collapse_panels=True)


def log_sensitivity(rec, indices: list[dict]) -> None:
    """Each output's Sobol indices as bar charts under /sensitivity/<output>: per input (in the
    order of the table, abscissa 0, 1, ...) S1 left of the input and ST right of it."""
    import rerun as rr

    from .plots import SENSITIVITY_COLORS

    outputs = list(dict.fromkeys(r["output"] for r in indices))
    for out in outputs:
        rows = [r for r in indices if r["output"] == out]
        x = np.arange(len(rows), dtype=float)
        for off, key in ((-0.2, "S1"), (0.2, "ST")):
            v = np.nan_to_num(np.array([r[key] for r in rows], dtype=float))
            rec.log(f"/sensitivity/{out}/{key}", rr.BarChart(v, abscissa=x + off, widths=[0.4] * len(rows),
                                                             color=_rgb(SENSITIVITY_COLORS[key])), static=True)


def sensitivity_markdown(indices: list[dict], moments: dict | None = None) -> str:
    """The index table as markdown, one table per output (bar i of the charts is the i-th input)."""
    lines = []
    for out in dict.fromkeys(r["output"] for r in indices):
        std = f" (std {moments[out]['std']:.3g})" if moments and out in moments else ""
        lines += ["", f"**{out}**{std}", "", "| bar | input | S1 | ST |", "|---|---|---|---|"]
        for i, r in enumerate(x for x in indices if x["output"] == out):
            lines.append(f"| {i} | {r['input']} | {r['S1']:.3f} ± {r['S1_conf']:.3f} | {r['ST']:.3f} ± "
                         f"{r['ST_conf']:.3f} |")
    return "\n".join(lines)


def write_sensitivity_rrd(rows: list[dict], indices: list[dict], path: str | Path, site: tuple | None,
                          title: str = "Sensitivity", moments: dict | None = None,
                          application_id: str = "rocketfmu") -> Path:
    """A sensitivity study in Rerun: the landing zone of its flights (points, 1/2/3-sigma
    ellipses, on the map with a site) and beside it each output's Sobol indices as bar charts,
    with the index table in the summary (atomically)."""
    import rerun as rr

    ok = [r for r in rows if r.get("error") is None and np.isfinite(r.get("landing_east_m", np.nan))]
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in ok], dtype=float).reshape(-1, 2)
    rings = landing_rings(pts)
    outputs = list(dict.fromkeys(r["output"] for r in indices))
    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(application_id)
        zoom, bounds = _landing_view(pts, rings, site)
        rec.save(tmp, default_blueprint=sensitivity_blueprint(site is not None, outputs, zoom, bounds))
        log_landing_zone(rec, pts, rings, site)
        log_sensitivity(rec, indices)
        lines = [f"# {title}", "", f"{len(ok)} landing points; ellipses 1, 2, 3 sigma."]
        if rings:
            from ..analysis.studies import sigma_ellipse

            c, (a, b), ang = sigma_ellipse(pts, 1.0)
            lines.append(f"\nCentre {c[0]:.0f} m east, {c[1]:.0f} m north of the pad; 1-sigma semi-axes "
                         f"{a:.0f} m and {b:.0f} m.")
        lines += ["", "Sobol indices: S1 the share of an output's variance an input explains alone, ST with its "
                      "interactions (95 % bootstrap half-widths).", sensitivity_markdown(indices, moments)]
        if site is None:
            lines.append("\n**No launch site**: give the rocket's [launch] latitude_deg and longitude_deg (or "
                         "--latitude/--longitude) to see the landing zone on the map.")
        rec.log("/dispersion/summary", rr.TextDocument("\n".join(lines), media_type="text/markdown"), static=True)
        rec.flush()
        rec.disconnect()
    return path
