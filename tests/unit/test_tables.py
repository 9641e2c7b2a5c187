"""Drag profiles (thesis tables 2.1-2.4) and thrust-curve arithmetic."""

import pytest

from rocketfmu.core.tables import DRAG_PROFILES, Table1D, ThrustCurve


@pytest.mark.parametrize("name, mach, cd", [
    # Knots straight from the thesis: Table 2.1 (no fins), SmallFins.m (small fins; Table 2.2's
    # repeated 3.96 corrected to 2.96 as in the code), Table 2.3 (large fins), Table 2.4 (delta fins).
    ("no-fins", 0.4, 0.30), ("no-fins", 1.03, 0.66), ("no-fins", 4.65, 0.24),
    ("small-fins", 0.6, 0.50), ("small-fins", 1.0, 1.15), ("small-fins", 2.96, 0.44),
    ("large-fins", 2.0, 1.37), ("large-fins", 2.36, 0.75), ("large-fins", 0.0, 0.5),
    ("delta-fins", 1.0, 1.06), ("delta-fins", 1.2, 0.95), ("delta-fins", 3.96, 0.57),
])
def test_profiles_hit_thesis_knots(name, mach, cd):
    assert DRAG_PROFILES[name](mach) == pytest.approx(cd, abs=1e-12)


def test_profile_interpolates_linearly_and_holds_past_ends():
    small = DRAG_PROFILES["small-fins"]
    # midway between (0.8, 0.59) and (0.9, 0.7)
    assert small(0.85) == pytest.approx(0.645, abs=1e-12)
    assert small(9.0) == pytest.approx(0.31)
    assert small(-1.0) == pytest.approx(0.55)


def test_table_rejects_non_increasing_knots():
    with pytest.raises(ValueError, match="increase strictly"):
        Table1D((0.0, 1.0, 1.0), (1.0, 2.0, 3.0))


def test_constant_curve_has_average_impulse():
    c = ThrustCurve.constant(1422.0, 2.0)
    assert c.total_impulse_ns == pytest.approx(2844.0)
    assert c(1.0) == 1422.0 and c(2.5) == 0.0
    assert c.impulse_at(0.5) == pytest.approx(711.0)


def test_curve_impulse_is_exact_trapezoid():
    # (0,0)-(1,100)-(3,100)-(4,0): impulse 50 + 200 + 50 = 300 N s
    c = ThrustCurve.from_points([(1.0, 100.0), (3.0, 100.0), (4.0, 0.0)])
    assert c.t[0] == 0.0  # (0, 0) prepended as RASP implies
    assert c.total_impulse_ns == pytest.approx(300.0)
    assert c.impulse_at(0.5) == pytest.approx(0.5 * 0.5 * 50.0)
    assert c.impulse_at(3.5) == pytest.approx(250.0 + 0.5 * (100.0 + 50.0) * 0.5)
    assert c(0.5) == pytest.approx(50.0)


@pytest.mark.parametrize("points, message", [
    ([(0.0, 1.0)], "at least two"),
    ([(0.0, 1.0), (0.0, 2.0)], "increase strictly"),
    ([(0.0, 1.0), (1.0, -2.0)], "negative thrust"),
])
def test_curve_validation(points, message):
    with pytest.raises(ValueError, match=message):
        ThrustCurve(tuple(p[0] for p in points), tuple(p[1] for p in points))


def test_table2d_is_bilinear_and_held_past_its_ends():
    """Cd(Mach, altitude): each row linear in Mach, then linear in altitude; clamped outside."""
    from rocketfmu.core.tables import Table2D

    t = Table2D((0.0, 1.0, 2.0), (0.0, 1000.0), ((0.4, 0.6, 0.5), (0.5, 0.7, 0.6)))
    assert t(0.5, 0.0) == pytest.approx(0.5)
    assert t(0.5, 500.0) == pytest.approx(0.55)  # midway in both: mean of 0.5 and 0.6
    assert t(1.5, 250.0) == pytest.approx(0.55 + 0.25 * 0.1)
    assert t(-1.0, -50.0) == 0.4 and t(5.0, 9e9) == 0.6
    assert t.y == (0.4, 0.6, 0.5, 0.5, 0.7, 0.6)


def test_table2d_core_lookup_equals_the_table():
    """The force model's lookup (rows concatenated, model._cd_rows) is the table's own formula."""
    import random

    from rocketfmu.core.model import _cd_rows
    from rocketfmu.core.tables import Table2D

    rnd = random.Random(3)
    mach = (0.01, 0.3, 0.8, 1.0, 1.2, 3.0)
    z = (0.0, 1500.0, 3000.0, 6000.0)
    t = Table2D(mach, z, tuple(tuple(rnd.uniform(0.3, 0.9) for _ in mach) for _ in z))
    for _ in range(500):
        m, h = rnd.uniform(-0.2, 3.5), rnd.uniform(-100.0, 7000.0)
        assert _cd_rows(t.x, t.y, t.z, m, h) == pytest.approx(t(m, h), rel=1e-14)


@pytest.mark.parametrize("x, z, rows, words", [
    ((0.0, 1.0), (0.0, 10.0), ((0.5, 0.6),), ["2 altitudes", "[2]"]),
    ((0.0, 1.0), (10.0, 0.0), ((0.5, 0.6), (0.5, 0.6)), ["increase strictly", "10.0 then 0.0"]),
])
def test_table2d_refuses_a_malformed_table(x, z, rows, words):
    from rocketfmu.core.tables import Table2D

    with pytest.raises(ValueError) as e:
        Table2D(x, z, rows)
    for w in words:
        assert w in str(e.value)
