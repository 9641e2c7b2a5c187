"""``rocketfmu import ork``: an OpenRocket design as a rocket TOML file."""

from __future__ import annotations

import math
from pathlib import Path

from ..core.errors import ConfigError


def add_parser(sub) -> None:
    p = sub.add_parser("import", help="import a design from another tool (OpenRocket .ork)",
                       description="Import a rocket design as a rocket TOML file (docs/rocket-format.md).")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    o = kinds.add_parser("ork", help="an OpenRocket design (.ork, OpenRocket 1.x to 23.x)",
                         description="Write a rocket TOML with the design's geometry (drag and stability from "
                                     "it), masses and CG (honouring its overrides), the chosen motor "
                                     "configuration, parachutes and launch conditions.  Components not modelled "
                                     "are named in a warning.")
    o.add_argument("design", type=Path, help="the .ork file")
    o.add_argument("-o", "--out", type=Path, required=True, metavar="ROCKET.toml", help="the rocket file to write")
    o.add_argument("--motor", type=Path, metavar="FILE",
                   help="the thrust curve (.eng, .rse or CSV s,N); default: a motor file of the design's "
                        "designation next to the design")
    o.add_argument("--config", metavar="NAME", help="the motor configuration (name or id; default: the design's)")
    o.add_argument("--propellant-mass", type=float, metavar="KG",
                   help="propellant mass, kg (needed when the motor file does not say, e.g. a CSV curve)")
    o.add_argument("--motor-dry-mass", type=float, metavar="KG",
                   help="the motor's casing mass, kg (default: what the motor file says, else 0)")
    o.set_defaults(func=run)


def run(args) -> int:
    from ..fileio import refuse_overwriting_inputs
    from ..ork import find_motor_file, import_ork, write_rocket_toml
    from ..rocket import load_rocket

    if not args.design.is_file():
        raise ConfigError(f"design {str(args.design)!r} not found")
    if args.out.suffix.lower() != ".toml":
        raise ConfigError(f"-o {str(args.out)!r}: the rocket file must end in .toml")
    if args.propellant_mass is not None and not (math.isfinite(args.propellant_mass) and args.propellant_mass > 0):
        raise ConfigError(f"--propellant-mass {args.propellant_mass!r}: must be a positive number of kg")
    refuse_overwriting_inputs([("design", args.design), ("motor", args.motor)], [("-o", args.out)])
    imp = import_ork(args.design, args.config)
    motor = args.motor
    if motor is not None and not motor.is_file():
        raise ConfigError(f"--motor {str(motor)!r}: file not found")
    if motor is None:
        motor = find_motor_file(args.design, imp.motor_designation)
        if motor is None:
            raise ConfigError(f"{args.design.name}: no motor file of its motor {imp.motor_designation or '(none)'} "
                              f"next to the design; give --motor FILE.eng (a thrust curve)")
    if args.motor_dry_mass is not None and not (math.isfinite(args.motor_dry_mass) and args.motor_dry_mass >= 0):
        raise ConfigError(f"--motor-dry-mass {args.motor_dry_mass!r}: must be a number of kg >= 0")
    out = write_rocket_toml(imp, args.design, args.out, motor, args.propellant_mass, args.motor_dry_mass)
    cfg = load_rocket(out)  # what was written flies: every problem now, not at the first flight
    g = cfg.geometry
    print(f"{out}: {cfg.name}, {g.length_m:.3f} m long, {g.max_diameter_m * 1000:.1f} mm, {len(g.fins)} fin set(s), "
          f"structure {imp.structure_mass_kg:.3f} kg (CG {imp.cg_m:.3f} m), motor {imp.motor_designation} "
          f"({motor.name})")
    return 0
