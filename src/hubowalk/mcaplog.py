"""MCAP files: written with foxglove-sdk's writer, in log-time order, atomically; read back
with every CRC checked.

Encodings. Foxglove's well-known types are protobuf messages with the official schemas that
foxglove-sdk carries (``foxglove.PoseInFrame``, ``foxglove.FrameTransforms``,
``foxglove.JointStates``, ``foxglove.SceneUpdate``, ``foxglove.Log``); their rows are encoded
in bulk by :mod:`hubowalk.protowire`. hubowalk's own tables (steps, F/T, ZMP, events, ...)
are JSON with complete JSON Schemas named ``hubowalk.*``: every object has ``properties``,
a value that may be missing (``t0`` of a step, the ZMP while no foot is loaded) is left out
of the message rather than written ``null``. A message's log time is the trajectory or
simulation time in nanoseconds.

Order. :class:`LogWriter` keeps the messages it is given until :meth:`LogWriter.flush` (or
:meth:`LogWriter.close`), then hands them to the writer sorted by log time across topics, so
the chunks (1 MiB, zstd, CRC32) cover consecutive stretches of time and a reader of one
second opens one or two chunks.

Atomicity. The file is written under the name :func:`partial_path` gives,
``OUT.mcap.partial`` beside the target, and renamed into place only when finished: a failed
run never leaves a half-written file under the requested name and never destroys an existing
one. While a run writes, it holds a lock on its partial file: a second run on the same output
is refused (:class:`OutputBusyError`) rather than racing it. The partial file of a killed run
is taken over by the next run on that output, except that of a streaming writer
(:class:`hubowalk.simlog.SimStream`, marked by :data:`STREAM_MARK`, flushed every second of
simulated time), which is readable up to its last flush: ``hubowalk recover
OUT.mcap.partial -o OUT.mcap`` (:mod:`hubowalk.recover`) turns it into a complete file, and a
new run on that output is refused until then, so that nothing recoverable is overwritten.

Reading. :func:`verify` checks the file's data-section and summary CRCs before anything is
decoded, and the reader checks every chunk's CRC: a damaged file raises
:class:`DamagedLogError`, it never yields changed numbers.
"""

from __future__ import annotations

import json
import math
import os
import struct
import zlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

import numpy as np

from . import __version__
from .atomic import publish
from .errors import LogError
from .protowire import RowEncoder, joint_states, pose_in_frame
from .rotations import yaw_quaternion

