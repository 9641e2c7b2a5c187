"""One MCAP layout for recorded flights and simulated runs (protobuf messages, zstd chunks).

Topics:
- ``/flight/state`` (rocketfmu.FlightState): the clean SI series, one message per sample;
- ``/flight/gps`` (foxglove.LocationFix): every new GPS fix, for Foxglove's map panel and
  Rerun's map view;
- ``/flight/events`` (rocketfmu.Event) and ``/flight/log`` (foxglove.Log, the same events as
  log lines for Foxglove's log panel);
- ``/flight/raw/<group>`` (rocketfmu.raw.<Group>): the file's own columns of one time base, one
  named field per source column (``/flight/raw/altos.pressure``), the file's values and units;
  the channel metadata maps each field to its column (``column.<field>``) and unit
  (``unit.<field>``);
- ``/sim/state`` (rocketfmu.SimState), ``/sim/events`` (rocketfmu.Event), ``/sim/log``.

Time: every message carries its time from liftoff (simulations: from ignition) as ``t_s``.
Its MCAP log time is UTC: liftoff's real UTC where the log tells it (a GPS date and time),
else the fixed instant FIXED_LIFTOFF_UTC_NS (2000-01-01T00:00:00Z) for liftoff, the same for
every file, so two altimeters of one flight (or a prediction and a log) line up when opened
together.  The metadata record ``rocketfmu`` holds plain strings (numbers and tables as JSON,
listed in its ``json_keys``).  Attachments: the original log (zstd-compressed, ``.zst``), the
rocket TOML and motor files.  Schemas are FileDescriptorSets (foxglove-schemas-protobuf for the
well-known ones), so Foxglove, Rerun's MCAP importer and mcap-protobuf-support decode them.
The writer streams: rows go to the file as they are read.
"""

from __future__ import annotations

import json
import math
import re
import struct
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from ..core.errors import DataFileError
from ..files import atomic_path
from .processing import FIXED_LIFTOFF_UTC_NS
from .record import FlightLog, LogEvent, RawGroup, memory_group

PACKAGE = "rocketfmu"
NS = 1_000_000_000

_T = descriptor_pb2.FieldDescriptorProto
_D, _I32, _B, _S = _T.TYPE_DOUBLE, _T.TYPE_INT32, _T.TYPE_BOOL, _T.TYPE_STRING

#: message name -> [(field name, type, repeated)], field numbers in order from 1.
SCHEMAS = {
    "FlightState": [("t_s", _D, False), ("altitude_m", _D, False), ("vertical_velocity_m_s", _D, False),
                    ("acceleration_m_s2", _D, False), ("pressure_pa", _D, False), ("temperature_k", _D, False),
                    ("latitude_deg", _D, False), ("longitude_deg", _D, False), ("gps_altitude_m", _D, False),
                    ("velocity_derived", _B, False)],
    "SimState": [("t_s", _D, False), ("x_m", _D, False), ("altitude_m", _D, False), ("vx_m_s", _D, False),
                 ("vy_m_s", _D, False), ("speed_m_s", _D, False), ("flight_angle_rad", _D, False),
                 ("mass_kg", _D, False), ("thrust_n", _D, False), ("cd", _D, False), ("mach", _D, False),
                 ("dynamic_pressure_pa", _D, False), ("acceleration_m_s2", _D, False), ("stage", _I32, False),
                 ("phase", _I32, False), ("specific_force_m_s2", _D, False),
                 # appended with the 3-D model (files written before read them as 0)
                 ("cross_m", _D, False), ("vcross_m_s", _D, False), ("east_m", _D, False), ("north_m", _D, False),
                 # appended with the attitude (issue 23; files written before read them as 0)
                 ("angle_of_attack_rad", _D, False), ("pitch_rad", _D, False), ("yaw_rad", _D, False),
                 # appended with the air brakes (issue 24; files written before read it as 0: none)
                 ("airbrake_level", _D, False)],
    "Event": [("t_s", _D, False), ("name", _S, False), ("source", _S, False), ("stage", _I32, False),
              ("altitude_m", _D, False), ("x_m", _D, False), ("speed_m_s", _D, False),
              ("east_m", _D, False), ("north_m", _D, False)],
}


