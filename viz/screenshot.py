"""Headless screenshot of a Rerun recording, as the README picture is made.

    python viz/screenshot.py IN.rrd OUT.png [--size 1600x1000]

Runs the native viewer under Xvfb (Debian's xvfb, mesa-vulkan-drivers) with a fresh settings
folder (the viewer remembers its window size) and RUST_LOG=error: the viewer turns every log
message of warning level and below into an on-screen notification ("running in Docker",
"software rasterizer", the renderer it picked), which would cover the plots.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path


def screenshot(rrd: Path, out: Path, size: str = "1600x1000", timeout_s: float = 300.0) -> Path:
    rerun = shutil.which("rerun", path=os.path.dirname(sys.executable)) or "rerun"
    with tempfile.TemporaryDirectory() as home:
        env = dict(os.environ, XDG_DATA_HOME=f"{home}/data", XDG_CONFIG_HOME=f"{home}/config", RUST_LOG="error")
        r = subprocess.run(["xvfb-run", "-a", "-s", f"-screen 0 {size}x24", rerun, str(rrd), "--screenshot-to",
                            str(out), "--renderer", "vulkan"], capture_output=True, text=True, timeout=timeout_s,
                           env=env)
    if r.returncode != 0:
        raise RuntimeError(f"rerun screenshot failed ({r.returncode}): {r.stderr[-2000:]}")
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rrd", type=Path)
    ap.add_argument("out", type=Path)
    ap.add_argument("--size", default="1600x1000", help="screen size WxH (default 1600x1000)")
    a = ap.parse_args(argv)
    print(screenshot(a.rrd, a.out, a.size))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
