"""Static plots of a SimulationResult (matplotlib, no display needed)."""

from __future__ import annotations

from pathlib import Path

from .fileio import atomic_path
from .simulate import SimulationResult

_EVENT_STYLE = {"rail_exit": "tab:green", "burnout": "tab:red", "separation": "tab:purple",
                "ignition": "tab:orange", "apogee": "tab:blue", "landing": "k"}


def plot_flight(result: SimulationResult, path: str | Path) -> Path:
    """PNG: trajectory (range against altitude), and altitude, speed and acceleration against time,
    with the events marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5), constrained_layout=True)
    (ax_tr, ax_alt), (ax_v, ax_a) = axes
    ax_tr.plot(result.x, result.altitude, lw=1.4)
    ax_tr.set(xlabel="range x (m)", ylabel="altitude AGL (m)", title="trajectory")
    ax_tr.set_aspect("equal", adjustable="datalim")
    for ax, y, label in ((ax_alt, result.altitude, "altitude AGL (m)"), (ax_v, result.speed, "speed (m/s)"),
                         (ax_a, result.acceleration, "acceleration (m/s²)")):
        ax.plot(result.t, y, lw=1.2)
        ax.set(xlabel="time since ignition (s)", ylabel=label)
        ax.grid(alpha=0.3)
    ax_tr.grid(alpha=0.3)
    seen = set()
    for e in result.events:
        color = _EVENT_STYLE.get(e.kind.value)
        if color is None:
            continue
        label = e.kind.value if e.kind.value not in seen else None
        seen.add(e.kind.value)
        ax_tr.plot(e.x_m, e.altitude_m, "o", color=color, ms=5, label=label)
        for ax in (ax_alt, ax_v, ax_a):
            ax.axvline(e.time_s, color=color, lw=0.8, ls="--")
    ax_tr.legend(loc="best", fontsize=8)
    s = result.summary
    fig.suptitle(f"{result.name or 'flight'} — {result.settings.frame}/{result.settings.method}: apogee "
                 f"{s.apogee_m:.1f} m at {s.apogee_time_s or 0:.2f} s, max speed {s.max_speed_m_s:.1f} m/s")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)


def plot_comparison(tracks, path: str | Path) -> Path:
    """PNG: altitude and vertical velocity against time from liftoff for each track, events marked."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax_h, ax_v) = plt.subplots(2, 1, figsize=(10, 7), sharex=True, constrained_layout=True)
    for tr in tracks:
        style = "-" if tr.kind == "predicted" else "."
        kw = {"ms": 2} if tr.kind == "recorded" else {"lw": 1.4}
        ax_h.plot(tr.t, tr.altitude, style, label=f"{tr.label} ({tr.kind})", **kw)
        ax_v.plot(tr.t, tr.vertical_velocity, style, **kw)
        for t_e, name in tr.events:
            if name in ("apogee", "burnout", "drogue", "main", "landing"):
                ax_h.axvline(t_e, lw=0.6, ls="--", color="gray")
    ax_h.set(ylabel="altitude AGL (m)", title="predicted vs recorded")
    ax_v.set(xlabel="time from liftoff (s)", ylabel="vertical velocity (m/s)")
    for ax in (ax_h, ax_v):
        ax.grid(alpha=0.3)
    ax_h.legend(fontsize=8)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
    return Path(path)
