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
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from ..core.errors import ConfigError
from ..files import format_by_extension, part_path, publish

PARAMS = {
    "angle": "launch angle, deg", "rail_length": "rail length, m", "site_elevation": "site elevation, m",
    "cd_scale": "drag scale", "thrust_scale": "thrust scale", "dry_mass_scale": "dry-mass scale",
    "wind_speed": "constant wind, m/s (added to the atmosphere's)",
    "wind_direction": "where that wind blows from, deg clockwise from north",
    "heading": "launch azimuth, deg clockwise from north",
}
OUTPUTS = ("apogee_m", "apogee_time_s", "landing_distance_m", "landing_time_s", "max_speed_m_s", "max_mach",
           "max_acceleration_m_s2", "landing_east_m", "landing_north_m", "apogee_east_m", "apogee_north_m")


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
    return name, Distribution(kind, a, b)


def grid_cases(params: dict[str, list[float]]) -> list[dict]:
    """The full grid, last parameter fastest."""
    cases = [{}]
    for name, values in params.items():
        cases = [{**c, name: v} for c in cases for v in values]
    return cases


def monte_carlo_cases(dists: dict[str, Distribution], n: int, seed: int | None) -> list[dict]:
    if not isinstance(n, int) or n < 1:
        raise ConfigError(f"-n {n!r}: the number of flights must be >= 1")
    rng = np.random.default_rng(seed)
    draws = {name: d.draw(rng, n) for name, d in dists.items()}
    return [{name: float(draws[name][i]) for name in dists} for i in range(n)]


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


def run_case(spec: StudySpec, case: dict) -> dict:
    """Fly one case; the row holds the case's inputs, the summary outputs and an error (or None)."""
    row = dict(case)
    case = effective_case(case)
    try:
        out = _run_fmu(spec, case) if spec.fmu else _run_library(spec, case)
        row.update(out)
        row["error"] = None
    except Exception as exc:  # a failing case is reported in its row; the study goes on
        row.update({k: math.nan for k in OUTPUTS})
        row["error"] = f"{type(exc).__name__}: {exc}"
    for k in OUTPUTS:
        if row.get(k) is None:
            row[k] = math.nan
    return row


def _configured(spec: StudySpec, case: dict):
    cfg = base_config(spec)
    ch = {}
    if "angle" in case:
        ch["angle_deg"] = case["angle"]
    if "rail_length" in case:
        ch["rail_length_m"] = case["rail_length"]
    if "site_elevation" in case:
        ch["site_elevation_m"] = case["site_elevation"]
    if "cd_scale" in case:
        ch["drag"] = replace(cfg.drag, scale=cfg.drag.scale * case["cd_scale"])
    if "thrust_scale" in case:
        ch["thrust_scale"] = cfg.thrust_scale * case["thrust_scale"]
    if "dry_mass_scale" in case:
        ch["dry_mass_scale"] = cfg.dry_mass_scale * case["dry_mass_scale"]
    if "heading" in case:
        ch["heading_deg"] = case["heading"] % 360.0
    if "wind_speed" in case:
        ch["wind_speed_m_s"] = abs(case["wind_speed"])
        if case["wind_speed"] < 0 and "wind_direction" not in case:  # a drawn negative speed: a headwind
            ch["wind_direction_deg"] = (ch.get("heading_deg", cfg.heading_deg)) % 360.0
    if "wind_direction" in case:
        ch["wind_direction_deg"] = case["wind_direction"] % 360.0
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


def _base_model(spec: StudySpec):
    key = ("model", spec.rocket, spec.environment)
    if key not in _CACHE:
        from ..rocket import build_model
        _CACHE[key] = build_model(base_config(spec))
    return _CACHE[key]


def _launch_of(cfg, model):
    """The Launch values build_model gives cfg (rocket.config.build_model's rules), for a cfg that
    differs from the model's own only in them."""
    from ..core.model import constant_wind, deflected_launch_angle_deg
    from ..flight.simulate import Launch

    angle = cfg.angle_deg
    if cfg.deflection:
        total = sum(s.structure_mass_kg + s.propellant_mass_kg for s in model.stages)
        angle = deflected_launch_angle_deg(cfg.angle_deg, total, cfg.rail_length_m, cfg.rod_radius_m,
                                           cfg.rod_modulus_pa)
    along, east, north = constant_wind(cfg.wind_speed_m_s, cfg.wind_direction_deg)
    return Launch(math.radians(angle), math.radians(cfg.heading_deg % 360.0), cfg.rail_length_m, cfg.drag.scale,
                  cfg.thrust_scale, along, east, north)


