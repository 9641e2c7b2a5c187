"""Shared fixtures: paths to the repo's data (tests use only what the repo ships)."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "tests" / "data"
FLIGHTLOGS = ROOT / "flightlogs"


@pytest.fixture
def data_dir() -> Path:
    return DATA


@pytest.fixture
def flightlogs() -> Path:
    return FLIGHTLOGS
