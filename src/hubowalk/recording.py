"""What a simulation keeps: one row per control period, in arrays that grow as needed.

Two levels (``Simulator.run(log=...)``):

- ``"full"``: everything the ``/sim/*`` topics carry (:data:`FULL`);
- ``"none"``: only what :meth:`SimResult.summary` needs (:data:`SUMMARY`): time, pelvis
  position (its roll, pitch and yaw columns stay NaN), tilt, feet, F/T, ZMP and support; the
  fast path of sweeps, which write no log.

Rows hold the state at the start of a control period and the commands sent in it.
"""

from __future__ import annotations

import math
import struct
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .polygon import hull_margin

LogLevel = Literal["full", "none"]
#: the arrays every log has (enough for the summary and the measured ZMP margins)
SUMMARY = ("t", "sched", "pelvis", "tilt", "ankle_left", "ankle_right", "ft_left", "ft_right",
           "zmp", "ref", "support")
#: ... and the rest of a full log
FULL = SUMMARY + ("qpos", "jpos", "jvel", "jeff", "cmd", "imu", "ctrl", "zmpoff")


@dataclass
class SimLog:
    """The recorded arrays, one row per control period (``log["pelvis"]``: (n, 6)).

    The arrays named in ``allocate(..., joined=...)`` are column ranges (views) of one matrix,
    ``block`` (cap, their total width), in that order: a row of them is written in one
    assignment (the per-tick path of :class:`Recorder`)."""

    n: int = 0
    cap: int = 0
    arrays: dict[str, np.ndarray] = field(default_factory=dict)
    block: np.ndarray = field(default_factory=lambda: np.empty((0, 0)))
    #: (key, first column, width) of each array that is a view of ``block``
    joined: tuple[tuple[str, int, int], ...] = ()

    def allocate(self, cap: int, widths: dict[str, int], joined: tuple[str, ...] = ()) -> None:
        self.cap = cap
        self.arrays = {k: np.full((cap, w), np.nan) for k, w in widths.items()
                       if k not in joined}
        spans, a = [], 0
        for k in joined:
            spans.append((k, a, widths[k]))
            a += widths[k]
        self.joined = tuple(spans)
        self.block = np.full((cap, a), np.nan)
        self._views()

    def _views(self) -> None:
        for k, a, w in self.joined:
            self.arrays[k] = self.block[:, a:a + w]

    def row(self) -> int:
        """The index of a new row (the arrays double when full)."""
        if self.n == self.cap:
            self.cap = max(2 * self.cap, 16)
            views = {k for k, _, _ in self.joined}
            for k, a in self.arrays.items():
                if k not in views:
                    b = np.full((self.cap, a.shape[1]), np.nan)
                    b[:self.n] = a[:self.n]
                    self.arrays[k] = b
            if self.joined:
                b = np.full((self.cap, self.block.shape[1]), np.nan)
                b[:self.n] = self.block[:self.n]
                self.block = b
                self._views()
        self.n += 1
        return self.n - 1

    def __getitem__(self, key: str) -> np.ndarray:
        return self.arrays[key][:self.n]

    def __contains__(self, key: str) -> bool:
        return key in self.arrays


