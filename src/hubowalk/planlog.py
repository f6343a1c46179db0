"""Writing a planned walk to MCAP: the ``/plan/*`` topics of docs/interfaces.md."""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from .gait import LEFT, PELVIS, RIGHT, StepRecord, Trajectory
from .joints import JointTrajectory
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
from .model import RobotModel
from .plan import Plan

STEP_SCHEMA = json_schema("hubowalk.Step", {
    "timestamp": _TIME, "index": {"type": "integer"},
    "swing": {"type": "string", "enum": ["left", "right"]},
    "t1": {"type": "number", "description": "lift-off (s)"},
    "t2": {"type": "number", "description": "landing (s)"},
    "t0": {"type": "number", "description": "swing ankle passes the support ankle (s); "
           "absent when it does not"},
    "b": {"type": "number"}, "f": {"type": "number"}, "period": {"type": "number"},
    "dsp_ratio": {"type": "number"}, "sway": {"type": "number"}, "side": {"type": "number"},
    "turn": {"type": "number", "description": "radians"}, "lift": {"type": "number"},
    "alpha": {"type": "number"}, "beta": {"type": "number"},
    "sway_velocity": {"type": "number"},
    "landing": {"type": "object", "properties": {k: {"type": "number"} for k in
                                                  ("x", "y", "yaw")}},
}, "One step of a walk as generated: timing and the paper's quantities (SI)")


def step_message(r: StepRecord) -> dict[str, Any]:
    """The ``/plan/steps`` message of one step, fields in the CSV's column order."""
    s = r.step
    msg = {
        "timestamp": stamp(seconds_to_ns(r.t1)), "index": r.index, "swing": r.swing,
        "t1": r.t1, "t2": r.t2, "t0": r.t0, "b": r.b, "f": r.f, "period": s.period,
        "dsp_ratio": s.dsp_ratio, "sway": s.sway, "side": s.side, "turn": s.turn,
        "lift": s.lift, "alpha": s.alpha, "beta": s.beta, "sway_velocity": s.sway_velocity,
        "landing": {"x": r.landing[0], "y": r.landing[1], "yaw": r.landing[2]},
    }
    if msg["t0"] is None:      # no crossing: left out (the schema's t0 is a number)
        del msg["t0"]
    return msg


def write_trajectory(log: LogWriter, traj: Trajectory, prefix: str = "/plan") -> None:
    """Pelvis and ankle poses, and the steps, under ``prefix``."""
    t = traj.t
    for topic, base in ((f"{prefix}/pelvis", PELVIS), (f"{prefix}/ankle/left", LEFT),
                        (f"{prefix}/ankle/right", RIGHT)):
        write_poses(log, topic, t, traj.pos[:, base:base + 3], traj.pos[:, base + 3])
    cid = log.channel(f"{prefix}/steps", STEP_SCHEMA)
    for r in traj.steps:
        log.write_json(cid, seconds_to_ns(r.t1), step_message(r))


#: samples a plan's topics are encoded and written together (:func:`write_plan`)
WINDOW = 8192


