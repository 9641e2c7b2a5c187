"""``rocketfmu motors``: the local motor library and ThrustCurve.org (docs/motors.md)."""

from __future__ import annotations

import json
import math
import re
from pathlib import Path

from ..core.errors import ConfigError

_MOTOR_ID = re.compile(r"^[0-9a-f]{24}$")


def add_parser(sub) -> None:
    p = sub.add_parser("motors", help="the motor library: search, get from ThrustCurve.org, list, show, add",
                       description="Motors by name: the local motor library (see 'motors list' for its folders, "
                                   "ROCKETFMU_MOTOR_PATH for more) and ThrustCurve.org's database.  A rocket file "
                                   "names a motor of the library with motor = \"AeroTech L1940X\".")
    acts = p.add_subparsers(dest="action", metavar="ACTION", required=True)

    s = acts.add_parser("search", help="find motors in the library and on ThrustCurve.org",
                        description="Find motors by name (AeroTech L1940X, L1940X, 1940X, L1940), manufacturer, "
                                    "impulse class or diameter: in the library, and on ThrustCurve.org when online "
                                    "(answers cached for a day; offline, the cached answer or the library alone).")
    s.add_argument("query", nargs="?", help="a motor name or designation, a manufacturer, or an impulse class letter")
    _filters(s)
    s.add_argument("--local", action="store_true", help="search the library only (no ThrustCurve.org)")
    s.add_argument("--offline", action="store_true", help="ThrustCurve.org's cached answers only (no network)")
    s.add_argument("--refresh", action="store_true", help="ask ThrustCurve.org again even with a fresh cached answer")
    s.add_argument("--json", action="store_true", help="print one JSON object: {library: [...], thrustcurve: [...]}")
    s.set_defaults(func=run_search)

    g = acts.add_parser("get", help="download a motor's thrust curve from ThrustCurve.org into the library",
                        description="Download a motor's data file into the library.  Among several files the "
                                    "certified one is kept (else the manufacturer's, else a user's); --motor-file "
                                    "chooses another and --list-files shows them with their total impulse.")
    g.add_argument("motor", metavar="DESIGNATION|ID",
                   help="the motor: 'AeroTech L1940X', L1940X, ... or ThrustCurve.org's motor id (24 hex digits)")
    _filters(g)
    g.add_argument("--motor-file", metavar="N|SIMFILE_ID",
                   help="which data file to keep: its number in --list-files or its ThrustCurve.org simfile id")
    g.add_argument("--list-files", action="store_true", help="list the motor's data files and exit")
    g.add_argument("--force", action="store_true", help="replace a library file of the same name and other content")
    g.set_defaults(func=run_get)

    ls = acts.add_parser("list", help="list the library's motors", description="List the library's motor files.")
    _filters(ls)
    ls.add_argument("--json", action="store_true", help="print one JSON object: {folders: [...], motors: [...]}")
    ls.set_defaults(func=run_list)

    sh = acts.add_parser("show", help="print a motor's data; --plot draws its thrust curve",
                         description="Print a motor's data (from the library by name, or a motor file's path): "
                                     "impulse, thrust, burn time, masses, file and origin.")
    sh.add_argument("motor", metavar="NAME|FILE", help="a motor of the library ('AeroTech L1940X') or a motor file")
    sh.add_argument("--plot", nargs="?", const="", metavar="PNG",
                    help="draw the thrust curve into PNG (default: out/motor_<designation>.png)")
    sh.add_argument("--json", action="store_true", help="print one JSON object")
    sh.set_defaults(func=run_show)

    a = acts.add_parser("add", help="copy motor files (.eng, .rse) into the library",
                        description="Copy motor files into the library (they are checked first: a file that does "
                                    "not read, or whose motor name is not a designation, is refused).")
    a.add_argument("files", nargs="+", type=Path, metavar="FILE", help=".eng or .rse files")
    a.add_argument("--force", action="store_true", help="replace a library file of the same name and other content")
    a.set_defaults(func=run_add)


def _filters(p) -> None:
    p.add_argument("--manufacturer", metavar="NAME", help="a manufacturer's name or abbreviation (AeroTech, CTI)")
    p.add_argument("--class", dest="impulse_class", metavar="LETTER", help="total-impulse class (A to O)")
    p.add_argument("--diameter", type=float, metavar="MM", help="motor diameter, mm (29, 38, 54, 75, 98)")


def _check_filters(args) -> None:
    c = getattr(args, "impulse_class", None)
    if c is not None and not re.fullmatch(r"1/[248]A|[A-Oa-o]", c.strip()):
        raise ConfigError(f"--class {c!r}: an impulse class is a letter A to O (or 1/2A, 1/4A, 1/8A)")
    d = getattr(args, "diameter", None)
    if d is not None and not (math.isfinite(d) and 0 < d < 1000):
        raise ConfigError(f"--diameter {d!r}: a motor diameter in mm, between 0 and 1000")


