"""The attitude's data (core.model.Attitude) from a rocket file: normal-force sums, masses, inertia.

Reference values: tests/data/rocketpy_6dof/{ndrt_2020,bella_lui_2020}.json, RocketPy 1.13's own
numbers for the rockets of its NDRT 2020 and Bella Lui notebooks ("rocketpy_derived": per-surface
CN_alpha and CP at Mach 0, the CP, CG at liftoff, static margins and the dry inertia with the
motor), made by bench/rocketpy_6dof_refs.py.  NDRT's positions there are m aft of the nose tip;
Bella Lui's are m from its CG without motor towards the nose (the tip at +1.542 m), turned here into
m from the tip as x_tip = 1.542 - x.  Other checks are hand calculations of the parallel-axis
theorem (I = I_cg + m d^2) and of the [stability] table's definition (docs/rocket-format.md).
"""

import json
import math
import tomllib
from pathlib import Path

import pytest

from rocketfmu import ConfigError, build_model, load_preset
from rocketfmu.aero import center_of_pressure, surface_terms
from rocketfmu.aero.attitude import attitude_tables
from rocketfmu.rocket.config import attitude_note, attitude_source, parse_rocket

DATA = Path(__file__).resolve().parents[1] / "data" / "rocketpy_6dof"

#: preset, RocketPy reference file, x_tip of a reference position x (see the module docstring).
ROCKETS = {"ndrt-2020": ("ndrt_2020.json", lambda x: x),
           "bella-lui-2020": ("bella_lui_2020.json", lambda x: 1.542 - x)}

#: Stated tolerances against RocketPy.  Measured when written: CN_alpha to 1e-9 relative, the
#: CPs to 4e-6 m (the nose's volume by the trapezoid rule), the liftoff CG to 4e-5 m (Bella Lui's
#: 1 g casing flown at the CG), the margins to 1.1e-4 relative, the dry inertia to 0.10 % (NDRT:
#: ours adds the casing's own inertia; Bella Lui: RocketPy's 1 g casing away from the CG).
CN_REL = 0.01
CP_ABS_M = 0.01
CG_ABS_M = 0.005
MARGIN_REL = 0.01
INERTIA_REL = 0.01


def _ref(preset):
    name, tip = ROCKETS[preset]
    return json.loads((DATA / name).read_text())["rocketpy_derived"], tip


def _surfaces(preset):
    """Our surface_terms at Mach 0, named as RocketPy names them (one nose, one transition, one fin set)."""
    g = load_preset(preset).geometry
    nose, tail, fins = surface_terms(g, 0.0)
    return {"Nose Cone": nose, "Tail": tail, "Fins": fins}


@pytest.mark.parametrize("preset", ROCKETS)
@pytest.mark.parametrize("surface", ["Nose Cone", "Fins", "Tail"])
def test_surface_cn_alpha_and_cp_are_rocketpys(preset, surface):
    """Per-surface CN_alpha (RocketPy: nose 2.0, fins 5.057 NDRT / 10.28 Bella Lui, tail -0.834 /
    -0.502, per rad) within 1 %, their CPs within 1 cm."""
    ref, tip = _ref(preset)
    want = next(s for s in ref["surfaces"] if s["name"] == surface)
    cn, x = _surfaces(preset)[surface]
    assert cn == pytest.approx(want["cn_alpha_mach0_per_rad"], rel=CN_REL)
    assert x == pytest.approx(tip(want["center_of_pressure_position_m"]), abs=CP_ABS_M)


@pytest.mark.parametrize("preset", ROCKETS)
def test_cp_is_rocketpys(preset):
    """The CP at Mach 0 (RocketPy: NDRT 2.438 m, Bella Lui 1.542 + 0.4694 m from the tip) within
    1 cm, from center_of_pressure and from the attitude's S1/S0 at its first knot (Mach 0.01)."""
    ref, tip = _ref(preset)
    cfg = load_preset(preset)
    want = tip(ref["center_of_pressure_position_mach0_m"])
    assert center_of_pressure(cfg.geometry, 0.0).cp_m == pytest.approx(want, abs=CP_ABS_M)
    att = build_model(cfg).attitude
    assert att.mach[0] == 0.01
    assert att.cn_alpha_x[0] / att.cn_alpha[0] == pytest.approx(want, abs=CP_ABS_M)


