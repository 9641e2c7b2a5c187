"""``rocketfmu fmu build``: build RocketFMU.fmu and Recovery.fmu (pythonfmu)."""

from __future__ import annotations

from pathlib import Path

from ..cosim import DEFAULT_FMU_DIR, build_fmus


def add_parser(sub) -> None:
    p = sub.add_parser("fmu", help="FMU tools", description="FMI 2.0 co-simulation FMUs of the model.")
    fsub = p.add_subparsers(dest="fmu_command", metavar="ACTION")
    fsub.required = True
    b = fsub.add_parser("build", help="build RocketFMU.fmu and Recovery.fmu",
                        description="Build RocketFMU.fmu and Recovery.fmu with pythonfmu.")
    b.add_argument("--out", type=Path, default=DEFAULT_FMU_DIR, help=f"output folder (default {DEFAULT_FMU_DIR})")
    b.set_defaults(func=run_build)


def run_build(args) -> int:
    for path in build_fmus(args.out):
        print(path)
    return 0
