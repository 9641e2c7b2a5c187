"""The native FMUs in hosts that are not fmpy, without Python: the C host (tests/fmu/native_host) on
Linux and on Windows under wine, fault injection under valgrind, AddressSanitizer + UBSan and wine,
fmpy's validate command, fmu-manipulation-toolbox's fmutool, ecos and libcosim in a clean
environment (env -i: no PYTHONPATH, no LD_PRELOAD), and the darwin64 binary's exports.

Reference values: rocketfmu.fmu.slaves.RocketModel stepped at the same communication points
(test_native_rocket.library_flight), and for the coupled flights rocketfmu.fmu.master.run_coupled
through fmpy with the importer's coupling scheme (libcosim and ecos step both FMUs on each other's
outputs of the last step: run_coupled's "jacobi").
"""

from __future__ import annotations

import csv
import json
import os
import shutil
import stat
import subprocess
import sys
from pathlib import Path

import pytest

from native_host.fixtures import host_exe, run_host, wine_binary, wine_env
from native_host.native_fixtures import (NDRT_ERA5, NDRT_TOML, identity, libasan, native_fmus,  # noqa: F401
                                         native_ndrt_fmus, sanitized_tree, unzipped)
from rocketfmu import load_preset
from rocketfmu.fmu.master import recovery_from_config, run_coupled
from rocketfmu.fmu.native import description as D
from rocketfmu.fmu.native import toolchain
from rocketfmu.fmu.slaves import RocketParameters
from test_native_rocket import close, library_flight  # same tests/fmu folder

# Every function an FMI 2.0 co-simulation FMU exports (FMI 2.0.4 standard, sections 2.1 and 4.2).
FMI2_CS = {
    "fmi2GetTypesPlatform", "fmi2GetVersion", "fmi2SetDebugLogging", "fmi2Instantiate", "fmi2FreeInstance",
    "fmi2SetupExperiment", "fmi2EnterInitializationMode", "fmi2ExitInitializationMode", "fmi2Terminate",
    "fmi2Reset", "fmi2GetReal", "fmi2GetInteger", "fmi2GetBoolean", "fmi2GetString", "fmi2SetReal",
    "fmi2SetInteger", "fmi2SetBoolean", "fmi2SetString", "fmi2GetFMUstate", "fmi2SetFMUstate",
    "fmi2FreeFMUstate", "fmi2SerializedFMUstateSize", "fmi2SerializeFMUstate", "fmi2DeSerializeFMUstate",
    "fmi2GetDirectionalDerivative", "fmi2SetRealInputDerivatives", "fmi2GetRealOutputDerivatives",
    "fmi2DoStep", "fmi2CancelStep", "fmi2GetStatus", "fmi2GetRealStatus", "fmi2GetIntegerStatus",
    "fmi2GetBooleanStatus", "fmi2GetStringStatus",
}
VENV_BIN = Path(sys.executable).parent
SUMMARY = ("apogee", "apogee_time", "landing_time")


def clean_env(home: Path) -> dict:
    """What `env -i PATH=/usr/bin:/bin HOME=...` leaves: no PYTHONPATH, LD_PRELOAD, LD_LIBRARY_PATH."""
    return {"PATH": "/usr/bin:/bin", "HOME": str(home)}


def vr_ranges(kind: str) -> str:
    """The host's --vr-range of an FMU kind: each type's value references as LO-HI runs."""
    by: dict[str, list[int]] = {}
    for v in D.variables(kind):
        by.setdefault(v.type, []).append(v.vr)
    name = {"r": "real", "i": "int", "b": "bool", "s": "string"}
    out = []
    for t, vrs in by.items():
        run = [vrs[0]]
        for x in vrs[1:] + [None]:
            if x is not None and x == run[-1] + 1:
                run.append(x)
                continue
            out.append(f"{name[t]}:{run[0]}-{run[-1]}")
            if x is not None:
                run = [x]
    return ",".join(out)


# ---------------------------------------------------------------------------------------------
# the C host: Linux, and Windows under wine