@pytest.mark.parametrize("preset", ROCKETS)
def test_liftoff_cg_and_margin_are_rocketpys(preset):
    """CG at liftoff (RocketPy: NDRT 1.6227 m, Bella Lui 1.542 + 0.0362 m) within 5 mm, static
    margin at liftoff (4.016 / 2.777 cal) and at burnout (4.846 / 3.009 cal) within 1 %."""
    ref, tip = _ref(preset)
    cfg = load_preset(preset)
    model = build_model(cfg)
    att = model.attitude
    cp = att.cn_alpha_x[0] / att.cn_alpha[0]
    d = cfg.geometry.max_diameter_m
    assert att.reference_area_m2 == pytest.approx(math.pi / 4 * d * d)
    cg0, _ = att.cg_and_inertia(model.liftoff_mass_kg)
    assert model.liftoff_mass_kg == pytest.approx(ref["loaded_mass_kg"], rel=1e-4)
    assert cg0 == pytest.approx(tip(ref["center_of_mass_position_t0_m"]), abs=CG_ABS_M)
    assert (cp - cg0) / d == pytest.approx(ref["static_margin_t0_cal"], rel=MARGIN_REL)
    cg1, _ = att.cg_and_inertia(att.dry_mass_kg)
    assert (cp - cg1) / d == pytest.approx(ref["static_margin_burnout_cal"], rel=MARGIN_REL)


@pytest.mark.parametrize("preset", ROCKETS)
def test_dry_inertia_is_rocketpys(preset):
    """The dry inertia with the casing about the dry CG against RocketPy's dry_inertia_with_motor
    I11 (78.42 / 0.7834 kg m^2) within 1 % (ours adds the casing's own inertia, a thin tube:
    +0.081 kg m^2 for NDRT's), the dry mass and CG against its dry_mass_with_motor and
    center_of_dry_mass_position."""
    ref, tip = _ref(preset)
    att = build_model(load_preset(preset)).attitude
    assert att.dry_mass_kg == pytest.approx(ref["dry_mass_with_motor_kg"], rel=1e-9)
    assert att.dry_cg_m == pytest.approx(tip(ref["center_of_dry_mass_position_m"]), abs=CG_ABS_M)
    assert att.dry_inertia_kg_m2 == pytest.approx(ref["dry_inertia_with_motor_kg_m2"]["I11"], rel=INERTIA_REL)


def test_ndrt_inertia_by_the_parallel_axis_theorem():
    """NDRT by hand: structure 18.998 kg at 1.3 m with 73.316 kg m^2 (the notebook's), casing
    1.848 kg and propellant 2.475 kg at the motor's centre 3.391 - 0.35 = 3.041 m, the casing a
    thin tube (L 0.7 m, r 0.0775 m), the propellant a solid cylinder; about the CG at dry mass
    and at liftoff (Attitude.cg_and_inertia)."""
    att = build_model(load_preset("ndrt-2020")).attitude
    ms, xs, i_s, mc, mp, xm, length, r = 18.998, 1.3, 73.316, 1.848, 2.475, 3.041, 0.7, 0.0775
    xd = (ms * xs + mc * xm) / (ms + mc)
    i_d = i_s + ms * (xs - xd) ** 2 + mc * (length ** 2 / 12 + r ** 2 / 2) + mc * (xm - xd) ** 2
    assert att.dry_cg_m == pytest.approx(xd, rel=1e-12)
    assert att.dry_inertia_kg_m2 == pytest.approx(i_d, rel=1e-12)
    assert att.propellant_cg_m == pytest.approx(xm, rel=1e-12)
    assert att.propellant_gyration_m2 == pytest.approx(length ** 2 / 12 + r ** 2 / 4, rel=1e-12)
    assert att.cg_and_inertia(ms + mc) == pytest.approx((xd, i_d), rel=1e-9)
    m0 = ms + mc + mp
    x0 = (ms * xs + (mc + mp) * xm) / m0
    i0 = i_d + (ms + mc) * (xd - x0) ** 2 + mp * (length ** 2 / 12 + r ** 2 / 4) + mp * (xm - x0) ** 2
    assert att.cg_and_inertia(m0) == pytest.approx((x0, i0), rel=1e-9)


