"""``rocketfmu fmu build``: build RocketFMU.fmu, Recovery.fmu and AirbrakeController.fmu (pythonfmu), or the
native RocketFMU.fmu and Recovery.fmu (compiled C with --native)."""

from __future__ import annotations

from pathlib import Path

from ..fmu.master import DEFAULT_FMU_DIR, DEFAULT_NATIVE_FMU_DIR, build_fmus, controller_fmu_path


def add_parser(sub) -> None:
    p = sub.add_parser("fmu", help="FMU tools", description="FMI 2.0 co-simulation FMUs of the model.")
    fsub = p.add_subparsers(dest="fmu_command", metavar="ACTION")
    fsub.required = True
    b = fsub.add_parser("build", help="build RocketFMU.fmu, Recovery.fmu and AirbrakeController.fmu, or the FMUs of "
                                      "your rocket",
                        description="Build RocketFMU.fmu, Recovery.fmu and AirbrakeController.fmu (the built-in "
                                    "air-brake controller) with pythonfmu; with --rocket, a self-contained FMU of that "
                                    "rocket file (its TOML, motor and drag files inside), NAMERecovery.fmu, the "
                                    "Recovery FMU with that file's [recovery] parachutes, and, when the file has "
                                    "[airbrakes], NAMEAirbrakeController.fmu knowing that rocket.")
    b.add_argument("--out", type=Path, help=f"output folder (default {DEFAULT_FMU_DIR}, with --native "
                                            f"{DEFAULT_NATIVE_FMU_DIR})")
    b.add_argument("--native", action="store_true",
                   help="compiled C FMUs that need no Python on the host (Linux, Windows, macOS binaries; the "
                        "rocket, its motor curves, drag and weather embedded)")
    b.add_argument("--platform", action="append", metavar="NAME",
                   help="with --native: build only these binaries (linux64, win64, darwin64; repeatable; default "
                        "all three with zig, else linux64)")
    b.add_argument("--fmi", type=int, choices=(2, 3), default=2,
                   help="with --native: the FMI version, 2 (default) or 3 (FMI 3.0: Co-Simulation with event mode and "
                        "early return at apogee and the parachutes' times, and Model Exchange)")
    b.add_argument("--rocket", type=Path, metavar="FILE.toml",
                   help="build the FMUs of this rocket: NAME.fmu and NAMERecovery.fmu (its [recovery]), and "
                        "NAMEAirbrakeController.fmu when it has [airbrakes]")
    b.add_argument("--name", help="the FMU's model name and identifier (default from the rocket's name)")
    b.set_defaults(func=run_build)


def run_build(args) -> int:
    if args.platform and not args.native:
        from ..core.errors import ConfigError
        raise ConfigError("--platform goes with --native (the Python FMUs carry pythonfmu's binaries)")
    if args.fmi != 2 and not args.native:
        from ..core.errors import ConfigError
        raise ConfigError(f"--fmi {args.fmi} goes with --native (the Python FMUs are FMI 2.0)")
    if args.native:
        from ..fmu.native.rocket_build import build_native_fmus, build_native_rocket_fmus, check_platforms
        platforms = check_platforms(args.platform) if args.platform else None
        out = args.out or DEFAULT_NATIVE_FMU_DIR
        if args.rocket is not None:
            made = build_native_rocket_fmus(args.rocket, out, args.name, platforms, fmi=args.fmi)
        else:
            if args.name:
                from ..core.errors import ConfigError
                raise ConfigError("--name goes with --rocket (the name of the FMU of that rocket)")
            made = build_native_fmus(out, platforms, fmi=args.fmi)
        for path in made:
            print(path)
        return 0
    args.out = args.out or DEFAULT_FMU_DIR
    if args.rocket is not None:
        from ..fmu.master import build_rocket_fmu
        for path in build_rocket_fmu(args.rocket, args.out, args.name):
            print(path)
        return 0
    if args.name:
        from ..core.errors import ConfigError
        raise ConfigError("--name goes with --rocket (the name of the FMU of that rocket)")
    for path in build_fmus(args.out):
        print(path)
    print(controller_fmu_path(args.out))
    return 0
