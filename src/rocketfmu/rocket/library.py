"""The local motor library: folders of motor files (.eng, .rse) found by a motor's name.

Where it lives (:func:`library_home`): ``$XDG_DATA_HOME/rocketfmu/motors`` when XDG_DATA_HOME is
set, else the platform's user data folder (Linux and other Unix ``~/.local/share``, macOS
``~/Library/Application Support``, Windows ``%LOCALAPPDATA%``) + ``rocketfmu/motors``; plus every
folder of ``ROCKETFMU_MOTOR_PATH`` (``os.pathsep``-separated, searched after the home, never
written).  Folders are searched recursively, so a team's tree of motor files can be dropped in.

The home holds ``index.json``: one entry per motor file (its name, manufacturer, sizes,
impulse, masses, where it came from), refreshed when a file is added, changed or removed, so
that files copied in by hand are found too.  Names are matched in the forms teams write them
(:func:`parse_designation`): ``AeroTech L1940X``, ``L1940X``, ``1940X``, ``L1940``,
``Cesaroni 4263-L1350-CS-P`` or OpenRocket's ``4263-L1350-CS``; a delay suffix is ignored.
"""

from __future__ import annotations

import json
import math
import os
import re
import sys
from dataclasses import asdict, dataclass, field
from pathlib import Path

from ..core.errors import ConfigError, RocketfmuError, warn
from .motors import Motor, read_motor

MOTOR_SUFFIXES = (".eng", ".rse")
INDEX_NAME = "index.json"
INDEX_VERSION = 1
#: Two data files of one motor whose total impulses differ by more than this fraction get a warning.
IMPULSE_SPREAD_WARNING = 0.03
#: A motor file's diameter matches a --diameter within this many mm (makers write 75 or 76 mm).
DIAMETER_TOLERANCE_MM = 1.0
#: Ranking of a data file's source (ThrustCurve.org's ``source``): the certification body's
#: measurement first, then the manufacturer's, then a user's; a file of unknown origin last.
SOURCE_RANK = {"cert": 0, "mfr": 1, "user": 2, "file": 3}
SOURCE_TEXT = {"cert": "certified (the certification body's measurement)", "mfr": "the manufacturer's",
               "user": "a user's", "file": "a file of unknown origin"}

#: Manufacturer names and the abbreviations motor files and OpenRocket use for them
#: (ThrustCurve.org's names first).  Others are compared as written, case and punctuation aside.
MANUFACTURERS = {
    "AeroTech": ("AT", "Aerotech", "AeroTech/RCS", "RCS", "Aerotech/RCS", "ISP"),
    "Cesaroni Technology": ("CTI", "Cesaroni", "Cesaroni Technology Inc.", "Cesaroni Technology Inc", "Pro38",
                            "Pro54", "Pro75", "Pro98"),
    "Animal Motor Works": ("AMW", "AMW/ProX", "Animal"),
    "Loki Research": ("Loki",),
    "Estes Industries": ("Estes", "ES"),
    "Apogee Components": ("Apogee", "AP"),
    "Gorilla Rocket Motors": ("Gorilla", "GR"),
    "Hypertek": ("HT",),
    "Kosdon by AeroTech": ("KBA", "Kosdon"),
    "Quest Aerospace": ("Quest", "Q"),
    "Public Missiles, Ltd.": ("PML", "Public Missiles"),
    "Contrail Rockets": ("Contrail", "CR"),
    "Klima": ("KL",),
    "Rouse-Tech": ("Rouse", "RT"),
    "SkyR": ("Sky Ripper", "Sky Ripper Systems"),
    "Ellis Mountain": ("EM", "Ellis"),
    "Historic": ("HI",),
}


def fold_name(text: str) -> str:
    """A name compared without case, spaces and punctuation ('Cesaroni Technology Inc.' -> 'cesaronitechnologyinc')."""
    return re.sub(r"[^0-9a-z]", "", text.casefold())


