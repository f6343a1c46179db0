"""MCAP files: written atomically, JSON-encoded, with Foxglove's well-known schemas.

Every message is JSON (message encoding ``json``, schema encoding ``jsonschema``), which the
``mcap`` Python reader decodes with ``json.loads`` (:class:`JsonDecoderFactory`) and Foxglove
opens natively. Poses use Foxglove's ``foxglove.PoseInFrame`` and transforms
``foxglove.FrameTransforms``, so the 3D panel shows them; hubowalk's own tables (steps, joints,
F/T, events) use schemas named ``hubowalk.*``. A message's log time is the trajectory or
simulation time in nanoseconds.

:class:`LogWriter` writes to a hidden temporary file beside the target and renames it into
place only when the file is complete: a failed run never leaves a half-written file under the
requested name and never destroys an existing one. :meth:`LogWriter.close` with
``keep=True`` (the default) finishes and publishes what was written so far, which is what a
simulation interrupted by a fall or Ctrl-C wants.
"""

from __future__ import annotations

import json
import math
import os
import struct
import tempfile
import zlib
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Schema

from . import __version__
from .errors import LogError

_TIME = {"type": "object", "title": "time",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}
_VEC3 = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
_QUAT = {"type": "object", "properties": {k: {"type": "number"} for k in "xyzw"}}
_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}

#: Foxglove's well-known schemas (JSON Schema form, as foxglove/schemas publishes them).
SCHEMAS: dict[str, dict[str, Any]] = {
    "foxglove.PoseInFrame": {
        "title": "foxglove.PoseInFrame",
        "description": "A timestamped pose for an object or reference frame in 3D space",
        "type": "object",
        "properties": {"timestamp": _TIME, "frame_id": {"type": "string"}, "pose": _POSE}},
    "foxglove.FrameTransforms": {
        "title": "foxglove.FrameTransforms",
        "description": "An array of FrameTransform messages",
        "type": "object",
        "properties": {"transforms": {"type": "array", "items": {
            "type": "object", "title": "foxglove.FrameTransform",
            "properties": {"timestamp": _TIME, "parent_frame_id": {"type": "string"},
                           "child_frame_id": {"type": "string"},
                           "translation": _VEC3, "rotation": _QUAT}}}}},
}


def publish(tmp: str, path: str) -> None:
    """Give a finished temporary file the ordinary permissions (umask) and move it into
    place atomically."""
    umask = os.umask(0)
    os.umask(umask)
    os.chmod(tmp, 0o666 & ~umask)
    os.replace(tmp, path)


def hubowalk_schema(name: str, properties: dict[str, Any], description: str) -> dict[str, Any]:
    """A JSON schema for one of hubowalk's own message types."""
    return {"title": name, "description": description, "type": "object",
            "properties": properties}


def stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def seconds_to_ns(t: float) -> int:
    return int(round(t * 1e9))


