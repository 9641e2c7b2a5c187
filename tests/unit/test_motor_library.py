"""The local motor library (rocket/library.py): names in the forms teams write them, where it lives,
its index, and the choice among several data files of one motor (issue 26).

The motor files are RocketPy's (tests/data/motors_rocketpy, README there); every test points
XDG_DATA_HOME, XDG_CACHE_HOME and ROCKETFMU_MOTOR_PATH at its own tmp folders."""

from __future__ import annotations

import json
import shutil
import sys
import warnings
from pathlib import Path

import pytest

from rocketfmu.core.errors import ConfigError, DataWarning
from rocketfmu.rocket import library as L

MOTORS = Path(__file__).parents[1] / "data" / "motors_rocketpy"


@pytest.fixture
def env(tmp_path, monkeypatch):
    monkeypatch.setenv("XDG_DATA_HOME", str(tmp_path / "data"))
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "cache"))
    monkeypatch.delenv("ROCKETFMU_MOTOR_PATH", raising=False)
    return tmp_path


@pytest.fixture
def lib(env):
    """The default library with RocketPy's five motor files added."""
    lib = L.MotorLibrary.default()
    for f in sorted(MOTORS.glob("*.eng")):
        lib.add(f)
    return L.MotorLibrary.default()


@pytest.mark.parametrize("text, ns, cls, avg, prop, delay, name", [
    ("L1940X", "", "L", "1940", "X", "", "L1940X"),
    ("4263-L1350-CS-P", "4263", "L", "1350", "CS", "P", "4263-L1350-CS"),   # Cesaroni, RocketPy's header
    ("4263-L1350-CS", "4263", "L", "1350", "CS", "", "4263-L1350-CS"),      # OpenRocket's designation
    ("K1000T-P", "", "K", "1000", "T", "P", "K1000T"),
    ("1281-K360-WH-13A", "1281", "K", "360", "WH", "13A", "1281-K360-WH"),
    ("I345-15A", "", "I", "345", "", "15A", "I345"),
    ("L1115-0", "", "L", "1115", "", "0", "L1115"),
    ("1/2A6-2", "", "1/2A", "6", "", "2", "1/2A6"),
    ("1940X", "", "", "1940", "X", "", "1940X"),
    ("l1940x", "", "L", "1940", "X", "", "L1940X"),
])
def test_designations_are_taken_apart(text, ns, cls, avg, prop, delay, name):
    d = L.parse_designation(text)
    assert (d.ns, d.cls, d.avg, d.prop, d.delay, d.name) == (ns, cls, avg, prop, delay, name)


def test_a_text_that_is_no_designation_is_not_parsed():
    assert not L.parse_designation("Estes").parsed() and L.parse_designation("Estes").name == "Estes"


@pytest.mark.parametrize("impulse, letter", [(2.5, "A"), (2.51, "B"), (4317.0, "L"), (5120.0, "L"), (5120.1, "M"),
                                             (10369.0, "N"), (1.0, "1/2A"), (0.5, "1/4A"), (0.3, "1/8A")])
def test_impulse_classes_double_per_letter(impulse, letter):
    # NAR/TRA classes: A is 1.26-2.50 N s, each letter doubles the upper limit (L: 2560.01-5120 N s)
    assert L.impulse_class(impulse) == letter


@pytest.mark.parametrize("given, canonical", [("CTI", "Cesaroni Technology"), ("Cesaroni", "Cesaroni Technology"),
                                              ("AT", "AeroTech"), ("aerotech", "AeroTech"), ("Loki", "Loki Research"),
                                              ("Acme Motors", "Acme Motors"), ("", None)])
def test_manufacturers_by_name_or_abbreviation(given, canonical):
    assert L.canonical_manufacturer(given) == canonical


# -- where it lives ---------------------------------------------------------------------------


def test_the_library_lives_in_xdg_data_home(env):
    assert L.library_home() == env / "data" / "rocketfmu" / "motors"


def test_without_xdg_the_platform_folder(monkeypatch, tmp_path):
    monkeypatch.delenv("XDG_DATA_HOME", raising=False)
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setattr(sys, "platform", "linux")
    assert L.library_home() == tmp_path / ".local" / "share" / "rocketfmu" / "motors"
    monkeypatch.setattr(sys, "platform", "darwin")
    assert L.library_home() == tmp_path / "Library" / "Application Support" / "rocketfmu" / "motors"
    monkeypatch.setattr(sys, "platform", "win32")
    monkeypatch.setenv("LOCALAPPDATA", str(tmp_path / "AppData" / "Local"))
    assert L.library_home() == tmp_path / "AppData" / "Local" / "rocketfmu" / "motors"


def test_a_relative_xdg_data_home_is_ignored(monkeypatch, tmp_path):
    # the XDG base directory spec: relative paths are invalid and ignored
    monkeypatch.setenv("XDG_DATA_HOME", "relative/data")
    monkeypatch.setenv("HOME", str(tmp_path))
    monkeypatch.setattr(sys, "platform", "linux")
    assert L.library_home() == tmp_path / ".local" / "share" / "rocketfmu" / "motors"


