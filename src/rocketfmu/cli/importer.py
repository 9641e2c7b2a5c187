"""``rocketfmu import ork``: an OpenRocket design as a rocket TOML file."""

from __future__ import annotations

import math
from pathlib import Path

from ..core.errors import ConfigError


def add_parser(sub) -> None:
    p = sub.add_parser("import", help="import a design from another tool (OpenRocket .ork)",
                       description="Import a rocket design as a rocket TOML file (docs/rocket-format.md).")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    o = kinds.add_parser("ork", help="an OpenRocket design (.ork, OpenRocket 1.x to 24.x)",
                         description="Write a rocket TOML with the design's geometry (drag and stability from "
                                     "it), masses and CG (honouring its overrides), the chosen motor "
                                     "configuration, parachutes and the launch conditions (rod, wind, site) of "
                                     "its stored simulation.  Components and conditions not modelled are named "
                                     "in a warning.  Tested on .ork file versions 1.6 (OpenRocket 13.05), 1.9 "
                                     "(23.09) and 1.10 (24.12); a newer one is read with a warning.  --list shows "
                                     "the design's motor configurations and simulations.")
    o.add_argument("design", type=Path, help="the .ork file")
    o.add_argument("-o", "--out", type=Path, metavar="ROCKET.toml", help="the rocket file to write")
    o.add_argument("--list", action="store_true",
                   help="list the design's motor configurations (id prefix, name, motors per stage) and stored "
                        "simulations (configuration, launch conditions, OpenRocket's results) and exit")
    o.add_argument("--motor", type=Path, metavar="FILE", action="append",
                   help="the thrust curve (.eng, .rse or CSV s,N); once per stage, bottom stage first, for a "
                        "multistage design; default: a motor file of each stage's designation next to the design")
    o.add_argument("--config", metavar="CONFIG",
                   help="the motor configuration: a motor designation (e.g. N2500), a unique id prefix, its name "
                        "or its id (default: the --simulation's, else the design's default)")
    o.add_argument("--simulation", metavar="NAME",
                   help="the stored simulation whose launch conditions (rod, wind, site) and configuration are "
                        "imported (default: the first one of the configuration)")
    o.add_argument("--propellant-mass", type=float, metavar="KG", action="append",
                   help="propellant mass, kg (needed when the motor file does not say, e.g. a CSV curve); once "
                        "per stage, bottom first")
    o.add_argument("--motor-dry-mass", type=float, metavar="KG", action="append",
                   help="the motor's casing mass, kg (default: what the motor file says, else 0); once per stage, "
                        "bottom first")
    o.set_defaults(func=run)


