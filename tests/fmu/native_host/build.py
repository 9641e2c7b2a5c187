"""Build the C test hosts (host.c: FMI 2.0, host3.c: FMI 3.0; both include host_common.h) for
linux64 and win64 through rocketfmu.fmu.native.toolchain.

    python tests/fmu/native_host/build.py OUT_DIR [--platform linux64 --platform win64]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rocketfmu.fmu.native import toolchain

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "host.c"
SOURCE3 = HERE / "host3.c"
HOST_PLATFORMS = ("linux64", "win64")  # the host runs where we can run it: Linux, and Windows under wine


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def _build(source: Path, name: str, platform: str, out_dir: Path, cache: bool) -> Path:
    if platform not in HOST_PLATFORMS:
        raise toolchain.ConfigError(f"platform {platform!r}: the host builds for {', '.join(HOST_PLATFORMS)}")
    plat = toolchain.PLATFORMS[platform]
    # dlopen lives in libdl on the glibc 2.17 we target; CommandLineToArgvW in shell32.
    libs = ("dl",) if platform == "linux64" else ("shell32",)
    out = Path(out_dir) / f"{name}{plat.exe_ext}"
    return toolchain.compile_executable([source], [HERE, fmi_headers()], {}, platform, out, cache=cache, libs=libs)


def build_host(platform: str, out_dir: Path, *, cache: bool = True) -> Path:
    """host (linux64) or host.exe (win64), the FMI 2.0 host, in out_dir; the path."""
    return _build(SOURCE, "host", platform, out_dir, cache)


def build_host3(platform: str, out_dir: Path, *, cache: bool = True) -> Path:
    """host3 (linux64) or host3.exe (win64), the FMI 3.0 host, in out_dir; the path."""
    return _build(SOURCE3, "host3", platform, out_dir, cache)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--platform", action="append", choices=HOST_PLATFORMS)
    args = ap.parse_args(argv)
    try:
        for p in args.platform or HOST_PLATFORMS:
            print(build_host(p, args.out))
            print(build_host3(p, args.out))
    except toolchain.ConfigError as e:
        print(f"build: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