def yaw_quaternion(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z, w) of the quaternion of a rotation by ``yaw`` about Z."""
    return np.sin(0.5 * yaw), np.cos(0.5 * yaw)


def _num(x: float) -> str:
    """A float as JSON text (repr round-trips exactly); NaN becomes null."""
    return repr(float(x)) if math.isfinite(x) else "null"


_MAGIC = b"\x89MCAP0\r\n"
_CHUNK_BYTES = 1 << 20


def _str(text: str) -> bytes:
    b = text.encode()
    return struct.pack("<I", len(b)) + b


def _map(pairs: dict[str, str]) -> bytes:
    body = b"".join(_str(k) + _str(v) for k, v in pairs.items())
    return struct.pack("<I", len(body)) + body


def _record(op: int, body: bytes) -> bytes:
    return struct.pack("<BQ", op, len(body)) + body


class McapFile:
    """A minimal MCAP writer (spec: mcap.dev/spec): chunked, zstd-compressed, indexed, with a
    summary (schemas, channels, statistics, chunk, metadata and attachment indexes) so that
    readers seek by topic and time. Written for throughput: a message costs one
    ``struct.pack``; the ``mcap`` package's writer, in pure Python, costs ~20 us a message.
    """

    def __init__(self, fh, profile: str = "", library: str = "") -> None:
        import zstandard

        self._fh = fh
        self._zstd = zstandard.ZstdCompressor(level=3)
        self._pos = 0
        self._emit(_MAGIC + _record(0x01, _str(profile) + _str(library)))
        self._schemas: list[bytes] = []
        self._channels: list[bytes] = []
        self._chunk: list[bytes] = []
        self._chunk_size = 0
        self._chunk_index: dict[int, list[tuple[int, int]]] = {}
        self._chunk_t = [2**64 - 1, 0]
        self._chunk_records: list[bytes] = []
        self._meta_index: list[bytes] = []
        self._attach_index: list[bytes] = []
        self._counts: dict[int, int] = {}
        self._t = [2**64 - 1, 0]
        self._n = 0

    def _emit(self, data: bytes) -> None:
        self._fh.write(data)
        self._pos += len(data)

    def schema(self, name: str, encoding: str, data: bytes) -> int:
        sid = len(self._schemas) + 1
        rec = _record(0x03, struct.pack("<H", sid) + _str(name) + _str(encoding)
                      + struct.pack("<I", len(data)) + data)
        self._schemas.append(rec)
        self._emit(rec)
        return sid

    def channel(self, topic: str, encoding: str, schema_id: int) -> int:
        cid = len(self._channels) + 1
        rec = _record(0x04, struct.pack("<HH", cid, schema_id) + _str(topic) + _str(encoding)
                      + _map({}))
        self._channels.append(rec)
        self._counts[cid] = 0
        self._emit(rec)
        return cid

    def message(self, channel: int, t_ns: int, data: bytes) -> None:
        rec = struct.pack("<BQHIQQ", 0x05, 22 + len(data), channel, 0, t_ns, t_ns) + data
        self._chunk_index.setdefault(channel, []).append((t_ns, self._chunk_size))
        self._chunk.append(rec)
        self._chunk_size += len(rec)
        self._counts[channel] += 1
        self._n += 1
        if t_ns < self._chunk_t[0]:
            self._chunk_t[0] = t_ns
        if t_ns > self._chunk_t[1]:
            self._chunk_t[1] = t_ns
        if self._chunk_size >= _CHUNK_BYTES:
            self.flush()

    def messages(self, channel: int, times: np.ndarray, payloads: list[bytes]) -> None:
        """Many messages of one channel: times (N,) int64 ns, payloads (N,)."""
        pack = struct.Struct("<BQHIQQ").pack
        index = self._chunk_index.setdefault(channel, [])
        for t_ns, data in zip(times.tolist(), payloads):
            rec = pack(0x05, 22 + len(data), channel, 0, t_ns, t_ns) + data
            index.append((t_ns, self._chunk_size))
            self._chunk.append(rec)
            self._chunk_size += len(rec)
            if self._chunk_size >= _CHUNK_BYTES:
                self._chunk_t[0] = min(self._chunk_t[0], index[0][0])
                self._chunk_t[1] = max(self._chunk_t[1], t_ns)
                self.flush()
                index = self._chunk_index.setdefault(channel, [])
        if len(times):
            self._counts[channel] += len(times)
            self._n += len(times)
            if index:
                self._chunk_t[0] = min(self._chunk_t[0], min(t for t, _ in index))
                self._chunk_t[1] = max(self._chunk_t[1], max(t for t, _ in index))

    def flush(self) -> None:
        """Close the current chunk: compress it, write it and its message indexes."""
        if not self._chunk:
            return
        raw = b"".join(self._chunk)
        data = self._zstd.compress(raw)
        t0, t1 = self._chunk_t
        body = (struct.pack("<QQQI", t0, t1, len(raw), zlib.crc32(raw)) + _str("zstd")
                + struct.pack("<Q", len(data)) + data)
        start = self._pos
        self._emit(_record(0x06, body))
        chunk_len = self._pos - start
        offsets = {}
        index_start = self._pos
        for cid, entries in sorted(self._chunk_index.items()):
            offsets[cid] = self._pos
            arr = np.array(entries, dtype="<u8")
            self._emit(_record(0x07, struct.pack("<HI", cid, arr.nbytes) + arr.tobytes()))
        index_len = self._pos - index_start
        off = b"".join(struct.pack("<HQ", c, o) for c, o in offsets.items())
        self._chunk_records.append(_record(0x08, struct.pack("<QQQQ", t0, t1, start, chunk_len)
                                           + struct.pack("<I", len(off)) + off
                                           + struct.pack("<Q", index_len) + _str("zstd")
                                           + struct.pack("<QQ", len(data), len(raw))))
        self._t[0] = min(self._t[0], t0)
        self._t[1] = max(self._t[1], t1)
        self._chunk, self._chunk_size, self._chunk_index = [], 0, {}
        self._chunk_t = [2**64 - 1, 0]

    def metadata(self, name: str, values: dict[str, str]) -> None:
        start = self._pos
        self._emit(_record(0x0C, _str(name) + _map(values)))
        self._meta_index.append(_record(0x0D, struct.pack("<QQ", start, self._pos - start)
                                        + _str(name)))

    def attachment(self, name: str, media_type: str, data: bytes, t_ns: int = 0) -> None:
        body = struct.pack("<QQ", t_ns, t_ns) + _str(name) + _str(media_type) \
            + struct.pack("<Q", len(data)) + data
        body += struct.pack("<I", zlib.crc32(body))
        start = self._pos
        self._emit(_record(0x09, body))
        self._attach_index.append(_record(0x0A, struct.pack("<QQQQQ", start, self._pos - start,
                                                            t_ns, t_ns, len(data))
                                          + _str(name) + _str(media_type)))

    def finish(self) -> None:
        self.flush()
        self._emit(_record(0x0F, struct.pack("<I", 0)))
        summary_start = self._pos
        groups = []
        t0, t1 = (self._t if self._n else (0, 0))
        counts = b"".join(struct.pack("<HQ", c, n) for c, n in self._counts.items())
        stats = _record(0x0B, struct.pack("<QHIIII", self._n, len(self._schemas),
                                          len(self._channels), len(self._attach_index),
                                          len(self._meta_index), len(self._chunk_records))
                        + struct.pack("<QQ", t0, t1) + struct.pack("<I", len(counts)) + counts)
        for op, records in ((0x03, self._schemas), (0x04, self._channels), (0x0B, [stats]),
                            (0x08, self._chunk_records), (0x0A, self._attach_index),
                            (0x0D, self._meta_index)):
            if records:
                start = self._pos
                for r in records:
                    self._emit(r)
                groups.append((op, start, self._pos - start))
        offset_start = self._pos
        for op, start, length in groups:
            self._emit(_record(0x0E, struct.pack("<BQQ", op, start, length)))
        self._emit(_record(0x02, struct.pack("<QQI", summary_start, offset_start, 0)) + _MAGIC)


class LogWriter:
    """An MCAP file being written; published under ``path`` only when closed with keep.

    Use as a context manager: leaving the block normally keeps the file, leaving it by an
    exception discards it (unless :meth:`close` was already called).
    """

    def __init__(self, path: str | os.PathLike, profile: str = "") -> None:
        self.path = os.fspath(path)
        directory = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(directory):
            raise LogError(f"{self.path}: the directory {directory} does not exist")
        if os.path.isdir(self.path):
            raise LogError(f"{self.path}: is a directory")
        try:
            fd, self._tmp = tempfile.mkstemp(
                prefix=f".{os.path.basename(self.path)}.", suffix=".partial", dir=directory)
        except OSError as exc:
            raise LogError(f"{self.path}: cannot write here: {exc.strerror}") from None
        self._fh = os.fdopen(fd, "wb", buffering=1 << 20)
        self._writer = McapFile(self._fh, profile=profile, library=f"hubowalk {__version__}")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._closed = False
        self.count = 0

    def channel(self, topic: str, schema_name: str, schema: dict[str, Any] | None = None) -> int:
        """Register (once) and return the channel id of ``topic``."""
        if topic in self._channels:
            return self._channels[topic]
        if schema_name not in self._schemas:
            body = schema if schema is not None else SCHEMAS[schema_name]
            self._schemas[schema_name] = self._writer.schema(
                schema_name, "jsonschema", json.dumps(body).encode())
        cid = self._writer.channel(topic, "json", self._schemas[schema_name])
        self._channels[topic] = cid
        return cid

    def write(self, channel: int, t_ns: int, data: bytes | str) -> None:
        if isinstance(data, str):
            data = data.encode()
        self._writer.message(channel, t_ns, data)
        self.count += 1

    def write_many(self, channel: int, t_ns: np.ndarray, texts: list[str]) -> None:
        """Messages of one channel at times ``t_ns`` (N,) int64, payloads as JSON texts."""
        self._writer.messages(channel, np.asarray(t_ns, dtype=np.int64),
                              [x.encode() for x in texts])
        self.count += len(texts)

    def write_json(self, channel: int, t_ns: int, message: dict[str, Any]) -> None:
        self.write(channel, t_ns, json.dumps(message, separators=(",", ":")))

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.metadata(name, {k: str(v) for k, v in values.items()})

    def attachment(self, name: str, media_type: str, data: bytes, t_ns: int = 0) -> None:
        self._writer.attachment(name, media_type, data, t_ns)

    def close(self, keep: bool = True) -> None:
        """Finish the file and rename it into place (``keep``), or throw it away."""
        if self._closed:
            return
        self._closed = True
        try:
            if keep:
                self._writer.finish()
            self._fh.close()
            if keep:
                publish(self._tmp, self.path)
        finally:
            if os.path.exists(self._tmp):
                os.unlink(self._tmp)

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)


# ---------------------------------------------------------------------- batch writers

def number_format(digits: int | None) -> str:
    """``%r`` (round-trips exactly) or ``%.{digits}g`` (shorter, and 3x faster to write)."""
    return "%r" if digits is None else f"%.{digits}g"


def write_poses(log: LogWriter, topic: str, t: np.ndarray, xyz: np.ndarray, yaw: np.ndarray,
                frame_id: str = "world", digits: int | None = None) -> None:
    """``foxglove.PoseInFrame`` messages: positions (N, 3), yaw (N,) about Z."""
    cid = log.channel(topic, "foxglove.PoseInFrame")
    qz, qw = yaw_quaternion(yaw)
    f = number_format(digits)
    fmt = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"' + frame_id + '",'
           f'"pose":{{"position":{{"x":{f},"y":{f},"z":{f}}},'
           f'"orientation":{{"x":0.0,"y":0.0,"z":{f},"w":{f}}}}}}}')
    ns = np.round(t * 1e9).astype(np.int64)
    rows = np.column_stack([ns // 1_000_000_000, ns % 1_000_000_000]).tolist()
    arr = np.column_stack([xyz, qz, qw])
    vals = arr.tolist()
    if np.isfinite(arr).all():
        log.write_many(cid, ns, [fmt % (a[0], a[1], *v) for a, v in zip(rows, vals)])
    else:   # JSON has no NaN: such a number is written null
        f = number_format(digits)
        loose = fmt.replace(f, "%s")
        num = _num if digits is None else (lambda x: f"{x:.{digits}g}" if math.isfinite(x)
                                           else "null")
        log.write_many(cid, ns, [loose % (a[0], a[1], *(num(x) for x in v))
                                 for a, v in zip(rows, vals)])


def write_rows(log: LogWriter, topic: str, schema_name: str, t: np.ndarray,
               columns: dict[str, np.ndarray], description: str,
               digits: int | None = None) -> None:
    """Flat messages ``{"timestamp": .., name: value, ...}`` (one column per field)."""
    schema = hubowalk_schema(schema_name, {"timestamp": _TIME, **{
        name: {"type": "number"} for name in columns}}, description)
    cid = log.channel(topic, schema_name, schema)
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) \
        if names else np.zeros((len(t), 0))
    ns = np.round(t * 1e9).astype(np.int64)
    head = '{"timestamp":{"sec":%d,"nsec":%d}'
    finite = np.isfinite(data).all()
    parts = "".join(f',"{n}":' + (number_format(digits) if finite else "%s")
                    for n in names) + "}"
    fmt = head + parts
    stamps = np.column_stack([ns // 1_000_000_000, ns % 1_000_000_000]).tolist()
    if finite:
        texts = [fmt % (*a, *v) for a, v in zip(stamps, data.tolist())]
    else:
        num = _num if digits is None else (lambda x: f"{x:.{digits}g}" if math.isfinite(x)
                                           else "null")
        texts = [fmt % (*a, *(num(x) for x in v)) for a, v in zip(stamps, data.tolist())]
    log.write_many(cid, ns, texts)


# ---------------------------------------------------------------------- reading

class JsonDecoderFactory(DecoderFactory):
    """Decodes JSON-encoded messages for :meth:`mcap.reader.McapReader.iter_decoded_messages`."""

    def decoder_for(self, message_encoding: str, schema: Schema | None
                    ) -> Callable[[bytes], Any] | None:
        if message_encoding == "json":
            return json.loads
        return None


@dataclass(frozen=True)
class TopicData:
    """The messages of one topic: log times (s), decoded messages, and the schema name."""

    topic: str
    schema: str
    t: np.ndarray
    messages: list[dict[str, Any]]


def is_mcap(path: str) -> bool:
    """True for a path ending in .mcap, or a file that starts with MCAP's magic bytes."""
    if path.lower().endswith(".mcap"):
        return True
    try:
        with open(path, "rb") as fh:
            return fh.read(5) == b"\x89MCAP"
    except OSError:
        return False


