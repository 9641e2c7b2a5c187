"""The native Rerun viewer renders a comparison headless (Xvfb + Mesa's software Vulkan)."""

import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from rocketfmu.compare import compare_tracks, load_side
from rocketfmu.rerun_view import write_rrd

RERUN = shutil.which("rerun", path=os.path.dirname(sys.executable)) or "rerun"


@pytest.mark.slow
def test_viewer_screenshot_is_a_real_picture(flightlogs, tmp_path):
    from matplotlib.image import imread

    pred = load_side("ndrt-2020", "predicted")
    rec = load_side(str(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv"), "recorded")
    rrd = write_rrd([pred, rec], [(pred.label, compare_tracks(pred, rec))], tmp_path / "c.rrd")
    shot = tmp_path / "shot.png"
    # A fresh data dir: the viewer persists its window geometry (app.ron) and a previous
    # headless run can leave a tiny one there.
    # RUST_LOG=error: the viewer shows warning- and info-level log lines as notifications that
    # cover the plots (Docker, software rasterizer, renderer choice); viz/screenshot.py does the same.
    env = dict(os.environ, XDG_DATA_HOME=str(tmp_path / "data"), XDG_CONFIG_HOME=str(tmp_path / "config"),
               RUST_LOG="error")
    r = subprocess.run(["xvfb-run", "-a", "-s", "-screen 0 1600x1000x24", RERUN, str(rrd), "--screenshot-to",
                        str(shot), "--renderer", "vulkan"], capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 0, r.stderr[-2000:]
    img = imread(shot)
    assert img.shape[0] >= 400 and img.shape[1] >= 400
    rgb = img[..., :3].reshape(-1, 3)
    assert rgb.std() > 0.05  # not a blank frame
    colors = np.unique((rgb * 255).astype(np.uint8), axis=0)
    assert len(colors) > 200  # plots, text and lines, not a flat fill
    # both series drawn: the blue (predicted) and orange (recorded) line colours are present
    blue = np.all(np.abs(rgb * 255 - [31, 119, 180]) < 40, axis=1).sum()
    orange = np.all(np.abs(rgb * 255 - [255, 127, 14]) < 40, axis=1).sum()
    assert blue > 200 and orange > 200
    # No notification toasts: they are drawn as light-grey text on a raised dark panel at the top
    # right; with RUST_LOG=error the right column's top band is the trajectory view only. The
    # toasts' panel colour (#1e1e1e..#262626 with text) covered ~45 % of that band before.
    h, w = img.shape[:2]
    band = (img[int(0.08 * h):int(0.6 * h), int(0.62 * w):, :3] * 255).reshape(-1, 3)
    toast = np.all(np.abs(band - [34, 34, 34]) < 6, axis=1).mean()
    assert toast < 0.2, f"{toast:.0%} of the top-right band looks like notification panels"
