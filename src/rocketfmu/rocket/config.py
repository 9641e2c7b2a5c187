"""Rocket definitions: TOML files (and the shipped presets) turned into a FlightModel.

Edge code: reads TOML and motor files, validates every field (collecting all
problems before raising one ConfigError) and builds the pure core model.
The format is documented field by field in docs/rocket-format.md.
"""

from __future__ import annotations

import functools
import math
import tomllib
from dataclasses import dataclass, field, replace
from importlib import resources
from pathlib import Path

from ..core.errors import ConfigError, DataFileError, RocketfmuError, warn
from ..core.integrators import METHODS
from ..core.model import FRAMES, AirbrakeDrag, FlightModel, Stage, deflected_launch_angle_deg
from ..core.tables import DRAG_PROFILES, Table1D, Table2D, ThrustCurve
from .motors import Motor, is_number, read_motor

PRESETS_PACKAGE = f"{__package__}.presets"  # also inside an FMU, where the package has another name
MAX_STAGES = 4


@dataclass(frozen=True)
class StageConfig:
    """One stage as written in the file (SI).  Either average_thrust_n with burn_time_s, or motor_file
    (then burn_time_s, if given, cuts the curve there, as RocketPy's burn_time).

    structure_mass_kg: the stage without its motor (airframe, payload, recovery), kg.
    motor_dry_mass_kg: the motor's casing, kg; None = what the motor file says (RASP header
    total minus propellant, RSE initWt minus propWt), 0 where it says nothing.
    geometry_length_m: with [geometry], where the stack flying with this stage at its bottom ends,
    m from the nose tip (the spent stages below are gone); None: the whole geometry.
    """

    diameter_m: float
    structure_mass_kg: float
    propellant_mass_kg: float | None = None
    average_thrust_n: float | None = None
    burn_time_s: float | None = None
    motor_file: Path | None = None
    separation_delay_s: float = 3.0
    ignition_delay_s: float = 3.0
    motor_dry_mass_kg: float | None = None
    geometry_length_m: float | None = None


@dataclass(frozen=True)
class DragConfig:
    """profile: 'constant', 'table' or one of the thesis fin profiles; scale multiplies Cd."""

    profile: str = "small-fins"
    cd: float | None = None
    mach: tuple[float, ...] = ()
    cd_table: tuple[float, ...] = ()
    file: Path | None = None
    scale: float = 1.0


@dataclass(frozen=True)
class RecoveryConfig:
    """Parachutes (used by the coupled flight): drag areas m^2, delays s, main altitude m AGL."""

    drogue_cd_area_m2: float = 0.0
    drogue_delay_s: float = 0.0
    main_cd_area_m2: float = 0.0
    main_altitude_m: float = 0.0
    main_delay_s: float = 0.0


@dataclass(frozen=True)
class AirbrakesConfig:
    """The [airbrakes] table (issue 24, phase 1; docs/airbrakes.md).

    drag: the drag_file's table read and checked (core.model.AirbrakeDrag, its reference area
    and override set by build_model); override_rocket_drag: the table's Cd replaces the rocket's
    while the brakes are open (level > 0) instead of adding to it; reference_area_m2: the area
    the table's Cd refers to, m^2 (None: the rocket's, pi d^2 / 4 of stage 1); sampling_rate_hz:
    the controller's rate, Hz; max_rate_per_s: the actuator's largest change of level per second,
    1/s (None: unlimited); deploy_after_burnout: the brakes stay closed until the last motor has
    burnt out.  The controller, one of: schedule, ((time from ignition s, level 0..1), ...),
    linear; or target_apogee_m, the built-in apogee-targeting controller's target, m AGL
    (flight.airbrakes.ApogeeController), with its barometer's sensor_noise_m (the altitude's
    Gaussian noise, standard deviation m; 0: exact), sensor_delay_s (the readings' age, s) and
    seed (the noise's random seed, an integer >= 0; None: a fresh one each flight).
    """

    drag_file: Path
    drag: AirbrakeDrag
    override_rocket_drag: bool = False
    reference_area_m2: float | None = None
    sampling_rate_hz: float = 10.0
    max_rate_per_s: float | None = None
    deploy_after_burnout: bool = True
    schedule: tuple[tuple[float, float], ...] = ()
    target_apogee_m: float | None = None
    sensor_noise_m: float = 0.0
    sensor_delay_s: float = 0.0
    seed: int | None = None


@dataclass(frozen=True)
class RocketConfig:
    """A rocket definition and its launch and simulation defaults (SI; angles in degrees as written)."""

    name: str
    stages: tuple[StageConfig, ...]
    structure_length_m: float | None
    drag: DragConfig
    angle_deg: float = 85.0
    rail_length_m: float = 2.0
    site_elevation_m: float = 0.0
    rod_radius_m: float | None = None
    rod_modulus_pa: float = 1.93e11
    deflection: bool = False
    frame: str = "pp"
    method: str = "rk45"
    dt_s: float | None = None  # None: the method's default step (simulate.default_step_s)
    rtol: float = 1e-6
    thrust_scale: float = 1.0
    dry_mass_scale: float = 1.0
    description: str = ""
    source: str = ""
    recovery: RecoveryConfig | None = None
    path: Path | None = field(default=None, compare=False)
    #: Cd while a motor burns ([drag.power_on]); ``drag`` is then the power-off table.
    drag_power_on: DragConfig | None = None
    #: From a calibrated file's [calibration] table: recorded minus predicted time, s, which
    #: compare and validate apply to this rocket's prediction.
    time_offset_s: float | None = None
    #: The launch site and day ([launch]): latitude (deg N), longitude (deg E), the launch
    #: azimuth (deg clockwise from north), the UTC launch time (ISO 8601 text).
    latitude_deg: float | None = None
    longitude_deg: float | None = None
    heading_deg: float = 0.0
    launch_time: str | None = None
    #: The day's air: an atmosphere file (ERA5 netCDF, Wyoming sounding or CSV profile), or
    #: US 1976 adjusted to a measured ground temperature (K) and pressure (Pa).
    atmosphere_file: Path | None = None
    ground_temperature_k: float | None = None
    ground_pressure_pa: float | None = None
    #: A constant wind (m/s) blowing from wind_direction_deg (meteorological, clockwise from
    #: north); without a direction, a tailwind along the launch azimuth (the thesis' wind).
    wind_speed_m_s: float = 0.0
    wind_direction_deg: float | None = None
    #: [simulation] thrust_direction: 'path' (along the flight path, the default) or 'air' (along
    #: the air-relative velocity: a body that weathercocks at once, the previous release's model).
    thrust_direction: str = "path"
    #: The outer shape and mass layout ([geometry], docs/rocket-format.md): Cd from geometry when
    #: the file gives no [drag], and the static margin.
    geometry: object = None
    #: False when the file names no drag source (no [geometry], [drag] absent or holding only
    #: scale): the thesis' default profile is flown, and the summaries say so.
    drag_source_given: bool = True
    #: The [geometry]'s inertia data (aero.MassLayout: inertia_kg_m2, [[geometry.mass]] components).
    mass_layout: object = None
    #: A [stability] table (aero.StabilitySpec): the margin, CN_alpha and inertia of a rocket
    #: without [geometry], for its attitude.
    stability: object = None
    #: [simulation] attitude: True/False as written, None (not written): on whenever the rocket has
    #: the data (attitude_reason).  On, the axis turns under the aerodynamic moments (weathercocking).
    attitude: bool | None = None
    #: The air brakes ([airbrakes], AirbrakesConfig), or None without them.
    airbrakes: AirbrakesConfig | None = None

    def with_environment(self, **changes) -> "RocketConfig":
        """with_overrides for the launch site and weather: an atmosphere file given here replaces
        the rocket's ground conditions, ground conditions given here replace its atmosphere file."""
        changes = {k: v for k, v in changes.items() if v is not None}
        base = self
        if "atmosphere_file" in changes:
            base = replace(base, ground_temperature_k=None, ground_pressure_pa=None)
        elif "ground_temperature_k" in changes or "ground_pressure_pa" in changes:
            base = replace(base, atmosphere_file=None)
        return base.with_overrides(**changes)

    def with_overrides(self, **changes) -> "RocketConfig":
        """A copy with the given fields changed (None values are ignored), validated again."""
        changes = {k: v for k, v in changes.items() if v is not None}
        new = replace(self, **changes)
        problems = _check_config(new)
        if problems:
            raise ConfigError(problems, self.name)
        return new