_TIME = {"type": "object", "title": "time",
         "properties": {"sec": {"type": "integer", "minimum": 0},
                        "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}}

_MAGIC = b"\x89MCAP0\r\n"


class DamagedLogError(LogError):
    """An MCAP file whose bytes are not what its writer wrote (a CRC does not match, a record
    is cut short): its content is refused rather than read."""


@dataclass(frozen=True)
class ChannelSchema:
    """A schema as a channel needs it: name, schema encoding, bytes, message encoding."""

    name: str
    encoding: str
    data: bytes
    message_encoding: str


def foxglove_schema(name: str) -> ChannelSchema:
    """Foxglove's official protobuf schema ``foxglove.<name>``, as foxglove-sdk ships it."""
    import foxglove.messages as fm

    s = getattr(fm, name).get_schema()
    return ChannelSchema(s.name, s.encoding, bytes(s.data), "protobuf")


def json_schema(name: str, properties: dict[str, Any], description: str) -> ChannelSchema:
    """A JSON Schema for one of hubowalk's own message types (``hubowalk.*``)."""
    body = hubowalk_schema(name, properties, description)
    return ChannelSchema(name, "jsonschema", json.dumps(body).encode(), "json")


def hubowalk_schema(name: str, properties: dict[str, Any], description: str) -> dict[str, Any]:
    """The JSON Schema of one of hubowalk's own message types."""
    return {"title": name, "description": description, "type": "object",
            "properties": properties}


PARTIAL_SUFFIX = ".partial"


def partial_path(path: str) -> str:
    """Where the log of ``path`` is written until it is finished: ``path + ".partial"``."""
    return os.fspath(path) + PARTIAL_SUFFIX


class OutputBusyError(LogError):
    """The output's partial file exists: another run is writing it, or a killed run left it."""


def stamp(t_ns: int) -> dict[str, int]:
    return {"sec": t_ns // 1_000_000_000, "nsec": t_ns % 1_000_000_000}


def seconds_to_ns(t: float) -> int:
    return int(round(t * 1e9))


def to_ns(t: np.ndarray) -> np.ndarray:
    """Seconds (N,) -> nanoseconds (N,) int64."""
    return np.round(np.asarray(t, dtype=float) * 1e9).astype(np.int64)


#: the zstd level of files written in one go (a plan): 0.06-0.2 s less for a 2-minute plan at
#: 1 kHz (616,000 messages), 31.0 MB instead of 29.7 MB (benchmarks/bench_logs.py)
FAST_COMPRESSION = 1


class LogWriter:
    """An MCAP file being written; published under ``path`` only when closed with keep.

    Messages given to :meth:`add` (and the helpers) are buffered and reach the file in
    log-time order at :meth:`flush` (everything before a time) or :meth:`close`. Use as a
    context manager: leaving the block normally keeps the file, leaving it by an exception
    discards it (unless :meth:`close` was already called).
    """

    def __init__(self, path: str | os.PathLike, profile: str = "",
                 partial: str | None = None, stale: str = "replace",
                 compression_level: int = 0) -> None:
        """``compression_level``: zstd's level for the chunks (0: zstd's default, 3; 1:
        ~2x faster to compress, files ~4% larger: :data:`FAST_COMPRESSION`)."""
        import foxglove
        from foxglove.mcap import MCAPWriteOptions

        self.path = os.fspath(path)
        if not self.path:
            raise LogError("the output path is empty")
        directory = os.path.dirname(os.path.abspath(self.path))
        if not os.path.isdir(directory):
            raise LogError(f"{self.path}: the directory {directory} does not exist")
        if os.path.isdir(self.path):
            raise LogError(f"{self.path}: is a directory")
        self._tmp = partial or partial_path(self.path)
        self._lock_fd: int | None = _claim(self._tmp, self.path, stale)   # None once released
        self._ctx = foxglove.Context()
        try:
            self._writer = foxglove.open_mcap(
                self._tmp, allow_overwrite=True, context=self._ctx,
                writer_options=MCAPWriteOptions(profile=profile, compression_threads=0,
                                                compression_level=compression_level))
        except Exception as exc:  # the SDK raises its own error type for I/O failures
            self._release(remove=True)
            raise LogError(f"{self.path}: cannot write: {exc}") from None
        self._channels: dict[str, int] = {}
        self._log: list[Callable[..., None]] = []
        self._keep: list[Any] = []
        self._pending: list[tuple[np.ndarray, int, list[bytes]]] = []
        self._closed = False
        self.count = 0

    @property
    def partial_path(self) -> str:
        """Where the file is being written until it is closed."""
        return self._tmp

    def channel(self, topic: str, schema: ChannelSchema,
                metadata: dict[str, str] | None = None) -> int:
        """Register (once) and return the channel id of ``topic``."""
        import foxglove

        if topic in self._channels:
            return self._channels[topic]
        fs = foxglove.Schema(name=schema.name, encoding=schema.encoding, data=schema.data) \
            if schema.name or schema.data else None
        ch = foxglove.Channel(topic, schema=fs, message_encoding=schema.message_encoding,
                              context=self._ctx, metadata=metadata)
        cid = len(self._log)
        self._keep.append(ch)
        self._log.append(ch.base.log)
        self._channels[topic] = cid
        return cid

    def add(self, channel: int, t_ns: np.ndarray, payloads: list[bytes]) -> None:
        """Messages of one channel at times ``t_ns`` (N,) int64 (buffered until flushed)."""
        t_ns = np.asarray(t_ns, dtype=np.int64).reshape(-1)
        if len(t_ns) != len(payloads):
            raise ValueError("one time per message")
        if len(t_ns):
            self._pending.append((t_ns, channel, payloads))

    def write(self, channel: int, t_ns: int, data: bytes | str) -> None:
        if isinstance(data, str):
            data = data.encode()
        self.add(channel, np.array([t_ns]), [data])

    def write_json(self, channel: int, t_ns: int, message: dict[str, Any]) -> None:
        self.write(channel, t_ns, json.dumps(message, separators=(",", ":")))

    def flush(self, before_ns: int | None = None) -> None:
        """Write the buffered messages (those before ``before_ns``, default all) in log-time
        order, end the current chunk and push it to the disk."""
        if self._pending:
            times = np.concatenate([t for t, _, _ in self._pending])
            chans = np.concatenate([np.full(len(t), c, dtype=np.int64)
                                    for t, c, _ in self._pending])
            payloads = [p for _, _, ps in self._pending for p in ps]
            order = np.argsort(times, kind="stable")
            if before_ns is not None:
                cut = int(np.searchsorted(times[order], before_ns, side="left"))
                rest, order = order[cut:], order[:cut]
            else:
                rest = order[:0]
            logs = self._log
            for p, c, t in zip([payloads[i] for i in order.tolist()], chans[order].tolist(),
                               times[order].tolist()):
                logs[c](p, t)
            self.count += len(order)
            self._pending = [(times[rest[chans[rest] == c]], int(c),
                              [payloads[i] for i in rest[chans[rest] == c].tolist()])
                             for c in np.unique(chans[rest]).tolist()]
        self._writer.flush()

    def sync(self) -> None:
        """:meth:`flush`, then make the disk hold it (a power cut loses nothing written)."""
        self.flush()
        if self._lock_fd is None:           # abandoned: nothing of ours left to sync
            return
        try:
            os.fsync(self._lock_fd)
        except OSError:
            pass

    def metadata(self, name: str, values: dict[str, str]) -> None:
        self._writer.write_metadata(name, {k: str(v) for k, v in values.items()})

    def attachment(self, name: str, media_type: str, data: bytes, t_ns: int = 0) -> None:
        self._writer.attach(log_time=t_ns, create_time=t_ns, name=name, media_type=media_type,
                            data=data)

    def close(self, keep: bool = True) -> None:
        """Finish the file and rename it into place (``keep``), or throw it away."""
        if self._closed:
            return
        self._closed = True
        try:
            if keep:
                self.flush()
            self._writer.close()
            if keep:
                publish(self._tmp, self.path)
        finally:
            self._release(remove=True)

    def abandon(self) -> None:
        """Stop without finishing or removing the partial file (what a killed process leaves;
        for tests and for a caller that wants the partial kept)."""
        self._closed = True
        self._release(remove=False)

    def _release(self, remove: bool) -> None:
        if self._lock_fd is not None:
            os.close(self._lock_fd)           # the lock goes with the descriptor
            self._lock_fd = None
        if remove and os.path.exists(self._tmp):
            os.unlink(self._tmp)

    def __enter__(self) -> "LogWriter":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(keep=exc_type is None)


#: the metadata record that marks a log written as the run goes (its partial file is kept)
STREAM_MARK = "hubowalk.stream"


def _is_stream(partial: str) -> bool:
    """Whether a partial file was written by a streaming writer (its first records hold the
    :data:`STREAM_MARK` metadata record, uncompressed)."""
    try:
        with open(partial, "rb") as fh:
            return STREAM_MARK.encode() in fh.read(1 << 16)
    except OSError:
        return False


def _claim(partial: str, path: str, stale: str = "replace") -> int:
    """Create ``partial`` (exclusively) and lock it; return the locked descriptor.

    A partial file another process holds is refused. One that nobody holds (a killed run's)
    is taken over (``stale="replace"``: its run is being done again), unless it is a
    streamed log (:data:`STREAM_MARK`: what a killed simulation saved, for ``hubowalk
    recover``) or ``stale="refuse"``."""
    import fcntl

    try:
        fd = os.open(partial, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        try:
            fd = os.open(partial, os.O_RDONLY)
        except OSError:
            fd = -1
        busy = False
        if fd >= 0:
            try:
                fcntl.flock(fd, fcntl.LOCK_SH | fcntl.LOCK_NB)
            except OSError:
                busy = True
            finally:
                os.close(fd)
        if busy:
            raise OutputBusyError(f"{path}: another run is writing it now ({partial} is "
                                  "locked); choose another output") from None
        if stale == "replace" and not _is_stream(partial):
            try:
                fd = os.open(partial, os.O_WRONLY | os.O_TRUNC)
            except OSError as exc:
                raise LogError(f"{path}: cannot write here: {exc.strerror}") from None
            return _lock(fd, path)
        raise OutputBusyError(f"{path}: {partial} is left from a run that did not finish: "
                              f"recover it (hubowalk recover {partial} -o {path}) or delete it"
                              ) from None
    except OSError as exc:
        raise LogError(f"{path}: cannot write here: {exc.strerror}") from None
    return _lock(fd, path)


def _lock(fd: int, path: str) -> int:
    """Lock ``fd`` (the partial file of ``path``) for this run alone; closed and refused when
    another run holds it."""
    import fcntl

    try:
        fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        os.close(fd)
        raise OutputBusyError(f"{path}: another run is writing it now") from None
    return fd


# ---------------------------------------------------------------------- batch writers

def number_format(digits: int | None) -> str:
    """``%r`` (round-trips exactly) or ``%.{digits}g`` (shorter, and 3x faster to write)."""
    return "%r" if digits is None else f"%.{digits}g"


#: encoders kept between calls (their templates are built once: a plan written a window at
#: a time calls the writers 15 times)
_POSE_ENCODERS: dict[str, RowEncoder] = {}
_JOINT_ENCODERS: dict[tuple[tuple[str, ...], int], RowEncoder] = {}


def write_poses(log: LogWriter, topic: str, t: np.ndarray, xyz: np.ndarray, yaw: np.ndarray,
                frame_id: str = "world", digits: int | None = None) -> None:
    """``foxglove.PoseInFrame`` messages: positions (N, 3), yaw (N,) about Z.

    Numbers are doubles (``digits`` is accepted for the JSON writers' sake and ignored)."""
    cid = log.channel(topic, foxglove_schema("PoseInFrame"))
    qz, qw = yaw_quaternion(np.asarray(yaw, dtype=float))
    n = len(t)
    values = np.column_stack([xyz, np.zeros((n, 2)), qz, qw])                 # (N, 7)
    enc = _POSE_ENCODERS.setdefault(frame_id, RowEncoder(pose_in_frame(frame_id)))
    ns = to_ns(t)
    log.add(cid, ns, enc.encode(ns, values))


def write_joint_states(log: LogWriter, topic: str, t: np.ndarray, names: list[str],
                       position: np.ndarray, velocity: np.ndarray | None = None,
                       effort: np.ndarray | None = None) -> None:
    """``foxglove.JointStates``: per joint its position (N, J) rad and, when given, velocity
    (rad/s) and effort (N m)."""
    cid = log.channel(topic, foxglove_schema("JointStates"))
    if (velocity is None) != (effort is None):
        raise ValueError(f"{topic}: velocity and effort are given together or not at all")
    parts = [position] if velocity is None or effort is None else [position, velocity, effort]
    key = (tuple(names), len(parts))
    enc = _JOINT_ENCODERS.get(key)
    if enc is None:
        enc = _JOINT_ENCODERS[key] = RowEncoder(joint_states(list(names), len(parts)))
    ns = to_ns(t)
    log.add(cid, ns, enc.encode(ns, np.concatenate(parts, axis=1)))


def row_texts(t: np.ndarray, columns: dict[str, np.ndarray], digits: int | None = None
              ) -> list[str]:
    """JSON texts ``{"timestamp":{..},"name":value,..}``, one per row; a value that is not
    finite is left out of its message (the schemas say ``number``: JSON has no NaN)."""
    names = list(columns)
    data = np.column_stack([np.asarray(columns[n], dtype=float) for n in names]) \
        if names else np.zeros((len(t), 0))
    ns = to_ns(t)
    f = number_format(digits)
    fmt = '{"timestamp":{"sec":%d,"nsec":%d}' + "".join(f',"{n}":{f}' for n in names) + "}"
    finite = np.asarray(np.isfinite(data).all(axis=1))      # (N,) bool
    # one list of rows [sec, nsec, values...]: %d formats the whole-number floats exactly
    # (seconds and nanoseconds stay far below 2**53)
    rows = np.column_stack([ns // 1_000_000_000, ns % 1_000_000_000, data]).tolist()
    if finite.all():
        return [fmt % tuple(r) for r in rows]
    texts = []
    for ok, r in zip(finite.tolist(), rows):
        if ok:
            texts.append(fmt % tuple(r))
        else:
            msg = f'{{"timestamp":{{"sec":{int(r[0])},"nsec":{int(r[1])}}}'
            msg += "".join(f',"{n}":{f}' % x for n, x in zip(names, r[2:]) if math.isfinite(x))
            texts.append(msg + "}")
    return texts


def row_bytes(t: np.ndarray, columns: dict[str, np.ndarray], digits: int | None = None
              ) -> list[bytes]:
    """:func:`row_texts`, UTF-8 encoded (the same bytes), formatted straight into bytes from
    columns of Python numbers (1.6x faster than formatting rows of a float array, then
    encoding)."""
    names = list(columns)
    values = [np.asarray(columns[n], dtype=float) for n in names]
    if values and not all(np.isfinite(v).all() for v in values):
        return [s.encode() for s in row_texts(t, columns, digits)]
    ns = to_ns(t)
    f = number_format(digits).encode()
    fmt = b'{"timestamp":{"sec":%d,"nsec":%d}' + b"".join(
        b',"' + n.encode() + b'":' + f for n in names) + b"}"
    return [fmt % r for r in zip((ns // 1_000_000_000).tolist(),
                                 (ns % 1_000_000_000).tolist(), *(v.tolist() for v in values))]


def write_rows(log: LogWriter, topic: str, schema_name: str, t: np.ndarray,
               columns: dict[str, np.ndarray], description: str,
               digits: int | None = None) -> None:
    """Flat JSON messages ``{"timestamp": .., name: value, ...}`` (one column per field)."""
    schema = json_schema(schema_name, {"timestamp": _TIME, **{
        name: {"type": "number"} for name in columns}}, description)
    cid = log.channel(topic, schema)
    log.add(cid, to_ns(t), row_bytes(t, columns, digits))


# ---------------------------------------------------------------------- reading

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


def verify(path: str) -> None:
    """Check that ``path`` is a complete MCAP file whose data section and summary match their
    CRCs (when the writer set them); raise :class:`DamagedLogError` if not."""
    with _open(path) as fh:
        data = fh.read()
    if len(data) < 8 or data[:8] != _MAGIC:
        raise LogError(f"{path}: not an MCAP file")
    if len(data) < 8 + 9 + 29 + 8 or data[-8:] != _MAGIC:
        raise DamagedLogError(f"{path}: the MCAP file is incomplete (no footer: was its "
                              "writing interrupted? `hubowalk recover` may save it)")
    op, length, summary_start, _offsets, summary_crc = struct.unpack("<BQQQI", data[-37:-8])
    if op != 0x02 or length != 20 or summary_start > len(data) - 37:
        raise DamagedLogError(f"{path}: the MCAP footer is damaged")
    if summary_start and summary_crc and zlib.crc32(data[summary_start:-12]) != summary_crc:
        raise DamagedLogError(f"{path}: the summary does not match its CRC (the file is "
                              "damaged)")
    end = summary_start or len(data) - 37
    if end < 13 + 8:
        raise DamagedLogError(f"{path}: the MCAP data section is damaged")
    op, length, data_crc = struct.unpack("<BQI", data[end - 13:end])
    if op != 0x0F or length != 4:
        raise DamagedLogError(f"{path}: the MCAP data section's end is damaged")
    if data_crc and zlib.crc32(data[:end - 13]) != data_crc:
        raise DamagedLogError(f"{path}: the data does not match its CRC (the file is damaged)")


class _Decoders:
    """JSON with ``json.loads``; protobuf with the file's own descriptors (mcap-protobuf's
    decoder), turned into dicts shaped like the JSON form (timestamps as sec/nsec)."""

    def __init__(self) -> None:
        from mcap_protobuf.decoder import DecoderFactory

        self._pb = DecoderFactory()
        self._cache: dict[int, Callable[[bytes], Any]] = {}

    def get(self, channel, schema) -> Callable[[bytes], Any]:
        if channel.id in self._cache:
            return self._cache[channel.id]
        enc = channel.message_encoding
        if enc == "json":
            fn: Callable[[bytes], Any] = json.loads
            numbers = _number_paths(schema)
            if numbers:
                fn = lambda data: _as_numbers(json.loads(data), numbers)   # noqa: E731
        elif enc == "protobuf":
            decode = self._pb.decoder_for(enc, schema)
            if decode is None:
                raise LogError(f"channel {channel.topic}: protobuf without a protobuf schema")
            convert = _FAST.get(schema.name, message_dict) if schema else message_dict
            fn = lambda data: convert(decode(data))      # noqa: E731
        else:
            raise LogError(f"channel {channel.topic}: message encoding {enc!r} is not one "
                           "hubowalk reads (json, protobuf)")
        self._cache[channel.id] = fn
        return fn


def _number_paths(schema) -> dict[str, Any]:
    """The fields a JSON Schema types ``number``, as a nested dict (True at a leaf)."""
    if schema is None or schema.encoding != "jsonschema":
        return {}
    try:
        body = json.loads(schema.data)
    except ValueError:
        return {}

    def walk(node: Any) -> dict[str, Any]:
        out: dict[str, Any] = {}
        props = node.get("properties") if isinstance(node, dict) else None
        for key, sub in (props or {}).items():
            if not isinstance(sub, dict):
                continue
            if sub.get("type") == "number":
                out[key] = True
            elif sub.get("type") == "object":
                inner = walk(sub)
                if inner:
                    out[key] = inner
        return out

    return walk(body)


def _as_numbers(msg: Any, paths: dict[str, Any]) -> Any:
    """JSON text has no float type for 0 or 1: the fields typed ``number`` become floats."""
    if isinstance(msg, dict):
        for key, sub in paths.items():
            v = msg.get(key)
            if sub is True:
                if type(v) is int:
                    msg[key] = float(v)
            elif isinstance(v, dict):
                _as_numbers(v, sub)
    return msg


def _is_repeated(f: Any) -> bool:
    rep = getattr(f, "is_repeated", None)
    return bool(rep) if rep is not None else f.label == f.LABEL_REPEATED


def message_dict(msg: Any) -> Any:
    """A protobuf message as a dict of its fields (all of them, defaults included;
    ``google.protobuf.Timestamp`` and ``Duration`` as ``{"sec", "nsec"}``; an unset optional
    field as None)."""
    desc = msg.DESCRIPTOR
    if desc.full_name in ("google.protobuf.Timestamp", "google.protobuf.Duration"):
        return {"sec": msg.seconds, "nsec": msg.nanos}
    out: dict[str, Any] = {}
    for f in desc.fields:
        value = getattr(msg, f.name)
        if _is_repeated(f):
            if f.message_type is not None:
                out[f.name] = [message_dict(v) for v in value]
            else:
                out[f.name] = list(value)
        elif f.message_type is not None:
            out[f.name] = message_dict(value)
        elif f.has_presence and not msg.HasField(f.name):
            out[f.name] = None
        else:
            out[f.name] = value
    return out


def _stamp(ts: Any) -> dict[str, int]:
    return {"sec": ts.seconds, "nsec": ts.nanos}


def _pose_in_frame(m: Any) -> dict[str, Any]:
    """``foxglove.PoseInFrame`` as :func:`message_dict` gives it, by attribute access (10x
    faster than walking the descriptor: a 1 kHz file has hundreds of thousands)."""
    p, o = m.pose.position, m.pose.orientation
    return {"timestamp": _stamp(m.timestamp), "frame_id": m.frame_id,
            "pose": {"position": {"x": p.x, "y": p.y, "z": p.z},
                     "orientation": {"x": o.x, "y": o.y, "z": o.z, "w": o.w}}}


def _joint_states(m: Any) -> dict[str, Any]:
    """``foxglove.JointStates`` as :func:`message_dict` gives it (unset values None)."""
    joints = []
    for j in m.joints:
        has = j.HasField
        joints.append({"name": j.name,
                       "position": j.position if has("position") else None,
                       "velocity": j.velocity if has("velocity") else None,
                       "acceleration": j.acceleration if has("acceleration") else None,
                       "effort": j.effort if has("effort") else None})
    return {"timestamp": _stamp(m.timestamp), "joints": joints}


def _frame_transforms(m: Any) -> dict[str, Any]:
    """``foxglove.FrameTransforms`` as :func:`message_dict` gives it."""
    out = []
    for tf in m.transforms:
        tr, r = tf.translation, tf.rotation
        out.append({"timestamp": _stamp(tf.timestamp), "parent_frame_id": tf.parent_frame_id,
                    "child_frame_id": tf.child_frame_id,
                    "translation": {"x": tr.x, "y": tr.y, "z": tr.z},
                    "rotation": {"x": r.x, "y": r.y, "z": r.z, "w": r.w}})
    return {"transforms": out}


_FAST: dict[str, Callable[[Any], dict[str, Any]]] = {
    "foxglove.PoseInFrame": _pose_in_frame, "foxglove.JointStates": _joint_states,
    "foxglove.FrameTransforms": _frame_transforms}


def _reader_errors(path: str, exc: Exception) -> LogError:
    return DamagedLogError(f"{path}: not a readable MCAP file ({type(exc).__name__}: {exc})")


def iter_messages(path: str, topics: Iterable[str] | None = None, ordered: bool = True
                  ) -> Iterator[tuple[str, str, int, Any]]:
    """(topic, schema name, log time ns, message as a dict) for every message, in log-time
    order (``ordered``; else in the file's order), after :func:`verify`; every chunk's CRC is
    checked as it is read."""
    from mcap.reader import make_reader

    verify(path)
    decoders = _Decoders()
    with _open(path) as fh:
        try:
            reader = make_reader(fh, validate_crcs=True)
            for schema, channel, message in reader.iter_messages(
                    topics=list(topics) if topics is not None else None,
                    log_time_order=ordered):
                decode = decoders.get(channel, schema)
                yield (channel.topic, schema.name if schema else "", message.log_time,
                       decode(message.data))
        except LogError:
            raise
        except Exception as exc:  # the readers raise many types on damaged bytes
            raise _reader_errors(path, exc) from None


#: how often (messages) a reader tells its progress
PROGRESS_EVERY = 10000


def read_topics(path: str, topics: Iterable[str] | None = None,
                progress: Callable[[int], None] | None = None) -> dict[str, TopicData]:
    """All messages of the given topics (default: every topic), grouped by topic;
    ``progress(n)`` is told the number of messages read every :data:`PROGRESS_EVERY`."""
    times: dict[str, list[int]] = {}
    msgs: dict[str, list[dict[str, Any]]] = {}
    schemas: dict[str, str] = {}
    n = 0
    for topic, schema, t_ns, message in iter_messages(path, topics, ordered=False):
        times.setdefault(topic, []).append(t_ns)
        msgs.setdefault(topic, []).append(message)
        schemas[topic] = schema
        n += 1
        if progress is not None and n % PROGRESS_EVERY == 0:
            progress(n)
    out = {}
    for topic in times:
        t = np.array(times[topic], dtype=np.int64)
        m = msgs[topic]
        if np.any(np.diff(t) < 0):          # another writer's order: by time, stably
            order = np.argsort(t, kind="stable")
            t, m = t[order], [m[i] for i in order.tolist()]
        out[topic] = TopicData(topic, schemas[topic], t / 1e9, m)
    return out


def list_topics(path: str) -> dict[str, tuple[str, int]]:
    """topic -> (schema name, message count), from the file's summary."""
    from mcap.reader import make_reader

    verify(path)
    with _open(path) as fh:
        try:
            summary = make_reader(fh, validate_crcs=True).get_summary()
        except Exception as exc:
            raise _reader_errors(path, exc) from None
        if summary is None:
            raise LogError(f"{path}: the MCAP file has no summary (was it finished?)")
        counts = summary.statistics.channel_message_counts if summary.statistics else {}
        out = {}
        for cid, channel in summary.channels.items():
            schema = summary.schemas.get(channel.schema_id)
            out[channel.topic] = (schema.name if schema else "", counts.get(cid, 0))
        return out


def read_metadata(path: str) -> dict[str, dict[str, str]]:
    from mcap.reader import make_reader

    verify(path)
    with _open(path) as fh:
        try:
            reader = make_reader(fh, validate_crcs=True)
            return {m.name: dict(m.metadata) for m in reader.iter_metadata()}
        except Exception as exc:
            raise _reader_errors(path, exc) from None


def library() -> str:
    return f"hubowalk {__version__}"
