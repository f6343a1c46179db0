"""Writing a simulation to MCAP: the ``/sim/*`` topics of docs/interfaces.md, the executed
references under ``/plan/*``, and the robot and terrain for Foxglove.

:func:`write_simulation` writes a finished run; :class:`SimStream` writes a run as it goes
(``append`` every second or so of simulated time, ``close`` at the end), so that a killed
process loses at most the last second (the partial file is readable up to its last append).
Both write the same messages.
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING

import numpy as np

from .gait import LEFT, PELVIS, RIGHT
from .mcaplog import (
    _TIME,
    LogWriter,
    json_schema,
    seconds_to_ns,
    stamp,
    to_ns,
    write_joint_states,
    write_poses,
    write_rows,
)
from .planlog import STEP_SCHEMA, attach_plan_source, model_name, step_message
from .robotviz import BodyFrames, write_robot, write_tf
from .simulate import SimResult

if TYPE_CHECKING:
    from .zmp import PinocchioModel

EVENT_SCHEMA = json_schema("hubowalk.Event", {
    "timestamp": _TIME, "kind": {"type": "string"}, "step": {"type": "integer"},
    "detail": {"type": "string"}},
    "Something that happened in a simulation (landing_hold_start, landing_hold_end, "
    "landing_hold_timeout, fall, interrupted)")

_XYZ = {"type": "object", "properties": {k: {"type": "number"} for k in "xyz"}}
WRENCH_SCHEMA = json_schema("hubowalk.Wrench", {
    "timestamp": _TIME, "force": _XYZ, "torque": _XYZ},
    "The ground's wrench on the foot at the F/T sensor, sensor frame (force N, torque N m; "
    "force.z > 0 when the foot is loaded)")

#: significant digits of the simulation's numbers written as JSON text (nanometres on metres,
#: and 3x faster to write than the exact repr)
DIGITS = 10

def _rows(log: LogWriter, topic: str, schema_name: str, t: np.ndarray,
          columns: dict[str, np.ndarray], description: str) -> None:
    """``write_rows`` at the simulation's ``DIGITS``."""
    write_rows(log, topic, schema_name, t, columns, description, digits=DIGITS)