def host_flight(platform: str, fmu: Path, stop: float, strings=()) -> dict:
    ident, guid, vr = identity(fmu)
    args = ["--stop", str(stop), "--step", "0.05", "--every", "0", "--out", ",".join(str(vr[n]) for n in SUMMARY)]
    for s in strings:
        args += ["--string", s]
    r = run_host(platform, unzipped(fmu), ident, guid, *args)
    assert r.returncode == 0, r.stderr[-2000:]
    last = r.stdout.strip().splitlines()[-1].split(",")
    assert float(last[0]) == pytest.approx(stop)
    return {n: float(x) for n, x in zip(SUMMARY, last[1:])}


def assert_same(got: dict, want: dict, what: str):
    bad = {k: (got[k], want[k]) for k in SUMMARY if not close(got[k], want[k])}
    assert not bad, (what, bad)


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_c_host_flies_the_ndrt_preset_as_the_library(native_fmus, platform, record_property):
    if platform == "win64":
        wine_env()  # skips without wine
        record_property("wine", wine_binary())
        print(f"wine: {wine_binary()}")
    got = host_flight(platform, native_fmus[0], 60.0, ["0=ndrt-2020"])
    assert_same(got, library_flight(RocketParameters(preset="ndrt-2020")), platform)
    assert got["landing_time"] > got["apogee_time"] > 0


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_c_host_flies_the_era5_ndrt_fmu_as_the_library(native_ndrt_fmus, platform):
    if platform == "win64":
        wine_env()
    got = host_flight(platform, native_ndrt_fmus[0], 60.0)
    want = library_flight(RocketParameters(rocket_file=str(NDRT_TOML), atmosphere_file=str(NDRT_ERA5)))
    assert_same(got, want, platform)


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_c_host_flies_an_attitude_flight_with_the_library_axis(native_fmus, platform):
    """bella-lui-2020 (attitude: the axis a state that weathercocks) in a 3 m/s wind towards the
    east, every 10th step's angle of attack, pitch, yaw (deg) and altitude from the C host, on
    Linux and (the win64 binary) under wine, against RocketModel at the same points: 1e-9
    (test_native_rocket's bound; yaw on the circle)."""
    if platform == "win64":
        wine_env()
    ident, guid, vr = identity(native_fmus[0])
    names = ("angle_of_attack", "pitch", "yaw", "altitude")
    r = run_host(platform, unzipped(native_fmus[0]), ident, guid, "--stop", "20", "--step", "0.05", "--every", "10",
                 "--string", f"{vr['preset']}=bella-lui-2020", "--real", f"{vr['wind_east']}=3.0",
                 "--out", ",".join(str(vr[n]) for n in names))
    assert r.returncode == 0, r.stderr[-2000:]
    rows = [[float(x) for x in ln.split(",")] for ln in r.stdout.strip().splitlines() if ln[:1].isdigit()]
    from rocketfmu.fmu.slaves import RocketModel

    m = RocketModel(RocketParameters(preset="bella-lui-2020"))
    checked, top = 0, 0.0
    for t, *got in rows:
        if t <= 0.0:
            continue
        m.do_step(t, 0.0, 0.0, 3.0, 0.0)
        o = m.outputs()
        for name, g in zip(names, got):
            w = getattr(o, name)
            gap = abs((g - w + 180.0) % 360.0 - 180.0) if name == "yaw" else abs(g - w)
            assert gap <= 1e-9 * max(1.0, abs(w)), (platform, name, t, g, w)
        checked += 1
        top = max(top, o.angle_of_attack)
    assert checked >= 30 and top > 1.0, (checked, top)  # the axis met the wind at an angle


# ---------------------------------------------------------------------------------------------
# fault injection

FUZZ_SEED = "1"
FUZZ_CASES = "100"


def fuzz_args(kind: str) -> tuple[str, ...]:
    return ("--fuzz", FUZZ_SEED, "--fuzz-cases", FUZZ_CASES, "--vr-range", vr_ranges(kind), "--quiet")


