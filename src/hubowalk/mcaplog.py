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
import tempfile
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Iterator

import numpy as np
from mcap.decoder import DecoderFactory
from mcap.exceptions import McapError
from mcap.reader import make_reader
from mcap.records import Schema
from mcap.writer import Writer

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
        self._fh = os.fdopen(fd, "wb")
        self._writer = Writer(self._fh)
        self._writer.start(profile=profile, library=f"hubowalk {__version__}")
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
            self._schemas[schema_name] = self._writer.register_schema(
                name=schema_name, encoding="jsonschema", data=json.dumps(body).encode())
        cid = self._writer.register_channel(topic=topic, message_encoding="json",
                                            schema_id=self._schemas[schema_name])
        self._channels[topic] = cid
        return cid

    def write(self, channel: int, t_ns: int, data: bytes | str) -> None:
        if isinstance(data, str):
            data = data.encode()
        self._writer.add_message(channel_id=channel, log_time=t_ns, publish_time=t_ns,
                                 data=data)
        self.count += 1

    def write_json(self, channel: int, t_ns: int, message: dict[str, Any]) -> None:
        self.write(channel, t_ns, json.dumps(message, separators=(",", ":")))

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.add_metadata(name, {k: str(v) for k, v in values.items()})

    def attachment(self, name: str, media_type: str, data: bytes, t_ns: int = 0) -> None:
        self._writer.add_attachment(create_time=t_ns, log_time=t_ns, name=name,
                                    media_type=media_type, data=data)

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

def write_poses(log: LogWriter, topic: str, t: np.ndarray, xyz: np.ndarray, yaw: np.ndarray,
                frame_id: str = "world") -> None:
    """``foxglove.PoseInFrame`` messages: positions (N, 3), yaw (N,) about Z."""
    cid = log.channel(topic, "foxglove.PoseInFrame")
    qz, qw = yaw_quaternion(yaw)
    fmt = ('{"timestamp":{"sec":%d,"nsec":%d},"frame_id":"' + frame_id + '",'
           '"pose":{"position":{"x":%r,"y":%r,"z":%r},'
           '"orientation":{"x":0.0,"y":0.0,"z":%r,"w":%r}}}')
    ns = np.round(t * 1e9).astype(np.int64)
    for k in range(len(t)):
        n = int(ns[k])
        log.write(cid, n, fmt % (n // 1_000_000_000, n % 1_000_000_000, float(xyz[k, 0]),
                                 float(xyz[k, 1]), float(xyz[k, 2]), float(qz[k]), float(qw[k])))


def write_rows(log: LogWriter, topic: str, schema_name: str, t: np.ndarray,
               columns: dict[str, np.ndarray], description: str) -> None:
    """Flat messages ``{"timestamp": .., name: value, ...}`` (one column per field)."""
    schema = hubowalk_schema(schema_name, {"timestamp": _TIME, **{
        name: {"type": "number"} for name in columns}}, description)
    cid = log.channel(topic, schema_name, schema)
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) \
        if names else np.zeros((len(t), 0))
    ns = np.round(t * 1e9).astype(np.int64)
    head = '{"timestamp":{"sec":%d,"nsec":%d}'
    parts = "".join(f',"{n}":%s' for n in names) + "}"
    fmt = head + parts
    for k in range(len(t)):
        n = int(ns[k])
        log.write(cid, n, fmt % ((n // 1_000_000_000, n % 1_000_000_000)
                                 + tuple(_num(v) for v in data[k])))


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
