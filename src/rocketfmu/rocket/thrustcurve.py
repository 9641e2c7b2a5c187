"""ThrustCurve.org's public API (v1): motor search and data-file download.

The requests and responses are those of its documented API (swagger ``config/api_v1.yml`` of
github JohnCoker/thrustcurve3, served at https://www.thrustcurve.org/api/v1):

- ``POST search.json`` with criteria (``manufacturer``, ``designation``, ``commonName``,
  ``impulseClass``, ``diameter`` in mm, ``maxResults``...) answers ``{"criteria": [...],
  "matches": n, "results": [{"motorId", "manufacturer", "manufacturerAbbrev", "designation",
  "commonName", "impulseClass", "diameter" (mm), "length" (mm), "avgThrustN", "maxThrustN",
  "totImpulseNs", "burnTimeS", "dataFiles", "totalWeightG", "propWeightG", "delays", ...}]}``;
- ``POST download.json`` with ``{"motorIds": [...], "data": "file"}`` answers ``{"results":
  [{"motorId", "simfileId", "format" ("RASP" or "RockSim"), "source" ("cert", "mfr", "user"),
  "license", "data" (the file, Base64), "infoUrl", "dataUrl"}]}``.

HTTP goes through ``requests`` (the ``motors`` extra) with a connect and a read timeout; a
failure is one ThrustCurveError line.  Search responses are cached (``user_cache_dir()/rocketfmu/
thrustcurve``) for CACHE_MAX_AGE_S, and an older cached answer is used, with a warning, when
ThrustCurve.org cannot be reached.  ROCKETFMU_THRUSTCURVE_URL replaces the API's address (a
mirror, or the tests' closed port).
"""

from __future__ import annotations

import base64
import hashlib
import json
import os
import time
from dataclasses import dataclass
from pathlib import Path

from ..core.errors import RocketfmuError, warn
from .library import SOURCE_RANK, SOURCE_TEXT, user_cache_dir

API_URL = "https://www.thrustcurve.org/api/v1"
#: (connect, read) timeouts, s.
TIMEOUT_S = (5.0, 30.0)
#: A cached search answer younger than this is used without asking again, s (one day).
CACHE_MAX_AGE_S = 86400.0
USER_AGENT = "rocketfmu (motor library; https://www.thrustcurve.org/info/api.html)"


class ThrustCurveError(RocketfmuError):
    """ThrustCurve.org could not be reached, or answered with an error."""


def api_url() -> str:
    return (os.environ.get("ROCKETFMU_THRUSTCURVE_URL") or API_URL).rstrip("/")


def cache_dir() -> Path:
    return user_cache_dir() / "rocketfmu" / "thrustcurve"


def _session():
    try:
        import requests
    except ImportError:  # the motors extra is not installed
        raise ThrustCurveError("ThrustCurve.org needs the 'requests' package: pip install 'rocketfmu[motors]' "
                               "(the local motor library works without it)") from None
    s = requests.Session()
    s.headers["User-Agent"] = USER_AGENT
    return s


def post(endpoint: str, body: dict, *, session=None) -> dict:
    """POST body as JSON to the API's endpoint ('search.json'); its JSON answer.  Every failure
    (offline, timeout, HTTP error, not JSON, an ``error`` in the answer) is one ThrustCurveError."""
    url = f"{api_url()}/{endpoint}"
    s = session or _session()
    import requests
    try:
        r = s.post(url, json=body, timeout=TIMEOUT_S)
    except requests.Timeout:
        raise ThrustCurveError(f"ThrustCurve.org did not answer within {TIMEOUT_S[1]:g} s ({url}); try again later, "
                               f"or add the motor's file with 'rocketfmu motors add FILE'") from None
    except requests.ConnectionError as exc:
        reason = _reason(exc)
        raise ThrustCurveError(f"ThrustCurve.org cannot be reached ({url}: {reason}); offline, add the motor's "
                               f".eng/.rse file with 'rocketfmu motors add FILE'") from None
    except requests.RequestException as exc:
        raise ThrustCurveError(f"ThrustCurve.org request failed ({url}: {_reason(exc)})") from None
    if r.status_code != 200:
        raise ThrustCurveError(f"ThrustCurve.org answered HTTP {r.status_code} to {url}"
                               + (f": {r.text.strip()[:200]}" if r.text.strip() else ""))
    try:
        data = r.json()
    except ValueError:
        raise ThrustCurveError(f"ThrustCurve.org's answer to {url} is not JSON: {r.text.strip()[:120]!r}") from None
    if not isinstance(data, dict):
        raise ThrustCurveError(f"ThrustCurve.org's answer to {url} is not a JSON object")
    if data.get("error"):
        raise ThrustCurveError(f"ThrustCurve.org: {data['error']}")
    return data