def _library():
    from ..rocket.library import MotorLibrary

    return MotorLibrary.default()


def _fmt(v, unit, fmt="{:.4g}"):
    return "-" if v is None else fmt.format(v) + unit


def _entry_row(e) -> str:
    return (f"{e.name:<34} {_fmt(e.diameter_m and e.diameter_m * 1000, ' mm', '{:.0f}'):>6}  "
            f"{_fmt(e.total_impulse_ns, ' Ns', '{:.0f}'):>8}  {_fmt(e.burn_time_s, ' s', '{:.2f}'):>7}  "
            f"prop {_fmt(e.propellant_mass_kg, ' kg', '{:.3f}'):>9}  total {_fmt(e.total_mass_kg, ' kg', '{:.3f}'):>9}  "
            f"{e.source:<4}  {e.path}")


def _found_row(m) -> str:
    return (f"{m.name:<34} {_fmt(m.diameter_m and m.diameter_m * 1000, ' mm', '{:.0f}'):>6}  "
            f"{_fmt(m.total_impulse_ns, ' Ns', '{:.0f}'):>8}  {_fmt(m.burn_time_s, ' s', '{:.2f}'):>7}  "
            f"prop {_fmt(m.propellant_mass_kg, ' kg', '{:.3f}'):>9}  total {_fmt(m.total_mass_kg, ' kg', '{:.3f}'):>9}  "
            f"{m.data_files} data file(s)  id {m.motor_id}")


def _entry_json(e) -> dict:
    d = e.to_json()
    d["name"] = e.name
    return d


def run_search(args) -> int:
    from dataclasses import asdict

    from ..core.errors import warn
    from ..rocket import thrustcurve as tc

    _check_filters(args)
    if not (args.query or args.manufacturer or args.impulse_class or args.diameter):
        raise ConfigError("motors search: give a QUERY (a name, a manufacturer or a class letter) or --manufacturer, "
                          "--class or --diameter")
    lib = _library()
    local = lib.search(args.query, manufacturer=args.manufacturer, impulse_class=args.impulse_class,
                       diameter_mm=args.diameter)
    online, where, error = [], None, None
    if not args.local:
        try:
            crit = tc.search_criteria(args.query, manufacturer=args.manufacturer, impulse_class=args.impulse_class,
                                      diameter_mm=args.diameter)
            online, where = tc.search(crit, refresh=args.refresh, offline=args.offline)
            online = [m for m in online if _keeps(args.query, m)]
        except tc.ThrustCurveError as exc:
            error = str(exc)
    if error and not local:
        raise tc.ThrustCurveError(f"{error}; and no motor of the library ({lib.describe()}) matches")
    if error:
        warn(f"{error}; the library's motors only")
    if args.json:
        print(json.dumps({"library": [_entry_json(e) for e in local],
                          "thrustcurve": [asdict(m) for m in online], "thrustcurve_from": where,
                          "thrustcurve_error": error}))
        return 0
    print(f"library ({lib.describe()}): {len(local)} motor file(s)")
    for e in local:
        print("  " + _entry_row(e))
    if not args.local and not error:
        print(f"ThrustCurve.org ({where}): {len(online)} motor(s)")
        for m in online:
            print("  " + _found_row(m))
        if online:
            print("get one into the library: rocketfmu motors get 'MANUFACTURER DESIGNATION' (or its id)")
    return 0


def _keeps(query, m) -> bool:
    """ThrustCurve.org's commonName search returns every propellant: keep those the query names."""
    from ..rocket.library import MotorEntry, match_name

    if not query:
        return True
    probe = MotorEntry(Path(m.designation), m.designation, m.manufacturer, m.impulse_class,
                       m.total_impulse_ns or 0.0, 0.0, 0.0, 0.0)
    return match_name(query, probe) or (bool(m.common_name) and match_name(query, MotorEntry(
        Path(m.common_name), m.common_name, m.manufacturer, m.impulse_class, 0.0, 0.0, 0.0, 0.0)) and
        not _names_propellant(query))


def _names_propellant(query) -> bool:
    from ..rocket.library import parse_designation, split_manufacturer

    return bool(parse_designation(split_manufacturer(query)[1]).prop)