class Recorder:
    """Writes one row per control period into a :class:`SimLog` (see the module doc).

    ``sim`` is the :class:`~hubowalk.simulate.Simulator` (its index tables), ``controllers``
    the controllers by name (their outputs fill the ``ctrl`` columns). The :data:`SUMMARY`
    arrays are one block, written in one assignment a row."""

    def __init__(self, sim, cap: int, level: LogLevel, controllers: dict) -> None:
        m = sim.mj
        nj = len(sim.joint_names)
        widths = {"t": 1, "sched": 1, "pelvis": 6, "ankle_left": 3, "ankle_right": 3,
                  "qpos": m.nq, "jpos": nj, "jvel": nj, "jeff": nj, "cmd": m.nu,
                  "ft_left": 6, "ft_right": 6, "zmp": 3, "ref": 12, "imu": 6,
                  "ctrl": 10, "tilt": 1, "support": 1, "zmpoff": 2}
        keys = FULL if level == "full" else SUMMARY
        self.full = level == "full"
        self.log = SimLog()
        self.log.allocate(cap, {k: widths[k] for k in keys}, joined=SUMMARY)
        self.sim = sim
        self.gyro, self.accel = sim.sensors.gyro, sim.sensors.accel
        self.damping = controllers["damping"].ankles
        self.landing = controllers["landing_orientation"].ankles
        self.zmp = controllers["zmp"].zmp
        self.tilt = 0.0
        self._no_att = (math.nan, math.nan, math.nan)   # the summary needs no attitude
        # a row of the block, packed straight into its memory as native doubles (the bits
        # numpy would store, at half the cost of assigning a tuple to ``block[r]``)
        width = self.log.block.shape[1]
        self._row = struct.Struct(f"{width}d").pack_into
        self._row_bytes = 8 * width

    def record(self, d, reading, schedule, ref) -> float:
        """Append the row of this control period (``ref``: the 12 references, a sequence);
        returns the torso tilt (rad)."""
        log = self.log
        r = log.n
        if r < log.cap:                 # SimLog.row without the call (it grows the arrays)
            log.n = r + 1
        else:
            r = log.row()
        self.tilt = tilt = reading.tilt
        swing = schedule.swing
        x, y, z = reading.pelvis
        att = (reading.roll, reading.pitch, reading.yaw) if self.full else self._no_att
        w, ankle = reading.wrench, reading.ankle
        nan = math.nan
        # in the order of SUMMARY: t, sched, pelvis, tilt, ankles, F/T, zmp, ref, support
        # (block[r] = (...), written into the C-contiguous block's buffer)
        self._row(log.block, r * self._row_bytes,  # type: ignore[arg-type]  # an ndarray is a buffer
                  reading.time, schedule.t_sched, x, y, z, *att, tilt,
                  *ankle["left"], *ankle["right"],
                  *w["left"], *w["right"], reading.zmp_x, reading.zmp_y, nan, *ref,
                  0.0 if swing is None else (1.0 if swing == "right" else 2.0))
        if not self.full:
            return tilt
        A = log.arrays
        sim = self.sim
        qp = d.qpos
        A["qpos"][r] = qp
        jpos = A["jpos"][r]
        jpos[:] = qp[sim.qadr]
        A["jvel"][r] = d.qvel[sim.vadr]
        # passive joints: the spring's torque; actuated ones: the servo's force
        eff = A["jeff"][r]
        np.multiply(sim.passive_stiff, jpos, out=eff)
        eff *= -1.0
        eff[sim.act_joint_index] = d.actuator_force
        A["cmd"][r] = d.ctrl
        A["imu"][r, :3] = d.sensordata[self.gyro:self.gyro + 3]
        A["imu"][r, 3:] = d.sensordata[self.accel:self.accel + 3]
        dl, dr, ll, lr = (self.damping["left"], self.damping["right"],
                          self.landing["left"], self.landing["right"])
        A["ctrl"][r] = (dl.roll, dl.pitch, dr.roll, dr.pitch, ll.roll, ll.pitch,
                        lr.roll, lr.pitch, 1.0 if schedule.holding else 0.0,
                        1.0 if self.zmp.active else 0.0)
        A["zmpoff"][r, 0], A["zmpoff"][r, 1] = self.zmp.dx, self.zmp.dy
        return tilt


def measured_margins(log: SimLog, soles: dict[str, np.ndarray], contact_force: float,
                     left_yaw: int, right_yaw: int) -> None:
    """Fill the measured ZMP's margin of every row (see :class:`MarginMeter`)."""
    MarginMeter(soles, contact_force, left_yaw, right_yaw).update(log, 0, log.n)


