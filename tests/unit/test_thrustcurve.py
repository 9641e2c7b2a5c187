"""ThrustCurve.org's API client (rocket/thrustcurve.py) against recorded responses in the documented
v1 format (tests/data/thrustcurve, README there), the cache, and the real offline path (issue 26).

No test needs the network: a fake session answers from the recordings, and the offline tests
point ROCKETFMU_THRUSTCURVE_URL at a closed local port, which requests really fails to reach."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path

import pytest

from rocketfmu.core.errors import DataWarning
from rocketfmu.rocket import thrustcurve as tc

RECORDED = Path(__file__).parents[1] / "data" / "thrustcurve"
CLOSED_PORT_URL = "http://127.0.0.1:9/api/v1"  # the discard port: nothing listens on it here


class FakeResponse:
    def __init__(self, status, body):
        self.status_code = status
        self._body = body
        self.text = body if isinstance(body, str) else json.dumps(body)

    def json(self):
        if isinstance(self._body, str):
            return json.loads(self._body)
        return self._body


class FakeSession:
    """Answers a POST with the recording whose endpoint and request body it matches."""

    def __init__(self, *names):
        self.recordings = []
        for n in names:
            rec = json.loads((RECORDED / n).read_text())
            endpoint = "download.json" if n.startswith("download") else "search.json"
            self.recordings.append((endpoint, rec["request"], rec["response"]))
        self.calls = []

    def post(self, url, json=None, timeout=None):
        self.calls.append((url, json, timeout))
        for endpoint, request, response in self.recordings:
            if url.endswith("/" + endpoint) and request == json:
                return FakeResponse(200, response)
        raise AssertionError(f"no recording for {url} {json}")


@pytest.fixture
def env(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("ROCKETFMU_MOTOR_PATH", raising=False)
    monkeypatch.delenv("ROCKETFMU_THRUSTCURVE_URL", raising=False)
    return tmp_path


@pytest.mark.parametrize("query, kw, body", [
    ("L1940X", {}, {"commonName": "L1940"}),
    ("AeroTech L1940X", {}, {"manufacturer": "AeroTech", "commonName": "L1940"}),
    ("CTI 4263-L1350-CS", {}, {"manufacturer": "Cesaroni Technology", "commonName": "L1350"}),
    ("L", {"diameter_mm": 75.0}, {"impulseClass": "L", "diameter": 75.0}),
    (None, {"impulse_class": "l", "manufacturer": "Loki"}, {"impulseClass": "L", "manufacturer": "Loki"}),
    ("1940X", {}, {"designation": "1940X"}),
])
def test_search_criteria_as_the_api_documents_them(query, kw, body):
    assert tc.search_criteria(query, **kw) == {**body, "maxResults": 50}


def test_a_search_needs_a_criterion():
    with pytest.raises(tc.ThrustCurveError, match="needs a name"):
        tc.search_criteria(None)


def test_a_recorded_search_is_read_in_si(env):
    s = FakeSession("search_L1940.json")
    found, where = tc.search(tc.search_criteria("L1940X"), session=s)
    assert where == "ThrustCurve.org" and len(found) == 1
    m = found[0]
    assert (m.motor_id, m.name, m.common_name, m.impulse_class) == ("5f4294d20002310000000aa1", "AeroTech L1940X",
                                                                     "L1940", "L")
    assert m.diameter_m == pytest.approx(0.075) and m.length_m == pytest.approx(0.560)
    assert m.total_mass_kg == pytest.approx(3.8555) and m.propellant_mass_kg == pytest.approx(1.8234)
    assert m.total_impulse_ns == pytest.approx(4317.0) and m.data_files == 2
    assert s.calls[0][0] == "https://www.thrustcurve.org/api/v1/search.json" and s.calls[0][2] == tc.TIMEOUT_S


def test_search_answers_are_cached(env):
    crit = tc.search_criteria("L1940X")
    tc.search(crit, session=FakeSession("search_L1940.json"))
    s2 = FakeSession("search_L1940.json")
    found, where = tc.search(crit, session=s2)
    assert s2.calls == [] and where.startswith("cache") and found[0].designation == "L1940X"
    files = list((env / "cache" / "rocketfmu" / "thrustcurve").glob("search-*.json"))
    assert len(files) == 1 and json.loads(files[0].read_text())["criteria"] == crit
    s3 = FakeSession("search_L1940.json")
    tc.search(crit, session=s3, refresh=True)
    assert len(s3.calls) == 1


def test_an_old_cached_answer_serves_offline_with_a_warning(env, monkeypatch):
    crit = tc.search_criteria("L1940X")
    tc.search(crit, session=FakeSession("search_L1940.json"))
    f = next((env / "cache" / "rocketfmu" / "thrustcurve").glob("search-*.json"))
    old = json.loads(f.read_text())
    old["fetched"] = time.time() - 3 * 86400.0  # older than CACHE_MAX_AGE_S
    f.write_text(json.dumps(old))
    monkeypatch.setenv("ROCKETFMU_THRUSTCURVE_URL", CLOSED_PORT_URL)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1")
    # the cache key holds the API's address: the same criteria under the closed port has no cache
    with pytest.raises(tc.ThrustCurveError):
        tc.search(crit)
    monkeypatch.delenv("ROCKETFMU_THRUSTCURVE_URL")

    class Offline:
        def post(self, url, json=None, timeout=None):
            import requests

            raise requests.ConnectionError("[Errno 101] Network is unreachable")

    with pytest.warns(DataWarning, match="cannot be reached .*using the cached answer of 3 days ago"):
        found, where = tc.search(crit, session=Offline())
    assert found[0].designation == "L1940X" and where == "cache (3 days old)"


def test_offline_is_one_clear_line(env, monkeypatch):
    monkeypatch.setenv("ROCKETFMU_THRUSTCURVE_URL", CLOSED_PORT_URL)
    monkeypatch.setenv("NO_PROXY", "127.0.0.1")
    with pytest.raises(tc.ThrustCurveError) as exc:
        tc.search(tc.search_criteria("L1940X"))
    text = str(exc.value)
    assert "\n" not in text and text.startswith("ThrustCurve.org cannot be reached (http://127.0.0.1:9/api/v1/search.json")
    assert "rocketfmu motors add FILE" in text


def test_offline_flag_uses_the_cache_only(env):
    with pytest.raises(tc.ThrustCurveError, match="no cached ThrustCurve.org answer"):
        tc.search(tc.search_criteria("L1940X"), offline=True)


@pytest.mark.parametrize("response, message", [
    (FakeResponse(503, "Service Unavailable"), "answered HTTP 503 to .*: Service Unavailable"),
    (FakeResponse(200, "<html>maintenance</html>"), "is not JSON"),
    (FakeResponse(200, {"error": 'Invalid commonName value "Q9".'}), 'ThrustCurve.org: Invalid commonName value'),
])
def test_server_failures_are_one_line(env, response, message):
    class S:
        def post(self, url, json=None, timeout=None):
            return response

    with pytest.raises(tc.ThrustCurveError, match=message):
        tc.search({"commonName": "Q9"}, session=S())


def test_a_timeout_is_one_line(env):
    class S:
        def post(self, url, json=None, timeout=None):
            import requests

            raise requests.ReadTimeout("read timed out")

    with pytest.raises(tc.ThrustCurveError, match=r"did not answer within 30 s"):
        tc.post("search.json", {"commonName": "L1940"}, session=S())


def test_a_recorded_download_decodes_both_data_files(env):
    files = tc.download("5f4294d20002310000000aa1", session=FakeSession("download_L1940X.json"))
    assert [(f.format, f.source, f.suffix) for f in files] == [("RockSim", "user", ".rse"), ("RASP", "cert", ".eng")]
    assert files[1].text.startswith("; from TMT document") and "<engine " in files[0].text


def test_the_certified_file_is_chosen_and_said_so(env):
    files = tc.download("5f4294d20002310000000aa1", session=FakeSession("download_L1940X.json"))
    best, why = tc.choose_file(files)
    assert best.simfile_id == "5f4294d20002e90000000ab1" and "certified" in why and "2 data files" in why
    assert tc.choose_file(files, "1")[0].source == "user"
    assert tc.choose_file(files, "5f4294d20002e90000000ab2")[0].format == "RockSim"
    with pytest.raises(tc.ThrustCurveError, match="is ambiguous"):
        tc.choose_file(files, "5f4294d2")
    with pytest.raises(tc.ThrustCurveError, match="not one of"):
        tc.choose_file(files, "ffff")


def test_a_downloaded_file_reads_into_a_motor_that_flies(env, tmp_path):
    from rocketfmu.flight.simulate import settings_for, simulate
    from rocketfmu.rocket import build_model, load_rocket
    from rocketfmu.rocket.motors import read_motor

    files = tc.download("5f4294d20002310000000aa1", session=FakeSession("download_L1940X.json"))
    best, _ = tc.choose_file(files)
    f = tmp_path / f"AeroTech_L1940X{best.suffix}"
    f.write_text(best.text)
    m = read_motor(f)
    assert m.name == "L1940X" and m.propellant_mass_kg == pytest.approx(1.8234318)
    rocket = tmp_path / "r.toml"
    rocket.write_text(f'name = "r"\n[[stage]]\ndiameter_m = 0.1\nstructure_mass_kg = 12.0\nmotor_file = "{f.name}"\n')
    cfg = load_rocket(rocket)
    s = simulate(build_model(cfg), settings_for(cfg)).summary
    assert 1000.0 < s.apogee_m < 5000.0  # a 12 kg rocket on an L motor: kilometres, not metres nor tens of km


def test_requests_is_not_needed_to_import_the_client():
    # the local library works without the motors extra: the module imports requests only to ask the web
    import subprocess
    import sys

    code = ("import sys; sys.modules['requests'] = None; import rocketfmu.rocket.thrustcurve as t; "
            "import rocketfmu.rocket.library; print('ok')")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src")})
    assert out.stdout.strip() == "ok", out.stderr


def test_without_requests_asking_the_web_says_which_extra_to_install(tmp_path):
    import subprocess
    import sys

    code = ("import sys; sys.modules['requests'] = None\n"
            "from rocketfmu.rocket import thrustcurve as t\n"
            "try:\n    t.post('search.json', {'commonName': 'L1940'})\n"
            "except t.ThrustCurveError as e:\n    print(e)\n")
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                         env={**os.environ, "PYTHONPATH": str(Path(__file__).parents[2] / "src"),
                              "XDG_CACHE_HOME": str(tmp_path), "XDG_DATA_HOME": str(tmp_path)})
    assert "pip install 'rocketfmu[motors]'" in out.stdout, out.stderr
