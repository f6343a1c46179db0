"""Topics as tables: the columns ``hubowalk export csv`` writes, from decoded messages.

One rule per kind of message, so that the CSV columns are the ones docs/interfaces.md fixes:

- ``foxglove.PoseInFrame``: ``x y z yaw`` (yaw from the quaternion, unwrapped over time so that
  a walk that turns past 180 degrees stays continuous);
- ``foxglove.FrameTransforms``: ``<child>.x <child>.y <child>.z <child>.qx .. <child>.qw`` for
  every child frame;
- ``foxglove.JointStates``: one column per joint (its position) when the messages carry
  positions only (``/plan/joints``, ``/sim/command``), else ``position.<joint>``,
  ``velocity.<joint>``, ``effort.<joint>`` (``/sim/joints``);
- everything else: the message's fields in order, nested objects joined with ``.``
  (``force.x``), without the ``timestamp``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from .mcaplog import TopicData
from .rotations import quat_rpy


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
    return quat_rpy(q.get("w", 1.0), q.get("x", 0.0), q.get("y", 0.0), q.get("z", 0.0))[2]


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
    if data.schema == "foxglove.JointStates":
        full = any(j.get("velocity") is not None or j.get("effort") is not None
                   for m in data.messages for j in m.get("joints", []))
        rows = []
        for m in data.messages:
            row = {}
            for j in m.get("joints", []):
                if full:
                    for key in ("position", "velocity", "effort"):
                        row[f"{key}.{j['name']}"] = j.get(key)
                else:
                    row[j["name"]] = j.get("position")
            rows.append(row)
        if full:    # grouped: every position, then every velocity, then every effort
            names = [k for k in _names(rows)]
            order = [n for key in ("position", "velocity", "effort") for n in names
                     if n.startswith(key + ".")]
            return Table(data.topic, data.t, {n: [r.get(n) for r in rows] for n in order})
        return _rows_table(data, rows)
    rows = []
    for m in data.messages:
        row = {}
        _flatten("", {k: v for k, v in m.items() if k != "timestamp"}, row)
        rows.append(row)
    return _rows_table(data, rows)


def _names(rows: list[dict[str, Any]]) -> list[str]:
    """Every key of the rows, a key first seen in a later row placed right after the key
    that precedes it there (a field absent from the first messages keeps its place)."""
    names: list[str] = []
    seen: set[str] = set()
    last: tuple = ()
    for row in rows:
        keys = tuple(row)
        if keys == last:
            continue
        last = keys
        prev = None
        for k in row:
            if k not in seen:
                at = names.index(prev) + 1 if prev is not None else 0
                names.insert(at, k)
                seen.add(k)
            prev = k
    return names


def _rows_table(data: TopicData, rows: list[dict[str, Any]]) -> Table:
    cols = {n: [row.get(n) for row in rows] for n in _names(rows)}
    return Table(data.topic, data.t, cols)


def csv_name(topic: str) -> str:
    """``/plan/ankle/left`` -> ``plan.ankle.left.csv`` (docs/interfaces.md)."""
    return topic.lstrip("/").replace("/", ".") + ".csv"
