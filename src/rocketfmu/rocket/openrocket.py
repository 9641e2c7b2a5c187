"""OpenRocket designs (.ork) imported as rocket TOML files.

An .ork is a zip holding ``rocket.ork``, XML of OpenRocket 1.x to 24.x (file versions 1.0-1.10;
a plain or gzipped XML file is read too).  Tested on file versions 1.6 (OpenRocket 13.05: PSAS
LV2.3), 1.9 (OpenRocket 23.09's layout) and 1.10 (OpenRocket 24.12: its own example designs); a
newer file version or OpenRocket release is read with a warning.  The package index's
``openrocket-python-parser`` (0.5.1) reads only a few fields of a few components and searches
nested elements, so this reader walks the XML itself with the standard library's ElementTree.

What becomes what:

- geometry: nose cone, body tubes and transitions (radii "auto" resolved), trapezoidal fin sets,
  free-form fin sets (as the trapezoid of the same root chord, span and area), elliptical fin sets
  (likewise), launch lugs and rail buttons, each with its finish's roughness; internal
  components (couplers, rings, bulkheads, mass components...) weigh but do not fly;
- masses: each component's mass from its material and size (tubes, shells, fins with their tabs
  and fillets, plates) or its mass override, and its CG, summed per stage; a stage's override (mass and CG,
  with or without subcomponents) replaces its sum, as OpenRocket does;
- stages: one [[stage]] per OpenRocket stage, bottom first, each with its masses, the stack's
  aft end once the stages below are spent (``geometry_length_m``: the upper stack's own drag), and
  the delays between burnout, separation and the next ignition from OpenRocket's separation and
  ignition events;
- each stage's motor in the chosen configuration (default: the design's default; chosen by id,
  unique id prefix, name or motor designation) by designation and delay; its thrust curve from
  ``--motor`` (one per stage), a .eng/.rse file of that designation next to the design, or the
  motor library's file of its manufacturer and designation (written as ``motor = "..."``;
  docs/motors.md); the first motor's position and length for the CG;
- recovery: parachutes' CdA = Cd pi D^2 / 4 (Cd "auto" is OpenRocket's 0.8), the first at apogee
  (+ delay) as the drogue, one deployed at an altitude as the main;
- launch conditions of the chosen simulation (default: the first using that configuration): rod
  length, angle (OpenRocket's is from the vertical) and direction as the heading (launch
  azimuth), the average wind's speed and the direction it blows from, site altitude,
  latitude/longitude, and an extended-ISA atmosphere's ground temperature and pressure.

Whatever is not modelled is named in a warning, never dropped silently.
"""

from __future__ import annotations

import math
import zipfile
from dataclasses import dataclass, field
from pathlib import Path
from xml.etree import ElementTree as ET

from ..aero.geometry import FINISH_ROUGHNESS_M, NOSE_SHAPES, FinSet, Geometry, Nose, Protuberance, Section
from ..core.errors import ConfigError, DataFileError, warn
from ..environment.geodesy import format_lat_lon

#: OpenRocket's default parachute drag coefficient (its "auto").
OR_PARACHUTE_CD = 0.8

#: The .ork file versions the tests read, with the OpenRocket release that wrote each:
#: tests/acceptance/test_openrocket_import.py (1.6), test_multistage_ork.py (1.9, 23.09's layout),
#: test_ork_friction.py (1.6 and 1.10, OpenRocket 24.12's example designs).
TESTED_FILE_VERSIONS = {"1.6": "OpenRocket 13.05", "1.9": "OpenRocket 23.09", "1.10": "OpenRocket 24.12"}
#: The newest of them: a newer file version or OpenRocket release is read with a warning.
NEWEST_TESTED_FILE_VERSION = (1, 10)
NEWEST_TESTED_OPENROCKET = (24, 12)
#: OpenRocket's default wind direction (where it blows from, deg clockwise from north: east), in
#: files that do not store one (before file version 1.10) and fixed along its +x axis (east) in
#: OpenRocket 14 and older (SimulationOptions, PinkNoiseWindModel: direction pi/2).
OR_DEFAULT_WIND_FROM_DEG = 90.0


def read_ork_xml(path: Path) -> ET.Element:
    raw = path.read_bytes()
    if raw[:2] == b"PK":
        try:
            with zipfile.ZipFile(path) as z:
                name = next((n for n in z.namelist() if n.endswith(".ork") or n.endswith(".xml")), None)
                if name is None:
                    raise DataFileError(path, "an .ork zip without its rocket.ork XML")
                raw = z.read(name)
        except zipfile.BadZipFile as exc:
            raise DataFileError(path, f"a damaged .ork zip ({exc})") from None
    elif raw[:2] == b"\x1f\x8b":
        import gzip

        raw = gzip.decompress(raw)
    try:
        root = ET.fromstring(raw)
    except ET.ParseError as exc:
        raise DataFileError(path, f"not OpenRocket XML ({exc})") from None
    if root.tag != "openrocket" or root.find("rocket") is None:
        raise DataFileError(path, "not an OpenRocket design: no <openrocket><rocket>")
    return root


def _f(el, tag, default=None):
    x = el.find(tag)
    if x is None or x.text is None:
        return default
    t = x.text.strip()
    if t.lower().startswith("auto"):
        return "auto"
    try:
        return float(t)
    except ValueError:
        return default


def _t(el, tag, default=""):
    x = el.find(tag)
    return x.text.strip() if x is not None and x.text else default


def _version_tuple(text: str | None) -> tuple[int, int] | None:
    """'1.10' -> (1, 10); '24.12', '23.09.beta.01', '12.03dev' -> (24, 12), (23, 9), (12, 3)."""
    import re

    m = re.match(r"\s*(\d+)\.(\d+)", text or "")
    return (int(m.group(1)), int(m.group(2))) if m else None


def file_version(root: ET.Element) -> tuple[tuple[int, int] | None, str, str]:
    """The design's file version as (major, minor) (None when absent), as written, and its creator
    ('OpenRocket 24.12'; '' when absent): the attributes of <openrocket>."""
    v = root.get("version") or ""
    return _version_tuple(v), v, root.get("creator") or ""


def check_version(root: ET.Element, path: Path) -> None:
    """Warn when the design was written by a newer file version or OpenRocket release than tested."""
    v, text, creator = file_version(root)
    release = _version_tuple(creator.replace("OpenRocket", "", 1)) if creator.startswith("OpenRocket") else None
    newer_file = v is not None and v > NEWEST_TESTED_FILE_VERSION
    newer_release = release is not None and release[0] >= 12 and release > NEWEST_TESTED_OPENROCKET
    if newer_file or newer_release:
        tested = ", ".join(f"{k} ({w})" for k, w in TESTED_FILE_VERSIONS.items())
        warn(f"{path}: file version {text or '?'} written by {creator or 'an unknown program'} is newer than "
             f"the versions tested ({tested}); it is read as far as its elements are known: check the "
             f"imported rocket")


