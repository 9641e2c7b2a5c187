"""Air brakes flown in-process (issue 24, phase 1): simulate(..., airbrakes=...) with a schedule,
the result's airbrake_level, its round trip through CSV and MCAP, and the apogee the brakes
lower (this last needs the core's air-brake drag: core.model forces driven by
Inputs.airbrake_level).

The rocket is the irec preset (thesis appendix, 5772 N for 3.95 s); its brakes' table is
made up for the test: Cd 0 closed, 1.2 open on 0.02 m^2 at every Mach (a flat plate's Cd is
about 1.2, Hoerner, Fluid-Dynamic Drag, 1965, ch. 3).
"""

import math

import numpy as np
import pytest

from rocketfmu import ConfigError, build_model, load_rocket
from rocketfmu.flight.airbrakes import AirbrakeSettings
from rocketfmu.flight.recovery import RecoverySettings
from rocketfmu.flight.simulate import SERIES_UNITS, Settings, simulate
from rocketfmu.rocket.config import preset_path

BURNOUT_S = 3.95  # the irec preset's burn_time_s


@pytest.fixture(scope="module")
def rocket_file(airbrake_irec_file):
    """The irec rocket with the brakes open from burnout to apogee ([airbrakes] schedule [[0, 1]])."""
    return airbrake_irec_file


@pytest.fixture(scope="module")
def model(rocket_file):
    return build_model(load_rocket(rocket_file))


def fly(model, schedule, rate_hz=10.0, max_rate=None, after_burnout=True, **kw):
    return simulate(model, airbrakes=AirbrakeSettings(tuple(schedule), rate_hz, max_rate, after_burnout), **kw)


def apogee_index(r):
    return int(np.searchsorted(r.t, r.summary.apogee_time_s, side="right"))


def test_level_in_force_at_each_row(model):
    r = fly(model, [(0.0, 1.0)], recovery=RecoverySettings(drogue_cd_area_m2=1.0))
    lv = r.airbrake_level
    assert lv.shape == r.t.shape and not lv.flags.writeable
    assert ((lv == 0.0) | (lv == 1.0)).all()
    # closed through the burn: the first sample at or after burnout (4.0 s) opens them for the
    # steps after it
    assert (lv[r.t <= 4.0] == 0.0).all() and (lv[(r.t > 4.0) & (r.t <= r.summary.apogee_time_s)] == 1.0).all()
    # retracted at apogee, closed under the drogue to landing
    assert (lv[r.t > r.summary.apogee_time_s] == 0.0).all()
    assert r.summary.drogue_time_s == pytest.approx(r.summary.apogee_time_s, abs=1e-9)  # recovery still flies


def test_without_brakes_level_zero(model):
    r = simulate(model)
    assert (r.airbrake_level == 0.0).all() and "airbrake_level" in r.series()


def test_model_without_brakes_refused():
    m = build_model(load_rocket(preset_path("irec")))
    with pytest.raises(ConfigError, match="the model has no air-brake drag table"):
        fly(m, [(0.0, 1.0)])


@pytest.mark.parametrize("rate_hz, max_rate", [(10.0, None), (20.0, 0.5), (5.0, 2.0)])
def test_flight_samples_rate_and_max_rate(model, rate_hz, max_rate):
    """The controller's log in a flight: one sample per instant k / rate up to apogee, each change
    at most max_rate / rate; the rows' level takes only the logged values."""
    from rocketfmu.flight.airbrakes import ScheduleController, burnout_time_s

    brakes = ScheduleController(AirbrakeSettings(((0.0, 0.0), (5.0, 0.0), (5.01, 1.0)), rate_hz, max_rate, True),
                                burnout_time_s(model))
    r = simulate(model, controller=brakes)  # the controller flown directly: its log is ours to read
    assert np.array_equal(r.airbrake_level, brakes.levels_at(r.t))
    log = np.array(brakes.log)
    apo = r.summary.apogee_time_s
    before = log[log[:, 0] < apo - 1e-9]
    k = np.round(before[:, 0] * rate_hz)
    assert np.allclose(before[:, 0], k / rate_hz, atol=1e-9)
    assert (np.diff(k) == 1).all() and k[0] == 0
    assert log[-1, 0] == pytest.approx(apo, abs=1e-9) and log[-1, 1] == 0.0  # retracted at apogee
    if max_rate is not None:
        assert np.abs(np.diff(before[:, 1])).max() <= max_rate / rate_hz + 1e-12
    assert burnout_time_s(model) == pytest.approx(BURNOUT_S, abs=1e-12)


