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

A fit is not trusted blindly: fitted parameters whose correlation (from that covariance)
exceeds CORRELATION_LIMIT in magnitude, or values outside PLAUSIBLE, are named in warnings
(cd_scale and thrust_scale trade against each other on one altitude trace).  The fitted time
offset is part of the result and is written into the calibrated rocket file's [calibration]
table, which ``compare`` and ``validate`` apply, so all three report the same residuals.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from .compare import Track, track_from_simulation
from ..flight.airbrakes import airbrake_settings
from ..core.errors import ConfigError
from ..files import atomic_path

FITTABLE = ("cd_scale", "thrust_scale")
#: Plausible ranges of the fitted factors.  Drag: real rockets fly within about -30 %/+50 % of a
#: decent drag estimate; thrust: certified motors deliver their nominal impulse within about
#: +-10 % (NAR/TRA certification tolerance is of that order), so beyond +-15 % the fit is
#: absorbing something else (mass, drag, a baro error).
PLAUSIBLE = {"cd_scale": (0.7, 1.5), "thrust_scale": (0.85, 1.15)}
CORRELATION_LIMIT = 0.9


@dataclass(frozen=True)
class Calibration:
    names: tuple[str, ...]
    values: tuple[float, ...]
    sigmas: tuple[float, ...]
    time_offset_s: float  # recorded minus predicted time of the same altitude (nuisance)
    t_start_s: float  # fitted span: t_start_s to apogee, s from liftoff
    rmse_m: float  # over the fitted span, m
    apogee_m: float
    recorded_apogee_m: float
    evaluations: int
    ascent_rmse_m: float = math.nan  # over the whole ascent with the offset applied, as compare reports, m
    correlation: tuple = ()  # ((name_a, name_b, r), ...) between fitted parameters
    warnings: tuple[str, ...] = ()

    def as_dict(self) -> dict:
        return {"fitted": dict(zip(self.names, self.values)), "sigma": dict(zip(self.names, self.sigmas)),
                "time_offset_s": self.time_offset_s, "fit_start_s": self.t_start_s,
                "residual_rmse_m": self.rmse_m, "ascent_rmse_m": self.ascent_rmse_m,
                "predicted_apogee_m": self.apogee_m,
                "recorded_apogee_m": self.recorded_apogee_m, "evaluations": self.evaluations,
                "correlation": [{"a": a, "b": b, "r": r} for a, b, r in self.correlation],
                "warnings": list(self.warnings)}


def calibrate(recorded: Track, cfg, fit: tuple[str, ...] = ("cd_scale",)) -> Calibration:
    from scipy.optimize import least_squares

    from ..rocket import build_model
    from ..flight.simulate import settings_for, simulate

    bad = [f for f in fit if f not in FITTABLE]
    if bad or not fit:
        raise ConfigError(f"--fit {','.join(fit)!r}: allowed parameters are {', '.join(FITTABLE)}")
    from .compare import require_apogee

    require_apogee(recorded)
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
        c = configured(p)
        return track_from_simulation(simulate(build_model(c), settings, airbrakes=airbrake_settings(c)))

    def residuals(p):
        tr = predict(p[:-1])
        return np.interp(tt - p[-1], tr.t, tr.altitude) - hh

    x0 = np.concatenate([np.ones(len(fit)), [0.0]])
    lo = np.concatenate([np.full(len(fit), 0.2), [-2.0]])
    hi = np.concatenate([np.full(len(fit), 5.0), [2.0]])
    sol = least_squares(residuals, x0, bounds=(lo, hi), diff_step=1e-4, xtol=1e-10, ftol=1e-10)
    dof = max(1, len(tt) - len(x0))
    s2 = 2 * sol.cost / dof
    corr = []
    try:
        cov = np.linalg.inv(sol.jac.T @ sol.jac) * s2
        sig = tuple(float(math.sqrt(max(0.0, c))) for c in np.diag(cov)[:-1])
        d = np.sqrt(np.maximum(np.diag(cov), 1e-300))
        for i in range(len(fit)):
            for j in range(i + 1, len(fit)):
                corr.append((fit[i], fit[j], float(cov[i, j] / (d[i] * d[j]))))
    except np.linalg.LinAlgError:
        sig = tuple(math.nan for _ in fit)
    values = tuple(float(v) for v in sol.x[:-1])
    notes = []
    for a, b, r in corr:
        if abs(r) > CORRELATION_LIMIT:
            notes.append(f"{a} and {b} are strongly correlated on this log (r = {r:+.3f}): one altitude trace "
                         f"cannot tell them apart, so their values are not individually meaningful; fit {a} alone "
                         f"or fix {b} from a static test")
    for name, v in zip(fit, values):
        lo_p, hi_p = PLAUSIBLE[name]
        if not lo_p <= v <= hi_p:
            notes.append(f"{name} = {v:.3f} is outside its plausible range {lo_p:g} to {hi_p:g}: check the rocket's "
                         f"mass, motor and drag data and the log before trusting it")
    c = configured(sol.x[:-1])
    best = track_from_simulation(simulate(build_model(c), settings, airbrakes=airbrake_settings(c)))
    from .compare import compare_tracks
    offset = float(sol.x[-1])
    ascent = compare_tracks(best.shifted(offset), recorded).altitude_rmse_m
    return Calibration(tuple(fit), values, sig, offset, float(t_start),
                       float(np.sqrt(np.mean(sol.fun ** 2))), best.apogee_m, recorded.apogee_m, int(sol.nfev),
                       ascent, tuple(corr), tuple(notes))