def _reason(exc) -> str:
    """The innermost cause of a requests error, on one line ('Connection refused')."""
    inner = exc
    while getattr(inner, "__context__", None) is not None or getattr(inner, "reason", None) is not None:
        nxt = getattr(inner, "reason", None) or inner.__context__
        if nxt is inner or not isinstance(nxt, BaseException):
            break
        inner = nxt
    text = str(inner).splitlines()[0] if str(inner) else type(inner).__name__
    if "Errno" in text and "]" in text:
        text = text.split("]", 1)[1].strip()
    return text.rsplit(": ", 1)[-1] if "Failed to establish" in text else text


# -- search --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class FoundMotor:
    """One result of a ThrustCurve.org search (SI)."""

    motor_id: str
    manufacturer: str
    manufacturer_abbrev: str
    designation: str
    common_name: str
    impulse_class: str
    diameter_m: float | None
    length_m: float | None
    total_impulse_ns: float | None
    burn_time_s: float | None
    average_thrust_n: float | None
    max_thrust_n: float | None
    propellant_mass_kg: float | None
    total_mass_kg: float | None
    data_files: int
    delays: str
    availability: str

    @property
    def name(self) -> str:
        return f"{self.manufacturer} {self.designation}"


def _num(d, key, scale=1.0):
    v = d.get(key)
    return float(v) * scale if isinstance(v, (int, float)) and not isinstance(v, bool) else None


def found_motor(d: dict) -> FoundMotor:
    """A search result object as a FoundMotor (mm -> m, g -> kg)."""
    from .library import canonical_manufacturer

    return FoundMotor(str(d.get("motorId", "")), canonical_manufacturer(d.get("manufacturer")) or "?",
                      str(d.get("manufacturerAbbrev", "")), str(d.get("designation", "")),
                      str(d.get("commonName", "")), str(d.get("impulseClass", "")), _num(d, "diameter", 1e-3),
                      _num(d, "length", 1e-3), _num(d, "totImpulseNs"), _num(d, "burnTimeS"), _num(d, "avgThrustN"),
                      _num(d, "maxThrustN"), _num(d, "propWeightG", 1e-3), _num(d, "totalWeightG", 1e-3),
                      int(d.get("dataFiles") or 0), str(d.get("delays", "")), str(d.get("availability", "")))


def search_criteria(query: str | None = None, *, manufacturer: str | None = None, impulse_class: str | None = None,
                    diameter_mm: float | None = None, max_results: int = 50) -> dict:
    """The search.json body of a query in our forms: a manufacturer in front is sent as
    ``manufacturer``; a designation with its class letter as ``commonName`` (class and average
    thrust: every propellant of it, filtered here afterwards); a class letter alone as
    ``impulseClass``; another text as ``designation``."""
    from .library import parse_designation, split_manufacturer

    body: dict = {}
    if query:
        maker, rest = split_manufacturer(query)
        if maker is None and len(query.split()) > 1:
            maker, rest = query.rsplit(None, 1)
        if maker:
            body["manufacturer"] = maker
        rest = rest.strip()
        d = parse_designation(rest)
        if rest.upper() in ("1/8A", "1/4A", "1/2A") or (len(rest) == 1 and rest.upper() in "ABCDEFGHIJKLMNO"):
            body["impulseClass"] = rest.upper()
        elif d.parsed() and d.cls:
            body["commonName"] = d.common_name
        elif rest:
            body["designation"] = rest
    if manufacturer:
        body["manufacturer"] = manufacturer
    if impulse_class:
        body["impulseClass"] = impulse_class.upper()
    if diameter_mm is not None:
        body["diameter"] = diameter_mm
    if not body:
        raise ThrustCurveError("a ThrustCurve.org search needs a name, a manufacturer, a class or a diameter")
    body["maxResults"] = max_results
    return body