def _nested(t: np.ndarray, groups: dict[str, tuple[list[str], np.ndarray]]) -> list[str]:
    """JSON texts ``{"timestamp":..,"g1":{"n1":v,..},..}`` for each row (a number that is not
    finite is written 0: the F/T sensors always read)."""
    ns = np.round(t * 1e9).astype(np.int64)
    fmt = '{"timestamp":{"sec":%d,"nsec":%d}'
    cols = []
    for g, (names, arr) in groups.items():
        fmt += f',"{g}":{{' + ",".join(f'"{n}":%.{DIGITS}g' for n in names) + "}"
        cols.append(arr)
    fmt += "}"
    data = np.concatenate(cols, axis=1) if cols else np.zeros((len(t), 0))
    data = np.where(np.isfinite(data), data, 0.0)
    stamps = np.column_stack([ns // 1_000_000_000, ns % 1_000_000_000]).tolist()
    return [fmt % (*a, *v) for a, v in zip(stamps, data.tolist())]


def write_terrain(log: LogWriter, result: SimResult) -> None:
    """The bumps and pits as boxes in the world frame (``/terrain``, ``foxglove.SceneUpdate``)."""
    from foxglove.messages import (
        Color,
        CubePrimitive,
        Duration,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        Timestamp,
        Vector3,
    )

    from .mcaplog import foxglove_schema

    entities = []
    for i, b in enumerate(result.terrain):
        h = abs(b.height)
        z = b.height / 2 if b.height > 0 else -h / 2
        color = Color(r=0.6, g=0.5, b=0.3, a=0.9) if b.height > 0 else \
            Color(r=0.15, g=0.1, b=0.1, a=0.9)
        entities.append(SceneEntity(
            timestamp=Timestamp(sec=0, nsec=0), frame_id="world", id=f"bump{i}",
            lifetime=Duration(sec=0, nsec=0), frame_locked=False,
            cubes=[CubePrimitive(pose=Pose(position=Vector3(x=b.x, y=b.y, z=z),
                                           orientation=Quaternion(x=0, y=0, z=0, w=1)),
                                 size=Vector3(x=b.length, y=b.width, z=h), color=color)]))
    cid = log.channel("/terrain", foxglove_schema("SceneUpdate"))
    log.write(cid, 0, SceneUpdate(entities=entities).encode())


def simulation_metadata(result: SimResult) -> dict[str, str]:
    plan, o = result.plan, result.options
    return {"kind": "simulation", "name": plan.name or "",
            "model": model_name(result.model.path),
            "control_period": repr(o.control_period), "physics_step": repr(o.physics_step),
            "disabled": ",".join(sorted(o.disable)),
            "seed": "" if o.seed is None else str(o.seed),
            "source": os.path.basename(plan.source) if plan.source else ""}


def write_start(log: LogWriter, result: SimResult) -> None:
    """What a simulation log holds from its start: metadata, the plan, the robot, the
    terrain."""
    log.metadata("hubowalk", simulation_metadata(result))
    attach_plan_source(log, result.plan)
    write_robot(log, result.model)
    write_terrain(log, result)


def step_messages(result: SimResult) -> list[tuple[int, dict]]:
    """(log time ns, message) of ``/plan/steps``, the schedule's times moved to the
    simulation clock (the first tick that reached them: landing holds included).

    In a simulation a step's message is logged at its landing ``t2`` (a plan file logs it at
    its lift-off ``t1``): only then are all its times on the simulation clock known, so that a
    log written as the run goes holds the same message, in time order."""
    L = result.log
    t = L["t"][:, 0]
    if len(t) == 0:
        return []
    sched = L["sched"][:, 0]
    out = []
    for r in result.records:
        msg = step_message(r)
        for key in ("t1", "t2", "t0"):
            if key in msg:
                k = min(int(np.searchsorted(sched, msg[key] - 1e-9)), len(t) - 1)
                msg[key] = float(t[k] + (msg[key] - sched[k]))
        msg["timestamp"] = stamp(seconds_to_ns(msg["t2"]))
        out.append((seconds_to_ns(msg["t2"]), msg))
    return out


def reference_zmp(model, t: np.ndarray, ref: np.ndarray, pm=None,
                  dt: float | None = None) -> np.ndarray:
    """ZMP (N, 2) of the references as executed, t (N,) s, ref (N, 12): joints by the leg
    kinematics, ZMP by Pinocchio over the sampled motion (central differences of the
    samples; NaN at the ends, and where a controller moved the references, a hold or a foot
    sent lower, so that the second difference is no acceleration: more than 0.4 m from the
    pelvis)."""
    from .joints import solve_joints
    from .zmp import PinocchioModel, zmp_from_configurations

    n = len(t)
    z = np.full((n, 2), np.nan)
    if n < 3:
        return z
    pm = pm or PinocchioModel(model)
    q = pm.q(solve_joints(model, t, ref, strict=False).qpos())
    dt = dt or float(np.median(np.diff(t)))         # the sample spacing (s)
    z[1:-1] = zmp_from_configurations(pm, q[:-2], q[1:-1], q[2:], dt)
    far = np.hypot(z[:, 0] - ref[:, PELVIS], z[:, 1] - ref[:, PELVIS + 1]) > 0.4
    z[far] = np.nan
    return z


def write_rows_range(log: LogWriter, result: SimResult, a: int, b: int,
                     frames: BodyFrames | None = None, tf_rate: float | None = None,
                     pm: PinocchioModel | None = None) -> None:
    """The per-tick topics for log rows ``a:b``."""
    L = result.log
    t = L["t"][a:b, 0]
    if len(t) == 0:
        return
    ref = L["ref"][a:b]
    for topic, base in (("/plan/pelvis", PELVIS), ("/plan/ankle/left", LEFT),
                        ("/plan/ankle/right", RIGHT)):
        write_poses(log, topic, t, ref[:, base:base + 3], ref[:, base + 3])
    # the planned ZMP of these references: one sample either side for the differences
    lo, hi = max(a - 1, 0), min(b + 1, result.log.n)
    zr = reference_zmp(result.model, L["t"][lo:hi, 0], L["ref"][lo:hi], pm,
                       dt=result.options.control_period)
    zr = zr[a - lo:len(zr) - (hi - b)]
    _rows(log, "/plan/zmp", "hubowalk.Zmp", t, {"x": zr[:, 0], "y": zr[:, 1]},
          "ZMP of the references as executed (m, world), from multibody dynamics")
    pel = L["pelvis"][a:b]
    _rows(log, "/sim/pelvis", "hubowalk.SimPelvis", t,
          dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), pel.T)),
          "Measured pelvis point (m, world) and orientation (rad)")
    for side in ("left", "right"):
        p = L[f"ankle_{side}"][a:b]
        _rows(log, f"/sim/ankle/{side}", "hubowalk.SimAnkle", t, dict(zip("xyz", p.T)),
              "Measured ankle point (m, world)")
    write_joint_states(log, "/sim/joints", t, list(result.joint_names), L["jpos"][a:b],
                       L["jvel"][a:b], L["jeff"][a:b])
    write_joint_states(log, "/sim/command", t, list(result.actuator_names), L["cmd"][a:b])
    ns = to_ns(t)
    for side in ("left", "right"):
        cid = log.channel(f"/sim/ft/{side}", WRENCH_SCHEMA)
        ft = L[f"ft_{side}"][a:b]
        log.add(cid, ns, [x.encode() for x in _nested(t, {"force": (["x", "y", "z"], ft[:, :3]),
                                                        "torque": (["x", "y", "z"], ft[:, 3:])})])
    z = L["zmp"][a:b]
    _rows(log, "/sim/zmp", "hubowalk.Zmp", t, {"x": z[:, 0], "y": z[:, 1], "margin": z[:, 2]},
          "ZMP from the ankle F/T sensors (m, world; the fields are absent while no foot is "
          "loaded); margin: inside the polygon of the loaded soles")
    imu = L["imu"][a:b]
    _rows(log, "/sim/imu", "hubowalk.Imu", t,
          dict(zip(("gyro.x", "gyro.y", "gyro.z", "accel.x", "accel.y", "accel.z"), imu.T)),
          "Torso IMU: rate gyro (rad/s), accelerometer (m/s^2)")
    c = L["ctrl"][a:b]
    off = L["zmpoff"][a:b]
    _rows(log, "/sim/controllers", "hubowalk.Controllers", t, dict(zip((
        "damping.left.roll", "damping.left.pitch", "damping.right.roll", "damping.right.pitch",
        "landing.left.roll", "landing.left.pitch", "landing.right.roll", "landing.right.pitch",
        "landing_hold", "zmp_active"), c.T)) | {"zmp.dx": off[:, 0], "zmp.dy": off[:, 1]},
        "What the controllers add: ankle angle offsets (rad), landing hold (1 while holding), "
        "ZMP controller activity and pelvis offset (m)")
    model = result.model
    write_tf(log, model, t, L["qpos"][a:b, :model.mj.nq], frames=frames, rate=tf_rate)


