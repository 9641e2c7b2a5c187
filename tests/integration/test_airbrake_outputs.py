"""The air brakes' deployment level in the outputs (issue 24): plot_flight's level axis beside the
altitude for an air-brake flight (and none for a plain one), and the level in a Rerun recording
(write_rrd) as a scalar series whose values and times are the result's, with its time plot in the
blueprint; a flight without brakes logs and lays out nothing new.

The flights: tests/conftest.py's airbrake_irec_file (the irec preset with a made-up flat-plate
table on 0.02 m^2) flown with the schedule below, rate-limited so the level takes many values, and
the irec preset without [airbrakes].  Each flies once (module fixture), ~0.1 s.
"""

import warnings

import numpy as np
import pytest

from rocketfmu import build_model, load_preset, load_rocket
from rocketfmu.analysis.compare import Track, track_from_simulation
from rocketfmu.core.errors import DataWarning
from rocketfmu.flight.airbrakes import AirbrakeSettings
from rocketfmu.flight.simulate import settings_for, simulate
from rocketfmu.outputs.plots import AIRBRAKE_LABEL, flight_figure, has_airbrakes

#: (s from ignition, level): opens after burnout (3.95 s) to 1, back to 0.3; at most 2/s at 10 Hz,
#: so the level ramps in steps of 0.2 through 0..1.
SCHEDULE = ((0.0, 0.0), (6.0, 1.0), (12.0, 0.3))


@pytest.fixture(scope="module")
def flights(airbrake_irec_file):
    cfg = load_rocket(airbrake_irec_file)
    with warnings.catch_warnings():
        # The made-up table ends at Mach 2; the brakes open at Mach 2.2 (its Cd held: a DataWarning).
        warnings.simplefilter("ignore", DataWarning)
        brake = simulate(build_model(cfg), settings_for(cfg), name="brakes",
                         airbrakes=AirbrakeSettings(SCHEDULE, sampling_rate_hz=10.0, max_rate_per_s=2.0))
    plain_cfg = load_preset("irec")
    plain = simulate(build_model(plain_cfg), settings_for(plain_cfg), name="plain")
    return brake, plain


def test_the_flights_are_what_the_tests_need(flights):
    brake, plain = flights
    assert has_airbrakes(brake) and not has_airbrakes(plain)
    lv = np.asarray(brake.airbrake_level)
    # Rate-limited steps of 2 / 10 Hz = 0.2: 0, 0.2, ..., 1 on the way up, then down towards 0.3.
    assert lv.max() == pytest.approx(1.0) and len(np.unique(np.round(lv, 9))) >= 6


# -- plots -------------------------------------------------------------------------------------

def _time_axes(fig):
    return {ax.get_ylabel(): ax for ax in fig.axes}


def test_plot_of_a_brake_flight_has_the_level_axis_under_the_altitude(flights):
    import matplotlib.pyplot as plt

    brake, _ = flights
    fig = flight_figure(brake)
    try:
        axes = _time_axes(fig)
        assert AIRBRAKE_LABEL in axes and "air-brake level" in AIRBRAKE_LABEL
        lvl, alt = axes[AIRBRAKE_LABEL], axes["altitude AGL (m)"]
        assert lvl.get_shared_x_axes().joined(lvl, alt), "the level is not on the altitude's time axis"
        assert lvl.get_xlabel() == "time since ignition (s)"
        assert lvl.get_ylim() == pytest.approx((-0.05, 1.05))
        # Directly under the altitude, in its column.
        a, b = alt.get_position(), lvl.get_position()
        assert b.y1 <= a.y0 + 1e-6 and b.x0 == pytest.approx(a.x0, abs=0.02)
        (line,) = [ln for ln in lvl.get_lines() if len(ln.get_xdata()) == len(brake.t)]
        np.testing.assert_array_equal(line.get_ydata(), brake.airbrake_level)
        np.testing.assert_array_equal(line.get_xdata(), brake.t)
        assert line.get_drawstyle() == "steps-pre"
        assert len(fig.axes) == 7
    finally:
        plt.close(fig)


def test_plot_of_a_plain_flight_is_unchanged(flights):
    import matplotlib.pyplot as plt

    _, plain = flights
    fig = flight_figure(plain)
    try:
        labels = [ax.get_ylabel() for ax in fig.axes]
        assert len(fig.axes) == 6
        assert not any("air-brake" in lb for lb in labels)
        assert "altitude AGL (m)" in labels
    finally:
        plt.close(fig)


# -- Rerun -------------------------------------------------------------------------------------

def _brake_track(result) -> Track:
    """The prediction as `compare` makes it: track_from_simulation carries the level."""
    tr = track_from_simulation(result, "brakes")
    assert tr.airbrake_level is not None
    return tr


def _recording(path):
    """{entity path: [(static, record batch), ...]} of the recording, and every blueprint chunk."""
    import rerun.chunk as rc

    reader = rc.RrdReader(path)
    data = {}
    for chunk in reader.stream().collect().stream():
        data.setdefault(str(chunk.entity_path), []).append((chunk.is_static, chunk.to_record_batch()))
    bp = [chunk.to_record_batch() for store in reader.blueprints()
          for chunk in reader.stream(store=store).collect().stream()]
    return data, bp


def _series(batches):
    """(times s, values) of an entity's Scalars over the flight_time timeline, in time order."""
    import pyarrow as pa

    t, v = [], []
    for static, rb in batches:
        if static or "Scalars:scalars" not in rb.schema.names:
            continue
        t.extend(rb.column("flight_time").cast(pa.int64()).to_pylist())
        v.extend(x[0] for x in rb.column("Scalars:scalars").to_pylist())
    order = np.argsort(t, kind="stable")
    return np.asarray(t, float)[order] * 1e-9, np.asarray(v, float)[order]


def test_rerun_recording_carries_the_level_as_the_result_has_it(flights, tmp_path):
    pytest.importorskip("rerun")
    from rocketfmu.outputs.rerun import AIRBRAKE_VIEW, write_rrd

    brake, _ = flights
    track = _brake_track(brake)
    data, bp = _recording(write_rrd([track], [], tmp_path / "brakes.rrd"))
    assert "/sim/airbrake_level" in data
    t, v = _series(data["/sim/airbrake_level"])
    # The round trip: every row's level, float64 to float64, exactly; times to the nanosecond.
    np.testing.assert_array_equal(v, brake.airbrake_level)
    np.testing.assert_allclose(t, track.t, rtol=0, atol=1e-9)
    names = [x for _, rb in data["/sim/airbrake_level"] if "SeriesLines:names" in rb.schema.names
             for x in rb.column("SeriesLines:names").to_pylist()]
    assert names == [["brakes (predicted)"]]
    assert any(AIRBRAKE_VIEW in str(rb.to_pylist()) for rb in bp), "no air-brake time plot in the blueprint"


def test_rerun_recording_of_a_plain_flight_has_no_level(flights, tmp_path):
    pytest.importorskip("rerun")
    from rocketfmu.outputs.rerun import AIRBRAKE_VIEW, airbrake_level, write_rrd

    _, plain = flights
    track = track_from_simulation(plain, "plain")
    assert airbrake_level(track) is None
    data, bp = _recording(write_rrd([track], [], tmp_path / "plain.rrd"))
    assert {"/sim/altitude", "/sim/vertical_velocity", "/sim/acceleration"} <= set(data)
    assert not [e for e in data if "airbrake" in e]
    text = " ".join(str(rb.to_pylist()) for rb in bp)
    assert "Altitude (m AGL)" in text  # the blueprint was read
    assert AIRBRAKE_VIEW not in text and "airbrake_level" not in text
