"""The native toolchain (rocketfmu.fmu.native.toolchain), the C test host and NullFMU.

NullFMU (bench/native/null_fmu.c) is built for linux64, win64 and darwin64 with zig; its exports
are read from the binaries (the macOS ones cannot run here); the host runs it on Linux, under wine
for win64, and fuzzes it under valgrind.  Builds are cached (toolchain cache), so a second session
takes seconds.
"""

from __future__ import annotations

import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from native_host.fixtures import csv_rows, host_exe, run_host, wine_env  # tests/fmu/native_host
from rocketfmu.core.errors import ConfigError
from rocketfmu.fmu.native import toolchain

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "bench" / "native"))
import null_fmu  # noqa: E402  (bench/native/null_fmu.py)

GUID = null_fmu.GUID
ID = null_fmu.MODEL_IDENTIFIER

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
LIB = {p: f"{p}/{ID}{toolchain.PLATFORMS[p].shared_ext}" for p in toolchain.PLATFORMS}

needs_zig = pytest.mark.skipif(not toolchain.have_zig(), reason="ziglang is not installed (pip install rocketfmu[native])")


@pytest.fixture(scope="session")
def null_tree(tmp_path_factory):
    """NullFMU unzipped, with binaries for every platform, under a path with a space and non-ASCII."""
    if not toolchain.have_zig():
        pytest.skip("ziglang is not installed (pip install rocketfmu[native]): no cross-compiling")
    root = tmp_path_factory.mktemp("null") / "dir with space é"
    null_fmu.build_tree(root, tuple(toolchain.PLATFORMS))
    return root


# ---- binaries: symbols, dependencies --------------------------------------------------------


@pytest.mark.parametrize("platform", list(toolchain.PLATFORMS))
def test_null_fmu_exports_every_fmi2_cs_function(null_tree, platform):
    lib = null_tree / "binaries" / LIB[platform]
    syms = toolchain.exported_symbols(lib, platform)
    assert FMI2_CS <= syms, sorted(FMI2_CS - syms)
    # -fvisibility=hidden: the helpers stay private.
    assert not {"fail", "logf_", "allowed", "defaults", "core_valid"} & syms


def test_exported_symbols_agree_with_binutils(null_tree):
    """Our parsers against independent tools, where installed."""
    mingw_objdump = ["x86_64-w64-mingw32-objdump", "-p"]
    ran = 0
    elf = null_tree / "binaries" / LIB["linux64"]
    if shutil.which("objdump"):
        out = subprocess.run(["objdump", "-T", str(elf)], capture_output=True, text=True, check=True).stdout
        theirs = {ln.split()[-1] for ln in out.splitlines() if " .text" in ln and "fmi2" in ln}
        assert theirs == {s for s in toolchain.exported_symbols(elf, "linux64") if s.startswith("fmi2")}
        ran += 1
    pe = null_tree / "binaries" / LIB["win64"]
    if shutil.which(mingw_objdump[0]):
        out = subprocess.run([*mingw_objdump, str(pe)], capture_output=True, text=True, check=True).stdout
        theirs = {w for ln in out.splitlines() for w in ln.split() if w.startswith("fmi2")}
        assert theirs == toolchain.exported_symbols(pe, "win64")
        ran += 1
    macho = null_tree / "binaries" / LIB["darwin64"]
    nm = shutil.which("llvm-nm") or shutil.which("llvm-nm-14")
    if nm:
        for arch, ours in toolchain.exported_symbols_by_arch(macho).items():
            out = subprocess.run([nm, "-gU", f"--arch={arch}", str(macho)], capture_output=True, text=True, check=True).stdout
            theirs = {ln.split()[-1][1:] for ln in out.splitlines() if ln.strip()}
            assert theirs == ours, arch
        ran += 1
    if not ran:
        pytest.skip("no objdump / mingw objdump / llvm-nm to compare with")


def test_linux64_loads_on_glibc_2_17(null_tree):
    lib = null_tree / "binaries" / LIB["linux64"]
    versions = toolchain.glibc_versions(lib)
    assert versions, "no GLIBC symbol versions read"
    newest = max(tuple(int(x) for x in v.split("_")[1].split(".")) for v in versions if v.startswith("GLIBC_"))
    assert newest <= (2, 17), versions
    assert set(toolchain.dependencies(lib, "linux64")) <= {"libc.so.6", "libm.so.6"}


def test_win64_imports_only_windows_own_dlls(null_tree):
    dlls = {d.lower() for d in toolchain.dependencies(null_tree / "binaries" / LIB["win64"], "win64")}
    # KERNEL32 and the Universal C Runtime's API sets (part of Windows 10+; zig's mingw links UCRT);
    # no libgcc_s, libwinpthread or MinGW runtime DLL.
    assert "kernel32.dll" in dlls
    assert all(d == "kernel32.dll" or d.startswith("api-ms-win-crt-") or d in {"msvcrt.dll", "ucrtbase.dll"}
               for d in dlls), dlls