def _run_library(spec: StudySpec, case: dict) -> dict:
    """One case through the library, without a trajectory (flight.simulate.simulate_summary: the
    compiled kernel flies the whole flight in one call; simulate() itself without the kernel)."""
    from ..flight.recovery import RecoverySettings
    from ..flight.simulate import settings_for, simulate_summary

    cfg = _configured(spec, case)
    rec = RecoverySettings(**cfg.recovery.__dict__) if spec.recovery is not False and cfg.recovery is not None \
        else None
    if case.keys() <= LAUNCH_CASE_KEYS:
        model = _base_model(spec)
        s, _ = simulate_summary(model, settings_for(cfg), recovery=rec, launch=_launch_of(cfg, model))
    else:
        from ..rocket import build_model
        s, _ = simulate_summary(build_model(cfg), settings_for(cfg), recovery=rec)
    return {k: getattr(s, k) for k in OUTPUTS}


def _fmu_pair(spec: StudySpec):
    """This worker's FMU instances, loaded once and reset between runs."""
    key = ("fmu", spec.fmu_dir, spec.fmu_paths)
    if key not in _CACHE:
        from ..fmu.master import FmuInstance, ensure_fmus
        rocket, recovery = spec.fmu_paths or ensure_fmus(spec.fmu_dir)
        _CACHE[key] = (FmuInstance(rocket, f"rocket-{os.getpid()}"), FmuInstance(recovery, f"recovery-{os.getpid()}"))
    return _CACHE[key]


def _run_fmu(spec: StudySpec, case: dict) -> dict:
    from ..fmu.master import FmuError, RawReals, raw_step
    from ..flight.recovery import RecoverySettings
    from ..rocket import preset_path
    from ..flight.simulate import settings_for

    cfg = _configured(spec, case)
    rocket, chute = _fmu_pair(spec)
    path = str(Path(spec.rocket).resolve()) if spec.rocket.endswith(".toml") else str(preset_path(spec.rocket))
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


def _run_chunk(args):
    spec, chunk = args
    return [(i, {"case": i, **run_case(spec, c)}) for i, c in chunk]


# ------------------------------------------------------------------ engines

class Progress:
    """A one-line progress bar on stderr, shown once a study has run for a second (TTY only)."""

    def __init__(self, total: int, stream=None):
        self.total, self.done, self.t0 = total, 0, time.perf_counter()
        self.stream = stream or sys.stderr
        self.enabled = hasattr(self.stream, "isatty") and self.stream.isatty()

    def update(self, n: int) -> None:
        self.done += n
        elapsed = time.perf_counter() - self.t0
        if self.enabled and elapsed > 1.0:
            frac = self.done / self.total
            bar = "#" * int(30 * frac)
            self.stream.write(f"\r[{bar:<30}] {self.done}/{self.total} flights, {elapsed:.1f} s")
            self.stream.flush()

    def close(self) -> None:
        if self.enabled and time.perf_counter() - self.t0 > 1.0:
            self.stream.write("\n")