# -- reading --------------------------------------------------------------------

_TOP = {"name", "description", "source", "structure_length_m", "length_m", "launch", "drag", "simulation", "stage",
        "recovery", "scales", "calibration", "geometry", "stability", "airbrakes"}
_LAUNCH = {"angle_deg", "rail_length_m", "site_elevation_m", "rod_radius_m", "rod_modulus_pa", "deflection",
           "latitude_deg", "longitude_deg", "heading_deg", "time", "atmosphere", "ground_temperature_k",
           "ground_pressure_pa", "wind_speed_m_s", "wind_direction_deg"}
_SIM = {"frame", "method", "dt_s", "rtol", "thrust_direction", "attitude"}
_STAGE = {"diameter_m", "structure_mass_kg", "propellant_mass_kg", "average_thrust_n", "burn_time_s",
          "motor_file", "motor", "separation_delay_s", "ignition_delay_s", "motor_dry_mass_kg", "geometry_length_m"}
_DRAG = {"profile", "cd", "mach", "file", "scale", "power_on", "power_off"}
_RECOVERY = {"drogue_cd_area_m2", "drogue_delay_s", "main_cd_area_m2", "main_altitude_m", "main_delay_s"}
_SCALES = {"thrust_scale", "dry_mass_scale"}
_AIRBRAKES = {"drag_file", "override_rocket_drag", "reference_area_m2", "sampling_rate_hz", "max_rate_per_s",
              "deploy_after_burnout", "schedule", "target_apogee_m", "sensor_noise_m", "sensor_delay_s", "seed"}
_AIRBRAKES_SENSORS = ("sensor_noise_m", "sensor_delay_s", "seed")