def write_events(log: LogWriter, events) -> None:
    """``/sim/events`` (hubowalk.Event) and the same as ``foxglove.Log`` lines on ``/log``."""
    from foxglove.messages import Log, LogLevel, Timestamp

    from .mcaplog import foxglove_schema

    cid = log.channel("/sim/events", EVENT_SCHEMA)
    lid = log.channel("/log", foxglove_schema("Log"))
    for e in events:
        ns = seconds_to_ns(e.t)
        log.write_json(cid, ns, {"timestamp": stamp(ns), "kind": e.kind, "step": e.step,
                                 "detail": e.detail})
        level = LogLevel.Error if e.kind == "fall" else LogLevel.Info
        log.write(lid, ns, Log(timestamp=Timestamp(sec=ns // 10**9, nsec=ns % 10**9),
                               level=level, message=f"{e.kind} (step {e.step}): {e.detail}",
                               name="hubowalk.simulate").encode())


def write_steps(log: LogWriter, steps: list[tuple[int, dict]]) -> None:
    cid = log.channel("/plan/steps", STEP_SCHEMA)
    for ns, msg in steps:
        log.write_json(cid, ns, msg)


def write_simulation(log: LogWriter, result: SimResult, tf_rate: float | None = None) -> None:
    """Every topic of a simulation log."""
    if result.log.n == 0:
        return
    write_start(log, result)
    write_steps(log, step_messages(result))
    write_rows_range(log, result, 0, result.log.n, tf_rate=tf_rate)
    write_events(log, result.events)
    log.metadata("hubowalk.result", {"fell": str(result.fell).lower(),
                                     "interrupted": str(result.interrupted).lower()})


class SimStream:
    """A simulation log written as the run goes: what a killed process leaves is readable.

    The simulator calls :meth:`append` every second or so of simulated time with the result
    so far and the log rows that are new (``result.log`` rows ``row_start:row_end``), and
    :meth:`close` at the end. Each append writes those rows' messages (the last row is kept
    for the next append: the planned ZMP needs its neighbour), the events and the steps the
    run has reached, in log-time order, ends the chunk and syncs the file: a kill -9 or a power
    cut loses at most what came after the last append. The partial file is
    ``OUT.mcap.partial`` (:func:`hubowalk.mcaplog.partial_path`); ``close`` renames it to
    ``OUT.mcap``. Same messages as :func:`write_simulation`, given the same rows (a value the
    log fills in only after the run, such as ``/sim/zmp``'s margin if computed at the end, is
    missing from the rows appended before it).

    From the simulator loop, every ~1 s of simulated time::

        stream = SimStream(output)
        ...
        so_far = SimResult(..., log=recorder.log, events=events, records=tuple(gen.records))
        stream.append(so_far, last_end, recorder.log.n)
        last_end = recorder.log.n
        ...
        stream.close(result)            # or stream.close(keep=False) to throw it away

    Args:
        path: the output file.
        tf_rate: samples per second of /tf (None: every row).
    """

    def __init__(self, path: str | os.PathLike, tf_rate: float | None = None) -> None:
        self.log = LogWriter(path, stale="refuse")
        self.tf_rate = tf_rate
        self._started = False
        self._row = 0           # rows written: 0.._row
        self._events = 0
        self._steps = 0
        self._frames: BodyFrames | None = None
        self._pm: PinocchioModel | None = None
        self._streaming_more = True      # False in close: the run is over

    @property
    def partial_path(self) -> str:
        return self.log.partial_path

    def _start(self, result: SimResult) -> None:
        from .mcaplog import STREAM_MARK
        from .zmp import PinocchioModel

        # first: what marks this partial file as one to keep for `hubowalk recover`
        self.log.metadata(STREAM_MARK, {"partial": os.path.basename(self.log.partial_path),
                                        "flush": "every append (about 1 s of simulation)"})
        write_start(self.log, result)
        self._frames = BodyFrames(result.model)
        self._pm = PinocchioModel(result.model)
        self._started = True

    def _write(self, result: SimResult, end: int) -> None:
        if end > self._row:
            write_rows_range(self.log, result, self._row, end, frames=self._frames,
                             tf_rate=self.tf_rate, pm=self._pm)
            self._row = end
        # the steps whose landing the schedule has reached (their times are known), and
        # the new events
        L = result.log
        sched_now = float(L["sched"][self._row - 1, 0]) if self._row else -1.0
        done = end == L.n and not self._streaming_more
        reached = [r for r in result.records if r.t2 <= sched_now + 1e-9 or done]
        if len(reached) > self._steps:
            steps = step_messages(result)[self._steps:len(reached)]
            write_steps(self.log, steps)
            self._steps = len(reached)
        # the events up to the last row written (a later one waits for its rows)
        t_now = float(L["t"][self._row - 1, 0]) if self._row else -1.0
        new = [e for e in result.events[self._events:] if e.t <= t_now + 1e-9 or done]
        if new:
            write_events(self.log, new)
            self._events += len(new)

    def append(self, result: SimResult, row_start: int, row_end: int) -> None:
        """Write rows up to ``row_end`` (all but the last: it waits for its neighbour), and
        push them to the disk. ``row_start`` is where the caller's new rows begin (checked:
        every row is written once, in order)."""
        if row_start > self._row + 1:
            raise ValueError(f"rows {self._row}..{row_start} were never appended")
        if not self._started:
            if result.log.n == 0:
                return
            self._start(result)
        self._write(result, max(self._row, row_end - 1))
        self.log.sync()

    def close(self, result: SimResult | None = None, keep: bool = True) -> None:
        """Write what is left of ``result`` and the verdict, and publish the file (``keep``),
        or throw it away."""
        if keep and result is not None and result.log.n:
            if not self._started:
                self._start(result)
            self._streaming_more = False
            self._write(result, result.log.n)
            self.log.metadata("hubowalk.result", {"fell": str(result.fell).lower(),
                                                  "interrupted": str(result.interrupted).lower()})
        self.log.close(keep=keep and self._started)