@dataclass
class MotorConfiguration:
    """One of the design's motor (flight) configurations: its id, its name ('' when OpenRocket
    names it after its motors), whether it is the design's default, and its motors per stage,
    bottom (first to burn) first: (stage name, [designation with delay, ...])."""

    id: str
    name: str
    default: bool
    motors: list

    def motors_text(self) -> str:
        parts = [f"{', '.join(m) or 'no motor'}" + (f" ({st})" if len(self.motors) > 1 else "")
                 for st, m in self.motors]
        return " + ".join(parts) if parts else "no motor"

    def designations(self) -> set:
        """Lower-case designations, with and without their delay ('n2500', 'n2500-0')."""
        out = set()
        for _, ms in self.motors:
            for m in ms:
                out.add(m.lower())
                out.add(m.lower().rsplit("-", 1)[0])
        return out


def configurations(root: ET.Element) -> list[MotorConfiguration]:
    """The design's motor configurations in file order, each with its motors per stage."""
    rocket = root.find("rocket")
    subs = rocket.find("subcomponents")
    stages = subs.findall("stage") if subs is not None else []
    out = []
    for c in rocket.findall("motorconfiguration"):
        cid = c.get("configid") or ""
        per_stage = []
        for k, st in enumerate(reversed(stages)):  # bottom first
            ms = []
            for mm in st.iter("motormount"):
                for mo in mm.findall("motor"):
                    if mo.get("configid") == cid and _t(mo, "designation"):
                        delay = _t(mo, "delay")
                        d = _delay_s(delay)
                        ms.append(_t(mo, "designation") + (f"-{d:g}" if d is not None else
                                                            "-P" if delay.lower() in ("none", "p") else ""))
            per_stage.append((_t(st, "name", f"stage {k + 1}"), ms))
        # the name is a <name> child (RocketSaver, 13.05 and 24.12 alike)
        out.append(MotorConfiguration(cid, _t(c, "name") or c.get("name") or "", c.get("default") == "true",
                                      per_stage))
    return out


def short_ids(configs: list[MotorConfiguration]) -> dict:
    """Each configuration's shortest unique id prefix of at least 8 characters."""
    out = {}
    for c in configs:
        n = min(8, len(c.id))
        while n < len(c.id) and any(o is not c and o.id.startswith(c.id[:n]) for o in configs):
            n += 1
        out[c.id] = c.id[:n]
    return out


def describe_configuration(c: MotorConfiguration, short: dict) -> str:
    return (f"{short.get(c.id, c.id)}" + (f" {c.name!r}" if c.name else "") + f" ({c.motors_text()}"
            + (", the default)" if c.default else ")"))


def resolve_config(configs: list[MotorConfiguration], spec: str, path: Path) -> str:
    """The id of the configuration that spec names: its full id, its name, a motor designation
    (with or without its delay, any case) that only one configuration flies, or a unique id prefix."""
    short = short_ids(configs)
    listing = "; ".join(describe_configuration(c, short) for c in configs) or "none"
    key = spec.strip()
    for test in (lambda c: c.id == key, lambda c: c.name and c.name == key,
                 lambda c: key.lower() in c.designations(), lambda c: c.id.lower().startswith(key.lower())):
        match = [c for c in configs if test(c)]
        if len(match) == 1:
            return match[0].id
        if len(match) > 1:
            raise ConfigError(f"--config {spec!r} matches {len(match)} motor configurations of {path.name}: "
                              + "; ".join(describe_configuration(c, short) for c in match)
                              + "; give more of the id")
    raise ConfigError(f"--config {spec!r}: {path.name} has no such motor configuration (give an id prefix, a name "
                      f"or a motor designation); it has: {listing}")


@dataclass
class StoredSimulation:
    """A simulation saved in the design: its name, configuration id, <conditions> element and
    OpenRocket's summary of its flight (<flightdata> attributes in SI: maxaltitude m,
    maxvelocity m/s, ...; empty when saved without results)."""

    name: str
    config_id: str
    conditions: ET.Element | None
    summary: dict
    element: ET.Element


def simulations(root: ET.Element) -> list[StoredSimulation]:
    sims = root.find("simulations")
    out = []
    for sim in (sims.findall("simulation") if sims is not None else []):
        cond = sim.find("conditions")
        fd = sim.find("flightdata")
        summary = {}
        for k, v in (fd.attrib.items() if fd is not None else ()):
            try:
                summary[k] = float(v)
            except ValueError:
                pass
        out.append(StoredSimulation(_t(sim, "name"), _t(cond, "configid") if cond is not None else "", cond,
                                    summary, sim))
    return out


def select_simulation(sims: list[StoredSimulation], name: str, path: Path) -> StoredSimulation:
    """The simulation called name (exactly, else the one equal but for case and spaces)."""
    for test in (lambda s: s.name == name, lambda s: s.name.strip().lower() == name.strip().lower()):
        match = [s for s in sims if test(s)]
        if match:
            return match[0]
    raise ConfigError(f"--simulation {name!r}: {path.name} has "
                      + (f"the simulations {', '.join(repr(s.name) for s in sims)}" if sims else "no simulation"))


