"""Every recorded flight of a folder against the model in every configuration (the records;
outputs.report.validate writes them as a report folder).

Each flight folder has a ``flight.toml`` manifest: ``name``, ``recorded`` (the log),
optionally ``rocket`` (a rocket TOML to simulate) and ``predictions`` (other predicted sides,
e.g. an OpenRocket export).  For a rocket, every frame with every method is flown, and the
whole flight with its parachutes where the rocket has recovery settings.
"""

from __future__ import annotations

import tomllib
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import ConfigError, DataFileError
from .compare import Track, compare_tracks, like_recorded, load_side, track_from_simulation
from ..flight.airbrakes import airbrake_settings

CONFIGS = [("xy", "euler", 0.01), ("xy", "rk4", 0.01), ("xy", "rk45", 0.05),
           ("pp", "euler", 0.01), ("pp", "rk4", 0.01), ("pp", "rk45", 0.05)]


@dataclass(frozen=True)
class FlightReport:
    name: str
    folder: Path
    recorded: Track
    rows: list  # [(configuration label, Track, Metrics)]


def load_manifest(folder: Path) -> dict:
    f = folder / "flight.toml"
    try:
        m = tomllib.loads(f.read_text(encoding="utf-8"))
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(f, f"not valid TOML: {exc}") from None
    problems = [f"{k} is missing" for k in ("name", "recorded") if k not in m]
    if problems:
        raise ConfigError(problems, str(f))
    return m


def validate_flight(folder: Path, time_offset_s: float | None = None) -> FlightReport:
    """time_offset_s: delay every prediction of the rocket (s); None = its [calibration] offset, else 0."""
    from ..flight.recovery import RecoverySettings
    from ..rocket import build_model, load_rocket
    from ..flight.simulate import Settings, settings_for, simulate

    m = load_manifest(folder)
    rec = load_side(str(folder / m["recorded"]), "recorded")
    rows = []
    if "rocket" in m:
        cfg = load_rocket(folder / m["rocket"])
        model = build_model(cfg)
        offset = time_offset_s if time_offset_s is not None else (cfg.time_offset_s or 0.0)
        for frame, method, dt in CONFIGS:
            r = simulate(model, Settings(frame=frame, method=method, dt_s=dt, rtol=1e-6), name=cfg.name,
                         airbrakes=airbrake_settings(cfg))
            tr = track_from_simulation(r, label=f"{frame}/{method}").shifted(offset)
            rows.append((tr.label, tr, compare_tracks(tr, rec)))
        if cfg.recovery is not None:
            st = settings_for(cfg)
            r = simulate(model, st, name=cfg.name, recovery=RecoverySettings(**cfg.recovery.__dict__),
                         airbrakes=airbrake_settings(cfg))
            tr = track_from_simulation(r, label=f"{st.frame}/{st.method} + parachutes").shifted(offset)
            rows.append((tr.label, tr, compare_tracks(tr, rec)))
        if "atmosphere" in m:
            # The launch day's weather (the manifest's atmosphere file), with the site and time of
            # the rocket file: the prediction a team would have made with that day's forecast.
            from dataclasses import replace

            wcfg = replace(cfg, atmosphere_file=folder / m["atmosphere"], ground_temperature_k=None,
                           ground_pressure_pa=None)
            st = settings_for(wcfg)
            rs = RecoverySettings(**wcfg.recovery.__dict__) if wcfg.recovery is not None else None
            r = simulate(build_model(wcfg), st, name=cfg.name, recovery=rs, airbrakes=airbrake_settings(wcfg))
            label = f"{st.frame}/{st.method}{' + parachutes' if rs else ''}, launch-day weather"
            tr = track_from_simulation(r, label=label).shifted(offset)
            rows.append((tr.label, tr, compare_tracks(tr, rec)))
    for p in m.get("predictions", []):
        tr = load_side(str(folder / p), "predicted")
        rows.append((tr.label, tr, compare_tracks(tr, rec)))
    rows = [(label, like_recorded(tr, rec), met) for label, tr, met in rows]
    return FlightReport(m["name"], folder, rec, rows)


def flight_folders(root: Path) -> list[Path]:
    return sorted(p.parent for p in Path(root).glob("*/flight.toml"))


def report_markdown(reports: list[FlightReport]) -> str:
    lines = ["# rocketfmu validation against recorded flights", "",
             "| flight | recorded apogee (m) | prediction | predicted apogee (m) | apogee error (%) "
             "| apogee time error (s) | ascent RMSE (m) |", "|" + "---|" * 7]
    for rep in reports:
        for label, _, m in rep.rows:
            lines.append(f"| {rep.name} | {m.recorded_apogee_m:.1f} | {label} | {m.predicted_apogee_m:.1f} "
                         f"| {m.apogee_error_pct:+.2f} | {m.apogee_time_error_s:+.2f} | {m.altitude_rmse_m:.1f} |")
    return "\n".join(lines) + "\n"
