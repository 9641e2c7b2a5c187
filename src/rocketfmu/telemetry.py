"""One MCAP layout for recorded flights and simulated runs (protobuf messages, zstd chunks).

Topics (one message type each):
- ``/flight/state`` (rocketfmu.FlightState), ``/flight/events`` (rocketfmu.Event),
  ``/flight/raw/<group>`` (rocketfmu.RawRow: every source column of one time base; the
  column names and units are in the channel's metadata),
- ``/sim/state`` (rocketfmu.SimState), ``/sim/events`` (rocketfmu.Event).

Log time is the time from liftoff (simulations: from ignition) in integer nanoseconds, plus
``log_time_offset_ns`` from the metadata when a log has samples before liftoff (MCAP times are
unsigned); every message carries its exact time ``t_s`` too.  The metadata record
``rocketfmu`` holds the run's configuration or the log's source metadata (JSON values), with
the log's date as ``epoch_offset_ns`` where known.  Attachments: the original log, the rocket
TOML and motor files.  Schemas are FileDescriptorSets built here in Python (no protoc), so
Foxglove and Rerun's MCAP importer decode the messages.  The writer streams: memory stays flat.
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory

from .core.errors import DataFileError
from .fileio import atomic_path
from .flightlog import Channel, FlightLog, LogEvent

PACKAGE = "rocketfmu"
NS = 1_000_000_000

_D, _I32, _B, _S = (descriptor_pb2.FieldDescriptorProto.TYPE_DOUBLE, descriptor_pb2.FieldDescriptorProto.TYPE_INT32,
                    descriptor_pb2.FieldDescriptorProto.TYPE_BOOL, descriptor_pb2.FieldDescriptorProto.TYPE_STRING)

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
                 ("phase", _I32, False), ("specific_force_m_s2", _D, False)],
    "Event": [("t_s", _D, False), ("name", _S, False), ("source", _S, False), ("stage", _I32, False),
              ("altitude_m", _D, False), ("x_m", _D, False), ("speed_m_s", _D, False)],
    "RawRow": [("t_s", _D, False), ("values", _D, True), ("texts", _S, True)],
}


def _file_descriptor(name: str) -> descriptor_pb2.FileDescriptorProto:
    fdp = descriptor_pb2.FileDescriptorProto(name=f"rocketfmu/{name}.proto", package=PACKAGE, syntax="proto3")
    msg = fdp.message_type.add(name=name)
    for i, (fname, ftype, repeated) in enumerate(SCHEMAS[name], start=1):
        label = (descriptor_pb2.FieldDescriptorProto.LABEL_REPEATED if repeated
                 else descriptor_pb2.FieldDescriptorProto.LABEL_OPTIONAL)
        msg.field.add(name=fname, number=i, type=ftype, label=label)
    return fdp


_POOL = descriptor_pool.DescriptorPool()
_CLASSES = {}
for _name in SCHEMAS:
    _POOL.Add(_file_descriptor(_name))
    _CLASSES[_name] = message_factory.GetMessageClass(_POOL.FindMessageTypeByName(f"{PACKAGE}.{_name}"))


def schema_bytes(name: str) -> bytes:
    """The FileDescriptorSet of one message type (what MCAP's protobuf profile stores)."""
    fds = descriptor_pb2.FileDescriptorSet()
    fds.file.append(_file_descriptor(name))
    return fds.SerializeToString()


def message_class(name: str):
    return _CLASSES[name]


def flat_encoder(name: str):
    """A fast encoder of a message made of doubles, small int32s and bools (all fields present,
    in field order): one struct.pack of the protobuf wire format instead of building a message.

    Wire format: each field is its tag varint (field number << 3 | wire type: one byte up to
    field 15, two bytes up to field 2047) then the value:
    8 little-endian bytes for a double (type 1), one varint byte for an int32 in 0..127 or a bool
    (type 0).  Decoders read explicitly written defaults the same as omitted ones.  Values outside
    0..127 for an int32 fall back to the protobuf class.
    """
    import struct

    fields = SCHEMAS[name]
    fmt = "<"
    ints = []
    tags = []
    for i, (_, ftype, repeated) in enumerate(fields, start=1):
        if repeated or ftype not in (_D, _I32, _B) or i > 2047:
            raise ValueError(f"{name} is not a flat message")
        tag = (i << 3) | (1 if ftype == _D else 0)
        tag_bytes = (tag,) if tag < 128 else ((tag & 0x7F) | 0x80, tag >> 7)
        fmt += "B" * len(tag_bytes) + ("d" if ftype == _D else "B")
        tags.append(tag_bytes)
        if ftype != _D:
            ints.append(i - 1)
    pack = struct.Struct(fmt).pack
    cls = _CLASSES[name]
    names = [f[0] for f in fields]

    def encode(*values):
        for k in ints:
            v = values[k]
            if not 0 <= v <= 127:
                return cls(**dict(zip(names, values))).SerializeToString()
        args = []
        for tag, v in zip(tags, values):
            args.extend(tag)
            args.append(v)
        return pack(*args)

    return encode


# ------------------------------------------------------------------------ writing

class McapWriter:
    """Streaming writer of our layout (context manager; writes atomically: a failed or
    interrupted write leaves no file)."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        self._ctx = atomic_path(self.path)
        tmp = self._ctx.__enter__()
        from mcap.writer import CompressionType, Writer

        self._fh = open(tmp, "wb")
        self._w = Writer(self._fh, compression=CompressionType.ZSTD, chunk_size=1 << 20)
        self._w.start(profile="protobuf", library="rocketfmu")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.offset_ns = 0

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

    def channel(self, topic: str, schema: str, metadata: dict | None = None) -> int:
        if topic not in self._channels:
            if schema not in self._schemas:
                self._schemas[schema] = self._w.register_schema(name=f"{PACKAGE}.{schema}", encoding="protobuf",
                                                                data=schema_bytes(schema))
            self._channels[topic] = self._w.register_channel(topic=topic, message_encoding="protobuf",
                                                             schema_id=self._schemas[schema],
                                                             metadata={k: str(v) for k, v in (metadata or {}).items()})
        return self._channels[topic]

    def log_time(self, t_s: float) -> int:
        return int(round(t_s * NS)) + self.offset_ns

    def write(self, channel_id: int, t_s: float, data: bytes, seq: int = 0) -> None:
        lt = self.log_time(t_s)
        self._w.add_message(channel_id=channel_id, log_time=lt, data=data, publish_time=lt, sequence=seq)

    def metadata(self, name: str, values: dict) -> None:
        # Every value JSON-encoded (strings too), so reading restores the types exactly.
        self._w.add_metadata(name, {k: json.dumps(v) for k, v in values.items()})

    def attach(self, name: str, data: bytes, media_type: str = "application/octet-stream") -> None:
        now = time.time_ns()
        self._w.add_attachment(create_time=now, log_time=now, name=name, media_type=media_type, data=data)

    def events(self, topic: str, events) -> None:
        ch = self.channel(topic, "Event")
        Ev = _CLASSES["Event"]
        for i, e in enumerate(events):
            msg = Ev(t_s=e["t_s"], name=e["name"], source=e.get("source", ""), stage=int(e.get("stage", 0)),
                     altitude_m=e.get("altitude_m", math.nan), x_m=e.get("x_m", math.nan),
                     speed_m_s=e.get("speed_m_s", math.nan))
            self.write(ch, e["t_s"], msg.SerializeToString(), i)


def write_flight_log(log: FlightLog, path: str | Path, extra_attachments: dict | None = None) -> Path:
    """A recorded (or predicted) flight to MCAP; the original file goes in as an attachment."""
    t = log.t
    t_min = min([float(t.min())] + [float(c.t.min()) for c in log.channels if len(c.t)] + [0.0])
    with McapWriter(path) as w:
        w.offset_ns = int(math.ceil(-t_min * NS)) if t_min < 0 else 0
        md = dict(log.metadata)
        md.update({"kind": "prediction" if log.is_prediction else "recorded", "source_name": log.source_name,
                   "log_time_offset_ns": w.offset_ns, "velocity_derived": log.velocity_derived,
                   "text_channels": list(log.text_channels)})
        w.metadata("rocketfmu", md)
        ch = w.channel("/flight/state", "FlightState", {"units": "s, m AGL, m/s, m/s2, Pa, K, deg, deg, m MSL"})
        encode = flat_encoder("FlightState")
        cols = [t, log.altitude, log.vertical_velocity, log.acceleration, log.pressure, log.temperature,
                log.latitude, log.longitude, log.gps_altitude]
        nan = np.full(len(t), math.nan)
        lists = [(nan if c is None else np.asarray(c, dtype=float)).tolist() for c in cols]
        lists.append([log.velocity_derived] * len(t))
        for i, row in enumerate(zip(*lists)):
            w.write(ch, row[0], encode(*row), i)
        # raw columns, grouped by time base
        groups: dict[bytes, list[Channel]] = {}
        for c in log.channels:
            groups.setdefault(np.asarray(c.t).tobytes(), []).append(c)
        Row = _CLASSES["RawRow"]
        unplaced = dict(log.text_channels)
        for gi, members in enumerate(groups.values()):
            # text columns go with the first time base of their length (their rows)
            texts = [k for k, v in unplaced.items() if len(v) == len(members[0].t)]
            for k in texts:
                del unplaced[k]
            chm = w.channel(f"/flight/raw/{gi}", "RawRow",
                            {"columns": json.dumps([c.name for c in members]),
                             "units": json.dumps([c.unit for c in members]), "texts": json.dumps(texts)})
            tt = members[0].t
            values = np.column_stack([np.asarray(c.values, dtype=float) for c in members])
            text_cols = [log.text_channels[k] for k in texts]
            for i in range(len(tt)):
                msg = Row(t_s=float(tt[i]), values=values[i].tolist(), texts=[c[i] for c in text_cols])
                w.write(chm, float(tt[i]), msg.SerializeToString(), i)
        if unplaced:  # text columns with no numeric column of their length: a time base of their own
            chm = w.channel(f"/flight/raw/{len(groups)}", "RawRow", {"columns": "[]", "units": "[]",
                                                                     "texts": json.dumps(list(unplaced))})
            cols = list(unplaced.values())
            for i in range(len(cols[0])):
                w.write(chm, 0.0, Row(t_s=math.nan, values=[], texts=[c[i] for c in cols]).SerializeToString(), i)
        w.events("/flight/events", [{"t_s": e.time_s, "name": e.name, "source": e.source} for e in log.events])
        if log.source_bytes:
            w.attach(log.source_name or "source", log.source_bytes, "text/plain")
        for name, data in (extra_attachments or {}).items():
            w.attach(name, data)
    return Path(path)


def write_simulation(result, path: str | Path, config: dict | None = None, attachments: dict | None = None) -> Path:
    """A simulated run to MCAP: /sim/state every sample, /sim/events, the run's configuration."""
    with McapWriter(path) as w:
        md = {"kind": "simulation", "name": result.name, "frame": result.settings.frame,
              "method": result.settings.method, "dt_s": result.settings.dt_s, "rtol": result.settings.rtol,
              "atol": result.settings.atol, "summary": result.summary.as_dict(), **(config or {})}
        w.metadata("rocketfmu", md)
        ch = w.channel("/sim/state", "SimState", {"units": "s, m, m, m/s, m/s, m/s, rad, kg, N, 1, 1, Pa, m/s2, 1, 1, "
                                                           "m/s2"})
        encode = flat_encoder("SimState")
        cols = [result.t, result.x, result.altitude, result.vx, result.vy, result.speed, result.flight_angle,
                result.mass, result.thrust, result.cd, result.mach, result.dynamic_pressure, result.acceleration]
        lists = [np.asarray(c, dtype=float).tolist() for c in cols]
        lists += [result.stage.tolist(), result.phase.tolist(), np.asarray(result.specific_force, float).tolist()]
        write = w.write
        for i, row in enumerate(zip(*lists)):
            write(ch, row[0], encode(*row), i)
        w.events("/sim/events", [{"t_s": e.time_s, "name": e.kind.value, "source": "simulation", "stage": e.stage,
                                  "altitude_m": e.altitude_m, "x_m": e.x_m, "speed_m_s": e.speed_m_s}
                                 for e in result.events])
        for name, data in (attachments or {}).items():
            w.attach(name, data)
    return Path(path)


# ------------------------------------------------------------------------ reading

@dataclass(frozen=True)
class McapContents:
    """What read_mcap found: the flight log and/or the simulated series, metadata, attachments."""

    flight: FlightLog | None
    sim: dict | None  # {"series": {name: array}, "events": [dict], "metadata": dict}
    metadata: dict
    attachments: dict  # name -> bytes


def _decode_md(values: dict) -> dict:
    out = {}
    for k, v in values.items():
        try:
            out[k] = json.loads(v)
        except (ValueError, TypeError):
            out[k] = v
    return out


def read_mcap(path: str | Path) -> McapContents:
    """Read a file of our layout back into the objects it was written from."""
    from mcap.exceptions import McapError
    from mcap.reader import make_reader

    path = Path(path)
    try:
        fh = open(path, "rb")
    except OSError as exc:
        raise DataFileError(path, f"cannot read: {exc.strerror}") from None
    with fh:
        try:
            reader = make_reader(fh)
            meta = {}
            for m in reader.iter_metadata():
                if m.name == "rocketfmu":
                    meta = _decode_md(m.metadata)
            attachments = {a.name: a.data for a in reader.iter_attachments()}
            rows: dict[str, list] = {}
            raw_meta = {}
            for schema, channel, message in reader.iter_messages(log_time_order=False):
                cls = _CLASSES.get(schema.name.split(".")[-1])
                if cls is None:
                    continue
                rows.setdefault(channel.topic, []).append(cls.FromString(message.data))
                if channel.topic.startswith("/flight/raw/"):
                    raw_meta[channel.topic] = channel.metadata
        except McapError as exc:
            raise DataFileError(path, f"not a readable MCAP file: {exc}") from None
    flight = _flight_from(rows, raw_meta, meta, attachments) if "/flight/state" in rows else None
    sim = None
    if "/sim/state" in rows:
        fields = [f for f, _, _ in SCHEMAS["SimState"]]
        st = rows["/sim/state"]
        series = {f: np.array([getattr(m, f) for m in st]) for f in fields}
        events = [{f: getattr(e, f) for f, _, _ in SCHEMAS["Event"]} for e in rows.get("/sim/events", [])]
        sim = {"series": series, "events": events, "metadata": meta}
    return McapContents(flight, sim, meta, attachments)


def _flight_from(rows, raw_meta, meta, attachments) -> FlightLog:
    st = rows["/flight/state"]

    def col(f):
        a = np.array([getattr(m, f) for m in st], dtype=float)
        return None if np.all(np.isnan(a)) else a

    channels = []
    texts = {}
    for topic in sorted(raw_meta, key=lambda s: int(s.rsplit("/", 1)[1])):
        md = raw_meta[topic]
        names, units = json.loads(md["columns"]), json.loads(md["units"])
        text_names = json.loads(md.get("texts", "[]"))
        rr = rows[topic]
        tt = np.array([m.t_s for m in rr])
        vals = np.array([list(m.values) for m in rr], dtype=float).reshape(len(rr), len(names))
        channels += [Channel(n, u, tt, vals[:, k]) for k, (n, u) in enumerate(zip(names, units))]
        for k, n in enumerate(text_names):
            texts[n] = tuple(m.texts[k] for m in rr)
    events = tuple(LogEvent(e.t_s, e.name, e.source) for e in rows.get("/flight/events", []))
    md = {k: v for k, v in meta.items() if k not in ("kind", "source_name", "log_time_offset_ns", "velocity_derived",
                                                    "text_channels")}
    name = meta.get("source_name", "")
    return FlightLog(t=np.array([m.t_s for m in st]), altitude=col("altitude_m"),
                     vertical_velocity=col("vertical_velocity_m_s"), velocity_derived=bool(meta.get("velocity_derived")),
                     acceleration=col("acceleration_m_s2"), pressure=col("pressure_pa"), temperature=col("temperature_k"),
                     latitude=col("latitude_deg"), longitude=col("longitude_deg"), gps_altitude=col("gps_altitude_m"),
                     events=events, channels=tuple(channels), text_channels=texts, metadata=md, source_name=name,
                     source_bytes=attachments.get(name, b""), is_prediction=meta.get("kind") == "prediction")


def mcap_info(path: str | Path) -> dict:
    """Channels, message counts, duration, apogee and metadata of a file of ours."""
    from mcap.reader import make_reader

    with open(path, "rb") as fh:
        reader = make_reader(fh)
        summary = reader.get_summary()
        if summary is None:
            raise DataFileError(path, "no summary section (not written by a finished writer)")
        stats = summary.statistics
        counts = stats.channel_message_counts if stats else {}
        channels = [{"topic": c.topic, "schema": summary.schemas[c.schema_id].name if c.schema_id in summary.schemas
                     else "", "messages": counts.get(cid, 0)} for cid, c in sorted(summary.channels.items())]
        meta = {}
        for m in reader.iter_metadata():
            if m.name == "rocketfmu":
                meta = _decode_md(m.metadata)
        attachments = [a.name for a in summary.attachment_indexes]
    contents = read_mcap(path)
    apogee = None
    if contents.flight is not None:
        apogee = contents.flight.apogee_m
    elif contents.sim is not None:
        apogee = float(np.max(contents.sim["series"]["altitude_m"]))
    duration = (stats.message_end_time - stats.message_start_time) / NS if stats and stats.message_count else 0.0
    return {"channels": channels, "messages": stats.message_count if stats else 0, "duration_s": duration,
            "apogee_m": apogee, "metadata": meta, "attachments": attachments}


def write_coupled(result, path: str | Path, config: dict | None = None) -> Path:
    """A coupled (FMU) flight to MCAP in the same /sim layout; fields the master did not read are NaN."""
    with McapWriter(path) as w:
        w.metadata("rocketfmu", {"kind": "cosim", "step_s": result.step_s, "parameters": result.params,
                                 "summary": result.summary.as_dict(), **(config or {})})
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
        w.events("/sim/events", [{"t_s": t, "name": n, "source": "cosim"} for n, t in ev if t is not None])
    return Path(path)