def test_an_absent_library_is_empty_and_not_created(env):
    lib = L.MotorLibrary.default()
    assert lib.entries() == [] and not lib.home.exists()


# -- finding motors ----------------------------------------------------------------------------


@pytest.mark.parametrize("name", ["AeroTech L1940X", "L1940X", "1940X", "L1940", "AT L1940X", "aerotech l1940x",
                                  "L1940X-P"])
def test_aerotech_l1940x_by_every_form_of_its_name(lib, name):
    e = lib.resolve(name)
    assert e.path.name == "AeroTech_L1940X.eng" and e.name == "AeroTech L1940X"


@pytest.mark.parametrize("name", ["Cesaroni Technology 4263-L1350-CS", "CTI L1350", "Cesaroni 4263-L1350-CS-P",
                                  "L1350-CS", "4263L1350CS", "L1350"])
def test_cesaroni_l1350_by_every_form_of_its_name(lib, name):
    e = lib.resolve(name)
    assert e.path.name == "Cesaroni_4263L1350-P.eng" and e.manufacturer == "Cesaroni Technology"


def test_the_entry_holds_what_the_file_says(lib):
    e = lib.resolve("AeroTech L1940X")
    # AeroTech_L1940X.eng's header: 75 mm, 560.4 mm, 1.8234318 kg propellant, 3.855515 kg total
    assert e.diameter_m == pytest.approx(0.075) and e.length_m == pytest.approx(0.5604)
    assert e.propellant_mass_kg == pytest.approx(1.8234318) and e.total_mass_kg == pytest.approx(3.855515)
    assert e.casing_mass_kg == pytest.approx(3.855515 - 1.8234318)
    assert e.impulse_class == "L" and 2560 < e.total_impulse_ns <= 5120 and e.source == "file"


def test_the_wrong_manufacturer_does_not_match(lib):
    with pytest.raises(ConfigError, match="'Cesaroni L1940X' is not in the motor library"):
        lib.resolve("Cesaroni L1940X")


def test_searches_by_manufacturer_class_and_diameter(lib):
    names = lambda es: sorted(e.designation for e in es)  # noqa: E731
    assert names(lib.search("CTI")) == ["4263-L1350-CS", "M1670-BS"]
    assert names(lib.search(manufacturer="AeroTech")) == ["L1940X", "M1939W"]
    assert names(lib.search(impulse_class="L")) == ["4263-L1350-CS", "L1940X", "L930"]
    assert names(lib.search("M")) == ["M1670-BS", "M1939W"]  # a class letter alone: the designation's class
    assert names(lib.search(diameter_mm=98)) == ["M1939W"]
    # Loki writes 76 mm for its 75 mm motors: within DIAMETER_TOLERANCE_MM
    assert names(lib.search(impulse_class="L", diameter_mm=75)) == ["4263-L1350-CS", "L1940X", "L930"]


def test_a_name_of_several_motors_is_an_error_naming_them(lib):
    with pytest.raises(ConfigError) as exc:
        lib.resolve("L")
    text = str(exc.value)
    assert "matches 3 motors" in text and "AeroTech L1940X" in text and "give the manufacturer" in text


def test_a_missing_motor_says_how_to_get_it(lib):
    with pytest.raises(ConfigError) as exc:
        lib.resolve("AeroTech M1315W")
    text = str(exc.value)
    assert "\n" not in text
    assert 'rocketfmu motors get "AeroTech M1315W"' in text and "rocketfmu motors add FILE.eng" in text
    assert str(lib.home) in text


def test_motor_path_folders_are_searched_after_the_home(env, monkeypatch):
    a, b = env / "team_a", env / "team_b" / "deep"
    b.mkdir(parents=True)
    a.mkdir()
    shutil.copy(MOTORS / "AeroTech_L1940X.eng", a)
    shutil.copy(MOTORS / "Loki_L930-LW.eng", b)
    monkeypatch.setenv("ROCKETFMU_MOTOR_PATH", f"{a}:{env / 'team_b'}")
    lib = L.MotorLibrary.default()
    assert lib.resolve("L930").path == b / "Loki_L930-LW.eng"  # folders are searched recursively
    assert lib.resolve("L1940X").path == a / "AeroTech_L1940X.eng"
    assert not lib.home.exists()  # reading never creates the home


# -- the index -----------------------------------------------------------------------------------


def test_files_copied_in_by_hand_are_indexed(env):
    home = L.library_home()
    home.mkdir(parents=True)
    shutil.copy(MOTORS / "AeroTech_M1939W.eng", home)
    assert [e.designation for e in L.MotorLibrary.default().entries()] == ["M1939W"]
    index = json.loads((home / "index.json").read_text())
    assert index["version"] == L.INDEX_VERSION and len(index["files"]) == 1