def predict_base(cfg) -> Track:
    from ..rocket import build_model
    from ..flight.simulate import settings_for, simulate

    return track_from_simulation(simulate(build_model(cfg), settings_for(cfg), airbrakes=airbrake_settings(cfg)))


#: RocketConfig fields of the launch and environment options and their [launch] keys.
LAUNCH_KEYS = {"atmosphere_file": "atmosphere", "launch_time": "time"}


def write_calibrated(rocket_path: Path, cal: Calibration, out: Path, recorded: str | None = None,
                     launch: dict | None = None) -> Path:
    """The rocket file with the fitted scales applied, atomically.

    The document is edited in place with tomlkit, so the user's comments, order and layout stay;
    relative motor and drag paths are rewritten relative to ``out`` (unchanged when ``out`` is
    beside the rocket file).  A [calibration] table records what was fitted, the time offset
    (which compare and validate apply) and the log it came from.
    """
    import os

    import tomlkit

    rocket_path = Path(rocket_path)
    doc = tomlkit.parse(rocket_path.read_text(encoding="utf-8-sig"))
    vals = dict(zip(cal.names, cal.values))
    if "drag" not in doc:
        doc["drag"] = tomlkit.table()
    drag = doc["drag"]
    if "cd_scale" in vals:
        drag["scale"] = round(float(drag.get("scale", 1.0)) * vals["cd_scale"], 6)
    if "thrust_scale" in vals:
        if "scales" not in doc:
            doc["scales"] = tomlkit.table()
        scales = doc["scales"]
        scales["thrust_scale"] = round(float(scales.get("thrust_scale", 1.0)) * vals["thrust_scale"], 6)
    src_dir = rocket_path.resolve().parent
    out_dir = Path(out).resolve().parent

    def moved(p: str) -> str:
        if Path(p).expanduser().is_absolute():
            return p
        return Path(os.path.relpath(src_dir / p, out_dir)).as_posix()

    if launch:
        if "launch" not in doc:
            doc["launch"] = tomlkit.table()
        lt = doc["launch"]
        if "atmosphere_file" in launch:  # a weather file replaces measured ground conditions, and back
            for k in ("ground_temperature_k", "ground_pressure_pa"):
                lt.pop(k, None)
        elif "ground_temperature_k" in launch or "ground_pressure_pa" in launch:
            lt.pop("atmosphere", None)
        for field_name, value in launch.items():
            key = LAUNCH_KEYS.get(field_name, field_name)
            if field_name == "atmosphere_file":
                value = Path(os.path.relpath(Path(value).resolve(), out_dir)).as_posix()
            lt[key] = value

    for st in doc.get("stage", []):
        if "motor_file" in st:
            st["motor_file"] = moved(str(st["motor_file"]))
    tables = [drag] + [drag[k] for k in ("power_on", "power_off") if k in drag]
    for t in tables:
        if "file" in t:
            t["file"] = moved(str(t["file"]))
    if "launch" in doc and "atmosphere" in doc["launch"] and not (launch and "atmosphere_file" in launch):
        doc["launch"]["atmosphere"] = moved(str(doc["launch"]["atmosphere"]))
    cal_t = tomlkit.table()
    cal_t.comment("written by rocketfmu calibrate; compare and validate apply time_offset_s")
    for k, v in vals.items():
        cal_t[k] = round(v, 6)
    cal_t["time_offset_s"] = round(cal.time_offset_s, 6)
    cal_t["ascent_rmse_m"] = round(cal.ascent_rmse_m, 3)
    if recorded:
        cal_t["recorded"] = str(recorded)
    doc["calibration"] = cal_t
    with atomic_path(out) as tmp:
        Path(tmp).write_text(tomlkit.dumps(doc), encoding="utf-8")
        check_calibrated(rocket_path, tmp, cal)
    return out


def check_calibrated(rocket_path: Path, calibrated_path: Path, cal: Calibration) -> None:
    """Refuse a calibrated file that would fly another drag model or another apogee than the fit.

    The calibrated file must read back with the original's drag source (only its scale changed)
    and predict the fitted apogee (to 1e-5 relative: the scales are written to 6 decimals): a scale written where it switches the
    model (a [drag] holding only scale once meant the default profile) is a wrong answer."""
    from ..rocket import build_model, describe_drag, load_rocket
    from ..flight.simulate import settings_for, simulate

    orig, new = load_rocket(rocket_path), load_rocket(calibrated_path)
    same = replace(new.drag, scale=orig.drag.scale) == orig.drag and new.drag_source_given == orig.drag_source_given
    if not same:
        raise ConfigError(f"calibrate: the calibrated file would fly {describe_drag(new.drag)} where "
                          f"{rocket_path} flies {describe_drag(orig.drag)}; not written")
    apogee = simulate(build_model(new), settings_for(new), airbrakes=airbrake_settings(new)).summary.apogee_m
    if not math.isclose(apogee, cal.apogee_m, rel_tol=1e-5):
        raise ConfigError(f"calibrate: the calibrated file predicts apogee {apogee:.2f} m, the fit {cal.apogee_m:.2f} m; "
                          f"not written")
