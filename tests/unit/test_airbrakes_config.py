"""The rocket file's [airbrakes] table (issue 24): parsing, the drag CSV's checks (one line per
problem naming file, line and value), build_model's FlightModel.airbrakes, the schedule
controller's samples (flight.airbrakes; no flight here, the controller fed by hand), and phase 2's
target_apogee_m with its sensors (parsing and checks; the flights are in
tests/integration/test_airbrake_controller.py)."""

import math

import pytest

from rocketfmu import ConfigError, build_model, load_rocket
from rocketfmu.core.stepper import EventKind, FlightEvent, Inputs
from rocketfmu.flight.airbrakes import AirbrakeSettings, CombinedController, ScheduleController
from rocketfmu.flight.recovery import RecoveryController, RecoverySettings

# The irec preset's rocket (thesis appendix): diameter 0.132 m, so its reference area is
# pi 0.132^2 / 4 = 0.013685 m^2.
ROCKET = """name = "braked"
structure_length_m = 2.77
[launch]
angle_deg = 85.0
rail_length_m = 3.0
[[stage]]
diameter_m = 0.132
structure_mass_kg = 17.592
propellant_mass_kg = 9.425
average_thrust_n = 5772.1
burn_time_s = 3.95
"""

#: A 3 x 3 grid in RocketPy's layout (made-up values for the parser).
GRID = """deployment_level,mach,cd
0.0,0.0,0.0
0.0,0.5,0.0
0.0,1.0,0.0
0.5,0.0,0.3
0.5,0.5,0.35
0.5,1.0,0.4
1.0,0.0,0.6
1.0,0.5,0.7
1.0,1.0,0.8
"""

TABLE = """[airbrakes]
drag_file = "brakes.csv"
schedule = [[0.0, 0.0], [5.0, 1.0], [10.0, 1.0], [12.0, 0.0]]
"""


#: The built-in controller's table without its target (the cases add it).
TARGET = """[airbrakes]
drag_file = "brakes.csv"
"""


def write(tmp_path, table=TABLE, grid=GRID):
    (tmp_path / "brakes.csv").write_text(grid)
    p = tmp_path / "rocket.toml"
    p.write_text(ROCKET + table)
    return p


def problems_of(path) -> list[str]:
    with pytest.raises(ConfigError) as exc:
        load_rocket(path)
    return exc.value.problems


def test_parse_defaults_and_model(tmp_path):
    cfg = load_rocket(write(tmp_path))
    a = cfg.airbrakes
    assert a.drag.level == (0.0, 0.5, 1.0) and a.drag.mach == (0.0, 0.5, 1.0)
    # cd: rows concatenated, row k the Cd at level[k]
    assert a.drag.cd == (0.0, 0.0, 0.0, 0.3, 0.35, 0.4, 0.6, 0.7, 0.8)
    assert (a.override_rocket_drag, a.sampling_rate_hz, a.max_rate_per_s, a.deploy_after_burnout) == (
        False, 10.0, None, True)
    assert a.schedule == ((0.0, 0.0), (5.0, 1.0), (10.0, 1.0), (12.0, 0.0))
    m = build_model(cfg).airbrakes
    assert m.reference_area_m2 == pytest.approx(math.pi * 0.132 ** 2 / 4, rel=1e-12)
    assert m.override is False and m.cd == a.drag.cd


def test_parse_given_fields(tmp_path):
    table = TABLE + "override_rocket_drag = true\nreference_area_m2 = 0.016\nsampling_rate_hz = 20\n" \
                    "max_rate_per_s = 2.0\ndeploy_after_burnout = false\n"
    cfg = load_rocket(write(tmp_path, table))
    a = cfg.airbrakes
    assert (a.sampling_rate_hz, a.max_rate_per_s, a.deploy_after_burnout) == (20.0, 2.0, False)
    m = build_model(cfg).airbrakes
    assert (m.reference_area_m2, m.override) == (0.016, True)