def test_tables_are_the_sums_of_the_surface_terms():
    """S0, S1, S2 per Mach = sum CNa_i, sum CNa_i x_i, sum CNa_i x_i^2; S1/S0 is center_of_pressure's CP."""
    g = load_preset("ndrt-2020").geometry
    mach, s0, s1, s2 = attitude_tables(g, (0.1, 0.8, 1.2, 2.0))
    for m, a, b, c in zip(mach, s0, s1, s2):
        t = surface_terms(g, m)
        assert a == pytest.approx(sum(cn for cn, _ in t), rel=1e-12)
        assert c == pytest.approx(sum(cn * x * x for cn, x in t), rel=1e-12)
        cp = center_of_pressure(g, m)
        assert b / a == pytest.approx(cp.cp_m, rel=1e-12) and a == pytest.approx(cp.cn_alpha, rel=1e-12)
    assert s2[0] - s1[0] ** 2 / s0[0] > 0  # the damping sum about the CP is positive (lift spread fore and aft)


# -- rocket files ------------------------------------------------------------------------

BASE = """
name = "t"
{top}
[launch]
angle_deg = 88.0
{sim}
{geometry}
{stability}
[[stage]]
diameter_m = 0.066
structure_mass_kg = 1.2
average_thrust_n = 250.0
burn_time_s = 1.6
propellant_mass_kg = 0.2
motor_dry_mass_kg = 0.1
"""

GEOMETRY = """
[geometry]
motor_length_m = 0.2
{extra}
[geometry.nose]
shape = "ogive"
length_m = 0.25
diameter_m = 0.066
[[geometry.section]]
length_m = 0.75
diameter_m = 0.066
[[geometry.fins]]
count = 3
root_chord_m = 0.12
tip_chord_m = 0.05
span_m = 0.06
sweep_m = 0.06
position_m = 0.88
"""

STABILITY = """
[stability]
{extra}
"""
MARGIN_CN = "margin_cal = 2.0\ncn_alpha = 9.0\n"


def _cfg(top="", sim="", geometry=None, stability=None, stage2=False):
    text = BASE.format(top=top, sim=sim, geometry=GEOMETRY.format(extra=geometry) if geometry is not None else "",
                       stability=STABILITY.format(extra=stability) if stability is not None else "")
    if stage2:
        text += "[[stage]]\ndiameter_m = 0.066\nstructure_mass_kg = 0.5\naverage_thrust_n = 100.0\nburn_time_s = 1.0\n" \
                "propellant_mass_kg = 0.05\n" + ("geometry_length_m = 0.6\n" if geometry is not None else "")
    return parse_rocket(tomllib.loads(text), origin="t.toml")


def test_components_give_the_inertia():
    """[[geometry.mass]]: a point mass and a solid cylinder (length_m, the body's radius 0.033 m),
    by the parallel-axis theorem about their CG; the casing (0.1 kg, a thin tube of the motor's
    0.2 m at the aft end 1.0 m) added about the dry CG."""
    cfg = _cfg(geometry="""[[geometry.mass]]
mass_kg = 0.4
position_m = 0.3
[[geometry.mass]]
mass_kg = 0.8
position_m = 0.7
length_m = 0.4""")
    att = build_model(cfg).attitude
    xs = (0.4 * 0.3 + 0.8 * 0.7) / 1.2
    i_s = 0.4 * (0.3 - xs) ** 2 + 0.8 * (0.4 ** 2 / 12 + 0.033 ** 2 / 4) + 0.8 * (0.7 - xs) ** 2
    xm, mc = 0.9, 0.1
    xd = (1.2 * xs + mc * xm) / 1.3
    i_d = i_s + 1.2 * (xs - xd) ** 2 + mc * (0.2 ** 2 / 12 + 0.033 ** 2 / 2) + mc * (xm - xd) ** 2
    assert att.dry_mass_kg == pytest.approx(1.3) and att.dry_cg_m == pytest.approx(xd, rel=1e-12)
    assert att.dry_inertia_kg_m2 == pytest.approx(i_d, rel=1e-12)
    assert "components" in attitude_source(cfg)


def test_without_inertia_data_a_uniform_rod_and_it_says_so():
    """No inertia_kg_m2 and no components: the structure a uniform rod of the body's 1.0 m, m L^2/12."""
    cfg = _cfg(geometry="cg_m = 0.55")
    att = build_model(cfg).attitude
    xd = (1.2 * 0.55 + 0.1 * 0.9) / 1.3
    i_d = 1.2 / 12 + 1.2 * (0.55 - xd) ** 2 + 0.1 * (0.04 / 12 + 0.033 ** 2 / 2) + 0.1 * (0.9 - xd) ** 2
    assert att.dry_inertia_kg_m2 == pytest.approx(i_d, rel=1e-12)
    assert attitude_note(cfg) is None and "uniform rod" in attitude_source(cfg)


