"""Protobuf messages of a fixed shape, encoded for many rows at once.

A log holds hundreds of thousands of messages that differ only in their numbers: a
``foxglove.PoseInFrame`` of the pelvis at every sample, a ``foxglove.FrameTransforms`` of
every body. Building one message object per row and encoding it (foxglove-sdk's typed
messages) costs ~2.5 us a row; this module lays out the protobuf wire format of such a message
once, as a byte template with the places of its numbers, and fills N rows with numpy
(``benchmarks/bench_logs.py`` measures both). The bytes are standard protobuf (wire format:
protobuf.dev/programming-guides/encoding): every field present, in field-number order,
doubles as fixed64, the timestamp's seconds and nanos as minimal varints. The test suite
checks them byte for byte against foxglove-sdk's own encoder and decodes them with the
official descriptors.

A message shape is a list of fields:

- ``("d", number, column)``: a double, taken from ``values[:, column]``;
- ``("s", number, text)``: a constant string;
- ``("m", number, fields)``: a nested message (repeat the tuple for a repeated field);
- ``("t", number)``: the row's time as a ``google.protobuf.Timestamp``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

Shape = Sequence[tuple[Any, ...]]

_NS = 1_000_000_000

#: rows encoded together
BLOCK = 4096


def _varint(v: int) -> bytes:
    out = bytearray()
    while True:
        b = v & 0x7F
        v >>= 7
        if v:
            out.append(b | 0x80)
        else:
            out.append(b)
            return bytes(out)


def _key(number: int, wire: int) -> bytes:
    return _varint((number << 3) | wire)


def varint_lengths(v: np.ndarray) -> np.ndarray:
    """Bytes of the minimal varint of each non-negative value (N,) -> (N,) int."""
    n = np.ones(v.shape, dtype=np.int64)
    for k in range(1, 10):
        n += v >= (1 << (7 * k))
    return n


class _Template:
    """The bytes of one message with a given timestamp varint length, and where the numbers
    go: double slots (offset, column), seconds and nanos varint offsets."""

    def __init__(self, shape: Shape, ls: int, ln: int) -> None:
        self.doubles: list[tuple[int, int]] = []
        self.secs: list[int] = []
        self.nanos: list[int] = []
        self.ls, self.ln = ls, ln
        self.data = self._build(shape, 0)

    def _build(self, shape: Shape, base: int) -> bytes:
        out = bytearray()
        for field in shape:
            kind, number = field[0], field[1]
            if kind == "d":
                out += _key(number, 1)
                self.doubles.append((base + len(out), field[2]))
                out += b"\0" * 8
            elif kind == "s":
                text = field[2].encode()
                out += _key(number, 2) + _varint(len(text)) + text
            elif kind == "t":
                body_len = 2 + self.ls + self.ln
                out += _key(number, 2) + _varint(body_len)
                out += b"\x08"
                self.secs.append(base + len(out))
                out += b"\0" * self.ls
                out += b"\x10"
                self.nanos.append(base + len(out))
                out += b"\0" * self.ln
            elif kind == "m":
                # the body's length decides the prefix's length, which moves the body: build
                # the body at a provisional offset, then rebuild at the real one
                mark = (len(self.doubles), len(self.secs), len(self.nanos))
                body = self._build(field[2], 0)
                del self.doubles[mark[0]:], self.secs[mark[1]:], self.nanos[mark[2]:]
                head = _key(number, 2) + _varint(len(body))
                body = self._build(field[2], base + len(out) + len(head))
                out += head + body
            else:
                raise ValueError(f"unknown field kind {kind!r}")
        return bytes(out)


class RowEncoder:
    """Encodes rows of numbers into messages of one shape.

    Args:
        shape: the message's fields (see the module docstring).
    """

    def __init__(self, shape: Shape) -> None:
        self.shape = shape
        self._templates: dict[tuple[int, int], _Template] = {}

    def _template(self, ls: int, ln: int) -> _Template:
        key = (ls, ln)
        if key not in self._templates:
            self._templates[key] = _Template(self.shape, ls, ln)
        return self._templates[key]

    def encode(self, t_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
        """One message per row: times (N,) int64 ns >= 0, values (N, C) float. Long inputs
        are encoded :data:`BLOCK` rows at a time (the buffers stay in the CPU's cache: 1.5-2x
        faster), the same bytes."""
        t_ns = np.asarray(t_ns, dtype=np.int64)
        n = len(t_ns)
        values = np.ascontiguousarray(np.asarray(values, dtype="<f8").reshape(n, -1))
        if n <= BLOCK:
            return self._encode(t_ns, values)
        out: list[bytes] = []
        for s in range(0, n, BLOCK):
            out += self._encode(t_ns[s:s + BLOCK], values[s:s + BLOCK])
        return out

    def _encode(self, t_ns: np.ndarray, values: np.ndarray) -> list[bytes]:
        n = len(t_ns)
        sec, nsec = t_ns // _NS, t_ns % _NS
        ls, ln = varint_lengths(sec), varint_lengths(nsec)
        group = ls * 16 + ln
        out: list[bytes] = [b""] * n
        vbytes = values.view(np.uint8).reshape(n, -1)                    # (N, 8 C)
        # the groups: at most 10 x 10 lengths (np.unique sorts; this counts)
        for g in np.flatnonzero(np.bincount(group)):
            rows = np.nonzero(group == g)[0]
            a, m = int(rows[0]), len(rows)
            # a run of rows (times in order: the usual case) is a slice, not a copy
            pick: slice | np.ndarray = slice(a, a + m) if int(rows[-1]) - a + 1 == m else rows
            tpl = self._template(int(g) // 16, int(g) % 16)
            width = len(tpl.data)
            buf = np.empty((m, width), dtype=np.uint8)
            buf[:] = np.frombuffer(tpl.data, dtype=np.uint8)
            vb = vbytes[pick]
            for o, c in tpl.doubles:          # slices, not fancy indexing: 3x faster
                buf[:, o:o + 8] = vb[:, 8 * c:8 * c + 8]
            for offsets, v, length in ((tpl.secs, sec[pick], tpl.ls),
                                       (tpl.nanos, nsec[pick], tpl.ln)):
                if not offsets:
                    continue
                digits = np.empty((len(rows), length), dtype=np.uint8)
                for k in range(length):
                    d = (v >> (7 * k)) & 0x7F
                    digits[:, k] = d | (0x80 if k < length - 1 else 0)
                for o in offsets:
                    buf[:, o:o + length] = digits
            raw = buf.tobytes()
            if m == n:                      # one group: rows in order
                return [raw[k:k + width] for k in range(0, n * width, width)]
            if isinstance(pick, slice):
                out[pick] = [raw[k:k + width] for k in range(0, m * width, width)]
                continue
            for j, i in enumerate(rows.tolist()):
                out[i] = raw[j * width:(j + 1) * width]
        return out


# ------------------------------------------------------------- Foxglove's message shapes

def vector3(number: int, col: int) -> tuple:
    return ("m", number, [("d", 1, col), ("d", 2, col + 1), ("d", 3, col + 2)])


def quaternion(number: int, col: int) -> tuple:
    """x, y, z, w from four consecutive columns."""
    return ("m", number, [("d", k + 1, col + k) for k in range(4)])


def pose_in_frame(frame_id: str) -> list[tuple]:
    """``foxglove.PoseInFrame``: columns x y z qx qy qz qw."""
    return [("t", 1), ("s", 2, frame_id),
            ("m", 3, [vector3(1, 0), quaternion(2, 3)])]


def frame_transforms(pairs: Sequence[tuple[str, str]]) -> list[tuple]:
    """``foxglove.FrameTransforms``: one transform per (parent, child), seven columns each
    (x y z qx qy qz qw)."""
    return [("m", 1, [("t", 1), ("s", 2, parent), ("s", 3, child),
                      vector3(4, 7 * i), quaternion(5, 7 * i + 3)])
            for i, (parent, child) in enumerate(pairs)]


def joint_states(names: Sequence[str], groups: int) -> list[tuple]:
    """``foxglove.JointStates``: per joint its name and ``groups`` of position, velocity,
    effort (1: position only; 3: all three). Columns: the positions of all joints, then the
    velocities, then the efforts."""
    number = {0: 2, 1: 3, 2: 5}                    # position, velocity, effort
    n = len(names)
    return [("t", 1)] + [("m", 2, [("s", 1, name)] +
                          [("d", number[g], g * n + i) for g in range(groups)])
                         for i, name in enumerate(names)]
