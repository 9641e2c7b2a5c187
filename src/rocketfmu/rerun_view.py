"""Predicted and recorded flights in one Rerun recording (rerun-sdk, optional extra ``viz``).

Entities: ``/sim/...`` for the predicted side(s) (``/sim/<label>/...`` when there are several)
and ``/flight/...`` for the recorded one: ``altitude``, ``vertical_velocity``,
``acceleration`` (scalars), ``trajectory`` (range against altitude, drawn with altitude up),
``marker`` (a point moving along the trajectory), ``events`` (text log) and ``event_markers``
(labelled points on the trajectory); ``/metrics`` is a Markdown document.  Everything is on
the ``flight_time`` duration timeline (s from liftoff), so scrubbing replays both together.
All bulk data goes through ``send_columns``; the blueprint is built separately.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .compare import Metrics, Track
from .fileio import atomic_path

TIMELINE = "flight_time"
COLORS = {"predicted": [(31, 119, 180), (44, 160, 44), (148, 103, 189), (140, 86, 75), (227, 119, 194),
                        (188, 189, 34)], "recorded": [(255, 127, 14)]}


def entity_roots(tracks: list[Track]) -> list[str]:
    preds = [t for t in tracks if t.kind == "predicted"]
    roots = []
    for t in tracks:
        if t.kind == "recorded":
            roots.append("/flight")
        elif len(preds) == 1:
            roots.append("/sim")
        else:
            roots.append("/sim/" + "".join(c if c.isalnum() or c in "-_" else "_" for c in t.label))
    return roots


def blueprint(tracks: list[Track]):
    """Altitude, vertical velocity and acceleration against time for all sides; the trajectory;
    the events; the metrics."""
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

    return rrb.Blueprint(
        rrb.Horizontal(
            rrb.Vertical(
                plot("Altitude (m AGL)", "altitude"),
                plot("Vertical velocity (m/s)", "vertical_velocity"),
                plot("Acceleration as the altimeter measures it (m/s²)", "acceleration"),
            ),
            rrb.Vertical(
                rrb.Spatial2DView(name="Trajectory: range (m) right, altitude (m) up",
                                  contents=series("trajectory") + series("marker") + series("event_markers")),
                rrb.TextLogView(name="Events", contents=series("events")),
                rrb.TextDocumentView(name="Metrics", contents=["/metrics"]),
                row_shares=[3, 2, 2],
            ),
            column_shares=[3, 2],
        ),
        rrb.TimePanel(timeline=TIMELINE),
        collapse_panels=True,
    )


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


def log_tracks(rec, tracks: list[Track], pairs: list[tuple[str, Metrics]]) -> int:
    """Send every track in bulk (send_columns) to the recording stream; returns scalars sent."""
    import rerun as rr

    n_scalars = 0
    counters = {"predicted": 0, "recorded": 0}
    for track, root in zip(tracks, entity_roots(tracks)):
        palette = COLORS[track.kind]
        color = palette[counters[track.kind] % len(palette)]
        counters[track.kind] += 1
        t = np.asarray(track.t, dtype=float)
        idx = [rr.TimeColumn(TIMELINE, duration=t)]
        for name, values in (("altitude", track.altitude), ("vertical_velocity", track.vertical_velocity),
                             ("acceleration", track.acceleration)):
            if values is None:
                continue
            v = np.asarray(values, dtype=float)
            rec.log(f"{root}/{name}", rr.SeriesLines(colors=[color], names=[track.label]), static=True)
            rec.send_columns(f"{root}/{name}", indexes=idx, columns=rr.Scalars.columns(scalars=v))
            n_scalars += len(v)
        x = np.zeros_like(t) if track.x is None else np.asarray(track.x, dtype=float)
        pos = np.column_stack([x, -np.asarray(track.altitude, dtype=float)])  # 2D views draw y downward
        ok = np.all(np.isfinite(pos), axis=1)
        rec.log(f"{root}/trajectory", rr.LineStrips2D([pos[ok]], colors=[color], labels=[track.label]), static=True)
        rec.send_columns(f"{root}/marker", indexes=idx,
                         columns=rr.Points2D.columns(positions=pos, colors=[color] * len(pos),
                                                     radii=[max(1.0, float(np.nanmax(-pos[:, 1])) / 150)] * len(pos)))
        if track.events:
            times = np.array([e[0] for e in track.events], dtype=float)
            names = [f"{track.label}: {e[1]} at {e[0]:.2f} s" for e in track.events]
            rec.send_columns(f"{root}/events", indexes=[rr.TimeColumn(TIMELINE, duration=times)],
                             columns=rr.TextLog.columns(text=names, level=["INFO"] * len(names)))
            ev_pos = np.column_stack([np.interp(times, t, x), -np.interp(times, t, track.altitude)])
            rec.log(f"{root}/event_markers", rr.Points2D(ev_pos, labels=[e[1] for e in track.events],
                                                         colors=[color], radii=[max(2.0, float(np.nanmax(-pos[:, 1]))
                                                                                   / 100)]), static=True)
    rec.log("/metrics", rr.TextDocument(metrics_markdown(pairs), media_type="text/markdown"), static=True)
    return n_scalars


def write_rrd(tracks: list[Track], pairs: list[tuple[str, Metrics]], path: str | Path,
              application_id: str = "rocketfmu") -> Path:
    """Save the comparison as an .rrd with its blueprint (atomically)."""
    import rerun as rr

    path = Path(path)
    with atomic_path(path) as tmp:
        rec = rr.RecordingStream(application_id)
        bp = blueprint(tracks)
        rec.save(tmp, default_blueprint=bp)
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
    grpc_url = rec.serve_grpc(default_blueprint=bp)
    log_tracks(rec, tracks, pairs)
    rr.serve_web_viewer(web_port=web_port, open_browser=False, connect_to=grpc_url)
    from urllib.parse import quote
    return f"http://127.0.0.1:{web_port}/?url={quote(grpc_url, safe='')}"