def test_a_given_inertia_scales_with_the_dry_mass():
    """[scales] dry_mass_scale multiplies the structure's mass and its given inertia (the radius of
    gyration kept)."""
    one = build_model(_cfg(geometry="cg_m = 0.55\ninertia_kg_m2 = 0.1")).attitude
    two = build_model(_cfg(top="[scales]\ndry_mass_scale = 2.0", geometry="cg_m = 0.55\ninertia_kg_m2 = 0.1")).attitude
    assert two.dry_mass_kg == pytest.approx(2 * one.dry_mass_kg)
    assert two.dry_cg_m == pytest.approx(one.dry_cg_m) and two.dry_inertia_kg_m2 == pytest.approx(
        2 * one.dry_inertia_kg_m2)


def test_stability_table():
    """[stability]: one Mach knot, the CP margin_cal d behind a constant CG (S1/S0 - x_cg = 2 x
    0.066 m), S0 = cn_alpha referred to the stage's pi d^2/4, S2 = cn_alpha x_cp^2 (all lift at the
    CP), inertia a uniform rod m_liftoff L^2/12 by default, constant through the burn."""
    cfg = _cfg(top="length_m = 1.0", stability=MARGIN_CN)
    assert cfg.stability.margin_cal == 2.0 and cfg.stability.cn_alpha == 9.0 and cfg.stability.length_m == 1.0
    model = build_model(cfg)
    att = model.attitude
    x_cp = 2.0 * 0.066
    assert att.mach == (0.0,) and att.cn_alpha == (9.0,)
    assert att.reference_area_m2 == pytest.approx(math.pi / 4 * 0.066 ** 2)
    m0 = model.liftoff_mass_kg
    for m in (m0, att.dry_mass_kg):
        cg, inertia = att.cg_and_inertia(m)
        assert att.cn_alpha_x[0] / att.cn_alpha[0] - cg == pytest.approx(x_cp, rel=1e-12)
        assert inertia == pytest.approx(m0 * 1.0 ** 2 / 12, rel=1e-12)
    assert att.cn_alpha_x2[0] == pytest.approx(9.0 * x_cp ** 2, rel=1e-12)
    given = build_model(_cfg(stability=MARGIN_CN + "inertia_kg_m2 = 0.25")).attitude
    assert given.cg_and_inertia(m0)[1] == pytest.approx(0.25) and given.cg_and_inertia(1.3)[1] == pytest.approx(0.25)
    assert attitude_note(cfg) is None and "[stability]" in attitude_source(cfg)


#: Every new bad input: the keyword arguments of _cfg and a fragment of its one-line message.
BAD = [
    (dict(geometry="cg_m = 0.55\ninertia_kg_m2 = -1.0"), "[geometry] inertia_kg_m2 = -1.0 must be > 0"),
    (dict(geometry='cg_m = 0.55\ninertia_kg_m2 = "big"'), "[geometry] inertia_kg_m2 = 'big' is not a finite number"),
    (dict(geometry="[[geometry.mass]]\nmass_kg = 1.2\nposition_m = 0.5\nlength_m = 0.0"),
     "[[geometry.mass]] 1: length_m = 0.0 must be > 0"),
    (dict(top="length_m = 1.0", stability="margin_cal = 0.0\ncn_alpha = 9.0"), "[stability] margin_cal = 0.0 must be > 0"),
    (dict(top="length_m = 1.0", stability="margin_cal = -1.5\ncn_alpha = 9.0"),
     "[stability] margin_cal = -1.5 must be > 0"),
    (dict(top="length_m = 1.0", stability="cn_alpha = 9.0"), "[stability] margin_cal is missing"),
    (dict(top="length_m = 1.0", stability="margin_cal = 2.0"), "[stability] cn_alpha is missing"),
    (dict(top="length_m = 1.0", stability='margin_cal = 2.0\ncn_alpha = "nine"'),
     "[stability] cn_alpha = 'nine' is not a finite number"),
    (dict(top="length_m = 1.0", stability="margin_cal = 2.0\ncn_alpha = 0"), "[stability] cn_alpha = 0 must be > 0"),
    (dict(stability=MARGIN_CN + "length_m = -2.0"), "[stability] length_m = -2.0 must be > 0"),
    (dict(stability=MARGIN_CN + "inertia_kg_m2 = 0.0"), "[stability] inertia_kg_m2 = 0.0 must be > 0"),
    (dict(stability=MARGIN_CN), "[stability] length_m is missing"),
    (dict(top="length_m = 1.0", stability=MARGIN_CN + "cp_m = 1.0"), "[stability] unknown field 'cp_m'"),
    (dict(geometry="cg_m = 0.55", stability=MARGIN_CN), "[geometry] and [stability] both given"),
    (dict(sim='[simulation]\nattitude = "yes"'), "[simulation] attitude = 'yes' must be true or false"),
    (dict(sim="[simulation]\nattitude = true"),
     "[simulation] attitude = true but no [geometry] CG or [stability]"),
    (dict(sim="[simulation]\nattitude = true", geometry=""),
     "[simulation] attitude = true but [geometry] has no CG (cg_m or [[geometry.mass]] components)"),
    (dict(sim="[simulation]\nattitude = true", geometry="cg_m = 0.55", stage2=True),
     "[simulation] attitude = true but multistage rockets (2 stages) have no attitude yet"),
]