def write_plan(log: LogWriter, model: RobotModel, traj: Trajectory, joints: JointTrajectory,
               zmp: np.ndarray, margin: np.ndarray, tf_rate: float | None) -> None:
    """Every topic of a plan file: ``/robot_description`` and ``/scene``, the ``/plan/*``
    topics at every sample (``zmp`` (N, 2), ``margin`` (N,)), ``/tf`` at ``tf_rate`` Hz.

    The same messages as :func:`write_trajectory`, :func:`write_joints`, :func:`write_zmp`
    and :func:`hubowalk.robotviz.write_tf` of the whole walk, in the same order, but encoded
    and handed to the writer :data:`WINDOW` samples at a time (each window flushed before
    the next is encoded): the encoded messages of a 2-minute walk at 1 kHz are 104 MB, and
    holding them all until the end costs more in fresh memory (page faults) than encoding
    them does.
    """
    from .robotviz import BodyFrames, sample_rate, write_robot, write_tf

    write_robot(log, model)
    t = traj.t
    n = len(t)
    tf = sample_rate(t, tf_rate)                               # (K,) indices of /tf's samples
    frames = BodyFrames(model)
    steps_t = np.array([seconds_to_ns(r.t1) for r in traj.steps], dtype=np.int64)
    ns = to_ns(t)
    steps_cid = None
    for s in range(0, max(n, 1), WINDOW):
        e = min(n, s + WINDOW)
        last = e >= n
        for topic, base in (("/plan/pelvis", PELVIS), ("/plan/ankle/left", LEFT),
                            ("/plan/ankle/right", RIGHT)):
            write_poses(log, topic, t[s:e], traj.pos[s:e, base:base + 3],
                        traj.pos[s:e, base + 3])
        if steps_cid is None:
            steps_cid = log.channel("/plan/steps", STEP_SCHEMA)
        # the steps that start before the next window's first sample (all of them: the last)
        lo = 0 if s == 0 else ns[s]
        mine = (steps_t >= lo) & (steps_t < ns[e]) if not last else steps_t >= lo
        for r in (traj.steps[i] for i in np.flatnonzero(mine).tolist()):
            log.write_json(steps_cid, seconds_to_ns(r.t1), step_message(r))
        write_joints(log, "/plan/joints", t[s:e], joints.names, joints.q[s:e])
        write_zmp(log, "/plan/zmp", t[s:e], zmp[s:e], margin[s:e])
        k = tf[(tf >= s) & (tf < e)] if not last else tf[tf >= s]
        write_tf(log, model, t[k], np.concatenate(
            [joints.root_pos[k], joints.root_quat[k], joints.q[k]], axis=1), frames=frames)
        if not last:
            log.flush(before_ns=int(ns[e]))


def write_joints(log: LogWriter, topic: str, t: np.ndarray, names, q: np.ndarray) -> None:
    """``foxglove.JointStates``: the position of every joint, radians (``/plan/joints``)."""
    write_joint_states(log, topic, t, list(names), q)


def write_zmp(log: LogWriter, topic: str, t: np.ndarray, zmp: np.ndarray,
              margin: np.ndarray | None = None) -> None:
    """ZMP x, y (m, world) and, when given, its margin to the support polygon (m)."""
    cols = {"x": zmp[:, 0], "y": zmp[:, 1]}
    if margin is not None:
        cols["margin"] = margin
    write_rows(log, topic, "hubowalk.Zmp", t, cols,
               "Zero-moment point on the ground (m, world); margin: its distance inside the "
               "support polygon (negative: outside)")


def plan_metadata(plan: Plan, rate: float, model_path: str | None = None) -> dict[str, str]:
    """The ``hubowalk`` metadata record of a plan file; ``model_path``: the model the file was
    made with (default: the plan's)."""
    return {"kind": "plan", "name": plan.name or "", "rate": repr(float(rate)),
            "steps": str(len(plan.steps)), "model": model_name(model_path or plan.model),
            "source": os.path.basename(plan.source) if plan.source else ""}


def model_name(spec: str | None) -> str:
    """The model as the metadata names it: ``khr3``, or the file's name (never a path of the
    machine that wrote the file)."""
    from .model import builtin_path

    if not spec or spec == "khr3":
        return "khr3"
    try:
        if os.path.samefile(str(spec), builtin_path()):
            return "khr3"
    except OSError:
        pass
    return os.path.basename(str(spec))


def attach_plan_source(log: LogWriter, plan: Plan) -> None:
    """Keep the plan's YAML in the file, so the file says what made it."""
    if plan.source and os.path.isfile(plan.source):
        with open(plan.source, "rb") as fh:
            log.attachment(os.path.basename(plan.source), "application/yaml", fh.read())


def summary(traj: Trajectory) -> dict[str, float]:
    """Steps, duration (s), distance (m), mean speed (m/s and km/h)."""
    dist = traj.distance()
    dur = traj.duration
    return {"steps": float(len(traj.steps)), "duration": dur, "distance": dist,
            "speed": dist / dur if dur > 0 else math.nan,
            "speed_kmh": 3.6 * dist / dur if dur > 0 else math.nan}


def pelvis_reversal(traj: Trajectory) -> float:
    """Largest backward pelvis motion along the walking heading, in a walk whose strides are
    all >= 0 (m); 0 for other walks."""
    if not traj.steps or any(r.f < 0 for r in traj.steps):
        return 0.0
    yaw = traj.pos[:, PELVIS + 3]
    v = traj.vel[:, PELVIS] * np.cos(yaw) + traj.vel[:, PELVIS + 1] * np.sin(yaw)
    dt = np.diff(traj.t)
    back = np.minimum(v[:-1], 0.0) * dt
    return float(-back.sum()) if back.size else 0.0
