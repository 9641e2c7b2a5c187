"""Static plots of a SimulationResult (matplotlib, no display needed)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..files import atomic_path, format_by_extension
from ..flight.simulate import SimulationResult

#: Image formats by extension (what matplotlib writes without extra packages).
IMAGE_FORMATS = {".png": "png", ".jpg": "jpeg", ".jpeg": "jpeg", ".pdf": "pdf", ".svg": "svg"}


def image_format(path: str | Path, option: str = "--plot") -> str:
    """The format an image path's extension names; ConfigError for any other extension."""
    return format_by_extension(path, IMAGE_FORMATS, option, "image")

_EVENT_STYLE = {"rail_exit": "tab:green", "burnout": "tab:red", "separation": "tab:purple",
                "ignition": "tab:orange", "apogee": "tab:blue", "drogue": "tab:cyan", "main": "tab:olive",
                "landing": "k"}


#: The air-brake level axis' label (the level is 0 closed .. 1 open, no unit).
AIRBRAKE_LABEL = "air-brake level\n(0 closed, 1 open)"


def has_airbrakes(result: SimulationResult) -> bool:
    """Whether a result's rocket has air brakes (its model's FlightModel.airbrakes, a rocket file's
    [airbrakes] table): its plots and recordings then show the deployment level."""
    return getattr(result.model, "airbrakes", None) is not None


def plot_flight(result: SimulationResult, path: str | Path) -> Path:
    """Write flight_figure(result) as an image (its format by the extension: IMAGE_FORMATS)."""
    fig = flight_figure(result)  # selects the Agg backend before pyplot is imported here
    import matplotlib.pyplot as plt

    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=image_format(path))
    plt.close(fig)
    return Path(path)