def launch_conditions(sim: StoredSimulation, version: tuple | None) -> tuple[dict, list, list]:
    """The [launch] values of a stored simulation's conditions, what of them is not flown, and what
    was assumed.  Returns (launch dict, not flown, assumed).

    OpenRocket's file (SimulationConditionsHandler, OpenRocketSaver): launchrodangle from the
    vertical and launchroddirection in degrees, the wind's direction d in radians clockwise from
    north (x east, y north); OpenRocket adds speed (sin d, cos d) to the rocket's velocity to get
    its airspeed (PinkNoiseWindModel, AbstractEulerStepper), so the air moves towards d + 180 deg:
    d is where the wind blows from.  launchintowind points the rod at d
    (SimulationOptions.getLaunchRodDirection).  Before file version 1.7
    (OpenRocket 14 and older) the rod direction is measured from the wind, which blows from +x
    (east): 0 = into the wind, so the azimuth is 90 deg - direction (RK4SimulationStepper 13.05).
    A negative rod angle leans the rod the other way (with the wind)."""
    cond = sim.conditions
    out: dict = {"simulation": sim.name}
    dropped, assumed = [], []
    if cond is None:
        return out, dropped, assumed
    legacy = version is not None and version < (1, 7)

    def num(el, tag):
        v = _f(el, tag, None) if el is not None else None
        return v if isinstance(v, float) and math.isfinite(v) else None

    rail = num(cond, "launchrodlength")
    if rail is not None:
        out["rail_length_m"] = rail
    # the wind: the <wind model="average"> table of 24.x, else the legacy elements
    avg = next((w for w in cond.findall("wind") if w.get("model") == "average"), None)
    speed, wdir = num(avg, "speed"), num(avg, "direction")
    speed = speed if speed is not None else num(cond, "windaverage")
    wdir = wdir if wdir is not None else num(cond, "winddirection")
    turb = num(cond, "windturbulence")
    sd = num(avg, "standarddeviation") if avg is not None else None
    if _t(cond, "windmodeltype").lower() in ("multilevel", "multi-level", "multi_level"):
        ml = next((w for w in cond.findall("wind") if w.get("model") == "multilevel"), None)
        levels = []
        for lv in (ml.findall("windlevel") if ml is not None else []):
            try:
                levels.append((float(lv.get("altitude")), float(lv.get("speed")), float(lv.get("direction")),
                               float(lv.get("standarddeviation", "0"))))
            except (TypeError, ValueError):
                continue
        if levels:
            levels.sort()
            _, speed, wdir, sd = levels[0]
            turb = None
            if len(levels) > 1:
                dropped.append(f"the multi-level wind ({len(levels)} levels up to {levels[-1][0]:g} m "
                               f"{ml.get('altituderef', '')}): flown as its lowest level's constant wind")
    if speed is not None and speed < 0:  # OpenRocket reverses a negative average wind
        speed, wdir = -speed, (wdir if wdir is not None else math.radians(OR_DEFAULT_WIND_FROM_DEG)) + math.pi
    wind_from = None
    if speed is not None:
        out["wind_speed_m_s"] = speed
        if legacy:
            wind_from = OR_DEFAULT_WIND_FROM_DEG
        elif wdir is not None:
            wind_from = math.degrees(wdir) % 360.0
        else:
            wind_from = OR_DEFAULT_WIND_FROM_DEG
            if speed > 0:
                assumed.append(f"the wind's direction is not in the file (before file version 1.10): from "
                               f"{OR_DEFAULT_WIND_FROM_DEG:g} deg (east), OpenRocket's default")
        if speed > 0:
            out["wind_direction_deg"] = round(wind_from, 9) % 360.0
            intensity = turb if turb is not None else (sd / speed if sd is not None else None)
            if intensity is not None and intensity > 0:
                dropped.append(f"wind turbulence {intensity * 100:.0f} % (a constant {speed:g} m/s wind flies)")
    # the rod's tilt and azimuth
    angle = num(cond, "launchrodangle")
    direction = num(cond, "launchroddirection")
    into = _t(cond, "launchintowind").lower() == "true"
    if legacy:
        heading = (90.0 - (direction or 0.0)) % 360.0
    elif into and wind_from is not None:
        heading = wind_from
    elif into:
        heading = OR_DEFAULT_WIND_FROM_DEG
    else:
        heading = direction % 360.0 if direction is not None else None
    if angle is not None:
        if angle < 0 and heading is not None:
            heading = (heading + 180.0) % 360.0
        out["angle_deg"] = 90.0 - abs(angle)
    if heading is not None:
        out["heading_deg"] = round(heading, 9) % 360.0
    for key, tag in (("site_elevation_m", "launchaltitude"), ("latitude_deg", "launchlatitude"),
                     ("longitude_deg", "launchlongitude")):
        v = num(cond, tag)
        if v is not None:
            out[key] = v
    atm = cond.find("atmosphere")
    if atm is not None and atm.get("model") == "extendedisa":
        t, p = num(atm, "basetemperature"), num(atm, "basepressure")
        if t is not None and p is not None:
            out["ground_temperature_k"], out["ground_pressure_pa"] = t, p
        else:
            dropped.append("the extended-ISA atmosphere without its base temperature and pressure (US 1976 flies)")
    elif atm is not None and atm.get("model") not in (None, "isa"):
        dropped.append(f"atmosphere model {atm.get('model')!r} (US 1976 flies)")
    return out, dropped, assumed


@dataclass
class _Mass:
    mass: float = 0.0
    moment: float = 0.0  # kg m (about the nose tip)

    def add(self, m, x):
        self.mass += m
        self.moment += m * x

    @property
    def cg(self):
        return self.moment / self.mass if self.mass > 0 else 0.0


@dataclass
class Imported:
    """What the importer found, for the TOML writer."""

    name: str
    geometry: Geometry
    structure_mass_kg: float
    cg_m: float
    motor_designation: str | None
    motor_delay: str | None
    motor_position_m: float | None
    motor_length_m: float | None
    recovery: dict
    launch: dict
    skipped: list = field(default_factory=list)
    #: Per stage, bottom (first to burn) first: ImportedStage.  One for a single-stage design.
    stages: list = field(default_factory=list)
    #: The design's own simulation of this configuration with its flight data, if it stored one.
    stored: "StoredFlight | None" = None


@dataclass
class ImportedStage:
    """One OpenRocket stage as our [[stage]]: its name; structure mass (kg) and CG (m from the nose
    tip); the stack's aft end when it is the bottom (m from the nose tip); its motor (designation,
    delay, aft end and length, m); and, for all but the top stage, the delays from its burnout to
    separation and from separation to the next stage's ignition (s), from OpenRocket's separation
    and ignition events."""

    name: str
    mass_kg: float
    cg_m: float
    aft_m: float
    motor: dict
    separation_delay_s: float | None = None
    ignition_delay_s: float | None = None


def _material_density(el) -> tuple[str, float]:
    m = el.find("material")
    if m is None:
        return "bulk", 0.0
    try:
        return m.get("type", "bulk"), float(m.get("density", "0"))
    except ValueError:
        return "bulk", 0.0


def _position(el, parent_x, parent_len, own_len, prev_end):
    """Absolute fore position (m from the nose tip) of a component placed in its parent."""
    p = el.find("position")
    if p is None:
        p = el.find("axialoffset")  # OpenRocket 22+ writes <axialoffset method="...">
    kind = (p.get("type") or p.get("method") or "top") if p is not None else "top"
    off = float(p.text) if p is not None and p.text else 0.0
    if kind == "top":
        return parent_x + off
    if kind == "bottom":
        return parent_x + parent_len - own_len + off
    if kind == "middle":
        return parent_x + (parent_len - own_len) / 2 + off
    if kind == "after":
        return prev_end + off
    if kind == "absolute":
        return off
    return parent_x + off


