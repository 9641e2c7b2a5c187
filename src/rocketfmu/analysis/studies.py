"""Sweeps and Monte Carlo dispersion: many flights, on all cores or on a Ray cluster.

Cases are plain dicts of parameter values, all drawn in the parent process from one seeded
generator, so a study gives the same rows whatever the number of workers or the engine.  Each
case is flown by :func:`run_case` (the library) or by a worker's FMU pair (``fmu=True``); a case
that fails reports its error in its row and the study goes on.  Rows are written to Parquet as
they arrive (row groups), so an interrupted study keeps what it finished.

Parameters: ``angle`` (deg), ``rail_length`` (m), ``site_elevation`` (m), ``cd_scale``,
``thrust_scale``, ``dry_mass_scale``, ``heading`` (the launch azimuth, deg clockwise from
north), ``wind_speed`` (m/s) and ``wind_direction`` (deg, where the wind blows from; without
it, a tailwind along the heading).  The flight is 3-D, so the landing points come out of the
physics: a dispersed wind makes the elongated landing ellipse a real wind would.  With an
atmosphere file, ``StudySpec.draw_weather`` draws one of the reanalysis file's times per case.

A rocket file with an [airbrakes] table flies its brakes in every case, and four more keys disperse
them (issue 24; valid only for such a rocket): ``airbrake_target`` (m AGL, the built-in
controller's target_apogee_m), ``airbrake_noise`` (m, its sensor_noise_m), ``airbrake_delay`` (s,
its sensor_delay_s) and ``airbrake_cd_scale`` (a factor on the brakes' Cd table).  For a rocket
whose brakes target an apogee, each row also has ``airbrake_target_m`` and ``apogee_error_m``
(apogee - target, m), and the summary an ``airbrakes`` block (airbrake_summary).  When its
controller has noise and ``airbrake_noise`` is a case key (or the file gives no seed), each case
flies its own noise seed, case_seed(StudySpec.seed, case index), recorded as the row's
``airbrake_seed``: a rerun with the same seed gives the same table, whatever the workers.
"""

from __future__ import annotations

import math
import os
import re
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError
from ..core.model import constant_wind, deflected_launch_angle_deg
from ..flight.simulate import Launch
from ..files import format_by_extension, part_path, publish

PARAMS = {
    "angle": "launch angle, deg", "rail_length": "rail length, m", "site_elevation": "site elevation, m",
    "cd_scale": "drag scale", "thrust_scale": "thrust scale", "dry_mass_scale": "dry-mass scale",
    "wind_speed": "constant wind, m/s (added to the atmosphere's)",
    "wind_direction": "where that wind blows from, deg clockwise from north",
    "heading": "launch azimuth, deg clockwise from north",
    "airbrake_target": "the air brakes' target apogee, m AGL ([airbrakes] target_apogee_m)",
    "airbrake_noise": "the air-brake controller's altitude noise, m ([airbrakes] sensor_noise_m; below 0 flies as 0)",
    "airbrake_delay": "the air-brake controller's reading delay, s ([airbrakes] sensor_delay_s; below 0 flies as 0)",
    "airbrake_cd_scale": "a factor on the air brakes' Cd table (below 0 flies as 0)",
}
#: The case keys of a rocket file's air brakes (PARAMS): valid only for a rocket with [airbrakes].
AIRBRAKE_CASE_KEYS = ("airbrake_target", "airbrake_noise", "airbrake_delay", "airbrake_cd_scale")
#: Of those, the built-in apogee controller's (refused for a rocket whose brakes fly a schedule).
AIRBRAKE_CONTROLLER_KEYS = ("airbrake_target", "airbrake_noise", "airbrake_delay")
#: Air-brake keys whose value is >= 0: a drawn negative value flies as 0 (a normal distribution's
#: tail: counted in the summary's airbrakes block); a sweep's negative value or a uniform
#: distribution reaching below 0 is refused.
AIRBRAKE_NONNEGATIVE_KEYS = ("airbrake_noise", "airbrake_delay", "airbrake_cd_scale")
#: The extra outputs of a rocket whose brakes target an apogee: the target flown, m AGL, and the
#: apogee's error, apogee_m - airbrake_target_m, m.
AIRBRAKE_OUTPUTS = ("airbrake_target_m", "apogee_error_m")
#: The output of a study that gives each case's controller its own noise seed (StudySpec.case_seeds).
SEED_OUTPUT = "airbrake_seed"
#: The airbrakes summary's band: the fraction of flights whose apogee is within this of their target, m.
WITHIN_M = 30.0
OUTPUTS = ("apogee_m", "apogee_time_s", "landing_distance_m", "landing_time_s", "max_speed_m_s", "max_mach",
           "max_acceleration_m_s2", "landing_east_m", "landing_north_m", "apogee_east_m", "apogee_north_m")
#: Numbers a flight of the kernel's Model.simulate_batch returns: OUTPUTS in order, then a status.
BATCH_OUTPUTS = len(OUTPUTS) + 1


# ------------------------------------------------------------------ parsing the CLI's specs

def parse_range(spec: str) -> list[float]:
    """'85:30:-5' (start:stop:step, stop included when on the grid) or '0.9,1.0,1.1'."""
    name, _, body = spec.partition("=")
    if not body or name not in PARAMS:
        raise ConfigError(f"--param {spec!r}: expected NAME=START:STOP:STEP or NAME=V1,V2,... with NAME one of "
                          f"{', '.join(PARAMS)}")
    try:
        if ":" in body:
            parts = [float(x) for x in body.split(":")]
            if len(parts) != 3 or parts[2] == 0 or (parts[1] - parts[0]) * parts[2] < 0:
                raise ValueError
            n = int(math.floor((parts[1] - parts[0]) / parts[2] + 1e-9)) + 1
            values = [parts[0] + i * parts[2] for i in range(n)]
        else:
            values = [float(x) for x in body.split(",") if x.strip()]
        if not values:
            raise ValueError
    except ValueError:
        raise ConfigError(f"--param {spec!r}: malformed range (START:STOP:STEP with a step towards STOP, "
                          "or a comma-separated list of numbers)") from None
    if name == "airbrake_target" and not all(v > 0 and math.isfinite(v) for v in values):
        raise ConfigError(f"--param {spec!r}: airbrake_target values must be finite numbers > 0 (m AGL)")
    if name in AIRBRAKE_NONNEGATIVE_KEYS and not all(v >= 0 and math.isfinite(v) for v in values):
        raise ConfigError(f"--param {spec!r}: {name} values must be finite numbers >= 0")
    return values