def test_darwin64_is_universal_and_arm64_signed(null_tree):
    lib = null_tree / "binaries" / LIB["darwin64"]
    by_arch = toolchain.exported_symbols_by_arch(lib)
    assert set(by_arch) == {"x86_64", "arm64"}
    for arch, syms in by_arch.items():
        assert FMI2_CS <= syms, arch
    # macOS on Apple Silicon refuses unsigned arm64 code; zig's linker signs ad hoc.
    assert toolchain.macho_has_signature(lib)["arm64"]
    assert toolchain.dependencies(lib, "darwin64") == ["/usr/lib/libSystem.B.dylib"]
    lipo = shutil.which("llvm-lipo") or shutil.which("llvm-lipo-14")
    if lipo:  # an independent reader of the fat header we write
        info = subprocess.run([lipo, "-info", str(lib)], capture_output=True, text=True, check=True).stdout
        assert "x86_64" in info and "arm64" in info


def test_exported_symbols_refuses_another_format(null_tree):
    with pytest.raises(ConfigError, match="needs pe"):
        toolchain.exported_symbols(null_tree / "binaries" / LIB["linux64"], "win64")


# ---- the host -------------------------------------------------------------------------------


def _check_run(r):
    assert r.returncode == 0, r.stderr
    head, rows = csv_rows(r.stdout)
    assert head == ["time", "r0", "r1", "r2", "r3", "r4"]
    assert len(rows) == 6  # t = 0 after initialization, then every step of 0.01 s to 0.05 s
    for k, row in enumerate(rows):
        assert row[0] == pytest.approx(0.01 * k, abs=1e-15)
        # NullFMU's outputs (null_fmu.c): y0 = time, y1 = offset, y2 = count, y3 = flag, y4 = len(label) in bytes
        assert row[1:] == [row[0], 2.5, 7.0, 1.0, float(len("héllo".encode()))]


SIM_ARGS = ("--stop", "0.05", "--step", "0.01", "--real", "8=2.5", "--int", "0=7", "--bool", "0=1",
            "--string", "0=héllo", "--out", "0,1,2,3,4")


def test_host_runs_null_fmu_on_linux(null_tree):
    _check_run(run_host("linux64", null_tree, ID, GUID, *SIM_ARGS))


def test_host_exits_nonzero_on_fmu_error(null_tree):
    r = run_host("linux64", null_tree, ID, GUID, "--real", "8=nan")
    assert r.returncode == 1
    assert "offset must be finite" in r.stderr  # the FMU's log message, on stderr
    r = run_host("linux64", null_tree, ID, "{wrong-guid}")
    assert r.returncode == 1 and "GUID" in r.stderr


def test_host_repeat_reports_seconds_per_step(null_tree):
    r = run_host("linux64", null_tree, ID, GUID, "--stop", "1", "--step", "0.001", "--out", "0,1,2,3,4,5,6,7",
                 "--every", "0", "--repeat", "3")
    assert r.returncode == 0, r.stderr
    line = [ln for ln in r.stderr.splitlines() if ln.startswith("seconds_per_step=")]
    sec = float(line[0].split("=")[1])
    assert 0 < sec < 1e-3  # a do-nothing step in a C host: nanoseconds, far below a millisecond


def test_host_runs_win64_under_wine(null_tree):
    wine_env()  # skips without wine
    _check_run(run_host("win64", null_tree, ID, GUID, *SIM_ARGS))
    r = run_host("win64", null_tree, ID, GUID, "--real", "8=inf")
    assert r.returncode == 1 and "offset must be finite" in r.stderr


def test_fuzz_is_deterministic_across_platforms(null_tree):
    args = ("--fuzz", "3", "--fuzz-cases", "50", "--vr-range", "real:0-8,int:0,bool:0,string:0", "--quiet")
    lin = run_host("linux64", null_tree, ID, GUID, *args)
    assert lin.returncode == 0, lin.stderr
    wine_env()
    win = run_host("win64", null_tree, ID, GUID, *args)
    assert win.returncode == 0, win.stderr
    assert lin.stdout == win.stdout  # same PRNG, same calls, same statuses


# ---- fuzzing under valgrind ------------------------------------------------------------------

FUZZ = ("--fuzz", "1", "--fuzz-cases", "100", "--vr-range", "real:0-8,int:0,bool:0,string:0", "--quiet")