def import_ork(path: str | Path, config: str | None = None, simulation: str | None = None) -> Imported:
    """The design at path, its motor configuration config (id, unique id prefix, name or motor
    designation; default: the design's) and the launch conditions of its stored simulation
    called simulation (default: the first of that configuration, whose configuration it
    also picks when config is not given)."""
    path = Path(path)
    root = read_ork_xml(path)
    check_version(root, path)
    version = file_version(root)[0]
    rocket = root.find("rocket")
    name = _t(rocket, "name", path.stem) or path.stem
    configs = configurations(root)
    sims = simulations(root)
    chosen_sim = select_simulation(sims, simulation, path) if simulation is not None else None
    config_id = None
    if config is not None:
        config_id = resolve_config(configs, config, path)
        if chosen_sim is not None and chosen_sim.config_id and chosen_sim.config_id != config_id:
            short = short_ids(configs)
            theirs = next((c for c in configs if c.id == chosen_sim.config_id), None)
            raise ConfigError(f"--simulation {simulation!r} flies motor configuration "
                              f"{describe_configuration(theirs, short) if theirs else chosen_sim.config_id}, not "
                              f"--config {config!r}; give one of them, or both naming the same configuration")
    elif chosen_sim is not None and any(c.id == chosen_sim.config_id for c in configs):
        config_id = chosen_sim.config_id
    elif configs:
        config_id = next((c.id for c in configs if c.default), configs[0].id)
    if chosen_sim is None:
        chosen_sim = next((s for s in sims if s.conditions is not None
                           and (config_id is None or s.config_id in (config_id, ""))), None)
    stages = rocket.find("subcomponents").findall("stage") if rocket.find("subcomponents") is not None else []
    if not stages:
        raise DataFileError(path, "the design has no stage")

    nose = None
    sections: list[Section] = []
    fins: list[FinSet] = []
    prot: list[Protuberance] = []
    skipped: list[str] = []
    recovery_devices = []
    motor = {}
    total = _Mass()
    x_cursor = 0.0
    last_radius = None
    roughness = FINISH_ROUGHNESS_M["normal"]

    def finish_of(el):
        return FINISH_ROUGHNESS_M.get(_t(el, "finish", "normal").lower(), FINISH_ROUGHNESS_M["normal"])

    found = []  # (stage element, its mass, its motor, its aft end), top stage first as in the file
    spent_chutes = []  # parachutes of the lower stages: they come down with the spent stages
    for stage in stages:
        stage_mass = _Mass()
        motor = {}
        chutes_before = len(recovery_devices)
        subs = stage.find("subcomponents")
        children = list(subs) if subs is not None else []
        for comp in children:
            tag = comp.tag
            length = _f(comp, "length", 0.0)
            length = 0.0 if length == "auto" else length
            x0 = x_cursor
            typ, dens = _material_density(comp)
            thick = _f(comp, "thickness", 0.0) or 0.0
            if tag == "nosecone":
                r = _f(comp, "aftradius", 0.0)
                r = (last_radius or 0.05) if r == "auto" else r
                shape = _t(comp, "shape", "ogive").lower()
                if shape not in NOSE_SHAPES:
                    warn(f"{path}: nose shape {shape!r} flown as an ogive")
                    shape = "ogive"
                param = _f(comp, "shapeparameter", 1.0)
                nose = Nose(shape, length, 2 * r, param if isinstance(param, float) else 1.0, finish_of(comp))
                from ..aero.geometry import nose_wetted_area_and_volume
                area, _ = nose_wetted_area_and_volume(nose)
                m = area * thick * dens
                _add(comp, m, x0 + 0.6 * length, stage_mass, x0)  # a shell's CG, ~0.6 L behind the tip
                last_radius = r
                x_cursor += length
            elif tag in ("bodytube", "transition"):
                if tag == "bodytube":
                    r = _f(comp, "radius", "auto")
                    r0 = r1 = (last_radius or 0.05) if r == "auto" else r
                else:
                    f0, f1 = _f(comp, "foreradius", "auto"), _f(comp, "aftradius", "auto")
                    r0 = (last_radius or 0.05) if f0 == "auto" else f0
                    r1 = r0 if f1 == "auto" else f1
                    if _t(comp, "shape", "conical").lower() != "conical":
                        skipped.append(f"transition {_t(comp, 'name')!r} shape {_t(comp, 'shape')} flown as conical")
                sections.append(Section(length, 2 * r0, 2 * r1, roughness_m=finish_of(comp)))
                area = math.pi * (r0 + r1) * math.hypot(length, r1 - r0)
                _add(comp, area * thick * dens, x0 + length / 2, stage_mass, x0)
                last_radius = r1
                x_cursor += length
            else:
                skipped.append(f"{tag} {_t(comp, 'name')!r} (not a body component)")
                continue
            _children(comp, x0, length, r1 if tag != "nosecone" else r, fins, prot, recovery_devices, motor,
                      stage_mass, skipped, config_id, path)
        ov = stage.find("overridemass")
        if ov is not None and ov.text:
            cg = _f(stage, "overridecg", None)
            m = float(ov.text)
            if cg is None or cg == "auto":
                cg = stage_mass.cg
            stage_mass = _Mass()
            stage_mass.add(m, cg)
        total.add(stage_mass.mass, stage_mass.cg)
        if found:  # not the top stage, the one that flies on to apogee
            spent_chutes += [(d, _t(stage, "name", "a lower stage")) for d in recovery_devices[chutes_before:]]
            del recovery_devices[chutes_before:]
        found.append((stage, stage_mass, motor, x_cursor))
    if nose is None:
        raise DataFileError(path, "the design has no nose cone: the drag build-up needs one")
    ours = _stages(found, config_id, path)  # bottom first
    motor = ours[0].motor  # the first to burn: the motor of the liftoff CG and margins
    g = Geometry(nose, tuple(sections), tuple(fins), tuple(prot), roughness, total.cg,
                 motor.get("aft"), motor.get("length"))
    if spent_chutes:
        warn(f"{path}: " + ", ".join(f"parachute {d['name']!r} of {st!r}" for d, st in spent_chutes)
             + ": it comes down with its spent stage, which the flight does not follow (the recovery is the top "
               "stage's)")
    rec = _recovery(recovery_devices)
    launch, not_flown, assumed = launch_conditions(chosen_sim, version) if chosen_sim is not None else ({}, [], [])
    # One warning of all that is approximated or not flown: the components, then the launch conditions.
    parts = []
    if skipped:
        parts.append("approximated or not flown (their masses count): " + "; ".join(skipped[:8])
                     + (f" ... ({len(skipped)} in all)" if len(skipped) > 8 else ""))
    if not_flown or assumed:
        parts.append(f"launch conditions of simulation {chosen_sim.name!r}: "
                     + "; ".join([f"not flown: {d}" for d in not_flown] + [f"assumed: {a}" for a in assumed]))
    if parts:
        warn(f"{path}: " + " | ".join(parts))
    return Imported(name, g, total.mass, total.cg, motor.get("designation"), motor.get("delay"), motor.get("aft"),
                    motor.get("length"), rec, launch, skipped, ours,
                    stored_flight(root, config_id, chosen_sim.name if chosen_sim is not None else None))


def _configured(el, tag: str, config_id):
    """The per-configuration element (e.g. separationconfiguration) of config_id, else el itself
    (OpenRocket writes the default's values directly in the component)."""
    if config_id is not None:
        for c in el.findall(tag):
            if c.get("configid") == config_id:
                return c
    return el


def _delay_s(text) -> float | None:
    """A motor's ejection delay ('6', '6.0'); None for a plugged motor ('P', 'None', empty)."""
    try:
        return float(text)
    except (TypeError, ValueError):
        return None


def _stages(found, config_id, path) -> list:
    """OpenRocket's stages (top first) as ours (bottom first), with the burnout-to-separation and
    separation-to-ignition delays our stage schedule has.

    OpenRocket fires events: a booster separates at the upper stage's ignition (its default,
    'upperignition'), at its own burnout or ejection charge, plus a separation delay; the upper
    motor ignites 'automatically' at the booster's ejection charge (burnout + the booster motor's
    delay), or at its burnout, plus an ignition delay.  Both times are measured from the
    booster's burnout here; an upper stage that would ignite before separating (hot staging)
    separates at its ignition, with a warning."""
    out = []
    n = len(found)
    for i, (st, mass, motor, aft) in enumerate(found):
        out.append(ImportedStage(_t(st, "name", f"stage {i + 1}"), mass.mass, mass.cg, aft, motor))
    out.reverse()
    for k in range(n - 1):
        low, up = out[k], out[k + 1]
        st = found[n - 1 - k][0]
        sep = _configured(st, "separationconfiguration", config_id)
        event = _t(sep, "separationevent", "upperignition").lower().replace("_", "")
        sep_delay = _f(sep, "separationdelay", 0.0)
        sep_delay = sep_delay if isinstance(sep_delay, float) else 0.0
        ign_event = (up.motor.get("ignition_event") or "automatic").lower().replace("_", "")
        ign_delay = up.motor.get("ignition_delay") or 0.0
        eject = _delay_s(low.motor.get("delay"))
        if ign_event == "burnout":
            t_ign = ign_delay
        elif ign_event in ("automatic", "ejectioncharge", "ejection"):
            if eject is None:
                warn(f"{path}: stage {up.name!r} ignites at the ejection charge of {low.name!r}, whose motor "
                     f"{low.motor.get('designation')} is plugged; flown as ignition at its burnout")
                eject = 0.0
            t_ign = eject + ign_delay
        else:
            warn(f"{path}: stage {up.name!r} ignition event {ign_event!r} is not modelled; flown as ignition at "
                 f"the burnout of {low.name!r} + {ign_delay:g} s")
            t_ign = ign_delay
        if event == "burnout":
            t_sep = sep_delay
        elif event == "ejection":
            t_sep = (eject or 0.0) + sep_delay
        elif event == "upperignition":
            t_sep = t_ign + sep_delay
        else:
            warn(f"{path}: stage {low.name!r} separation event {event!r} is not modelled; flown as separation "
                 f"at the upper stage's ignition")
            t_sep = t_ign
        if t_sep > t_ign + 1e-9:
            warn(f"{path}: stage {up.name!r} ignites {t_sep - t_ign:.2f} s before {low.name!r} separates (hot "
                 f"staging); flown with the separation at the ignition")
            t_sep = t_ign
        low.separation_delay_s, low.ignition_delay_s = t_sep, t_ign - t_sep
    return out