_MANUFACTURER_KEYS = {fold_name(alias): name for name, aliases in MANUFACTURERS.items() for alias in (name, *aliases)}


def canonical_manufacturer(name: str | None) -> str | None:
    """The manufacturer's ThrustCurve.org name for a name or abbreviation ('CTI' -> 'Cesaroni
    Technology'); the name as written (stripped) when it is not a known one; None for None/empty."""
    if name is None or not name.strip():
        return None
    return _MANUFACTURER_KEYS.get(fold_name(name), name.strip())


# -- designations ----------------------------------------------------------------------------

_DESIGNATION = re.compile(r"^(?:(?P<ns>\d+)-?)?(?P<cls>1/[248]A|[A-O])(?P<avg>\d+(?:\.\d+)?)(?P<rest>.*)$")
_NO_CLASS = re.compile(r"^(?P<avg>\d+(?:\.\d+)?)(?P<prop>[A-Z]+)$")


@dataclass(frozen=True)
class Designation:
    """A motor designation taken apart: ``4263-L1350-CS-P`` -> total impulse 4263 (N s, Cesaroni's
    prefix; '' when absent), class 'L', average thrust '1350' (N), propellant 'CS', delay 'P'.
    cls is '' for a name without its class letter (``1940X``); text is what was parsed."""

    text: str
    ns: str = ""
    cls: str = ""
    avg: str = ""
    prop: str = ""
    delay: str = ""
    #: the designation without its delay, as written but upper case and without spaces ('4263-L1350-CS')
    name: str = ""

    @property
    def common_name(self) -> str:
        """Class and average thrust, ThrustCurve.org's ``commonName`` ('L1350')."""
        return self.cls + self.avg

    def parsed(self) -> bool:
        return bool(self.avg)


def parse_designation(text: str) -> Designation:
    """A designation as motor files, ThrustCurve.org and OpenRocket write it (delay suffixes such
    as -P, -0, -14A, -6-10-14 recognised and set apart); unparsed forms keep only ``text``."""
    raw = (text or "").strip()
    compact = re.sub(r"\s+", "", raw).upper().replace("_", "-")
    m = _DESIGNATION.match(compact)
    if not m:
        m2 = _NO_CLASS.match(compact.split("-")[0]) if compact else None
        if m2:
            return Designation(raw, avg=m2.group("avg"), prop=m2.group("prop"), name=compact)
        return Designation(raw, name=raw)
    rest = m.group("rest")
    tokens = [t for t in rest.split("-") if t]
    prop = ""
    if tokens and re.fullmatch(r"[A-Z]+", tokens[0]):
        plugged_delay = tokens[0] in ("P", "PS") and rest.startswith("-") and len(tokens) == 1
        if not plugged_delay:
            prop = tokens.pop(0)
    elif tokens and re.fullmatch(r"[A-Z]+\d+[A-Z]?", tokens[0]) and not rest.startswith("-"):
        # "J350W14" style: propellant letters run straight into the delay digits
        head = re.match(r"[A-Z]+", tokens[0]).group(0)
        prop, tokens[0] = head, tokens[0][len(head):]
    delay = "-".join(tokens)
    name = compact
    if delay:  # the delay's tokens end the text: cut them (and the hyphen before them)
        cut = compact
        for t in reversed(tokens):
            cut = cut[: len(cut) - len(t)] if cut.endswith(t) else cut
            cut = cut.rstrip("-")
        name = cut
    return Designation(raw, m.group("ns") or "", m.group("cls"), m.group("avg"), prop, delay, name)


def impulse_class(total_impulse_ns: float) -> str:
    """The letter class of a total impulse (N s): A is 1.26-2.5 N s, each letter doubles;
    1/2A, 1/4A, 1/8A below."""
    if not total_impulse_ns > 0:
        return "?"
    n = math.ceil(math.log2(total_impulse_ns / 1.25) - 1e-9)
    if n >= 1:
        return chr(ord("A") + n - 1) if n <= 26 else "?"
    return {0: "1/2A", -1: "1/4A"}.get(n, "1/8A")