@pytest.mark.parametrize("kw, fragment", BAD, ids=[f for _, f in BAD])
def test_bad_input_is_one_line_naming_it(kw, fragment):
    with pytest.raises(ConfigError) as exc:
        _cfg(**kw)
    problems = exc.value.problems
    assert any(fragment in p and "\n" not in p for p in problems), problems


def test_a_bad_stability_table_is_not_called_missing():
    """attitude = true with a [stability] table that has errors: its errors, not "no [stability]"."""
    with pytest.raises(ConfigError) as exc:
        _cfg(top="length_m = 1.0", sim="[simulation]\nattitude = true", stability="margin_cal = -1.0\ncn_alpha = 9.0")
    problems = exc.value.problems
    assert any("[stability] margin_cal = -1.0 must be > 0" in p for p in problems), problems
    assert not any("attitude = true but" in p for p in problems), problems


def test_attitude_true_with_thrust_along_the_air_is_refused():
    with pytest.raises(ConfigError) as exc:
        _cfg(sim='[simulation]\nattitude = true\nthrust_direction = "air"', geometry="cg_m = 0.55")
    assert any("attitude = true and thrust_direction = 'air' both given" in p for p in exc.value.problems)


def test_attitude_false_and_multistage_fly_the_point_mass_and_say_so():
    """attitude = false, a multistage rocket and a rocket without the data: FlightModel.attitude is
    None, and attitude_note says why and that the weathercocking drift is not modelled."""
    tail = "the ascent's weathercocking drift is not modelled (thrust follows the flight path)"
    for cfg, why in ((_cfg(sim="[simulation]\nattitude = false", geometry="cg_m = 0.55"),
                      "[simulation] attitude = false"),
                     (_cfg(geometry="cg_m = 0.55", stage2=True), "multistage rockets (2 stages)"),
                     (load_preset("mostly-harmless"), "multistage rockets (2 stages)"),
                     (load_preset("enterprise"), "no [geometry] CG or [stability]"),
                     (_cfg(geometry=""), "[geometry] has no CG")):
        assert build_model(cfg).attitude is None
        note = attitude_note(cfg)
        assert note.startswith(f"{cfg.name}: {why}") and note.endswith(tail), note
    air = _cfg(sim='[simulation]\nthrust_direction = "air"')
    assert attitude_note(air).endswith("(thrust along the air-relative velocity: the axis turns into the wind at once)")
    on = _cfg(sim="[simulation]\nattitude = true", geometry="cg_m = 0.55")
    assert on.attitude is True and build_model(on).attitude is not None and attitude_note(on) is None


@pytest.mark.parametrize("preset", ROCKETS)
def test_presets_keep_their_drag(preset):
    """The presets' [geometry] gives stability and attitude only: the notebooks' Cd still flies
    (NDRT's constant 0.44, Bella Lui's Mach table)."""
    cfg = load_preset(preset)
    model = build_model(cfg)
    assert cfg.drag.profile in ("constant", "table") and attitude_note(cfg) is None
    if preset == "ndrt-2020":
        assert model.drag(0.3) == pytest.approx(0.44)
    else:
        assert model.drag(0.01) == pytest.approx(0.51) and model.drag(0.45) == pytest.approx(0.44)
