"""Writing a simulation to MCAP: the ``/sim/*`` topics of INTERFACES.md, the executed
references under ``/plan/*``, and the robot and terrain for Foxglove."""

from __future__ import annotations

import json
import os

import numpy as np

from .gait import LEFT, PELVIS, RIGHT
from .mcaplog import LogWriter, hubowalk_schema, seconds_to_ns, stamp, write_poses, write_rows
from .planlog import STEP_SCHEMA, attach_plan_source, step_message
from .robotviz import SCENE_SCHEMA, write_robot, write_tf
from .simulate import SimResult

EVENT_SCHEMA = hubowalk_schema("hubowalk.Event", {
    "kind": {"type": "string"}, "step": {"type": "integer"}, "detail": {"type": "string"}},
    "Something that happened in a simulation (landing_hold_start, landing_hold_end, "
    "landing_hold_timeout, fall, interrupted)")


#: significant digits of the simulation's numbers (nanometres on metres, and 3x faster to
#: write than the exact repr a plan uses)
DIGITS = 10


def _rows(*args, **kw) -> None:
    write_rows(*args, digits=DIGITS, **kw)


def _nested(t: np.ndarray, groups: dict[str, tuple[list[str], np.ndarray]]) -> list[str]:
    """JSON texts ``{"timestamp":..,"g1":{"n1":v,..},..}`` for each row."""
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
    """The bumps and pits as boxes in the world frame (``/terrain``)."""
    entities = []
    for i, b in enumerate(result.terrain):
        h = abs(b.height)
        z = b.height / 2 if b.height > 0 else -h / 2
        color = {"r": 0.6, "g": 0.5, "b": 0.3, "a": 0.9} if b.height > 0 else \
            {"r": 0.15, "g": 0.1, "b": 0.1, "a": 0.9}
        entities.append({"timestamp": {"sec": 0, "nsec": 0}, "frame_id": "world",
                         "id": f"bump{i}", "lifetime": {"sec": 0, "nsec": 0},
                         "frame_locked": False, "metadata": [], "arrows": [],
                         "cubes": [{"pose": {"position": {"x": b.x, "y": b.y, "z": z},
                                             "orientation": {"x": 0, "y": 0, "z": 0, "w": 1}},
                                    "size": {"x": b.length, "y": b.width, "z": h},
                                    "color": color}],
                         "spheres": [], "cylinders": [], "lines": [], "triangles": [],
                         "texts": [], "models": []})
    cid = log.channel("/terrain", "foxglove.SceneUpdate", SCENE_SCHEMA)
    log.write(cid, 0, json.dumps({"deletions": [], "entities": entities}))


