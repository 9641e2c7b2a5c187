"""Peak memory of `rocketfmu montecarlo` against the number of flights (issue 27).

Each size runs in its own process (2 workers, the cheap preset intro, two dispersed inputs:
16 bytes a flight of draws); printed: the driver's peak RSS (VmHWM on Linux, else ru_maxrss) and
wall time.  The
workers' memory does not depend on the study's size (a chunk of at most 250 cases at a time).

    .venv/bin/python bench/study_memory.py 10000 1000000     # 10^6 flights: some minutes on 2 cores
"""

from __future__ import annotations

import json
import subprocess
import sys
import tempfile
import textwrap
from pathlib import Path

_CHILD = textwrap.dedent("""
    import json, resource, sys, time
    from rocketfmu.cli import main
    if __name__ == "__main__":
        n, out = sys.argv[1], sys.argv[2]
        t0 = time.perf_counter()
        code = main(["montecarlo", "--preset", "intro", "-n", n, "--seed", "1", "--workers", "2",
                     "--disperse", "cd_scale=normal:1,0.05", "--disperse", "wind_speed=uniform:0,8",
                     "-o", out, "--json"])
        # VmHWM: this process image's peak RSS.  ru_maxrss survives exec on Linux, so a child of a
        # big parent (bench/run.py after its other suites) would report the parent's size.
        peak = None
        try:
            with open("/proc/self/status") as f:
                peak = next(int(ln.split()[1]) / 1024 for ln in f if ln.startswith("VmHWM:"))
        except (OSError, StopIteration):
            peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(json.dumps({"code": code, "wall_s": time.perf_counter() - t0, "maxrss_mb": peak}))
""")


def measure(n: int, folder: Path | None = None) -> dict:
    """{'flights', 'maxrss_mb' (the driver's peak RSS, MB), 'wall_s'} of one montecarlo run."""
    folder = Path(folder or tempfile.mkdtemp(prefix="study-memory-"))
    script = folder / "child.py"
    script.write_text(_CHILD)
    r = subprocess.run([sys.executable, str(script), str(n), str(folder / f"mc{n}.parquet")], capture_output=True,
                       text=True, env={**__import__("os").environ, "MPLBACKEND": "Agg"})
    if r.returncode != 0:
        raise RuntimeError(r.stderr[-2000:])
    res = json.loads(r.stdout.strip().splitlines()[-1])
    if res["code"] != 0:
        raise RuntimeError(f"montecarlo of {n} flights exited {res['code']}: {r.stderr[-2000:]}")
    return {"flights": n, "maxrss_mb": res["maxrss_mb"], "wall_s": res["wall_s"]}


if __name__ == "__main__":
    for n in [int(a) for a in sys.argv[1:]] or [10000]:
        print(json.dumps(measure(n)), flush=True)