# -- where the library lives ------------------------------------------------------------------


def user_data_dir() -> Path:
    """The user's data folder: $XDG_DATA_HOME when set; else ~/.local/share (Linux, Unix),
    ~/Library/Application Support (macOS), %LOCALAPPDATA% (Windows, else ~/AppData/Local)."""
    xdg = os.environ.get("XDG_DATA_HOME")
    if xdg and os.path.isabs(xdg):  # the XDG spec: a relative value is invalid and ignored
        return Path(xdg)
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Application Support"
    return Path.home() / ".local" / "share"


def user_cache_dir() -> Path:
    """The user's cache folder: $XDG_CACHE_HOME when set; else ~/.cache (Linux, Unix),
    ~/Library/Caches (macOS), %LOCALAPPDATA% (Windows)."""
    xdg = os.environ.get("XDG_CACHE_HOME")
    if xdg and os.path.isabs(xdg):
        return Path(xdg)
    if sys.platform == "win32":
        return Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches"
    return Path.home() / ".cache"


def library_home() -> Path:
    """The folder that ``motors get`` and ``motors add`` write into."""
    return user_data_dir() / "rocketfmu" / "motors"


def motor_path_folders() -> list[Path]:
    """The folders of ROCKETFMU_MOTOR_PATH (os.pathsep-separated; empty parts ignored)."""
    return [Path(p).expanduser() for p in os.environ.get("ROCKETFMU_MOTOR_PATH", "").split(os.pathsep) if p.strip()]


# -- the index -------------------------------------------------------------------------------


@dataclass(frozen=True)
class MotorEntry:
    """A motor file of the library and what it says (SI; None where the file does not say).

    path: the file; manufacturer: its ThrustCurve.org name where known; designation: as in the
    file, without its delay; impulse_class: the designation's letter (else the total impulse's
    class: a motor is sold under its letter even when its curve's impulse is just over); source: 'cert', 'mfr', 'user' (ThrustCurve.org's data source) or
    'file' (copied in, origin unknown); thrustcurve_motor_id, thrustcurve_simfile_id: ThrustCurve.org's
    identifiers of a downloaded file."""

    path: Path
    designation: str
    manufacturer: str | None
    impulse_class: str
    total_impulse_ns: float
    burn_time_s: float
    average_thrust_n: float
    max_thrust_n: float
    diameter_m: float | None = None
    length_m: float | None = None
    propellant_mass_kg: float | None = None
    total_mass_kg: float | None = None
    delays: str = ""
    source: str = "file"
    thrustcurve_motor_id: str | None = None
    thrustcurve_simfile_id: str | None = None
    home: bool = field(default=True, compare=False)

    @property
    def name(self) -> str:
        """'AeroTech L1940X': what a rocket file's ``motor`` field says."""
        return f"{self.manufacturer} {self.designation}" if self.manufacturer else self.designation

    @property
    def casing_mass_kg(self) -> float | None:
        if self.propellant_mass_kg is None or self.total_mass_kg is None:
            return None
        return self.total_mass_kg - self.propellant_mass_kg

    @property
    def parsed(self) -> Designation:
        return parse_designation(self.designation)

    def to_json(self) -> dict:
        d = asdict(self)
        d["path"] = str(self.path)
        d.pop("home")
        return d


def entry_of(path: Path, motor: Motor, source: str = "file", motor_id: str | None = None,
             simfile_id: str | None = None, home: bool = True) -> MotorEntry:
    """The index entry of a motor file read into ``motor``."""
    c = motor.curve
    d = parse_designation(motor.name)
    designation = d.name if d.parsed() else motor.name
    delays = d.delay
    return MotorEntry(Path(path), designation, canonical_manufacturer(motor.manufacturer),
                      d.cls or impulse_class(c.total_impulse_ns), c.total_impulse_ns, c.burn_time_s, c.average_thrust_n,
                      max(c.thrust), motor.diameter_m, motor.length_m, motor.propellant_mass_kg,
                      motor.total_mass_kg, delays, source, motor_id, simfile_id, home)