@dataclass(frozen=True)
class Distribution:
    kind: str  # "normal" (mu, sigma) or "uniform" (low, high)
    a: float
    b: float

    def draw(self, rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.normal(self.a, self.b, n) if self.kind == "normal" else rng.uniform(self.a, self.b, n)


def parse_distribution(spec: str) -> tuple[str, Distribution]:
    """'cd_scale=normal:1,0.05' or 'wind_speed=uniform:0,8'."""
    name, _, body = spec.partition("=")
    kind, _, args = body.partition(":")
    if name not in PARAMS:
        raise ConfigError(f"--disperse {spec!r}: unknown parameter {name!r}; allowed: {', '.join(PARAMS)}")
    try:
        a, b = (float(x) for x in args.split(","))
    except ValueError:
        raise ConfigError(f"--disperse {spec!r}: expected {name}=normal:MEAN,SIGMA or {name}=uniform:LOW,HIGH") from None
    if kind not in ("normal", "uniform") or (kind == "normal" and b < 0) or (kind == "uniform" and b < a):
        raise ConfigError(f"--disperse {spec!r}: expected {name}=normal:MEAN,SIGMA (SIGMA >= 0) or "
                          f"{name}=uniform:LOW,HIGH (LOW <= HIGH)")
    if name == "airbrake_target" and not (a > 0 and math.isfinite(a) and math.isfinite(b)):
        raise ConfigError(f"--disperse {spec!r}: airbrake_target's {'LOW' if kind == 'uniform' else 'MEAN'} must be "
                          f"a finite number > 0 (m AGL)")
    if name in AIRBRAKE_NONNEGATIVE_KEYS and kind == "uniform" and not a >= 0:
        raise ConfigError(f"--disperse {spec!r}: {name} is >= 0, so a uniform distribution's LOW must be >= 0 (a "
                          f"normal distribution's draws below 0 fly as 0)")
    return name, Distribution(kind, a, b)


def grid_cases(params: dict[str, list[float]]) -> list[dict]:
    """The full grid, last parameter fastest."""
    cases = [{}]
    for name, values in params.items():
        cases = [{**c, name: v} for c in cases for v in values]
    return cases


class Cases:
    """A study's cases as columns, made into dicts a chunk at a time (a million flights' cases are
    never a list of a million dicts).

    ``numbers``: name -> float64 array, 8 bytes per case and input; ``text``: name -> (labels,
    codes), the codes an integer array indexing the labels (the drawn weather times).  A case's
    keys are in ``names`` order (numbers, then text), as the rows' and the table's columns."""

    def __init__(self, numbers: dict[str, np.ndarray], text: dict[str, tuple] | None = None, n: int | None = None):
        self.numbers = {k: np.asarray(v, dtype=float) for k, v in numbers.items()}
        self.text = {k: (tuple(labels), np.asarray(codes)) for k, (labels, codes) in (text or {}).items()}
        lengths = {len(v) for v in self.numbers.values()} | {len(c) for _, c in self.text.values()}
        if n is not None:
            lengths.add(n)
        if len(lengths) > 1:
            raise ValueError(f"Cases: columns of different lengths {sorted(lengths)}")
        self.n = lengths.pop() if lengths else 0  # cases (n without columns: that many {} cases)
        self.names = tuple(self.numbers) + tuple(self.text)

    def __len__(self) -> int:
        return self.n

    def with_text(self, name: str, labels, codes) -> "Cases":
        """These cases with one more text input (codes index labels)."""
        return Cases(self.numbers, {**self.text, name: (labels, codes)}, self.n)

    def chunk(self, start: int, stop: int) -> "Cases":
        """Cases start..stop-1 (views: pickled, only their own values travel)."""
        return Cases({k: v[start:stop] for k, v in self.numbers.items()},
                     {k: (labels, c[start:stop]) for k, (labels, c) in self.text.items()}, len(range(self.n)[start:stop]))

    def columns(self) -> dict[str, list]:
        """Python values (float, or the text), per input."""
        cols = {k: v.tolist() for k, v in self.numbers.items()}
        for k, (labels, codes) in self.text.items():
            cols[k] = [labels[i] for i in codes.tolist()]
        return cols

    def __iter__(self):
        cols = self.columns()
        names = self.names
        if not names:
            yield from ({} for _ in range(self.n))
            return
        for values in zip(*(cols[k] for k in names)):
            yield dict(zip(names, values))


def grid_columns(params: dict[str, list[float]]) -> Cases:
    """grid_cases' grid as columns (the same cases in the same order, last parameter fastest)."""
    sizes = [len(v) for v in params.values()]
    n = math.prod(sizes)
    cols, inner = {}, n
    for (name, values), size in zip(params.items(), sizes):
        inner //= size
        cols[name] = np.tile(np.repeat(np.asarray(values, dtype=float), inner), n // (size * inner))
    return Cases(cols, n=n)


def monte_carlo_columns(dists: dict[str, Distribution], n: int, seed: int | None) -> Cases:
    """n cases drawn with numpy's default_rng(seed): each distribution's n values in turn, in
    the order given (so the same seed gives the same cases in any version that keeps it)."""
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"-n {n!r}: the number of flights must be >= 1")
    rng = np.random.default_rng(seed)
    return Cases({name: d.draw(rng, n) for name, d in dists.items()}, n=n)


def monte_carlo_cases(dists: dict[str, Distribution], n: int, seed: int | None) -> list[dict]:
    """monte_carlo_columns' cases as a list of dicts (small studies)."""
    return list(monte_carlo_columns(dists, n, seed))


def with_weather_times(cases: Cases, times: list[str], seed: int | None) -> Cases:
    """One of the reanalysis file's times per case, drawn with default_rng(seed + 1)."""
    rng = np.random.default_rng(None if seed is None else seed + 1)
    codes = rng.integers(0, len(times), len(cases))
    return cases.with_text("weather_time", times, codes.astype(np.min_scalar_type(max(len(times) - 1, 0))))


# ------------------------------------------------------------------ running one case

@dataclass(frozen=True)
class StudySpec:
    """What every case shares: the rocket (a TOML path or preset name), frame, method, recovery."""

    rocket: str
    frame: str | None = None
    method: str | None = None
    recovery: bool | None = None  # None: with the rocket's parachutes when it has [recovery]
    fmu: bool = False
    fmu_dir: str = "out/fmu"
    dt_s: float | None = None
    rtol: float | None = None
    #: RocketConfig changes of the environment options (a tuple of (field, value) pairs).
    environment: tuple = ()
    #: Draw one time of the atmosphere file per case (Monte Carlo over the day's weather).
    draw_weather: bool = False
    #: With fmu: the compiled native FMUs (the rocket, its launch day and weather embedded), built
    #: once by run_study into fmu_dir; fmu_paths then names them for the workers.
    native: bool = False
    fmu_paths: tuple = ()
    #: The study's seed (Monte Carlo's --seed): with case_seeds, each case's air-brake controller
    #: noise seed is case_seed(seed, case index).  None: run_study picks a fresh one when needed.
    seed: int | None = None
    #: Set by run_study when the study's air-brake controller has noise (the file's sensor_noise_m
    #: > 0 or airbrake_noise a case key) and either airbrake_noise is a case key or the file gives
    #: no seed: each case then flies its own seed (the row's airbrake_seed), not the file's.
    case_seeds: bool = False


#: Case keys the native RocketFMU has a parameter or input for (the rest is embedded at build time).
NATIVE_CASE_KEYS = frozenset({"angle", "rail_length", "cd_scale", "thrust_scale", "heading", "wind_speed",
                              "wind_direction"})


_CACHE: dict = {}


def base_config(spec: StudySpec):
    key = ("cfg", spec.rocket, spec.environment)
    if key not in _CACHE:
        from ..rocket import load_preset, load_rocket
        p = Path(spec.rocket)
        cfg = load_rocket(p) if p.suffix == ".toml" else load_preset(spec.rocket)
        _CACHE[key] = cfg.with_environment(**dict(spec.environment))
    return _CACHE[key]


def weather_times(spec: StudySpec) -> list[str]:
    """The UTC times (ISO text) of the study's reanalysis file, to draw from (draw_weather)."""
    from ..environment import atmosphere_kind, format_time

    cfg = base_config(spec)
    if cfg.atmosphere_file is None or atmosphere_kind(cfg.atmosphere_file) != "era5":
        raise ConfigError("--draw-weather needs a reanalysis atmosphere (--atmosphere FILE.nc, or the rocket's "
                          "[launch] atmosphere)")
    from ..environment.era5 import times_of

    times = [format_time(t) for t in times_of(cfg.atmosphere_file)]
    if len(times) == 1:
        from ..core.errors import warn
        warn(f"--draw-weather: {cfg.atmosphere_file} holds one time ({times[0]}); every case flies that air "
             "(a file with more times disperses the weather)")
    return times


def effective_case(case: dict) -> dict:
    """A drawn launch angle past the vertical (e.g. 90.4 deg from a +-1 deg tilt about vertical) is
    a tilt toward the opposite heading: 180 - angle at heading + 180 deg."""
    angle = case.get("angle")
    if angle is not None and 90.0 < angle <= 180.0:
        return {**case, "angle": 180.0 - angle, "heading": (case.get("heading", 0.0) + 180.0) % 360.0}
    return case


def file_airbrakes(spec: StudySpec):
    """The study's rocket's air brakes (flight.airbrakes.AirbrakeSettings of its [airbrakes]), or None."""
    from ..flight.airbrakes import airbrake_settings

    return airbrake_settings(base_config(spec))


def output_names(spec: StudySpec) -> tuple:
    """A study's outputs: OUTPUTS, then AIRBRAKE_OUTPUTS for a rocket whose brakes target an
    apogee, then SEED_OUTPUT when each case flies its own noise seed (StudySpec.case_seeds)."""
    key = ("outputs", spec)
    if key not in _CACHE:
        names = OUTPUTS
        brakes = file_airbrakes(spec)
        if brakes is not None and brakes.target_apogee_m is not None:
            names += AIRBRAKE_OUTPUTS
        if spec.case_seeds:
            names += (SEED_OUTPUT,)
        _CACHE[key] = names
    return _CACHE[key]


def case_seed(seed: int, index: int) -> int:
    """The air-brake controller's noise seed of case ``index`` (0, 1, ...) of a study seeded ``seed``:
    the first 32-bit word of numpy's SeedSequence([seed, index]) (an integer 0..2**32-1;
    ``numpy.random.SeedSequence([seed, index]).generate_state(1)[0]`` recomputes it).  It is the
    rocket file's [airbrakes] seed that re-flies that case alone."""
    return int(np.random.SeedSequence([int(seed), int(index)]).generate_state(1)[0])


def case_airbrakes(brakes, case: dict):
    """The air-brake settings (flight.airbrakes.AirbrakeSettings) a case flies: the rocket file's
    with the case's airbrake_target (target_apogee_m, m AGL), airbrake_noise (sensor_noise_m, m),
    airbrake_delay (sensor_delay_s, s) and airbrake_seed (seed); a negative noise or delay (a
    normal distribution's tail) flies as 0.  brakes None (no [airbrakes]) with an air-brake key is
    a ConfigError."""
    keys = [k for k in AIRBRAKE_CASE_KEYS if k in case]
    if brakes is None:
        if keys:
            raise ConfigError(f"{', '.join(keys)}: the rocket has no [airbrakes] table")
        return None
    ch = {}
    if "airbrake_target" in case:
        ch["target_apogee_m"] = float(case["airbrake_target"])
    if "airbrake_noise" in case:
        ch["sensor_noise_m"] = max(0.0, float(case["airbrake_noise"]))
    if "airbrake_delay" in case:
        ch["sensor_delay_s"] = max(0.0, float(case["airbrake_delay"]))
    if case.get(SEED_OUTPUT) is not None:
        ch["seed"] = int(case[SEED_OUTPUT])
    return replace(brakes, **ch) if ch else brakes


def scaled_airbrakes(table, factor: float):
    """The brakes' drag table (core.model.AirbrakeDrag) with every Cd times factor (>= 0; a
    negative factor flies as 0): the case key airbrake_cd_scale.  factor 1 gives the same numbers."""
    k = max(0.0, float(factor))
    return replace(table, cd=tuple(c * k for c in table.cd))


def run_case(spec: StudySpec, case: dict) -> dict:
    """Fly one case; the row holds the case's inputs, the summary outputs (output_names) and an
    error (or None)."""
    names = output_names(spec)
    row = dict(case)
    case = effective_case(case)
    try:
        out = _run_fmu(spec, case) if spec.fmu else _run_library(spec, case)
        row.update(out)
        row["error"] = None
    except Exception as exc:  # a failing case is reported in its row; the study goes on
        row.update({k: math.nan for k in names if k not in case})
        row["error"] = f"{type(exc).__name__}: {exc}"
    for k in names:
        if row.get(k) is None:
            row[k] = math.nan
    return row


def _launch_changes(cfg, case: dict) -> dict:
    """The RocketConfig fields a case's launch keys (LAUNCH_CASE_KEYS) change, as numbers: the
    drag's scale as "drag_scale" (one rule for _configured and the batch flights' _case_launch)."""
    ch = {}
    if "angle" in case:
        ch["angle_deg"] = case["angle"]
    if "rail_length" in case:
        ch["rail_length_m"] = case["rail_length"]
    if "cd_scale" in case:
        ch["drag_scale"] = cfg.drag.scale * case["cd_scale"]
    if "thrust_scale" in case:
        ch["thrust_scale"] = cfg.thrust_scale * case["thrust_scale"]
    if "heading" in case:
        ch["heading_deg"] = case["heading"] % 360.0
    if "wind_speed" in case:
        ch["wind_speed_m_s"] = abs(case["wind_speed"])
        if case["wind_speed"] < 0 and "wind_direction" not in case:  # a drawn negative speed: a headwind
            ch["wind_direction_deg"] = (ch.get("heading_deg", cfg.heading_deg)) % 360.0
    if "wind_direction" in case:
        ch["wind_direction_deg"] = case["wind_direction"] % 360.0
    return ch


def _configured(spec: StudySpec, case: dict):
    cfg = base_config(spec)
    ch = _launch_changes(cfg, case)
    if "drag_scale" in ch:
        ch["drag"] = replace(cfg.drag, scale=ch.pop("drag_scale"))
    if "site_elevation" in case:
        ch["site_elevation_m"] = case["site_elevation"]
    if "dry_mass_scale" in case:
        ch["dry_mass_scale"] = cfg.dry_mass_scale * case["dry_mass_scale"]
    if "weather_time" in case:
        ch["launch_time"] = case["weather_time"]
    if spec.frame:
        ch["frame"] = spec.frame
    if spec.method:
        ch["method"] = spec.method
    if spec.dt_s is not None:
        ch["dt_s"] = spec.dt_s
    if spec.rtol is not None:
        ch["rtol"] = spec.rtol
    return cfg.with_overrides(**ch) if ch else cfg


#: Case keys that leave the flight model as it is but for its launch values (flight.simulate.Launch):
#: their flights share one compiled model of the study's rocket.
LAUNCH_CASE_KEYS = NATIVE_CASE_KEYS
#: Case keys whose flights share the study's compiled model: the launch values, and the air brakes'
#: (the controller's settings, or the model's airbrakes table replaced by a scaled copy).
SHARED_MODEL_CASE_KEYS = LAUNCH_CASE_KEYS | frozenset(AIRBRAKE_CASE_KEYS) | {SEED_OUTPUT}


def _base_model(spec: StudySpec):
    key = ("model", spec.rocket, spec.environment)
    if key not in _CACHE:
        from ..rocket import build_model
        _CACHE[key] = build_model(base_config(spec))
    return _CACHE[key]


def _launch_of(cfg, model, ch: dict | None = None):
    """The Launch values build_model gives cfg (rocket.config.build_model's rules), for a cfg that
    differs from the model's own only in them; ch: _launch_changes' fields over cfg's."""
    ch = ch or {}
    angle = ch.get("angle_deg", cfg.angle_deg)
    rail = ch.get("rail_length_m", cfg.rail_length_m)
    if cfg.deflection:
        total = sum(s.structure_mass_kg + s.propellant_mass_kg for s in model.stages)
        angle = deflected_launch_angle_deg(angle, total, rail, cfg.rod_radius_m, cfg.rod_modulus_pa)
    along, east, north = constant_wind(ch.get("wind_speed_m_s", cfg.wind_speed_m_s),
                                       ch.get("wind_direction_deg", cfg.wind_direction_deg))
    return Launch(math.radians(angle), math.radians(ch.get("heading_deg", cfg.heading_deg) % 360.0), rail,
                  ch.get("drag_scale", cfg.drag.scale), ch.get("thrust_scale", cfg.thrust_scale), along, east, north)


def _launch_in_range(cfg, ch: dict) -> bool:
    """Whether _launch_changes' values pass rocket.config's range checks (_check_config's rules for
    these fields); a case that does not flies through run_case, which reports the problem."""
    angle = ch.get("angle_deg", cfg.angle_deg)
    wind = ch.get("wind_speed_m_s", cfg.wind_speed_m_s)
    direction = ch.get("wind_direction_deg", cfg.wind_direction_deg)
    return (0.0 <= angle <= 90.0 and ch.get("rail_length_m", cfg.rail_length_m) >= 0.0
            and ch.get("thrust_scale", cfg.thrust_scale) >= 0.0 and ch.get("drag_scale", cfg.drag.scale) > 0.0
            and -360.0 <= ch.get("heading_deg", cfg.heading_deg) <= 360.0 and 0.0 <= wind <= 100.0
            and (direction is None or -360.0 <= direction <= 360.0))


def _batch_flight(spec: StudySpec):
    """(compiled model, its simulate_batch arguments but the launches) when the study's library
    flights can fly as one kernel call a chunk (Model.simulate_batch): the compiled kernel, a
    rocket without air brakes, no per-case noise seeds; else None.  Which cases: _case_launch."""
    key = ("batch", spec)
    if key not in _CACHE:
        from ..core import accel

        _CACHE[key] = None
        if not spec.fmu and not spec.case_seeds and accel.AVAILABLE and file_airbrakes(spec) is None:
            try:
                _CACHE[key] = _batch_arguments(spec)
            except (ConfigError, ValueError):  # a bad study setting: each case's row says so (run_case)
                pass
    return _CACHE[key]


def _batch_arguments(spec: StudySpec):
    """_batch_flight's (compiled model, arguments), or None without a compiled whole-flight model;
    a bad setting raises as run_case would."""
    from ..core import accel
    from ..core.stepper import FlightStepper
    from ..flight.recovery import RecoverySettings

    cfg = _configured(spec, {})
    model = _base_model(spec)
    kern = accel.flight_model(model)
    settings = study_settings(cfg)
    if kern is None or not settings.max_time_s > 0:
        return None
    stepper = FlightStepper(model, settings.frame, settings.method, settings.dt_s, settings.rtol, settings.atol)
    rec = None
    if spec.recovery is not False and cfg.recovery is not None:
        rs = RecoverySettings(**cfg.recovery.__dict__).validated()
        rec = (rs.drogue_cd_area_m2, rs.drogue_delay_s, rs.main_cd_area_m2, rs.main_altitude_m, rs.main_delay_s)
    return kern, (accel.FRAME_IDS[stepper.frame], accel.METHOD_IDS[settings.method], settings.dt_s or 0.0,
                  stepper.rtol, stepper.atol, rec, settings.max_time_s)


def _case_launch(spec: StudySpec, case: dict):
    """The Launch a batch flight of this (effective) case flies, or None when the case must fly
    through run_case: a key other than the launch keys, or a value out of range."""
    if not case.keys() <= LAUNCH_CASE_KEYS:
        return None
    cfg = base_config(spec)
    try:
        ch = _launch_changes(cfg, case)
        if not _launch_in_range(cfg, ch):
            return None
    except TypeError:  # not a number (a hand-made case): run_case reports it
        return None
    return _launch_of(cfg, _base_model(spec), ch)


def study_settings(cfg):
    """The Settings of a study's trajectory-free flight: settings_for(cfg), but rk45 with no largest
    step unless the file (or --dt) gives one.  The 0.05 s default only sets how densely a
    trajectory is sampled, and a study keeps none: its events are located exactly and rk45's error
    control (rtol) sets the steps.  docs/studies.md "Step" gives what this moves against converged
    flights: NDRT's landing point 5e-6, a point mass's apogee and landing 1e-4, a step-end maximum
    up to 0.4 % (a point mass's largest acceleration)."""
    from ..flight.simulate import settings_for

    settings = settings_for(cfg)
    if settings.method == "rk45" and cfg.dt_s is None:
        settings = replace(settings, dt_s=None)
    return settings


def _run_library(spec: StudySpec, case: dict) -> dict:
    """One case through the library, without a trajectory (flight.simulate.simulate_summary: the
    compiled kernel flies the whole flight in one call; simulate() itself without the kernel)."""
    from ..flight.recovery import RecoverySettings
    from ..flight.simulate import simulate_summary

    cfg = _configured(spec, case)
    rec = RecoverySettings(**cfg.recovery.__dict__) if spec.recovery is not False and cfg.recovery is not None \
        else None
    from ..flight.airbrakes import airbrake_settings

    # the rocket file's air brakes fly in every case, with the case's air-brake keys
    brakes = case_airbrakes(airbrake_settings(cfg), case)
    shared = case.keys() <= SHARED_MODEL_CASE_KEYS
    if shared:
        model = _base_model(spec)
    else:
        from ..rocket import build_model
        model = build_model(cfg)
    if "airbrake_cd_scale" in case:
        model = replace(model, airbrakes=scaled_airbrakes(model.airbrakes, case["airbrake_cd_scale"]))
    # The built-in controller's predictor believes the rocket file's nominal rocket: every dispersed
    # input (the brakes' Cd, the rocket's, thrust, mass, wind) is one its flight computer does not know.
    belief = _base_model(spec) if brakes is not None and brakes.target_apogee_m is not None else None
    s, _ = simulate_summary(model, study_settings(cfg), recovery=rec, launch=_launch_of(cfg, model) if shared else None,
                            airbrakes=brakes, airbrake_belief=belief)
    out = {k: getattr(s, k) for k in OUTPUTS}
    if brakes is not None and brakes.target_apogee_m is not None:
        out["airbrake_target_m"] = float(brakes.target_apogee_m)
        out["apogee_error_m"] = s.apogee_m - out["airbrake_target_m"]
    return out


def _fmu_pair(spec: StudySpec):
    """This worker's FMU instances, loaded once and reset between runs."""
    key = ("fmu", spec.fmu_dir, spec.fmu_paths)
    if key not in _CACHE:
        from ..fmu.master import FmuInstance, ensure_fmus
        rocket, recovery = spec.fmu_paths or ensure_fmus(spec.fmu_dir)
        _CACHE[key] = (FmuInstance(rocket, f"rocket-{os.getpid()}"), FmuInstance(recovery, f"recovery-{os.getpid()}"))
    return _CACHE[key]


def _run_fmu(spec: StudySpec, case: dict) -> dict:
    from ..fmu.master import FmuError, RawReals, raw_step, refuse_airbrakes
    from ..flight.recovery import RecoverySettings
    from ..rocket import preset_path
    from ..flight.simulate import settings_for

    cfg = _configured(spec, case)
    path = str(Path(spec.rocket).resolve()) if spec.rocket.endswith(".toml") else str(preset_path(spec.rocket))
    refuse_airbrakes({"rocket_file": path})  # this loop does not drive airbrake_level
    rocket, chute = _fmu_pair(spec)
    params = {"rocket_file": path, "frame": {"xy": 1, "pp": 2}[cfg.frame],
              "method": {"euler": 1, "rk4": 2, "rk45": 3}[cfg.method], "dt": settings_for(cfg).dt_s,
              "rtol": cfg.rtol, "launch_angle": cfg.angle_deg, "rail_length": cfg.rail_length_m,
              "site_elevation": cfg.site_elevation_m, "cd_scale": case.get("cd_scale", 1.0),
              "thrust_scale": case.get("thrust_scale", 1.0), "dry_mass_scale": case.get("dry_mass_scale", 1.0),
              "heading": cfg.heading_deg}
    if spec.native:
        # the native FMU embeds the study's rocket, site, day and weather: the rest are its parameters
        for k in ("rocket_file", "site_elevation", "dry_mass_scale"):
            del params[k]
    elif cfg.latitude_deg is not None:
        params.update(latitude=cfg.latitude_deg, longitude=cfg.longitude_deg)
    if cfg.launch_time and not spec.native:
        params["launch_time"] = cfg.launch_time
    if cfg.atmosphere_file is not None and not spec.native:
        params["atmosphere_file"] = str(Path(cfg.atmosphere_file).resolve())
    if (cfg.ground_temperature_k is not None or cfg.ground_pressure_pa is not None) and not spec.native:
        raise ConfigError("ground temperature/pressure are not RocketFMU parameters: fly --fmu with an atmosphere "
                          "file (e.g. 'rocketfmu weather' writes a CSV profile)")
    # The rocket file's constant wind is already in the FMU's model (it reads the same file);
    # the case's wind replaces it through the inputs.
    along = east = north = 0.0
    if "wind_speed" in case or "wind_direction" in case:
        from ..core.model import constant_wind

        base = base_config(spec)
        case_wind = constant_wind(cfg.wind_speed_m_s, cfg.wind_direction_deg)
        file_wind = constant_wind(base.wind_speed_m_s, base.wind_direction_deg)
        along, east, north = (a - b for a, b in zip(case_wind, file_wind))
    use_rec = spec.recovery is not False and cfg.recovery is not None
    rec = RecoverySettings(**cfg.recovery.__dict__) if use_rec else RecoverySettings()
    for f in (rocket, chute):
        f.fmu.reset()
    rocket.initialize(0.0, params)
    chute.initialize(0.0, {"drogue_cd_area": rec.drogue_cd_area_m2, "drogue_delay": rec.drogue_delay_s,
                           "main_cd_area": rec.main_cd_area_m2, "main_altitude": rec.main_altitude_m,
                           "main_delay": rec.main_delay_s})
    names = ("apogee", "apogee_time", "landing_time", "x", "speed", "mach", "acceleration", "altitude", "vy", "east",
             "north")
    out = RawReals(rocket, names)
    RawReals(rocket, ("wind_speed", "wind_east", "wind_north")).set(along, east, north)
    r_step, c_step = raw_step(rocket), raw_step(chute)
    rin, area, chute_in = RawReals(chute, ("altitude", "vertical_velocity")), RawReals(chute, ("cd_area",)), \
        RawReals(rocket, ("chute_cd_area",))
    step, t, n = 0.05, 0.0, 0
    vmax = mmax = amax = 0.0
    area_set = 0.0
    vals = out.get()
    while t < 3600.0:
        if use_rec:
            rin.set(vals[7], vals[8])
            c_step(t, step)
            a = area.get()[0]
            if a != area_set:  # FMI inputs keep their value: set only on change
                chute_in.set(a)
                area_set = a
        r_step(t, step)
        n += 1
        t = n * step
        vals = out.get()
        vmax, mmax, amax = max(vmax, vals[4]), max(mmax, vals[5]), max(amax, vals[6])
        if vals[2] >= 0:
            break
    else:
        raise FmuError("RocketFMU did not land within 3600 s")
    # The peaks are sampled at the communication points (the library's at every internal step).
    return {"apogee_m": vals[0], "apogee_time_s": vals[1], "landing_distance_m": vals[3], "landing_time_s": vals[2],
            "max_speed_m_s": vmax, "max_mach": mmax, "max_acceleration_m_s2": amax, "landing_east_m": vals[9],
            "landing_north_m": vals[10], "apogee_east_m": math.nan, "apogee_north_m": math.nan}


# ------------------------------------------------------------------ engines

#: Cases per task at most: few round trips for sub-millisecond flights, yet a study writes as it
#: goes and the load balances (at least 4 tasks per worker).
MAX_CHUNK = 250

#: This worker process's study (set once by the pool's initializer: the tasks carry only cases).
_WORKER_SPEC: StudySpec | None = None


def _init_worker(spec: StudySpec) -> None:
    global _WORKER_SPEC
    _WORKER_SPEC = spec
    once_per_kind()


class once_per_kind:
    """Warnings shown once per kind: a study's flights warn alike with other numbers (the air brakes
    open past their table's Mach, a target out of reach), which would print one line a flight.  The
    first of each kind (its text with the numbers taken out) is shown, saying that the others are
    not; later ones are dropped.  Installed for good in a worker process (_init_worker, the Ray
    task's first call), for a study's duration in-process (a context manager)."""

    _NUMBER = re.compile(r"[-+]?\d+(?:\.\d*)?(?:[eE][-+]?\d+)?")

    def __init__(self):
        import warnings

        self._warnings = warnings
        self._saved = warnings.showwarning
        if getattr(self._saved, "_rocketfmu_once", False):
            self._saved = None  # already installed (a worker): nothing to do or undo
            return
        seen: set = set()
        show = self._saved

        def showwarning(message, category, filename, lineno, file=None, line=None):
            key = (category, self._NUMBER.sub("#", str(message)))
            if key in seen:
                return
            seen.add(key)
            show(f"{message} (the study's other warnings of this kind are not repeated)", category, filename, lineno,
                 file, line)

        showwarning._rocketfmu_once = True
        warnings.showwarning = showwarning

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        if self._saved is not None:
            self._warnings.showwarning = self._saved
        return False


def _run_chunk(task):
    """Fly a chunk of cases: task = (spec, or None for the worker's; start, the first case's
    index; cases, a list of dicts or a Cases).  Returns (start, outputs, errors): outputs a
    float64 array (len(OUTPUTS), cases), errors [(offset in the chunk, text)] of the failed
    cases.  Compact: the inputs stay with the caller, which has them."""
    spec, start, cases = task
    spec = _WORKER_SPEC if spec is None else spec
    names = output_names(spec)
    outputs = np.empty((len(names), len(cases)))
    errors = []
    cases = list(cases)  # a Cases chunk: its rows as dicts
    batch = _batch_flight(spec)
    alone = range(len(cases))
    if batch is not None:
        # the launch-only cases in one kernel call (the same flights run_case flies, to the bit);
        # the others, and any the kernel could not fly, through run_case (which reports why)
        launches, where = [], []
        for j, case in enumerate(cases):
            la = _case_launch(spec, effective_case(case))
            if la is not None:
                launches.extend((la.launch_angle_rad, la.heading_rad, la.rail_length_m, la.cd_scale, la.thrust_scale,
                                 la.wind_along_m_s, la.wind_east_m_s, la.wind_north_m_s))
                where.append(j)
        if where:
            kern, args = batch
            res = np.frombuffer(kern.simulate_batch(*args, np.array(launches).tobytes()))
            res = res.reshape(len(where), BATCH_OUTPUTS)
            ok = res[:, -1] == 0.0
            idx = np.asarray(where)
            outputs[:, idx[ok]] = res[ok, :len(names)].T
            done = set(idx[ok].tolist())
            alone = [j for j in range(len(cases)) if j not in done]
    for j in alone:
        case = cases[j]
        if spec.case_seeds:  # its own noise seed, from the study's seed and the case's index
            case = {**case, SEED_OUTPUT: float(case_seed(spec.seed, start + j))}
        row = run_case(spec, case)
        outputs[:, j] = [math.nan if row.get(k) is None else row[k] for k in names]
        if row.get("error") is not None:
            errors.append((j, row["error"]))
    return start, outputs, errors


def run_cases(spec: StudySpec, cases) -> tuple:
    """Fly cases as a study's worker flies a chunk of them (the launch-only cases in one kernel
    call, the rest through run_case): (outputs, errors), outputs a float64 array
    (len(output_names(spec)), len(cases)), errors [(index, text)] of the failed cases."""
    _, outputs, errors = _run_chunk((spec, 0, cases))
    return outputs, errors


def _run_chunk_ray(spec, start, cases):
    once_per_kind()  # the Ray worker's process: for good
    return _run_chunk((spec, start, cases))


def _rows_of(start: int, cases, outputs: np.ndarray, errors: list, names=OUTPUTS) -> list[dict]:
    """run_case's rows of a chunk's result, with their case index first (names: the outputs')."""
    err = dict(errors)
    return [{"case": start + j, **case, **dict(zip(names, out)), "error": err.get(j)}
            for j, (case, out) in enumerate(zip(cases, outputs.T.tolist()))]


def _columns_of(start: int, cases, outputs: np.ndarray, errors: list, names=OUTPUTS) -> dict:
    """A chunk's result as table columns (case, the inputs, the outputs (names), error)."""
    n = outputs.shape[1]
    cols = {"case": np.arange(start, start + n, dtype=np.int64)}
    if isinstance(cases, Cases):
        cols.update(cases.numbers)
        cols.update({k: v for k, v in cases.columns().items() if k in cases.text})
    else:
        for k in dict.fromkeys(k for c in cases for k in c):
            cols[k] = [c.get(k) for c in cases]
    cols.update(zip(names, outputs))
    err = [None] * n
    for j, e in errors:
        err[j] = e
    cols["error"] = err
    return cols


class Progress:
    """A one-line progress bar on stderr, shown once a study has run for a second (TTY only):
    flights done, flights per second since the start and the time left at that rate."""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()
        self.width = 0  # of the last line drawn: a shorter one is padded over it

    def update(self, n: int) -> None:
        self.done += n
        elapsed = time.perf_counter() - self.t0
        if self.enabled and elapsed > 1.0:
            frac = self.done / self.total if self.total else 1.0
            rate = self.done / elapsed  # flights/s
            left = (self.total - self.done) / rate if rate > 0 else math.inf  # s
            bar = "#" * int(30 * frac)
            line = (f"[{bar:<30}] {self.done}/{self.total} flights, {elapsed:.1f} s, "
                    f"{rate:.0f} flights/s, {duration_text(left)} left")
            self.stream.write("\r" + line.ljust(self.width))
            self.width = len(line)
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and time.perf_counter() - self.t0 > 1.0:
            self.stream.write("\n")


def duration_text(seconds: float) -> str:
    """'42 s', '3 min 05 s', '2 h 07 min' (seconds in, rounded to the shown unit)."""
    if not math.isfinite(seconds):
        return "? s"
    s = int(round(seconds))
    if s < 60:
        return f"{s} s"
    if s < 3600:
        return f"{s // 60} min {s % 60:02d} s"
    return f"{s // 3600} h {s // 60 % 60:02d} min"


def run_study(spec: StudySpec, cases, out: str | Path | None = None, workers: int | None = None,
              engine: str = "local", address: str | None = None, progress: bool = True) -> list[dict]:
    """Fly every case; rows in case order (each run_case's row with its index as 'case').

    cases: a list of dicts, or a Cases.  workers: processes for the local engine (default: all
    cores); engine 'ray' runs the same chunks as Ray tasks (address: an existing cluster).  out:
    also write the table (Parquet or CSV by the extension), as :func:`stream_study`.  The rows
    are all kept: for large studies, stream_study and summarize_table."""
    rows: list = [None] * len(cases)

    def keep(start, part, outputs, errors, names):
        rows[start:start + outputs.shape[1]] = _rows_of(start, part, outputs, errors, names)

    _drive(spec, cases, out, workers, engine, address, progress, keep)
    return rows


def stream_study(spec: StudySpec, cases, out: str | Path, workers: int | None = None, engine: str = "local",
                 address: str | None = None, progress: bool = True) -> int:
    """Fly every case into the table out (Parquet or CSV), keeping no rows: the memory it takes
    does not grow with the number of flights, but for the cases themselves (a Cases: 8 bytes a
    flight and input).  The table is written in case order as chunks finish (a chunk that
    finishes early waits, within a bounded window, for those before it), into a .part file
    that becomes out at the end, also when the study is interrupted (with the rows finished).
    Returns the number of flights."""
    if out is None:
        raise ConfigError("stream_study: give the table to write (out)")
    return _drive(spec, cases, out, workers, engine, address, progress, None)


def _airbrakes_prepared(spec: StudySpec, names: set) -> StudySpec:
    """The air-brake case keys checked against the study's rocket (each problem one ConfigError
    line), and case_seeds set (with a fresh seed when the spec has none) when its controller has
    noise and airbrake_noise is a case key or the file gives no seed."""
    keys = [k for k in AIRBRAKE_CASE_KEYS if k in names]
    brakes = file_airbrakes(spec)
    if keys and brakes is None:
        raise ConfigError(f"{', '.join(keys)}: rocket {spec.rocket!r} has no [airbrakes] table; the air-brake "
                          f"keys ({', '.join(AIRBRAKE_CASE_KEYS)}) disperse a rocket file's air brakes")
    ctl = [k for k in keys if k in AIRBRAKE_CONTROLLER_KEYS]
    if ctl and brakes.target_apogee_m is None:
        raise ConfigError(f"{', '.join(ctl)}: rocket {spec.rocket!r} flies its air brakes on a schedule "
                          f"([airbrakes] schedule), and {', '.join(ctl)} {'is' if len(ctl) == 1 else 'are'} the "
                          f"built-in apogee controller's (give the file target_apogee_m instead of schedule); a "
                          f"schedule's brakes may disperse airbrake_cd_scale")
    if brakes is not None and brakes.target_apogee_m is not None and not spec.case_seeds:
        dispersed = "airbrake_noise" in names
        if (dispersed or brakes.sensor_noise_m > 0.0) and (dispersed or brakes.seed is None):
            if spec.seed is not None and (not isinstance(spec.seed, int) or isinstance(spec.seed, bool) or spec.seed < 0):
                raise ConfigError(f"--seed {spec.seed!r}: the seed of the air brakes' noise must be an integer >= 0")
            seed = spec.seed if spec.seed is not None else int(np.random.SeedSequence().entropy)
            spec = replace(spec, case_seeds=True, seed=seed)
    return spec


def _prepared(spec: StudySpec, names: set) -> StudySpec:
    """The spec the workers get: the air-brake keys checked (_airbrakes_prepared); with FMUs,
    built once here, before the workers start."""
    spec = _airbrakes_prepared(spec, names)
    if spec.fmu and base_config(spec).airbrakes is not None:
        raise ConfigError(f"--fmu: rocket {base_config(spec).name!r} has [airbrakes]; a study's FMU cases do not "
                          "drive the RocketFMU's airbrake_level, so its brakes would fly closed: fly the study "
                          "in-process (without --fmu), which flies its brakes")
    if spec.fmu and spec.native:
        from ..fmu.master import native_fmus_for

        other = sorted(names - NATIVE_CASE_KEYS)
        if other:
            raise ConfigError(f"--native: the native RocketFMU embeds {', '.join(other)} at build time and cannot "
                              f"vary it per flight; fly these studies without --native (the Python FMU), or "
                              f"disperse only {', '.join(sorted(NATIVE_CASE_KEYS))}")
        rocket, recovery = native_fmus_for(base_config(spec), spec.fmu_dir)
        return replace(spec, fmu_paths=(str(rocket), str(recovery)))
    if spec.fmu:
        from ..fmu.master import ensure_fmus
        ensure_fmus(spec.fmu_dir)
    return spec


def _drive(spec, cases, out, workers, engine, address, progress, on_rows) -> int:
    if engine not in ("local", "ray"):
        raise ConfigError(f"--engine {engine!r}: allowed are local and ray")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ConfigError(f"workers {workers!r} must be >= 1")
    columnar = isinstance(cases, Cases)
    spec = _prepared(spec, set(cases.names) if columnar else {k for c in cases for k in c})
    n = len(cases)
    chunk = max(1, min(MAX_CHUNK, n // (4 * workers) or 1))

    def part(start):
        return cases.chunk(start, min(n, start + chunk)) if columnar else cases[start:start + chunk]

    names_out = output_names(spec)
    bar = Progress(n) if progress else None
    sink = open_sink(out) if out is not None else None
    finished: dict = {}  # start -> (outputs, errors) of chunks finished before an earlier one
    head = 0  # the first case not yet handed on

    def emit(start, outputs, errors):
        p = part(start)
        if sink is not None:
            sink.write_columns(_columns_of(start, p, outputs, errors, names_out))
        if on_rows is not None:
            on_rows(start, p, outputs, errors, names_out)

    complete = False
    quiet = once_per_kind()  # the in-process flights' warnings (workers = 1), for this study
    try:
        for start, outputs, errors in _iter_results(spec, ((s, part(s)) for s in range(0, n, chunk)), workers,
                                                    engine, address):
            if bar:
                bar.update(outputs.shape[1])
            finished[start] = (outputs, errors)
            while head in finished:
                emit(head, *finished.pop(head))
                head += chunk
        complete = True
    finally:
        try:
            if not complete and sink is not None:
                # interrupted: the chunks finished out of order are finished rows too
                for start in sorted(finished):
                    sink.write_columns(_columns_of(start, part(start), *finished[start], names_out))
        except Exception:  # noqa: BLE001 - the interruption, not this, is the study's error
            pass
        quiet.__exit__(None, None, None)
        if bar:
            bar.close()
        if sink is not None:
            sink.close()
    return n


def _windowed(tasks, submit, wait, window: int):
    """Run tasks through submit(k, task) and wait() -> (k, result), yielding results as they
    finish, with task k submitted only once every task before k - window has finished: what
    waits (queued tasks, results held for their turn) stays bounded whatever the study's size."""
    tasks = iter(tasks)
    k_next = head = running = 0
    done: set = set()
    exhausted = False
    while True:
        while not exhausted and k_next < head + window:
            task = next(tasks, None)
            if task is None:
                exhausted = True
                break
            submit(k_next, task)
            k_next += 1
            running += 1
        if not running:
            return
        k, result = wait()
        running -= 1
        done.add(k)
        while head in done:
            done.discard(head)
            head += 1
        yield result


#: Chunks in flight or waiting for their turn, per worker (a chunk's result is ~22 kB).
WINDOW_PER_WORKER = 16


def _iter_results(spec, tasks, workers, engine, address):
    """Each chunk's (start, outputs, errors) as it finishes; tasks: (start, cases) pairs."""
    if engine == "ray":
        yield from _ray_results(spec, tasks, address)
        return
    if workers == 1:
        for start, cases in tasks:
            yield _run_chunk((spec, start, cases))
        return
    import multiprocessing as mp
    import queue

    # forkserver, not fork: workers forked from a process that has threads (pyarrow's pools after a
    # log was read, Rerun's) can deadlock; the fork server is a clean, single-threaded parent.
    ctx = mp.get_context("forkserver" if sys.platform.startswith("linux") else "spawn")
    if sys.platform.startswith("linux"):
        # The fork server imports the flight code once; each worker then starts with it loaded
        # (importing it in every worker took longer than 1,000 flights).
        ctx.set_forkserver_preload([__name__])
    finished = queue.SimpleQueue()
    with ctx.Pool(workers, initializer=_init_worker, initargs=(spec,)) as pool:
        def submit(k, task):
            pool.apply_async(_run_chunk, ((None, *task),), callback=lambda r: finished.put((k, r, None)),
                             error_callback=lambda e: finished.put((k, None, e)))

        def wait():
            k, result, exc = finished.get()
            if exc is not None:
                raise exc
            return k, result

        yield from _windowed(tasks, submit, wait, WINDOW_PER_WORKER * workers)


def _ray_results(spec, tasks, address):
    import ray

    if not ray.is_initialized():
        ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
    cpus = max(1, int(ray.cluster_resources().get("CPU", 1)))
    remote = ray.remote(_run_chunk_ray)
    spec_ref = ray.put(spec)  # once, not with every task
    refs: dict = {}

    def submit(k, task):
        refs[remote.remote(spec_ref, *task)] = k

    def wait():
        (ref,), _ = ray.wait(list(refs), num_returns=1)
        return refs.pop(ref), ray.get(ref)

    yield from _windowed(tasks, submit, wait, min(4096, WINDOW_PER_WORKER * cpus))


#: Result-table formats by file extension.
TABLE_FORMATS = {".parquet": "parquet", ".pq": "parquet", ".csv": "csv"}


def table_format(path: str | Path, option: str = "-o") -> str:
    """'parquet' or 'csv' by the extension; ConfigError naming the allowed ones otherwise."""
    return format_by_extension(path, TABLE_FORMATS, option, "table")


def open_sink(path: str | Path):
    return CsvSink(path) if table_format(path) == "csv" else ParquetSink(path)


def _rows_to_columns(rows: list[dict]) -> dict:
    names = dict.fromkeys(k for r in rows for k in r)
    return {k: [r.get(k) for r in rows] for k in names}


#: Rows per Parquet row group: what the writer holds (some 2 MB with its encoders for a study of 3
#: inputs) before it writes them; the first batch goes out at once (the .part file then shows
#: the study has started).
ROW_GROUP_ROWS = 16384


class ParquetSink:
    """Rows to Parquet as they come (row groups of up to ROW_GROUP_ROWS rows) into a .part file
    that becomes the target on close, also when the study is interrupted: finished rows are
    kept (with none, the .part file is removed and an earlier file of the target's name is
    left alone).  The columns' types come from the first batch: 'case' int64, text (error,
    weather_time, or any column holding text) string, the rest float64."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.part = part_path(self.path)
        self.writer = None
        self.schema = None
        self.written = 0  # rows in the file
        self.buffer: list = []  # Arrow tables not yet written
        self.buffered = 0

    def write(self, rows: list[dict]) -> None:
        if rows:
            self.write_columns(_rows_to_columns(rows))

    def write_columns(self, cols: dict) -> None:
        """One batch: column name -> numpy array or list of values, all of one length."""
        import pyarrow as pa
        import pyarrow.parquet as pq

        n = len(next(iter(cols.values()), ()))
        if not n:
            return
        if self.schema is None:
            fields = []
            for k, v in cols.items():
                text = k in TEXT_COLUMNS or (not isinstance(v, np.ndarray) and any(isinstance(x, str) for x in v))
                fields.append(pa.field(k, pa.string() if text else (pa.int64() if k == "case" else pa.float64())))
            self.schema = pa.schema(fields)
            # dictionaries for the text only: drawn numbers are all different
            self.writer = pq.ParquetWriter(self.part, self.schema,
                                           use_dictionary=[f.name for f in fields if f.type == pa.string()])
        arrays = [pa.array(cols[f.name] if f.name in cols else [None] * n, type=f.type) for f in self.schema]
        self.buffer.append(pa.Table.from_arrays(arrays, schema=self.schema))
        self.buffered += n
        if self.buffered >= ROW_GROUP_ROWS or self.written == 0:
            self.flush()

    def flush(self) -> None:
        import pyarrow as pa

        if self.buffer:
            table = pa.concat_tables(self.buffer)
            self.buffer, self.buffered = [], 0
            self.writer.write_table(table, row_group_size=len(table))
            self.written += len(table)

    def close(self) -> None:
        try:
            if self.buffer:
                self.flush()
        finally:
            if self.writer is not None:
                self.writer.close()
                if not self.written:
                    # A signal between write_table and the count: the file may hold rows all the same.
                    import pyarrow.parquet as pq
                    try:
                        self.written = pq.read_metadata(self.part).num_rows
                    except (OSError, ValueError):
                        pass
            if self.written:
                publish(self.part, self.path)
            elif os.path.exists(self.part):  # nothing finished: an earlier file of that name stays
                os.unlink(self.part)


class CsvSink:
    """Rows to CSV (a header line of column names, units in the names), for spreadsheets;
    written to a .part file that becomes the target on close, as ParquetSink.  The columns are
    the first batch's; numbers as Python writes them (they read back to the same bits)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.part = part_path(self.path)
        self.fh = open(self.part, "w", newline="", encoding="utf-8")
        self.writer = None
        self.names = None
        self.written = 0  # rows in the file

    def write(self, rows: list[dict]) -> None:
        if rows:
            self.write_columns(_rows_to_columns(rows))

    def write_columns(self, cols: dict) -> None:
        import csv

        n = len(next(iter(cols.values()), ()))
        if not n:
            return
        if self.writer is None:
            self.names = list(cols)
            self.writer = csv.writer(self.fh)
            self.writer.writerow(self.names)
        values = [(cols[k].tolist() if isinstance(cols[k], np.ndarray) else cols[k]) if k in cols else [None] * n
                  for k in self.names]
        self.writer.writerows(zip(*values))  # None is written as an empty field
        self.written += n

    def close(self) -> None:
        self.fh.close()
        if self.written:
            publish(self.part, self.path)
        else:  # nothing finished: an earlier file of that name stays
            os.unlink(self.part)


#: Study table columns holding text (the rest are numbers).
TEXT_COLUMNS = ("error", "weather_time")


def read_rows(path: str | Path) -> list[dict]:
    """The rows of a study file (Parquet or CSV), in case order (the file holds them in case
    order, but for an interrupted study's rows that finished out of turn and older files')."""
    if table_format(path) == "csv":
        import csv

        rows = []
        with open(path, newline="", encoding="utf-8") as fh:
            for r in csv.DictReader(fh):
                rows.append({k: (int(v) if k == "case" else (v or None) if k in TEXT_COLUMNS else
                                 (float(v) if v != "" else math.nan)) for k, v in r.items()})
        return sorted(rows, key=lambda r: r["case"])
    import pyarrow.parquet as pq
    return sorted(pq.read_table(path).to_pylist(), key=lambda r: r["case"])


# ------------------------------------------------------------------ Monte Carlo summary and ellipses

def sigma_ellipse(points: np.ndarray, k: float):
    """The k-sigma ellipse of 2-D points: (center, semi-axes (a >= b), angle of a from +x, rad).

    From the sample covariance C: semi-axes k sqrt(eigenvalues of C), along its eigenvectors
    (the points at Mahalanobis distance k from the mean)."""
    pts = np.asarray(points, dtype=float)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    return _ellipse_of(pts.mean(axis=0), np.cov(pts.T), k)


def _ellipse_of(center, cov, k: float):
    w, v = np.linalg.eigh(cov)
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    axes = k * np.sqrt(np.maximum(w, 0.0))
    return center, axes, float(math.atan2(v[1, 0], v[0, 0]))


def _column_types(names) -> dict:
    import pyarrow as pa
    return {k: pa.string() if k in TEXT_COLUMNS else pa.int64() if k == "case" else pa.float64() for k in names}


def _table_names(path: str | Path) -> list[str]:
    if table_format(path) == "csv":
        import csv
        with open(path, newline="", encoding="utf-8") as fh:
            return next(csv.reader(fh), [])
    import pyarrow.parquet as pq
    return pq.read_schema(path).names


def _csv_options(names):
    import pyarrow.csv as pcsv
    # "nan" (Python's NaN) reads as a null, and a null float as NaN: the same bits either way
    return pcsv.ConvertOptions(include_columns=list(names), column_types=_column_types(names),
                               strings_can_be_null=True)


class _Table:
    """A study table read one column at a time, in case order (8 bytes a flight per column
    held; the table is in case order but for an interrupted study's rows that finished out of
    turn and older files: those are put in order, at 16 bytes a flight more)."""

    def __init__(self, path: str | Path):
        self.path = path
        self.csv = table_format(path) == "csv"
        self.names = _table_names(path)
        case = self.column("case", ordered=False)
        self.n = len(case)
        self.order = np.argsort(case, kind="stable") if self.n > 1 and np.any(case[1:] < case[:-1]) else None

    def _arrow(self, name):
        if self.csv:
            import pyarrow.csv as pcsv
            return pcsv.read_csv(self.path, convert_options=_csv_options([name])).column(name)
        import pyarrow.parquet as pq
        return pq.ParquetFile(self.path).read(columns=[name], use_threads=False).column(name)

    def column(self, name: str, ordered: bool = True) -> np.ndarray | None:
        """'case' int64 or a number column float64 (None when the table has no such column)."""
        if name not in self.names:
            return None
        import pyarrow as pa

        col = self._arrow(name)
        v = col.to_numpy()  # a null float (CSV's nan) is NaN; row groups joined into numpy's memory
        del col
        pa.default_memory_pool().release_unused()  # Arrow's copy of the column: back to the system
        return v if not ordered or self.order is None else v[self.order]

    def text(self, name: str):
        """(present: bool array, the column as Arrow, in case order), or None."""
        if name not in self.names:
            return None
        col = self._arrow(name)
        if self.order is not None:
            col = col.take(self.order)
        return col.is_valid().to_numpy(zero_copy_only=False), col


def read_columns(path: str | Path, names) -> dict[str, np.ndarray]:
    """Columns of a study table, in case order, as numpy arrays ('case' int64, numbers float64,
    text an object array with None), reading only those (absent names are left out)."""
    table = _Table(path)
    out = {}
    for k in dict.fromkeys(["case", *names]):
        if k in TEXT_COLUMNS:
            t = table.text(k)
            if t is not None:
                out[k] = np.array(t[1].to_pylist(), dtype=object)
        elif (v := table.column(k)) is not None:
            out[k] = v
    return out


#: The columns the dispersion plot and map read of each flight.
PLOT_COLUMNS = ("case", "error", "apogee_m", "landing_east_m", "landing_north_m")


def first_rows(path: str | Path, first: int, columns=PLOT_COLUMNS) -> list[dict]:
    """The rows of cases 0..first-1 of a study table with these columns, in case order, read in
    batches (the memory they take grows with first, not with the table)."""
    import pyarrow.compute as pc
    import pyarrow.csv as pcsv
    import pyarrow.parquet as pq

    names = [k for k in dict.fromkeys(["case", *columns]) if k in set(_table_names(path))]
    if table_format(path) == "csv":
        batches = pcsv.open_csv(path, convert_options=_csv_options(names))
    else:
        batches = pq.ParquetFile(path).iter_batches(columns=names, batch_size=ROW_GROUP_ROWS)
    rows = []
    for batch in batches:
        kept = batch.filter(pc.less(batch.column("case"), first))
        rows += kept.to_pylist()
    for r in rows:  # a null float (CSV's nan) is NaN, as read_rows gives it
        for k, v in r.items():
            if v is None and k not in TEXT_COLUMNS:
                r[k] = math.nan
    return sorted(rows, key=lambda r: r["case"])


#: Percentiles of the summary.
PERCENTILES = (1, 5, 50, 95, 99)


def _stats(v) -> dict | None:
    """Mean, sample standard deviation and PERCENTILES of the finite values (None: none)."""
    v = np.asarray(v, dtype=float)
    if not np.all(np.isfinite(v)):
        v = v[np.isfinite(v)]
    if not len(v):
        return None
    pct = np.percentile(v, PERCENTILES)  # one selection for all (each is numpy's, as one by one)
    return {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
            **{f"p{p}": float(x) for p, x in zip(PERCENTILES, pct)}}


def _ellipses(east: np.ndarray, north: np.ndarray) -> list[dict] | None:
    """The 1-, 2- and 3-sigma ellipses of the finite landing points (east, north; m): as
    sigma_ellipse's (to rounding), with the covariance from the two columns, so that a million
    points take 32 bytes each, not sigma_ellipse's copies of them."""
    finite = np.isfinite(east) & np.isfinite(north)
    if not finite.all():
        east, north = east[finite], north[finite]
    m = len(east)
    if m < 3:
        return None
    center = np.array([east.mean(), north.mean()])
    de, dn = east - center[0], north - center[1]
    cen = float(np.dot(de, dn)) / (m - 1)
    cov = np.array([[float(np.dot(de, de)) / (m - 1), cen], [cen, float(np.dot(dn, dn)) / (m - 1)]])
    del de, dn
    out = []
    for k in (1, 2, 3):
        c, (a, b), ang = _ellipse_of(center, cov, k)
        # the major axis as a bearing, deg clockwise from north (an axis: 0 to 180)
        out.append({"sigma": k, "center_east_m": float(c[0]), "center_north_m": float(c[1]),
                    "semi_major_m": float(a), "semi_minor_m": float(b),
                    "major_axis_bearing_deg": float((90.0 - math.degrees(ang)) % 180.0)})
    return out


def airbrake_summary(apogee_m, target_m, error_m, clipped: dict | None = None) -> dict | None:
    """The apogee's spread about the air brakes' target, over the flights with all three finite
    (None without a target column: a rocket whose brakes do not target an apogee).

    apogee_m, target_m (airbrake_target_m) and error_m (apogee_error_m = apogee - target), m:
    one value per flight.  Returns target_m (the target's mean: the target itself unless
    dispersed) and target_std_m, mean_error_m and error_std_m, apogee_mean_m and apogee_std_m
    (standard deviations with ddof = 1, as _stats'; 0 for one flight), within_m (WITHIN_M) and
    fraction_within (the share of flights with |error| <= within_m), n (the flights counted) and,
    when a normal distribution drew values below 0 for an air-brake key that is >= 0, clipped_to_zero
    {key: flights} (those flew with 0)."""
    if target_m is None or error_m is None:
        return None
    a, t, e = (np.asarray(v, dtype=float) for v in (apogee_m, target_m, error_m))
    ok = np.isfinite(a) & np.isfinite(t) & np.isfinite(e)
    if not ok.all():
        a, t, e = a[ok], t[ok], e[ok]
    n = len(e)

    def std(v):
        return float(v.std(ddof=1)) if len(v) > 1 else 0.0

    out = {}
    if n:
        fixed = t.min() == t.max()  # not dispersed: the target itself, not its mean's rounding
        out.update(target_m=float(t[0]) if fixed else float(t.mean()), target_std_m=0.0 if fixed else std(t),
                   mean_error_m=float(e.mean()), error_std_m=std(e),
                   apogee_mean_m=float(a.mean()), apogee_std_m=std(a))
    out.update(within_m=WITHIN_M, fraction_within=float(np.mean(np.abs(e) <= WITHIN_M)) if n else math.nan, n=int(n))
    if clipped:
        out["clipped_to_zero"] = {k: int(v) for k, v in clipped.items() if v}
        if not out["clipped_to_zero"]:
            del out["clipped_to_zero"]
    return out


def _summary(flights: int, failed: int, parts) -> dict:
    """{'flights', 'failed', then each (key, value) of parts that is not None}; parts may be a
    generator, so that each statistic's arrays go before the next one's are read."""
    out = {"flights": int(flights), "failed": int(failed)}
    for k, v in parts:
        if v is not None:
            out[k] = v
    return out


def summarize(rows: list[dict]) -> dict:
    """Flights, failures, the apogee's, landing radius' (m from the pad) and landing time's mean,
    standard deviation and percentiles, and the 1-, 2- and 3-sigma ellipses of the landing
    points (east/north covariance, m) over the flights that did not fail; for a rocket whose air
    brakes target an apogee (rows with apogee_error_m), 'airbrakes' (airbrake_summary)."""
    ok = [r for r in rows if r["error"] is None]
    col = {k: np.array([r.get(k, math.nan) for r in ok], dtype=float)
           for k in ("apogee_m", "landing_east_m", "landing_north_m", "landing_time_s")}
    for r, v in zip(ok, np.hypot(col["landing_east_m"], col["landing_north_m"]).tolist()):
        r.setdefault("landing_radius_m", v)  # distance of the landing point from the pad, m
    radius = np.array([r["landing_radius_m"] for r in ok], dtype=float)

    def brakes():
        if not any("apogee_error_m" in r for r in rows):
            return None
        cols = [np.array([r.get(k, math.nan) for r in ok], dtype=float) for k in ("airbrake_target_m", "apogee_error_m")]
        clipped = {k: sum(1 for r in ok if r.get(k, 0.0) < 0.0) for k in AIRBRAKE_NONNEGATIVE_KEYS}
        return airbrake_summary(col["apogee_m"], *cols, clipped)

    return _summary(len(rows), len(rows) - len(ok), [
        ("apogee_m", _stats(col["apogee_m"])), ("landing_radius_m", _stats(radius)),
        ("landing_time_s", _stats(col["landing_time_s"])),
        ("landing_ellipses", _ellipses(col["landing_east_m"], col["landing_north_m"])), ("airbrakes", brakes())])


def summarize_table(path: str | Path, show_errors: int = 3) -> tuple[dict, list[dict]]:
    """summarize's summary of a study table, read back one column at a time (a study streamed
    to its table keeps no rows), and the first show_errors failed cases ({'case', 'error'},
    in case order).  Memory: some 32 bytes a flight at most (two columns and two temporaries),
    beyond what reading a Parquet file costs once."""
    table = _Table(path)
    n = table.n
    err = table.text("error")
    failed = err[0] if err is not None else np.zeros(n, dtype=bool)
    ok = None if not failed.any() else ~failed
    errors = []
    if err is not None:
        cases = table.column("case")
        errors = [{"case": int(cases[i]), "error": err[1][int(i)].as_py()} for i in np.flatnonzero(failed)[:show_errors]]
        del cases, err
        import pyarrow as pa
        pa.default_memory_pool().release_unused()

    def column(k):
        v = table.column(k)
        v = np.full(n, math.nan) if v is None else v
        return v if ok is None else v[ok]

    def radius():
        r = np.hypot(column("landing_east_m"), column("landing_north_m"))
        return _stats(r)

    def ellipses():
        return _ellipses(column("landing_east_m"), column("landing_north_m"))

    def brakes():
        if "apogee_error_m" not in table.names:
            return None
        clipped = {k: int(np.sum(column(k) < 0.0)) for k in AIRBRAKE_NONNEGATIVE_KEYS if k in table.names}
        return airbrake_summary(column("apogee_m"), column("airbrake_target_m"), column("apogee_error_m"), clipped)

    summary = _summary(n, int(failed.sum()), ((k, f()) for k, f in (
        ("apogee_m", lambda: _stats(column("apogee_m"))), ("landing_radius_m", radius),
        ("landing_time_s", lambda: _stats(column("landing_time_s"))), ("landing_ellipses", ellipses),
        ("airbrakes", brakes))))
    return summary, errors