def test_full_brakes_lower_the_apogee(model):
    """NEEDS the core's air-brake drag (the other half of issue 24 phase 1).  Level 1 from burnout
    to apogee adds q * 1.2 * 0.02 m^2 of drag: the apogee must drop, and by more than 10 %
    (the rocket's own Cd A is about 0.5 * 0.0137 m^2, so the brakes triple its drag)."""
    closed = fly(model, [(0.0, 0.0)]).summary.apogee_m
    opened = fly(model, [(0.0, 1.0)]).summary.apogee_m
    assert opened < 0.9 * closed, (opened, closed)
    # closed brakes fly as no brakes: the same flight, within the integrator's rtol (the samples
    # end steps at 0.1 s: a different step sequence; regression bound, measured 3.4e-6 relative)
    none = simulate(model).summary.apogee_m
    assert closed == pytest.approx(none, rel=1e-5)


def test_half_schedule_between(model):
    """NEEDS the core's drag: a level of 0.5 lands the apogee between closed and open."""
    a0, a5, a1 = (fly(model, [(0.0, lv)]).summary.apogee_m for lv in (0.0, 0.5, 1.0))
    assert a1 < a5 < a0


@pytest.mark.parametrize("method", ["rk45", "rk4"])
def test_csv_and_mcap_round_trip(model, tmp_path, method):
    from rocketfmu.outputs.export import read_csv, write_csv
    from rocketfmu.telemetry import read_mcap, write_simulation

    settings = Settings(method=method, dt_s=0.05 if method == "rk45" else 0.01)
    r = fly(model, [(0.0, 0.0), (6.0, 1.0), (12.0, 0.2)], max_rate=1.0, settings=settings)
    assert 0.0 < r.airbrake_level.max() <= 1.0 and len(np.unique(r.airbrake_level)) > 10
    back = read_csv(write_csv(r, tmp_path / "run.csv"))
    assert np.array_equal(back["airbrake_level"], r.airbrake_level)  # repr(float): exact
    assert list(back) == list(SERIES_UNITS)
    m = read_mcap(write_simulation(r, tmp_path / "run.mcap"))
    assert np.array_equal(m.sim["series"]["airbrake_level"], r.airbrake_level)


def test_csv_written_before_the_brakes_reads(model, tmp_path):
    """A CSV without the airbrake_level column (as written before issue 24) still reads, level 0."""
    import csv

    from rocketfmu.outputs.export import read_csv, write_csv

    p = write_csv(simulate(model), tmp_path / "new.csv")
    rows = list(csv.reader(open(p, newline="")))
    old = tmp_path / "old.csv"
    with open(old, "w", newline="") as fh:
        csv.writer(fh).writerows(r[:-1] for r in rows)
    assert rows[0][-1] == "airbrake_level [1]"
    back = read_csv(old)
    assert (back["airbrake_level"] == 0.0).all() and np.array_equal(back["altitude"], read_csv(p)["altitude"])


def test_cli_simulate_with_brakes(model, rocket_file, capsys):
    from rocketfmu.cli import main

    assert main(["simulate", "--rocket", str(rocket_file), "--json"]) == 0
    import json

    out = json.loads(capsys.readouterr().out)
    assert out["airbrakes"]["schedule"] == [[0.0, 1.0]]
    assert out["airbrakes"]["max_level"] == 1.0
    assert out["apogee_m"] == pytest.approx(fly(model, [(0.0, 1.0)]).summary.apogee_m, rel=1e-12)
    assert main(["simulate", "--rocket", str(rocket_file)]) == 0
    text = capsys.readouterr().out
    assert "air brakes" in text and math.isfinite(out["airbrakes"]["open_from_s"])