def run(args) -> int:
    from ..files import refuse_overwriting_inputs
    from ..core.errors import warn
    from ..rocket.openrocket import find_motor_file, import_ork, missing_motor_hint, write_rocket_toml, write_thrust_csv
    from ..rocket.motors import read_motor
    from ..rocket import load_rocket

    if not args.design.is_file():
        raise ConfigError(f"design {str(args.design)!r} not found")
    if args.list:
        from ..rocket.openrocket import list_design

        print(list_design(args.design))
        return 0
    if args.out is None:
        raise ConfigError("import ork: give -o ROCKET.toml, the rocket file to write (or --list to see the design's "
                          "configurations and simulations)")
    if args.out.suffix.lower() != ".toml":
        raise ConfigError(f"-o {str(args.out)!r}: the rocket file must end in .toml")
    props, drys, motors = args.propellant_mass or [], args.motor_dry_mass or [], args.motor or []
    for v in props:
        if not (math.isfinite(v) and v > 0):
            raise ConfigError(f"--propellant-mass {v!r}: must be a positive number of kg")
    for v in drys:
        if not (math.isfinite(v) and v >= 0):
            raise ConfigError(f"--motor-dry-mass {v!r}: must be a number of kg >= 0")
    refuse_overwriting_inputs([("design", args.design)] + [("motor", m) for m in motors], [("-o", args.out)])
    for m in motors:
        if not m.is_file():
            raise ConfigError(f"--motor {str(m)!r}: file not found")
    imp = import_ork(args.design, args.config, args.simulation)
    n = len(imp.stages)
    for name, given in (("--motor", motors), ("--propellant-mass", props), ("--motor-dry-mass", drys)):
        if len(given) > n:
            raise ConfigError(f"{name} given {len(given)} times; {args.design.name} has {n} stage(s) (one each, "
                              f"bottom stage first)")
    files = []
    for k, st in enumerate(imp.stages):
        f = motors[k] if k < len(motors) else find_motor_file(args.design, st.motor.get("designation"),
                                                               st.motor.get("manufacturer") or None)
        if f is None and n == 1 and imp.stored is not None and imp.stored.thrust_curve()[0]:
            # No thrust curve at hand: the one OpenRocket flew in the design's stored simulation.
            f = write_thrust_csv(imp.stored, args.out.with_name(args.out.stem + "_thrust.csv"))
            prop, casing = imp.stored.motor_masses(imp.structure_mass_kg)
            props = props or ([prop] if prop is not None else [])
            drys = drys or ([casing] if casing is not None else [])
            warn(f"{args.design.name}: no motor file of {st.motor.get('designation') or 'its motor'} next to the "
                 f"design; its thrust curve is the one of the design's stored simulation "
                 f"{imp.stored.simulation!r} ({len(imp.stored.thrust_curve()[0])} points, written to {f.name}), "
                 f"propellant {prop if prop is not None else float('nan'):.3f} kg, casing "
                 f"{casing if casing is not None else float('nan'):.3f} kg; give --motor FILE to fly another")
        if f is None and not st.motor.get("designation"):
            where = f"stage {k + 1} ({st.name!r}, bottom first)" if n > 1 else "the design"
            raise ConfigError(f"{args.design.name}: {where} has no motor in motor configuration "
                              f"{args.config or '(the default)'}; each rocketfmu stage burns a motor: choose a "
                              f"configuration with --config, give its thrust curve with --motor FILE.eng"
                              + (", once per stage, bottom first, or join a motorless stage to the one below "
                                 "in OpenRocket" if n > 1 else ""))
        if f is None:
            which = f"stage {k + 1} ({st.name!r}, bottom first)" if n > 1 else "its motor"
            raise ConfigError(f"{args.design.name}: no motor file of {which} {st.motor.get('designation') or '(none)'} "
                              f"next to the design or in the motor library; give --motor FILE.eng (a thrust curve)"
                              + (", once per stage, bottom first" if n > 1 else "")
                              + missing_motor_hint(args.design, st.motor.get("designation"),
                                                   st.motor.get("manufacturer") or None))
        files.append(f)
    for k, f in enumerate(files):
        # A curve without masses (a CSV) flies only with --propellant-mass: say so now, not at simulate.
        if (k >= len(props) or props[k] is None) and read_motor(f).propellant_mass_kg is None:
            which = f"stage {k + 1} ({imp.stages[k].name!r}, bottom first)" if n > 1 else "the motor"
            raise ConfigError(f"{args.design.name}: the thrust curve {f.name} of {which} gives no propellant mass "
                              f"(a CSV curve has none); give --propellant-mass KG"
                              + (", once per stage, bottom first" if n > 1 else ""))
    out = write_rocket_toml(imp, args.design, args.out, files, props or None, drys or None)
    cfg = load_rocket(out)  # what was written flies: every problem now, not at the first flight
    g = cfg.geometry
    motors_text = ", ".join(f"{st.motor.get('designation')} ({f.name})" for st, f in zip(imp.stages, files))
    print(f"{out}: {cfg.name}, {g.length_m:.3f} m long, {g.max_diameter_m * 1000:.1f} mm, {len(g.fins)} fin set(s), "
          f"{n} stage(s), structure {imp.structure_mass_kg:.3f} kg (CG {imp.cg_m:.3f} m), motor(s) {motors_text}")
    return 0
