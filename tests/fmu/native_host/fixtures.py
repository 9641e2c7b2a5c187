"""Reusable helpers for tests of native FMUs: the C host built for a platform, running it (under
wine for win64), a throwaway wine prefix.

    from native_host.fixtures import host_exe, run_host, wine_env, wine_command   # from a test in tests/fmu

Builds go through rocketfmu.fmu.native.toolchain's cache, so a second session costs nothing.
Each helper calls pytest.skip with the reason when its tool (zig or a C compiler, wine) is missing.
"""

from __future__ import annotations

import functools
import os
import shutil
import subprocess
import tempfile
from pathlib import Path

import pytest

from rocketfmu.core.errors import ConfigError

HERE = Path(__file__).resolve().parent


def _load_build():
    """tests/fmu/native_host/build.py under a unique module name ("build" alone is common)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("rocketfmu_native_host_build", HERE / "build.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


_build = _load_build()

_BUILD_DIR = Path(tempfile.gettempdir()) / f"rocketfmu-native-host-{os.getuid() if hasattr(os, 'getuid') else 0}"


@functools.lru_cache(maxsize=None)
def host_exe(platform: str = "linux64") -> Path:
    """The C host (host.c) built for platform (linux64, win64); skips when no compiler can."""
    try:
        return _build.build_host(platform, _BUILD_DIR / platform)
    except ConfigError as e:
        pytest.skip(f"cannot build the C host for {platform}: {e}")


def wine_binary() -> str | None:
    """wine's launcher: `wine` (Debian's wrapper), else wine64 on PATH or in /usr/lib/wine."""
    for name in ("wine", "wine64"):
        found = shutil.which(name)
        if found:
            return found
    cand = Path("/usr/lib/wine/wine64")
    return str(cand) if cand.is_file() else None


@functools.lru_cache(maxsize=None)
def wine_env() -> dict:
    """Environment for wine runs: a throwaway WINEPREFIX (one per session), WINEDEBUG=-all.

    The first start in a new prefix creates it (about 10-15 s); later runs take a fraction of a second.
    Skips when wine is not installed.
    """
    if not wine_binary():
        pytest.skip("wine is not installed (Debian: apt-get install wine64)")
    env = dict(os.environ)
    env["WINEPREFIX"] = tempfile.mkdtemp(prefix="rocketfmu-wine-")
    env["WINEDEBUG"] = "-all"
    env["WINEDLLOVERRIDES"] = "mscoree,mshtml="  # no Mono/Gecko install dialogs in a fresh prefix
    env.pop("DISPLAY", None)
    return env


def wine_command(exe: Path) -> list[str]:
    return [wine_binary(), str(exe)]


def run_host(platform: str, fmu_dir: Path, model_identifier: str, guid: str, *args: str,
             timeout: float = 300, valgrind: bool = False) -> subprocess.CompletedProcess:
    """Run the host for platform on an unzipped FMU; the completed process (text, stdout/stderr captured).

    win64 runs under wine; valgrind=True (linux64) runs under valgrind with --error-exitcode=99
    and a full leak check, so a memory error or a leak of the FMU's is exit code 99.
    """
    exe = host_exe(platform)
    cmd = [str(exe)]
    env = None
    if platform == "win64":
        env = wine_env()
        cmd = wine_command(exe)
    elif valgrind:
        vg = shutil.which("valgrind")
        if not vg:
            pytest.skip("valgrind is not installed")
        cmd = [vg, "-q", "--error-exitcode=99", "--leak-check=full", "--errors-for-leak-kinds=definite"] + cmd
    cmd += [str(fmu_dir), model_identifier, guid, *args]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, env=env)
    # wine writes CRLF line ends for the Windows program's output
    r.stdout = r.stdout.replace("\r\n", "\n")
    r.stderr = r.stderr.replace("\r\n", "\n")
    return r


def csv_rows(stdout: str) -> tuple[list[str], list[list[float]]]:
    """The host's CSV: header and float rows."""
    lines = [ln for ln in stdout.splitlines() if ln.strip()]
    head = lines[0].split(",")
    return head, [[float(x) for x in ln.split(",")] for ln in lines[1:]]