class MarginMeter:
    """The measured ZMP's margin to the polygon of the soles that touch (the third ``zmp``
    column; m, positive inside the polygon, negative outside), rows ``a:b`` at a time.

    The polygon is fixed over each stretch of rows with the same loaded feet at the same place
    (to the millimetre), at the first row's pose; a stretch may go on from one call to the
    next. With one loaded foot the ZMP is brought into that foot's frame,
    ``p_local = R(yaw)^T (p - (x, y))``, and measured against the sole's own polygon, all such
    rows of a foot at once; with two, against the convex hull of both soles
    (:func:`polygon.hull_margin`), all such rows at once.
    """

    def __init__(self, soles: dict[str, np.ndarray], contact_force: float, left_yaw: int,
                 right_yaw: int) -> None:
        from .zmp import _hull

        self.soles = soles
        self.hulls = {side: _hull(p) for side, p in soles.items()}
        self.contact_force = contact_force
        self.left_yaw, self.right_yaw = left_yaw, right_yaw
        self._start = -1              # first row of the stretch the last row belongs to

    def update(self, log: SimLog, a: int, b: int) -> None:
        """Fill rows ``a:b`` (``a`` is where the last call ended)."""
        from .zmp import signed_distance

        if b <= a:
            return
        lo = a - 1 if a > 0 else 0                       # one row back: does a stretch go on?
        A = log.arrays
        ly, ry = self.left_yaw, self.right_yaw
        loaded = np.stack([A["ft_left"][lo:b, 2] > self.contact_force,
                           A["ft_right"][lo:b, 2] > self.contact_force], 1)   # (m, 2)
        feet = np.concatenate([A["ankle_left"][lo:b, :2], A["ref"][lo:b, ly:ly + 1],
                               A["ankle_right"][lo:b, :2], A["ref"][lo:b, ry:ry + 1]], 1)
        # only the loaded feet shape the polygon: a swinging foot's motion starts no stretch
        mask = np.repeat(loaded, 3, axis=1)
        key = np.concatenate([loaded, np.where(mask, np.round(feet * 1000.0), 0.0)], 1)
        change = np.flatnonzero(np.any(np.diff(key, axis=0) != 0, axis=1)) + 1 + lo
        first = np.full(b - a, a if a == 0 or self._start < 0 else self._start, dtype=np.int64)
        first[change - a] = change                       # (b - a,) first row of each stretch
        first = np.maximum.accumulate(first)
        self._start = int(first[-1])
        loaded = loaded[a - lo:]                         # (b - a, 2) the rows of this call
        ankle = (A["ankle_left"], A["ankle_right"])
        yaw = (ly, ry)

        def pose_at(j: int, rows: np.ndarray) -> np.ndarray:
            """(k, 3) foot j's x, y, yaw at the given rows."""
            return np.concatenate([ankle[j][rows, :2], A["ref"][rows, yaw[j]:yaw[j] + 1]], 1)

        zmp = A["zmp"][a:b, :2]
        ok = np.isfinite(zmp[:, 0])
        out = A["zmp"][a:b, 2]
        for j, side in enumerate(("left", "right")):
            rows = np.flatnonzero(ok & loaded[:, j] & ~loaded[:, 1 - j])
            poly = self.hulls[side]
            if rows.size == 0 or len(poly) < 3:
                continue
            pose = pose_at(j, first[rows])                                # (k, 3)
            c, s_ = np.cos(pose[:, 2]), np.sin(pose[:, 2])
            dx, dy = zmp[rows, 0] - pose[:, 0], zmp[rows, 1] - pose[:, 1]
            local = np.stack([c * dx + s_ * dy, -s_ * dx + c * dy], 1)      # (k, 2)
            out[rows] = signed_distance(local, poly)
        both = np.flatnonzero(ok & loaded[:, 0] & loaded[:, 1])
        if both.size:
            starts, which = np.unique(first[both], return_inverse=True)  # (S,), (k,)
            clouds = []
            for j, side in enumerate(("left", "right")):
                pose = pose_at(j, starts)                                  # (S, 3)
                c, s_ = np.cos(pose[:, 2]), np.sin(pose[:, 2])
                sole = self.soles[side]                                     # (M, 2)
                x = c[:, None] * sole[None, :, 0] - s_[:, None] * sole[None, :, 1] + pose[:, :1]
                y = s_[:, None] * sole[None, :, 0] + c[:, None] * sole[None, :, 1] \
                    + pose[:, 1:2]
                clouds.append(np.stack([x, y], axis=2))                     # (S, M, 2)
            out[both] = hull_margin(zmp[both], np.concatenate(clouds, axis=1), which)