def search(criteria: dict, *, session=None, refresh: bool = False, offline: bool = False) -> tuple[list[FoundMotor], str]:
    """The motors ThrustCurve.org finds for criteria (a search.json body), and where the answer
    came from: 'ThrustCurve.org', 'cache (N h old)'.  A fresh cached answer (CACHE_MAX_AGE_S) is
    used unless refresh; when ThrustCurve.org cannot be reached an older one is used, with a
    warning; with none, the ThrustCurveError.  offline: the cache only."""
    key = hashlib.sha256(json.dumps([api_url(), criteria], sort_keys=True).encode()).hexdigest()[:24]
    f = cache_dir() / f"search-{key}.json"
    cached = None
    try:
        cached = json.loads(f.read_text(encoding="utf-8"))
        age = time.time() - float(cached["fetched"])
    except (OSError, ValueError, KeyError, TypeError):
        cached, age = None, None
    if cached is not None and (offline or (not refresh and age < CACHE_MAX_AGE_S)):
        return _results(cached["response"]), f"cache ({_age_text(age)} old)"
    if offline:
        raise ThrustCurveError("no cached ThrustCurve.org answer for this search and --offline given")
    try:
        response = post("search.json", criteria, session=session)
    except ThrustCurveError as exc:
        if cached is None:
            raise
        warn(f"{exc}; using the cached answer of {_age_text(age)} ago")
        return _results(cached["response"]), f"cache ({_age_text(age)} old)"
    try:
        from ..files import atomic_open

        f.parent.mkdir(parents=True, exist_ok=True)
        with atomic_open(f, "w", encoding="utf-8") as fh:
            json.dump({"fetched": time.time(), "criteria": criteria, "response": response}, fh)
    except OSError:
        pass  # no cache: the next search asks again
    return _results(response), "ThrustCurve.org"


def _age_text(age_s: float) -> str:
    return f"{age_s / 3600:.1f} h" if age_s < 2 * 86400 else f"{age_s / 86400:.0f} days"


def _results(response: dict) -> list[FoundMotor]:
    res = response.get("results") or []
    if not isinstance(res, list):
        raise ThrustCurveError("ThrustCurve.org's search answer has no results list")
    return [found_motor(r) for r in res if isinstance(r, dict) and r.get("motorId")]


# -- download --------------------------------------------------------------------------------------


@dataclass(frozen=True)
class DataFile:
    """One data (simulator) file of a motor from download.json: its text and where it came from."""

    motor_id: str
    simfile_id: str
    format: str
    source: str
    license: str
    text: str
    info_url: str = ""
    data_url: str = ""

    @property
    def suffix(self) -> str:
        return ".rse" if self.format.lower() == "rocksim" else ".eng"

    def describe(self) -> str:
        return f"{self.simfile_id} ({self.format}, {SOURCE_TEXT.get(self.source, self.source)})"


def download(motor_id: str, *, session=None) -> list[DataFile]:
    """The data files ThrustCurve.org holds for a motor (every format and source)."""
    response = post("download.json", {"motorIds": [motor_id], "data": "file"}, session=session)
    out = []
    for r in response.get("results") or []:
        if not isinstance(r, dict) or not r.get("data"):
            continue
        try:
            raw = base64.b64decode(r["data"], validate=False)
        except (ValueError, TypeError):
            raise ThrustCurveError(f"ThrustCurve.org data file {r.get('simfileId')} is not Base64") from None
        try:
            text = raw.decode("utf-8")
        except UnicodeDecodeError:
            text = raw.decode("latin-1")
        out.append(DataFile(str(r.get("motorId", motor_id)), str(r.get("simfileId", "")), str(r.get("format", "RASP")),
                            str(r.get("source", "user")), str(r.get("license", "")), text, str(r.get("infoUrl", "")),
                            str(r.get("dataUrl", ""))))
    if not out:
        raise ThrustCurveError(f"ThrustCurve.org has no data file for motor {motor_id}")
    return out


def choose_file(files: list[DataFile], choice: str | None = None) -> tuple[DataFile, str]:
    """The data file to keep and why: ``choice`` (a simfile id, a unique prefix of one, or its
    1-based number in ThrustCurve.org's order); else the best source (certified, then the
    manufacturer's, then a user's), RASP before RockSim at equal source, first listed first."""
    if choice:
        c = choice.strip()
        if c.isdigit() and 1 <= int(c) <= len(files) and len(c) < 6:
            return files[int(c) - 1], f"data file {c} chosen with --motor-file"
        match = [f for f in files if f.simfile_id == c] or [f for f in files if f.simfile_id.startswith(c)]
        if len(match) != 1:
            listing = "; ".join(f"{i}: {f.describe()}" for i, f in enumerate(files, 1))
            raise ThrustCurveError(f"--motor-file {choice!r} is {'ambiguous' if match else 'not one of'} the motor's "
                                   f"data files ({listing}); give its number or simfile id")
        return match[0], "chosen with --motor-file"
    ranked = sorted(enumerate(files), key=lambda p: (SOURCE_RANK.get(p[1].source, 9),
                                                     p[1].format.lower() != "rasp", p[0]))
    best = ranked[0][1]
    why = f"the best sourced of {len(files)} data files: {SOURCE_TEXT.get(best.source, best.source)}" \
        if len(files) > 1 else "its only data file"
    return best, why