def fuzz_stats(r) -> dict:
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("fuzz: ")]
    assert line, r.stderr[-3000:]
    return {k: int(v) for k, v in (kv.split("=") for kv in line[-1].split()[1:])}


def check_fuzz(r, what: str) -> dict:
    assert r.returncode == 0, (what, r.returncode, r.stderr[-4000:])
    stats = fuzz_stats(r)
    assert stats["cases"] == int(FUZZ_CASES) and stats["invalid"] == 0, stats
    assert stats["ok"] > 100 and stats["error"] > 100, stats  # good calls and refused ones both made
    assert stats["fatal"] == 0, stats
    rows = {ln.split(",")[0]: [int(x) for x in ln.split(",")[1:]] for ln in r.stdout.splitlines()[1:]}
    assert rows["fmi2DoStep"][0] > 0 and rows["fmi2DoStep"][3] > 0, rows["fmi2DoStep"]  # OK and Error
    for fn in ("fmi2DeSerializeFMUstate", "fmi2SetString", "fmi2Reset", "fmi2GetFMUstate"):
        assert sum(rows[fn]) > 0, fn
    return stats


@pytest.mark.parametrize("which", [0, 1], ids=["rocket", "recovery"])
def test_fuzz_under_valgrind(native_fmus, which):
    fmu, kind = native_fmus[which], ("rocket", "recovery")[which]
    ident, guid, _ = identity(fmu)
    r = run_host("linux64", unzipped(fmu), ident, guid, *fuzz_args(kind), valgrind=True, timeout=900)
    assert r.returncode != 99, f"valgrind found a memory error or a definite leak:\n{r.stderr[-4000:]}"
    check_fuzz(r, f"{kind} under valgrind")


@pytest.mark.parametrize("which", [0, 1], ids=["rocket", "recovery"])
def test_fuzz_under_address_and_ub_sanitizers(native_fmus, which, tmp_path):
    fmu, kind = native_fmus[which], ("rocket", "recovery")[which]
    ident, guid, _ = identity(fmu)
    tree = sanitized_tree(fmu, kind, tmp_path)
    env = dict(os.environ)
    env["LD_PRELOAD"] = libasan()  # the host is not instrumented: the runtime must come first
    env["ASAN_OPTIONS"] = "detect_leaks=1:exitcode=98:abort_on_error=0"
    env["UBSAN_OPTIONS"] = "print_stacktrace=1:halt_on_error=1:exitcode=97"
    r = subprocess.run([str(host_exe("linux64")), str(tree), ident, guid, *fuzz_args(kind)], capture_output=True,
                       text=True, timeout=900, env=env)
    assert "ERROR: AddressSanitizer" not in r.stderr and "runtime error:" not in r.stderr, r.stderr[-4000:]
    assert r.returncode not in (97, 98), r.stderr[-4000:]
    check_fuzz(r, f"{kind} with ASan/UBSan")


@pytest.mark.parametrize("which", [0, 1], ids=["rocket", "recovery"])
def test_fuzz_under_wine(native_fmus, which):
    """No sanitizer for the Windows binary: the check is that the process neither crashes nor
    answers a value that is no fmi2Status, and counts the same statuses as on Linux."""
    wine_env()
    fmu, kind = native_fmus[which], ("rocket", "recovery")[which]
    ident, guid, _ = identity(fmu)
    win = run_host("win64", unzipped(fmu), ident, guid, *fuzz_args(kind), timeout=900)
    check_fuzz(win, f"{kind} under wine")
    lin = run_host("linux64", unzipped(fmu), ident, guid, *fuzz_args(kind))
    assert lin.returncode == 0, lin.stderr[-2000:]
    assert win.stdout == lin.stdout  # the same calls, the same statuses


# ---------------------------------------------------------------------------------------------
# other tools, in a clean environment

@pytest.mark.parametrize("which", [0, 1], ids=["rocket", "recovery"])
def test_fmpy_validate_command(native_fmus, which, tmp_path):
    r = subprocess.run([str(VENV_BIN / "fmpy"), "validate", str(native_fmus[which])], capture_output=True, text=True,
                       timeout=300, env=clean_env(tmp_path))
    assert r.returncode == 0 and "No problems found" in r.stdout, r.stdout + r.stderr


