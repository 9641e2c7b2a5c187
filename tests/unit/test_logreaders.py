"""Log readers on every real sample, against values read off the files by hand, and on the
quirks real exports have (issue 10).

"By hand" means the raw column read with awk, independently of rocketfmu: the row count, the
maximum of the altitude column and its time, the first 'boost' row, e.g. for AltosUI
  awk -F, 'NR==1{for(i=1;i<=NF;i++){if($i=="height")h=i;if($i=="time")t=i};nf=NF;next}
           NF==nf{n++; if($h+0>m){m=$h+0;tm=$t}} END{print n, m, tm}' FILE
(rows of the header's field count only: a cut-off row is not a row).  Times reported by
rocketfmu are from liftoff, so apogee time = device time - liftoff device time.
"""

import warnings

import numpy as np
import pytest

from rocketfmu.core.errors import DataFileError, DataWarning
from rocketfmu.telemetry import FT, read_log, read_mcap, write_flight_log

PACKETS_MAP = "time=tick:s,altitude=height:m,vertical_velocity=speed:m/s,acceleration=acceleration:m/s2"

CASES = [
    # file, read_log options, format, rows, apogee (m AGL), apogee device time (s), liftoff device time (s),
    # velocity derived
    ("psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv", {}, "altos-csv-v5", 5045, 4599.82, 32.77,
     0.02, False),  # pad rows first; the first 'boost' row is at 0.02 s
    ("samples/ISSUIUC_20211030_TeleMetrum.csv", {}, "altos-csv-v6", 590, 2853.85, 22.40, 0.0, False),
    # radio log that starts in 'boost' at -1.08 s: liftoff is AltosUI's t = 0 (time from boost)
    ("samples/ISSUIUC_20231001_SG1.1-Booster_TeleMetrum.csv", {}, "altos-csv-v6", 4118, 757.99, 13.03, 0.0, False),
    ("samples/ISSUIUC_20240323_Kairos-Booster_TeleMega.csv", {}, "altos-csv-v6", 6907, 2973.58, 22.54, 0.0, False),
    ("samples/ISSUIUC_20230621_IREC2023_EasyMega.csv", {}, "altos-csv-v6", 6890, 8299.10, 40.31, 0.0, False),
    # 6891 rows, the last cut off (12 of 30 fields): 6890.  The height column peaks at 8316.81 m at
    # 39.78 s, one sample 25-50 m above its neighbours (8265.19 .. 8289.66): a spike; the real
    # top is 8299.10 m at 40.31 s, next to 8297-8298 m.
    ("samples/ISSUIUC_20221029_SL100_datacap.csv", {}, "stratologger-datacap", 1320, 2459 * FT, 11.95, 0.15,
     False),  # 0.15 s: the last sample at pad level (1 ft) before the climb (2, 5, 9 ft ...)
    ("samples/ISSUIUC_20231118_SLCF_export1.txt", {}, "stratologger-txt", 1600, 1530 * FT, 9.80, 0.45, True),
    ("samples/ISSUIUC_20231118_SLCF_export2.txt", {}, "stratologger-txt", 1680, 1530 * FT, 9.80, 0.45, True),
    ("samples/ISSUIUC_20231001_SG1.1-Booster_StratoLogger_noheader.txt", {}, "stratologger-txt-noheader", 1568,
     1445 * FT, 9.90, 0.0, True),  # starts climbing at its first row (3, 5, 5, 9 ft)
    ("samples/ISSUIUC_20240323_Kairos-Sustainer_telemetry-packets.csv", {"mapping": PACKETS_MAP}, "mapped-csv", 325,
     4044 + 1.0, 430.55, 402.94, False),
    # packets: the pad reads -1 m (ground), the top 4044 m at tick 430.55; the first packet past the
    # pad (402.94: state 3, 62 m/s2) is liftoff as its accelerometer sees it (the packet before, 402.31,
    # is on the pad; the packets are 0.6 s apart there)
    ("ndrt_2020/ndrt_2020_flight_data.csv", {}, "raven-fip", 1819, 4331.88 * FT, 17.095, 0.1375, True),
    # Raven: liftoff from the 400 Hz axial accelerometer: it reads 0.87 g on the pad, 1.74 g at 0.12 s,
    # 4.32 g at 0.145 s; the first sample 0.5 g above the pad reading is at 0.1375 s
    ("bella_lui_2020/bella_lui_flight_data_filtered.csv", {}, "bella-lui-filtered", 768, 458.971, 10.53, 0.0, False),
    ("psas_launch10_2013/PSAS_Launch_2013-06-30_interpertated_data.csv", {}, "arts2-csv", 16385, 15484.9 * FT, 33.2,
     0.16, False),  # ARTS2 Acc (g): median of the first 0.2 s is 0.5 g; 3.77 g at 0.16 s is the first reading
    # 0.5 g above that (0.63 g at 0.14 s is not)
    ("psas_launch10_2013/launch-output_sim.csv", {}, "openrocket-csv", 1076, 3992.2, 27.682, 0.05, False),
    # OpenRocket: '# Event LIFTOFF occurred at t=0.05 seconds'
]