def _add(comp, m, x, acc: _Mass, fore: float | None = None):
    """A component's mass (its override when set) at its CG x (m from the nose tip; its override,
    which OpenRocket measures from the component's fore end, when set)."""
    ov = comp.find("overridemass")
    if ov is not None and ov.text:
        m = float(ov.text)
    cg = comp.find("overridecg")
    if cg is not None and cg.text and fore is not None:
        try:
            x = fore + float(cg.text)
        except ValueError:
            pass
    acc.add(m, x)


def _fin_tab(c, root: float, thickness: float, density: float, count: int) -> tuple[float, float]:
    """The mass (kg) of a fin set's tabs and their CG (m behind the root's leading edge).

    OpenRocket (FinSet.calculateCM; 13.05's getComponentVolume likewise): each tab is a
    tablength x tabheight plate of the fin's thickness and material below the root (on a body
    tube), placed by <tabposition relativeto="front|center|end"> (or top|middle|bottom)
    from the root's leading edge, middle or trailing edge."""
    h, length = _f(c, "tabheight", 0.0), _f(c, "tablength", 0.0)
    if not (isinstance(h, float) and isinstance(length, float)) or h <= 0 or length <= 0:
        return 0.0, 0.0
    length = min(length, root)  # OpenRocket trims a tab to the root (validateFinTabLength)
    p = c.find("tabposition")
    off = 0.0
    kind = "center"
    if p is not None:
        kind = (p.get("relativeto") or "center").lower()
        try:
            off = float(p.text)
        except (TypeError, ValueError):
            off = 0.0
    if kind in ("front", "top"):
        fore = off
    elif kind in ("end", "bottom"):
        fore = root - length + off
    else:
        fore = (root - length) / 2 + off
    fore = min(max(fore, 0.0), root - length)
    return count * length * h * thickness * density, fore + length / 2


def _fin_fillets(c, root: float, body_radius: float, count: int) -> float:
    """The mass (kg) of a fin set's fillets: OpenRocket's FinSet.calculateFilletCrossSection, a
    concave fillet of radius rf tangent to the fin and a body of radius rb, on both sides of each
    fin: A = 2 (tan(b) rf^2 / 2 - b rf^2 / 2 - a rb^2 / 2), a = asin(rf / (rf + rb)),
    b = acos(rf / (rf + rb)), along the root chord, of the fillet material's density."""
    rf = _f(c, "filletradius", 0.0)
    if not isinstance(rf, float) or rf <= 0 or not body_radius or body_radius <= 0:
        return 0.0
    m = c.find("filletmaterial")
    try:
        dens = float(m.get("density", "0")) if m is not None else 0.0
    except ValueError:
        dens = 0.0
    hyp = rf + body_radius
    a, b = math.asin(rf / hyp), math.acos(rf / hyp)
    area = 2 * (math.tan(b) * rf * rf / 2 - b * rf * rf / 2 - a * body_radius * body_radius / 2)
    return count * max(area, 0.0) * root * dens