def _file_descriptor(name: str, fields, package: str = PACKAGE) -> descriptor_pb2.FileDescriptorProto:
    fdp = descriptor_pb2.FileDescriptorProto(name=f"{package.replace('.', '/')}/{name}.proto", package=package,
                                             syntax="proto3")
    msg = fdp.message_type.add(name=name)
    for i, (fname, ftype, repeated) in enumerate(fields, start=1):
        msg.field.add(name=fname, number=i, type=ftype,
                      label=_T.LABEL_REPEATED if repeated else _T.LABEL_OPTIONAL)
    return fdp


_POOL = descriptor_pool.DescriptorPool()
_CLASSES = {}
for _name, _fields in SCHEMAS.items():
    _POOL.Add(_file_descriptor(_name, _fields))
    _CLASSES[_name] = message_factory.GetMessageClass(_POOL.FindMessageTypeByName(f"{PACKAGE}.{_name}"))


def schema_bytes(name: str) -> bytes:
    """The FileDescriptorSet of one of our message types (what MCAP's protobuf profile stores)."""
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(_file_descriptor(name, SCHEMAS[name]))
    return fds.SerializeToString()


def message_class(name: str):
    return _CLASSES[name]


class BatchEncoder:
    """Vectorized encoding of many flat messages at once (the wire format of :func:`_encoder`):
    the numeric fields of a batch of rows are laid into one packed numpy record array whose
    records are the messages' bytes (tags as constant fields), then sliced; string fields are
    appended per row.  Used for the long streams (a 200 MB log has half a million raw rows)."""

    def __init__(self, fields):
        parts, self.numeric, self.strings, self.small_ints = [], [], [], []
        for i, (_, ftype, repeated) in enumerate(fields, start=1):
            if repeated or ftype not in (_D, _I32, _B, _S) or i > 2047:
                raise ValueError("not a flat message")
            wire = 1 if ftype == _D else (2 if ftype == _S else 0)
            tag = (i << 3) | wire
            tag_bytes = bytes([tag]) if tag < 128 else bytes([(tag & 0x7F) | 0x80, tag >> 7])
            if ftype == _S:
                self.strings.append((i - 1, tag_bytes))
                continue
            for j, b in enumerate(tag_bytes):
                parts.append((f"g{i}_{j}", "u1", b))
            parts.append((f"v{i}", "<f8" if ftype == _D else "u1", None))
            self.numeric.append(i - 1)
            if ftype != _D:
                self.small_ints.append(i - 1)
        self.dtype = np.dtype([(n, t) for n, t, _ in parts])
        self.tags = [(n, b) for n, _, b in parts if b is not None]
        self.names = [n for n, _, b in parts if b is None]

    def encode(self, columns: list) -> list[bytes] | None:
        """columns: one sequence per field (all the same length); None if a small int is out of 0..127."""
        m = len(columns[0])
        arr = np.empty(m, self.dtype)
        for n, b in self.tags:
            arr[n] = b
        for n, k in zip(self.names, self.numeric):
            col = np.asarray(columns[k], dtype=float)
            if k in self.small_ints:
                if m and (np.nanmin(col) < 0 or np.nanmax(col) > 127 or np.isnan(col).any()):
                    return None
            arr[n] = col
        raw = arr.tobytes()
        rec = self.dtype.itemsize
        out = [raw[i * rec:(i + 1) * rec] for i in range(m)]
        for k, tag in self.strings:
            col = columns[k]
            for i in range(m):
                b = str(col[i]).encode("utf-8")
                out[i] += tag + _varint(len(b)) + b
        return out


def _varint(n: int) -> bytes:
    out = bytearray()
    while True:
        byte = n & 0x7F
        n >>= 7
        out.append(byte | 0x80 if n else byte)
        if not n:
            return bytes(out)


#: Rows per batch of the streaming writers.
BATCH = 8192


def flat_encoder(name: str):
    """An encoder of one message of our flat types: encode(*values) -> bytes (the BatchEncoder's
    wire format; the protobuf class where a small int is out of its 0..127 range)."""
    fields = SCHEMAS[name]
    enc = BatchEncoder(fields)
    cls = _CLASSES[name]
    names = [f[0] for f in fields]

    def encode(*values):
        out = enc.encode([[v] for v in values])
        return out[0] if out is not None else cls(**dict(zip(names, values))).SerializeToString()

    return encode