def _open(path: str):
    try:
        return open(path, "rb")
    except FileNotFoundError:
        raise LogError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise LogError(f"{path}: is a directory, not an MCAP file") from None
    except OSError as exc:
        raise LogError(f"{path}: cannot read: {exc.strerror}") from None


def iter_messages(path: str, topics: Iterable[str] | None = None
                  ) -> Iterator[tuple[str, str, int, dict[str, Any]]]:
    """(topic, schema name, log time ns, message) for every message, in log-time order."""
    with _open(path) as fh:
        try:
            reader = make_reader(fh, decoder_factories=[JsonDecoderFactory()])
            for schema, channel, message, decoded in reader.iter_decoded_messages(
                    topics=list(topics) if topics is not None else None):
                yield channel.topic, schema.name if schema else "", message.log_time, decoded
        except (McapError, ValueError, EOFError, KeyError) as exc:
            raise LogError(f"{path}: not a readable MCAP file ({exc})") from None
        except Exception as exc:  # the mcap reader raises bare errors on truncated files
            if exc.__class__.__module__.startswith(("mcap", "struct", "zstd", "lz4")) or \
                    isinstance(exc, (IndexError, TypeError)):
                raise LogError(f"{path}: not a readable MCAP file ({exc})") from None
            raise


def read_topics(path: str, topics: Iterable[str] | None = None) -> dict[str, TopicData]:
    """All messages of the given topics (default: every topic), grouped by topic."""
    times: dict[str, list[int]] = {}
    msgs: dict[str, list[dict[str, Any]]] = {}
    schemas: dict[str, str] = {}
    for topic, schema, t_ns, message in iter_messages(path, topics):
        times.setdefault(topic, []).append(t_ns)
        msgs.setdefault(topic, []).append(message)
        schemas[topic] = schema
    return {topic: TopicData(topic, schemas[topic], np.array(times[topic], dtype=np.int64) / 1e9,
                             msgs[topic]) for topic in times}


def list_topics(path: str) -> dict[str, tuple[str, int]]:
    """topic -> (schema name, message count), from the file's summary."""
    with _open(path) as fh:
        try:
            reader = make_reader(fh)
            summary = reader.get_summary()
        except Exception as exc:
            raise LogError(f"{path}: not a readable MCAP file ({exc})") from None
        if summary is None:
            raise LogError(f"{path}: the MCAP file has no summary (was it finished?)")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        out = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            out[channel.topic] = (schema.name if schema else "", counts.get(cid, 0))
        return out


def read_metadata(path: str) -> dict[str, dict[str, str]]:
    with _open(path) as fh:
        try:
            reader = make_reader(fh)
            return {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except Exception as exc:
            raise LogError(f"{path}: not a readable MCAP file ({exc})") from None
