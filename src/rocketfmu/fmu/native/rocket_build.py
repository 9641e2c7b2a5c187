"""``rocketfmu fmu build --native``: the native RocketFMU and Recovery FMUs, compiled C, no Python.

Without a rocket file every shipped preset is embedded (``preset`` selects one, as in the Python
FMU); with one, that rocket alone, its motor curves, drag tables and the day's weather table
turned into the numbers the stepper flies (:mod:`.rocketdata`), so the FMU reads nothing but its
own resources.  The binaries do not depend on the rocket: the toolchain caches them, and a build
of another rocket only writes new resources.
"""

from __future__ import annotations

import re
import sys
import tempfile
from pathlib import Path
from xml.sax.saxutils import quoteattr

from ...core.errors import ConfigError
from . import description as D
from .build import CORE_DIR, NATIVE_DIR, build_controller_fmu, build_recovery_fmu, check_fmi, compile_model, package_fmu
from .rocketdata import encode_config, encode_model, native_model

#: The RocketFMU's sources beside the FMI API files: its model, the rocket reader, the physics.
ROCKET_SOURCES = (NATIVE_DIR / "rocket_model.c", NATIVE_DIR / "rocket_data.c", CORE_DIR / "rkdata.c",
                  CORE_DIR / "rkcore.c", CORE_DIR / "rkflight.c", CORE_DIR / "rkrecovery.c")
ALL_PLATFORMS = ("linux64", "win64", "darwin64")
#: The generic RocketFMU's default experiment (s), as the Python RocketFMU's.
STOP_TIME_S = 120.0


def default_platforms() -> tuple[str, ...]:
    """Every platform with zig; linux64 alone without it (the system compiler), saying so."""
    from .toolchain import have_zig

    if have_zig():
        return ALL_PLATFORMS
    print("rocketfmu: warning: no zig (pip install 'rocketfmu[native]'): the native FMUs get a linux64 binary "
          "only", file=sys.stderr)
    return ("linux64",)


def host_platform() -> str:
    """The FMI 2.0 binary folder of this machine (what a run on it loads)."""
    if sys.platform.startswith("win"):
        return "win64"
    if sys.platform == "darwin":
        return "darwin64"
    return "linux64"


def parameter_starts(preset: str) -> dict:
    """The native RocketFMU's parameter start values: the Python FMU's (RocketParameters)."""
    from ..slaves import RocketParameters
    from ..variables import NATIVE_ROCKET_PARAMETERS

    defaults = RocketParameters()
    starts = {name: getattr(defaults, name) for name in NATIVE_ROCKET_PARAMETERS}
    starts["preset"] = preset
    return starts


def _resources(embedded: dict[str, bytes], default: str, packed: bool, alias: str, guid: str) -> dict:
    starts = parameter_starts(default)
    extra = {"presets": ",".join(embedded), "default_preset": default, "packed": packed, "alias": alias}
    extra.update({f"start.{k}": (float(v) if isinstance(v, float) else v) for k, v in starts.items()
                  if k != "preset"})
    files = {D.RESOURCES_FILE: D.resources_text("rocket", guid, extra)}
    files.update({f"rocket/{name}.rkd": data for name, data in embedded.items()})
    return files


def _rocket_fmu(out: Path, ident: str, embedded: dict[str, bytes], default: str, packed: bool, alias: str,
                description: str, preset_text: str, stop_time_s: float, platforms, fmi: int = 2) -> Path:
    guid = D.new_guid()
    if fmi == 2:
        xml = D.model_description_xml("rocket", model_name=ident, model_identifier=ident, guid=guid,
                                      description=description, parameter_starts=parameter_starts(default),
                                      stop_time_s=stop_time_s, step_size_s=0.05)
    else:
        xml = D.model_description_xml3("rocket", model_name=ident, model_identifier=ident, instantiation_token=guid,
                                       description=description, parameter_starts=parameter_starts(default),
                                       stop_time_s=stop_time_s, step_size_s=0.05)
    # the preset parameter's description names what this FMU embeds
    xml = re.sub(r'(name="preset" valueReference="\d+" description=)"[^"]*"',
                 lambda m: m.group(1) + quoteattr(preset_text), xml, count=1)
    with tempfile.TemporaryDirectory(prefix="rocketfmu-native-") as tmp:
        libs = compile_model("rocket", ROCKET_SOURCES, platforms, tmp, ident, extra_include_dirs=[CORE_DIR], fmi=fmi)
        return package_fmu(out / f"{ident}.fmu", ident, xml, libs, _resources(embedded, default, packed, alias, guid))