def run_get(args) -> int:
    import tempfile

    from ..core.errors import warn
    from ..rocket import thrustcurve as tc
    from ..rocket.library import IMPULSE_SPREAD_WARNING, canonical_manufacturer, safe_file_name
    from ..rocket.motors import read_motor

    _check_filters(args)
    lib = _library()
    query = args.motor.strip()
    if _MOTOR_ID.match(query.lower()):
        motor_id, label = query.lower(), query
        found = None
    else:
        crit = tc.search_criteria(query, manufacturer=args.manufacturer, impulse_class=args.impulse_class,
                                  diameter_mm=args.diameter)
        results, _ = tc.search(crit)
        results = [m for m in results if _keeps(query, m)]
        exact = [m for m in results if _exact(query, m)]
        results = exact or results
        if not results:
            raise tc.ThrustCurveError(f"ThrustCurve.org has no motor {query!r} (searched {json.dumps(crit)}); try "
                                      f"'rocketfmu motors search {query.split()[-1]}'")
        if len(results) > 1:
            listing = "; ".join(f"{m.name} (id {m.motor_id}, {m.data_files} file(s))" for m in results[:8])
            raise ConfigError(f"motors get {query!r}: {len(results)} motors of ThrustCurve.org match: {listing}"
                              f"{' ...' if len(results) > 8 else ''}; give the manufacturer and designation, or the id")
        found = results[0]
        motor_id, label = found.motor_id, found.name
    files = tc.download(motor_id)
    # each file read as a motor (its impulse for the listing and the 3 % check)
    motors = []
    with tempfile.TemporaryDirectory() as tmp:
        for i, f in enumerate(files, 1):
            p = Path(tmp) / f"{i}{f.suffix}"
            p.write_text(f.text, encoding="utf-8")
            try:
                motors.append(read_motor(p))
            except Exception as exc:  # a broken data file is listed, not flown
                motors.append(exc)
    if args.list_files:
        print(f"{label}: {len(files)} data file(s) on ThrustCurve.org")
        for i, (f, m) in enumerate(zip(files, motors), 1):
            what = (f"{m.curve.total_impulse_ns:.0f} N s, burn {m.curve.burn_time_s:.2f} s"
                    if not isinstance(m, Exception) else f"unreadable: {m}")
            print(f"  {i}: {f.describe()}, {what}, license {f.license or '?'}")
        return 0
    chosen, why = tc.choose_file(files, args.motor_file)
    k = files.index(chosen)
    if isinstance(motors[k], Exception):
        raise ConfigError(f"ThrustCurve.org data file {chosen.simfile_id} of {label} does not read: {motors[k]}; "
                          f"choose another with --motor-file (see --list-files)")
    good = [m for m in motors if not isinstance(m, Exception)]
    if len(good) > 1:
        imp = [m.curve.total_impulse_ns for m in good]
        spread = (max(imp) - min(imp)) / min(imp)
        if spread > IMPULSE_SPREAD_WARNING:
            warn(f"{label}: its {len(good)} data files differ by {spread:.1%} in total impulse "
                 f"({', '.join(f'{v:.0f}' for v in imp)} N s); keeping {chosen.simfile_id} "
                 f"({motors[k].curve.total_impulse_ns:.0f} N s); see --list-files, choose with --motor-file")
    maker = (found.manufacturer_abbrev if found else "") or canonical_manufacturer(motors[k].manufacturer) or "motor"
    designation = found.designation if found else motors[k].name
    name = safe_file_name(f"{maker}_{designation}{chosen.suffix}".replace(" ", "_"))
    with tempfile.TemporaryDirectory() as tmp:
        p = Path(tmp) / name
        p.write_text(chosen.text, encoding="utf-8")
        try:
            entry = lib.add(p, source=chosen.source if chosen.source in ("cert", "mfr", "user") else "user",
                            motor_id=chosen.motor_id, simfile_id=chosen.simfile_id, overwrite=args.force)
        except ConfigError as exc:
            if "exists with other content" not in str(exc):
                raise
            # another data file of this motor is already there: keep both, this one named by its id
            p2 = Path(tmp) / safe_file_name(f"{Path(name).stem}_{chosen.simfile_id[-6:]}{chosen.suffix}")
            p.rename(p2)
            entry = lib.add(p2, source=chosen.source, motor_id=chosen.motor_id, simfile_id=chosen.simfile_id)
    print(f"{entry.path}: {entry.name}, {entry.total_impulse_ns:.0f} N s, {entry.burn_time_s:.2f} s; "
          f"ThrustCurve.org data file {chosen.simfile_id} ({chosen.format}): {why}")
    print(f"fly it with motor = \"{entry.name}\" in a [[stage]] of the rocket file")
    return 0


def _exact(query, m) -> bool:
    from ..rocket.library import fold_name, split_manufacturer

    maker, rest = split_manufacturer(query)
    return fold_name(rest) in (fold_name(m.designation), fold_name(m.common_name)) and (maker is None or maker == m.manufacturer)