def flight_figure(result: SimulationResult):
    """A matplotlib Figure (the caller closes it): trajectory (downrange against altitude),
    ground track (east against north, to scale, pad and landing marked), and altitude, speed,
    acceleration and Mach against time, with the events marked.  A rocket with air brakes
    (has_airbrakes) gets, under the altitude and on its time axis, an axis of the deployment level
    in force (SimulationResult.airbrake_level, 0..1, drawn as steps: each row's level is the one
    the step ending there flew with)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(15, 8), constrained_layout=True)
    (ax_tr, ax_gt, ax_alt), (ax_v, ax_a, ax_m) = axes
    ax_lvl = None
    if has_airbrakes(result):
        # The altitude's cell split in two, altitude above the level, one time axis.
        cell = ax_alt.get_subplotspec().subgridspec(2, 1, height_ratios=(2.2, 1.0), hspace=0.0)
        ax_alt.remove()
        ax_alt = fig.add_subplot(cell[0])
        ax_lvl = fig.add_subplot(cell[1], sharex=ax_alt)
    ax_tr.plot(result.x, result.altitude, lw=1.4)
    ax_tr.set(xlabel="downrange x along the heading (m)", ylabel="altitude AGL (m)", title="trajectory")
    # The panel spans the data (5 % margins), each axis on its own scale: true to scale, a
    # vertical flight would sit in a wide empty frame and a flat one in a thin strip.
    span_x = float(result.x.max() - result.x.min())
    span_h = float(result.altitude.max() - result.altitude.min())
    pad_x, pad_h = max(1.0, 0.05 * span_x), max(1.0, 0.05 * span_h)
    ax_tr.set_xlim(float(result.x.min()) - pad_x, float(result.x.max()) + pad_x)
    ax_tr.set_ylim(float(result.altitude.min()) - pad_h, float(result.altitude.max()) + pad_h)
    # Ground track: true to scale (a recovery crew reads distances off it).
    ax_gt.plot(result.east, result.north, lw=1.4)
    ax_gt.plot(0.0, 0.0, "^", color="k", ms=7, label="pad")
    ax_gt.set(xlabel="east (m)", ylabel="north (m)", title="ground track")
    ax_gt.set_aspect("equal", adjustable="box")
    span = max(float(np.ptp(result.east)), float(np.ptp(result.north)), 10.0)
    ax_gt.set_xlim(min(0.0, float(result.east.min())) - 0.08 * span, max(0.0, float(result.east.max())) + 0.08 * span)
    ax_gt.set_ylim(min(0.0, float(result.north.min())) - 0.08 * span,
                   max(0.0, float(result.north.max())) + 0.08 * span)
    for ax, y, label in ((ax_alt, result.altitude, "altitude AGL (m)"), (ax_v, result.speed, "speed (m/s)"),
                         (ax_a, result.acceleration, "acceleration (m/s²)"), (ax_m, result.mach, "Mach number")):
        ax.plot(result.t, y, lw=1.2)
        ax.set(xlabel="time since ignition (s)", ylabel=label)
        ax.grid(alpha=0.3)
    ax_tr.grid(alpha=0.3)
    ax_gt.grid(alpha=0.3)
    time_axes = [ax_alt, ax_v, ax_a, ax_m]
    if ax_lvl is not None:
        lv = np.asarray(result.airbrake_level, dtype=float)
        ax_lvl.plot(result.t, lv, lw=1.2, color="tab:purple", drawstyle="steps-pre")
        ax_lvl.set(xlabel="time since ignition (s)", ylabel=AIRBRAKE_LABEL, ylim=(-0.05, 1.05), yticks=(0.0, 0.5, 1.0))
        ax_lvl.yaxis.label.set_fontsize(9)
        ax_lvl.grid(alpha=0.3)
        ax_alt.set_xlabel("")
        ax_alt.tick_params(labelbottom=False)
        opened = np.flatnonzero(lv > 0.0)
        note = (f"open {result.t[max(opened[0] - 1, 0)]:.2f}-{result.t[opened[-1]]:.2f} s, largest {lv.max():.2f}"
                if len(opened) else "never open")
        ax_lvl.text(0.99, 0.92, note, transform=ax_lvl.transAxes, ha="right", va="top", fontsize=8)
        time_axes.append(ax_lvl)
    seen = set()
    for e in result.events:
        color = _EVENT_STYLE.get(e.kind.value)
        if color is None:
            continue
        label = e.kind.value if e.kind.value not in seen else None
        seen.add(e.kind.value)
        ax_tr.plot(e.x_m, e.altitude_m, "o", color=color, ms=5, label=label)
        ax_gt.plot(e.east_m, e.north_m, "o", color=color, ms=5)
        for ax in time_axes:
            ax.axvline(e.time_s, color=color, lw=0.8, ls="--")
    ax_tr.legend(loc="best", fontsize=8)
    s = result.summary
    if s.landing_east_m is not None:
        ax_gt.annotate(f"landing {s.landing_radius_m:.0f} m at {s.landing_bearing_deg:.0f} deg",
                       (s.landing_east_m, s.landing_north_m), textcoords="offset points", xytext=(6, -12), fontsize=8)
    ax_gt.legend(loc="best", fontsize=8)
    atm = result.model.atmosphere
    fig.suptitle(f"{result.name or 'flight'} — {result.settings.frame}/{result.settings.method}: apogee "
                 f"{s.apogee_m:.1f} m at {s.apogee_time_s or 0:.2f} s, max speed {s.max_speed_m_s:.1f} m/s"
                 + (f"\n{atm.description}" if atm is not None else ""))
    return fig


#: Colour families: predictions in blues, recordings in oranges (the same in every view).
PREDICTED_COLORS = ("#1f5fbf", "#4f9be8", "#0b3a7a", "#7fb8f0", "#2c7fb8", "#08519c")
RECORDED_COLORS = ("#e6700a", "#f4a259", "#a34700", "#ffbe7a", "#d95f02", "#fd8d3c")
_ACC_LABEL = {"specific_force": "accelerometer reading (m/s²)", "gravity_removed": "acceleration, 1 g removed (m/s²)",
              "kinematic": "acceleration (m/s²)"}
_LABELED_EVENTS = ("burnout", "apogee", "drogue", "main", "landing")


def track_colors(tracks) -> list[str]:
    """A stable colour per track: the n-th prediction and the n-th recording always get the same."""
    n = {"predicted": 0, "recorded": 0}
    out = []
    for tr in tracks:
        fam = PREDICTED_COLORS if tr.kind == "predicted" else RECORDED_COLORS
        out.append(fam[n[tr.kind] % len(fam)])
        n[tr.kind] += 1
    return out


def plot_comparison(tracks, path: str | Path, metrics=None) -> Path:
    """Figure: altitude, vertical velocity and (where any side has it) acceleration against time
    from liftoff for each track; labelled event lines; metrics (label, Metrics) pairs in a box."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    has_acc = any(tr.acceleration is not None for tr in tracks)
    n = 3 if has_acc else 2
    fig, axes = plt.subplots(n, 1, figsize=(11, 3.0 * n + 1), sharex=True, constrained_layout=True)
    ax_h, ax_v = axes[0], axes[1]
    colors = track_colors(tracks)
    t_end = max(float(tr.t[-1]) for tr in tracks)
    t0 = min(float(tr.t[0]) for tr in tracks)
    span = t_end - max(t0, -2.0)
    placed: list[float] = []  # event label times so far: labels closer than 2 % of the span are staggered
    for tr, color in zip(tracks, colors):
        style = "-" if tr.kind == "predicted" else "."
        kw = {"ms": 2.5} if tr.kind == "recorded" else {"lw": 1.5}
        label = tr.label if tr.kind in tr.label else f"{tr.label} ({tr.kind})"
        ax_h.plot(tr.t, tr.altitude, style, color=color, label=label, **kw)
        ax_v.plot(tr.t, tr.vertical_velocity, style, color=color, **kw)
        if has_acc and tr.acceleration is not None:
            axes[2].plot(tr.t, tr.acceleration, style, color=color, **kw)
        seen = set()
        for t_e, name in tr.events:
            if name in _LABELED_EVENTS and name not in seen:
                seen.add(name)
                for ax in axes:
                    ax.axvline(t_e, lw=0.7, ls="--", color=color, alpha=0.7)
                near = sum(1 for p in placed if abs(p - t_e) < 0.02 * span)
                placed.append(t_e)
                # Inside the axes (a label at the right edge is not cut), left of its line unless
                # at the right end, staggered down when another label is near.
                right_end = t_e > t_end - 0.03 * span
                ax_h.annotate(name, (t_e, 0.99 - 0.14 * near), xycoords=("data", "axes fraction"), rotation=90,
                              va="top", ha="left" if not right_end else "right", fontsize=7, color=color,
                              xytext=(2 if not right_end else -2, 0), textcoords="offset points")
    ax_h.set(ylabel="altitude AGL (m)", title="predicted vs recorded, aligned at liftoff")
    ax_v.set(ylabel="vertical velocity (m/s)")
    if has_acc:
        kinds = {tr.acceleration_kind for tr in tracks if tr.acceleration is not None} - {None}
        axes[2].set(ylabel=_ACC_LABEL.get(next(iter(kinds)), "acceleration (m/s²)") if len(kinds) == 1
                    else "acceleration (m/s²)")
    axes[-1].set(xlabel="time from liftoff (s)")
    for ax in axes:
        ax.grid(alpha=0.3)
        ax.set_xlim(max(t0, -2.0), t_end)
    ax_h.legend(fontsize=8, loc="center right")
    if metrics:
        lines = []
        for label, m in metrics:
            lines.append(f"{label}: apogee {m.predicted_apogee_m:.1f} m vs {m.recorded_apogee_m:.1f} m "
                         f"({m.apogee_error_pct:+.2f} %), apogee time {m.apogee_time_error_s:+.2f} s, "
                         f"ascent RMSE {m.altitude_rmse_m:.1f} m")
        ax_h.text(0.99, 0.72, "\n".join(lines), transform=ax_h.transAxes, fontsize=7.5, va="bottom", ha="right",
                  family="monospace", bbox=dict(boxstyle="round", fc="white", ec="0.7", alpha=0.9))
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=image_format(path))
    plt.close(fig)
    return Path(path)