@pytest.mark.parametrize("which", [0, 1], ids=["rocket", "recovery"])
def test_fmutool_check(native_fmus, which, tmp_path):
    exe = VENV_BIN / "fmutool"
    if not exe.exists():
        pytest.skip("fmu-manipulation-toolbox is not installed")
    r = subprocess.run([str(exe), "-input", str(native_fmus[which]), "-check"], capture_output=True, text=True,
                       timeout=300, env=clean_env(tmp_path), cwd=tmp_path)
    out = r.stdout + r.stderr
    assert r.returncode == 0, out
    assert "compliant with FMI-2.0" in out and "No semantic error" in out, out


@pytest.fixture
def ecos_exe(tmp_path):
    ecospy = pytest.importorskip("ecospy")
    src = Path(ecospy.__file__).parent / "binaries" / "ecos"
    exe = tmp_path / "ecos"
    shutil.copy(src, exe)  # the wheel ships it without the execute bit
    exe.chmod(exe.stat().st_mode | stat.S_IXUSR)
    return exe


def test_ecos_command_flies_the_default_preset(native_fmus, ecos_exe, tmp_path):
    """ecos's own simulate command (C++, no Python in the process) on RocketFMU.fmu at its start
    values (enterprise, pp, rk4, dt 0.01 s).  Its CSV carries 6 decimals: 1e-6 absolute."""
    r = subprocess.run([str(ecos_exe), "simulate", "--path", str(native_fmus[0]), "--stopTime", "70", "--stepSize",
                        "0.05", "-l", "warn"], cwd=tmp_path, env=clean_env(tmp_path), capture_output=True, text=True,
                       timeout=300)
    assert r.returncode == 0, r.stderr[-2000:]
    rows = list(csv.reader((tmp_path / "RocketFMU.csv").open()))
    head = [c.strip() for c in rows[0]]
    last = {h: float(c) for h, c in zip(head, rows[-1]) if "[STR]" not in h and "[BOOL]" not in h}
    want = library_flight(RocketParameters())
    for name in SUMMARY:
        assert abs(last[f"instance::{name}[REAL]"] - want[name]) <= 1e-6, (name, last[f"instance::{name}[REAL]"],
                                                                           want[name])


IMPORTER = """
import json, sys
from rocketfmu import load_preset
from rocketfmu.fmu import importers
from rocketfmu.fmu.master import recovery_from_config
rec = recovery_from_config(load_preset("ndrt-2020"))
fn = {"libcosim": importers.run_libcosim, "ecos": importers.run_ecos}[sys.argv[1]]
print(json.dumps(fn(sys.argv[2], sys.argv[3], {"preset": "ndrt-2020"}, rec, 0.01).as_dict()))
"""


@pytest.fixture(scope="module")
def jacobi_summary(native_fmus):
    rec = recovery_from_config(load_preset("ndrt-2020"))
    return run_coupled(native_fmus[0], native_fmus[1], {"preset": "ndrt-2020"}, rec, step_s=0.01,
                       scheme="jacobi").summary


@pytest.mark.parametrize("importer", ["libcosim", "ecos"])
def test_importer_in_a_clean_environment_gets_the_fmpy_numbers(native_fmus, jacobi_summary, importer, tmp_path):
    """libcosimpy / ecospy drive their C++ libraries from a Python started with env -i; the numbers
    come back as doubles (no CSV), so 1e-9 relative holds: the importers add their step sizes up,
    which moves the event times by about 1e-11 s."""
    pytest.importorskip({"libcosim": "libcosimpy", "ecos": "ecospy"}[importer])
    r = subprocess.run([sys.executable, "-c", IMPORTER, importer, str(native_fmus[0]), str(native_fmus[1])],
                       capture_output=True, text=True, timeout=600, env=clean_env(tmp_path), cwd=tmp_path)
    assert r.returncode == 0, r.stderr[-3000:]
    got = json.loads(r.stdout.strip().splitlines()[-1])
    ref = jacobi_summary
    for name in ("apogee_m", "apogee_time_s", "drogue_time_s", "main_time_s", "landing_time_s", "landing_speed_m_s"):
        assert close(got[name], getattr(ref, name)), (name, got[name], getattr(ref, name))
    assert abs(got["landing_distance_m"] - ref.landing_distance_m) <= 1e-9