# ------------------------------------------------------------------------ raw groups

def field_name(column: str, taken: set) -> str:
    """A protobuf field name for a source column: lower case, [a-z0-9_], unique."""
    base = re.sub(r"[^a-z0-9]+", "_", column.lower()).strip("_") or "column"
    if base[0].isdigit():
        base = "c_" + base
    name, k = base, 2
    while name in taken or name in ("t_s",):
        name, k = f"{base}_{k}", k + 1
    taken.add(name)
    return name


def _message_name(group: str) -> str:
    return "".join(p.capitalize() for p in re.split(r"[^A-Za-z0-9]+", group) if p) or "Group"


def raw_schema(group: RawGroup):
    """(message full name, FileDescriptorSet bytes, field names, fields) of a raw group: t_s, then
    one field per source column (double, or string for text columns)."""
    taken: set = set()
    fnames = [field_name(c, taken) for c in group.columns]
    fields = [("t_s", _D, False)] + [(f, _S if is_text else _D, False) for f, is_text in zip(fnames, group.text)]
    pkg = f"{PACKAGE}.raw"
    name = _message_name(group.name)
    fdp = _file_descriptor(name, fields, pkg)
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(fdp)
    return f"{pkg}.{name}", fds.SerializeToString(), fnames, fields


# ------------------------------------------------------------------------ writing

def _plain_metadata(values: dict) -> dict:
    """Metadata as plain strings: strings stay as they are, anything else is JSON (listed in json_keys)."""
    out, json_keys = {}, []
    for k, v in values.items():
        if isinstance(v, str):
            out[k] = v
        else:
            out[k] = json.dumps(v, default=str)
            json_keys.append(k)
    out["json_keys"] = ",".join(json_keys)
    return out


def _decode_md(values: dict) -> dict:
    keys = set(filter(None, values.get("json_keys", "").split(",")))
    out = {}
    for k, v in values.items():
        if k == "json_keys":
            continue
        if k in keys:
            try:
                out[k] = json.loads(v)
                continue
            except ValueError:
                pass
        out[k] = v
    return out