def _children(parent, px, plen, pr, fins, prot, recovery, motor, acc, skipped, config_id, path):
    subs = parent.find("subcomponents")
    mm = parent.find("motormount")
    if mm is not None:
        for mo in mm.findall("motor"):
            if config_id is None or mo.get("configid") == config_id:
                length = _f(mo, "length", 0.0) or 0.0
                overhang = _f(mm, "overhang", 0.0) or 0.0
                ign = _configured(mm, "ignitionconfiguration", config_id)
                if ign is mm and mo.find("ignitionevent") is not None:  # OpenRocket 1.x: in the motor
                    ign = mo
                delay = _f(ign, "ignitiondelay", 0.0)
                motor.update(designation=_t(mo, "designation") or None, delay=_t(mo, "delay") or None,
                             length=length, aft=px + plen + overhang,
                             manufacturer=_t(mo, "manufacturer"),
                             ignition_event=_t(ign, "ignitionevent", "automatic"),
                             ignition_delay=delay if isinstance(delay, float) else 0.0)
                break
    if subs is None:
        return
    prev_end = px
    for c in subs:
        tag = c.tag
        typ, dens = _material_density(c)
        name = _t(c, "name", tag)
        if tag in ("trapezoidfinset", "freeformfinset", "ellipticalfinset"):
            n = int(_f(c, "fincount", 3) or 3)
            t = _f(c, "thickness", 0.003) or 0.003
            cs = _t(c, "crosssection", "square").lower()
            cs = cs if cs in ("square", "rounded", "airfoil") else "square"
            if tag == "trapezoidfinset":
                root, tip = _f(c, "rootchord", 0.1), _f(c, "tipchord", 0.0)
                span, sweep = _f(c, "height", 0.05), _f(c, "sweeplength", 0.0)
            elif tag == "ellipticalfinset":
                root, span = _f(c, "rootchord", 0.1), _f(c, "height", 0.05)
                tip, sweep = (math.pi / 2 - 1) * root, 0.25 * root  # trapezoid of the ellipse's area
                skipped.append(f"elliptical fin set {name!r} flown as a trapezoid of its area")
            else:
                pts = [(float(p.get("x")), float(p.get("y"))) for p in c.iter("point")]
                xs, ys = [p[0] for p in pts], [p[1] for p in pts]
                root = max(xs) - min(xs)
                span = max(ys) if ys else 0.0
                area = 0.5 * abs(sum(pts[i][0] * pts[i - 1][1] - pts[i - 1][0] * pts[i][1] for i in range(len(pts))))
                tip = max(0.0, 2 * area / span - root) if span > 0 else 0.0
                top = [p for p in pts if p[1] >= span - 1e-9]
                sweep = min(p[0] for p in top) - min(xs) if top else 0.0
                skipped.append(f"free-form fin set {name!r} flown as the trapezoid of its root, span and area")
            x = _position(c, px, plen, root, prev_end)
            planform = 0.5 * (root + tip) * span * t * dens * n
            tab_m, tab_x = _fin_tab(c, root, t, dens, n)
            fillet_m = _fin_fillets(c, root, pr, n)  # along the root, CG at its middle
            fins_m = planform + tab_m + fillet_m
            fins_x = (((planform + fillet_m) * (x + root / 2) + tab_m * (x + tab_x)) / fins_m if fins_m > 0
                      else x + root / 2)
            if tag == "trapezoidfinset" and fins:
                last = fins[-1]
                same = (abs(last.position_m - x) < 1e-9 and last.root_chord_m == root and last.span_m == span
                        and last.tip_chord_m == tip)
                if same:  # OpenRocket users often stack single fins: one set of their count
                    fins[-1] = FinSet(last.count + n, root, tip, span, sweep, t, x, cs, last.roughness_m)
                    _add(c, fins_m, fins_x, acc, x)
                    prev_end = x + root
                    continue
            fins.append(FinSet(n, root, tip, span, sweep, t, x, cs,
                               FINISH_ROUGHNESS_M.get(_t(c, "finish", "normal").lower())))
            _add(c, fins_m, fins_x, acc, x)
            prev_end = x + root
        elif tag == "launchlug":
            r = _f(c, "radius", 0.005) or 0.005
            length = _f(c, "length", 0.05) or 0.05
            x = _position(c, px, plen, length, prev_end)
            t = _f(c, "thickness", 0.001) or 0.001
            prot.append(Protuberance("lug", int(_f(c, "instancecount", 1) or 1), length, 2 * r, 2 * r, t))
            _add(c, 2 * math.pi * r * length * t * dens, x + length / 2, acc, x)
            prev_end = x + length
        elif tag == "railbutton":
            d = _f(c, "outerdiameter", 0.01) or 0.01
            h = _f(c, "height", 0.01) or 0.01
            x = _position(c, px, plen, d, prev_end)
            prot.append(Protuberance("buttons", int(_f(c, "instancecount", 2) or 2), d, h, d))
            _add(c, math.pi / 4 * d * d * h * dens * 0.5, x, acc)
        elif tag == "parachute":
            dia = _f(c, "diameter", 0.5) or 0.5
            cd = _f(c, "cd", "auto")
            cd = OR_PARACHUTE_CD if cd == "auto" or cd is None else cd
            recovery.append(dict(name=name, cd_area=cd * math.pi * dia * dia / 4, event=_t(c, "deployevent", "apogee"),
                                 altitude=_f(c, "deployaltitude", 0.0) or 0.0, delay=_f(c, "deploydelay", 0.0) or 0.0))
            area = math.pi * dia * dia / 4
            _add(c, area * dens if typ == "surface" else 0.0, px + plen / 2, acc)
        elif tag in ("masscomponent",):
            x = _position(c, px, plen, _f(c, "packedlength", 0.0) or 0.0, prev_end)
            _add(c, _f(c, "mass", 0.0) or 0.0, x + (_f(c, "packedlength", 0.0) or 0.0) / 2, acc, x)
        elif tag in ("tubecoupler", "innertube", "centeringring", "bulkhead", "engineblock"):
            length = _f(c, "length", 0.0) or 0.0
            x = _position(c, px, plen, length, prev_end)
            ro = _f(c, "outerradius", "auto")
            ro = pr if ro == "auto" or ro is None else ro
            if tag in ("tubecoupler", "innertube", "centeringring", "engineblock"):
                ri = _f(c, "innerradius", None)
                t = _f(c, "thickness", None)
                if ri is None or ri == "auto":
                    ri = max(0.0, ro - (t if isinstance(t, float) else 0.002))
                m = math.pi * (ro * ro - ri * ri) * length * dens
            else:
                m = math.pi * ro * ro * length * dens
            _add(c, m, x + length / 2, acc, x)
            if c.find("motormount") is not None or c.find("subcomponents") is not None:
                _children(c, x, length, ro, fins, prot, recovery, motor, acc, skipped, config_id, path)
        elif tag in ("shockcord", "streamer"):
            if tag == "streamer":
                skipped.append(f"streamer {name!r} (no drag area: not a parachute)")
            _add(c, _f(c, "mass", 0.0) or 0.0, px + plen / 2, acc)
        else:
            skipped.append(f"{tag} {name!r}")


def _recovery(devices) -> dict:
    if not devices:
        return {}
    drogue = next((d for d in devices if d["event"] in ("apogee", "ejection")), None)
    main = next((d for d in devices if d["event"] == "altitude"), None)
    out = {}
    if drogue:
        out.update(drogue_cd_area_m2=round(drogue["cd_area"], 6), drogue_delay_s=drogue["delay"])
    if main:
        out.update(main_cd_area_m2=round(main["cd_area"], 6), main_altitude_m=main["altitude"],
                   main_delay_s=main["delay"])
    others = [d for d in devices if d is not drogue and d is not main]
    if others:
        warn("parachutes not mapped onto drogue/main: " + ", ".join(f"{d['name']!r} ({d['event']})" for d in others))
    return out


@dataclass
class StoredFlight:
    """A simulation stored in the design with its flight data (OpenRocket saves them in SI):
    its name, time (s), thrust (N), total mass (kg) and the motors' mass (kg, OpenRocket 15+) or
    the propellant mass (kg, older files) where present, and its apogee (m)."""

    simulation: str
    time_s: tuple
    thrust_n: tuple
    mass_kg: tuple | None
    motor_mass_kg: tuple | None
    propellant_mass_kg: tuple | None
    max_altitude_m: float | None

    def thrust_curve(self) -> tuple[tuple, tuple]:
        """(s, N) from the first sample to one past the last with thrust, negatives clipped."""
        on = [i for i, f in enumerate(self.thrust_n) if f > 0]
        if not on:
            return (), ()
        last = min(on[-1] + 1, len(self.time_s) - 1)
        return (tuple(self.time_s[: last + 1]), tuple(max(0.0, f) for f in self.thrust_n[: last + 1]))

    def motor_masses(self, structure_mass_kg: float) -> tuple[float | None, float | None]:
        """(propellant, casing) in kg as the stored flight burnt them: the propellant column's
        first value, or the drop of the motors' mass (else of the total mass) over the burn; the
        casing is what the motors weigh after it (else liftoff mass - structure - propellant)."""
        t, _ = self.thrust_curve()
        if not t:
            return None, None
        end = len(t) - 1
        if self.propellant_mass_kg is not None:
            prop = self.propellant_mass_kg[0]
        elif self.motor_mass_kg is not None:
            prop = self.motor_mass_kg[0] - self.motor_mass_kg[end]
        elif self.mass_kg is not None:
            prop = self.mass_kg[0] - self.mass_kg[end]
        else:
            return None, None
        if self.motor_mass_kg is not None:
            casing = self.motor_mass_kg[end]
        elif self.mass_kg is not None:
            casing = max(0.0, self.mass_kg[0] - structure_mass_kg - prop)
        else:
            casing = None
        return (prop if prop > 0 else None), casing


