"""Log readers on their real samples, against values read off the files by hand.

"By hand" means: the raw column read with awk (max of the altitude column and its time column,
row counts, the first 'boost' row), e.g.
  awk -F, '!/^#/ && NF>10 {n++; if($14+0>m){m=$14+0; t=$5}} END{print n, m, t}' <TeleMetrum csv>
Times reported by rocketfmu are from liftoff, so apogee time = device time - liftoff time.
"""

import numpy as np
import pytest

from rocketfmu.core.errors import DataFileError
from rocketfmu.flightlog import FT
from rocketfmu.logreaders import read_log

CASES = [
    # file, format, rows, apogee (m), apogee device time (s), liftoff device time (s), velocity derived
    ("psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv", "altos-csv-v5", 5045, 4599.82, 32.77, 0.02,
     False),  # first 'boost' row at 0.02 s (AltosUI time is from boost detection)
    ("samples/ISSUIUC_20211030_TeleMetrum.csv", "altos-csv-v6", 590, 2853.85, 22.40, 0.0, False),  # radio log
    # starts in boost at -1.08 s: liftoff is AltosUI's t = 0
    ("samples/ISSUIUC_20221029_SL100_datacap.csv", "stratologger-datacap", 1320, 2459 * FT, 11.95, 0.15, False),
    # 0.15 s: last sample at pad level (1 ft) before the climb (2, 5, 9 ft ...)
    ("samples/ISSUIUC_20231118_SLCF_export1.txt", "stratologger-txt", 1600, 1530 * FT, 9.80, 0.45, True),
    ("ndrt_2020/ndrt_2020_flight_data.csv", "raven-fip", 1819, 4331.88 * FT, 17.095, 0.1375, True),
    # Raven: liftoff from the 400 Hz axial accelerometer: it reads 0.87 g on the pad, 1.74 g at 0.12 s,
    # 4.32 g at 0.145 s; the first sample 0.5 g above the pad reading is at 0.1375 s
    ("bella_lui_2020/bella_lui_flight_data_filtered.csv", "bella-lui-filtered", 768, 458.971, 10.53, 0.0, False),
    ("psas_launch10_2013/PSAS_Launch_2013-06-30_interpertated_data.csv", "arts2-csv", 16385, 15484.9 * FT, 33.2,
     0.16, False),  # ARTS2 Acc (g): median of the first 0.2 s is 0.5 g; 3.77 g at 0.16 s is the first reading
    # 0.5 g above that (0.63 g at 0.14 s is not)
    ("psas_launch10_2013/launch-output_sim.csv", "openrocket-csv", 1076, 3992.2, 27.682, 0.05, False),
    # OpenRocket: '# Event LIFTOFF occurred at t=0.05 seconds'
]


@pytest.mark.parametrize("rel, fmt, rows, apogee, t_apo, t_lift, derived", CASES, ids=[c[1] for c in CASES])
def test_reader_on_real_sample(flightlogs, rel, fmt, rows, apogee, t_apo, t_lift, derived):
    log = read_log(flightlogs / rel)
    assert log.metadata["format"] == fmt
    assert len(log.t) == rows
    assert log.metadata["liftoff_device_time_s"] == pytest.approx(t_lift, abs=0.011)
    # ground-level zero may move the apogee by the pad reading's median (a few tenths of a metre)
    assert log.apogee_m == pytest.approx(apogee, abs=0.6)
    assert log.apogee_time_s == pytest.approx(t_apo - t_lift, abs=0.011)
    assert log.velocity_derived is derived
    assert log.t[np.argmin(np.abs(log.t))] == pytest.approx(0.0, abs=0.011)
    assert log.source_bytes == (flightlogs / rel).read_bytes()
    assert log.is_prediction is (fmt == "openrocket-csv")


