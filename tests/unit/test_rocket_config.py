"""Rocket TOML: every preset loads; validation collects every problem with field and value."""

import pytest

from rocketfmu import ConfigError, build_model, load_preset, load_rocket, preset_names
from rocketfmu.rocket import parse_drag_option

THESIS_PRESETS = ["enterprise", "irec", "intro", "model", "mostly-harmless", "jot-at"]


def test_all_presets_present():
    assert set(THESIS_PRESETS + ["ndrt-2020", "bella-lui-2020"]) <= set(preset_names())


@pytest.mark.parametrize("name", THESIS_PRESETS + ["ndrt-2020", "bella-lui-2020"])
def test_preset_builds(name):
    cfg = load_preset(name)
    model = build_model(cfg)
    assert 1 <= len(model.stages) <= 4
    assert model.liftoff_mass_kg > 0


@pytest.mark.parametrize("name, stages, mass", [
    # Thesis RocketandMotor_Parameters.m: total mass mt = sum(ms + mp)
    ("enterprise", 1, 2.441 + 1.4), ("irec", 1, 17.592 + 9.425), ("intro", 1, 0.1142 + 0.0108),
    ("model", 1, 0.0692 + 0.0108), ("mostly-harmless", 2, 8.362 + 4.452 + 11.013 + 4.349),
    ("jot-at", 2, 9.551 + 3.950 + 10.429 + 5.309),
    # RocketPy NDRT parameters: 18.998 + 1.848 casing + 2.475 propellant = 23.321 kg liftoff
    ("ndrt-2020", 1, 23.321), ("bella-lui-2020", 1, 19.051),
])
def test_preset_masses(name, stages, mass):
    model = build_model(load_preset(name))
    assert len(model.stages) == stages
    assert model.liftoff_mass_kg == pytest.approx(mass, rel=1e-9)


def test_flightlog_rocket_files_match_presets(flightlogs):
    for folder, preset in (("ndrt_2020", "ndrt-2020"), ("bella_lui_2020", "bella-lui-2020")):
        a = build_model(load_rocket(flightlogs / folder / "rocket.toml"))
        b = build_model(load_preset(preset))
        assert a == b


def test_collects_every_problem(tmp_path):
    f = tmp_path / "bad.toml"
    f.write_text("""
name = "bad"
colour = "red"
[launch]
angle_deg = 120
[[stage]]
diameter_m = 0.1
structure_mass_kg = -2.0
average_thrust_n = 100
""")
    with pytest.raises(ConfigError) as exc:
        load_rocket(f)
    problems = exc.value.problems
    text = str(exc.value)
    assert "bad.toml" in text
    assert any("colour" in p for p in problems)
    assert any("structure_mass_kg = -2.0 must be > 0" in p for p in problems)
    assert any("angle_deg = 120" in p and "0 and 90" in p for p in problems)
    assert any("burn_time_s" in p for p in problems)  # average thrust without burn time
    assert len(problems) >= 4


@pytest.mark.parametrize("body, match", [
    ('name = "x"\n', "at least one"),
    ('name = "x"\n' + '[[stage]]\ndiameter_m=0.1\nstructure_mass_kg=1\naverage_thrust_n=1\nburn_time_s=1\n' * 5,
     "1 to 4 are allowed"),
    ('name = "x"\n[drag]\nprofile = "huge-fins"\n[[stage]]\ndiameter_m=0.1\nstructure_mass_kg=1\n'
     'average_thrust_n=1\nburn_time_s=1\n', "huge-fins"),
    ('name = "x"\n[launch]\ndeflection = true\n[[stage]]\ndiameter_m=0.1\nstructure_mass_kg=1\n'
     'average_thrust_n=1\nburn_time_s=1\n', "rod_radius_m"),
    ('name = "x"\n[[stage]]\ndiameter_m=0.1\nstructure_mass_kg=1\nmotor_file="nope.eng"\n', "not found"),
    ('name = "x"\n[drag]\nmach=[0,1,0.5]\ncd=[1,-1,1]\n[[stage]]\ndiameter_m=0.1\nstructure_mass_kg=1\n'
     'average_thrust_n=1\nburn_time_s=1\n', "must be >= 0"),
    ('name = "x\n', "not valid TOML"),
])
def test_invalid_files(tmp_path, body, match):
    f = tmp_path / "r.toml"
    f.write_text(body)
    with pytest.raises(Exception, match=match):
        load_rocket(f)


def test_overrides_are_validated():
    with pytest.raises(ConfigError, match="angle_deg = 120"):
        load_preset("enterprise").with_overrides(angle_deg=120.0)


def test_negative_deflected_angle_is_config_error():
    with pytest.raises(ConfigError, match="negative"):
        build_model(load_preset("model").with_overrides(angle_deg=3.0, deflection=True))


@pytest.mark.parametrize("spec, profile", [("constant:0.44", "constant"), ("delta-fins", "delta-fins")])
def test_drag_option(spec, profile):
    assert parse_drag_option(spec).profile == profile


def test_drag_option_csv(tmp_path):
    f = tmp_path / "cd.csv"
    f.write_text("mach,cd\n0,0.5\n1,0.8\n2,0.6\n")
    d = parse_drag_option(str(f))
    assert d.mach == (0.0, 1.0, 2.0) and d.cd_table == (0.5, 0.8, 0.6)


@pytest.mark.parametrize("text", ["constant:x", "bogus"])
def test_drag_option_errors(text):
    with pytest.raises(ConfigError, match="--drag"):
        parse_drag_option(text)