def stored_flight(root, config_id, prefer: str | None = None) -> StoredFlight | None:
    """The first simulation of the configuration that stored Time and Thrust data (the one
    called prefer first, when it has them)."""
    sims = root.find("simulations")
    if sims is None:
        return None
    ordered = sims.findall("simulation")
    ordered.sort(key=lambda sim: _t(sim, "name") != prefer)  # stable: the preferred one first
    for sim in ordered:
        cond = sim.find("conditions")
        if cond is not None and config_id is not None and _t(cond, "configid") not in (config_id, ""):
            continue
        fd = sim.find("flightdata")
        branch = fd.find("databranch") if fd is not None else None
        if branch is None:
            continue
        names = [n.strip() for n in (branch.get("types") or "").split(",")]
        if "Time" not in names or "Thrust" not in names:
            continue
        rows = []
        for dp in branch.findall("datapoint"):
            try:
                rows.append([float(v) for v in (dp.text or "").split(",")])
            except ValueError:
                continue  # a damaged row: the rest of the data still serves
        rows = [r for r in rows if len(r) == len(names)]
        if len(rows) < 3:
            continue

        def col(name):
            if name not in names:
                return None
            i = names.index(name)
            return tuple(r[i] if math.isfinite(r[i]) else 0.0 for r in rows)

        alt = fd.get("maxaltitude")
        return StoredFlight(_t(sim, "name"), col("Time"), col("Thrust"), col("Mass"), col("Motor mass"),
                            col("Propellant mass"), float(alt) if alt else None)
    return None


def write_thrust_csv(flight: StoredFlight, out: Path) -> Path:
    """The stored flight's thrust curve as a CSV (s, N) for a [[stage]] motor_file, atomically."""
    from ..files import atomic_open

    t, f = flight.thrust_curve()
    with atomic_open(out, "w", encoding="utf-8") as fh:
        fh.write(f"# thrust of OpenRocket's stored simulation {flight.simulation!r}\ntime (s),thrust (N)\n")
        fh.writelines(f"{a!r},{b!r}\n" for a, b in zip(t, f))
    return out


def find_motor_file(design: Path, designation: str | None, manufacturer: str | None = None) -> Path | None:
    """The thrust curve of the design's motor: a .eng/.rse file next to the design whose name or
    header holds the designation, else the motor library's file of that manufacturer and
    designation (rocket/library.py; the manufacturer, when not given, is the one the design names
    for that designation).  None when neither has it (missing_motor_hint says how to get it)."""
    if not designation:
        return None
    key = designation.lower().replace("-", "")
    for f in sorted(design.parent.iterdir()):
        if f.suffix.lower() in (".eng", ".rse"):
            if key in f.name.lower().replace("-", "").replace("_", ""):
                return f
            try:
                head = f.read_text(errors="replace")[:2000].lower().replace("-", "")
            except OSError:
                continue
            if key in head:
                return f
    from .library import MotorLibrary

    if manufacturer is None:
        manufacturer = design_manufacturer(design, designation)
    name = f"{manufacturer} {designation}" if manufacturer else designation
    lib = MotorLibrary.default()
    if not lib.search(name):
        return None
    try:
        return lib.resolve(name, what=f"{design.name}'s motor").path
    except ConfigError as exc:  # several motors of that name: say which; the import then asks for --motor
        warn(str(exc))
        return None


def missing_motor_hint(design: Path, designation: str | None, manufacturer: str | None = None) -> str:
    """The end of import ork's error for a motor neither next to the design nor in the motor
    library: how to get it ('; or get it into the motor library: rocketfmu motors get "..."')."""
    if not designation:
        return ""
    from .library import MotorLibrary

    if manufacturer is None:
        manufacturer = design_manufacturer(design, designation)
    name = f"{manufacturer} {designation}" if manufacturer else designation
    return (f"; or put it in the motor library ({MotorLibrary.default().describe()}): rocketfmu motors get "
            f"\"{name}\" (offline: rocketfmu motors add FILE.eng)")


def design_manufacturer(design: Path, designation: str) -> str | None:
    """The manufacturer the design names for a motor designation (its first <motor> of it)."""
    try:
        root = read_ork_xml(design)
    except (OSError, DataFileError):
        return None
    for mo in root.iter("motor"):
        if _t(mo, "designation") == designation and _t(mo, "manufacturer"):
            return _t(mo, "manufacturer")
    return None


def library_motor_name(f: Path) -> str | None:
    """The name under which the motor library flies file f (motor = "..."), or None when f is not
    the library's choice for its name (another file of that motor wins, or f is not in it)."""
    from .library import MotorLibrary

    lib = MotorLibrary.default()
    try:
        target = Path(f).resolve()
    except OSError:
        return None
    for e in lib.entries():
        if e.path.resolve() == target:
            try:
                import warnings

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    chosen = lib.resolve(e.name)
            except ConfigError:
                return None
            return e.name if chosen.path.resolve() == target else None
    return None