def test_every_command_flies_the_rocket_files_brakes(rocket_file):
    """compare's prediction, a study's case (sweep, montecarlo) and simulate_summary fly the file's
    air brakes, as simulate does: none of them flies them closed."""
    from rocketfmu.analysis.compare import simulate_config
    from rocketfmu.analysis.studies import StudySpec, run_case
    from rocketfmu.flight.airbrakes import airbrake_settings
    from rocketfmu.flight.simulate import settings_for, simulate_summary

    cfg = load_rocket(rocket_file)
    model = build_model(cfg)
    braked = simulate(model, settings_for(cfg), airbrakes=airbrake_settings(cfg)).summary.apogee_m
    closed = simulate(model, settings_for(cfg)).summary.apogee_m
    assert braked < 0.9 * closed
    assert simulate_config(cfg).summary.apogee_m == pytest.approx(braked, rel=1e-12)
    assert simulate_summary(model, settings_for(cfg), airbrakes=airbrake_settings(cfg))[0].apogee_m == \
        pytest.approx(braked, rel=1e-12)
    # a study at the other commands' step flies the same flight; at its own default (rk45 without a
    # largest step, docs/studies.md "Step") the same brakes, within the step's difference
    assert run_case(StudySpec(str(rocket_file), dt_s=settings_for(cfg).dt_s), {})["apogee_m"] == \
        pytest.approx(braked, rel=1e-12)
    assert run_case(StudySpec(str(rocket_file)), {})["apogee_m"] == pytest.approx(braked, rel=1e-3)


def test_what_does_not_drive_the_level_refuses_air_brakes(rocket_file):
    """Our coupled masters without a controller FMU (cosim without --airbrakes, a study's --fmu
    cases) do not drive the RocketFMU's airbrake_level: each refuses such a rocket in one line rather
    than fly its brakes closed.  The native FMU's rocket data carries the table (core.blob version
    3; tests/fmu/test_native_airbrakes.py flies it)."""
    from rocketfmu.analysis.studies import StudySpec, _run_fmu
    from rocketfmu.core.blob import VERSION_AIRBRAKES
    from rocketfmu.fmu.master import refuse_airbrakes
    from rocketfmu.fmu.native.rocketdata import encode_config

    raw = encode_config(load_rocket(rocket_file))
    assert int.from_bytes(raw[8:12], "little") == VERSION_AIRBRAKES
    with pytest.raises(ConfigError, match=r"has \[airbrakes\]"):
        refuse_airbrakes({"rocket_file": str(rocket_file)})
    with pytest.raises(ConfigError, match=r"has \[airbrakes\]"):
        _run_fmu(StudySpec(str(rocket_file), fmu=True), {})


def test_open_past_the_tables_mach_range_warns(tmp_path):
    """A table that ends at Mach 0.5 on a rocket whose brakes open at Mach 1.5 (irec at burnout):
    one warning saying by how far the flight left the table, where its Cd was held."""
    import warnings

    from rocketfmu.core.errors import DataWarning

    (tmp_path / "brakes.csv").write_text("deployment_level,mach,cd\n0,0.1,0\n0,0.5,0\n1,0.1,1.2\n1,0.5,1.2\n")
    (tmp_path / "rocket.toml").write_text(preset_path("irec").read_text() + '\n[airbrakes]\ndrag_file = "brakes.csv"\n'
                                          'reference_area_m2 = 0.02\nschedule = [[0.0, 1.0]]\n')
    cfg = load_rocket(tmp_path / "rocket.toml")
    from rocketfmu.flight.airbrakes import airbrake_settings

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = simulate(build_model(cfg), airbrakes=airbrake_settings(cfg), name="irec")
    msgs = [str(x.message) for x in w if issubclass(x.category, DataWarning)]
    assert len(msgs) == 1 and "above its last Mach 0.5" in msgs[0] and "held" in msgs[0], msgs
    hi = float(r.mach[r.airbrake_level > 0].max())
    assert f"Mach {hi:.3f}, {hi - 0.5:.3f} above" in msgs[0]


def test_inside_the_tables_mach_range_no_warning(model):
    """The same table (Mach 0-2) opened from 12 s on, when irec has slowed below Mach 2: no warning."""
    import warnings

    from rocketfmu.core.errors import DataWarning

    with warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        r = fly(model, [(0.0, 0.0), (12.0, 0.0), (12.1, 1.0)])
    assert 0.0 < float(r.mach[r.airbrake_level > 0].max()) < 2.0
    assert not [x for x in w if issubclass(x.category, DataWarning)]
