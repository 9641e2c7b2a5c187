"""Regenerate the documentation pictures (docs/img/*.png) from the repo's own data, deterministically.

    .venv/bin/python viz/make_pictures.py [--only NAME ...] [--out docs/img]

Every picture comes from flightlogs/ and the shipped presets, with fixed seeds:

- trajectory.png  ``rocketfmu simulate --preset ndrt-2020 --atmosphere <ERA5> --plot``: NDRT 2020 in
  its launch day's ERA5 weather, with its parachutes (plot_flight);
- comparison.png  ``rocketfmu compare ndrt-2020 <Raven log> --atmosphere <ERA5> --plot``: the
  prediction against the Raven log (plot_comparison);
- rerun-2d.png    the Rerun viewer on that comparison: altitude, vertical velocity, acceleration;
- rerun-3d.png    the same comparison's 3-D flight paths (the Raven has no GPS: its path is its
  altitude above the pad, as the viewer's note says);
- rerun-map.png   a GPS flight on the map and in 3-D (ISSUIUC's Kairos booster, TeleMega);
- montecarlo.png  ``rocketfmu montecarlo --preset ndrt-2020 --recovery -n 200 --seed 1 ...`` in the
  ERA5 weather: apogees and the landing zone (plot_dispersion);
- weathercock.png the ascent's drift (docs/weather.md): ground tracks of NDRT 2020 in its ERA5 air and
  of Bella Lui in a steady 8 m/s westerly, with attitude, as the point mass (attitude = false) and
  rocketpy 1.13's 6-DOF and 3-DOF flights (tests/data/rocketpy_6dof);
- airbrakes.png   the apogee-targeting air brakes (docs/airbrakes.md): the irec preset with RocketPy's
  Calisto brake table, its target 150 m below the closed-brake apogee, exact and noisy barometer:
  altitude (with and without brakes, the target) and the deployment level against time.

The matplotlib pictures are made by the CLI itself (in-process), so they are what a user gets.
The Rerun pictures are recordings written with rocketfmu.outputs.rerun.log_tracks under a
blueprint of one view each (built here from rerun.blueprint, with the package's titles and
colours), photographed headless by viz/screenshot.py: the native viewer under Xvfb with Mesa's
software Vulkan, RUST_LOG=error (no notification toasts).  The map's tiles come from
OpenStreetMap: offline, the map is drawn on black.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import sys
import tempfile
import warnings
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE))

FLIGHTLOGS = ROOT / "flightlogs"
NDRT_ERA5 = FLIGHTLOGS / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"
NDRT_RAVEN = FLIGHTLOGS / "ndrt_2020" / "ndrt_2020_flight_data.csv"
KAIROS = FLIGHTLOGS / "samples" / "ISSUIUC_20240323_Kairos-Booster_TeleMega.csv"
#: Screen of the headless viewer, W x H pixels.
SCREEN = "1600x1000"
#: Monte Carlo: flights, seed and dispersions (an extra constant wind of up to 3 m/s from any
#: direction on top of ERA5's, drag and thrust within a few per cent).
MC_N, MC_SEED = 200, 1
MC_DISPERSE = ("wind_speed=uniform:0,3", "wind_direction=uniform:0,360", "cd_scale=normal:1,0.05",
               "thrust_scale=normal:1,0.02")


def _cli(argv: list[str]) -> None:
    """Run a rocketfmu command in-process, quietly; raise if it fails."""
    from rocketfmu.cli import main

    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = main(argv)
    if code:
        raise RuntimeError(f"rocketfmu {' '.join(argv)} exited {code}: {out.getvalue()[-2000:]}")


# -- matplotlib figures (the CLI's --plot) ---------------------------------------------------------

def trajectory(out: Path, tmp: Path) -> Path:
    _cli(["simulate", "--preset", "ndrt-2020", "--atmosphere", str(NDRT_ERA5), "--plot", str(out)])
    return out


def comparison(out: Path, tmp: Path) -> Path:
    _cli(["compare", "ndrt-2020", str(NDRT_RAVEN), "--atmosphere", str(NDRT_ERA5), "--plot", str(out)])
    return out


def montecarlo(out: Path, tmp: Path) -> Path:
    argv = ["montecarlo", "--preset", "ndrt-2020", "--recovery", "--atmosphere", str(NDRT_ERA5), "-n", str(MC_N),
            "--seed", str(MC_SEED), "-o", str(tmp / "montecarlo.csv"), "--plot", str(out)]
    for d in MC_DISPERSE:
        argv += ["--disperse", d]
    _cli(argv)
    return out


def weathercock(out: Path, tmp: Path) -> Path:
    import csv

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from rocketfmu import build_model, load_preset
    from rocketfmu.files import atomic_path
    from rocketfmu.flight.recovery import RecoverySettings
    from rocketfmu.flight.simulate import settings_for, simulate

    refs = ROOT / "tests" / "data" / "rocketpy_6dof"
    cases = [("NDRT 2020, ERA5 air of 2020-02-23", "ndrt_2020",
              load_preset("ndrt-2020").with_environment(atmosphere_file=NDRT_ERA5)),
             ("Bella Lui 2020, steady 8 m/s westerly", "bella_lui_2020_wind",
              load_preset("bella-lui-2020").with_overrides(wind_speed_m_s=8.0, wind_direction_deg=270.0))]
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2))
    for ax, (title, key, cfg) in zip(axes, cases):
        r = cfg.recovery
        rec = RecoverySettings(drogue_cd_area_m2=r.drogue_cd_area_m2, drogue_delay_s=r.drogue_delay_s,
                               main_cd_area_m2=r.main_cd_area_m2 or 0.0, main_altitude_m=r.main_altitude_m or 0.0,
                               main_delay_s=r.main_delay_s or 0.0)
        for label, c, style in (("rocketfmu, attitude (weathercocking)", cfg, dict(color="C0", lw=2.2)),
                                ("rocketfmu, point mass (attitude = false)", cfg.with_overrides(attitude=False),
                                 dict(color="C1", lw=1.6, ls="--"))):
            res = simulate(build_model(c), settings_for(c), recovery=rec)
            ax.plot(res.east, res.north, label=label, **style)
            apo = res.event("apogee")
            ax.plot([apo.east_m], [apo.north_m], "^", color=style["color"], ms=7)
        for dof, style in (("6dof", dict(color="k", lw=1.4)), ("3dof", dict(color="0.55", lw=1.2, ls=":"))):
            with open(refs / f"{key}_{dof}_track.csv", newline="") as fh:
                rows = [tuple(map(float, r)) for r in list(csv.reader(fh))[1:]]
            east, north, z = [r[1] for r in rows], [r[2] for r in rows], [r[3] for r in rows]
            ax.plot(east, north, label=f"rocketpy 1.13 {dof[0]}-DOF", **style)
            i = max(range(len(z)), key=z.__getitem__)
            ax.plot([east[i]], [north[i]], "^", color=style["color"], ms=7)
        ax.plot([0], [0], "k+", ms=12, mew=2)
        ax.set_title(title)
        ax.set_xlabel("east of the pad (m)")
        ax.set_ylabel("north of the pad (m)")
        ax.set_aspect("equal", adjustable="datalim")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="lower right", fontsize=8)
    fig.suptitle("Ground tracks, pad (+) to landing; triangles: apogee")
    fig.tight_layout()
    with atomic_path(out) as tmp_out:
        fig.savefig(tmp_out, dpi=110, format="png")
    plt.close(fig)
    return out


#: The air-brake picture: RocketPy's Calisto brake table (tests/data/README.md) on the irec preset,
#: its area (m^2, RocketPy's Calisto example: pi 0.0635^2), the target below the closed-brake apogee
#: (m), the controller's rate (Hz) and actuator (1/s), the noisy barometer's std (m) and seed.
AIRBRAKE_TABLE = ROOT / "tests" / "data" / "airbrakes" / "calisto_air_brakes_cd.csv"
AIRBRAKE_AREA_M2, AIRBRAKE_BELOW_M, AIRBRAKE_HZ, AIRBRAKE_RATE = 0.012668, 150.0, 10.0, 2.0
AIRBRAKE_NOISE_M, AIRBRAKE_SEED = 2.0, 1


def airbrake_flights(tmp: Path):
    """The irec preset with the Calisto brakes flown three ways: closed (simulate without air-brake
    settings: level 0 throughout), the built-in controller with exact readings, and with
    AIRBRAKE_NOISE_M of barometer noise; returns (target apogee m AGL, [(label, result), ...])."""
    from rocketfmu import build_model, load_rocket
    from rocketfmu.flight.airbrakes import AirbrakeSettings
    from rocketfmu.flight.simulate import settings_for, simulate
    from rocketfmu.rocket.config import preset_path

    # The file's schedule only makes the [airbrakes] table valid: each flight below gives its own settings.
    rocket = tmp / "irec_airbrakes.toml"
    rocket.write_text(preset_path("irec").read_text() + f'\n[airbrakes]\ndrag_file = "{AIRBRAKE_TABLE.as_posix()}"\n'
                      f"reference_area_m2 = {AIRBRAKE_AREA_M2}\nschedule = [[0.0, 0.0]]\n")
    cfg = load_rocket(rocket)
    model, settings = build_model(cfg), settings_for(cfg)
    closed = simulate(model, settings, name="closed")
    target = closed.summary.apogee_m - AIRBRAKE_BELOW_M
    flights = [("brakes closed", closed)]
    noisy = f"apogee controller, barometer noise {AIRBRAKE_NOISE_M:g} m (seed {AIRBRAKE_SEED})"
    for label, noise in (("apogee controller, exact barometer", 0.0), (noisy, AIRBRAKE_NOISE_M)):
        brakes = AirbrakeSettings(sampling_rate_hz=AIRBRAKE_HZ, max_rate_per_s=AIRBRAKE_RATE, target_apogee_m=target,
                                  sensor_noise_m=noise, seed=AIRBRAKE_SEED if noise else None)
        flights.append((label, simulate(model, settings, name=label, airbrakes=brakes)))
    return target, flights


def airbrakes(out: Path, tmp: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rocketfmu.files import atomic_path
    from rocketfmu.outputs.plots import AIRBRAKE_LABEL

    target, flights = airbrake_flights(tmp)
    styles = [dict(color="0.45", lw=1.6, ls=":"), dict(color="C0", lw=2.0, zorder=3),
              dict(color="C1", lw=1.0, alpha=0.85)]
    fig, (ax_h, ax_l) = plt.subplots(2, 1, figsize=(10, 7), sharex=True, height_ratios=(2.0, 1.0))
    t_end = max(r.summary.apogee_time_s for _, r in flights) + 4.0
    burnout = flights[0][1].event("burnout").time_s
    for (label, r), st in zip(flights, styles):
        keep = r.t <= t_end
        apo = r.summary.apogee_m
        ax_h.plot(r.t[keep], r.altitude[keep], label=f"{label}: apogee {apo:.1f} m"
                  + (f" ({apo - target:+.1f} m)" if r is not flights[0][1] else ""), **st)
        if r is not flights[0][1]:
            ax_l.plot(r.t[keep], np.asarray(r.airbrake_level)[keep], drawstyle="steps-pre", **st)
    ax_h.axhline(target, color="k", lw=1.0, ls="--", label=f"target apogee {target:.1f} m")
    for ax in (ax_h, ax_l):
        ax.axvline(burnout, color="tab:red", lw=0.8, ls="--")
        ax.grid(alpha=0.3)
    ax_h.annotate("burnout", (burnout, 0.02), xycoords=("data", "axes fraction"), xytext=(3, 0),
                  textcoords="offset points", color="tab:red", fontsize=8)
    # The upper climb, where the three part (150 m in 6.9 km).
    top = max(r.summary.apogee_m for _, r in flights)
    ax_h.set_ylim(top - 2500.0, top + 80.0)
    ax_h.set(ylabel="altitude AGL (m)",
             title=f"irec preset with RocketPy's Calisto air brakes ({AIRBRAKE_AREA_M2} m², {AIRBRAKE_HZ:g} Hz, "
                   f"at most {AIRBRAKE_RATE:g}/s): target {AIRBRAKE_BELOW_M:.0f} m below the closed apogee")
    ax_h.title.set_fontsize(10)
    ax_h.legend(loc="lower right", fontsize=8)
    ax_l.set(xlabel="time since ignition (s)", ylabel=AIRBRAKE_LABEL, ylim=(-0.05, 1.05),
             xlim=(0.0, t_end))
    fig.tight_layout()
    with atomic_path(out) as tmp_out:
        fig.savefig(tmp_out, dpi=110, format="png")
    plt.close(fig)
    return out


#: The Monte Carlo of the apogee controller: flights, seed, how far below the closed apogee its target
#: is (m: about two standard deviations of the closed-brake apogee under these dispersions, so most
#: flights can reach it), and the dispersions (analysis.studies syntax)
AIRBRAKE_MC_N, AIRBRAKE_MC_SEED, AIRBRAKE_MC_BELOW_M = 400, 1, 500.0
AIRBRAKE_MC = {"cd_scale": "normal:1,0.05", "airbrake_cd_scale": "normal:1,0.1", "airbrake_noise": "normal:0.3,0.1"}


def airbrake_montecarlo_rows(tmp: Path):
    """The Monte Carlo of docs/airbrakes.md: the irec preset with the Calisto brakes and the apogee
    controller (target AIRBRAKE_MC_BELOW_M below the closed apogee), AIRBRAKE_MC dispersed, through
    rocketfmu montecarlo's machinery; and the same rocket's Cd dispersed with the brakes closed.
    Returns (target m, controller rows, closed rows, the controller's summary)."""
    from rocketfmu.analysis.studies import StudySpec, monte_carlo_columns, parse_distribution, run_study, summarize

    target, flights = airbrake_flights(tmp)
    target = flights[0][1].summary.apogee_m - AIRBRAKE_MC_BELOW_M
    closed_file = tmp / "irec_airbrakes.toml"
    ctl_file = tmp / "irec_airbrakes_target.toml"
    ctl_file.write_text(closed_file.read_text().replace(
        "schedule = [[0.0, 0.0]]\n", f"max_rate_per_s = {AIRBRAKE_RATE}\ntarget_apogee_m = {target!r}\n"))
    dists = dict(parse_distribution(f"{k}={v}") for k, v in AIRBRAKE_MC.items())
    ctl = run_study(StudySpec(str(ctl_file), seed=AIRBRAKE_MC_SEED),
                    monte_carlo_columns(dists, AIRBRAKE_MC_N, AIRBRAKE_MC_SEED), workers=1, progress=False)
    closed = run_study(StudySpec(str(closed_file)), monte_carlo_columns({"cd_scale": dists["cd_scale"]}, AIRBRAKE_MC_N,
                                                                          AIRBRAKE_MC_SEED), workers=1, progress=False)
    return target, ctl, closed, summarize(ctl)


def airbrakes_montecarlo(out: Path, tmp: Path) -> Path:
    import warnings

    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    from rocketfmu.files import atomic_path

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # each flight's "open past the table's Mach" (docs say so once)
        target, ctl, closed, summary = airbrake_montecarlo_rows(tmp)
    a = summary["airbrakes"]
    e_ctl = np.array([r["apogee_m"] for r in ctl]) - target
    e_closed = np.array([r["apogee_m"] for r in closed]) - target
    fig, (ax, az) = plt.subplots(1, 2, figsize=(11, 4.8), width_ratios=(1.6, 1.0))
    lo = np.floor(min(e_ctl.min(), e_closed.min()) / 25.0) * 25.0
    hi = np.ceil(max(e_ctl.max(), e_closed.max()) / 25.0) * 25.0 + 25.0
    bins = np.arange(lo, hi, 25.0)
    w = a["within_m"]
    for axis in (ax, az):
        axis.axvspan(-w, w, color="tab:green", alpha=0.12, label=f"within {w:g} m of the target")
        axis.axvline(0.0, color="k", lw=1.0, ls="--")
        axis.grid(alpha=0.3)
    ax.hist(e_closed, bins=bins, color="0.6", alpha=0.8,
            label=f"brakes closed: mean {e_closed.mean():+.1f} m, std {e_closed.std(ddof=1):.1f} m")
    ax.hist(e_ctl, bins=bins, color="C0", alpha=0.85,
            label=f"apogee controller: mean {a['mean_error_m']:+.1f} m, std {a['error_std_m']:.1f} m")
    ax.set(xlabel=f"apogee - target (m); target {target:.1f} m AGL", ylabel="flights")
    ax.legend(loc="upper right", fontsize=8)
    zb = np.arange(-2.0 * w, 2.0 * w + 1.0, 2.0)
    az.hist(np.clip(e_ctl, zb[0], zb[-1]), bins=zb, color="C0", alpha=0.85)
    az.set(xlabel="apogee - target (m), controller (ends: beyond)", ylabel="flights",
           title=f"{100 * a['fraction_within']:.1f} % within {w:g} m", xlim=(zb[0], zb[-1]))
    az.title.set_fontsize(9)
    disp = ", ".join(f"{k} {v.split(':')[0]}({v.split(':')[1]})" for k, v in AIRBRAKE_MC.items())
    fig.suptitle(f"irec with the Calisto air brakes, {AIRBRAKE_MC_N} flights (rocketfmu montecarlo, seed "
                 f"{AIRBRAKE_MC_SEED}), target {AIRBRAKE_MC_BELOW_M:.0f} m below the closed apogee\n{disp}", fontsize=9)
    fig.tight_layout()
    with atomic_path(out) as tmp_out:
        fig.savefig(tmp_out, dpi=110, format="png")
    plt.close(fig)
    return out


# -- Rerun screenshots -----------------------------------------------------------------------------

def _ndrt_tracks():
    """NDRT 2020 predicted in its ERA5 weather (parachutes: the preset's [recovery]) and the Raven log."""
    from rocketfmu.analysis.compare import compare_tracks, load_side

    pred = load_side("ndrt-2020", "predicted", environment={"atmosphere_file": NDRT_ERA5})
    rec = load_side(str(NDRT_RAVEN), "recorded")
    return [pred, rec], [(pred.label, compare_tracks(pred, rec))]


def _record(path: Path, tracks, pairs, bp) -> Path:
    """An .rrd of the tracks (outputs.rerun.log_tracks, as `compare --rrd` logs them) under blueprint bp."""
    import rerun as rr

    from rocketfmu.outputs.rerun import log_tracks

    rec = rr.RecordingStream("rocketfmu")
    rec.save(str(path), default_blueprint=bp)
    log_tracks(rec, tracks, pairs)
    rec.flush()
    rec.disconnect()
    return path


def _time_panel(cursor_s: float | None):
    """The time panel; with cursor_s the cursor is held there (a looping 1 s selection, as
    outputs.rerun.blueprint does: the viewer has no "go to time")."""
    import rerun.blueprint as rrb
    from rerun.blueprint.components import AbsoluteTimeRange

    from rocketfmu.outputs.rerun import TIMELINE

    if cursor_s is None:
        return rrb.TimePanel(timeline=TIMELINE, state="collapsed")
    ns = int(round(cursor_s * 1e9))
    return rrb.TimePanel(timeline=TIMELINE, time_selection=AbsoluteTimeRange(ns, ns + 1_000_000_000),
                         loop_mode="Selection", play_state="Playing", playback_speed=40.0)


def _plots_blueprint(tracks, cursor_s):
    """The three time plots of outputs.rerun.blueprint, alone on the screen (the metrics document
    is left out: its eight-column table is cut beside the plots, and its heading fills a strip
    below them)."""
    import rerun as rr
    import rerun.blueprint as rrb

    from rocketfmu.outputs.rerun import entity_roots

    roots = entity_roots(tracks)
    t_end = max(float(t.t[-1]) for t in tracks)
    full = rrb.archetypes.TimeAxis(view_range=rr.TimeRange(start=rr.TimeRangeBoundary.absolute(seconds=-2.0),
                                                           end=rr.TimeRangeBoundary.absolute(seconds=t_end)))

    def plot(name, what):
        return rrb.TimeSeriesView(name=name, contents=[f"{r}/{what}" for r in roots], axis_x=full,
                                  plot_legend=rrb.PlotLegend(corner=rrb.Corner2D.RightTop))

    return rrb.Blueprint(
        rrb.Vertical(plot("Altitude (m AGL) against time from liftoff", "altitude"),
                     plot("Vertical velocity (m/s)", "vertical_velocity"),
                     plot("Acceleration as the altimeter measures it (m/s²)", "acceleration")),
        _time_panel(cursor_s), collapse_panels=True)


def _eye(tracks):
    """A camera looking at the middle of every path from across the drift (the side on which the
    paths part most), far enough for the whole extent to fit: positions in m east, north, up."""
    import numpy as np
    import rerun.blueprint as rrb

    pts = []
    for t in tracks:
        e = np.zeros_like(t.altitude) if t.east is None else np.asarray(t.east, float)
        n = np.zeros_like(t.altitude) if t.north is None else np.asarray(t.north, float)
        p = np.column_stack([e, n, np.asarray(t.altitude, float)])
        pts.append(p[np.all(np.isfinite(p), axis=1)])
    p = np.vstack(pts)
    lo, hi = p.min(axis=0), p.max(axis=0)
    centre = (lo + hi) / 2.0
    drift = hi[:2] + lo[:2]  # towards where the paths went, on the ground
    drift = drift / np.linalg.norm(drift) if np.linalg.norm(drift) > 1.0 else np.array([0.0, 1.0])
    side = np.array([drift[1], -drift[0]])  # 90 deg clockwise from the drift
    look = np.array([side[0], side[1], 0.35]) / np.linalg.norm([side[0], side[1], 0.35])
    dist = 1.3 * float(np.max(hi - lo))
    return rrb.EyeControls3D(kind="Orbital", position=(centre + dist * look).tolist(), look_target=centre.tolist(),
                             eye_up=[0.0, 0.0, 1.0])


def _space_blueprint(tracks, cursor_s, with_map: bool):
    """The 3-D paths of outputs.rerun.blueprint (and beside them the map), without the plots."""
    import rerun.blueprint as rrb

    from rocketfmu.outputs.rerun import _has_geo, entity_roots, map_zoom

    roots = entity_roots(tracks)
    space = rrb.Spatial3DView(name="Flight paths: m east, north, up from the pad", origin="/",
                              contents=[f"{r}/{w}" for r in roots for w in ("path", "marker", "event_points")],
                              eye_controls=_eye(tracks))
    if not with_map:
        return rrb.Blueprint(space, _time_panel(cursor_s), collapse_panels=True)
    geo = [r for r, t in zip(roots, tracks) if _has_geo(t)]
    world = rrb.MapView(name="Map", origin="/", contents=[f"{r}/geo/**" for r in geo],
                        zoom=map_zoom([(t.latitude, t.longitude) for t in tracks if _has_geo(t)], panel_px=700.0))
    return rrb.Blueprint(rrb.Horizontal(space, world), _time_panel(cursor_s), collapse_panels=True)


def _shoot(rrd: Path, out: Path) -> Path:
    from screenshot import screenshot

    return screenshot(rrd, out, SCREEN)


def rerun_2d(out: Path, tmp: Path) -> Path:
    tracks, pairs = _ndrt_tracks()
    cursor = tracks[0].apogee_time_s + 1.0
    return _shoot(_record(tmp / "rerun-2d.rrd", tracks, pairs, _plots_blueprint(tracks, cursor)), out)


def rerun_3d(out: Path, tmp: Path) -> Path:
    tracks, pairs = _ndrt_tracks()
    cursor = tracks[0].apogee_time_s + 1.0
    return _shoot(_record(tmp / "rerun-3d.rrd", tracks, pairs, _space_blueprint(tracks, cursor, False)), out)


def rerun_map(out: Path, tmp: Path) -> Path:
    from rocketfmu.analysis.compare import load_side

    rec = load_side(str(KAIROS), "recorded")
    tracks = [rec]
    bp = _space_blueprint(tracks, rec.apogee_time_s + 2.0, True)
    return _shoot(_record(tmp / "rerun-map.rrd", tracks, [], bp), out)


#: name -> (maker, needs the headless Rerun viewer)
PICTURES = {
    "trajectory": (trajectory, False),
    "comparison": (comparison, False),
    "rerun-2d": (rerun_2d, True),
    "rerun-3d": (rerun_3d, True),
    "rerun-map": (rerun_map, True),
    "montecarlo": (montecarlo, False),
    "weathercock": (weathercock, False),
    "airbrakes": (airbrakes, False),
    "airbrakes-montecarlo": (airbrakes_montecarlo, False),
}


def make(out_dir: Path, names=None) -> list[Path]:
    """Make the pictures named (all by default) as out_dir/NAME.png; returns their paths."""
    unknown = sorted(set(names or ()) - set(PICTURES))
    if unknown:
        raise SystemExit(f"--only {', '.join(unknown)}: unknown picture; choose from {', '.join(PICTURES)}")
    out_dir.mkdir(parents=True, exist_ok=True)
    made = []
    with tempfile.TemporaryDirectory() as tmp, warnings.catch_warnings():
        # The readers' warnings (e.g. the Raven's pad samples) are the CLI's business, not the pictures'.
        warnings.simplefilter("ignore")
        for name, (maker, _) in PICTURES.items():
            if names and name not in names:
                continue
            made.append(maker(out_dir / f"{name}.png", Path(tmp)))
    return made


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", action="append", metavar="NAME",
                    help=f"make only this picture (repeatable): {', '.join(PICTURES)}")
    ap.add_argument("--out", type=Path, default=ROOT / "docs" / "img", help="folder (default docs/img)")
    a = ap.parse_args(argv)
    for p in make(a.out, a.only):
        print(p)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