# ---------------------------------------------------------------------------------------------
# darwin64: read from the binary (it cannot run here)

@pytest.mark.parametrize("which", [0, 1], ids=["rocket", "recovery"])
def test_darwin64_exports_the_fmi2_cs_api_and_needs_only_libsystem(native_fmus, which):
    d = unzipped(native_fmus[which])
    ident = identity(native_fmus[which])[0]
    lib = d / "binaries" / "darwin64" / f"{ident}.dylib"
    if not lib.exists():
        pytest.skip("no darwin64 binary (no zig)")
    syms = toolchain.exported_symbols(lib, "darwin64")
    assert FMI2_CS <= syms, sorted(FMI2_CS - syms)
    by_arch = toolchain.exported_symbols_by_arch(lib)
    assert set(by_arch) == {"x86_64", "arm64"}
    for arch, s in by_arch.items():
        assert FMI2_CS <= s, (arch, sorted(FMI2_CS - s))
        assert not {x for x in s if x.startswith(("rk_", "model_", "res_"))}, arch  # only the FMI API is visible
    assert toolchain.dependencies(lib, "darwin64") == ["/usr/lib/libSystem.B.dylib"]


@pytest.mark.parametrize("platform", ["linux64", "win64"])
def test_linux64_and_win64_export_the_api(native_fmus, platform):
    for fmu in native_fmus:
        ident = identity(fmu)[0]
        lib = unzipped(fmu) / "binaries" / platform / f"{ident}{toolchain.PLATFORMS[platform].shared_ext}"
        if not lib.exists():
            pytest.skip(f"no {platform} binary")
        assert FMI2_CS <= toolchain.exported_symbols(lib, platform)
        deps = {x.lower() for x in toolchain.dependencies(lib, platform)}
        if platform == "linux64":
            assert deps <= {"libc.so.6", "libm.so.6"}, deps


def test_the_sanitizer_run_finds_a_planted_bug(tmp_path):
    """The ASan set-up above is not blind: NullFMU (bench/native) built with its planted bug (no
    serialized-size check) under the same flags and run the same way is reported."""
    sys.path.insert(0, str(Path(__file__).resolve().parents[2] / "bench" / "native"))
    import null_fmu

    gcc = shutil.which("gcc")
    if not gcc:
        pytest.skip("no gcc")
    root = tmp_path / "buggy"
    null_fmu.build_tree(root, ())
    lib = root / "binaries" / "linux64" / f"{null_fmu.MODEL_IDENTIFIER}.so"
    lib.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run([gcc, "-std=c99", "-g", "-O1", "-fsanitize=address,undefined", "-fPIC", "-shared",
                    f"-I{null_fmu.fmi_headers()}", f'-DNULL_GUID="{null_fmu.GUID}"', "-DNULL_INJECT_BUG=1",
                    str(null_fmu.SOURCE), "-o", str(lib), "-lm"], check=True)
    env = dict(os.environ, LD_PRELOAD=libasan(), ASAN_OPTIONS="detect_leaks=1:exitcode=98")
    r = subprocess.run([str(host_exe("linux64")), str(root), null_fmu.MODEL_IDENTIFIER, null_fmu.GUID, "--fuzz", "1",
                        "--fuzz-cases", "100", "--vr-range", "real:0-8,int:0,bool:0,string:0", "--quiet"],
                       capture_output=True, text=True, timeout=300, env=env)
    assert r.returncode == 98 and "ERROR: AddressSanitizer" in r.stderr, (r.returncode, r.stderr[-2000:])