def quiet_read(path, **kw):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", DataWarning)
        return read_log(path, **kw)


@pytest.mark.parametrize("rel, kw, fmt, rows, apogee, t_apo, t_lift, derived", CASES, ids=[c[0].split("/")[-1]
                                                                                           for c in CASES])
def test_reader_on_real_sample(flightlogs, rel, kw, fmt, rows, apogee, t_apo, t_lift, derived):
    """Every real log ingests without options (the packet export with --map)."""
    log = quiet_read(flightlogs / rel, **kw)
    assert log.metadata["format"] == fmt
    assert len(log.t) == rows
    assert log.metadata["liftoff_device_time_s"] == pytest.approx(t_lift, abs=0.011)
    # ground-level zero may move the apogee by the pad reading's median (a few tenths of a metre)
    assert log.apogee_m == pytest.approx(apogee, abs=0.6)
    assert log.apogee_time_s == pytest.approx(t_apo - t_lift, abs=0.011)
    assert log.velocity_derived is derived
    assert log.is_prediction is (fmt == "openrocket-csv")
    assert log.event("liftoff").time_s == 0.0 and log.event("apogee") is not None


def test_altos_units_states_gps_and_metadata(flightlogs):
    log = quiet_read(flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv")
    # row 1: pressure 98235.00 Pa, temperature 28.4 degC, latitude 41.4877342, gps altitude 218.0 m
    assert log.pressure[0] == pytest.approx(98235.0)
    assert log.temperature[0] == pytest.approx(28.4 + 273.15)
    assert log.latitude[0] == pytest.approx(41.4877342) and log.gps_altitude[0] == pytest.approx(218.0)
    assert log.metadata["serial"] == "2098"
    # states boost, fast (1.60 s), coast (5.45), drogue (23.40), main (161.40) -> rocketfmu's events
    names = [(e.name, e.time_s) for e in log.events if e.source == "device"]
    assert names == [("liftoff", 0.0), ("burnout", 1.60), ("drogue", 23.40), ("main", 161.40)]
    assert log.event("apogee").source == "detected"
    group = log.raw_groups[0]
    assert {"rssi", "lqi", "nsat", "sat01", "pad_dist", "state_name", "call"} <= set(group.columns)  # nothing dropped
    assert log.raw("state_name")[1][0] == "boost" and log.acceleration_kind == "gravity_removed"


def test_altos_v5_header_repair_and_invalid_values(flightlogs):
    log = quiet_read(flightlogs / "psas_launch10_2013/2013-06-30_PSAS_Launc_10_TeleMetrum_Data.csv")
    cols = log.raw_groups[0].columns
    assert "main_voltage" in cols and "main_voltageaccel_x" not in cols
    assert np.isnan(log.temperature[0])  # 2147483647.0 = not measured
    assert log.raw("temperature")[1][0] == 2147483647.0  # the raw column keeps the file's value
    assert log.metadata["header_Main deploy"] == "350" and log.metadata["device"] == "TeleMetrum-v1.0"
    assert log.metadata["site_elevation_m"] == pytest.approx(1261.22, abs=3.0)  # altitude - height on the pad
    assert [e.name for e in log.events if e.source == "device"][:2] == ["liftoff", "burnout"]


def test_stratologger_units_and_device_events(flightlogs):
    log = quiet_read(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    # header: Ground Elevation 671' MSL; Drogue At 12.55 s, Main At 45.20 s (device time)
    assert log.metadata["site_elevation_m"] == pytest.approx(671 * FT)
    assert log.event("drogue").time_s == pytest.approx(12.55 - 0.15)
    assert log.event("main").time_s == pytest.approx(45.20 - 0.15)
    assert log.temperature[0] == pytest.approx((49.75 - 32) * 5 / 9 + 273.15)  # first row 49.75 F
    txt = quiet_read(flightlogs / "samples/ISSUIUC_20231118_SLCF_export1.txt")
    assert txt.temperature[0] == pytest.approx((58.7 - 32) * 5 / 9 + 273.15)  # '58.7F'
    noh = quiet_read(flightlogs / "samples/ISSUIUC_20231001_SG1.1-Booster_StratoLogger_noheader.txt")
    assert noh.temperature[0] == pytest.approx((100.5 - 32) * 5 / 9 + 273.15)  # '100.5F' in the first row


def test_raven_channels_keep_their_own_time(flightlogs):
    log = quiet_read(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv")
    groups = {g.name: g for g in log.raw_groups}
    assert set(groups) == {"axial_accel_gs", "altitude_ft_agl"}
    assert np.median(np.diff(groups["axial_accel_gs"].arrays()["t"])) == pytest.approx(0.0025)  # 400 Hz
    assert np.median(np.diff(groups["altitude_ft_agl"].arrays()["t"])) == pytest.approx(0.05)  # 20 Hz
    assert log.acceleration is not None and log.velocity_derived and log.acceleration_kind == "specific_force"


def test_derived_velocity_is_smoothed_derivative(flightlogs):
    # Raven has no velocity: the derived one, integrated, gives back the altitude gain to apogee.
    log = quiet_read(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv")
    i = int(np.argmax(log.altitude))
    gain = np.trapezoid(log.vertical_velocity[: i + 1], log.t[: i + 1])
    assert gain == pytest.approx(log.altitude[i] - log.altitude[0], rel=0.01)


def test_detected_events(flightlogs):
    log = quiet_read(flightlogs / "ndrt_2020/ndrt_2020_flight_data.csv")
    names = {e.name: e for e in log.events}
    assert names["apogee"].source == "detected" and names["apogee"].time_s == pytest.approx(log.apogee_time_s)
    assert 3.0 < names["burnout"].time_s < 6.0  # L1395 burns 3.45 s; speed peaks near burnout
    assert names["landing"].time_s > names["apogee"].time_s
    # NDRT's main opened at 550 ft (168 m) near 65 s: one deployment, a few seconds' inflation later.
    deps = [e for e in log.events if e.name == "deployment"]
    assert len(deps) == 1 and 64.0 < deps[0].time_s < 70.0


# ---------------------------------------------------------------------- quirks of real exports


def test_rrc3_synthetic(data_dir):
    log = read_log(data_dir / "rrc3_synthetic.csv")
    assert log.metadata["format"] == "rrc3-mdacs"
    assert log.apogee_m == pytest.approx(72.0) and log.event("apogee").source == "device"
    assert log.event("apogee").time_s == pytest.approx(0.60 - log.metadata["liftoff_device_time_s"])
    assert log.event("main").time_s == pytest.approx(0.85 - log.metadata["liftoff_device_time_s"])
    assert log.pressure[0] == 98000.0 and np.isnan(log.temperature[1])


def test_rrc3_damaged_tail_rows_keep_their_essentials(data_dir):
    """mDACS rows whose trailing cells shift or go missing keep time, altitude, pressure, velocity."""
    with pytest.warns(DataWarning, match=r"5 unreadable cell\(s\) in 3 row\(s\) kept as missing values "
                                         r"\(lines 43, 44, 45\)"):
        log = read_log(data_dir / "rrc3_damaged_tail.csv")
    clean = read_log(data_dir / "rrc3_synthetic.csv")
    assert len(log.t) == len(clean.t) + 3
    assert log.t[-1] == pytest.approx(clean.t[-1] + 0.15) and log.altitude[-1] == clean.altitude[-1]
    assert np.all(np.isnan(log.temperature[-3:])) and log.pressure[-1] == clean.pressure[-1]


def test_one_sample_spike_is_not_the_apogee(data_dir, flightlogs):
    """+12000 ft for one sample at the drogue ejection: not the apogee, not an event, not a velocity."""
    with pytest.warns(DataWarning, match=r"altitude spike\(s\) replaced.*12.55 s \(4393 m\)"):
        log = read_log(data_dir / "datacap_ejection_spike.csv")
    clean = quiet_read(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    assert log.apogee_m == pytest.approx(clean.apogee_m) and log.apogee_time_s == clean.apogee_time_s
    assert [(e.name, e.time_s) for e in log.events] == [(e.name, e.time_s) for e in clean.events]
    assert np.nanmax(np.abs(log.vertical_velocity)) < 200  # the device's own velocity; no 4 km/0.05 s jump
    t_raw, alt_raw = log.raw("altitude")
    t_c, alt_c = clean.raw("altitude")
    k = int(np.argmin(np.abs(t_raw - (12.55 - 0.15))))
    assert alt_raw[k] == alt_c[k] + 12000  # the raw column keeps the file's value


def test_device_ground_zero_is_trusted(data_dir, flightlogs):
    """A first second reading -1000 ft (ignition transient) must not move the ground (it made apogee 6.6 %
    high): StratoLogger altitude is AGL with the device's own zero."""
    log = quiet_read(data_dir / "datacap_ignition_transient.csv")
    clean = quiet_read(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    assert log.metadata["ground_level_m"] == 0.0
    assert log.apogee_m == pytest.approx(2459 * FT, abs=0.01) == clean.apogee_m
    assert log.metadata["liftoff_device_time_s"] == pytest.approx(0.15)


def test_stated_apogee_is_cross_checked(flightlogs, tmp_path):
    text = (flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv").read_text()
    with warnings.catch_warnings():
        warnings.simplefilter("error", DataWarning)
        with pytest.raises(DataWarning, match="spike"):  # the file has one real spike (898 ft at 11.20 s)
            read_log(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    f = tmp_path / "dc.csv"
    f.write_text(text.replace("Apogee: 2450' AGL", "Apogee: 2600' AGL"))
    with pytest.warns(DataWarning, match=r"differs by -5\.4% from the 792\.5 m the file states"):
        read_log(f)


def test_liftoff_is_the_first_boost(data_dir):
    """A sustainer's log (boost, coast, boost): liftoff at the first boost, the second is an ignition."""
    log = quiet_read(data_dir / "altos_sustainer_two_boosts.csv")
    assert log.metadata["liftoff_device_time_s"] == 0.0
    dev = [(e.name, e.time_s) for e in log.events if e.source == "device"]
    assert dev[:4] == [("liftoff", 0.0), ("burnout", 2.5), ("ignition", 4.0), ("burnout", 5.18)]


def test_mostly_missing_device_velocity_is_derived(data_dir, flightlogs):
    with pytest.warns(DataWarning, match=r"velocity is missing for 9\d% of the ascent"):
        log = read_log(data_dir / "altos_speed_missing.csv")
    good = quiet_read(flightlogs / "samples/ISSUIUC_20240323_Kairos-Booster_TeleMega.csv")
    assert log.velocity_derived and not good.velocity_derived
    assert np.isfinite(log.vertical_velocity).all()
    assert log.event("burnout").time_s == pytest.approx(5.18)  # the device's state, not 28.5 s
    # In the coast the derived velocity integrates to the altitude gained: 10 s to 20 s, within 1 %.
    coast = (log.t >= 10) & (log.t <= 20)
    gain = np.trapezoid(log.vertical_velocity[coast], log.t[coast])
    assert gain == pytest.approx(log.altitude[coast][-1] - log.altitude[coast][0], rel=0.01)


def test_no_invented_deployments(data_dir):
    """Ballistic flight: no parachute event.  End-of-log garbage (30000 ft, -5000 ft): no event, no apogee."""
    ballistic = quiet_read(data_dir / "ballistic_sim_20hz.csv", mapping="time=time_s:s,altitude=alt_m:m")
    assert {e.name for e in ballistic.events} == {"liftoff", "burnout", "apogee", "landing"}
    # the simulated flight: apogee 1331.48 m at 16.85 s after ignition (liftoff at 0.02 s), landing 34.75 s
    assert ballistic.apogee_m == pytest.approx(1331.48, abs=2.0)
    assert ballistic.event("landing").time_s == pytest.approx(34.75 - ballistic.metadata["liftoff_device_time_s"],
                                                              abs=0.5)
    raven = quiet_read(data_dir / "raven_end_outliers.csv")
    assert raven.apogee_m == pytest.approx(4331.88 * FT, abs=0.6)
    assert [e.name for e in raven.events].count("deployment") == 1
    assert raven.event("landing").time_s < raven.t[-1] - 1.0


def test_device_states_are_the_only_deployments(flightlogs):
    """EasyMega logged boost, coast, drogue only: no 'main' or 'deployment' is added from the descent."""
    log = quiet_read(flightlogs / "samples/ISSUIUC_20230621_IREC2023_EasyMega.csv")
    assert {e.name for e in log.events} == {"liftoff", "burnout", "apogee", "drogue"}


def test_cut_off_last_row_is_dropped(flightlogs):
    with pytest.warns(DataWarning, match=r"dropped 1 damaged row\(s\) of 6891: line 6892 \(12 fields where the "
                                         r"header has 30"):
        read_log(flightlogs / "samples/ISSUIUC_20230621_IREC2023_EasyMega.csv")


def test_mostly_unreadable_file_still_fails(flightlogs, tmp_path):
    src = (flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv").read_text().splitlines()
    f = tmp_path / "cut.csv"
    f.write_text("\n".join(src[:100] + [ln[:40] for ln in src[100:]]) + "\n")  # 4 of 5 rows cut
    with pytest.raises(DataFileError, match=r"line 101: 8 fields where the header has 69 .*\(491 of 590 rows "
                                            r"damaged: not a readable file of this format\)"):
        read_log(f)


def test_bom_and_undecodable_bytes(data_dir, flightlogs):
    """A byte-order mark does not hide the format; 'co\\xe4st' neither breaks the file nor becomes an event."""
    with pytest.warns(DataWarning, match=r"1 byte\(s\) that are not UTF-8 replaced"):
        log = read_log(data_dir / "altos_bom_latin1_state.csv")
    clean = quiet_read(flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv")
    assert log.metadata["format"] == "altos-csv-v6"
    assert [(e.name, e.time_s) for e in log.events] == [(e.name, e.time_s) for e in clean.events]
    assert all("\ufffd" not in e.name for e in log.events)


def test_map_reads_only_the_mapped_columns(flightlogs):
    """The packet export has a BOM, a text column ('sense': '0.00 0.00 0.00 4.20') and 'TRUE' checksums."""
    log = quiet_read(flightlogs / "samples/ISSUIUC_20240323_Kairos-Sustainer_telemetry-packets.csv",
                     mapping="time=tick:s,altitude=height:m")
    g = log.raw_groups[0]
    assert g.columns[0] == "serial"  # the byte-order mark is not part of the first column's name
    assert dict(zip(g.columns, g.text))["sense"] and dict(zip(g.columns, g.text))["crc"]
    assert log.raw("crc")[1][0] == "TRUE" and log.velocity_derived


def test_mapped_csv(tmp_path):
    f = tmp_path / "any.csv"
    rows = ["t,alt_ft,note"] + [f"{0.1 * i:.1f},{max(0.0, 50 * (0.1 * i - 1) * (6 - 0.1 * i)) if i > 10 else 0.0},"
                                f"{'ok' if i % 7 else 'spare cell, quoted'}" for i in range(0, 80)]
    f.write_text("\n".join(rows) + "\n")
    log = read_log(f, mapping="time=t:s,altitude=alt_ft:ft")
    assert log.apogee_m == pytest.approx(max(float(r.split(",")[1]) for r in rows[1:]) * FT)
    assert log.velocity_derived


@pytest.mark.parametrize("text, match", [
    ("hello\nworld\n", r"matches no known log format \(tried: altos"),
    ("PerfectFlite SL100\nData: (Time, Altitude, Velocity, Temperature (F), Voltage)\n0.0, 0, 0, 50, 9\n"
     "0.05, x, 0, 50, 9\n", r"line 4: altitude 'x' is not a number"),
    ("Time\tAltitude\tTemp.\tVoltage\n0.0\tz\t50F\t9\n0.05\ty\t50F\n", "line 2: Altitude 'z' is not a number"),
])
def test_bad_input(tmp_path, text, match):
    f = tmp_path / "bad.csv"
    f.write_text(text)
    with pytest.raises(DataFileError, match=match) as exc:
        read_log(f)
    assert "bad.csv" in str(exc.value)


def test_bad_map_names_every_problem():
    from rocketfmu.telemetry import parse_map

    with pytest.raises(DataFileError, match=r"field 'alt' is not one of.*unit 'furlong' for time"):
        parse_map("alt=h:m,time=t:furlong")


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
    assert [e.name for e in log.events if e.source == "device"] == ["liftoff", "burnout", "drogue", "main",
                                                                    "landing"]
    if has_gps:
        assert {"gyro_roll", "mag_z", "tilt", "pyro", "igniter_d", "pdop"} <= set(log.raw_groups[0].columns)


def test_datacap_column_list_from_the_data_line(flightlogs, tmp_path):
    # The real SL100 export with its Velocity column removed: the reader follows the 'Data:' line.
    lines = (flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv").read_text().splitlines()
    i = next(k for k, ln in enumerate(lines) if ln.startswith("Data:"))
    out = lines[:i] + ["Data: (Time, Altitude, Temperature (F), Voltage)"]
    out += [", ".join(p for j, p in enumerate(ln.split(", ")) if j != 2) for ln in lines[i + 1:] if ln.strip()]
    f = tmp_path / "novel.csv"
    f.write_text("\n".join(out) + "\n")
    log = quiet_read(f)
    full = quiet_read(flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv")
    assert log.velocity_derived and not full.velocity_derived
    assert log.apogee_m == pytest.approx(full.apogee_m) and len(log.t) == len(full.t)
    # derived and recorded velocities agree at their peaks within 5 %
    assert np.max(log.vertical_velocity) == pytest.approx(np.max(full.vertical_velocity), rel=0.05)


def test_two_altimeters_of_one_flight_share_a_timeline(flightlogs, tmp_path):
    """SG1.1 booster: its TeleMetrum (GPS, so UTC) and its StratoLogger (no clock) both put liftoff at
    t = 0; the TeleMetrum's log time is its GPS UTC, the StratoLogger's the documented fixed epoch."""
    tm = quiet_read(flightlogs / "samples/ISSUIUC_20231001_SG1.1-Booster_TeleMetrum.csv")
    sl = quiet_read(flightlogs / "samples/ISSUIUC_20231001_SG1.1-Booster_StratoLogger_noheader.txt")
    # GPS row 1: 2013-04-27 20:16:12 at device time -0.30 s (the receiver's date, as it wrote it)
    assert tm.metadata["liftoff_utc"] == "2013-04-27T20:16:12.300000Z" and sl.utc_liftoff_ns is None
    a = read_mcap(write_flight_log(tm, tmp_path / "tm.mcap"))
    b = read_mcap(write_flight_log(sl, tmp_path / "sl.mcap"))
    assert (a.metadata["time_base"], b.metadata["time_base"]) == ("utc", "fixed-epoch")
    assert a.flight.event("liftoff").time_s == b.flight.event("liftoff").time_s == 0.0


def test_garbled_cell_row_dropped_by_the_line_reader(flightlogs, tmp_path):
    """A row of the right length with a garbled number: the fast reader hands over to the line reader,
    which drops just that row and names it."""
    lines = (flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv").read_text().split("\n")
    cells = lines[100].split(",")
    cells[10] = "  98.1.35"  # pressure
    lines[100] = ",".join(cells)
    f = tmp_path / "garbled.csv"
    f.write_text("\n".join(lines))
    with pytest.warns(DataWarning, match=r"dropped 1 damaged row\(s\) of 590: line 101 \(pressure '98.1.35' is not"):
        log = read_log(f)
    assert len(log.t) == 589
    clean = quiet_read(flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv")
    assert log.apogee_m == clean.apogee_m and log.raw_groups[0].batches is None
    assert sum(1 for _ in log.raw_groups[0].rows()) == 589


def test_utf16_export(flightlogs, tmp_path):
    """A log re-saved by a spreadsheet as 'Unicode text' (UTF-16 with its mark) reads the same."""
    src = flightlogs / "samples/ISSUIUC_20211030_TeleMetrum.csv"
    f = tmp_path / "u16.csv"
    f.write_bytes(src.read_text().encode("utf-16"))
    a, b = quiet_read(f), quiet_read(src)
    assert len(a.t) == len(b.t) and a.apogee_m == b.apogee_m and a.events == b.events


def test_semicolon_csv_with_decimal_commas(tmp_path):
    f = tmp_path / "eu.csv"
    rows = ["Zeit;Hoehe;Notiz"] + [f"{0.1 * i:.1f};{max(0.0, 50 * (0.1 * i - 1) * (6 - 0.1 * i)):.2f};x".replace(".", ",")
                                   for i in range(80)]
    f.write_text("\n".join(rows) + "\n")
    log = read_log(f, mapping="time=Zeit:s,altitude=Hoehe:m")
    # 50 (t - 1)(6 - t) peaks at t = 3.5 s: 312.5 m (the pad is 0 until 1 s)
    assert log.apogee_m == pytest.approx(312.5) and len(log.t) == 80


def test_datacap_in_metres(flightlogs, tmp_path):
    text = (flightlogs / "samples/ISSUIUC_20221029_SL100_datacap.csv").read_text()
    head, data = text.split("Data: (Time, Altitude, Velocity, Temperature (F), Voltage)")
    rows = []
    for ln in data.strip().splitlines():
        c = [x.strip() for x in ln.split(",")]
        c[1] = f"{float(c[1]) * FT:.3f}"
        rows.append(", ".join(c))
    f = tmp_path / "m.csv"
    f.write_text(head.replace("2450' AGL", "746.8m AGL") + "Data: (Time, Altitude (m), Velocity, Temperature (F), "
                 "Voltage)\n" + "\n".join(rows) + "\n")
    log = quiet_read(f)
    assert log.apogee_m == pytest.approx(2459 * FT, abs=0.01)
    assert log.metadata["device_apogee_m"] == pytest.approx(746.8)


def test_rrc3_header_with_units(data_dir, tmp_path):
    """An mDACS export whose header carries units ('Altitude (ft)') is read in those units."""
    lines = (data_dir / "rrc3_synthetic.csv").read_text().splitlines()
    out = ["Time (s),Altitude (ft),Pressure (Pa),Velocity (ft/s),Temperature (C),Events,Voltages (V)"]
    for ln in lines[1:]:
        c = ln.split(",")
        c[1] = f"{float(c[1]) / FT:.4f}"
        c[3] = f"{float(c[3]) / FT:.4f}"
        out.append(",".join(c))
    f = tmp_path / "ft.csv"
    f.write_text("\n".join(out) + "\n")
    log = read_log(f)
    assert log.metadata["format"] == "rrc3-mdacs" and log.apogee_m == pytest.approx(72.0, abs=1e-3)
    assert log.raw_groups[0].units[0] == "ft"
