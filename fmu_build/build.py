"""Build recipe of RocketFMU.fmu and Recovery.fmu (pythonfmu 0.7).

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
ENTRY_SCRIPTS = {"RocketFMU": HERE / "rocketfmu_rocket.py", "Recovery": HERE / "rocketfmu_recovery.py"}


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
    text = text.replace("from rocketfmu.", f"from {bundle}.").replace('"rocketfmu", "rocket", "presets"', f'"{bundle}", "rocket", "presets"')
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
    if cfg.atmosphere_file is not None:  # the day's weather travels with the rocket
        shutil.copy(cfg.atmosphere_file, folder / Path(cfg.atmosphere_file).name)
        doc["launch"]["atmosphere"] = Path(cfg.atmosphere_file).name
    target = folder / Path(toml).name
    target.write_text(tomlkit.dumps(doc), encoding="utf-8")
    return target


def build_rocket_fmu(toml: Path, name: str | None, out: Path) -> tuple[Path, Path]:
    """The FMUs of one rocket: (DIR/<Name>.fmu, DIR/<Name>Recovery.fmu).

    <Name>.fmu is RocketFMU's entry script under the model's name, the rocket packed in its
    resources (the default of rocket_file), a default experiment past the predicted landing.
    <Name>Recovery.fmu is the Recovery FMU whose parameters start at the rocket's [recovery]
    (zero drag areas, no parachute, without one: a warning says so), so the pair flies the rocket
    file's parachutes without the host setting them; a host may still set other values."""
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
        loader = compile_loader(tmp)
        staging = Path(tempfile.mkdtemp(prefix=".fmu-build-", dir=out))
        try:
            made = [(_one_fmu(script, ident, [pkg, packed.parent], staging, loader), out / f"{ident}.fmu"),
                    (_one_fmu(rscript, rec_ident, [pkg], staging, loader), out / f"{rec_ident}.fmu")]
            for src, target in made:
                src.replace(target)  # both built before either replaces an older one
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return out / f"{ident}.fmu", out / f"{rec_ident}.fmu"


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