def run_study(spec: StudySpec, cases: list[dict], out: str | Path | None = None, workers: int | None = None,
              engine: str = "local", address: str | None = None, progress: bool = True) -> list[dict]:
    """Fly every case; rows in case order.  workers: processes for the local engine (default: all
    cores); engine 'ray' runs the same chunks as Ray tasks (address: an existing cluster)."""
    if engine not in ("local", "ray"):
        raise ConfigError(f"--engine {engine!r}: allowed are local and ray")
    workers = workers or os.cpu_count() or 1
    if workers < 1:
        raise ConfigError(f"workers {workers!r} must be >= 1")
    if spec.fmu and spec.native:
        from ..fmu.master import native_fmus_for

        other = sorted({k for c in cases for k in c} - NATIVE_CASE_KEYS)
        if other:
            raise ConfigError(f"--native: the native RocketFMU embeds {', '.join(other)} at build time and cannot "
                              f"vary it per flight; fly these studies without --native (the Python FMU), or "
                              f"disperse only {', '.join(sorted(NATIVE_CASE_KEYS))}")
        rocket, recovery = native_fmus_for(base_config(spec), spec.fmu_dir)  # once, before the workers start
        spec = replace(spec, fmu_paths=(str(rocket), str(recovery)))
    elif spec.fmu:
        from ..fmu.master import ensure_fmus
        ensure_fmus(spec.fmu_dir)  # build once, before the workers start
    # Chunks of cases per task: few enough round trips for sub-millisecond flights, enough chunks
    # (4 per worker) to balance the load and to write results as they come.
    chunk = max(1, min(250, len(cases) // (4 * workers) or 1))
    indexed = list(enumerate(cases))
    chunks = [indexed[i:i + chunk] for i in range(0, len(indexed), chunk)]
    bar = Progress(len(cases)) if progress else None
    rows: list = [None] * len(cases)
    sink = open_sink(out) if out is not None else None
    try:
        for part in _iter_results(spec, chunks, workers, engine, address):
            for i, row in part:
                rows[i] = row
            if sink is not None:
                sink.write([r for _, r in part])
            if bar:
                bar.update(len(part))
    finally:
        if bar:
            bar.close()
        if sink is not None:
            sink.close()
    return rows


def _iter_results(spec, chunks, workers, engine, address):
    if engine == "ray":
        import ray

        if not ray.is_initialized():
            ray.init(address=address, ignore_reinit_error=True, log_to_driver=False)
        remote = ray.remote(_run_chunk)
        pending = [remote.remote((spec, c)) for c in chunks]
        while pending:
            done, pending = ray.wait(pending, num_returns=1)
            for ref in done:
                yield ray.get(ref)
        return
    if workers == 1:
        for c in chunks:
            yield _run_chunk((spec, c))
        return
    import multiprocessing as mp

    # forkserver, not fork: workers forked from a process that has threads (pyarrow's pools after a
    # log was read, Rerun's) can deadlock; the fork server is a clean, single-threaded parent.
    ctx = mp.get_context("forkserver" if sys.platform.startswith("linux") else "spawn")
    if sys.platform.startswith("linux"):
        # The fork server imports the flight code once; each worker then starts with it loaded
        # (importing it in every worker took longer than 1,000 flights).
        ctx.set_forkserver_preload([__name__])
    with ctx.Pool(workers) as pool:
        yield from pool.imap_unordered(_run_chunk, [(spec, c) for c in chunks])


#: Result-table formats by file extension.
TABLE_FORMATS = {".parquet": "parquet", ".pq": "parquet", ".csv": "csv"}


def table_format(path: str | Path, option: str = "-o") -> str:
    """'parquet' or 'csv' by the extension; ConfigError naming the allowed ones otherwise."""
    return format_by_extension(path, TABLE_FORMATS, option, "table")


def open_sink(path: str | Path):
    return CsvSink(path) if table_format(path) == "csv" else ParquetSink(path)


class ParquetSink:
    """Rows to Parquet as they come (a row group per batch) into a .part file that becomes the
    target on close, also when the study is interrupted: finished rows are kept (with none, the
    .part file is removed and an earlier file of the target's name is left alone)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.part = part_path(self.path)
        self.writer = None
        self.schema = None
        self.written = 0  # rows in the file

    def write(self, rows: list[dict]) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        if not rows:
            return
        if self.schema is None:
            fields = []
            for k in rows[0]:
                text = k in TEXT_COLUMNS or any(isinstance(r.get(k), str) for r in rows)
                kind = pa.string() if text else (pa.int64() if k == "case" else pa.float64())
                fields.append(pa.field(k, kind))
            self.schema = pa.schema(fields)
            self.writer = pq.ParquetWriter(self.part, self.schema)
        cols = {f.name: [r.get(f.name) for r in rows] for f in self.schema}
        self.writer.write_table(pa.table(cols, schema=self.schema))
        self.written += len(rows)

    def close(self) -> None:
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
    written to a .part file that becomes the target on close, as ParquetSink."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self.part = part_path(self.path)
        self.fh = open(self.part, "w", newline="", encoding="utf-8")
        self.writer = None
        self.written = 0  # rows in the file

    def write(self, rows: list[dict]) -> None:
        import csv

        if not rows:
            return
        if self.writer is None:
            self.writer = csv.DictWriter(self.fh, fieldnames=list(rows[0]), extrasaction="ignore")
            self.writer.writeheader()
        for r in rows:
            self.writer.writerow({k: ("" if v is None else v) for k, v in r.items()})
            self.written += 1

    def close(self) -> None:
        self.fh.close()
        if self.written:
            publish(self.part, self.path)
        else:  # nothing finished: an earlier file of that name stays
            os.unlink(self.part)


#: Study table columns holding text (the rest are numbers).
TEXT_COLUMNS = ("error", "weather_time")


def read_rows(path: str | Path) -> list[dict]:
    """The rows of a study file (Parquet or CSV), in case order (the file holds them in the order
    they finished)."""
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
    center = pts.mean(axis=0)
    cov = np.cov(pts.T)
    w, v = np.linalg.eigh(cov)
    order = np.argsort(w)[::-1]
    w, v = w[order], v[:, order]
    axes = k * np.sqrt(np.maximum(w, 0.0))
    return center, axes, float(math.atan2(v[1, 0], v[0, 0]))


def summarize(rows: list[dict]) -> dict:
    ok = [r for r in rows if r["error"] is None]
    out = {"flights": len(rows), "failed": len(rows) - len(ok)}
    for r in ok:  # distance of the landing point from the pad, m
        r.setdefault("landing_radius_m", math.hypot(r.get("landing_east_m", math.nan), r.get("landing_north_m", math.nan)))
    for k in ("apogee_m", "landing_radius_m", "landing_time_s"):
        v = np.array([r[k] for r in ok], dtype=float)
        v = v[np.isfinite(v)]
        if len(v):
            out[k] = {"mean": float(v.mean()), "std": float(v.std(ddof=1)) if len(v) > 1 else 0.0,
                      **{f"p{p}": float(np.percentile(v, p)) for p in (1, 5, 50, 95, 99)}}
    return out