def test_fuzz_null_fmu_under_valgrind(null_tree):
    r = run_host("linux64", null_tree, ID, GUID, *FUZZ, valgrind=True)
    assert r.returncode == 0, r.stderr[-3000:]
    stats = dict(kv.split("=") for kv in r.stderr.splitlines()[-1].split()[1:])
    assert int(stats["cases"]) == 100 and int(stats["invalid"]) == 0
    assert int(stats["ok"]) > 100 and int(stats["error"]) > 100  # both good and bad calls were made
    head, *rows = r.stdout.splitlines()
    called = {row.split(",")[0] for row in rows}
    assert {"fmi2DoStep", "fmi2DeSerializeFMUstate", "fmi2SetString", "fmi2Reset"} <= called


def test_fuzz_finds_a_missing_check(tmp_path):
    """The same fuzzing finds a real bug: NullFMU built without its serialized-size check reads
    past the host's buffer, which valgrind reports (exit 99)."""
    if not toolchain.have_zig() and not shutil.which("cc"):
        pytest.skip("no C compiler")
    root = tmp_path / "buggy"
    null_fmu.build_tree(root, ())
    toolchain.compile_shared([null_fmu.SOURCE], [null_fmu.fmi_headers()],
                             {"NULL_GUID": f'"{GUID}"', "NULL_INJECT_BUG": "1"}, "linux64", root / "binaries" / LIB["linux64"])
    r = run_host("linux64", root, ID, GUID, *FUZZ, valgrind=True)
    assert r.returncode == 99, r.stderr[-2000:]
    assert "Invalid read" in r.stderr


# ---- fmpy, the toolchain's own behaviour -------------------------------------------------------


def test_null_fmu_in_fmpy(null_tree, tmp_path):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    fmu = null_fmu.zip_tree(null_tree, tmp_path / "null.fmu")
    assert validate_fmu(str(fmu)) == []
    res = fmpy.simulate_fmu(str(fmu), stop_time=0.5, output_interval=0.1, start_values={"offset": 3.0})
    assert list(res["y0"]) == pytest.approx([0.0, 0.1, 0.2, 0.3, 0.4, 0.5])
    assert set(res["y1"]) == {3.0}


@needs_zig
def test_cache_reuses_and_rebuilds(tmp_path, monkeypatch):
    monkeypatch.setenv("ROCKETFMU_NATIVE_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "a.c"
    src.write_text('__attribute__((visibility("default"))) int fmi2Answer(void) { return VALUE; }\n')
    out = tmp_path / "a.so"
    toolchain.compile_shared([src], [], {"VALUE": 41}, "linux64", out)
    entries = list((tmp_path / "cache").rglob("*.so"))
    assert len(entries) == 1
    before = entries[0].stat().st_mtime_ns
    toolchain.compile_shared([src], [], {"VALUE": 41}, "linux64", out)  # hit: no new entry
    assert list((tmp_path / "cache").rglob("*.so")) == entries and entries[0].stat().st_mtime_ns == before
    toolchain.compile_shared([src], [], {"VALUE": 42}, "linux64", out)  # another define: another key
    assert len(list((tmp_path / "cache").rglob("*.so"))) == 2
    assert toolchain.exported_symbols(out, "linux64") >= {"fmi2Answer"}


@needs_zig
def test_compile_error_names_the_line(tmp_path, monkeypatch):
    monkeypatch.setenv("ROCKETFMU_NATIVE_CACHE", str(tmp_path / "cache"))
    src = tmp_path / "bad.c"
    src.write_text("int f(void) { return undeclared_thing; }\n")
    with pytest.raises(ConfigError, match="undeclared_thing") as e:
        toolchain.compile_shared([src], [], {}, "linux64", tmp_path / "bad.so")
    assert "bad.c:1" in str(e.value)


def test_missing_toolchain_says_what_to_install(monkeypatch):
    monkeypatch.setattr(toolchain, "have_zig", lambda: False)
    monkeypatch.setattr(toolchain.shutil, "which", lambda name: None)
    for platform in toolchain.PLATFORMS:
        with pytest.raises(ConfigError, match=r"pip install ziglang") as e:
            toolchain.compiler(platform)
        assert platform in str(e.value)


def test_fallback_compilers_without_zig(monkeypatch):
    monkeypatch.setattr(toolchain, "have_zig", lambda: False)
    monkeypatch.setattr(toolchain.shutil, "which", lambda name: f"/usr/bin/{name}")
    assert toolchain.compiler("linux64") == ["/usr/bin/cc"]
    assert toolchain.compiler("win64") == ["/usr/bin/x86_64-w64-mingw32-gcc"]


def test_bad_target_and_suffix(tmp_path):
    with pytest.raises(ConfigError, match="'linux32'"):
        toolchain.compiler("linux32")
    src = tmp_path / "a.c"
    src.write_text("int x;\n")
    with pytest.raises(ConfigError, match=r"'\.dll'"):
        toolchain.compile_shared([src], [], {}, "win64", tmp_path / "a.so")


def test_host_builds(tmp_path):
    assert host_exe("linux64").is_file()