def load_rocket(path: str | Path) -> RocketConfig:
    """Read and validate a rocket TOML file; motor and drag files are relative to it."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"rocket file {str(path)!r} not found")
    raw = path.read_bytes()
    if raw[:2] == b"PK" or path.suffix.lower() in (".ork", ".rkt"):
        kind = "an OpenRocket design (.ork)" if path.suffix.lower() != ".rkt" else "a RockSim design (.rkt)"
        fix = ("import it: rocketfmu import ork " + path.name + " -o rocket.toml [--motor FILE.eng]"
               if path.suffix.lower() != ".rkt" else
               "write a rocket TOML (docs/rocket-format.md) with its masses, diameter, drag table and motor file")
        raise DataFileError(path, f"this is {kind}, not a rocket TOML file; {fix}")
    try:
        data = tomllib.loads(raw.decode("utf-8-sig"))
    except UnicodeDecodeError as exc:
        raise DataFileError(path, f"not a text file (byte {exc.start} is not UTF-8): a rocket file is TOML "
                                  f"(docs/rocket-format.md)") from None
    except tomllib.TOMLDecodeError as exc:
        raise DataFileError(path, f"not valid TOML: {exc}") from None
    return replace(parse_rocket(data, base_dir=path.parent, origin=str(path)), path=path)


def preset_names() -> list[str]:
    return sorted(p.name[:-5] for p in resources.files(PRESETS_PACKAGE).iterdir() if p.name.endswith(".toml"))


def find_preset(name: str) -> str:
    """The preset's canonical name, matched case-insensitively (NDRT-2020 -> ndrt-2020);
    ConfigError with a "did you mean" suggestion for an unknown one."""
    import difflib

    names = preset_names()
    folded = {n.casefold(): n for n in names}
    key = name.strip().casefold()
    if key in folded:
        return folded[key]
    close = difflib.get_close_matches(key, list(folded), n=1, cutoff=0.6)
    hint = f" (did you mean {folded[close[0]]!r}?)" if close else ""
    raise ConfigError(f"preset {name!r} is unknown{hint}; presets are {', '.join(names)}")


def preset_path(name: str) -> Path:
    return Path(str(resources.files(PRESETS_PACKAGE) / f"{find_preset(name)}.toml"))


def load_preset(name: str) -> RocketConfig:
    return load_rocket(preset_path(name))


def _num(problems, where, key, value, *, positive=False, nonneg=False, lo=None, hi=None, allow_none=False):
    if value is None:
        if not allow_none:
            problems.append(f"{where}{key} is missing")
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        problems.append(f"{where}{key} = {value!r} is not a finite number")
        return None
    v = float(value)
    if positive and not v > 0:
        problems.append(f"{where}{key} = {value!r} must be > 0")
    elif nonneg and v < 0:
        problems.append(f"{where}{key} = {value!r} must be >= 0")
    elif lo is not None and hi is not None and not lo <= v <= hi:
        problems.append(f"{where}{key} = {value!r} must be between {lo:g} and {hi:g}")
    return v


def _unknown(problems, where, table, allowed):
    for k in table:
        if k not in allowed:
            problems.append(f"{where}unknown field {k!r} (allowed: {', '.join(sorted(allowed))})")


def _table(problems, where, value, key):
    if value is None:
        return {}
    if not isinstance(value, dict):
        problems.append(f"{where}{key} must be a table")
        return {}
    return value


def parse_rocket(data: dict, base_dir: Path | None = None, origin: str = "rocket") -> RocketConfig:
    """Validate a parsed TOML document; raise one ConfigError listing every problem.

    Each table has its reader (_parse_stages, _parse_launch, ...), which appends what is wrong
    to ``problems`` and returns what it could read, so that one error lists every problem."""
    problems: list[str] = []
    base_dir = Path(base_dir) if base_dir else Path.cwd()
    _unknown(problems, "", data, _TOP)
    name = data.get("name")
    if not isinstance(name, str) or not name:
        problems.append("name must be a non-empty string")
        name = Path(origin).stem
    sim = _table(problems, "", data.get("simulation"), "[simulation]")
    drag_t = _table(problems, "", data.get("drag"), "[drag]")
    scales = _table(problems, "", data.get("scales"), "[scales]")
    _unknown(problems, "[simulation] ", sim, _SIM)
    _unknown(problems, "[drag] ", drag_t, _DRAG)
    _unknown(problems, "[scales] ", scales, _SCALES)
    stages = _parse_stages(problems, data.get("stage"), base_dir)
    geometry = layout = stability = None
    if "geometry" in data:
        from ..aero.config import parse_geometry_and_layout

        geometry, layout = parse_geometry_and_layout(problems, _table(problems, "", data.get("geometry"),
                                                                      "[geometry]"))
    if "stability" in data:
        from ..aero.config import parse_stability

        if "geometry" in data:
            problems.append("[geometry] and [stability] both given: [stability] (margin_cal, cn_alpha) is for a rocket "
                            "without geometry, whose stability [geometry] already gives; keep one")
        else:
            stability = parse_stability(problems, _table(problems, "", data.get("stability"), "[stability]"),
                                        _length(problems, data, quiet=True))
    attitude = sim.get("attitude")
    if attitude is not None and not isinstance(attitude, bool):
        problems.append(f"[simulation] attitude = {attitude!r} must be true or false (or left out: on whenever the "
                        f"rocket has the data)")
        attitude = None
    if geometry is not None and not set(drag_t) - {"scale"}:
        # No drag source named ([drag] absent or holding only scale, as a calibrated file has):
        # the geometry's build-up, scaled.  A scale never switches the drag model.
        scale = _num(problems, "[drag] ", "scale", drag_t.get("scale", 1.0), positive=True) or 1.0
        drag, drag_on = DragConfig("geometry", scale=scale), None
    else:
        drag, drag_on = _parse_drag_tables(problems, drag_t, base_dir)
    calib = _table(problems, "", data.get("calibration"), "[calibration]")
    cfg = RocketConfig(
        name=name, stages=tuple(stages),
        structure_length_m=_length(problems, data),
        drag=drag, drag_power_on=drag_on,
        **_parse_launch(problems, _table(problems, "", data.get("launch"), "[launch]"), base_dir),
        frame=sim.get("frame", "pp"), method=sim.get("method", "rk45"),
        dt_s=_num(problems, "[simulation] ", "dt_s", sim.get("dt_s"), allow_none=True),
        rtol=_num(problems, "[simulation] ", "rtol", sim.get("rtol", 1e-6)) or 0.0,
        thrust_scale=_num(problems, "[scales] ", "thrust_scale", scales.get("thrust_scale", 1.0)) or 0.0,
        dry_mass_scale=_num(problems, "[scales] ", "dry_mass_scale", scales.get("dry_mass_scale", 1.0)) or 0.0,
        description=str(data.get("description", "")), source=str(data.get("source", "")),
        recovery=_parse_recovery(problems, data), path=None,
        time_offset_s=_num(problems, "[calibration] ", "time_offset_s", calib.get("time_offset_s"), allow_none=True),
        thrust_direction=sim.get("thrust_direction", "path"), geometry=geometry,
        drag_source_given=geometry is not None or bool(set(drag_t) - {"scale"}),
        mass_layout=layout, stability=stability, attitude=attitude,
        airbrakes=_parse_airbrakes(problems, data, base_dir),
    )
    checked = _check_config(cfg)
    if any(p.startswith("[stability]") for p in problems):
        # a [stability] table with errors was given: "attitude = true but no [stability]" would mislead
        checked = [p for p in checked if not p.startswith("[simulation] attitude = true but")]
    problems.extend(checked)
    _check_geometry_stages(problems, cfg, origin)
    if problems:
        raise ConfigError(problems, origin)
    return cfg


def _parse_stages(problems: list, raw_stages, base_dir: Path) -> list[StageConfig]:
    """The [[stage]] tables, bottom stage first."""
    stages: list[StageConfig] = []
    if not isinstance(raw_stages, list) or not raw_stages:
        problems.append("at least one [[stage]] table is required")
        raw_stages = []
    elif len(raw_stages) > MAX_STAGES:
        problems.append(f"{len(raw_stages)} stages given; 1 to {MAX_STAGES} are allowed")
    for i, st in enumerate(raw_stages, start=1):
        where = f"stage {i}: "
        if not isinstance(st, dict):
            problems.append(f"{where}must be a table")
            continue
        _unknown(problems, where, st, _STAGE)
        motor_file = st.get("motor_file")
        if motor_file is not None:
            if not isinstance(motor_file, str):
                problems.append(f"{where}motor_file must be a path string")
                motor_file = None
            else:
                motor_file = _resolve(base_dir, motor_file)
                if not motor_file.is_file():
                    problems.append(f"{where}motor_file {str(motor_file)!r} not found")
        motor_name = st.get("motor")
        if motor_name is not None:  # a motor of the library by name (rocket/library.py, docs/motors.md)
            if not isinstance(motor_name, str) or not motor_name.strip():
                problems.append(f"{where}motor = {motor_name!r} must be a motor's name, e.g. \"AeroTech L1940X\"")
            elif motor_file is not None:
                problems.append(f"{where}motor = {motor_name!r} and motor_file both given: choose one")
            else:
                from .library import resolve_motor_name

                try:
                    motor_file = resolve_motor_name(motor_name)
                except RocketfmuError as exc:
                    problems.append(f"{where}{exc}")
        avg = _num(problems, where, "average_thrust_n", st.get("average_thrust_n"), positive=True, allow_none=True)
        tb = _num(problems, where, "burn_time_s", st.get("burn_time_s"), positive=True, allow_none=True)
        if motor_file is None and motor_name is None and (avg is None or tb is None):
            problems.append(f"{where}needs motor (a motor library name), motor_file, or average_thrust_n and burn_time_s")
        if motor_file is not None and avg is not None:
            problems.append(f"{where}average_thrust_n = {avg:g} and motor_file both given: choose one")
        stages.append(StageConfig(
            diameter_m=_num(problems, where, "diameter_m", st.get("diameter_m"), positive=True) or 0.0,
            structure_mass_kg=_num(problems, where, "structure_mass_kg", st.get("structure_mass_kg"),
                                   positive=True) or 0.0,
            propellant_mass_kg=_num(problems, where, "propellant_mass_kg", st.get("propellant_mass_kg"),
                                    nonneg=True, allow_none=True),
            average_thrust_n=avg, burn_time_s=tb, motor_file=motor_file,
            separation_delay_s=_num(problems, where, "separation_delay_s", st.get("separation_delay_s", 3.0),
                                    nonneg=True) or 0.0,
            ignition_delay_s=_num(problems, where, "ignition_delay_s", st.get("ignition_delay_s", 3.0),
                                  nonneg=True) or 0.0,
            motor_dry_mass_kg=_num(problems, where, "motor_dry_mass_kg", st.get("motor_dry_mass_kg"), nonneg=True,
                                   allow_none=True),
            geometry_length_m=_num(problems, where, "geometry_length_m", st.get("geometry_length_m"), positive=True,
                                   allow_none=True),
        ))
    return stages


def _parse_launch(problems: list, launch: dict, base_dir: Path) -> dict:
    """The [launch] table as RocketConfig fields (site, rail, rod, weather, wind)."""
    _unknown(problems, "[launch] ", launch, _LAUNCH)
    atm_file = launch.get("atmosphere")
    if atm_file is not None:
        if not isinstance(atm_file, str):
            problems.append("[launch] atmosphere must be a path string (an ERA5 netCDF file, a sounding or a CSV "
                            "profile)")
            atm_file = None
        else:
            atm_file = _resolve(base_dir, atm_file)
            if not atm_file.is_file():
                problems.append(f"[launch] atmosphere file {str(atm_file)!r} not found")
    launch_time = launch.get("time")
    if launch_time is not None:
        launch_time = _launch_time(problems, launch_time)
    deflection = launch.get("deflection", False)
    if not isinstance(deflection, bool):
        problems.append(f"[launch] deflection = {deflection!r} must be true or false")
        deflection = False

    def num(key, default=None, **kw):
        return _num(problems, "[launch] ", key, launch.get(key, default), **kw)

    return dict(
        angle_deg=num("angle_deg", 85.0) or 0.0, rail_length_m=num("rail_length_m", 2.0) or 0.0,
        site_elevation_m=num("site_elevation_m", 0.0) or 0.0,
        rod_radius_m=num("rod_radius_m", positive=True, allow_none=True),
        rod_modulus_pa=num("rod_modulus_pa", 1.93e11, positive=True) or 1.93e11, deflection=deflection,
        latitude_deg=num("latitude_deg", allow_none=True), longitude_deg=num("longitude_deg", allow_none=True),
        heading_deg=num("heading_deg", 0.0) or 0.0, launch_time=launch_time, atmosphere_file=atm_file,
        ground_temperature_k=num("ground_temperature_k", allow_none=True),
        ground_pressure_pa=num("ground_pressure_pa", allow_none=True),
        wind_speed_m_s=num("wind_speed_m_s", 0.0) or 0.0, wind_direction_deg=num("wind_direction_deg", allow_none=True),
    )


def _parse_recovery(problems: list, data: dict) -> RecoveryConfig | None:
    """The [recovery] table (None without one)."""
    if "recovery" not in data:
        return None
    rt = _table(problems, "", data.get("recovery"), "[recovery]")
    _unknown(problems, "[recovery] ", rt, _RECOVERY)
    return RecoveryConfig(**{k: _num(problems, "[recovery] ", k, rt.get(k, 0.0), nonneg=True) or 0.0
                             for k in sorted(_RECOVERY)})


def _parse_airbrakes(problems: list, data: dict, base_dir: Path) -> AirbrakesConfig | None:
    """The [airbrakes] table (None without one): its drag file read and checked, one controller
    (a schedule, or target_apogee_m with its sensors)."""
    if "airbrakes" not in data:
        return None
    w = "[airbrakes] "
    t = _table(problems, "", data.get("airbrakes"), "[airbrakes]")
    _unknown(problems, w, t, _AIRBRAKES)
    drag = None
    path = t.get("drag_file")
    if path is None:
        problems.append(f"{w}drag_file is missing (a CSV of deployment_level, mach, cd: RocketPy's layout)")
    elif not isinstance(path, str):
        problems.append(f"{w}drag_file = {path!r} must be a path string")
        path = None
    else:
        path = _resolve(base_dir, path)
        if not path.is_file():
            problems.append(f"{w}drag_file {str(path)!r} not found")
        else:
            drag = read_airbrake_drag_csv(path, problems)
    flags = {}
    for key, default in (("override_rocket_drag", False), ("deploy_after_burnout", True)):
        v = t.get(key, default)
        if not isinstance(v, bool):
            problems.append(f"{w}{key} = {v!r} must be true or false")
            v = default
        flags[key] = v
    area = _num(problems, w, "reference_area_m2", t.get("reference_area_m2"), positive=True, allow_none=True)
    rate = _num(problems, w, "sampling_rate_hz", t.get("sampling_rate_hz", 10.0), positive=True) or 10.0
    max_rate = _num(problems, w, "max_rate_per_s", t.get("max_rate_per_s"), positive=True, allow_none=True)
    schedule = ()
    target = None
    sensors = {"sensor_noise_m": 0.0, "sensor_delay_s": 0.0, "seed": None}
    has_schedule, has_target = "schedule" in t, "target_apogee_m" in t
    if has_schedule and has_target:
        problems.append(f"{w}schedule and target_apogee_m both given: one controller only (a schedule of levels, or "
                        f"the built-in controller's target apogee)")
    elif not has_schedule and not has_target:
        problems.append(f"{w}needs a controller: schedule = [[t_s, level], ...] (time from ignition s, level 0..1) "
                        f"or target_apogee_m = <m AGL>")
    if has_schedule:
        schedule = _parse_schedule(problems, t["schedule"])
    if has_target:
        target = _num(problems, w, "target_apogee_m", t["target_apogee_m"], positive=True)
    for key in ("sensor_noise_m", "sensor_delay_s"):
        if key in t:
            sensors[key] = _num(problems, w, key, t[key], nonneg=True) or 0.0
    if "seed" in t:
        v = t["seed"]
        if isinstance(v, bool) or not isinstance(v, int) or v < 0:
            problems.append(f"{w}seed = {v!r} must be an integer >= 0")
        else:
            sensors["seed"] = v
    if not has_target:
        for key in _AIRBRAKES_SENSORS:
            if key in t:
                problems.append(f"{w}{key} = {t[key]!r} applies to the built-in controller only: give target_apogee_m "
                                f"(with a schedule there are no sensors)")
    if drag is None:  # its problems are listed; parse_rocket raises
        return None
    return AirbrakesConfig(path, drag, **flags, reference_area_m2=area, sampling_rate_hz=rate,
                           max_rate_per_s=max_rate, schedule=schedule, target_apogee_m=target, **sensors)


def _parse_schedule(problems: list, value) -> tuple[tuple[float, float], ...]:
    """[airbrakes] schedule: [[t_s, level], ...], times >= 0 strictly ascending, levels 0..1."""
    w = "[airbrakes] schedule"
    if not isinstance(value, list) or not value:
        problems.append(f"{w} = {value!r} must be a non-empty list of [t_s, level] pairs")
        return ()
    out = []
    for i, pt in enumerate(value, start=1):
        if (not isinstance(pt, list) or len(pt) != 2
                or not all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in pt)):
            problems.append(f"{w} point {i} = {pt!r} must be [t_s, level], two finite numbers")
            continue
        ts, level = float(pt[0]), float(pt[1])
        if ts < 0:
            problems.append(f"{w} point {i}: t_s = {pt[0]!r} must be >= 0 (time from ignition)")
        if not 0.0 <= level <= 1.0:
            problems.append(f"{w} point {i}: level = {pt[1]!r} must be between 0 and 1")
        if out and not ts > out[-1][0]:
            problems.append(f"{w} point {i}: t_s = {pt[0]!r} must be after the previous point's {out[-1][0]:g} s "
                            f"(times ascending)")
        out.append((ts, level))
    return tuple(out)


def read_airbrake_drag_csv(path: Path, problems: list) -> AirbrakeDrag | None:
    """The air brakes' Cd table of a CSV in RocketPy's layout: columns deployment_level, mach, cd,
    one row per grid point (a header row allowed, # comments and blank lines skipped), read with
    the csv module.  Checks a full grid (every level at every Mach, once), levels in 0..1 with 0
    among them, each level's Mach ascending and >= 0, Cd finite and >= 0; appends one line per
    problem (file, line, value) and returns None when there is any.  reference_area_m2 and
    override are set by build_model."""
    import csv

    where = f"[airbrakes] drag_file {path}"
    bad = len(problems)
    try:
        with open(path, newline="", encoding="utf-8-sig") as fh:
            lines = list(csv.reader(fh))
    except (OSError, UnicodeDecodeError) as exc:
        problems.append(f"{where}: cannot be read as text ({exc})")
        return None
    points: dict[tuple[float, float], int] = {}
    values: dict[tuple[float, float], float] = {}
    last_mach: dict[float, tuple[float, int]] = {}
    seen_data = False
    for n, row in enumerate(lines, start=1):
        row = [c.strip() for c in row]
        if not row or not any(row) or row[0].startswith("#"):
            continue
        try:
            nums = [float(c) for c in row]
        except ValueError:
            if not seen_data:  # the header row
                seen_data = True
                continue
            problems.append(f"{where}, line {n}: {','.join(row)!r} is not three numbers (deployment_level, mach, cd)")
            continue
        seen_data = True
        if len(nums) != 3:
            problems.append(f"{where}, line {n}: {len(nums)} columns; give three: deployment_level, mach, cd")
            continue
        level, mach, cd = nums
        ok = True
        if not (math.isfinite(level) and 0.0 <= level <= 1.0):
            problems.append(f"{where}, line {n}: deployment_level = {row[0]} must be between 0 and 1")
            ok = False
        if not (math.isfinite(mach) and mach >= 0.0):
            problems.append(f"{where}, line {n}: mach = {row[1]} must be a finite number >= 0")
            ok = False
        if not (math.isfinite(cd) and cd >= 0.0):
            problems.append(f"{where}, line {n}: cd = {row[2]} must be a finite number >= 0")
            ok = False
        if not ok:
            continue
        if (level, mach) in points:
            problems.append(f"{where}, line {n}: deployment_level {level:g} at mach {mach:g} repeats line "
                            f"{points[(level, mach)]}")
            continue
        prev = last_mach.get(level)
        if prev is not None and not mach > prev[0]:
            problems.append(f"{where}, line {n}: mach = {row[1]} after {prev[0]:g} (line {prev[1]}) at "
                            f"deployment_level {level:g}: Mach must ascend")
        last_mach[level] = (mach, n)
        points[(level, mach)] = n
        values[(level, mach)] = cd
    if len(problems) > bad:
        return None
    if not points:
        problems.append(f"{where}: no (deployment_level, mach, cd) rows found")
        return None
    levels = sorted({k[0] for k in points})
    machs = sorted({k[1] for k in points})
    if levels[0] != 0.0:
        problems.append(f"{where}: the lowest deployment_level is {levels[0]:g}; the table must include level 0 "
                        f"(closed)")
    missing = [(lv, m) for lv in levels for m in machs if (lv, m) not in points]
    if missing:
        shown = ", ".join(f"level {lv:g} at mach {m:g}" for lv, m in missing[:5])
        more = f" and {len(missing) - 5} more" if len(missing) > 5 else ""
        problems.append(f"{where}: not a full grid ({len(levels)} levels x {len(machs)} Mach numbers): no row for "
                        f"{shown}{more}")
    if len(problems) > bad:
        return None
    cd = tuple(values[(lv, m)] for lv in levels for m in machs)
    return AirbrakeDrag(tuple(levels), tuple(machs), cd, 1.0, False)


def _check_geometry_stages(problems: list, cfg: RocketConfig, origin: str) -> None:
    """Each upper stage's geometry_length_m against [geometry]; the masses' sums compared."""
    g = cfg.geometry
    for k, st in enumerate(cfg.stages):
        if st.geometry_length_m is None:
            if g is not None and k > 0 and cfg.drag.profile == "geometry":
                warn(f"{origin}: [[stage]] {k + 1} has no geometry_length_m: after separation its stack flies "
                     f"with the whole rocket's drag from [geometry]")
        elif g is None:
            problems.append(f"[[stage]] {k + 1}: geometry_length_m = {st.geometry_length_m:g} needs a [geometry] "
                            f"table")
        elif not g.nose.length_m < st.geometry_length_m <= g.length_m + 1e-9:
            problems.append(f"[[stage]] {k + 1}: geometry_length_m = {st.geometry_length_m:g} m must lie between the "
                            f"nose's end ({g.nose.length_m:g} m) and the rocket's aft end ({g.length_m:g} m)")
    if g is not None and g.component_mass_kg is not None and cfg.stages:
        given = sum(st.structure_mass_kg for st in cfg.stages)
        if abs(g.component_mass_kg - given) > 0.01 * given:
            warn(f"{origin}: [[geometry.mass]] components sum to {g.component_mass_kg:.3f} kg but the stages' "
                 f"structure_mass_kg to {given:.3f} kg: the flight uses the stages' masses, the CG the components'")


def _launch_time(problems, value) -> str | None:
    """The [launch] time as normalised ISO text ('2020-02-23T16:00:00Z'); TOML datetimes too."""
    from datetime import date, datetime

    from ..environment import format_time, parse_time

    if isinstance(value, date) and not isinstance(value, datetime):
        problems.append(f"[launch] time = {value} is a date without a time of day; give e.g. {value}T16:00Z")
        return None
    try:
        return format_time(parse_time(value, "[launch] time"))
    except ConfigError as exc:
        problems.extend(exc.problems)
        return None


def _length(problems, data, quiet: bool = False) -> float | None:
    """The rocket's length, m: ``length_m`` (or the thesis' name ``structure_length_m``).
    quiet: read it again without reporting its problems (they are reported once)."""
    if quiet:
        problems = []
    if "length_m" in data and "structure_length_m" in data:
        problems.append("length_m and structure_length_m are the same thing (the rocket's length): give one")
    key = "length_m" if "length_m" in data else "structure_length_m"
    v = _num(problems, "", key, data.get(key), positive=True, allow_none=True)
    return None if quiet and problems else v


def _resolve(base_dir: Path, p: str) -> Path:
    q = Path(p).expanduser()
    return q if q.is_absolute() else (base_dir / q)


def _parse_drag_tables(problems, t: dict, base_dir: Path) -> tuple[DragConfig, DragConfig | None]:
    """[drag] as one table, or as [drag.power_off] and [drag.power_on] (switched at burnout)."""
    if "power_on" not in t and "power_off" not in t:
        return _parse_drag(problems, t, base_dir), None
    both = {k: _table(problems, "[drag] ", t.get(k), f"[drag.{k}]") for k in ("power_off", "power_on")}
    for k, v in both.items():
        _unknown(problems, f"[drag.{k}] ", v, {"profile", "cd", "mach", "file"})
    missing = [k for k in both if k not in t]
    if missing:
        problems.append(f"[drag] gives {'power_on' if missing == ['power_off'] else 'power_off'} without "
                        f"[drag.{missing[0]}]: give both tables, or one [drag] table for the whole flight")
    extra = sorted(set(t) - {"power_on", "power_off", "scale"})
    if extra:
        problems.append(f"[drag] {', '.join(extra)} cannot stand beside [drag.power_off]/[drag.power_on] "
                        f"(only scale can)")
    scale = t.get("scale", 1.0)
    off, on = (_parse_drag(problems, {**both[k], "scale": scale}, base_dir, f"[drag.{k}] ")
               for k in ("power_off", "power_on"))
    return off, on


def _parse_drag(problems, t: dict, base_dir: Path, where: str = "[drag] ") -> DragConfig:
    scale = _num(problems, where, "scale", t.get("scale", 1.0), positive=True) or 1.0
    if "cd" in t and "mach" not in t:
        cd = _num(problems, where, "cd", t["cd"], nonneg=True)
        return DragConfig("constant", cd=cd if cd is not None else 0.0, scale=scale)
    if "mach" in t:
        mach, cd = t.get("mach"), t.get("cd")
        if not isinstance(mach, list) or not isinstance(cd, list) or len(mach) != len(cd) or not mach:
            problems.append(f"{where}mach and cd must be lists of the same non-zero length")
            return DragConfig("table", mach=(0.0,), cd_table=(0.5,), scale=scale)
        m = tuple(_num(problems, where, f"mach[{i}]", v, nonneg=True) or 0.0 for i, v in enumerate(mach))
        c = tuple(_num(problems, where, f"cd[{i}]", v, nonneg=True) or 0.0 for i, v in enumerate(cd))
        m, c, notes = tidy_drag_table(m, c)
        if notes:
            warn(f"{where}mach/cd table: " + "; ".join(notes))
        return DragConfig("table", mach=m, cd_table=c, scale=scale)
    if "file" in t:
        f = t["file"]
        if not isinstance(f, str):
            problems.append(f"{where}file must be a path string")
            return DragConfig(scale=scale)
        path = _resolve(base_dir, f)
        try:
            table = read_drag_csv(path)
        except RocketfmuError as exc:
            problems.append(f"{where}{exc}")
            return DragConfig(scale=scale)
        return DragConfig("table", mach=table.x, cd_table=table.y, file=path, scale=scale)
    profile = t.get("profile", "small-fins")
    if profile == "geometry":
        return DragConfig("geometry", scale=scale)  # checked against [geometry] in validate()
    if profile not in DRAG_PROFILES:
        problems.append(f"{where}profile = {profile!r} is not one of {', '.join(DRAG_PROFILES)}")
        profile = "small-fins"
    return DragConfig(profile, scale=scale)


def read_drag_csv(path: str | Path) -> Table1D:
    """A user Mach-Cd table: two columns (Mach, Cd), optional header line (see tidy_drag_table
    for the orders and repeats accepted, motors.table_rows for the separators)."""
    from .motors import read_text, table_rows

    path = Path(path)
    if not path.is_file():
        raise DataFileError(path, "drag file not found")
    rows = []
    header_seen = False
    for n, row in enumerate(table_rows(read_text(path, "drag file")), 1):
        row = [c.strip() for c in row]
        if not row or not any(row) or row[0].startswith("#"):
            continue
        if len(row) < 2:
            raise DataFileError(path, "a row needs two columns, Mach and Cd", n)
        try:
            rows.append((float(row[0]), float(row[1]), n))
        except ValueError:
            if rows or header_seen:
                col = 1 if not is_number(row[0]) else 2
                raise DataFileError(path, f"{row[col - 1]!r} is not a number", n, col) from None
            header_seen = True
    if not rows:
        raise DataFileError(path, "no (Mach, Cd) rows found")
    for m, c, n in rows:
        if m < 0 or c < 0 or not (math.isfinite(m) and math.isfinite(c)):
            raise DataFileError(path, f"Mach {m} and Cd {c} must be finite and >= 0", n)
    mach, cd, notes = tidy_drag_table([r[0] for r in rows], [r[1] for r in rows])
    if notes:
        warn(f"{path}: " + "; ".join(notes))
    return Table1D(mach, cd)


def tidy_drag_table(mach, cd) -> tuple[tuple, tuple, list[str]]:
    """A Cd(Mach) table as exported (RocketPy, RASAero, flight data) made a function of Mach.

    Rows in descending order are reversed; rows out of order (a table traced from a flight,
    Mach rising then falling) are sorted by Mach; the Cd values of a repeated Mach are
    averaged.  Returns (mach, cd, notes), the notes saying what was done (empty if nothing).
    """
    pairs = list(zip(mach, cd))
    notes = []
    if all(b[0] > a[0] for a, b in zip(pairs, pairs[1:])):
        return tuple(mach), tuple(cd), notes
    if len(pairs) > 1 and all(b[0] <= a[0] for a, b in zip(pairs, pairs[1:])):
        pairs.reverse()
        notes.append("rows in descending Mach order reversed")
    elif any(b[0] < a[0] for a, b in zip(pairs, pairs[1:])):
        pairs.sort(key=lambda r: r[0])  # stable: repeats keep their order
        notes.append("rows not in Mach order (a loop, as from flight data) sorted by Mach")
    out_m, out_c, groups = [], [], 0
    spread = 0.0
    i = 0
    while i < len(pairs):
        j = i
        while j + 1 < len(pairs) and pairs[j + 1][0] == pairs[i][0]:
            j += 1
        vals = [c for _, c in pairs[i:j + 1]]
        if j > i:
            groups += 1
            spread = max(spread, max(vals) - min(vals))
        out_m.append(pairs[i][0])
        out_c.append(sum(vals) / len(vals))
        i = j + 1
    if groups:
        notes.append(f"{groups} repeated Mach value(s) averaged into one row each "
                     f"(their Cd differed by up to {spread:.4g})")
    return tuple(out_m), tuple(out_c), notes


def _check_config(cfg: RocketConfig) -> list[str]:
    """Range checks of the whole configuration (also after CLI overrides)."""
    problems = []
    if not 0.0 <= cfg.angle_deg <= 90.0:
        problems.append(f"launch angle_deg = {cfg.angle_deg:g} must be between 0 and 90 (degrees from horizontal)")
    if not cfg.rail_length_m >= 0.0:
        problems.append(f"rail_length_m = {cfg.rail_length_m:g} must be >= 0")
    if not -500.0 <= cfg.site_elevation_m <= 8000.0:
        problems.append(f"site_elevation_m = {cfg.site_elevation_m:g} must be between -500 and 8000 m")
    if cfg.thrust_direction not in ("path", "air"):
        problems.append(f"thrust_direction = {cfg.thrust_direction!r} is not 'path' (along the flight path) or 'air' "
                        f"(along the air-relative velocity)")
    if cfg.frame not in FRAMES:
        problems.append(f"frame = {cfg.frame!r} is not one of {', '.join(FRAMES)}")
    if cfg.method not in METHODS:
        problems.append(f"method = {cfg.method!r} is not one of {', '.join(METHODS)}")
    if cfg.dt_s is not None and not cfg.dt_s > 0.0:
        problems.append(f"dt_s = {cfg.dt_s:g} must be > 0")
    if not 0.0 < cfg.rtol < 1.0:
        problems.append(f"rtol = {cfg.rtol:g} must be between 0 and 1")
    if not cfg.thrust_scale >= 0.0:
        problems.append(f"thrust_scale = {cfg.thrust_scale:g} must be >= 0")
    if not cfg.dry_mass_scale > 0.0:
        problems.append(f"dry_mass_scale = {cfg.dry_mass_scale:g} must be > 0")
    if cfg.geometry is None and "geometry" in (cfg.drag.profile, getattr(cfg.drag_power_on, "profile", None)):
        problems.append("[drag] profile = 'geometry' needs a [geometry] table")
    if not cfg.drag.scale > 0.0:
        problems.append(f"drag scale = {cfg.drag.scale:g} must be > 0")
    if cfg.deflection and cfg.rod_radius_m is None:
        problems.append("deflection is on but [launch] rod_radius_m is not given (the rod radius, m)")
    if cfg.latitude_deg is not None and not -90.0 <= cfg.latitude_deg <= 90.0:
        problems.append(f"latitude_deg = {cfg.latitude_deg:g} must be between -90 and 90 (degrees north)")
    if cfg.longitude_deg is not None and not -180.0 <= cfg.longitude_deg <= 360.0:
        problems.append(f"longitude_deg = {cfg.longitude_deg:g} must be between -180 and 360 (degrees east)")
    if (cfg.latitude_deg is None) != (cfg.longitude_deg is None):
        problems.append("give both latitude_deg and longitude_deg of the launch site, or neither")
    if not -360.0 <= cfg.heading_deg <= 360.0:
        problems.append(f"heading_deg = {cfg.heading_deg:g} must be between 0 and 360 (degrees clockwise from north)")
    if not cfg.wind_speed_m_s >= 0.0 or cfg.wind_speed_m_s > 100.0:
        problems.append(f"wind speed {cfg.wind_speed_m_s:g} m/s must be between 0 and 100 m/s")
    if cfg.wind_direction_deg is not None and not -360.0 <= cfg.wind_direction_deg <= 360.0:
        problems.append(f"wind_direction_deg = {cfg.wind_direction_deg:g} must be between 0 and 360 (where the "
                        f"wind blows from, clockwise from north)")
    if cfg.atmosphere_file is not None and (cfg.ground_temperature_k is not None or cfg.ground_pressure_pa is not None):
        problems.append("an atmosphere file and ground temperature/pressure both given: the file already has them; "
                        "give one")
    if cfg.attitude is True:
        why = attitude_reason(cfg)
        if why is not None:
            problems.append(f"[simulation] attitude = true but {why}")
        elif cfg.thrust_direction == "air":
            problems.append("[simulation] attitude = true and thrust_direction = 'air' both given: with attitude the "
                            "thrust acts along the rocket's axis; 'air' is the point mass that weathercocks at once "
                            "(give one)")
    return problems


# -- the axis' dynamics (weathercocking) --------------------------------------------------


def attitude_reason(cfg: RocketConfig) -> str | None:
    """Why the rocket flies without attitude (the point mass whose thrust follows its path), in
    words naming what is missing; None when it flies with it.  Attitude needs one stage and
    [geometry] with a CG (cg_m or [[geometry.mass]] components) or a [stability] table; [simulation]
    attitude = false turns it off."""
    if len(cfg.stages) > 1:
        return f"multistage rockets ({len(cfg.stages)} stages) have no attitude yet"
    if cfg.attitude is False:
        return "[simulation] attitude = false"
    if cfg.thrust_direction == "air" and cfg.attitude is None:
        return "[simulation] thrust_direction = 'air' (the point mass that weathercocks at once)"
    if cfg.stability is not None:
        return None
    if cfg.geometry is None:
        return "no [geometry] CG or [stability]"
    if getattr(cfg.geometry, "cg_m", None) is None:
        return "[geometry] has no CG (cg_m or [[geometry.mass]] components) and there is no [stability]"
    return None


def attitude_note(cfg: RocketConfig) -> str | None:
    """One line when the rocket flies without attitude: why, and that its ascent's drift by
    weathercocking is not modelled; None when it flies with attitude."""
    why = attitude_reason(cfg)
    if why is None:
        return None
    thrust = ("thrust along the air-relative velocity: the axis turns into the wind at once"
              if cfg.thrust_direction == "air" else "thrust follows the flight path")
    return f"{cfg.name}: {why}: the ascent's weathercocking drift is not modelled ({thrust})"


def attitude_source(cfg: RocketConfig) -> str:
    """Where the rocket's attitude data come from, in one line (or attitude_note's line)."""
    note = attitude_note(cfg)
    if note is not None:
        return note
    if cfg.stability is not None:
        s = cfg.stability
        inertia = (f"inertia {s.inertia_kg_m2:g} kg m^2" if s.inertia_kg_m2 is not None else
                   f"inertia of a uniform rod of {s.length_m:g} m (m L^2/12, an estimate)")
        return (f"{cfg.name}: attitude from [stability]: margin {s.margin_cal:g} cal, CN_alpha {s.cn_alpha:g}/rad "
                f"(damping as if all lift acted at the CP), CG and {inertia} constant")
    from ..aero.attitude import inertia_source

    return f"{cfg.name}: attitude from [geometry]: Barrowman CN_alpha per Mach, {inertia_source(cfg.mass_layout)}"


def rocket_attitude(cfg: RocketConfig, stages: tuple[Stage, ...], casings_kg: tuple[float, ...]):
    """FlightModel.attitude (core.model.Attitude) of a configuration, from the model's own stages
    (their structure_mass_kg holds the casing and dry_mass_scale) and each stage's casing mass
    (kg, before dry_mass_scale, as build_model takes it); None when attitude_reason gives a reason.

    [geometry]: aero.geometry_attitude with the structure (stage structure less casing) at the
    geometry's CG and the casing at the motor's centre; a given inertia_kg_m2 is scaled by
    dry_mass_scale with the mass (the radius of gyration kept).  [stability]: aero.stability_attitude
    about a constant CG, its inertia_kg_m2 (scaled by the liftoff mass' change under
    dry_mass_scale), else a uniform rod m_liftoff L^2 / 12."""
    if attitude_reason(cfg) is not None or not stages:
        return None
    from ..aero.attitude import geometry_attitude, rod_inertia_kg_m2, stability_attitude

    st = stages[0]
    casing = casings_kg[0] * cfg.dry_mass_scale
    if cfg.stability is not None:
        spec = cfg.stability
        liftoff = st.structure_mass_kg + st.propellant_mass_kg
        if spec.inertia_kg_m2 is not None:
            nominal = cfg.stages[0].structure_mass_kg + casings_kg[0] + st.propellant_mass_kg
            inertia = spec.inertia_kg_m2 * liftoff / nominal
        else:
            inertia = rod_inertia_kg_m2(liftoff, spec.length_m)
        return stability_attitude(spec, st.diameter_m, st.structure_mass_kg, inertia)
    layout = cfg.mass_layout
    if layout is not None and layout.inertia_kg_m2 is not None and cfg.dry_mass_scale != 1.0:
        layout = replace(layout, inertia_kg_m2=layout.inertia_kg_m2 * cfg.dry_mass_scale)
    return geometry_attitude(cfg.geometry, st.structure_mass_kg - casing, casing, layout)[0]


# -- building the model ---------------------------------------------------------------


def stage_motor(st: StageConfig) -> Motor | None:
    return read_motor(st.motor_file) if st.motor_file is not None else None


def build_model(cfg: RocketConfig, *, thrust: str = "curve", drag_enabled: bool = True,
                gravity: str = "inverse-square") -> FlightModel:
    """The core FlightModel of a configuration.

    thrust: 'curve' uses each stage's motor file where it has one, else its average
    thrust; 'average' replaces every curve by its average thrust over its burn time
    (the thesis' "Average Thrust Values").
    """
    problems = []
    stages = []
    casings = []
    for i, st in enumerate(cfg.stages, start=1):
        motor = None
        try:
            motor = stage_motor(st)
        except RocketfmuError as exc:
            problems.append(f"stage {i}: {exc}")
            continue
        mp = st.propellant_mass_kg
        if mp is None:
            mp = motor.propellant_mass_kg if motor is not None else None
            if mp is None:
                problems.append(f"stage {i}: propellant_mass_kg is missing and the motor file does not give it")
                continue
        dry_motor = 0.0
        if motor is not None:
            curve = motor.curve
            if st.burn_time_s is not None:
                if st.burn_time_s > curve.burn_time_s:
                    problems.append(f"stage {i}: burn_time_s = {st.burn_time_s:g} is past the end of the thrust "
                                    f"curve of {st.motor_file} ({curve.burn_time_s:g} s); give at most that")
                    continue
                if st.burn_time_s < curve.burn_time_s:
                    curve = curve.cut(st.burn_time_s)
            if thrust == "average":
                curve = ThrustCurve.constant(curve.average_thrust_n, curve.burn_time_s)
            casing = motor.casing_mass_kg
            dry_motor = st.motor_dry_mass_kg if st.motor_dry_mass_kg is not None else (casing or 0.0)
        else:
            curve = ThrustCurve.constant(st.average_thrust_n, st.burn_time_s)
            dry_motor = st.motor_dry_mass_kg or 0.0
        stages.append(Stage(st.diameter_m, (st.structure_mass_kg + dry_motor) * cfg.dry_mass_scale, mp, curve,
                            st.separation_delay_s, st.ignition_delay_s))
        casings.append(dry_motor)
    if problems:
        raise ConfigError(problems, cfg.name)
    angle = cfg.angle_deg
    if cfg.deflection:
        total = sum(s.structure_mass_kg + s.propellant_mass_kg for s in stages)
        try:
            angle = deflected_launch_angle_deg(cfg.angle_deg, total, cfg.rail_length_m, cfg.rod_radius_m,
                                               cfg.rod_modulus_pa)
        except ValueError as exc:
            raise ConfigError(str(exc), cfg.name) from None
    d = cfg.drag
    from ..core.model import constant_wind

    wind_along, wind_east, wind_north = constant_wind(cfg.wind_speed_m_s, cfg.wind_direction_deg)
    return FlightModel(
        heading_rad=math.radians(cfg.heading_deg % 360.0), atmosphere=atmosphere_table(cfg),
        wind_along_m_s=wind_along, wind_east_m_s=wind_east, wind_north_m_s=wind_north,
        thrust_along_air=cfg.thrust_direction == "air",
        stages=tuple(stages), drag=drag_table(d, cfg), launch_angle_rad=math.radians(angle),
        stage_drag=stage_drag_tables(cfg) if len(stages) > 1 else (),
        drag_power_on=drag_table(cfg.drag_power_on, cfg) if cfg.drag_power_on is not None else None,
        rail_length_m=cfg.rail_length_m,
        # Without the rocket's length the critical-velocity rule (thesis eq. 2.4) has no length to
        # use: the rocket leaves the rail at its end (Vcr = 0), never at a rule on the rail's length.
        structure_length_m=cfg.structure_length_m if cfg.structure_length_m is not None else 0.0,
        site_elevation_m=cfg.site_elevation_m, cd_scale=d.scale, thrust_scale=cfg.thrust_scale,
        drag_enabled=drag_enabled, gravity=gravity,
        attitude=rocket_attitude(cfg, tuple(stages), tuple(casings)),
        airbrakes=airbrake_drag(cfg),
    )


def airbrake_drag(cfg: RocketConfig) -> AirbrakeDrag | None:
    """FlightModel.airbrakes of a configuration: its [airbrakes] table with its reference area
    (given, else the rocket's, pi d^2 / 4 of stage 1's diameter_m) and override; None without."""
    a = cfg.airbrakes
    if a is None:
        return None
    area = a.reference_area_m2
    if area is None:
        area = math.pi / 4.0 * cfg.stages[0].diameter_m ** 2
    return replace(a.drag, reference_area_m2=area, override=a.override_rocket_drag)


def geometry_drag_table(cfg: RocketConfig, stage: int = 0) -> Table2D:
    """Cd against Mach and altitude of the rocket's [geometry] (Niskanen's build-up,
    rocketfmu.aero) for the stack flying with stage ``stage`` (0 = bottom) at its bottom: each row
    at the Reynolds numbers of the flight's air at that altitude (the day's weather when the
    configuration has one), referred to that stage's reference area (pi d^2 / 4 of its
    diameter_m); cached per geometry, length, area and air."""
    if cfg is None or cfg.geometry is None:
        raise ConfigError("[drag] profile 'geometry' needs a [geometry] table")
    st = cfg.stages[stage] if cfg.stages else None
    area = math.pi / 4.0 * st.diameter_m ** 2 if st is not None and st.diameter_m > 0 else None
    return _geometry_table(cfg.geometry, cfg.site_elevation_m, atmosphere_table(cfg),
                           st.geometry_length_m if st is not None else None, area)


def stage_drag_tables(cfg: RocketConfig) -> tuple:
    """FlightModel.stage_drag: per stage, the geometry drag of the stack above the spent stages
    (a rocket file with [geometry]; () otherwise: one table for the whole flight)."""
    if cfg.geometry is None or cfg.drag.profile != "geometry":
        return ()
    return tuple(geometry_drag_table(cfg, k) for k in range(len(cfg.stages)))


@functools.lru_cache(maxsize=32)
def _geometry_table(geometry, site_elevation_m: float, atmosphere, length_m: float | None,
                    area_m2: float | None) -> Table2D:
    from ..aero import air_of, cd_rows
    from ..aero.geometry import stack_above

    g = stack_above(geometry, length_m) if length_m is not None else geometry
    mach, altitudes, rows = cd_rows(g, site_elevation_m, air_of(atmosphere))
    scale = g.reference_area_m2 / area_m2 if area_m2 else 1.0  # the force is q Cd A of the geometry's A
    if scale != 1.0:
        rows = tuple(tuple(c * scale for c in r) for r in rows)
    return Table2D(mach, altitudes, rows)


def atmosphere_table(cfg: RocketConfig):
    """The core's AtmosphereTable of the configuration's weather, or None for US 1976.

    Tables are cached per (file, its modification time, site, time): a study reads its file once.
    """
    if cfg.atmosphere_file is None and cfg.ground_temperature_k is None and cfg.ground_pressure_pa is None:
        return None
    f = cfg.atmosphere_file
    key = (str(f) if f else None, f.stat().st_mtime_ns if f and f.is_file() else None, cfg.latitude_deg,
           cfg.longitude_deg, cfg.launch_time, cfg.site_elevation_m, cfg.ground_temperature_k, cfg.ground_pressure_pa)
    return _atmosphere_table(key)


@functools.lru_cache(maxsize=16)
def _atmosphere_table(key):
    from ..environment import adjusted_standard, load_profile, parse_time, table_of

    path, _, lat, lon, time, site, t_ground, p_ground = key
    if path is None:
        profile = adjusted_standard(site, t_ground, p_ground)
    else:
        profile = load_profile(path, latitude_deg=lat, longitude_deg=lon,
                               time=parse_time(time) if time else None)
    return table_of(profile, site - 100.0)


def describe_drag(d: DragConfig | None, given: bool = True) -> str:
    """The drag model a configuration flies, in words (for summaries): its source and scale.

    given: False when the rocket file names no drag source (the default profile is flown)."""
    if d is None:
        return "none"
    if d.profile == "geometry":
        text = "geometry build-up ([geometry], Cd against Mach and altitude)"
    elif d.profile == "constant":
        text = f"constant Cd {d.cd:g}"
    elif d.profile == "table":
        text = f"Mach-Cd table {d.file.name}" if d.file is not None else f"Mach-Cd table ({len(d.mach)} points)"
    else:
        text = f"thesis profile {d.profile}" + ("" if given else " (the default: the file names no drag source)")
    return text + (f" x {d.scale:g}" if d.scale != 1.0 else "")


def drag_model_text(cfg: RocketConfig) -> str:
    """describe_drag of a configuration, with its power-on table when it has one."""
    off = describe_drag(cfg.drag, cfg.drag_source_given)
    if cfg.drag_power_on is None:
        return off
    return f"power off: {off}; power on: {describe_drag(cfg.drag_power_on)}"


def drag_table(d: DragConfig, cfg: RocketConfig | None = None) -> Table1D | Table2D:
    """The core Cd(Mach) table of a drag configuration (the scale is applied by the model)."""
    if d.profile == "geometry":
        return geometry_drag_table(cfg)
    if d.profile == "constant":
        return Table1D((0.0,), (d.cd,))
    if d.profile == "table":
        return Table1D(d.mach, d.cd_table)
    return DRAG_PROFILES[d.profile]


def parse_drag_option(text: str, base_dir: Path | None = None) -> DragConfig:
    """The CLI's --drag: constant:CD, a profile name, or a Mach-Cd CSV file."""
    if text.startswith("constant:"):
        try:
            cd = float(text.split(":", 1)[1])
        except ValueError:
            raise ConfigError(f"--drag {text!r}: the constant Cd after 'constant:' is not a number") from None
        if not cd >= 0:
            raise ConfigError(f"--drag {text!r}: Cd must be >= 0")
        return DragConfig("constant", cd=cd)
    if text in DRAG_PROFILES:
        return DragConfig(text)
    path = _resolve(base_dir or Path.cwd(), text)
    if path.is_file():
        t = read_drag_csv(path)
        return DragConfig("table", mach=t.x, cd_table=t.y, file=path)
    raise ConfigError(f"--drag {text!r} is not constant:CD, one of {', '.join(DRAG_PROFILES)}, or an existing CSV file")