def run_list(args) -> int:
    _check_filters(args)
    lib = _library()
    entries = lib.search(None, manufacturer=args.manufacturer, impulse_class=args.impulse_class,
                         diameter_mm=args.diameter)
    if args.json:
        print(json.dumps({"folders": [str(f) for f in lib.folders()], "motors": [_entry_json(e) for e in entries]}))
        return 0
    print(f"motor library: {lib.describe()}")
    if not entries:
        print("  (no motor files: 'rocketfmu motors get NAME' downloads one, 'rocketfmu motors add FILE' copies one)")
    for e in entries:
        print("  " + _entry_row(e))
    return 0


def run_show(args) -> int:
    from ..rocket.library import entry_of
    from ..rocket.motors import read_motor

    given = Path(args.motor)
    if given.suffix.lower() in (".eng", ".rse", ".csv", ".txt") and given.is_file():
        motor = read_motor(given)
        entry = entry_of(given, motor, home=False)
    else:
        entry = _library().resolve(args.motor)
        motor = read_motor(entry.path)
    c = motor.curve
    data = {"name": entry.name, "manufacturer": entry.manufacturer, "designation": entry.designation,
            "impulse_class": entry.impulse_class, "diameter_m": entry.diameter_m, "length_m": entry.length_m,
            "total_impulse_ns": c.total_impulse_ns, "average_thrust_n": c.average_thrust_n,
            "max_thrust_n": max(c.thrust), "burn_time_s": c.burn_time_s,
            "propellant_mass_kg": motor.propellant_mass_kg, "total_mass_kg": motor.total_mass_kg,
            "casing_mass_kg": motor.casing_mass_kg, "delays": entry.delays, "points": len(c.t),
            "file": str(entry.path), "source": entry.source, "thrustcurve_motor_id": entry.thrustcurve_motor_id,
            "thrustcurve_simfile_id": entry.thrustcurve_simfile_id}
    plot = None
    if args.plot is not None:
        plot = Path(args.plot) if args.plot else Path("out") / f"motor_{re.sub(r'[^0-9A-Za-z_-]+', '_', entry.designation)}.png"
        _plot(motor, entry, plot)
        data["plot"] = str(plot)
    if args.json:
        print(json.dumps(data))
        return 0
    print(f"{entry.name}  (class {entry.impulse_class}{', delays ' + entry.delays if entry.delays else ''})")
    rows = [("diameter", _fmt(entry.diameter_m and entry.diameter_m * 1000, " mm", "{:.1f}")),
            ("length", _fmt(entry.length_m and entry.length_m * 1000, " mm", "{:.1f}")),
            ("total impulse", f"{c.total_impulse_ns:.1f} N s"), ("average thrust", f"{c.average_thrust_n:.1f} N"),
            ("max thrust", f"{max(c.thrust):.1f} N"), ("burn time", f"{c.burn_time_s:.3f} s"),
            ("propellant", _fmt(motor.propellant_mass_kg, " kg", "{:.4f}")),
            ("total mass", _fmt(motor.total_mass_kg, " kg", "{:.4f}")),
            ("casing", _fmt(motor.casing_mass_kg, " kg", "{:.4f}")), ("curve points", str(len(c.t))),
            ("file", str(entry.path)),
            ("source", entry.source + (f" (ThrustCurve.org simfile {entry.thrustcurve_simfile_id})"
                                       if entry.thrustcurve_simfile_id else ""))]
    for k, v in rows:
        print(f"  {k:<15} {v}")
    if plot is not None:
        print(f"  {'plot':<15} {plot}")
    return 0


def _plot(motor, entry, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..files import atomic_path, format_by_extension

    format_by_extension(path, {".png": "png", ".svg": "svg", ".pdf": "pdf"}, "--plot", "picture")
    c = motor.curve
    fig, ax = plt.subplots(figsize=(7, 4))
    ax.plot(c.t, c.thrust, lw=1.5)
    ax.fill_between(c.t, c.thrust, alpha=0.15)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("thrust (N)")
    ax.set_title(f"{entry.name}: {c.total_impulse_ns:.0f} N s, {c.burn_time_s:.2f} s")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format=path.suffix.lstrip(".").lower())
    plt.close(fig)


def run_add(args) -> int:
    lib = _library()
    for f in args.files:
        if not f.is_file():
            raise ConfigError(f"motors add: file {str(f)!r} not found")
    for f in args.files:
        e = lib.add(f, overwrite=args.force)
        print(f"{e.path}: {e.name}, class {e.impulse_class}, {e.total_impulse_ns:.0f} N s, {e.burn_time_s:.2f} s, "
              f"propellant {_fmt(e.propellant_mass_kg, ' kg', '{:.3f}')}, total {_fmt(e.total_mass_kg, ' kg', '{:.3f}')}")
    return 0