def test_the_index_follows_changed_and_removed_files(lib):
    f = lib.home / "AeroTech_L1940X.eng"
    text = f.read_text().replace("L1940X 75", "L1941X 75")
    f.write_text(text)
    fresh = L.MotorLibrary.default()
    assert fresh.search("L1941X") and not fresh.search("L1940X")
    f.unlink()
    again = L.MotorLibrary.default()
    assert not again.search("L1941X")
    assert str(f.resolve()) not in json.loads((lib.home / "index.json").read_text())["files"]


def test_a_damaged_index_is_rebuilt_with_a_warning(lib):
    (lib.home / "index.json").write_text("{not json")
    with pytest.warns(DataWarning, match="index is damaged"):
        entries = L.MotorLibrary.default().entries()
    assert len(entries) == 5


def test_a_broken_motor_file_is_skipped_with_a_warning(lib):
    (lib.home / "broken.eng").write_text("L999 75 500 P not-a-number 3 AT\n0 0\n1 100\n")
    with pytest.warns(DataWarning, match="broken.eng skipped"):
        entries = L.MotorLibrary.default().entries()
    assert len(entries) == 5


# -- adding -----------------------------------------------------------------------------------------


def test_add_refuses_a_csv_curve(env, data_dir):
    with pytest.raises(ConfigError, match="a CSV curve has neither"):
        L.MotorLibrary.default().add(data_dir / "thrust_loadcell_negative.csv")


def test_add_refuses_a_file_whose_name_is_no_designation(env, data_dir):
    # motor_bom_noheader.eng has no header line: its motor is named after the file
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        with pytest.raises(ConfigError, match="is not a motor designation"):
            L.MotorLibrary.default().add(data_dir / "motor_bom_noheader.eng")


def test_add_refuses_to_replace_another_file_of_the_same_name(lib, tmp_path):
    other = tmp_path / "AeroTech_L1940X.eng"
    other.write_text((MOTORS / "AeroTech_L1940X.eng").read_text().replace("2289.184", "2300.0"))
    with pytest.raises(ConfigError, match="exists with other content; give --force"):
        lib.add(other)
    lib.add(MOTORS / "AeroTech_L1940X.eng")  # the same file again is fine
    assert lib.add(other, overwrite=True).max_thrust_n == pytest.approx(2300.0)


# -- several data files of one motor -------------------------------------------------------------------


def _scaled_copy(src: Path, dest: Path, factor: float) -> None:
    lines = []
    for ln in src.read_text().splitlines():
        b = ln.split(";")[0].split()
        lines.append(f"{b[0]} {float(b[1]) * factor:.3f}" if len(b) == 2 else ln)
    dest.write_text("\n".join(lines) + "\n")


def test_among_data_files_the_certified_one_flies_and_a_3_percent_difference_is_told(lib, tmp_path):
    user = tmp_path / "L1940X_user.eng"
    _scaled_copy(MOTORS / "AeroTech_L1940X.eng", user, 0.95)  # 5 % less impulse
    lib.add(user, source="user")
    cert = tmp_path / "L1940X_cert.eng"
    shutil.copy(MOTORS / "AeroTech_L1940X.eng", cert)
    lib.add(cert, source="cert")
    fresh = L.MotorLibrary.default()
    with pytest.warns(DataWarning, match=r"3 data files of AeroTech L1940X differ by 5\.3% in total impulse; "
                                         r"flying .*L1940X_cert.eng .*certified"):
        assert fresh.resolve("L1940X").path.name == "L1940X_cert.eng"


def test_data_files_within_3_percent_fly_without_a_warning(lib, tmp_path):
    near = tmp_path / "L1940X_near.eng"
    _scaled_copy(MOTORS / "AeroTech_L1940X.eng", near, 0.99)
    lib.add(near, source="mfr")
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        assert L.MotorLibrary.default().resolve("L1940X").path.name == "L1940X_near.eng"  # mfr before 'file'


def test_a_missing_motor_path_folder_is_told(env, monkeypatch):
    monkeypatch.setenv("ROCKETFMU_MOTOR_PATH", str(env / "nowhere"))
    with pytest.warns(DataWarning, match="ROCKETFMU_MOTOR_PATH folder .*nowhere' not found"):
        assert L.MotorLibrary.default().entries() == []


def test_a_broken_file_is_told_each_time_until_fixed(lib):
    bad = lib.home / "broken.eng"
    bad.write_text("L999 75 500 P not-a-number 3 AT\n0 0\n1 100\n")
    for _ in range(2):  # the second time from the index, without reading the file again
        with pytest.warns(DataWarning, match="broken.eng skipped .*not a number"):
            assert len(L.MotorLibrary.default().entries()) == 5
    shutil.copy(MOTORS / "AeroTech_L1940X.eng", bad)
    assert len(L.MotorLibrary.default().entries()) == 6
