"""A local two-node Ray cluster (two `ray start` processes on this machine, one CPU each) flies
`rocketfmu montecarlo --engine ray --address HEAD` into the same table as one node's local
engine (issue 27).  The cluster's processes are ours: each `ray start --block` leads its own
process group, stopped by that group's id at the end (not `ray stop`, which stops every Ray on
the machine, other sessions' too)."""

import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

from rocketfmu.analysis.studies import read_rows

ray = pytest.importorskip("ray", reason="the 'ray' extra is not installed (pip install -e '.[ray]')")
RAY = shutil.which("ray", path=str(Path(sys.executable).parent)) or shutil.which("ray")

pytestmark = [pytest.mark.slow,
              pytest.mark.skipif(RAY is None, reason="the ray command (next to this Python) is missing")]

DISPERSE = ["--disperse", "cd_scale=normal:1,0.05", "--disperse", "wind_speed=normal:6,1.5",
            "--disperse", "wind_direction=normal:270,15"]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _start_node(args, log: Path) -> subprocess.Popen:
    # every port of its own, so that two nodes (and other sessions' Rays) share the machine
    ports = []
    for opt in ("--node-manager-port", "--object-manager-port", "--dashboard-agent-listen-port",
                "--dashboard-agent-grpc-port", "--metrics-export-port", "--runtime-env-agent-port"):
        ports += [opt, str(_free_port())]
    return subprocess.Popen([RAY, "start", "--block", "--num-cpus=1", "--disable-usage-stats",
                             f"--object-store-memory={100 * 2**20}", *ports, *args],
                            stdout=open(log, "w"), stderr=subprocess.STDOUT, start_new_session=True)


def _wait_started(p: subprocess.Popen, log: Path, deadline: float) -> None:
    while "Ray runtime started" not in log.read_text():
        assert p.poll() is None, f"ray start exited {p.returncode}:\n{log.read_text()[-3000:]}"
        assert time.monotonic() < deadline, f"ray start did not come up:\n{log.read_text()[-3000:]}"
        time.sleep(0.2)


def _stop(procs) -> None:
    for p in procs:  # all at once: a node that outlives its head waits for it
        try:
            os.killpg(p.pid, signal.SIGTERM)
        except ProcessLookupError:
            pass
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            os.killpg(p.pid, signal.SIGKILL)
            p.wait()
    for p in procs:  # the group's raylet, GCS and workers too
        deadline = time.monotonic() + 10
        while time.monotonic() < deadline:
            try:
                os.killpg(p.pid, signal.SIGKILL)
            except ProcessLookupError:
                break
            time.sleep(0.1)


@pytest.fixture
def two_nodes(tmp_path):
    """The head and a second node on this machine, one CPU each; yields the head's address."""
    temp = Path("/tmp") / f"rfmu-ray-{os.getpid()}"  # short: Ray's socket paths are limited to 107 bytes
    port = _free_port()
    procs = []
    try:
        head_log = tmp_path / "head.log"
        procs.append(_start_node(["--head", f"--port={port}", "--include-dashboard=false", f"--temp-dir={temp}"],
                                 head_log))
        deadline = time.monotonic() + 60
        _wait_started(procs[0], head_log, deadline)
        address = f"{ray.util.get_node_ip_address()}:{port}"
        node_log = tmp_path / "node.log"
        procs.append(_start_node([f"--address={address}"], node_log))
        _wait_started(procs[1], node_log, deadline)
        yield address
    finally:
        _stop(procs)
        shutil.rmtree(temp, ignore_errors=True)


#: Waits for both nodes, then shows where two one-second tasks ran (one CPU a node: one each).
_PROBE = textwrap.dedent("""
    import json, sys, time
    import ray
    ray.init(address=sys.argv[1], log_to_driver=False)
    deadline = time.monotonic() + 30
    while sum(n["Alive"] for n in ray.nodes()) < 2 and time.monotonic() < deadline:
        time.sleep(0.2)
    @ray.remote(num_cpus=1)
    def where():
        time.sleep(1.0)
        return ray.get_runtime_context().get_node_id()
    print(json.dumps({"nodes": sum(n["Alive"] for n in ray.nodes()), "cpus": ray.cluster_resources().get("CPU"),
                      "ran_on": sorted(set(ray.get([where.remote(), where.remote()])))}))
""")


def test_two_node_cluster_gives_the_same_table(two_nodes, tmp_path):
    env = {**os.environ, "MPLBACKEND": "Agg"}
    probe = tmp_path / "probe.py"
    probe.write_text(_PROBE)
    r = subprocess.run([sys.executable, str(probe), two_nodes], capture_output=True, text=True, timeout=120, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    seen = json.loads(r.stdout.strip().splitlines()[-1])
    assert seen["nodes"] == 2 and seen["cpus"] == 2.0 and len(seen["ran_on"]) == 2, seen

    args = ["montecarlo", "--preset", "ndrt-2020", "-n", "200", "--seed", "11", *DISPERSE, "--json"]
    on_ray = tmp_path / "ray.parquet"
    r = subprocess.run([sys.executable, "-m", "rocketfmu.cli", *args, "--engine", "ray", "--address", two_nodes,
                        "-o", str(on_ray)], capture_output=True, text=True, timeout=240, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    assert json.loads(r.stdout)["flights"] == 200
    local = tmp_path / "local.parquet"
    r = subprocess.run([sys.executable, "-m", "rocketfmu.cli", *args, "--workers", "1", "-o", str(local)],
                       capture_output=True, text=True, timeout=240, env=env)
    assert r.returncode == 0, r.stderr[-3000:]
    a, b = read_rows(on_ray), read_rows(local)
    assert len(a) == 200 and all(row["error"] is None for row in a)
    assert a == b  # every input and output of every flight, bit for bit
    import pyarrow.parquet as pq
    assert pq.read_table(on_ray).equals(pq.read_table(local))  # the same table, in the same (case) order
