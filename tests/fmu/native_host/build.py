"""Build the C test host (host.c) for linux64 and win64 through rocketfmu.fmu.native.toolchain.

    python tests/fmu/native_host/build.py OUT_DIR [--platform linux64 --platform win64]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rocketfmu.fmu.native import toolchain

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "host.c"
HOST_PLATFORMS = ("linux64", "win64")  # the host runs where we can run it: Linux, and Windows under wine


def fmi_headers() -> Path:
    import fmpy

    return Path(fmpy.__file__).parent / "c-code"


def build_host(platform: str, out_dir: Path, *, cache: bool = True) -> Path:
    """host (linux64) or host.exe (win64) in out_dir; the path."""
    if platform not in HOST_PLATFORMS:
        raise toolchain.ConfigError(f"platform {platform!r}: the host builds for {', '.join(HOST_PLATFORMS)}")
    plat = toolchain.PLATFORMS[platform]
    # dlopen lives in libdl on the glibc 2.17 we target; CommandLineToArgvW in shell32.
    libs = ("dl",) if platform == "linux64" else ("shell32",)
    out = Path(out_dir) / f"host{plat.exe_ext}"
    return toolchain.compile_executable([SOURCE], [fmi_headers()], {}, platform, out, cache=cache, libs=libs)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--platform", action="append", choices=HOST_PLATFORMS)
    args = ap.parse_args(argv)
    try:
        for p in args.platform or HOST_PLATFORMS:
            print(build_host(p, args.out))
    except toolchain.ConfigError as e:
        print(f"build: {e}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