def plot_dispersion(rows: list[dict], path: str | Path) -> Path:
    """A study's apogee histogram and landing points with their 1-3 sigma ellipses (image by extension)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Ellipse

    from ..analysis.studies import sigma_ellipse

    ok = [r for r in rows if r["error"] is None]
    fig, (ax_h, ax_m) = plt.subplots(1, 2, figsize=(12, 5), constrained_layout=True)
    ax_h.hist([r["apogee_m"] for r in ok], bins=max(10, int(math.sqrt(len(ok)))), color="tab:blue", alpha=0.8)
    ax_h.set(xlabel="apogee (m AGL)", ylabel="flights", title=f"apogee of {len(ok)} flights")
    pts = np.array([[r["landing_east_m"], r["landing_north_m"]] for r in ok])
    ax_m.plot(pts[:, 0], pts[:, 1], ".", ms=3, alpha=0.6, label="landing points")
    ax_m.plot([0], [0], "k^", label="pad")
    if len(pts) > 2:
        for k, color in ((1, "tab:green"), (2, "tab:orange"), (3, "tab:red")):
            c, (a, b), ang = sigma_ellipse(pts, k)
            ax_m.add_patch(Ellipse(c, 2 * a, 2 * b, angle=math.degrees(ang), fill=False, color=color,
                                   label=f"{k} sigma"))
    ax_m.set(xlabel="east (m)", ylabel="north (m)", title="landing points")
    ax_m.set_aspect("equal", adjustable="datalim")
    ax_m.legend(fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=image_format(path))
    plt.close(fig)
    return Path(path)


#: Bar colours of the sensitivity chart: first-order S1 and total ST.
SENSITIVITY_COLORS = {"S1": PREDICTED_COLORS[0], "ST": RECORDED_COLORS[0]}


def plot_sensitivity(indices: list[dict], path: str | Path, title: str | None = None, moments: dict | None = None) -> Path:
    """Sobol indices as grouped bars, one panel per output: per input its first-order S1 and
    total ST, each with its confidence half-width as an error bar (rows of
    analysis.sensitivity.INDEX_COLUMNS; moments: each output's mean and std for the titles)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outputs = list(dict.fromkeys(r["output"] for r in indices))
    inputs = list(dict.fromkeys(r["input"] for r in indices))
    ncols = min(2, len(outputs))
    nrows = math.ceil(len(outputs) / ncols)
    fig, axes = plt.subplots(nrows, ncols, figsize=(max(4.0, 1.2 * len(inputs) + 1.5) * ncols, 3.8 * nrows + 0.4),
                             constrained_layout=True, squeeze=False)
    for ax in axes.flat[len(outputs):]:
        ax.set_visible(False)
    x = np.arange(len(inputs))
    for ax, out in zip(axes.flat, outputs):
        rows = {r["input"]: r for r in indices if r["output"] == out}
        top = 1.0
        for off, key in ((-0.2, "S1"), (0.2, "ST")):
            v = np.array([rows[i][key] for i in inputs], dtype=float)
            e = np.array([rows[i][f"{key}_conf"] for i in inputs], dtype=float)
            ax.bar(x + off, np.nan_to_num(v), 0.4, yerr=np.nan_to_num(e), capsize=3, color=SENSITIVITY_COLORS[key],
                   label={"S1": "first order S1", "ST": "total ST"}[key])
            if np.isfinite(v + e).any():
                top = max(top, float(np.nanmax(v + e)))
        ax.axhline(0.0, color="0.3", lw=0.8)
        ax.set_xticks(x, inputs, rotation=20 if len(inputs) > 3 else 0)
        ax.set_ylim(min(0.0, min((r["S1"] - r["S1_conf"] for r in rows.values() if math.isfinite(r["S1"])),
                                 default=0.0)) - 0.02, top * 1.05)
        sub = ""
        if moments and out in moments:
            sub = f"\nstd {moments[out]['std']:.3g}"
        ax.set(ylabel="share of the output's variance", title=f"{out}{sub}")
        ax.grid(axis="y", alpha=0.3)
        ax.legend(fontsize=8, loc="upper right")
    if title:
        fig.suptitle(title)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=image_format(path))
    plt.close(fig)
    return Path(path)
