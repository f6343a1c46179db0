"""Topics as tables: the columns ``hubowalk export csv`` writes, from decoded messages.

One rule per kind of message, so that the CSV columns are the ones INTERFACES.md fixes:

- ``foxglove.PoseInFrame``: ``x y z yaw`` (yaw from the quaternion, unwrapped over time so that
  a walk that turns past 180 degrees stays continuous);
- ``foxglove.FrameTransforms``: ``<child>.x <child>.y <child>.z <child>.qx .. <child>.qw`` for
  every child frame;
- everything else: the message's fields in order, nested objects joined with ``.``
  (``force.x``), without the ``timestamp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .mcaplog import TopicData


@dataclass(frozen=True)
class Table:
    """Columns of one topic: ``time`` (N,) seconds and named columns, each a list of N cells
    (floats, or text for text fields such as ``swing``)."""

    topic: str
    time: np.ndarray
    columns: dict[str, list[Any]]

    def numeric(self) -> dict[str, np.ndarray]:
        """The columns whose every cell is a number (None counts as NaN)."""
        out = {}
        for name, cells in self.columns.items():
            if all(c is None or (isinstance(c, (int, float)) and not isinstance(c, bool))
                   for c in cells):
                out[name] = np.array([math.nan if c is None else c for c in cells], dtype=float)
        return out


def _flatten(prefix: str, value: Any, out: dict[str, Any]) -> None:
    if isinstance(value, dict):
        for key, sub in value.items():
            _flatten(f"{prefix}.{key}" if prefix else key, sub, out)
    elif isinstance(value, list):
        for i, sub in enumerate(value):
            _flatten(f"{prefix}.{i}", sub, out)
    else:
        out[prefix] = value


def _yaw(q: dict[str, float]) -> float:
    x, y, z, w = q.get("x", 0.0), q.get("y", 0.0), q.get("z", 0.0), q.get("w", 1.0)
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def table(data: TopicData) -> Table:
    """The CSV table of one topic."""
    if data.schema == "foxglove.PoseInFrame":
        pos = [m["pose"]["position"] for m in data.messages]
        yaw = np.unwrap([_yaw(m["pose"]["orientation"]) for m in data.messages]) \
            if data.messages else np.zeros(0)
        cols: dict[str, list[Any]] = {
            "x": [p["x"] for p in pos], "y": [p["y"] for p in pos], "z": [p["z"] for p in pos],
            "yaw": [float(v) for v in yaw]}
        return Table(data.topic, data.t, cols)
    if data.schema == "foxglove.FrameTransforms":
        rows = []
        for m in data.messages:
            row: dict[str, Any] = {}
            for tf in m.get("transforms", []):
                c = tf["child_frame_id"]
                tr, q = tf["translation"], tf["rotation"]
                row.update({f"{c}.x": tr["x"], f"{c}.y": tr["y"], f"{c}.z": tr["z"],
                            f"{c}.qx": q["x"], f"{c}.qy": q["y"], f"{c}.qz": q["z"],
                            f"{c}.qw": q["w"]})
            rows.append(row)
        return _rows_table(data, rows)
    rows = []
    for m in data.messages:
        row = {}
        _flatten("", {k: v for k, v in m.items() if k != "timestamp"}, row)
        rows.append(row)
    return _rows_table(data, rows)


def _rows_table(data: TopicData, rows: list[dict[str, Any]]) -> Table:
    names: dict[str, None] = {}
    for row in rows:
        for k in row:
            names.setdefault(k, None)
    cols = {n: [row.get(n) for row in rows] for n in names}
    return Table(data.topic, data.t, cols)


def csv_name(topic: str) -> str:
    """``/plan/ankle/left`` -> ``plan.ankle.left.csv`` (INTERFACES.md)."""
    return topic.lstrip("/").replace("/", ".") + ".csv"