def _stamp(path: Path) -> list:
    st = path.stat()
    return [st.st_size, st.st_mtime_ns]


class MotorLibrary:
    """The motor files of a home folder (written by add) and of extra folders (read only)."""

    def __init__(self, home: Path | None = None, extra: list[Path] | None = None):
        self.home = Path(home) if home is not None else library_home()
        self.extra = list(extra) if extra is not None else motor_path_folders()
        self._entries: list[MotorEntry] | None = None

    @classmethod
    def default(cls) -> "MotorLibrary":
        return cls()

    def folders(self) -> list[Path]:
        return [self.home, *self.extra]

    def describe(self) -> str:
        """'<home>' + the ROCKETFMU_MOTOR_PATH folders, for messages."""
        text = str(self.home)
        if self.extra:
            text += " and ROCKETFMU_MOTOR_PATH " + os.pathsep.join(map(str, self.extra))
        return text

    # reading

    def _read_index(self) -> dict:
        f = self.home / INDEX_NAME
        try:
            data = json.loads(f.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return {}
        except (OSError, ValueError):
            warn(f"{f}: the motor library's index is damaged; it is rebuilt from the motor files")
            return {}
        if not isinstance(data, dict) or data.get("version") != INDEX_VERSION or not isinstance(data.get("files"), dict):
            return {}
        return data["files"]

    def _write_index(self, files: dict) -> None:
        from ..files import atomic_open

        if not self.home.is_dir():
            return
        try:
            with atomic_open(self.home / INDEX_NAME, "w", encoding="utf-8") as fh:
                json.dump({"version": INDEX_VERSION, "files": files}, fh, indent=1, sort_keys=True)
        except OSError:
            pass  # a read-only library still works: the index is rebuilt in memory next time

    def entries(self) -> list[MotorEntry]:
        """Every motor file of the library (the home first), index refreshed where files changed."""
        if self._entries is not None:
            return self._entries
        stored = self._read_index()
        files: dict = {}
        out: list[MotorEntry] = []
        changed = False
        seen: set = set()
        for k, folder in enumerate(self.folders()):
            if not folder.is_dir():
                if k > 0:
                    warn(f"ROCKETFMU_MOTOR_PATH folder {str(folder)!r} not found; searched without it")
                continue
            for f in sorted(p for p in folder.rglob("*") if p.suffix.lower() in MOTOR_SUFFIXES and p.is_file()):
                key = str(f.resolve())
                if key in seen:
                    continue
                seen.add(key)
                stamp = _stamp(f)
                old = stored.get(key)
                if old is not None and old.get("stamp") == stamp and "bad" in old:
                    warn(f"motor library: {f} skipped ({old['bad']})")  # unchanged since: not read again
                    files[key] = old
                    continue
                if old is not None and old.get("stamp") == stamp and "entry" in old:
                    e = old["entry"]
                    entry = MotorEntry(**{**e, "path": f, "home": k == 0})
                else:
                    changed = True
                    try:
                        motor = read_motor(f)
                    except RocketfmuError as exc:
                        warn(f"motor library: {f} skipped ({exc})")
                        files[key] = {"stamp": stamp, "bad": str(exc)}
                        continue
                    meta = (old or {}).get("entry") or {}
                    entry = entry_of(f, motor, meta.get("source", "file"), meta.get("thrustcurve_motor_id"),
                                     meta.get("thrustcurve_simfile_id"), k == 0)
                files[key] = {"stamp": stamp, "entry": entry.to_json()}
                out.append(entry)
        if changed or set(files) != set(stored):
            self._write_index(files)
        self._entries = out
        return out

    # searching

    def search(self, query: str | None = None, *, manufacturer: str | None = None, impulse_class: str | None = None,
               diameter_mm: float | None = None) -> list[MotorEntry]:
        """The entries matching every criterion given: a name (see match_name), a manufacturer
        (name or abbreviation), an impulse class letter, a diameter in mm."""
        out = []
        for e in self.entries():
            if query and not match_name(query, e):
                continue
            if manufacturer and canonical_manufacturer(manufacturer) != e.manufacturer:
                continue
            if impulse_class and impulse_class.strip().upper() != e.impulse_class.upper():
                continue
            if diameter_mm is not None and (e.diameter_m is None
                                            or abs(e.diameter_m * 1000.0 - diameter_mm) > DIAMETER_TOLERANCE_MM):
                continue
            out.append(e)
        return out

    def resolve(self, name: str, *, what: str = "motor") -> MotorEntry:
        """The one motor file a name flies: among several data files of one motor the best
        sourced (certified, manufacturer's, user's, other), the home before ROCKETFMU_MOTOR_PATH,
        with a warning when their total impulses differ by more than 3 %.  A name that matches
        nothing, or several different motors, is a ConfigError saying what to do."""
        found = self.search(name)
        if not found:
            raise ConfigError(missing_motor_message(name, self, what))
        groups: dict = {}
        for e in found:
            groups.setdefault(motor_key(e), []).append(e)
        if len(groups) > 1:
            names = sorted({g[0].name for g in groups.values()})
            raise ConfigError(f"{what} {name!r} matches {len(groups)} motors of the motor library: "
                              f"{', '.join(names[:8])}{' ...' if len(names) > 8 else ''}; give the manufacturer "
                              f"and the full designation")
        files = rank_files(next(iter(groups.values())))
        best = files[0]
        if len(files) > 1:
            spread = impulse_spread(files)
            others = ", ".join(f"{f.path} ({f.total_impulse_ns:.0f} N s, {f.source})" for f in files[1:])
            if spread > IMPULSE_SPREAD_WARNING:
                warn(f"{what} {name!r}: {len(files)} data files of {best.name} differ by {spread:.1%} in total "
                     f"impulse; flying {best.path} ({best.total_impulse_ns:.0f} N s, {SOURCE_TEXT[best.source]}), "
                     f"not {others}; give motor_file to fly another")
        return best

    # writing

    def add(self, path: str | Path, *, source: str = "file", motor_id: str | None = None,
            simfile_id: str | None = None, name: str | None = None, overwrite: bool = False) -> MotorEntry:
        """Copy a motor file into the home (atomically) and index it.  The copy keeps the file's
        name (or ``name``); a different file of that name is refused unless overwrite."""
        from ..files import atomic_path

        src = Path(path)
        if src.suffix.lower() not in MOTOR_SUFFIXES:
            raise ConfigError(f"motor file {str(src)!r}: the library holds RASP .eng and RockSim .rse files (they "
                              f"carry the motor's name and masses); a CSV curve has neither: give it in the rocket "
                              f"file as motor_file with propellant_mass_kg")
        motor = read_motor(src)
        d = parse_designation(motor.name)
        if not d.parsed():
            raise ConfigError(f"motor file {str(src)!r}: its motor name {motor.name!r} is not a motor designation "
                              f"(class letter and average thrust, e.g. L1940X); the library finds motors by "
                              f"designation: fix the header line")
        target = self.home / safe_file_name(name or src.name)
        data = src.read_bytes()
        if target.exists() and target.resolve() != src.resolve():
            if target.read_bytes() == data:
                overwrite = True  # the same file again: nothing changes but its index metadata
            elif not overwrite:
                raise ConfigError(f"motor library: {target} exists with other content; give --force to replace it "
                                  f"or rename {src.name}")
        self.home.mkdir(parents=True, exist_ok=True)
        if target.resolve() != src.resolve():
            with atomic_path(target) as tmp:
                Path(tmp).write_bytes(data)
        entry = entry_of(target, motor, source, motor_id, simfile_id, True)
        files = self._read_index()
        files[str(target.resolve())] = {"stamp": _stamp(target), "entry": entry.to_json()}
        self._write_index(files)
        self._entries = None
        return entry


def safe_file_name(name: str) -> str:
    """A file name without path separators or characters Windows refuses."""
    name = re.sub(r'[<>:"/\\|?*\x00-\x1f]', "_", Path(name).name).strip(" .")
    return name or "motor.eng"


def motor_key(e: MotorEntry) -> tuple:
    """Entries of one motor (several data files) share this key: manufacturer, class, average
    thrust and propellant (Cesaroni's impulse prefix aside)."""
    d = e.parsed
    if not d.parsed():
        return (e.manufacturer, fold_name(e.designation))
    return (e.manufacturer, d.cls, d.avg, d.prop)


def rank_files(files: list[MotorEntry]) -> list[MotorEntry]:
    """Data files of one motor, the one to fly first: source rank, then the home, then the path."""
    return sorted(files, key=lambda f: (SOURCE_RANK.get(f.source, 9), not f.home, str(f.path)))


def impulse_spread(files) -> float:
    """(max - min) / min of the files' total impulses (0 for one file)."""
    imp = [f.total_impulse_ns for f in files]
    return (max(imp) - min(imp)) / min(imp) if imp and min(imp) > 0 else 0.0


def split_manufacturer(query: str) -> tuple[str | None, str]:
    """'AeroTech L1940X' -> ('AeroTech', 'L1940X'); 'Cesaroni Technology 4263-L1350-CS' ->
    ('Cesaroni Technology', '4263-L1350-CS'); 'L1940X' -> (None, 'L1940X').  The longest
    leading run of words that is a known manufacturer name or abbreviation wins."""
    words = query.split()
    for n in range(len(words) - 1, 0, -1):
        head = " ".join(words[:n])
        if fold_name(head) in _MANUFACTURER_KEYS:
            return _MANUFACTURER_KEYS[fold_name(head)], " ".join(words[n:])
    return None, query.strip()


def match_name(query: str, e: MotorEntry) -> bool:
    """Whether a name given by a user names entry e: an optional manufacturer (name or
    abbreviation) and a designation in any of its forms (with or without Cesaroni's impulse
    prefix, the propellant letters, the delay or the class letter: L1940X, 1940X, L1940); a
    manufacturer alone, or an impulse class letter alone, matches its motors."""
    q = query.strip()
    if not q:
        return True
    maker, rest = split_manufacturer(q)
    if maker is None and fold_name(q) in _MANUFACTURER_KEYS:
        return _MANUFACTURER_KEYS[fold_name(q)] == e.manufacturer
    if maker is None and len(q.split()) > 1:
        # an unknown manufacturer written out: compare it as written
        head, tail = q.rsplit(None, 1)
        if e.manufacturer and fold_name(head) == fold_name(e.manufacturer):
            maker, rest = e.manufacturer, tail
    if maker is not None and maker != e.manufacturer:
        return False
    if not rest:
        return True
    if re.fullmatch(r"1/[248]A|[A-O]", rest.strip().upper()):
        return e.impulse_class.upper() == rest.strip().upper()
    qd, ed = parse_designation(rest), e.parsed
    if qd.parsed() and ed.parsed():
        if qd.cls and qd.cls != ed.cls:
            return False
        if qd.avg != ed.avg:
            return False
        if qd.prop and qd.prop != ed.prop:
            return False
        if qd.ns and ed.ns and qd.ns != ed.ns:
            return False
        return True
    return fold_name(rest) in (fold_name(e.designation), fold_name(e.path.stem))


def missing_motor_message(name: str, library: MotorLibrary, what: str = "motor") -> str:
    """One line: the motor is not in the library, where it was looked for and how to get it."""
    return (f"{what} {name!r} is not in the motor library ({library.describe()}); get it from ThrustCurve.org: "
            f"rocketfmu motors get \"{name}\" (offline: rocketfmu motors add FILE.eng, its RASP or RockSim file)")


def resolve_motor_name(name: str, what: str = "motor") -> Path:
    """The motor file of a rocket file's ``motor = "..."`` in the default library."""
    return MotorLibrary.default().resolve(name, what=what).path
