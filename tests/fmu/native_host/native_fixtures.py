"""Session fixtures of the native (compiled C) FMUs, for tests in tests/fmu:

    from native_host.native_fixtures import native_fmus, native_ndrt_fmus   # pytest sees the fixtures

native_fmus: (RocketFMU.fmu, Recovery.fmu), every shipped preset embedded (``fmu build --native``).
native_ndrt_fmus: (Ndrt2020.fmu, Ndrt2020Recovery.fmu) of flightlogs/ndrt_2020/rocket.toml with its
ERA5 launch-day file embedded (``fmu build --native --rocket``).

Both carry linux64, win64 and darwin64 binaries (zig; linux64 alone without it).  A fixture imported
into two test modules is two pytest fixtures, so the FMUs are cached here, in the module: built once
per session whichever module asks first.  Also: the unzipped FMU and its model description, and an
AddressSanitizer + UBSan build of a native FMU's linux64 binary (gcc, not zig).
"""

from __future__ import annotations

import functools
import shutil
import subprocess
import zipfile
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[3]
NDRT_TOML = ROOT / "flightlogs" / "ndrt_2020" / "rocket.toml"
NDRT_ERA5 = ROOT / "flightlogs" / "ndrt_2020" / "ndrt_2020_weather_data_ERA5.nc"

_built: dict[str, tuple[Path, Path]] = {}


def platforms() -> tuple[str, ...]:
    from rocketfmu.fmu.native.rocket_build import default_platforms

    return default_platforms()


def _once(key: str, tmp_path_factory, make) -> tuple[Path, Path]:
    if key not in _built:
        _built[key] = make(tmp_path_factory.mktemp(key))
    return _built[key]


@pytest.fixture(scope="session")
def native_fmus(tmp_path_factory) -> tuple[Path, Path]:
    """(RocketFMU.fmu, Recovery.fmu): the generic native FMUs, every preset embedded."""
    from rocketfmu.fmu.native.rocket_build import build_native_fmus

    return _once("native_fmus", tmp_path_factory, lambda d: build_native_fmus(d, platforms()))


def build_ndrt(out_dir: Path) -> tuple[Path, Path]:
    """The native FMUs of NDRT 2020's rocket file flown in its ERA5 launch-day air."""
    from rocketfmu.fmu.native.rocket_build import build_native_rocket_fmus
    from rocketfmu.rocket import load_rocket

    cfg = load_rocket(NDRT_TOML).with_environment(atmosphere_file=NDRT_ERA5)
    return build_native_rocket_fmus(cfg, out_dir, None, platforms())


@pytest.fixture(scope="session")
def native_ndrt_fmus(tmp_path_factory) -> tuple[Path, Path]:
    """(<Ident>.fmu, <Ident>Recovery.fmu) of flightlogs/ndrt_2020/rocket.toml with its ERA5 file."""
    pytest.importorskip("netCDF4")  # reading the ERA5 file at build time
    return _once("native_ndrt_fmus", tmp_path_factory, build_ndrt)


@functools.lru_cache(maxsize=None)
def unzipped(fmu: Path) -> Path:
    """The FMU unzipped beside itself (fmu.with_suffix('')), once."""
    d = Path(fmu).with_suffix("")
    if not d.is_dir():
        with zipfile.ZipFile(fmu) as zf:
            zf.extractall(d)
    return d


def model_description(fmu: Path):
    from fmpy import read_model_description

    return read_model_description(str(fmu))


def identity(fmu: Path) -> tuple[str, str, dict]:
    """(model identifier, guid, {variable name: value reference})."""
    md = model_description(fmu)
    return md.coSimulation.modelIdentifier, md.guid, {v.name: v.valueReference for v in md.modelVariables}


def sanitized_tree(fmu: Path, kind: str, out_dir: Path) -> Path:
    """A copy of the unzipped FMU whose linux64 binary is gcc's -fsanitize=address,undefined build
    of the same sources (kind "rocket" or "recovery"); skips without gcc or libasan."""
    from rocketfmu.fmu.native import build as B
    from rocketfmu.fmu.native import description as D
    from rocketfmu.fmu.native.rocket_build import ROCKET_SOURCES

    gcc = shutil.which("gcc")
    if not gcc:
        pytest.skip("no gcc for the AddressSanitizer build")
    out_dir = Path(out_dir)
    tree = out_dir / "tree"
    if tree.exists():
        shutil.rmtree(tree)
    shutil.copytree(unzipped(fmu), tree)
    inc = out_dir / "include"
    inc.mkdir(parents=True, exist_ok=True)
    (inc / D.header_name(kind)).write_text(D.header_text(kind), encoding="utf-8")
    # the sources the zig build compiles (build.py, rocket_build.py)
    model = ROCKET_SOURCES if kind == "rocket" else getattr(B, "RECOVERY_SOURCES", (B.NATIVE_DIR / "recovery_model.c",))
    core = getattr(B, "CORE_DIR", B.NATIVE_DIR.parent.parent / "core" / "native")
    ident = model_description(fmu).coSimulation.modelIdentifier
    lib = tree / "binaries" / "linux64" / f"{ident}.so"
    argv = [gcc, "-std=c99", "-g", "-O1", "-fno-omit-frame-pointer", "-fsanitize=address,undefined",
            "-fno-sanitize-recover=undefined", "-fPIC", "-shared", "-ffp-contract=off", "-fvisibility=hidden",
            f"-I{inc}", f"-I{B.NATIVE_DIR}", f"-I{core}", f"-I{B.fmi2_include_dir()}",
            *map(str, (*B.API_SOURCES, *model)), "-o", str(lib), "-lm"]
    r = subprocess.run(argv, capture_output=True, text=True)
    if r.returncode != 0:
        if "asan" in r.stderr.lower() or "ubsan" in r.stderr.lower():
            pytest.skip(f"gcc cannot link the sanitizers here: {r.stderr.strip()[-300:]}")
        raise AssertionError(f"the sanitizer build of {ident} failed:\n{r.stderr[-3000:]}")
    return tree


def libasan() -> str:
    """The path of gcc's libasan (the host is not sanitized: the runtime must load first)."""
    out = subprocess.run(["gcc", "-print-file-name=libasan.so"], capture_output=True, text=True).stdout.strip()
    if not out or not Path(out).exists():
        pytest.skip("gcc has no libasan.so")
    return str(Path(out).resolve())