def test_parse_target_apogee(tmp_path):
    """target_apogee_m and its sensors: read as given; defaults exact sensors, no seed; no schedule."""
    cfg = load_rocket(write(tmp_path, TARGET + "target_apogee_m = 2900\n"))
    a = cfg.airbrakes
    assert (a.target_apogee_m, a.sensor_noise_m, a.sensor_delay_s, a.seed, a.schedule) == (2900.0, 0.0, 0.0, None, ())
    (tmp_path / "b").mkdir()
    b = load_rocket(write(tmp_path / "b", TARGET + "target_apogee_m = 2900.0\nsensor_noise_m = 0.5\n"
                                            "sensor_delay_s = 0.2\nseed = 42\n")).airbrakes
    assert (b.target_apogee_m, b.sensor_noise_m, b.sensor_delay_s, b.seed) == (2900.0, 0.5, 0.2, 42)
    from rocketfmu.flight.airbrakes import airbrake_settings

    s = airbrake_settings(load_rocket(tmp_path / "b" / "rocket.toml"))
    assert (s.target_apogee_m, s.sensor_noise_m, s.sensor_delay_s, s.seed, s.schedule) == (2900.0, 0.5, 0.2, 42, ())
    assert airbrake_settings(load_rocket(write(tmp_path))).target_apogee_m is None


def test_rows_in_any_order_and_no_header(tmp_path):
    """Rows grouped by Mach instead of level, no header: the same table."""
    lines = GRID.splitlines()[1:]
    by_mach = sorted(lines, key=lambda r: (float(r.split(",")[1]), float(r.split(",")[0])))
    a = load_rocket(write(tmp_path, grid="\n".join(by_mach) + "\n")).airbrakes
    (tmp_path / "b").mkdir()
    b = load_rocket(write(tmp_path / "b")).airbrakes
    assert a.drag == b.drag


