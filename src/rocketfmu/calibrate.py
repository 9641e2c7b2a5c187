"""calibrate(): fit the drag scale (and optionally a thrust scale) to a recorded ascent.

Least squares (scipy.optimize.least_squares) on altitude against time over the recorded ascent,
the prediction interpolated onto the recorded samples.  Two choices make the fit robust to what
real altimeters do:
- a time offset is fitted with the scales (a nuisance parameter, reported): barometric altimeters
  lag the true altitude (NDRT 2020's Raven by about 0.5 s) and the liftoff time of a log is
  known to a sample or two;
- with the drag scale alone, only the coast (recorded burnout to apogee) is fitted: during the
  boost the baro readings are distorted (pressure transients, lag at high climb rates), and drag
  is what shapes the coast.  Fitting thrust_scale too uses the whole ascent from liftoff.
The uncertainty is the square root of the diagonal of s^2 (J^T J)^-1, s^2 the residual variance.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .compare import Track, track_from_simulation
from .core.errors import ConfigError
from .fileio import atomic_open

FITTABLE = ("cd_scale", "thrust_scale")


@dataclass(frozen=True)
class Calibration:
    names: tuple[str, ...]
    values: tuple[float, ...]
    sigmas: tuple[float, ...]
    time_offset_s: float  # recorded minus predicted time of the same altitude (nuisance)
    t_start_s: float  # fitted span: t_start_s to apogee, s from liftoff
    rmse_m: float
    apogee_m: float
    recorded_apogee_m: float
    evaluations: int

    def as_dict(self) -> dict:
        return {"fitted": dict(zip(self.names, self.values)), "sigma": dict(zip(self.names, self.sigmas)),
                "time_offset_s": self.time_offset_s, "fit_start_s": self.t_start_s,
                "residual_rmse_m": self.rmse_m, "predicted_apogee_m": self.apogee_m,
                "recorded_apogee_m": self.recorded_apogee_m, "evaluations": self.evaluations}


def calibrate(recorded: Track, cfg, fit: tuple[str, ...] = ("cd_scale",)) -> Calibration:
    from scipy.optimize import least_squares

    from .rocket import build_model
    from .simulate import settings_for, simulate

    bad = [f for f in fit if f not in FITTABLE]
    if bad or not fit:
        raise ConfigError(f"--fit {','.join(fit)!r}: allowed parameters are {', '.join(FITTABLE)}")
    i_apo = recorded.apogee_index
    t_start = 0.0
    if "thrust_scale" not in fit:
        burnout = next((t for t, name in recorded.events if name == "burnout"), None)
        if burnout is None:
            burnout = next((t for t, name in predict_base(cfg).events if name == "burnout"), 0.0)
        t_start = burnout
    asc = (recorded.t >= t_start) & (recorded.t <= recorded.t[i_apo]) & np.isfinite(recorded.altitude)
    tt, hh = recorded.t[asc], recorded.altitude[asc]
    if len(tt) < len(fit) + 2:
        raise ConfigError(f"the recorded ascent has {len(tt)} samples from {t_start:.2f} s: too few to fit")
    base_cd, base_thrust = cfg.drag.scale, cfg.thrust_scale
    settings = settings_for(cfg)

    def configured(p):
        vals = dict(zip(fit, p))
        return cfg.with_overrides(drag=replace(cfg.drag, scale=base_cd * vals.get("cd_scale", 1.0)),
                                  thrust_scale=base_thrust * vals.get("thrust_scale", 1.0))

    def predict(p) -> Track:
        return track_from_simulation(simulate(build_model(configured(p)), settings))

    def residuals(p):
        tr = predict(p[:-1])
        return np.interp(tt - p[-1], tr.t, tr.altitude) - hh

    x0 = np.concatenate([np.ones(len(fit)), [0.0]])
    lo = np.concatenate([np.full(len(fit), 0.2), [-2.0]])
    hi = np.concatenate([np.full(len(fit), 5.0), [2.0]])
    sol = least_squares(residuals, x0, bounds=(lo, hi), diff_step=1e-4, xtol=1e-10, ftol=1e-10)
    dof = max(1, len(tt) - len(x0))
    s2 = 2 * sol.cost / dof
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        sig = tuple(float(math.sqrt(max(0.0, c))) for c in np.diag(cov)[:-1])
    except np.linalg.LinAlgError:
        sig = tuple(math.nan for _ in fit)
    best = track_from_simulation(simulate(build_model(configured(sol.x[:-1])), settings))
    return Calibration(tuple(fit), tuple(float(v) for v in sol.x[:-1]), sig, float(sol.x[-1]), float(t_start),
                       float(np.sqrt(np.mean(sol.fun ** 2))), best.apogee_m, recorded.apogee_m, int(sol.nfev))


def predict_base(cfg) -> Track:
    from .rocket import build_model
    from .simulate import settings_for, simulate

    return track_from_simulation(simulate(build_model(cfg), settings_for(cfg)))


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(float(v)) if isinstance(v, float) else str(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def dumps_rocket(data: dict) -> str:
    """TOML text of a rocket document (scalars, tables, one array of tables 'stage')."""
    out = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, (dict, list)) or
           (isinstance(v, list) and not (v and isinstance(v[0], dict)))]
    for k, v in data.items():
        if isinstance(v, dict):
            out += ["", f"[{k}]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in v.items()]
    for k, v in data.items():
        if isinstance(v, list) and v and isinstance(v[0], dict):
            for item in v:
                out += ["", f"[[{k}]]"] + [f"{kk} = {_toml_value(vv)}" for kk, vv in item.items()]
    return "\n".join(out) + "\n"


def write_calibrated(rocket_path: Path, cal: Calibration, out: Path) -> Path:
    """The rocket file with the fitted scales applied (motor paths made absolute), atomically."""
    data = tomllib.loads(Path(rocket_path).read_text(encoding="utf-8"))
    vals = dict(zip(cal.names, cal.values))
    drag = data.setdefault("drag", {})
    if "cd_scale" in vals:
        drag["scale"] = float(drag.get("scale", 1.0)) * vals["cd_scale"]
    if "thrust_scale" in vals:
        scales = data.setdefault("scales", {})
        scales["thrust_scale"] = float(scales.get("thrust_scale", 1.0)) * vals["thrust_scale"]
    base = Path(rocket_path).resolve().parent
    for st in data.get("stage", []):
        if "motor_file" in st and not Path(st["motor_file"]).is_absolute():
            st["motor_file"] = str(base / st["motor_file"])
    if "file" in drag and not Path(drag["file"]).is_absolute():
        drag["file"] = str(base / drag["file"])
    data["description"] = (data.get("description", "") + " — calibrated: "
                           + ", ".join(f"{k} {v:.4f}" for k, v in vals.items())).strip(" —")
    with atomic_open(out) as fh:
        fh.write(dumps_rocket(data))
    return out
