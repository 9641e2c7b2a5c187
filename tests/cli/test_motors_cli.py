"""``rocketfmu motors``, rocket files naming a motor, and ``import ork`` finding its motor in the
library (issue 26).  ThrustCurve.org answers from the recordings of tests/data/thrustcurve; every
test points XDG_DATA_HOME, XDG_CACHE_HOME and ROCKETFMU_MOTOR_PATH at its own tmp folders."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from rocketfmu.cli import main

DATA = Path(__file__).parents[1] / "data"
MOTORS = DATA / "motors_rocketpy"
RECORDED = DATA / "thrustcurve"
SYNCOPE = DATA / "ork" / "lra_syncope_or15.03.ork"


def run(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


class _Response:
    status_code = 200

    def __init__(self, body):
        self._body, self.text = body, json.dumps(body)

    def json(self):
        return self._body


class Recorded:
    """A requests session answering from the recordings (endpoint and request body must match)."""

    def __init__(self):
        self.recs = [("download.json" if p.name.startswith("download") else "search.json",
                      *(lambda r: (r["request"], r["response"]))(json.loads(p.read_text())))
                     for p in sorted(RECORDED.glob("*.json"))]
        self.calls = 0

    def post(self, url, json=None, timeout=None):
        self.calls += 1
        for endpoint, request, response in self.recs:
            if url.endswith("/" + endpoint) and request == json:
                return _Response(response)
        raise AssertionError(f"no recording for {url} {json}")


@pytest.fixture
def env(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("ROCKETFMU_MOTOR_PATH", raising=False)
    monkeypatch.delenv("ROCKETFMU_THRUSTCURVE_URL", raising=False)
    monkeypatch.chdir(tmp_path)
    return tmp_path


@pytest.fixture
def web(env, monkeypatch):
    from rocketfmu.rocket import thrustcurve

    session = Recorded()
    monkeypatch.setattr(thrustcurve, "_session", lambda: session)
    return session


@pytest.fixture
def offline(env, monkeypatch):
    monkeypatch.setenv("ROCKETFMU_THRUSTCURVE_URL", "http://127.0.0.1:9/api/v1")  # a closed port: really offline
    monkeypatch.setenv("NO_PROXY", "127.0.0.1")


def home(env) -> Path:
    return env / "data" / "rocketfmu" / "motors"


def test_add_list_and_show(env, capsys):
    code, out, _ = run(capsys, "motors", "add", *sorted(MOTORS.glob("*.eng")))
    assert code == 0 and out.count("\n") == 5 and "AeroTech L1940X, class L, 4317 N s" in out
    code, out, _ = run(capsys, "motors", "list")
    assert code == 0 and f"motor library: {home(env)}" in out and "Cesaroni Technology 4263-L1350-CS" in out
    code, out, _ = run(capsys, "motors", "show", "CTI L1350")
    # Cesaroni_4263L1350-P.eng's header: 75 mm, 486 mm, 2.0245 kg propellant, 3.5707 kg total
    assert code == 0 and "propellant      2.0245 kg" in out and "casing          1.5462 kg" in out
    assert "length          486.0 mm" in out
    code, out, _ = run(capsys, "motors", "show", "L1940X", "--json")
    d = json.loads(out)
    assert d["name"] == "AeroTech L1940X" and d["total_impulse_ns"] == pytest.approx(4317.02, abs=0.01)


def test_show_plots_the_curve(env, capsys):
    code, out, _ = run(capsys, "motors", "show", MOTORS / "Loki_L930-LW.eng", "--plot", env / "l930.png")
    assert code == 0 and (env / "l930.png").read_bytes().startswith(b"\x89PNG") and "Loki Research L930" in out
    code, out, _ = run(capsys, "motors", "show", MOTORS / "Loki_L930-LW.eng", "--plot")
    assert code == 0 and (env / "out" / "motor_L930.png").is_file()


def test_local_search_by_name_class_and_diameter(env, capsys):
    run(capsys, "motors", "add", *sorted(MOTORS.glob("*.eng")))
    code, out, _ = run(capsys, "motors", "search", "1940X", "--local")
    assert code == 0 and "1 motor file(s)" in out and "AeroTech L1940X" in out
    code, out, _ = run(capsys, "motors", "search", "--class", "L", "--diameter", "75", "--local", "--json")
    d = json.loads(out)
    assert sorted(e["designation"] for e in d["library"]) == ["4263-L1350-CS", "L1940X", "L930"]


def test_search_online_from_the_recorded_answer(web, capsys):
    code, out, _ = run(capsys, "motors", "search", "L", "--diameter", "75")
    assert code == 0 and "ThrustCurve.org (ThrustCurve.org): 3 motor(s)" in out
    assert "Cesaroni Technology 4263L1350-CS" in out and "id 5f4294d20002310000000bb1" in out
    code, out, _ = run(capsys, "motors", "search", "L", "--diameter", "75")
    assert "ThrustCurve.org (cache (0.0 h old))" in out and web.calls == 1  # the second answer is the cache's


def test_search_offline_shows_the_library_with_a_warning(offline, env, capsys):
    run(capsys, "motors", "add", MOTORS / "AeroTech_L1940X.eng")
    code, out, err = run(capsys, "motors", "search", "L1940X")
    assert code == 0 and "AeroTech L1940X" in out
    assert err.count("\n") == 1 and "warning: ThrustCurve.org cannot be reached" in err and "library's motors only" in err


def test_offline_and_nothing_local_is_one_error_line(offline, capsys):
    code, out, err = run(capsys, "motors", "search", "M1315W")
    assert code == 2 and out == "" and err.count("\n") == 1
    assert err.startswith("rocketfmu: error: ThrustCurve.org cannot be reached") and "Traceback" not in err
    code, _, err = run(capsys, "motors", "get", "AeroTech L1940X")
    assert code == 2 and err.count("\n") == 1 and "cannot be reached" in err


def test_get_keeps_the_certified_file_and_warns_of_the_other(web, env, capsys):
    code, out, err = run(capsys, "motors", "get", "AeroTech L1940X")
    assert code == 0
    kept = home(env) / "AeroTech_L1940X.eng"
    assert out.startswith(f"{kept}: AeroTech L1940X, 4317 N s") and "certified" in out
    assert 'motor = "AeroTech L1940X"' in out
    # the recorded user file is the certified curve * 0.95: 5.3 % apart
    assert "differ by 5.3% in total impulse" in err and "keeping 5f4294d20002e90000000ab1" in err
    assert kept.read_text() == (MOTORS / "AeroTech_L1940X.eng").read_text()
    code, out, _ = run(capsys, "motors", "show", "L1940X", "--json")
    d = json.loads(out)
    assert d["source"] == "cert" and d["thrustcurve_simfile_id"] == "5f4294d20002e90000000ab1"


def test_get_lists_and_chooses_data_files(web, env, capsys):
    code, out, _ = run(capsys, "motors", "get", "L1940X", "--list-files")
    assert code == 0 and "1: 5f4294d20002e90000000ab2 (RockSim, a user's), 4101 N s" in out
    assert "2: 5f4294d20002e90000000ab1 (RASP, certified" in out and not home(env).exists()
    code, out, _ = run(capsys, "motors", "get", "L1940X", "--motor-file", "1")
    assert code == 0 and (home(env) / "AeroTech_L1940X.rse").is_file() and "chosen with --motor-file" in out


def test_get_by_motor_id(web, env, capsys):
    code, out, _ = run(capsys, "motors", "get", "5f4294d20002310000000aa1")
    assert code == 0 and (home(env) / "AeroTech_L1940X.eng").is_file()


def test_get_of_an_unknown_motor_says_so(web, capsys):
    code, _, err = run(capsys, "motors", "get", "Cesaroni N2500")
    assert code == 2 and "ThrustCurve.org has no motor 'Cesaroni N2500'" in err


@pytest.mark.parametrize("args, message", [(["search"], "give a QUERY"), (["search", "--class", "Z"], "--class 'Z'"),
                                           (["list", "--diameter", "-3"], "--diameter -3.0"),
                                           (["add", "nope.eng"], "file 'nope.eng' not found"),
                                           (["show", "AeroTech L1940X"], 'rocketfmu motors get "AeroTech L1940X"')])
def test_bad_input_is_one_line(env, capsys, args, message):
    code, _, err = run(capsys, "motors", *args)
    assert code == 2 and err.count("\n") == 1 and message in err


# -- rocket files naming a motor ---------------------------------------------------------------------

ROCKET = """name = "{name}"
[launch]
angle_deg = 85.0
rail_length_m = 5.0
[drag]
profile = "small-fins"
[[stage]]
diameter_m = 0.102
structure_mass_kg = 9.5
{motor}
"""


def test_a_rocket_file_naming_a_motor_flies_as_the_one_giving_its_path(env, capsys):
    run(capsys, "motors", "add", *sorted(MOTORS.glob("*.eng")))
    by_name, by_path = env / "by_name.toml", env / "by_path.toml"
    by_name.write_text(ROCKET.format(name="r", motor='motor = "AeroTech L1940X"'))
    shutil.copy(MOTORS / "AeroTech_L1940X.eng", env / "L1940X.eng")
    by_path.write_text(ROCKET.format(name="r", motor='motor_file = "L1940X.eng"'))
    code, a, _ = run(capsys, "simulate", "--rocket", by_name, "--json")
    code2, b, _ = run(capsys, "simulate", "--rocket", by_path, "--json")
    assert code == code2 == 0
    ja, jb = json.loads(a), json.loads(b)
    assert ja == jb and ja["apogee_m"] > 1000.0  # every number equal: the same curve and masses


def test_a_rocket_files_missing_motor_is_one_error_naming_the_get_command(env, capsys):
    f = env / "r.toml"
    f.write_text(ROCKET.format(name="r", motor='motor = "AeroTech M1315W"'))
    code, _, err = run(capsys, "simulate", "--rocket", f)
    assert code == 2 and err.count("\n") == 1 and "stage 1: motor 'AeroTech M1315W' is not in the motor library" in err
    assert 'rocketfmu motors get "AeroTech M1315W"' in err and "needs motor" not in err


@pytest.mark.parametrize("motor, message", [('motor = "L1940X"\nmotor_file = "x.eng"', "both given: choose one"),
                                            ("motor = 3", "must be a motor's name")])
def test_a_bad_motor_field_is_named(env, capsys, motor, message):
    (env / "x.eng").write_text((MOTORS / "AeroTech_L1940X.eng").read_text())
    f = env / "r.toml"
    f.write_text(ROCKET.format(name="r", motor=motor))
    code, _, err = run(capsys, "simulate", "--rocket", f)
    assert code == 2 and message in err


def test_a_motor_from_motor_path_flies(env, capsys, monkeypatch):
    team = env / "team_motors"
    team.mkdir()
    shutil.copy(MOTORS / "Cesaroni_M1670.eng", team)
    monkeypatch.setenv("ROCKETFMU_MOTOR_PATH", str(team))
    f = env / "r.toml"
    f.write_text(ROCKET.format(name="r", motor='motor = "CTI M1670-BS"'))
    code, out, _ = run(capsys, "simulate", "--rocket", f, "--json")
    assert code == 0 and json.loads(out)["apogee_m"] > 1000.0


# -- OpenRocket designs --------------------------------------------------------------------------------


def test_a_team_design_imports_without_motor_once_its_motor_is_in_the_library(env, capsys):
    # LRA's Syncope (OpenRocket 15.03): its configuration fe67a8e5 flies the Cesaroni 4263-L1350-CS,
    # which RocketPy's Cesaroni_4263L1350-P.eng holds (header 4263-L1350-CS-P, maker CTI)
    from rocketfmu.rocket.openrocket import missing_motor_hint

    out_toml = env / "syncope.toml"
    code, _, err = run(capsys, "import", "ork", SYNCOPE, "-o", out_toml, "--config", "4263-L1350-CS")
    assert code == 2 and not out_toml.exists() and "4263-L1350-CS" in err
    # the design names its maker, Cesaroni Technology: the command that gets the motor names it too
    hint = missing_motor_hint(SYNCOPE, "4263-L1350-CS")
    assert 'rocketfmu motors get "Cesaroni Technology 4263-L1350-CS"' in hint and str(home(env)) in hint
    run(capsys, "motors", "add", MOTORS / "Cesaroni_4263L1350-P.eng")
    code, out, err = run(capsys, "import", "ork", SYNCOPE, "-o", out_toml, "--config", "4263-L1350-CS")
    assert code == 0 and "motor(s) 4263-L1350-CS (Cesaroni_4263L1350-P.eng)" in out
    text = out_toml.read_text()
    assert 'motor = "Cesaroni Technology 4263-L1350-CS"' in text and "motor_file" not in text
    code, out, _ = run(capsys, "simulate", "--rocket", out_toml, "--json")
    s = json.loads(out)
    # regression bounds, not a reference: an 11.9 kg, 4 in rocket on a 4280 N s L motor (OpenRocket saved
    # 3017 m for this design's L1115 configuration, 4.9 kN s); ours flew 2431 m when this test was written
    assert code == 0 and 2000.0 < s["apogee_m"] < 3200.0


def test_an_imported_design_with_its_motor_file_beside_it_keeps_the_file(env, capsys):
    d = env / "design"
    d.mkdir()
    shutil.copy(SYNCOPE, d / "syncope.ork")
    shutil.copy(MOTORS / "Cesaroni_4263L1350-P.eng", d / "L1350.eng")
    code, _, _ = run(capsys, "import", "ork", d / "syncope.ork", "-o", d / "s.toml", "--config", "4263-L1350-CS")
    assert code == 0 and 'motor_file = "L1350.eng"' in (d / "s.toml").read_text()



def test_get_of_a_name_of_several_motors_lists_them(web, env, capsys):
    code, _, err = run(capsys, "motors", "get", "L", "--diameter", "75")
    assert code == 2 and err.count("\n") == 1 and "3 motors of ThrustCurve.org match" in err
    assert "Loki Research L930 (id 5f4294d20002310000000cc1" in err and not home(env).exists()