def test_no_airbrakes_table(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text(ROCKET)
    cfg = load_rocket(p)
    assert cfg.airbrakes is None and build_model(cfg).airbrakes is None


BAD_TABLES = [
    # (what is appended to the table / replaces it, the one line expected)
    (TABLE + "sampling_rate_hz = 0\n", "[airbrakes] sampling_rate_hz = 0 must be > 0"),
    (TABLE + "max_rate_per_s = -1.0\n", "[airbrakes] max_rate_per_s = -1.0 must be > 0"),
    (TABLE + "reference_area_m2 = 0.0\n", "[airbrakes] reference_area_m2 = 0.0 must be > 0"),
    (TABLE + "override_rocket_drag = 1\n", "[airbrakes] override_rocket_drag = 1 must be true or false"),
    (TABLE + "deploy_after_burnout = \"yes\"\n", "[airbrakes] deploy_after_burnout = 'yes' must be true or false"),
    (TABLE + "colour = 3\n", "[airbrakes] unknown field 'colour'"),
    (TABLE + "target_apogee_m = 2900.0\n", "[airbrakes] schedule and target_apogee_m both given"),
    (TARGET + "target_apogee_m = -5.0\n", "[airbrakes] target_apogee_m = -5.0 must be > 0"),
    (TARGET + "target_apogee_m = \"high\"\n", "[airbrakes] target_apogee_m = 'high' is not a finite number"),
    (TARGET + "target_apogee_m = 2900.0\nsensor_noise_m = -0.5\n", "[airbrakes] sensor_noise_m = -0.5 must be >= 0"),
    (TARGET + "target_apogee_m = 2900.0\nsensor_noise_m = nan\n",
     "[airbrakes] sensor_noise_m = nan is not a finite number"),
    (TARGET + "target_apogee_m = 2900.0\nsensor_delay_s = -0.1\n", "[airbrakes] sensor_delay_s = -0.1 must be >= 0"),
    (TARGET + "target_apogee_m = 2900.0\nseed = 1.5\n", "[airbrakes] seed = 1.5 must be an integer >= 0"),
    (TARGET + "target_apogee_m = 2900.0\nseed = -3\n", "[airbrakes] seed = -3 must be an integer >= 0"),
    (TARGET + "target_apogee_m = 2900.0\nseed = true\n", "[airbrakes] seed = True must be an integer >= 0"),
    (TABLE + "sensor_noise_m = 0.5\n", "[airbrakes] sensor_noise_m = 0.5 applies to the built-in controller only"),
    (TABLE + "sensor_delay_s = 0.2\n", "[airbrakes] sensor_delay_s = 0.2 applies to the built-in controller only"),
    (TABLE + "seed = 7\n", "[airbrakes] seed = 7 applies to the built-in controller only"),
    ('[airbrakes]\ndrag_file = "brakes.csv"\n', "[airbrakes] needs a controller: schedule"),
    ('[airbrakes]\nschedule = [[0.0, 1.0]]\n', "[airbrakes] drag_file is missing"),
    ('[airbrakes]\ndrag_file = "nothere.csv"\nschedule = [[0.0, 1.0]]\n', "[airbrakes] drag_file '"),
    ('[airbrakes]\ndrag_file = "brakes.csv"\nschedule = [[0.0, 1.5]]\n',
     "[airbrakes] schedule point 1: level = 1.5 must be between 0 and 1"),
    ('[airbrakes]\ndrag_file = "brakes.csv"\nschedule = [[2.0, 1.0], [1.0, 0.0]]\n',
     "[airbrakes] schedule point 2: t_s = 1.0 must be after the previous point's 2 s"),
    ('[airbrakes]\ndrag_file = "brakes.csv"\nschedule = [[2.0]]\n', "[airbrakes] schedule point 1 = [2.0] must be"),
    ('[airbrakes]\ndrag_file = "brakes.csv"\nschedule = []\n', "[airbrakes] schedule = [] must be a non-empty"),
    ('[airbrakes]\ndrag_file = "brakes.csv"\nschedule = [[-1.0, 0.5]]\n',
     "[airbrakes] schedule point 1: t_s = -1.0 must be >= 0"),
]


@pytest.mark.parametrize("table, line", BAD_TABLES)
def test_bad_table(tmp_path, table, line):
    problems = problems_of(write(tmp_path, table))
    hits = [p for p in problems if p.startswith(line)]
    assert len(hits) == 1, problems
    assert "\n" not in hits[0]
    assert len([p for p in problems if p.startswith("[airbrakes]")]) == 1, problems  # one line, nothing else


BAD_GRIDS = [
    # (the CSV, the line number named, the text the one line holds)
    (GRID.replace("0.5,0.5,0.35", "1.5,0.5,0.35"), 6, "deployment_level = 1.5 must be between 0 and 1"),
    (GRID.replace("0.5,0.5,0.35", "0.5,-0.5,0.35"), 6, "mach = -0.5 must be a finite number >= 0"),
    (GRID.replace("0.5,0.5,0.35", "0.5,0.5,-0.35"), 6, "cd = -0.35 must be a finite number >= 0"),
    (GRID.replace("0.5,0.5,0.35", "0.5,0.5,nan"), 6, "cd = nan must be a finite number >= 0"),
    (GRID.replace("0.5,0.5,0.35", "0.5,0.5,inf"), 6, "cd = inf must be a finite number >= 0"),
    (GRID.replace("0.5,0.5,0.35", "0.5,0.5,abc"), 6, "is not three numbers"),
    (GRID.replace("0.5,0.5,0.35", "0.5,0.5"), 6, "2 columns; give three"),
    (GRID.replace("0.5,1.0,0.4", "0.5,0.5,0.4"), 7, "deployment_level 0.5 at mach 0.5 repeats line 6"),
    # Mach descending within a level (the grid still full)
    (GRID.replace("0.5,0.0,0.3\n0.5,0.5,0.35", "0.5,0.5,0.35\n0.5,0.0,0.3"), 6, "mach = 0.0 after 0.5 (line 5)"),
]


@pytest.mark.parametrize("grid, lineno, text", BAD_GRIDS)
def test_bad_drag_file_line(tmp_path, grid, lineno, text):
    problems = problems_of(write(tmp_path, grid=grid))
    assert len(problems) == 1, problems
    p = problems[0]
    assert p.startswith(f"[airbrakes] drag_file {tmp_path / 'brakes.csv'}, line {lineno}: ") and text in p, p


@pytest.mark.parametrize("grid, text", [
    (GRID.replace("0.5,0.5,0.35\n", ""),
     "not a full grid (3 levels x 3 Mach numbers): no row for level 0.5 at mach 0.5"),
    ("\n".join(r for r in GRID.splitlines() if not r.startswith("0.0,")) + "\n",
     "the lowest deployment_level is 0.5; the table must include level 0 (closed)"),
    ("deployment_level,mach,cd\n", "no (deployment_level, mach, cd) rows found"),
])
def test_bad_drag_file_grid(tmp_path, grid, text):
    problems = problems_of(write(tmp_path, grid=grid))
    assert len(problems) == 1, problems
    assert problems[0] == f"[airbrakes] drag_file {tmp_path / 'brakes.csv'}: {text}"


# -- the controller, fed by hand -----------------------------------------------------------------

def ev(kind, t):
    return FlightEvent(kind, t, 1, 0.0, 1000.0, 0.0, 0.0, 1.0)


def fly(ctrl, t_end, apogee_s=None, dt=0.01):
    """Feed the controller as simulate does: a state at every next_time(), others at dt between,
    vertical velocity +1 m/s before apogee_s and -1 after, the apogee event at apogee_s."""
    t = 0.0
    ctrl.start(0.0)
    while t < t_end:
        nt = ctrl.next_time()
        t_new = t + dt
        if nt is not None and t < nt < t_new:
            t_new = nt
        events = []
        if apogee_s is not None and t < apogee_s <= t_new:
            t_new, events = apogee_s, [ev(EventKind.APOGEE, apogee_s)]
        t = t_new
        ctrl.sample(t, 0.0, 1.0 if apogee_s is None or t < apogee_s else -1.0, events)
    return ctrl.log


@pytest.mark.parametrize("rate_hz", [10.0, 4.0, 25.0])
def test_samples_at_the_sampling_rate(rate_hz):
    c = ScheduleController(AirbrakeSettings(((0.0, 0.0), (10.0, 1.0)), rate_hz, None, False))
    log = fly(c, 5.0)
    ts = [t for t, _ in log]
    # every sample at an instant k / rate (to 1e-12 s), one per instant, none skipped
    assert ts == pytest.approx([k / rate_hz for k in range(len(ts))], abs=1e-12)
    assert len(ts) == int(5.0 * rate_hz + 1e-9) + 1
    # the level is the schedule's at the sample (linear 0 -> 1 over 10 s), no rate limit
    for t, lv in log:
        assert lv == pytest.approx(t / 10.0, abs=1e-9)


@pytest.mark.parametrize("max_rate", [0.5, 2.0])
def test_max_rate(max_rate):
    """A step of the schedule from 0 to 1 at t = 1 s: the level ramps at max_rate."""
    rate_hz = 10.0
    c = ScheduleController(AirbrakeSettings(((0.0, 0.0), (1.0, 0.0), (1.0 + 1e-6, 1.0)), rate_hz, max_rate, False))
    log = fly(c, 4.0)
    levels = [lv for _, lv in log]
    steps = [b - a for a, b in zip(levels, levels[1:])]
    assert max(abs(s) for s in steps) <= max_rate / rate_hz + 1e-12
    assert max(steps) == pytest.approx(max_rate / rate_hz, rel=1e-12)  # it does move at the largest rate
    # full open after 1/max_rate seconds of ramp (1.1 s is the first sample with the schedule at 1)
    t_full = next(t for t, lv in log if lv >= 1.0 - 1e-9)
    assert t_full == pytest.approx(1.1 + (1.0 / max_rate) - 1.0 / rate_hz, abs=1e-9)


def test_closed_before_burnout_and_from_apogee():
    c = ScheduleController(AirbrakeSettings(((0.0, 1.0),), 10.0, None, True), burnout_time_s=3.95)
    log = fly(c, 20.0, apogee_s=12.34)
    for t, lv in log:
        if t < 3.95 or t >= 12.34:
            assert lv == 0.0, (t, lv)
        else:
            assert lv == 1.0, (t, lv)
    assert log[-1] == (12.34, 0.0)  # retracted at the apogee state
    assert c.next_time() is None  # no more sampling after apogee
    assert c.levels_at([3.9, 3.96, 4.05, 12.34, 12.35, 19.0]) == [0.0, 0.0, 1.0, 1.0, 0.0, 0.0]


def test_deploy_before_burnout_when_allowed():
    c = ScheduleController(AirbrakeSettings(((0.0, 1.0),), 10.0, None, False), burnout_time_s=3.95)
    log = fly(c, 1.0)
    assert all(lv == 1.0 for _, lv in log)


def test_combined_with_recovery_merges_inputs():
    rec = RecoveryController(RecoverySettings(drogue_cd_area_m2=0.5), wind_speed_m_s=3.0)
    brakes = ScheduleController(AirbrakeSettings(((0.0, 1.0),), 10.0, None, False), 0.0, 3.0)
    c = CombinedController(rec, brakes, Inputs(wind_speed_m_s=3.0))
    assert c.event_driven and not c.needs_outputs
    inp = c.start(0.0)
    assert (inp.airbrake_level, inp.chute_cd_area_m2, inp.wind_speed_m_s) == (1.0, 0.0, 3.0)
    assert c.next_time() == pytest.approx(0.1)
    inp = c.sample(0.1, 500.0, 10.0, [])
    assert (inp.airbrake_level, inp.chute_cd_area_m2) == (1.0, 0.0)
    inp = c.sample(5.0, 1000.0, 0.0, [ev(EventKind.APOGEE, 5.0)])
    # apogee: the drogue (no delay) opens and the brakes close, both in one Inputs
    assert (inp.airbrake_level, inp.chute_cd_area_m2, inp.wind_speed_m_s) == (0.0, 0.5, 3.0)
    assert EventKind.DROGUE in c.deployed()


@pytest.mark.parametrize("settings, text", [
    (AirbrakeSettings(((0.0, 2.0),)), "schedule point 1: level = 2.0 must be between 0 and 1"),
    (AirbrakeSettings(((1.0, 0.0), (1.0, 1.0))), "schedule point 2: t_s = 1.0 must be after 1.0"),
    (AirbrakeSettings(((0.0, 1.0),), 0.0), "sampling_rate_hz = 0.0 must be a finite number > 0"),
    (AirbrakeSettings(((0.0, 1.0),), 10.0, -1.0), "max_rate_per_s = -1.0 must be a finite number > 0"),
    (AirbrakeSettings(()), "schedule is empty"),
    (AirbrakeSettings(((0.0, 1.0),), target_apogee_m=3000.0), "schedule and target_apogee_m both given"),
    (AirbrakeSettings(target_apogee_m=float("nan")), "target_apogee_m = nan must be a finite number > 0"),
    (AirbrakeSettings(target_apogee_m=0.0), "target_apogee_m = 0.0 must be a finite number > 0"),
    (AirbrakeSettings(target_apogee_m=3000.0, sensor_noise_m=-1.0), "sensor_noise_m = -1.0 must be a finite number >= 0"),
    (AirbrakeSettings(target_apogee_m=3000.0, sensor_delay_s=float("inf")),
     "sensor_delay_s = inf must be a finite number >= 0"),
    (AirbrakeSettings(target_apogee_m=3000.0, seed=1.5), "seed = 1.5 must be an integer >= 0"),
])
def test_settings_problems(settings, text):
    """Each bad setting one line; the controller flying them checks them (ApogeeController the
    target's, refusing them as ScheduleController does its own)."""
    with pytest.raises(ConfigError) as exc:
        settings.validated()
    assert len(exc.value.problems) == 1 and exc.value.problems[0].startswith(text), exc.value.problems
    if settings.target_apogee_m is None:
        with pytest.raises(ConfigError) as exc:
            ScheduleController(settings)
        assert len(exc.value.problems) == 1 and exc.value.problems[0].startswith(text), exc.value.problems


def test_schedule_controller_refuses_a_target():
    with pytest.raises(ConfigError, match="target_apogee_m = 3000.0 is flown by ApogeeController"):
        ScheduleController(AirbrakeSettings(target_apogee_m=3000.0))
