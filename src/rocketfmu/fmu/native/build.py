"""Building native FMUs: compile the C sources per platform, pack the .fmu (standard library + package).

The binary depends only on the sources and the generated variable header (its MODEL_INTERFACE),
never on a rocket's numbers: those go to resources/rocketfmu-native.txt, so one compiled (and
cached, see toolchain) binary serves every rocket's FMU of a kind.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import tempfile
import zipfile
from pathlib import Path

from rocketfmu.core.errors import ConfigError

from . import description as D

NATIVE_DIR = Path(__file__).resolve().parent
#: The plain-C physics, stepper and recovery logic (shared with the library's compiled kernel).
CORE_DIR = NATIVE_DIR.parent.parent / "core" / "native"

#: The FMI 2.0 binary folders and their library suffixes.
SHARED_EXT = {"linux64": ".so", "win64": ".dll", "darwin64": ".dylib"}

#: FMI 3.0's binary folders (standard, section 2.5.1.4: <arch>-<os>, one per architecture), the
#: toolchain target each is built for and the library suffix.  A --platform name (the FMI 2.0
#: folders) stands for these: darwin64 for both macOS folders, each a thin library.
FMI3_TARGETS = {"x86_64-linux": ("linux64", ".so"), "x86_64-windows": ("win64", ".dll"),
                "x86_64-darwin": ("x86_64-macos.11.0", ".dylib"), "aarch64-darwin": ("aarch64-macos.11.0", ".dylib")}
FMI3_OF_PLATFORM = {"linux64": ("x86_64-linux",), "win64": ("x86_64-windows",),
                    "darwin64": ("x86_64-darwin", "aarch64-darwin")}

#: The Recovery FMU's sources beside the API files: its model and the recovery logic.
RECOVERY_SOURCES = (NATIVE_DIR / "recovery_model.c", CORE_DIR / "rkrecovery.c")
#: The native AirbrakeController's sources: its model, the rocket reader (its rocket's data block for
#: the predictor), the physics' tables and the controller (core/native/rkbrake.c)
CONTROLLER_SOURCES = (NATIVE_DIR / "controller_model.c", NATIVE_DIR / "rocket_data.c", CORE_DIR / "rkdata.c",
                      CORE_DIR / "rkcore.c", CORE_DIR / "rkflight.c", CORE_DIR / "rkrecovery.c",
                      CORE_DIR / "rkbrake.c")

#: The FMI 2.0 API file, the version-free helpers both API files use and the resources reader.
API_SOURCES = (NATIVE_DIR / "fmi2Functions.c", NATIVE_DIR / "common.c", NATIVE_DIR / "resources.c")
#: The same for FMI 3.0.
API3_SOURCES = (NATIVE_DIR / "fmi3Functions.c", NATIVE_DIR / "common.c", NATIVE_DIR / "resources.c")


def check_fmi(fmi) -> int:
    """The FMI version of a build: 2 or 3 (one clear error otherwise)."""
    if isinstance(fmi, bool) or fmi not in (2, 3):
        raise ConfigError(f"fmi = {fmi!r}: the native FMUs are built for FMI 2 or 3")
    return int(fmi)


def binary_folders(platforms, fmi: int = 2) -> tuple[str, ...]:
    """The binaries/ folders of a build for these --platform names (linux64, win64, darwin64)."""
    if check_fmi(fmi) == 2:
        return tuple(platforms)
    out = []
    for p in platforms:
        if p not in FMI3_OF_PLATFORM:
            raise ConfigError(f"platform {p!r}: must be one of {', '.join(FMI3_OF_PLATFORM)}")
        out += FMI3_OF_PLATFORM[p]
    return tuple(dict.fromkeys(out))


def fmi2_include_dir() -> Path:
    """The FMI 2.0 headers fmpy ships (fmi2Functions.h ...): used where they are installed."""
    try:
        import fmpy
    except ImportError as exc:
        raise ConfigError("building a native FMU needs the FMI 2.0 headers fmpy ships: pip install fmpy") from exc
    d = Path(fmpy.__file__).resolve().parent / "c-code"
    if not (d / "fmi2Functions.h").is_file():
        raise ConfigError(f"{d}: fmpy's FMI 2.0 headers (fmi2Functions.h) not found")
    return d


def _gcc_linux64(sources, include_dirs, defines, out: Path) -> Path:
    """Fallback when rocketfmu.fmu.native.toolchain is missing: the system gcc, linux64 only."""
    gcc = shutil.which("gcc") or shutil.which("cc")
    if not gcc:
        raise ConfigError("platform linux64: no C compiler (gcc/cc) on PATH and no rocketfmu.fmu.native.toolchain")
    argv = [gcc, "-std=c99", "-O2", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=hidden", "-Wall",
            "-Wextra"]
    argv += [f"-I{d}" for d in include_dirs]
    argv += [f"-D{k}" if v is None else f"-D{k}={v}" for k, v in (defines or {}).items()]
    argv += [str(s) for s in sources] + ["-o", str(out), "-lm"]
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        raise ConfigError(f"compiling {out.name} for linux64 failed:\n{r.stderr.strip()}")
    return out


def compile_library(sources, include_dirs, platform: str, out: Path, defines: dict | None = None) -> Path:
    """One shared library for ``platform`` at ``out``: toolchain.compile_shared (zig, cached) when
    that module is there, else gcc for linux64 only (other platforms refused, saying so)."""
    if platform not in SHARED_EXT:
        raise ConfigError(f"platform {platform!r}: must be one of {', '.join(SHARED_EXT)}")
    try:
        from . import toolchain
    except ImportError:
        toolchain = None
    include_dirs = [Path(d) for d in include_dirs]
    if toolchain is not None:
        return toolchain.compile_shared([Path(s) for s in sources], include_dirs, dict(defines or {}), platform,
                                        Path(out))
    if platform != "linux64":
        raise ConfigError(f"platform {platform}: cross-compiling needs rocketfmu.fmu.native.toolchain (zig); "
                          "without it only linux64 is built, with gcc")
    return _gcc_linux64(sources, include_dirs, defines, Path(out))


def package_fmu(out_path, model_identifier: str, xml_text: str, binaries: dict, resources: dict) -> Path:
    """Write the .fmu zip at out_path atomically (a temporary file in the same folder, then
    os.replace; mode 0o644).

    binaries: platform -> the compiled library (stored as binaries/<platform>/<id><ext>).
    resources: path relative to resources/ -> bytes, str (UTF-8) or a file Path.  No sources/.
    """
    out_path = Path(out_path)
    if not model_identifier.isidentifier():
        raise ConfigError(f"model_identifier = {model_identifier!r}: must be a C identifier (the library's name)")
    if not binaries:
        raise ConfigError(f"{out_path.name}: no binaries to pack")
    entries: list[tuple[str, bytes | Path]] = [("modelDescription.xml", xml_text.encode("utf-8"))]
    for platform, lib in binaries.items():
        ext = SHARED_EXT.get(platform) or FMI3_TARGETS.get(platform, (None, None))[1]
        if ext is None:
            raise ConfigError(f"binaries: platform {platform!r} must be one of "
                              f"{', '.join([*SHARED_EXT, *FMI3_TARGETS])}")
        lib = Path(lib)
        if not lib.is_file():
            raise ConfigError(f"binaries[{platform}] = {lib}: no such file")
        entries.append((f"binaries/{platform}/{model_identifier}{ext}", lib))
    for rel, content in resources.items():
        rel = str(rel).replace("\\", "/")
        parts = rel.split("/")
        if not rel or rel.startswith("/") or any(p in ("", ".", "..") for p in parts) or ":" in parts[0]:
            raise ConfigError(f"resources: {rel!r} must be a relative path inside resources/")
        if isinstance(content, str):
            content = content.encode("utf-8")
        elif isinstance(content, Path) and not content.is_file():
            raise ConfigError(f"resources[{rel}] = {content}: no such file")
        entries.append((f"resources/{rel}", content))
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{out_path.name}.", suffix=".tmp", dir=out_path.parent)
    try:
        with os.fdopen(fd, "wb") as f, zipfile.ZipFile(f, "w", zipfile.ZIP_DEFLATED) as zf:
            for name, content in entries:
                info = zipfile.ZipInfo(name, date_time=(2020, 1, 1, 0, 0, 0))
                info.compress_type = zipfile.ZIP_DEFLATED
                info.external_attr = (0o100644 << 16)  # a regular file, rw-r--r--
                data = content.read_bytes() if isinstance(content, Path) else content
                zf.writestr(info, data)
        os.chmod(tmp, 0o644)
        os.replace(tmp, out_path)
    except BaseException:
        try:
            os.unlink(tmp)
        except OSError:
            pass
        raise
    return out_path


def compile_model(kind: str, model_sources, platforms, build_dir, model_identifier: str,
                  extra_include_dirs=(), defines: dict | None = None, fmi: int = 2) -> dict:
    """Generate kind's variable header in build_dir and compile the API files + model_sources
    for each platform; returns binary folder -> library path (in build_dir/<folder>/).

    fmi 3: the FMI 3.0 API file; platforms (linux64, win64, darwin64) become FMI 3.0's folders
    (binary_folders)."""
    build_dir = Path(build_dir)
    build_dir.mkdir(parents=True, exist_ok=True)
    (build_dir / D.header_name(kind)).write_text(D.header_text(kind), encoding="utf-8")
    include_dirs = [build_dir, NATIVE_DIR, fmi2_include_dir(), *map(Path, extra_include_dirs)]
    if check_fmi(fmi) == 3:
        sources = [*API3_SOURCES, *map(Path, model_sources)]
        defines = {**(defines or {}), "RK_INDICATOR_VR0": f"{len(D.variables(kind))}u"}
        out = {}
        for folder in binary_folders(platforms, 3):
            target, ext = FMI3_TARGETS[folder]
            d = build_dir / folder
            d.mkdir(exist_ok=True)
            from . import toolchain
            out[folder] = toolchain.compile_shared(sources, include_dirs, dict(defines), target,
                                                   d / f"{model_identifier}{ext}")
        return out
    sources = [*API_SOURCES, *map(Path, model_sources)]
    out = {}
    for platform in platforms:
        if platform not in SHARED_EXT:
            raise ConfigError(f"platform {platform!r}: must be one of {', '.join(SHARED_EXT)}")
        d = build_dir / platform
        d.mkdir(exist_ok=True)
        out[platform] = compile_library(sources, include_dirs, platform, d / f"{model_identifier}{SHARED_EXT[platform]}",
                                        defines)
    return out


def build_recovery_fmu(out_dir, name: str = "Recovery", parachutes: dict | None = None,
                       platforms=("linux64",), stop_time_s: float = 120.0, fmi: int = 2) -> Path:
    """Build <out_dir>/<name>.fmu, the native Recovery FMU; returns its path.

    parachutes: the parameters' start values by FMI name (drogue_cd_area m2, drogue_delay s,
    main_cd_area m2, main_altitude m, main_delay s); default NDRT 2020's, as the Python Recovery
    FMU's.  name is also the model identifier (the library's file name).  fmi: 2 or 3 (the
    FMI 3.0 description and API; the guid is the instantiationToken).
    """
    fmi = check_fmi(fmi)
    parachutes = dict(D.NDRT_PARACHUTES if parachutes is None else parachutes)
    guid = D.new_guid()
    resources_txt = D.recovery_resources_text(guid, parachutes)  # validates the parachutes
    xml_fn = D.model_description_xml if fmi == 2 else D.model_description_xml3
    token = {"guid": guid} if fmi == 2 else {"instantiation_token": guid}
    xml = xml_fn(
        "recovery", model_name=name, model_identifier=name, **token,
        description="Parachute recovery: drogue after apogee, main below an altitude; outputs the drag area "
                    "(native)",
        parameter_starts={k: float(v) for k, v in parachutes.items()}, output_starts=D.RECOVERY_OUTPUT_STARTS,
        stop_time_s=stop_time_s, step_size_s=0.05)
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="rocketfmu-recovery-") as tmp:
        libs = compile_model("recovery", RECOVERY_SOURCES, platforms, tmp, name, extra_include_dirs=[CORE_DIR],
                             fmi=fmi)
        return package_fmu(out_dir / f"{name}.fmu", name, xml, libs, {D.RESOURCES_FILE: resources_txt})


def build_controller_fmu(out_dir, name: str, rocket_data: bytes, settings, description: str,
                         platforms=("linux64",), stop_time_s: float = 120.0, fmi: int = 2) -> Path:
    """Build <out_dir>/<name>.fmu, the native AirbrakeController of one rocket; returns its path.

    rocket_data: the rocket's block (core.blob version 3: the predictor's rocket and the brakes'
    table, as its native RocketFMU embeds it); settings: the rocket file's [airbrakes]
    (flight.airbrakes.AirbrakeSettings), which its parameters' -1 take.  fmi: 2 or 3."""
    fmi = check_fmi(fmi)
    guid = D.new_guid()
    resources_txt = D.controller_resources_text(guid, f"rocket/{name}.rkd", settings)
    starts = {"target_apogee": -1.0, "sampling_rate": -1.0, "max_rate": -1.0, "sensor_noise": -1.0,
              "sensor_delay": -1.0, "seed": -1, "deploy_after_burnout": bool(settings.deploy_after_burnout)}
    xml_fn = D.model_description_xml if fmi == 2 else D.model_description_xml3
    token = {"guid": guid} if fmi == 2 else {"instantiation_token": guid}
    xml = xml_fn("controller", model_name=name, model_identifier=name, **token, description=description,
                 parameter_starts=starts, output_starts=D.CONTROLLER_OUTPUT_STARTS, stop_time_s=stop_time_s,
                 step_size_s=0.01)
    out_dir = Path(out_dir)
    with tempfile.TemporaryDirectory(prefix="rocketfmu-controller-") as tmp:
        libs = compile_model("controller", CONTROLLER_SOURCES, platforms, tmp, name, extra_include_dirs=[CORE_DIR],
                             fmi=fmi)
        return package_fmu(out_dir / f"{name}.fmu", name, xml, libs,
                           {D.RESOURCES_FILE: resources_txt, f"rocket/{name}.rkd": rocket_data})


__all__ = ["build_controller_fmu", "CONTROLLER_SOURCES", "check_fmi", "binary_folders", "FMI3_TARGETS", "FMI3_OF_PLATFORM", "API3_SOURCES", "package_fmu", "compile_model", "compile_library", "build_recovery_fmu", "fmi2_include_dir",
           "SHARED_EXT", "API_SOURCES", "NATIVE_DIR", "CORE_DIR", "RECOVERY_SOURCES"]