def write_simulation(log: LogWriter, result: SimResult) -> None:
    """Every topic of a simulation log."""
    L = result.log
    t = L["t"][:, 0]
    if len(t) == 0:
        return
    plan, model = result.plan, result.model
    log.metadata("hubowalk", {
        "kind": "simulation", "name": plan.name or "", "model": model.path,
        "control_period": repr(result.options.control_period),
        "physics_step": repr(result.options.physics_step),
        "disabled": ",".join(sorted(result.options.disable)),
        "seed": "" if result.options.seed is None else str(result.options.seed),
        "fell": str(result.fell).lower(), "interrupted": str(result.interrupted).lower(),
        "source": os.path.basename(plan.source) if plan.source else ""})
    attach_plan_source(log, plan)
    # the references as executed (schedule holds included), on the simulation clock
    ref = L["ref"]
    for topic, base in (("/plan/pelvis", PELVIS), ("/plan/ankle/left", LEFT),
                        ("/plan/ankle/right", RIGHT)):
        write_poses(log, topic, t, ref[:, base:base + 3], ref[:, base + 3], digits=DIGITS)
    sched = L["sched"][:, 0]
    cid = log.channel("/plan/steps", "hubowalk.Step", STEP_SCHEMA)
    for r in result.records:
        msg = step_message(r)
        # schedule times to the simulation clock: the first tick that reached them
        for key in ("t1", "t2", "t0"):
            if msg[key] is not None:
                k = min(int(np.searchsorted(sched, msg[key] - 1e-9)), len(t) - 1)
                msg[key] = float(t[k] + (msg[key] - sched[k]))
        msg["timestamp"] = stamp(seconds_to_ns(msg["t1"]))
        log.write_json(cid, seconds_to_ns(msg["t1"]), msg)

    pel = L["pelvis"]
    _rows(log, "/sim/pelvis", "hubowalk.SimPelvis", t,
               dict(zip(("x", "y", "z", "roll", "pitch", "yaw"), pel.T)),
               "Measured pelvis point (m, world) and orientation (rad)")
    for side in ("left", "right"):
        a = L[f"ankle_{side}"]
        _rows(log, f"/sim/ankle/{side}", "hubowalk.SimAnkle", t,
                   dict(zip("xyz", a.T)), "Measured ankle point (m, world)")
    names = list(result.joint_names)
    cid = log.channel("/sim/joints", "hubowalk.JointState", hubowalk_schema(
        "hubowalk.JointState", {g: {"type": "object"} for g in ("position", "velocity",
                                                                 "effort")},
        "Measured joint states: position (rad), velocity (rad/s), effort (N m)"))
    ns = np.round(t * 1e9).astype(np.int64)
    log.write_many(cid, ns, _nested(t, {"position": (names, L["jpos"]),
                                        "velocity": (names, L["jvel"]),
                                        "effort": (names, L["jeff"])}))
    _rows(log, "/sim/command", "hubowalk.JointPositions", t,
               {n: L["cmd"][:, i] for i, n in enumerate(result.actuator_names)},
               "Joint position commands after the controllers (rad)")
    for side in ("left", "right"):
        cid = log.channel(f"/sim/ft/{side}", "hubowalk.Wrench", hubowalk_schema(
            "hubowalk.Wrench", {"force": {"type": "object"}, "torque": {"type": "object"}},
            "The ground's wrench on the foot at the F/T sensor, sensor frame "
            "(force N, torque N m; force.z > 0 when the foot is loaded)"))
        ft = L[f"ft_{side}"]
        log.write_many(cid, ns, _nested(t, {"force": (["x", "y", "z"], ft[:, :3]),
                                            "torque": (["x", "y", "z"], ft[:, 3:])}))
    z = L["zmp"]
    _rows(log, "/sim/zmp", "hubowalk.Zmp", t, {"x": z[:, 0], "y": z[:, 1],
                                                    "margin": z[:, 2]},
               "ZMP from the ankle F/T sensors (m, world; empty when no foot is loaded); "
               "margin: inside the polygon of the loaded soles")
    imu = L["imu"]
    _rows(log, "/sim/imu", "hubowalk.Imu", t,
               dict(zip(("gyro.x", "gyro.y", "gyro.z", "accel.x", "accel.y", "accel.z"),
                        imu.T)), "Torso IMU: rate gyro (rad/s), accelerometer (m/s^2)")
    c = L["ctrl"]
    _rows(log, "/sim/controllers", "hubowalk.Controllers", t, dict(zip((
        "damping.left.roll", "damping.left.pitch", "damping.right.roll", "damping.right.pitch",
        "landing.left.roll", "landing.left.pitch", "landing.right.roll", "landing.right.pitch",
        "landing_hold", "zmp_active"), c.T)) | {"zmp.dx": L["zmpoff"][:, 0],
                                               "zmp.dy": L["zmpoff"][:, 1]},
        "What the controllers add: ankle angle offsets (rad), landing hold (1 while holding), "
        "ZMP controller activity and pelvis offset (m)")
    cid = log.channel("/sim/events", "hubowalk.Event", EVENT_SCHEMA)
    for e in result.events:
        log.write_json(cid, seconds_to_ns(e.t), {"timestamp": stamp(seconds_to_ns(e.t)),
                                                 "kind": e.kind, "step": e.step,
                                                 "detail": e.detail})
    write_robot(log, model)
    write_terrain(log, result)
    write_tf(log, model, t, L["qpos"][:, :model.mj.nq], digits=DIGITS)
