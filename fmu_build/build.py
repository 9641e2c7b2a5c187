"""Build recipe of RocketFMU.fmu, Recovery.fmu and AirbrakeController.fmu (pythonfmu 0.7).

    python fmu_build/build.py [--out DIR]      (or: rocketfmu fmu build [--out DIR])

Each FMU carries the entry script, pythonfmu's Python files and the whole rocketfmu
package in its resources, so a host needs only a Python 3.11+ interpreter: the stepping
core and the rocket files use the standard library only (and the compiled kernel where
the host matches the build machine; pure Python elsewhere).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ENTRY_SCRIPTS = {"RocketFMU": HERE / "rocketfmu_rocket.py", "Recovery": HERE / "rocketfmu_recovery.py",
                 "AirbrakeController": HERE / "rocketfmu_controller.py"}


def bundle_name() -> str:
    """The name the package has inside the FMUs: versioned, so that an FMU never runs a host's
    rocketfmu (or another version's) nor leaves its copy where the host imports rocketfmu."""
    import rocketfmu

    return "rocketfmu_fmu_" + rocketfmu.__version__.replace(".", "_").replace("-", "_")


def package_copy(dest: Path) -> Path:
    """A clean copy of the installed rocketfmu package (no caches) to bundle, under bundle_name()."""
    import rocketfmu

    src = Path(rocketfmu.__file__).resolve().parent
    target = dest / bundle_name()
    # The compiled kernel goes in (used where the host's Python matches the build's, else the
    # pure-Python core runs): its C source stays out.
    shutil.copytree(src, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.c"))
    return target


def entry_script(template: Path, dest: Path, stem: str | None = None, text: str | None = None) -> Path:
    """An entry script importing the bundled package; its module name carries the version too."""
    bundle = bundle_name()
    text = text if text is not None else template.read_text()
    text = text.replace("from rocketfmu.", f"from {bundle}.")
    out = dest / f"{stem or template.stem}_{bundle.removeprefix('rocketfmu_fmu_')}.py"
    out.write_text(text)
    return out


def build(out: Path) -> list[Path]:
    from pythonfmu import FmuBuilder

    from rocketfmu.fmu.loader import add_loader, compile_loader

    out.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="rocketfmu_fmu_") as tmp:
        pkg = package_copy(Path(tmp))
        loader = compile_loader(Path(tmp))
        if loader is None:
            print("warning: no C compiler: the FMUs keep pythonfmu's binary alone (C/C++ hosts then need "
                  "libpython preloaded)", file=sys.stderr)
        staging = Path(tempfile.mkdtemp(prefix=".fmu-build-", dir=out))
        try:
            for name, template in ENTRY_SCRIPTS.items():
                script = entry_script(template, Path(tmp))
                made = FmuBuilder.build_FMU(script, dest=staging, project_files=[pkg], canGetAndSetFMUstate=True,
                                            canSerializeFMUstate=True)
                if loader is not None:
                    add_loader(Path(made), name, loader)
                    record_guid(Path(made))
                target = out / f"{name}.fmu"
                Path(made).replace(target)  # atomic: a failed build never leaves a half-written FMU
                built.append(target)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return built


def record_guid(fmu: Path) -> None:
    """Add the modelDescription's guid to resources/rocketfmu_loader.cfg (a 'guid=' line), rewriting the
    FMU atomically: the FMU's binary checks fmi2Instantiate's fmuGUID against it.  Hosts may unzip
    only binaries/ and resources/ (fmpy's simulate_fmu does), so the modelDescription itself may be
    absent where the binary runs."""
    import os
    import xml.etree.ElementTree as ET
    import zipfile

    cfg_name = "resources/rocketfmu_loader.cfg"
    fd, tmp = tempfile.mkstemp(suffix=".fmu", dir=fmu.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
            guid = ET.fromstring(zin.read("modelDescription.xml")).get("guid")
            if not guid:
                raise RuntimeError(f"{fmu}: its modelDescription.xml has no guid")
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == cfg_name:
                    text = "".join(line for line in data.decode().splitlines(keepends=True)
                                   if not line.startswith("guid="))
                    data = (text + f"guid={guid}\n").encode()
                zout.writestr(item, data)
        os.chmod(tmp, fmu.stat().st_mode & 0o777)
        os.replace(tmp, fmu)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def model_name(text: str) -> str:
    """An FMI model identifier from a name (rocketfmu.fmu.master.model_identifier)."""
    from rocketfmu.fmu.master import model_identifier

    return model_identifier(text)


def pack_rocket(toml: Path, dest: Path) -> Path:
    """The rocket file and the files it names, copied into dest/rocket/ with paths made local."""
    import tomlkit

    from rocketfmu.rocket import load_rocket

    cfg = load_rocket(toml)  # every problem of the file, before anything is built
    folder = dest / "rocket"
    folder.mkdir(parents=True)
    doc = tomlkit.parse(Path(toml).read_text(encoding="utf-8-sig"))
    for st, sc in zip(doc.get("stage", []), cfg.stages):
        if sc.motor_file is not None:
            shutil.copy(sc.motor_file, folder / Path(sc.motor_file).name)
            st["motor_file"] = Path(sc.motor_file).name
            if "motor" in st:  # a library name, resolved to that file: the FMU carries the file
                del st["motor"]
    drag = doc.get("drag")
    for table, dc in ((drag, cfg.drag), (drag.get("power_off") if drag else None, cfg.drag),
                      (drag.get("power_on") if drag else None, cfg.drag_power_on)):
        if table is not None and dc is not None and "file" in table and dc.file is not None:
            shutil.copy(dc.file, folder / Path(dc.file).name)
            table["file"] = Path(dc.file).name
    brakes = doc.get("airbrakes")
    if brakes is not None and cfg.airbrakes is not None and "drag_file" in brakes:  # the brakes' drag table
        shutil.copy(cfg.airbrakes.drag_file, folder / Path(cfg.airbrakes.drag_file).name)
        brakes["drag_file"] = Path(cfg.airbrakes.drag_file).name
    if cfg.atmosphere_file is not None:  # the day's weather travels with the rocket
        shutil.copy(cfg.atmosphere_file, folder / Path(cfg.atmosphere_file).name)
        doc["launch"]["atmosphere"] = Path(cfg.atmosphere_file).name
    target = folder / Path(toml).name
    target.write_text(tomlkit.dumps(doc), encoding="utf-8")
    return target


def build_rocket_fmu(toml: Path, name: str | None, out: Path) -> tuple[Path, ...]:
    """The FMUs of one rocket: (DIR/<Name>.fmu, DIR/<Name>Recovery.fmu), and
    DIR/<Name>AirbrakeController.fmu when the rocket file has [airbrakes].

    <Name>.fmu is RocketFMU's entry script under the model's name, the rocket packed in its
    resources (the default of rocket_file), a default experiment past the predicted landing.
    <Name>Recovery.fmu is the Recovery FMU whose parameters start at the rocket's [recovery]
    (zero drag areas, no parachute, without one: a warning says so), so the pair flies the rocket
    file's parachutes without the host setting them; a host may still set other values.
    <Name>AirbrakeController.fmu is the Controller FMU with the same packed rocket (its
    [airbrakes]: the schedule or the target, the rates and sensors; deploy_after_burnout's start
    value is the file's)."""
    import re

    from rocketfmu.fmu.loader import compile_loader
    from rocketfmu.fmu.master import rocket_fmu_defaults
    from rocketfmu.rocket import load_rocket

    cfg = load_rocket(toml)
    ident = model_name(name or cfg.name)
    stop, parachutes, has_recovery = rocket_fmu_defaults(cfg)
    if not has_recovery:
        print(f"warning: rocket {cfg.name!r} has no [recovery] table: {ident}Recovery.fmu opens no parachute "
              "(drag areas 0) unless its host sets them", file=sys.stderr)
    out.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="rocketfmu_fmu_") as tmp:
        tmp = Path(tmp)
        pkg = package_copy(tmp)
        packed = pack_rocket(toml, tmp)
        text = _renamed(ENTRY_SCRIPTS["RocketFMU"], "RocketFMU", ident)
        text = re.sub(r'PACKED_ROCKET = ""', f'PACKED_ROCKET = "rocket/{packed.name}"', text, count=1)
        text = re.sub(r'PACKED_NAME = ""', lambda m: f"PACKED_NAME = {cfg.name!r}", text, count=1)
        text = re.sub(r"STOP_TIME = 120\.0", f"STOP_TIME = {stop!r}", text, count=1)
        label = cfg.name.replace("\\", "/").replace('"', "'")  # inside a string literal of the script
        text = text.replace('description = ("Multistage point-mass', f'description = ("{label}: multistage point-mass')
        # The preset parameter's description names the packed rocket (the entry script, from PACKED_NAME).
        script = entry_script(ENTRY_SCRIPTS["RocketFMU"], tmp, f"rocketfmu_{ident.lower()}", text)
        rec_ident = f"{ident}Recovery"
        rtext = _renamed(ENTRY_SCRIPTS["Recovery"], "Recovery", rec_ident)
        rtext, n = re.subn(r"^    PARACHUTES = \{[^}]*\}", lambda m: f"    PARACHUTES = {parachutes!r}", rtext, count=1,
                           flags=re.M)
        if not n:
            raise RuntimeError(f"{ENTRY_SCRIPTS['Recovery']}: no 'PARACHUTES = {{...}}' to set")
        rtext = rtext.replace('description = "Parachute recovery:', f'description = "{label} parachute recovery:')
        rscript = entry_script(ENTRY_SCRIPTS["Recovery"], tmp, f"rocketfmu_{rec_ident.lower()}", rtext)
        jobs = [(script, ident, [pkg, packed.parent]), (rscript, rec_ident, [pkg])]
        if cfg.airbrakes is not None:
            ctl_ident = f"{ident}AirbrakeController"
            jobs.append((entry_script(ENTRY_SCRIPTS["AirbrakeController"], tmp, f"rocketfmu_{ctl_ident.lower()}",
                                      controller_text(cfg, ctl_ident, packed.name)), ctl_ident, [pkg, packed.parent]))
        loader = compile_loader(tmp)
        staging = Path(tempfile.mkdtemp(prefix=".fmu-build-", dir=out))
        try:
            made = [(_one_fmu(s, i, files, staging, loader), out / f"{i}.fmu") for s, i, files in jobs]
            for src, target in made:
                src.replace(target)  # all built before any replaces an older one
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return tuple(out / f"{i}.fmu" for _, i, _ in jobs)


def controller_text(cfg, ident: str, packed_name: str) -> str:
    """The Controller FMU's entry script for a packed rocket (cfg, its [airbrakes]): the class named
    ident, its rocket, its deploy_after_burnout, and a description saying what it flies."""
    import re

    a = cfg.airbrakes
    label = cfg.name.replace("\\", "/").replace('"', "'")
    text = _renamed(ENTRY_SCRIPTS["AirbrakeController"], "AirbrakeController", ident)
    text = re.sub(r'PACKED_ROCKET = ""', f'PACKED_ROCKET = "rocket/{packed_name}"', text, count=1)
    text = re.sub(r'PACKED_NAME = ""', lambda m: f"PACKED_NAME = {cfg.name!r}", text, count=1)
    text = re.sub(r"DEPLOY_AFTER_BURNOUT = True", f"DEPLOY_AFTER_BURNOUT = {bool(a.deploy_after_burnout)!r}", text,
                  count=1)
    if a.target_apogee_m is not None:
        what = f"flies its built-in apogee-targeting controller to {a.target_apogee_m:g} m AGL"
    else:
        what = ("flies its schedule, time-based (the inputs only detect apogee; target_apogee > 0 flies the built-in "
                "controller instead)")
    new, n = re.subn(r'description = \(".*?"\)\n', lambda m: f'description = ("{label} air-brake controller '
                     f'(rocketfmu\'s built-in): {what}; samples at {a.sampling_rate_hz:g} Hz")\n', text, count=1,
                     flags=re.S)
    if not n:
        raise RuntimeError(f"{ENTRY_SCRIPTS['AirbrakeController']}: no 'description = (...)' to set")
    return new


def _renamed(template: Path, cls: str, ident: str) -> str:
    """The entry script's text with its slave class renamed to the model identifier."""
    import re

    text, renamed = re.subn(rf"^class {cls}\(", f"class {ident}(", template.read_text(), count=1, flags=re.M)
    if not renamed:  # the entry script's class line changed: an FMU with no class of its name
        raise RuntimeError(f"{template}: no 'class {cls}(' line to rename")
    return text


def _one_fmu(script: Path, ident: str, project_files: list, staging: Path, loader) -> Path:
    from pythonfmu import FmuBuilder

    from rocketfmu.fmu.loader import add_loader

    made = FmuBuilder.build_FMU(script, dest=staging, project_files=project_files, canGetAndSetFMUstate=True,
                                canSerializeFMUstate=True)
    if loader is not None:
        add_loader(Path(made), ident, loader)
        record_guid(Path(made))
    return Path(made)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/fmu"), help="output folder (default out/fmu)")
    ap.add_argument("--rocket", type=Path, help="build the FMUs of this rocket file instead (<Name>.fmu and "
                                                "<Name>Recovery.fmu with its [recovery])")
    ap.add_argument("--name", help="model name of that FMU (default from the rocket's name)")
    args = ap.parse_args(argv)
    if args.rocket is not None:
        from rocketfmu.core.errors import RocketfmuError
        try:
            for path in build_rocket_fmu(args.rocket, args.name, args.out):
                print(path)
        except RocketfmuError as exc:
            print(f"rocketfmu: error: {exc}", file=sys.stderr)
            return 2
        return 0
    for path in build(args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
