"""MCAP files of the merge graph: reading with a clear error on a truncated or corrupt file, decoding, and writing
(the shared code of the recorder node and the replay, scripts/recording_metrics.py, scripts/repair_mcap.py). The
schema text and the message classes come from merge_world.msg_types.

This module imports neither rclpy nor a message package at import time: repair_mcap.py needs only mcap.
"""
from __future__ import annotations

import datetime as _dt
from dataclasses import dataclass, field
from pathlib import Path
from typing import Iterable, Iterator

from merge_world.msg_types import (MESSAGE_ENCODING, SCHEMA_ENCODING, UnknownType,  # noqa: F401 - re-exported
                                    import_message_type, message_definition)


class RecordingError(RuntimeError):
    """A recording that cannot be read completely; the message says how much was readable."""

    def __init__(self, message: str, scan: "Recording | None" = None):
        super().__init__(message)
        self.scan = scan


# ---------------------------------------------------------------------------------------------------- reading
@dataclass
class RecordedMessage:
    topic: str
    schema_name: str      # pkg/msg/Name
    log_time: int         # ns (the DDS receive time at the recorder, wall clock)
    publish_time: int     # ns (the writer's source timestamp, wall clock)
    data: bytes           # raw CDR
    sequence: int = 0


@dataclass
class Recording:
    path: Path
    messages: list[RecordedMessage] = field(default_factory=list)   # in log-time order
    schemas: dict = field(default_factory=dict)      # id -> mcap Schema record
    channels: dict = field(default_factory=dict)     # id -> mcap Channel record
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    chunks: int = 0
    complete: bool = False    # the footer was reached: every record read and checked
    error: str = ""           # why reading stopped early
    error_offset: int = 0     # byte offset of the first unreadable record
    size: int = 0

    def topics(self) -> dict[str, str]:
        """topic -> schema name, of every channel that was read."""
        return {c.topic: (self.schemas[c.schema_id].name if c.schema_id in self.schemas else "")
                for c in self.channels.values()}

    def on(self, topic: str) -> list[RecordedMessage]:
        return [m for m in self.messages if m.topic == topic]

    def counts(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for m in self.messages:
            out[m.topic] = out.get(m.topic, 0) + 1
        return out

    def readable_summary(self) -> str:
        if not self.messages:
            return f"{self.chunks} complete chunk(s), 0 messages"
        t0, t1 = self.messages[0].log_time, max(m.log_time for m in self.messages)
        return (f"{len(self.messages)} messages in {self.chunks} complete chunk(s), log time "
                f"{format_ns(t0)} .. {format_ns(t1)} ({(t1 - t0) * 1e-9:.1f} s)")


def format_ns(t: int) -> str:
    return _dt.datetime.fromtimestamp(t * 1e-9, tz=_dt.timezone.utc).strftime("%Y-%m-%dT%H:%M:%S.%f")[:-3] + "Z"


def scan(path: str | Path, keep_messages: bool = True) -> Recording:
    """Read every record in file order with the streaming reader (CRCs checked), stopping at the first record that
    is missing, truncated or corrupt. Never raises for a bad file: see ``complete``, ``error`` and ``error_offset``.
    Records of a chunk count only once the whole chunk has been read and its CRC checked."""
    from mcap.records import Channel, Chunk, Footer, Message, Metadata, Schema
    from mcap.stream_reader import StreamReader, breakup_chunk
    path = Path(path)
    rec = Recording(path=path, size=path.stat().st_size)
    with open(path, "rb") as f:
        reader = StreamReader(f, emit_chunks=True, validate_crcs=True, record_size_limit=1 << 30)

        def take(r) -> None:
            if isinstance(r, Schema):
                rec.schemas[r.id] = r
            elif isinstance(r, Channel):
                rec.channels[r.id] = r
            elif isinstance(r, Message):
                if keep_messages:
                    ch = rec.channels.get(r.channel_id)
                    if ch is None:
                        return  # a message of an unknown channel cannot be used
                    sc = rec.schemas.get(ch.schema_id)
                    rec.messages.append(RecordedMessage(ch.topic, sc.name if sc else "", r.log_time,
                                                        r.publish_time, r.data, r.sequence))
                else:
                    rec.messages.append(RecordedMessage("", "", r.log_time, r.publish_time, b"", r.sequence))
            elif isinstance(r, Metadata):
                rec.metadata[r.name] = dict(r.metadata)
        try:
            records = reader.records
            while True:
                try:
                    r = next(records)
                except StopIteration:
                    break
                if isinstance(r, Chunk):
                    inner = breakup_chunk(r, validate_crc=True)  # raises on a corrupt chunk: nothing of it counts
                    rec.chunks += 1
                    for x in inner:
                        take(x)
                else:
                    take(r)
                if isinstance(r, Footer):
                    rec.complete = True
                rec.error_offset = f.tell()
        except Exception as exc:  # noqa: BLE001 - any failure ends the readable part
            name = type(exc).__name__
            rec.error = f"{name}: {exc}" if str(exc) else name
            if name == "EndOfFile":
                rec.error = ("the file ends after the last complete record, without a summary or footer (the "
                             "recorder was killed, or is still writing)" if rec.error_offset >= rec.size else
                             "the file ends inside a record (truncated)")
    rec.messages.sort(key=lambda m: m.log_time)
    if not rec.complete and not rec.error:
        rec.error = "no footer (the recorder did not close the file)"
    return rec


def load_recording(path: str | Path) -> Recording:
    """The whole recording; RecordingError (with how much was readable and the repair command) unless complete."""
    path = Path(path)
    if not path.is_file():
        raise RecordingError(f"{path}: no such file")
    rec = scan(path)
    if not rec.complete:
        raise RecordingError(
            f"{path}: the recording is truncated or corrupt ({rec.error}; first unreadable byte {rec.error_offset} "
            f"of {rec.size}). Readable: {rec.readable_summary()}.\n"
            f"Recover the readable part with:  python scripts/repair_mcap.py {path} "
            f"{path.with_name(path.stem + '.repaired.mcap')}", rec)
    return rec


# ---------------------------------------------------------------------------------------------------- decoding
class Decoders:
    """Deserialise recorded messages with the generated rclpy class of their type, when it is importable and its
    definition is the one recorded (the schema text): a message recorded with another definition of the type would
    be misread by the installed class, so it is refused, never decoded or republished. ``skipped`` collects the
    schema names that could not be used, with the reason."""

    def __init__(self, rec: Recording):
        self.rec = rec
        self.skipped: dict[str, str] = {}
        self._fn: dict[str, object] = {}
        self._recorded = {s.name: bytes(s.data) for s in rec.schemas.values()}

    def typed(self, schema_name: str):
        """The rclpy message class of a schema name, or None (and listed in ``skipped``)."""
        try:
            cls = import_message_type(schema_name)
            recorded = self._recorded.get(schema_name)
            if recorded is not None and recorded.decode(errors="replace").strip() != \
                    message_definition(schema_name).strip():
                raise UnknownType(f"{schema_name}: recorded with another definition than the installed one")
            return cls
        except (UnknownType, LookupError, OSError) as exc:
            self.skipped.setdefault(schema_name, str(exc))
            return None

    def decode(self, m: RecordedMessage):
        cls = self.typed(m.schema_name)
        if cls is None:
            return None
        from rclpy.serialization import deserialize_message
        return deserialize_message(m.data, cls)


def message_fields(msg) -> dict:
    """A generated rclpy message as nested plain Python values (arrays as lists)."""
    out = {}
    for name in msg.get_fields_and_field_types():
        v = getattr(msg, name)
        if hasattr(v, "get_fields_and_field_types"):
            v = message_fields(v)
        elif isinstance(v, (list, tuple)) or type(v).__name__ in ("ndarray", "array"):
            v = [message_fields(x) if hasattr(x, "get_fields_and_field_types") else x for x in list(v)]
        out[name] = v
    return out


def iter_decoded(rec: Recording, topics: Iterable[str], decoders: Decoders | None = None) -> Iterator[tuple]:
    decoders = decoders or Decoders(rec)
    wanted = set(topics)
    for m in rec.messages:
        if m.topic in wanted:
            msg = decoders.decode(m)
            if msg is not None:
                yield m, msg


# ---------------------------------------------------------------------------------------------------- writing
def use_zstd_level(level: int) -> None:
    """Make every mcap Writer of this process compress its zstd chunks at ``level``, with one reused compressor.

    mcap's Writer (1.x) has no level parameter: it calls ``zstandard.compress(chunk)`` through its module's name
    ``zstandard`` (zstd's default level 3, a new compressor for every chunk). Not thread-safe: one writing thread."""
    import types

    import mcap.writer
    import zstandard
    if not hasattr(mcap.writer, "zstandard"):
        raise RuntimeError("mcap.writer no longer compresses through its 'zstandard' name; use_zstd_level needs "
                           "updating for this mcap version")
    mcap.writer.zstandard = types.SimpleNamespace(compress=zstandard.ZstdCompressor(level=level).compress)


def write_recording(rec: Recording, dst: str | Path, extra: Iterable[RecordedMessage] = (), library: str = "",
                    metadata: dict[str, dict[str, str]] | None = None) -> int:
    """Write ``rec`` (schemas, channels, messages, metadata) and the ``extra`` messages, merged in log-time order, to
    a new indexed MCAP file with zstd chunks. A new topic among ``extra`` gets a channel and its schema (ros2msg text
    from the ament prefixes). Returns the number of messages written."""
    from mcap.writer import CompressionType, Writer
    extra = sorted(extra, key=lambda m: m.log_time)
    with open(dst, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="ros2", library=library or "merge_recorder")
        schema_ids = {sid: w.register_schema(s.name, s.encoding, s.data) for sid, s in sorted(rec.schemas.items())}
        by_topic = {c.topic: w.register_channel(c.topic, c.message_encoding, schema_ids.get(c.schema_id, 0),
                                                dict(c.metadata)) for _, c in sorted(rec.channels.items())}
        for m in extra:
            if m.topic not in by_topic:
                sid = w.register_schema(m.schema_name, SCHEMA_ENCODING, message_definition(m.schema_name).encode())
                by_topic[m.topic] = w.register_channel(m.topic, MESSAGE_ENCODING, sid)
        n, i = 0, 0
        for m in rec.messages:
            while i < len(extra) and extra[i].log_time <= m.log_time:
                w.add_message(by_topic[extra[i].topic], log_time=extra[i].log_time, data=extra[i].data,
                              publish_time=extra[i].publish_time, sequence=extra[i].sequence)
                i, n = i + 1, n + 1
            w.add_message(by_topic[m.topic], log_time=m.log_time, data=m.data, publish_time=m.publish_time,
                          sequence=m.sequence)
            n += 1
        for m in extra[i:]:
            w.add_message(by_topic[m.topic], log_time=m.log_time, data=m.data, publish_time=m.publish_time,
                          sequence=m.sequence)
            n += 1
        for name, data in {**rec.metadata, **(metadata or {})}.items():
            w.add_metadata(name, data)
        w.finish()
    return n
