"""CLI tests of ``rocketfmu validate``, ``fmu build`` and ``view`` without an output."""

import zipfile

from rocketfmu.cli import main


def test_validate_cli(flightlogs, tmp_path, capsys):
    out = tmp_path / "val"
    assert main(["validate", str(flightlogs), "--out", str(out), "--no-rrd"]) == 0
    text = capsys.readouterr().out
    assert "| NDRT 2020 |" in text and "| Bella Lui 2020 |" in text and "| PSAS Launch 10 |" in text
    assert (out / "report.md").read_text() in text
    assert sorted(p.name for p in out.glob("*.png")) == ["bella_lui_2020.png", "ndrt_2020.png",
                                                         "psas_launch10_2013.png"]


def test_validate_cli_empty_folder(tmp_path, capsys):
    assert main(["validate", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "no flight folders" in capsys.readouterr().err


def test_fmu_build_cli(tmp_path, capsys):
    assert main(["fmu", "build", "--out", str(tmp_path)]) == 0
    lines = capsys.readouterr().out.split()
    assert lines == [str(tmp_path / "RocketFMU.fmu"), str(tmp_path / "Recovery.fmu"),
                     str(tmp_path / "AirbrakeController.fmu")]
    names = zipfile.ZipFile(tmp_path / "RocketFMU.fmu").namelist()
    assert "modelDescription.xml" in names and "resources/rocketfmu_fmu_0_1_0/core/stepper.py" in names
    assert "resources/rocketfmu_fmu_0_1_0/rocket/presets/ndrt-2020.toml" in names
    assert not [n for n in tmp_path.iterdir() if n.name.startswith(".")]  # no staging left behind


def test_view_without_output_is_a_usage_error(flightlogs, tmp_path, capsys):
    mc = tmp_path / "f.mcap"
    assert main(["log", "ingest", str(flightlogs / "bella_lui_2020/bella_lui_flight_data_filtered.csv"), "-o",
                 str(mc)]) == 0
    capsys.readouterr()
    assert main(["view", str(mc)]) == 2
    assert "--rrd" in capsys.readouterr().err
