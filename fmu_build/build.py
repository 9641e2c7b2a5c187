"""Build recipe of RocketFMU.fmu and Recovery.fmu (pythonfmu 0.7).

    python fmu_build/build.py [--out DIR]      (or: rocketfmu fmu build [--out DIR])

Each FMU carries the entry script, pythonfmu's Python files and the whole rocketfmu
package in its resources, so a host needs only a Python 3.11+ interpreter: the stepping
core and the rocket files use the standard library only (and the compiled kernel where
the host matches the build machine; pure Python elsewhere).
"""

from __future__ import annotations

import argparse
import shutil
import sys
import tempfile
from pathlib import Path

HERE = Path(__file__).resolve().parent
ENTRY_SCRIPTS = {"RocketFMU": HERE / "rocketfmu_rocket.py", "Recovery": HERE / "rocketfmu_recovery.py"}


def package_copy(dest: Path) -> Path:
    """A clean copy of the installed rocketfmu package (no caches) to bundle."""
    import rocketfmu

    src = Path(rocketfmu.__file__).resolve().parent
    target = dest / "rocketfmu"
    shutil.copytree(src, target, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.c"))
    return target


def build(out: Path) -> list[Path]:
    from pythonfmu import FmuBuilder

    from rocketfmu.fmu.loader import add_loader, compile_loader

    out.mkdir(parents=True, exist_ok=True)
    built = []
    with tempfile.TemporaryDirectory(prefix="rocketfmu_fmu_") as tmp:
        pkg = package_copy(Path(tmp))
        loader = compile_loader(Path(tmp))
        if loader is None:
            print("warning: no C compiler: the FMUs keep pythonfmu's binary alone (C/C++ hosts then need "
                  "libpython preloaded)", file=sys.stderr)
        staging = Path(tempfile.mkdtemp(prefix=".fmu-build-", dir=out))
        try:
            for name, script in ENTRY_SCRIPTS.items():
                made = FmuBuilder.build_FMU(script, dest=staging, project_files=[pkg], canGetAndSetFMUstate=True,
                                            canSerializeFMUstate=True)
                if loader is not None:
                    add_loader(Path(made), name, loader)
                target = out / f"{name}.fmu"
                Path(made).replace(target)  # atomic: a failed build never leaves a half-written FMU
                built.append(target)
        finally:
            shutil.rmtree(staging, ignore_errors=True)
    return built


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("out/fmu"), help="output folder (default out/fmu)")
    args = ap.parse_args(argv)
    for path in build(args.out):
        print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