def build_native_fmus(out_dir, platforms=None, fmi: int = 2) -> tuple[Path, Path]:
    """out_dir/RocketFMU.fmu (every shipped preset embedded) and out_dir/Recovery.fmu (NDRT 2020's
    parachutes, as the Python Recovery FMU).  fmi: 2 or 3 (FMI 3.0's description, API and binary
    folders)."""
    from ...rocket import load_preset, preset_names

    fmi = check_fmi(fmi)
    platforms = tuple(platforms or default_platforms())
    out = Path(out_dir)
    names = preset_names()
    embedded = {n: encode_config(load_preset(n), n) for n in names}
    default = parameter_starts_default()
    text = "Shipped rocket (embedded): " + ", ".join(names)
    rocket = _rocket_fmu(out, "RocketFMU", embedded, default, False, "",
                         "Multistage rocket flight (thesis model, in 3-D with the day's wind; weathercocking where "
                         "the rocket has the data), compiled: no Python needed", text, STOP_TIME_S, platforms, fmi)
    recovery = build_recovery_fmu(out, "Recovery", None, platforms, fmi=fmi)
    return rocket, recovery


def parameter_starts_default() -> str:
    """The generic RocketFMU's default preset: the Python RocketFMU's."""
    from ..slaves import RocketParameters

    return RocketParameters().preset


def build_native_rocket_fmus(rocket, out_dir, name: str | None = None, platforms=None,
                             fmi: int = 2) -> tuple[Path, ...]:
    """The native FMUs of one rocket: (out_dir/<Name>.fmu, out_dir/<Name>Recovery.fmu), the Recovery
    FMU's parameters starting at its [recovery] (zeros without one, with a warning); a rocket with
    [airbrakes] gets out_dir/<Name>AirbrakeController.fmu too, third: its built-in controller (or
    schedule) with the same rocket data.

    rocket: a rocket file, or a RocketConfig (a file under command-line options: its launch site,
    day and weather are embedded as given)."""
    from ...rocket import load_rocket
    from ..master import model_identifier, rocket_fmu_defaults

    fmi = check_fmi(fmi)
    platforms = tuple(platforms or default_platforms())
    cfg = rocket if hasattr(rocket, "stages") else load_rocket(rocket)
    if cfg.airbrakes is not None and len(cfg.airbrakes.schedule) > 256:  # refused before anything is written
        raise ConfigError(f"rocket {cfg.name!r}: [airbrakes] schedule has {len(cfg.airbrakes.schedule)} points; the "
                          "native AirbrakeController takes at most 256 (thin the schedule, or build the Python FMUs)")
    ident = model_identifier(name or cfg.name)
    stop, parachutes, has_recovery = rocket_fmu_defaults(cfg)
    if not has_recovery:
        print(f"rocketfmu: warning: rocket {cfg.name!r} has no [recovery] table: {ident}Recovery.fmu opens no "
              "parachute (drag areas 0) unless its host sets them", file=sys.stderr)
    out = Path(out_dir)
    weather = f", the day's air from {Path(cfg.atmosphere_file).name}" if cfg.atmosphere_file else ""
    model = native_model(cfg)
    data = encode_model(model, cfg, cfg.name)
    rocket_fmu = _rocket_fmu(
        out, ident, {ident: data}, ident, True, cfg.name,
        f"{cfg.name}: multistage rocket flight (thesis model, in 3-D with the day's wind; "
        f"{'weathercocking' if model.attitude is not None else 'the point mass'}"
        f"{'; air brakes at the input airbrake_level' if model.airbrakes is not None else ''}), compiled: no "
        f"Python needed; the rocket embedded{weather}",
        f"This FMU flies its embedded rocket {cfg.name} ({ident}); a preset other than its name is refused", stop,
        platforms, fmi)
    recovery_fmu = build_recovery_fmu(out, f"{ident}Recovery", parachutes, platforms, stop_time_s=stop, fmi=fmi)
    if model.airbrakes is None:
        return rocket_fmu, recovery_fmu
    from ...flight.airbrakes import airbrake_settings

    s = airbrake_settings(cfg)
    what = (f"its built-in apogee-targeting controller to {s.target_apogee_m:g} m AGL" if s.target_apogee_m is not None
            else "its [airbrakes] schedule")
    controller = build_controller_fmu(
        out, f"{ident}AirbrakeController", data, s,
        f"{cfg.name}: the air brakes' controller, compiled (no Python needed): flies {what}, sampled at "
        f"{s.sampling_rate_hz:g} Hz; inputs altitude and vertical_velocity, output airbrake_level", platforms,
        stop_time_s=stop, fmi=fmi)
    return rocket_fmu, recovery_fmu, controller


def check_platforms(names) -> tuple[str, ...]:
    """--platform values: each one of ALL_PLATFORMS (one clear error otherwise)."""
    bad = [n for n in names if n not in ALL_PLATFORMS]
    if bad:
        raise ConfigError(f"--platform {', '.join(bad)}: allowed: {', '.join(ALL_PLATFORMS)}")
    return tuple(dict.fromkeys(names))


__all__ = ["build_native_fmus", "build_native_rocket_fmus", "ALL_PLATFORMS", "ROCKET_SOURCES",
           "default_platforms", "check_platforms", "host_platform"]