class McapWriter:
    """Streaming writer of our layout (context manager; writes atomically: a failed or
    interrupted write leaves no file).  ``base_ns``: the UTC log time (ns) of t = 0."""

    def __init__(self, path: str | Path, base_ns: int = FIXED_LIFTOFF_UTC_NS):
        self.path = Path(path)
        self._ctx = atomic_path(self.path)
        tmp = self._ctx.__enter__()
        from mcap.writer import CompressionType, Writer

        self._fh = open(tmp, "wb")
        self._w = Writer(self._fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self._w.start(profile="protobuf", library="rocketfmu")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.base_ns = int(base_ns)

    def __enter__(self):
        return self

    def __exit__(self, exc_type, exc, tb):
        if exc_type is None:
            self._w.finish()
            self._fh.close()
            self._ctx.__exit__(None, None, None)
        else:
            self._fh.close()
            self._ctx.__exit__(exc_type, exc, tb)
        return False

    def schema(self, name: str, data: bytes) -> int:
        if name not in self._schemas:
            self._schemas[name] = self._w.register_schema(name=name, encoding="protobuf", data=data)
        return self._schemas[name]

    def channel(self, topic: str, schema: str, metadata: dict | None = None, schema_data: bytes | None = None) -> int:
        """A channel of one of our schemas (by short name), or of any full name with its data."""
        if topic not in self._channels:
            full = schema if schema_data is not None else f"{PACKAGE}.{schema}"
            sid = self.schema(full, schema_data if schema_data is not None else schema_bytes(schema))
            self._channels[topic] = self._w.register_channel(topic=topic, message_encoding="protobuf", schema_id=sid,
                                                             metadata={k: str(v) for k, v in (metadata or {}).items()})
        return self._channels[topic]

    def proto_channel(self, topic: str, cls) -> int:
        """A channel of a compiled protobuf class (foxglove.*), its FileDescriptorSet from mcap_protobuf."""
        from mcap_protobuf.schema import build_file_descriptor_set

        if topic not in self._channels:
            sid = self.schema(cls.DESCRIPTOR.full_name, build_file_descriptor_set(cls).SerializeToString())
            self._channels[topic] = self._w.register_channel(topic=topic, message_encoding="protobuf", schema_id=sid,
                                                             metadata={})
        return self._channels[topic]

    def log_time(self, t_s: float) -> int:
        return max(0, int(round(t_s * NS)) + self.base_ns)

    def write(self, channel_id: int, t_s: float, data: bytes, seq: int = 0) -> None:
        lt = self.log_time(t_s)
        self._w.add_message(channel_id=channel_id, log_time=lt, data=data, publish_time=lt, sequence=seq)

    def write_many(self, channel_id: int, t_s, datas, seq0: int = 0) -> None:
        """Messages of one channel at times t_s (s): one log time computation for the batch."""
        lts = np.maximum(0, np.round(np.asarray(t_s, dtype=float) * NS).astype(np.int64) + self.base_ns).tolist()
        add = self._w.add_message
        for i, (lt, data) in enumerate(zip(lts, datas)):
            add(channel_id=channel_id, log_time=lt, data=data, publish_time=lt, sequence=seq0 + i)

    def metadata(self, name: str, values: dict) -> None:
        self._w.add_metadata(name, _plain_metadata(values))

    def attach(self, name: str, data: bytes, media_type: str = "application/octet-stream") -> None:
        now = time.time_ns()
        self._w.add_attachment(create_time=now, log_time=now, name=name, media_type=media_type, data=data)

    def events(self, topic: str, events, log_topic: str | None = None) -> None:
        """Events as rocketfmu.Event on topic and, with log_topic, as foxglove.Log lines."""
        ch = self.channel(topic, "Event")
        Ev = _CLASSES["Event"]
        log_ch = None
        if log_topic:
            from foxglove_schemas_protobuf.Log_pb2 import Log

            log_ch = self.proto_channel(log_topic, Log)
        for i, e in enumerate(events):
            msg = Ev(t_s=e["t_s"], name=e["name"], source=e.get("source", ""), stage=int(e.get("stage", 0)),
                     altitude_m=e.get("altitude_m", math.nan), x_m=e.get("x_m", math.nan),
                     speed_m_s=e.get("speed_m_s", math.nan), east_m=e.get("east_m", math.nan),
                     north_m=e.get("north_m", math.nan))
            self.write(ch, e["t_s"], msg.SerializeToString(), i)
            if log_ch is not None:
                lt = self.log_time(e["t_s"])
                text = f"{e['name']} at {e['t_s']:+.3f} s" + (f" ({e['source']})" if e.get("source") else "")
                if math.isfinite(e.get("altitude_m", math.nan)):
                    text += f", {e['altitude_m']:.1f} m"
                lg = Log(level=Log.INFO, message=text, name=e.get("label", "rocketfmu"), file="", line=0)
                lg.timestamp.seconds, lg.timestamp.nanos = divmod(lt, NS)
                self._w.add_message(channel_id=log_ch, log_time=lt, data=lg.SerializeToString(), publish_time=lt,
                                    sequence=i)


def _compressed_source(path: str | None) -> bytes | None:
    """The original file zstd-compressed, read in pieces (the original may be hundreds of MB)."""
    if not path or not Path(path).is_file():
        return None
    import io

    import zstandard

    out = io.BytesIO()
    with open(path, "rb") as fh:
        zstandard.ZstdCompressor(level=10).copy_stream(fh, out)
    return out.getvalue()


def write_flight_log(log: FlightLog, path: str | Path, extra_attachments: dict | None = None) -> Path:
    """A recorded (or predicted) flight to MCAP; the original file goes in compressed."""
    base = log.utc_liftoff_ns if log.utc_liftoff_ns is not None else FIXED_LIFTOFF_UTC_NS
    t = log.t
    with McapWriter(path, base) as w:
        md = dict(log.metadata)
        md.update({"kind": "prediction" if log.is_prediction else "recorded", "source_name": log.source_name,
                   "velocity_derived": log.velocity_derived, "liftoff_log_time_ns": base,
                   "time_base": "utc" if log.utc_liftoff_ns is not None else "fixed-epoch",
                   "acceleration_kind": log.acceleration_kind or ""})
        w.metadata("rocketfmu", md)
        ch = w.channel("/flight/state", "FlightState", {"units": "s, m AGL, m/s, m/s2, Pa, K, deg, deg, m MSL, -"})
        enc = BatchEncoder(SCHEMAS["FlightState"])
        nan = np.full(len(t), math.nan)
        cols = [np.asarray(t, dtype=float)] + [nan if c is None else np.asarray(c, dtype=float) for c in
                                               (log.altitude, log.vertical_velocity, log.acceleration, log.pressure,
                                                log.temperature, log.latitude, log.longitude, log.gps_altitude)]
        cols.append(np.full(len(t), 1.0 if log.velocity_derived else 0.0))
        for i0 in range(0, len(t), BATCH):
            part = [c[i0:i0 + BATCH] for c in cols]
            w.write_many(ch, part[0], enc.encode(part), i0)
        _write_gps(w, log)
        for g in log.raw_groups:
            _write_raw_group(w, g)
        w.events("/flight/events", [{"t_s": e.time_s, "name": e.name, "source": e.source,
                                     "label": log.source_name} for e in log.events], log_topic="/flight/log")
        data = _compressed_source(log.source_path)
        if data is not None:
            w.attach((log.source_name or "source") + ".zst", data, "application/zstd")
        for name, blob in (extra_attachments or {}).items():
            w.attach(name, blob)
    return Path(path)


def _write_gps(w: McapWriter, log: FlightLog) -> None:
    """foxglove.LocationFix for every new fix (consecutive identical rows are one fix)."""
    if log.latitude is None or log.longitude is None:
        return
    from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix

    lat, lon = np.asarray(log.latitude, float), np.asarray(log.longitude, float)
    alt = np.asarray(log.gps_altitude, float) if log.gps_altitude is not None else np.full(len(lat), math.nan)
    ok = np.isfinite(lat) & np.isfinite(lon) & (np.abs(lat) <= 90) & (np.abs(lon) <= 180) & ~((lat == 0) & (lon == 0))
    if not ok.any():
        return
    ch = w.proto_channel("/flight/gps", LocationFix)
    prev = None
    seq = 0
    for i in np.flatnonzero(ok):
        fix = (float(lat[i]), float(lon[i]), float(alt[i]))
        if fix == prev:
            continue
        prev = fix
        lt = w.log_time(float(log.t[i]))
        m = LocationFix(frame_id="gps", latitude=fix[0], longitude=fix[1], altitude=fix[2] if math.isfinite(fix[2])
                        else 0.0, position_covariance_type=LocationFix.UNKNOWN)
        m.timestamp.seconds, m.timestamp.nanos = divmod(lt, NS)
        w._w.add_message(channel_id=ch, log_time=lt, data=m.SerializeToString(), publish_time=lt, sequence=seq)
        seq += 1


def _write_raw_group(w: McapWriter, g: RawGroup) -> None:
    full, fds, fnames, fields = raw_schema(g)
    md = {"group": g.name}
    for f, c, u in zip(fnames, g.columns, g.units):
        md[f"column.{f}"] = c
        md[f"unit.{f}"] = u
    ch = w.channel(f"/flight/raw/{g.name}", full, md, schema_data=fds)
    enc = BatchEncoder(fields)
    n = len(g.columns) + 1
    seq = 0
    for cols in g.column_batches():
        cols = [c if is_text else np.asarray(c, dtype=float) for c, is_text in zip(cols, (False,) + g.text)]
        if len(cols) < n:  # a memory group's short rows: missing trailing cells
            m = len(cols[0])
            cols += [np.full(m, math.nan)] * (n - len(cols))
        w.write_many(ch, cols[0], enc.encode(cols), seq)
        seq += len(cols[0])


def write_simulation(result, path: str | Path, config: dict | None = None, attachments: dict | None = None,
                     site=None) -> Path:
    """A simulated run to MCAP: /sim/state every sample, /sim/events, the run's configuration.
    Log time puts its liftoff at the fixed instant, like a log without UTC.  With a launch site
    (environment.geodesy.Site), the predicted path also goes to /sim/gps as foxglove.LocationFix."""
    lift = result.event("liftoff")
    t_lift = lift.time_s if lift is not None else 0.0
    with McapWriter(path, FIXED_LIFTOFF_UTC_NS - int(round(t_lift * NS))) as w:
        md = {"kind": "simulation", "name": result.name, "frame": result.settings.frame,
              "method": result.settings.method, "dt_s": result.settings.dt_s, "rtol": result.settings.rtol,
              "atol": result.settings.atol, "summary": result.summary.as_dict(), "time_base": "fixed-epoch",
              **(config or {})}
        w.metadata("rocketfmu", md)
        ch = w.channel("/sim/state", "SimState", {"units": "s, m, m, m/s, m/s, m/s, rad, kg, N, 1, 1, Pa, m/s2, 1, 1, "
                                                           "m/s2, m, m/s, m, m, rad, rad, rad, 1"})
        enc = BatchEncoder(SCHEMAS["SimState"])
        cols = [np.asarray(c, dtype=float) for c in (
            result.t, result.x, result.altitude, result.vx, result.vy, result.speed, result.flight_angle, result.mass,
            result.thrust, result.cd, result.mach, result.dynamic_pressure, result.acceleration, result.stage,
            result.phase, result.specific_force, result.cross, result.vcross, result.east, result.north,
            result.angle_of_attack, result.pitch, result.yaw, result.airbrake_level)]
        for i0 in range(0, len(result.t), BATCH):
            part = [c[i0:i0 + BATCH] for c in cols]
            datas = enc.encode(part)
            if datas is None:  # a stage or phase number past 127: the protobuf class encodes it
                St = _CLASSES["SimState"]
                names = [f[0] for f in SCHEMAS["SimState"]]
                datas = [St(**{k: (int(v) if k in ("stage", "phase") else float(v)) for k, v in zip(names, row)})
                         .SerializeToString() for row in zip(*part)]
            w.write_many(ch, part[0], datas, i0)
        w.events("/sim/events", [{"t_s": e.time_s, "name": e.kind.value, "source": "simulation", "stage": e.stage,
                                  "altitude_m": e.altitude_m, "x_m": e.x_m, "speed_m_s": e.speed_m_s,
                                  "east_m": e.east_m, "north_m": e.north_m,
                                  "label": result.name} for e in result.events], log_topic="/sim/log")
        if site is not None:
            _write_predicted_fixes(w, result, site)
        for name, data in (attachments or {}).items():
            w.attach(name, data)
    return Path(path)


def _write_predicted_fixes(w, result, site) -> None:
    """The predicted path as foxglove.LocationFix on /sim/gps (every sample; WGS84 via pymap3d)."""
    from foxglove_schemas_protobuf.LocationFix_pb2 import LocationFix

    from ..environment.geodesy import to_geodetic

    lat, lon, alt = to_geodetic(site, np.asarray(result.east), np.asarray(result.north), np.asarray(result.altitude))
    ch = w.proto_channel("/sim/gps", LocationFix)
    for i, (t, a, b, c) in enumerate(zip(result.t.tolist(), np.atleast_1d(lat).tolist(), np.atleast_1d(lon).tolist(),
                                         np.atleast_1d(alt).tolist())):
        msg = LocationFix(frame_id="prediction", latitude=a, longitude=b, altitude=c,
                          position_covariance_type=LocationFix.UNKNOWN)
        msg.timestamp.seconds, msg.timestamp.nanos = divmod(w.log_time(t), NS)
        w.write(ch, t, msg.SerializeToString(), i)


def write_coupled(result, path: str | Path, config: dict | None = None) -> Path:
    """A coupled (FMU) flight to MCAP in the same /sim layout; fields the master did not read are NaN."""
    with McapWriter(path) as w:
        w.metadata("rocketfmu", {"kind": "cosim", "step_s": result.step_s, "parameters": result.params,
                                 "summary": result.summary.as_dict(), "time_base": "fixed-epoch", **(config or {})})
        ch = w.channel("/sim/state", "SimState")
        St = _CLASSES["SimState"]
        s = result.series
        nan = [math.nan] * len(result.t)
        x, alt, vx, vy = (np.asarray(s[k], dtype=float).tolist() for k in ("x", "altitude", "vx", "vy"))
        speed, mass = (np.asarray(s[k], dtype=float).tolist() for k in ("speed", "mass"))
        thrust = np.asarray(s["thrust"], dtype=float).tolist()
        cd = np.asarray(s["cd"], dtype=float).tolist()
        for i, t in enumerate(result.t.tolist()):
            msg = St(t_s=t, x_m=x[i], altitude_m=alt[i], vx_m_s=vx[i], vy_m_s=vy[i], speed_m_s=speed[i],
                     flight_angle_rad=math.atan2(vy[i], vx[i]) if speed[i] > 0 else nan[i], mass_kg=mass[i],
                     thrust_n=thrust[i], cd=cd[i], mach=nan[i], dynamic_pressure_pa=nan[i],
                     acceleration_m_s2=nan[i], specific_force_m_s2=nan[i])
            w.write(ch, t, msg.SerializeToString(), i)
        sm = result.summary
        ev = [("apogee", sm.apogee_time_s), ("drogue", sm.drogue_time_s), ("main", sm.main_time_s),
              ("landing", sm.landing_time_s)]
        w.events("/sim/events", [{"t_s": t, "name": n, "source": "cosim"} for n, t in ev if t is not None],
                 log_topic="/sim/log")
    return Path(path)


# ------------------------------------------------------------------------ reading

@dataclass(frozen=True)
class McapContents:
    """What read_mcap found: the flight log and/or the simulated series, metadata, attachments."""

    flight: FlightLog | None
    sim: dict | None  # {"series": {name: array}, "events": [dict], "metadata": dict}
    metadata: dict
    attachments: dict  # name -> bytes


def _open_reader(path: Path):
    from mcap.reader import make_reader

    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise DataFileError(path, f"cannot read: {exc.strerror}") from None
    try:
        return fh, make_reader(fh)
    except _read_errors() as exc:
        fh.close()
        raise DataFileError(path, f"not an MCAP file ({type(exc).__name__}: {exc or 'empty'})") from None


def _read_errors():
    from mcap.exceptions import McapError

    from mcap.exceptions import EndOfFile

    return (McapError, EndOfFile, struct.error, ValueError, EOFError, KeyError)


def read_mcap(path: str | Path) -> McapContents:
    """Read a file of our layout back into the objects it was written from."""
    from google.protobuf.message import DecodeError

    path = Path(path)
    fh, reader = _open_reader(path)
    raw_classes: dict[int, tuple] = {}
    with fh:
        try:
            meta = {}
            for m in reader.iter_metadata():
                if m.name == "rocketfmu":
                    meta = _decode_md(m.metadata)
            attachments = {a.name: a.data for a in reader.iter_attachments()}
            rows: dict[str, list] = {}
            raw: dict[str, dict] = {}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                short = schema.name.split(".")[-1] if schema.name.startswith(PACKAGE + ".") else None
                if channel.topic.startswith("/flight/raw/"):
                    if schema.id not in raw_classes:
                        raw_classes[schema.id] = _class_from(schema)
                    g = raw.setdefault(channel.topic, {"meta": channel.metadata, "rows": [], "cls": schema.id})
                    g["rows"].append(raw_classes[schema.id].FromString(message.data))
                    continue
                cls = _CLASSES.get(short) if short else None
                if cls is None:
                    continue
                rows.setdefault(channel.topic, []).append(cls.FromString(message.data))
        except (DecodeError, *_read_errors()) as exc:
            raise DataFileError(path, f"not a readable MCAP file of rocketfmu's ({type(exc).__name__}: {exc}); "
                                      "is it cut off?") from None
    flight = _flight_from(rows, raw, meta, attachments) if "/flight/state" in rows else None
    sim = None
    if "/sim/state" in rows:
        fields = [f for f, _, _ in SCHEMAS["SimState"]]
        st = rows["/sim/state"]
        series = {f: np.array([getattr(m, f) for m in st]) for f in fields}
        events = [{f: getattr(e, f) for f, _, _ in SCHEMAS["Event"]} for e in rows.get("/sim/events", [])]
        sim = {"series": series, "events": events, "metadata": meta}
    return McapContents(flight, sim, meta, attachments)


def _class_from(schema):
    fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
    pool = descriptor_pool.DescriptorPool()
    for f in fds.file:
        pool.Add(f)
    return message_factory.GetMessageClass(pool.FindMessageTypeByName(schema.name))


def _flight_from(rows, raw, meta, attachments) -> FlightLog:
    st = rows["/flight/state"]

    def col(f):
        a = np.array([getattr(m, f) for m in st], dtype=float)
        return None if np.all(np.isnan(a)) else a

    groups = []
    for topic, g in raw.items():
        md = g["meta"]
        fields = [k[len("column."):] for k in md if k.startswith("column.")]
        columns = [md[f"column.{f}"] for f in fields]
        units = [md.get(f"unit.{f}", "1") for f in fields]
        msgs = g["rows"]
        desc = msgs[0].DESCRIPTOR if msgs else None
        text = {f: desc.fields_by_name[f].type == _S for f in fields} if desc else {f: False for f in fields}
        t = [m.t_s for m in msgs]
        cols = {c: [getattr(m, f) for m in msgs] for f, c in zip(fields, columns)}
        grp = memory_group(md.get("group", topic.rsplit("/", 1)[-1]), t, cols, dict(zip(columns, units)),
                           {c for f, c in zip(fields, columns) if text[f]})
        groups.append(grp)
    events = tuple(LogEvent(e.t_s, e.name, e.source) for e in rows.get("/flight/events", []))
    md = {k: v for k, v in meta.items() if k not in ("kind", "source_name", "velocity_derived", "liftoff_log_time_ns",
                                                    "time_base", "acceleration_kind")}
    name = meta.get("source_name", "")
    utc = int(meta["liftoff_log_time_ns"]) if meta.get("time_base") == "utc" else None
    return FlightLog(t=np.array([m.t_s for m in st]), altitude=col("altitude_m"),
                     vertical_velocity=col("vertical_velocity_m_s"), velocity_derived=bool(meta.get("velocity_derived")),
                     acceleration=col("acceleration_m_s2"), pressure=col("pressure_pa"), temperature=col("temperature_k"),
                     latitude=col("latitude_deg"), longitude=col("longitude_deg"), gps_altitude=col("gps_altitude_m"),
                     events=events, raw_groups=tuple(groups), metadata=md, source_name=name,
                     is_prediction=meta.get("kind") == "prediction",
                     acceleration_kind=meta.get("acceleration_kind") or None, utc_liftoff_ns=utc)


def mcap_info(path: str | Path) -> dict:
    """Channels, message counts, duration, apogee and metadata of a file of ours."""
    path = Path(path)
    fh, reader = _open_reader(path)
    with fh:
        try:
            summary = reader.get_summary()
        except _read_errors() as exc:
            raise DataFileError(path, f"not a readable MCAP file ({type(exc).__name__}: {exc}); is it cut off?") \
                from None
        if summary is None:
            raise DataFileError(path, "not a finished MCAP file (no summary section: cut off, or not MCAP)")
        stats = summary.statistics
        counts = stats.channel_message_counts if stats else {}
        channels = [{"topic": c.topic, "schema": summary.schemas[c.schema_id].name if c.schema_id in summary.schemas
                     else "", "messages": counts.get(cid, 0)} for cid, c in sorted(summary.channels.items())]
        meta = {}
        try:
            for m in reader.iter_metadata():
                if m.name == "rocketfmu":
                    meta = _decode_md(m.metadata)
        except _read_errors() as exc:
            raise DataFileError(path, f"unreadable metadata ({exc})") from None
        attachments = [a.name for a in summary.attachment_indexes]
    contents = read_mcap(path)
    apogee = None
    if contents.flight is not None:
        apogee = contents.flight.apogee_m if contents.flight.shows_apogee else None
    elif contents.sim is not None:
        apogee = float(np.max(contents.sim["series"]["altitude_m"]))
    duration = 0.0
    if stats and stats.message_count:
        duration = (stats.message_end_time - stats.message_start_time) / NS
    return {"file": str(path), "messages": stats.message_count if stats else 0, "duration_s": duration,
            "channels": channels, "attachments": attachments, "metadata": meta, "apogee_m": apogee}
