"""Native references for the benchmark: the C host's cost per communication step of an FMU, and
one compiled RK4 step of the point-mass rocket (bench/native/rk4_ref.c).

    sys.path.insert(0, 'bench/native'); from run import measure, rk4_step_seconds, null_fmu_floor

    python bench/native/run.py      # builds NullFMU and the host, prints both figures
"""

from __future__ import annotations

import re
import subprocess
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]

from rocketfmu.fmu.native import toolchain  # noqa: E402


def _seconds(text: str, key: str) -> float:
    m = re.search(rf"^{key}=([0-9.eE+-]+)\s*$", text, re.M)
    if not m:
        raise RuntimeError(f"no {key}= line in the output:\n{text[-2000:]}")
    return float(m.group(1))


def measure(host_exe: Path, fmu_dir: Path, model_identifier: str, guid: str, *, stop_s: float = 10.0,
            step_s: float = 0.01, outputs=tuple(range(8)), repeat: int = 5, extra=(), timeout: float = 600) -> float:
    """Seconds per communication step (doStep + one get of the Real/Float64 `outputs`) of the fastest
    of `repeat` simulations of an unzipped FMU in a C host: tests/fmu/native_host/host.c (FMI 2.0) or
    host3.c (FMI 3.0, the same command line; the token in place of the guid)."""
    cmd = [str(host_exe), str(fmu_dir), model_identifier, guid, "--stop", repr(stop_s), "--step", repr(step_s),
           "--every", "0", "--repeat", str(max(2, repeat)), "--quiet", *extra]
    if outputs:
        cmd += ["--out", ",".join(str(v) for v in outputs)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if r.returncode != 0:
        raise RuntimeError(f"host exited {r.returncode}: {r.stderr[-2000:]}")
    return _seconds(r.stderr, "seconds_per_step")


def rk4_step_seconds(steps_per_run: int = 200_000, work: Path | None = None) -> float:
    """Median seconds of one compiled RK4 step of the 5-state point-mass model (rk4_ref.c, linux64)."""
    work = Path(work or tempfile.mkdtemp(prefix="rocketfmu-rk4-"))
    exe = toolchain.compile_executable([HERE / "rk4_ref.c"], [], {}, "linux64", work / "rk4_ref")
    r = subprocess.run([str(exe), str(steps_per_run)], capture_output=True, text=True, timeout=300, check=True)
    return _seconds(r.stdout, "rk4_step_seconds")


def null_fmu_floor(work: Path | None = None, **kw) -> float:
    """The host's floor: seconds per communication step of NullFMU (linux64)."""
    import importlib.util

    def load(name, path):
        spec = importlib.util.spec_from_file_location(name, path)
        mod = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(mod)
        return mod

    host_build = load("rocketfmu_native_host_build", ROOT / "tests" / "fmu" / "native_host" / "build.py")
    null_fmu = load("rocketfmu_bench_null_fmu", HERE / "null_fmu.py")

    work = Path(work or tempfile.mkdtemp(prefix="rocketfmu-null-"))
    tree = null_fmu.build_tree(work / "NullFMU", ("linux64",))
    host = host_build.build_host("linux64", work / "host")
    return measure(host, tree, null_fmu.MODEL_IDENTIFIER, null_fmu.GUID, **kw)


def main() -> int:
    floor = null_fmu_floor()
    rk4 = rk4_step_seconds()
    print(f"null_fmu_seconds_per_step={floor:.4e}")
    print(f"rk4_step_seconds={rk4:.4e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
