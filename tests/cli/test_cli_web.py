"""``rocketfmu compare --web``: serves the web viewer on 127.0.0.1, prints its URL, stops on Ctrl-C."""

import os
import signal
import socket
import subprocess
import sys
import time
import urllib.request

import pytest


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.slow
def test_web_viewer_serves_and_stops_on_ctrl_c(flightlogs):
    port = free_port()
    p = subprocess.Popen([sys.executable, "-m", "rocketfmu", "compare", "bella-lui-2020",
                          str(flightlogs / "bella_lui_2020/bella_lui_flight_data_filtered.csv"), "--web",
                          "--web-port", str(port)], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**os.environ, "PYTHONUNBUFFERED": "1"})
    try:
        deadline = time.time() + 60
        line = ""
        while time.time() < deadline:
            line = p.stdout.readline()
            if "web viewer:" in line:
                break
        assert f"http://127.0.0.1:{port}/" in line, line + (p.stderr.read() if p.poll() is not None else "")
        with urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=10) as resp:
            assert resp.status == 200 and b"<html" in resp.read(4096).lower()
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=90) == 0  # the viewer flushes and stops its server threads first
    finally:
        if p.poll() is None:
            p.kill()
