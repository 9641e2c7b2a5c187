"""Telemetry: recorded flights (the FlightLog record), one reader module per device family, and
the MCAP layout shared by logs and simulations.

Public names only; the rooms inside are ``record`` (the typed records), ``readers`` (the
registry of content detectors and a module per device family), ``processing`` (liftoff,
ground, spikes, derived velocity, events) and ``mcap_io`` (writer and reader).
"""

from .mcap_io import (SCHEMAS, McapContents, McapWriter, flat_encoder, mcap_info, message_class, read_mcap,
                      write_coupled, write_flight_log, write_simulation)
from .processing import FIXED_LIFTOFF_UTC_NS, finalize
from .readers import FORMATS, MAP_FIELDS, detect_format, parse_map, read_log, read_raw
from .record import FT, G0, FlightLog, LogEvent, RawGroup, RawLog, memory_group

__all__ = ["FIXED_LIFTOFF_UTC_NS", "FORMATS", "FT", "FlightLog", "G0", "LogEvent", "MAP_FIELDS", "McapContents",
           "McapWriter", "RawGroup", "RawLog", "SCHEMAS", "detect_format", "finalize", "flat_encoder", "mcap_info",
           "memory_group", "message_class", "parse_map", "read_log", "read_mcap", "read_raw", "write_coupled",
           "write_flight_log", "write_simulation"]