def write_rocket_toml(imp: Imported, design: Path, out: Path, motor_files, propellant_mass_kg=None,
                      motor_dry_mass_kg=None) -> Path:
    """The imported design as a rocket TOML (docs/rocket-format.md), commented, written atomically.

    motor_files: one thrust-curve file per stage, bottom first (a single path for a single stage);
    propellant_mass_kg / motor_dry_mass_kg: likewise per stage (a number or None for all)."""
    import os

    import tomlkit

    from ..aero.geometry import stack_above
    from ..files import atomic_open

    def per_stage(v):
        return list(v) if isinstance(v, (list, tuple)) else [v]

    motor_files, props, drys = per_stage(motor_files), per_stage(propellant_mass_kg), per_stage(motor_dry_mass_kg)
    g = imp.geometry
    doc = tomlkit.document()
    doc.add(tomlkit.comment(f"Imported by rocketfmu from {design.name} (OpenRocket design); edit freely."))
    doc["name"] = imp.name
    doc["description"] = f"{imp.name}, imported from {design.name}"
    doc["source"] = str(design.name)
    doc["length_m"] = round(g.length_m, 6)
    launch = tomlkit.table()
    for k in ("angle_deg", "rail_length_m", "site_elevation_m", "latitude_deg", "longitude_deg", "heading_deg",
              "wind_speed_m_s", "wind_direction_deg", "ground_temperature_k", "ground_pressure_pa"):
        if k in imp.launch:
            launch[k] = round(float(imp.launch[k]), 7)
    if "heading_deg" in launch:
        launch["heading_deg"].comment("the launch azimuth (where the rod leans), deg clockwise from north")
    if "wind_direction_deg" in launch:
        launch["wind_direction_deg"].comment("where the wind blows from, deg clockwise from north")
    if imp.launch.get("simulation"):
        launch.comment(f"from the design's simulation {imp.launch['simulation']!r}")
    doc["launch"] = launch
    stages = tomlkit.aot()
    ours = imp.stages or [ImportedStage(imp.name, imp.structure_mass_kg, imp.cg_m, g.length_m,
                                        {"designation": imp.motor_designation, "delay": imp.motor_delay})]
    for k, st in enumerate(ours):
        stage = tomlkit.table()
        upper = stack_above(g, st.aft_m) if k > 0 else g
        stage["diameter_m"] = round(upper.max_diameter_m, 6)
        stage["structure_mass_kg"] = round(st.mass_kg if len(ours) > 1 else imp.structure_mass_kg, 6)
        stage["structure_mass_kg"].comment(f"{st.name!r} without its motor: the design's component masses and "
                                           f"overrides" if len(ours) > 1 else
                                           "without the motor: the design's component masses and overrides")
        f = motor_files[k] if k < len(motor_files) else None
        if f is not None:
            named = library_motor_name(f)
            key = "motor" if named else "motor_file"
            stage[key] = named or os.path.relpath(f, out.parent)
            designation = st.motor.get("designation")
            if designation:
                stage[key].comment(f"the design's motor: {designation}"
                                   + (f", delay {st.motor.get('delay')}" if st.motor.get("delay") else "")
                                   + (" (from the motor library: rocketfmu motors show)" if named else ""))
        if k < len(props) and props[k] is not None:
            stage["propellant_mass_kg"] = float(props[k])
        if k < len(drys) and drys[k] is not None:
            stage["motor_dry_mass_kg"] = float(drys[k])
        if k > 0:
            stage["geometry_length_m"] = round(st.aft_m, 6)
            stage["geometry_length_m"].comment("the stack above the spent stages ends here, m from the nose tip")
        if st.separation_delay_s is not None:
            stage["separation_delay_s"] = round(st.separation_delay_s, 6)
            stage["ignition_delay_s"] = round(st.ignition_delay_s, 6)
            stage["ignition_delay_s"].comment("from the design's separation and ignition events")
        stages.append(stage)
    geo = tomlkit.table()
    geo["roughness_m"] = g.roughness_m
    geo["cg_m"] = round(imp.cg_m, 6)
    geo["cg_m"].comment("the rocket without its motor(s), m from the nose tip")
    if imp.motor_position_m is not None:
        geo["motor_position_m"] = round(imp.motor_position_m, 6)
        geo["motor_length_m"] = round(imp.motor_length_m or 0.0, 6)
    nose = tomlkit.table()
    nose["shape"] = g.nose.shape
    nose["length_m"] = round(g.nose.length_m, 6)
    nose["diameter_m"] = round(g.nose.diameter_m, 6)
    nose["shape_parameter"] = g.nose.shape_parameter
    if g.nose.roughness_m is not None:
        nose["roughness_m"] = g.nose.roughness_m
    geo["nose"] = nose
    secs = tomlkit.aot()
    for s in g.sections:
        t = tomlkit.table()
        t["length_m"] = round(s.length_m, 6)
        if s.is_transition:
            t["fore_diameter_m"] = round(s.fore_diameter_m, 6)
            t["aft_diameter_m"] = round(s.aft_diameter_m, 6)
        else:
            t["diameter_m"] = round(s.fore_diameter_m, 6)
        if s.roughness_m is not None:
            t["roughness_m"] = s.roughness_m
        secs.append(t)
    geo["section"] = secs
    if g.fins:
        fins = tomlkit.aot()
        for f in g.fins:
            t = tomlkit.table()
            for k in ("count", "root_chord_m", "tip_chord_m", "span_m", "sweep_m", "thickness_m", "position_m",
                      "cross_section"):
                v = getattr(f, k)
                t[k] = round(v, 6) if isinstance(v, float) else v
            if f.roughness_m is not None:
                t["roughness_m"] = f.roughness_m
            fins.append(t)
        geo["fins"] = fins
    lugs = [p for p in g.protuberances if p.kind == "lug"]
    buttons = [p for p in g.protuberances if p.kind == "buttons"]
    if lugs:
        a = tomlkit.aot()
        for p in lugs:
            t = tomlkit.table()
            t["count"], t["length_m"], t["diameter_m"] = p.count, round(p.length_m, 6), round(p.height_m, 6)
            if p.wall_m is not None:
                t["thickness_m"] = round(p.wall_m, 6)
            a.append(t)
        geo["lug"] = a
    if buttons:
        a = tomlkit.aot()
        for p in buttons:
            t = tomlkit.table()
            t["count"], t["diameter_m"], t["height_m"] = p.count, round(p.width_m, 6), round(p.height_m, 6)
            a.append(t)
        geo["buttons"] = a
    doc["geometry"] = geo
    doc["stage"] = stages
    if imp.recovery:
        rec = tomlkit.table()
        for k, v in imp.recovery.items():
            rec[k] = v
        rec.comment("CdA = Cd pi D^2 / 4 of the design's parachutes")
        doc["recovery"] = rec
    with atomic_open(out, "w", encoding="utf-8") as fh:
        fh.write(tomlkit.dumps(doc))
    return out


def list_design(path: str | Path) -> str:
    """The design's motor configurations (id prefix, name, motors per stage, bottom first) and its
    stored simulations (configuration, launch conditions as they would be imported, OpenRocket's
    apogee and maximum velocity when saved with results), for ``import ork --list``."""
    path = Path(path)
    root = read_ork_xml(path)
    check_version(root, path)
    version, vtext, creator = file_version(root)
    rocket = root.find("rocket")
    subs = rocket.find("subcomponents")
    n = len(subs.findall("stage")) if subs is not None else 0
    configs = configurations(root)
    short = short_ids(configs)
    lines = [f"{path.name}: {(_t(rocket, 'name') or path.stem)!r}, {n} stage(s), file version {vtext or '?'} by "
             f"{creator or 'an unknown program'}",
             "motor configurations (--config: a motor designation, an id prefix or the name):"]
    for c in configs:
        lines.append(f"  {short[c.id]}  " + (f"{c.name!r}: " if c.name else "") + c.motors_text()
                     + ("  (the default)" if c.default else ""))
    if not configs:
        lines.append("  (none)")
    sims = simulations(root)
    lines.append("simulations (--simulation NAME):")
    for s in sims:
        cfg = next((c for c in configs if c.id == s.config_id), None)
        launch, not_flown, assumed = launch_conditions(s, version)
        parts = [f"configuration {short.get(s.config_id, s.config_id or '?')}"
                 + (f" ({cfg.motors_text()})" if cfg else " (not in the design)")]
        if "rail_length_m" in launch or "angle_deg" in launch:
            parts.append(f"rod {launch.get('rail_length_m', float('nan')):g} m, "
                         f"{90.0 - launch.get('angle_deg', 90.0):g} deg from vertical, azimuth "
                         f"{launch.get('heading_deg', 0.0):g} deg")
        if launch.get("wind_speed_m_s"):
            turb = next((d for d in not_flown if d.startswith("wind turbulence")), "")
            parts.append(f"wind {launch['wind_speed_m_s']:g} m/s from {launch.get('wind_direction_deg', 0.0):g} deg"
                         + (f" (turbulence {turb.split(' (')[0].split()[-2]} %)" if turb else ""))
        else:
            parts.append("no wind")
        site = f"site {launch.get('site_elevation_m', 0.0):g} m"
        if "latitude_deg" in launch and "longitude_deg" in launch:
            site += f", {format_lat_lon(launch['latitude_deg'], launch['longitude_deg'], None)}"
        if "ground_temperature_k" in launch:
            site += f", {launch['ground_temperature_k']:g} K {launch['ground_pressure_pa']:g} Pa"
        parts.append(site)
        if "maxaltitude" in s.summary:
            parts.append(f"OpenRocket: apogee {s.summary['maxaltitude']:g} m"
                         + (f", max velocity {s.summary['maxvelocity']:g} m/s" if "maxvelocity" in s.summary else ""))
        else:
            parts.append("no results saved")
        lines.append(f"  {s.name!r}: " + "; ".join(parts))
    if not sims:
        lines.append("  (none)")
    return "\n".join(lines)
