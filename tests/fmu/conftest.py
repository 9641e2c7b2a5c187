"""The FMUs are built once per test session, in a fresh interpreter (rocketfmu.fmu.master.build_fmus)."""

import pytest

from rocketfmu.fmu.master import build_fmus


@pytest.fixture(scope="session")
def fmus(tmp_path_factory):
    return build_fmus(tmp_path_factory.mktemp("fmus"))


@pytest.fixture(scope="session")
def rocket_fmu(fmus):
    return fmus[0]


@pytest.fixture(scope="session")
def recovery_fmu(fmus):
    return fmus[1]