def test_altos_units_states_gps_and_metadata(flightlogs):
    log = read_log(flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv")
    # row 1: pressure 98235.00 Pa, temperature 28.4 degC, latitude 41.4877342, gps altitude 218.0 m
    assert log.pressure[0] == pytest.approx(98235.0)
    assert log.temperature[0] == pytest.approx(28.4 + 273.15)
    assert log.latitude[0] == pytest.approx(41.4877342) and log.gps_altitude[0] == pytest.approx(218.0)
    assert log.metadata["serial"] == "2098" and log.metadata["date"] == "2021-10-30T20:07:50Z"
    # GPS date of the first row (device time -1.08 s): liftoff (t = 0) is 1.08 s later
    assert log.metadata["epoch_offset_ns"] == 1635624470 * 10**9 + 1_080_000_000
    names = [e.name for e in log.events if e.source == "device" and e.name != "liftoff"]
    assert names[:4] == ["fast", "coast", "drogue", "main"]
    assert {c.name for c in log.channels} >= {"rssi", "lqi", "nsat", "sat01", "pad_dist"}  # nothing dropped
    assert log.text_channels["state_name"][0] == "boost"


def test_altos_v5_header_repair_and_invalid_values(flightlogs):
    log = read_log(flightlogs / "psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv")
    ch = {c.name: c for c in log.channels}
    assert "main_voltage" in ch and "main_voltageaccel_x" not in ch
    assert np.isnan(ch["temperature"].values[0])  # 2147483647.0 = not measured
    assert log.metadata["Main deploy"] == "350" and log.metadata["device"] == "TeleMetrum-v1.0"
    assert log.metadata["site_elevation_m"] == pytest.approx(1261.22, abs=3.0)  # altitude - height on the pad
    assert [e.name for e in log.events if e.source == "device" and e.name != "liftoff"][:3] == ["boost", "fast", "coast"]


def test_stratologger_units_and_device_events(flightlogs):
    log = read_log(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    # header: Ground Elevation 671' MSL; Drogue At 12.55 s, Main At 45.20 s (device time)
    assert log.metadata["site_elevation_m"] == pytest.approx(671 * FT)
    assert log.event("drogue").time_s == pytest.approx(12.55 - 0.15)
    assert log.event("main").time_s == pytest.approx(45.20 - 0.15)
    assert log.temperature[0] == pytest.approx((49.75 - 32) * 5 / 9 + 273.15)  # first row 49.75 F
    txt = read_log(flightlogs / "samples/ISSUIUC_20231118_SLCF_export1.txt")
    assert txt.temperature[0] == pytest.approx((58.7 - 32) * 5 / 9 + 273.15)  # '58.7F'


def test_raven_channels_keep_their_own_time(flightlogs):
    log = read_log(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv")
    ch = {c.name: c for c in log.channels}
    acc = ch["Axial Accel (Gs)"]
    assert np.median(np.diff(acc.t)) == pytest.approx(0.0025)   # 400 Hz
    assert np.median(np.diff(ch["Altitude (Ft-AGL)"].t)) == pytest.approx(0.05)  # 20 Hz
    assert log.acceleration is not None and log.velocity_derived


def test_derived_velocity_is_smoothed_derivative(flightlogs):
    # Raven has no velocity: the derived one, integrated, gives back the altitude gain to apogee.
    log = read_log(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv")
    i = int(np.argmax(log.altitude))
    gain = np.trapezoid(log.vertical_velocity[: i + 1], log.t[: i + 1])
    assert gain == pytest.approx(log.altitude[i] - log.altitude[0], rel=0.01)


def test_detected_events(flightlogs):
    log = read_log(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv")
    names = {e.name: e for e in log.events}
    assert names["apogee"].source == "detected" and names["apogee"].time_s == pytest.approx(log.apogee_time_s)
    assert 3.0 < names["burnout"].time_s < 6.0  # L1395 burns 3.45 s; speed peaks near burnout
    assert names["landing"].time_s > names["apogee"].time_s
    assert names["main"].time_s > names["apogee"].time_s


def test_rrc3_synthetic(data_dir):
    log = read_log(data_dir / "rrc3_synthetic.csv")
    assert log.metadata["format"] == "rrc3-mdacs"
    assert log.apogee_m == pytest.approx(72.0) and log.event("apogee").source == "device"
    assert log.event("apogee").time_s == pytest.approx(0.60 - log.metadata["liftoff_device_time_s"])
    assert log.event("main").time_s == pytest.approx(0.85 - log.metadata["liftoff_device_time_s"])
    assert log.pressure[0] == 98000.0 and np.isnan(log.temperature[1])


def test_mapped_csv(tmp_path):
    f = tmp_path / "any.csv"
    rows = ["t,alt_ft"] + [f"{0.1 * i:.1f},{max(0.0, 50 * (0.1 * i - 1) * (6 - 0.1 * i)) if i > 10 else 0.0}"
                           for i in range(0, 80)]
    f.write_text("\n".join(rows) + "\n")
    log = read_log(f, mapping="time=t:s,altitude=alt_ft:ft")
    assert log.apogee_m == pytest.approx(max(float(r.split(",")[1]) for r in rows[1:]) * FT)
    assert log.velocity_derived


@pytest.mark.parametrize("text, match", [
    ("hello\nworld\n", r"matches no known log format \(tried: altos"),
    ("PerfectFlite SL100\nData: (Time, Altitude, Velocity, Temperature (F), Voltage)\n0.0, 0, 0, 50, 9\n0.05, x, 0, 50, 9\n",
     r"line 4, column altitude: 'x' is not a number"),
    ("Time\tAltitude\tTemp.\tVoltage\n0.0\t0\t50F\t9\n0.05\t1\t50F\n", "line 3: 3 fields where the header has 4"),
])
def test_bad_input(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(DataFileError, match=match) as exc:
        read_log(f)
    assert "bad.csv" in str(exc.value)


def test_truncated_altos_row(flightlogs, tmp_path):
    src = (flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv").read_text().splitlines()
    f = tmp_path / "cut.csv"
    f.write_text("\n".join(src[:200] + [src[200][:40]]) + "\n")  # last row cut mid-way
    with pytest.raises(DataFileError, match="line 201.*truncated"):
        read_log(f)


def test_time_running_backwards(data_dir, tmp_path):
    lines = (data_dir / "rrc3_synthetic.csv").read_text().splitlines()
    lines[30], lines[31] = lines[31], lines[30]
    f = tmp_path / "back.csv"
    f.write_text("\n".join(lines) + "\n")
    with pytest.raises(DataFileError, match="time runs backwards"):
        read_log(f)


@pytest.mark.parametrize("name, has_accel, has_gps", [("altos_v6_telemega_synthetic.csv", True, True),
                                                       ("altos_v6_easymini_synthetic.csv", False, False)])
def test_altos_device_column_sets(data_dir, name, has_accel, has_gps):
    # Synthetic flight (tests/data/README.md): apogee 200 + 200*10 - 4.9*100 = 1710 m at 12 s after boost.
    log = read_log(data_dir / name)
    assert log.metadata["format"] == "altos-csv-v6"
    assert log.apogee_m == pytest.approx(1710.0) and log.apogee_time_s == pytest.approx(12.0)
    assert log.metadata["liftoff_device_time_s"] == 0.0
    assert (log.acceleration is not None) is has_accel
    assert (log.latitude is not None) is has_gps
    assert [e.name for e in log.events if e.source == "device" and e.name != "liftoff"] == [
        "boost", "fast", "coast", "drogue", "main", "landed"]
    if has_gps:
        ch = {c.name for c in log.channels}
        assert {"gyro_roll", "mag_z", "tilt", "pyro", "igniter_d", "pdop"} <= ch


def test_datacap_column_list_from_the_data_line(flightlogs, tmp_path):
    # The real SL100 export with its Velocity column removed: the reader follows the 'Data:' line.
    lines = (flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv").read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("Data:"))
    out = lines[:i] + ["Data: (Time, Altitude, Temperature (F), Voltage)"]
    out += [", ".join(p for j, p in enumerate(ln.split(", ")) if j != 2) for ln in lines[i + 1:] if ln.strip()]
    f = tmp_path / "novel.csv"
    f.write_text("\n".join(out) + "\n")
    log = read_log(f)
    full = read_log(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    assert log.velocity_derived and not full.velocity_derived
    assert log.apogee_m == pytest.approx(full.apogee_m) and len(log.t) == len(full.t)
    # derived and recorded velocities agree at their peaks within 5 %
    assert np.max(log.vertical_velocity) == pytest.approx(np.max(full.vertical_velocity), rel=0.05)
