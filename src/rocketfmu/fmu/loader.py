"""Build step of the FMUs' Linux binary (loader.c): compiled with the system C compiler and put
into the FMU's binary slot in place of pythonfmu 0.7's C++ binary.

It finds libpython itself, so C and C++ hosts load the FMU as it is (no LD_PRELOAD), and calls
the entry script's slave class directly.  ``resources/rocketfmu_loader.cfg`` names the slave
class and the build interpreter's libpython and prefix, which it tries first.  Where no C
compiler is found the FMU keeps pythonfmu's binary (which needs a host that provides libpython
and is unsafe at process exit), with a warning.
"""

from __future__ import annotations

import os
import platform
import shutil
import subprocess
import sysconfig
import tempfile
import zipfile
from pathlib import Path

SOURCE = Path(__file__).with_name("loader.c")
PLATFORM_DIR = "binaries/linux64"


def libpython_path() -> str | None:
    """The running interpreter's shared libpython, or None (a static build)."""
    libdir, name = sysconfig.get_config_var("LIBDIR"), sysconfig.get_config_var("INSTSONAME") or \
        sysconfig.get_config_var("LDLIBRARY")
    if not libdir or not name:
        return None
    p = Path(libdir) / name
    return str(p) if p.exists() else None


def compile_loader(out_dir: Path) -> Path | None:
    """The loader compiled into out_dir/rocketfmu_loader.so, or None without a C compiler."""
    cc = os.environ.get("CC") or shutil.which("cc") or shutil.which("gcc")
    if cc is None or platform.system() != "Linux" or platform.machine() not in ("x86_64", "AMD64"):
        return None
    target = out_dir / "rocketfmu_loader.so"
    r = subprocess.run([cc, "-O2", "-fPIC", "-shared", "-fvisibility=hidden", "-Wall", "-o", str(target),
                        str(SOURCE), "-ldl", "-lpthread"], capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"compiling the FMU loader failed:\n{r.stderr}")
    return target


def add_loader(fmu: Path, model_identifier: str, loader_so: Path) -> None:
    """Rewrite the FMU (atomically): our binary as <id>.so instead of pythonfmu's, and
    resources/rocketfmu_loader.cfg.  The slave class is named <id>, as in the entry scripts."""
    import sys

    fmu = Path(fmu)
    lib = libpython_path() or ""
    # The build environment's packages, for an interpreter the FMU starts from that libpython in
    # a C host (ERA5 weather needs netCDF4); ignored where they no longer exist.
    site_dirs = [d for d in dict.fromkeys((sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]))
                 if os.path.isdir(d) and ":" not in d]
    cfg = (f"slave_class={model_identifier}\nlibpython={lib}\npythonhome={sys.base_prefix}\n"
           f"sitepackages={':'.join(site_dirs)}\nbuilt_with=Python {platform.python_version()}\n")
    own = f"{PLATFORM_DIR}/{model_identifier}.so"
    fd, tmp = tempfile.mkstemp(suffix=".fmu", dir=fmu.parent)
    os.close(fd)
    try:
        with zipfile.ZipFile(fmu) as zin, zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as zout:
            for item in zin.infolist():
                data = zin.read(item.filename)
                if item.filename == own:
                    zout.write(loader_so, own)
                elif item.filename != "resources/rocketfmu_loader.cfg":
                    zout.writestr(item, data)
            zout.writestr("resources/rocketfmu_loader.cfg", cfg)
        os.chmod(tmp, 0o666 & ~_umask())
        os.replace(tmp, fmu)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def _umask() -> int:
    m = os.umask(0)
    os.umask(m)
    return m
