"""The fast flat encoder writes what the protobuf classes decode, field for field."""

import math

import pytest

from rocketfmu.telemetry import SCHEMAS, flat_encoder, message_class


@pytest.mark.parametrize("name", ["SimState", "FlightState"])
def test_flat_encoder_round_trip(name):
    fields = SCHEMAS[name]
    values = []
    for i, (_, ftype, _) in enumerate(fields):
        values.append(True if ftype == 8 else (3 if ftype == 5 else (i * 1.25 - 7.5 if i != 2 else math.nan)))
    msg = message_class(name).FromString(flat_encoder(name)(*values))
    for (fname, _, _), v in zip(fields, values):
        got = getattr(msg, fname)
        assert (math.isnan(got) and math.isnan(v)) or got == v, fname


def test_flat_encoder_falls_back_for_large_ints():
    enc = flat_encoder("SimState")
    values = [0.0] * 13 + [300, 5]
    msg = message_class("SimState").FromString(enc(*values))
    assert msg.stage == 300 and msg.phase == 5
