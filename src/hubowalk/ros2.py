"""A hubowalk log as a ROS 2 bag: ``hubowalk export ros2 IN.mcap -o OUT.mcap``.

The output is a rosbag2 storage file (MCAP, profile ``ros2``, CDR messages with ``ros2msg``
schemas) written by the ``rosbags`` package's rosbag2 writer with its ROS 2 Humble type
store; ``ros2 bag`` and ``rosbags`` read it. What maps to what (:data:`MAPPING`):

==============================================  =========================================
hubowalk topic                                   ROS 2 type
==============================================  =========================================
/plan/joints, /sim/joints, /sim/command          sensor_msgs/msg/JointState
/plan/pelvis, /plan/ankle/*, /sim/pelvis         geometry_msgs/msg/PoseStamped (world)
/sim/ankle/*, /plan/zmp, /sim/zmp                geometry_msgs/msg/PointStamped (world)
/sim/ft/*                                        geometry_msgs/msg/WrenchStamped (sensor)
/sim/imu                                         sensor_msgs/msg/Imu (no orientation)
/tf (moving joints), /tf_static (fixed ones)     tf2_msgs/msg/TFMessage
/robot_description                               std_msgs/msg/String (transient local)
/log                                             rcl_interfaces/msg/Log
/scene, /terrain                                 visualization_msgs/msg/MarkerArray (latched)
/plan/steps, /sim/events, /sim/controllers       std_msgs/msg/String holding JSON
==============================================  =========================================

A ``foxglove.SceneUpdate`` (/scene: the robot's geoms locked to their bodies' frames;
/terrain: the bumps and pits in the world) becomes one ``visualization_msgs/msg/MarkerArray``:
every primitive of an entity a ``Marker`` (``ns`` the entity's id, ``id`` the primitive's
number in it, ``header.frame_id`` the entity's frame, its ``frame_locked`` and lifetime):
cubes as ``CUBE``, spheres as ``SPHERE``, cylinders as ``CYLINDER`` (the same sizes: full
extents, diameters and height), lines as ``LINE_STRIP`` / ``LINE_LIST`` (a loop closed by
repeating its first point), triangles as ``TRIANGLE_LIST``, texts as ``TEXT_VIEW_FACING``;
a deletion as ``DELETE`` of each marker of the entity it names (or ``DELETEALL``). Arrows,
models and cones (a cylinder whose ends differ in size), which hubowalk never writes, have no
exact marker and are left out. The ZMP's margin is left out of its PointStamped (it is in the
hubowalk file and its CSV).
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np

from .errors import HubowalkError, LogError
from .mcaplog import TopicData, publish, read_topics
from .rotations import rpy_quat_wxyz

MAPPING: dict[str, str] = {
    "/plan/joints": "sensor_msgs/msg/JointState", "/sim/joints": "sensor_msgs/msg/JointState",
    "/sim/command": "sensor_msgs/msg/JointState",
    "/plan/pelvis": "geometry_msgs/msg/PoseStamped",
    "/plan/ankle/left": "geometry_msgs/msg/PoseStamped",
    "/plan/ankle/right": "geometry_msgs/msg/PoseStamped",
    "/sim/pelvis": "geometry_msgs/msg/PoseStamped",
    "/sim/ankle/left": "geometry_msgs/msg/PointStamped",
    "/sim/ankle/right": "geometry_msgs/msg/PointStamped",
    "/plan/zmp": "geometry_msgs/msg/PointStamped", "/sim/zmp": "geometry_msgs/msg/PointStamped",
    "/sim/ft/left": "geometry_msgs/msg/WrenchStamped",
    "/sim/ft/right": "geometry_msgs/msg/WrenchStamped",
    "/sim/imu": "sensor_msgs/msg/Imu",
    "/tf": "tf2_msgs/msg/TFMessage",
    "/robot_description": "std_msgs/msg/String",
    "/log": "rcl_interfaces/msg/Log",
    "/plan/steps": "std_msgs/msg/String", "/sim/events": "std_msgs/msg/String",
    "/sim/controllers": "std_msgs/msg/String",
    "/scene": "visualization_msgs/msg/MarkerArray",
    "/terrain": "visualization_msgs/msg/MarkerArray",
}
#: topics written once that a late subscriber must still get (transient local durability)
LATCHED = ("/robot_description", "/scene", "/terrain")


class Ros2ExportError(HubowalkError):
    """The export cannot run (the rosbags package is missing, the output cannot be written)."""


class _Bag:
    """The rosbags writer, its type store and connections."""

    def __init__(self, directory: str) -> None:
        from rosbags.rosbag2 import StoragePlugin, Writer
        from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
        from rosbags.typesys import Stores, get_typestore

        self.ts = get_typestore(Stores.ROS2_HUMBLE)
        self.T = self.ts.types
        self.writer = Writer(directory, version=9, storage_plugin=StoragePlugin.MCAP)
        self.writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
        self.writer.open()
        self.connections: dict[str, Any] = {}
        self.rows: list[tuple[int, int, str, bytes]] = []   # time, order, topic, data

    def connect(self, topic: str, msgtype: str, latched: bool = False) -> None:
        from rosbags.interfaces import (
            Qos,
            QosDurability,
            QosHistory,
            QosLiveliness,
            QosReliability,
            QosTime,
        )

        qos = []
        if latched:
            zero = QosTime(0, 0)
            qos = [Qos(QosHistory.KEEP_LAST, 1, QosReliability.RELIABLE,
                       QosDurability.TRANSIENT_LOCAL, zero, zero, QosLiveliness.AUTOMATIC,
                       zero, False)]
        self.connections[topic] = (self.writer.add_connection(
            topic, msgtype, typestore=self.ts, offered_qos_profiles=qos), msgtype)

    def add(self, topic: str, t_ns: int, msg: Any) -> None:
        conn, msgtype = self.connections[topic]
        self.rows.append((int(t_ns), len(self.rows), topic,
                          bytes(self.ts.serialize_cdr(msg, msgtype))))

    def close(self) -> None:
        for t_ns, _, topic, data in sorted(self.rows):
            self.writer.write(self.connections[topic][0], t_ns, data)
        self.writer.close()

    # ------------------------------------------------------------- message builders
    def header(self, t_ns: int, frame: str) -> Any:
        return self.T["std_msgs/msg/Header"](
            stamp=self.T["builtin_interfaces/msg/Time"](sec=int(t_ns // 10**9),
                                                        nanosec=int(t_ns % 10**9)),
            frame_id=frame)

    def vec(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Vector3"](x=float(x), y=float(y), z=float(z))

    def point(self, x: float, y: float, z: float) -> Any:
        return self.T["geometry_msgs/msg/Point"](x=float(x), y=float(y), z=float(z))

    def quat(self, x: float, y: float, z: float, w: float) -> Any:
        return self.T["geometry_msgs/msg/Quaternion"](x=float(x), y=float(y), z=float(z),
                                                      w=float(w))

    def string(self, text: str) -> Any:
        return self.T["std_msgs/msg/String"](data=text)


def _rpy_quat(roll: float, pitch: float, yaw: float) -> tuple[float, float, float, float]:
    """(x, y, z, w) of R = Rz(yaw) Ry(pitch) Rx(roll) (ROS's order)."""
    w, x, y, z = (float(v) for v in rpy_quat_wxyz(roll, pitch, yaw))
    return x, y, z, w


def _fixed_children(urdf_text: str) -> set[str]:
    try:
        root = ET.fromstring(urdf_text)
    except ET.ParseError:
        return set()
    children = [j.find("child") for j in root.iter("joint") if j.get("type") == "fixed"]
    links = [c.get("link") for c in children if c is not None]
    return {link for link in links if link is not None}


def _ns(data: TopicData) -> list[int]:
    return np.round(data.t * 1e9).astype(np.int64).tolist()


def _f(v: Any) -> float:
    return math.nan if v is None else float(v)


def _export_topic(bag: _Bag, topic: str, data: TopicData, static: set[str]) -> None:
    T, kind = bag.T, MAPPING[topic]
    times = _ns(data)
    if kind == "sensor_msgs/msg/JointState":
        for t, m in zip(times, data.messages):
            if "joints" in m:       # foxglove.JointStates
                js = m["joints"]
                names = [j["name"] for j in js]
                pos = [_f(j.get("position")) for j in js]
                vel = [_f(j["velocity"]) for j in js if j.get("velocity") is not None]
                eff = [_f(j["effort"]) for j in js if j.get("effort") is not None]
            else:                   # one field per joint (or position/velocity/effort groups)
                if "position" in m and isinstance(m["position"], dict):
                    names = list(m["position"])
                    pos = [_f(m["position"][n]) for n in names]
                    vel = [_f(m.get("velocity", {}).get(n)) for n in names]
                    eff = [_f(m.get("effort", {}).get(n)) for n in names]
                else:
                    names = [k for k in m if k != "timestamp"]
                    pos, vel, eff = [_f(m[n]) for n in names], [], []
            bag.add(topic, t, T[kind](header=bag.header(t, ""), name=names,
                                      position=np.array(pos, dtype=np.float64),
                                      velocity=np.array(vel, dtype=np.float64),
                                      effort=np.array(eff, dtype=np.float64)))
    elif kind == "geometry_msgs/msg/PoseStamped":
        for t, m in zip(times, data.messages):
            if "pose" in m:
                p, o = m["pose"]["position"], m["pose"]["orientation"]
                xyz, q = (p["x"], p["y"], p["z"]), (o["x"], o["y"], o["z"], o["w"])
            else:                   # measured pelvis: x y z roll pitch yaw
                xyz = (_f(m.get("x")), _f(m.get("y")), _f(m.get("z")))
                q = _rpy_quat(_f(m.get("roll")), _f(m.get("pitch")), _f(m.get("yaw")))
            bag.add(topic, t, T[kind](header=bag.header(t, "world"), pose=T[
                "geometry_msgs/msg/Pose"](position=bag.point(*xyz), orientation=bag.quat(*q))))
    elif kind == "geometry_msgs/msg/PointStamped":
        for t, m in zip(times, data.messages):
            z = _f(m.get("z")) if "z" in m else 0.0
            bag.add(topic, t, T[kind](header=bag.header(t, "world"),
                                      point=bag.point(_f(m.get("x")), _f(m.get("y")), z)))
    elif kind == "geometry_msgs/msg/WrenchStamped":
        frame = f"{topic.rsplit('/', 1)[1]}_ft"
        for t, m in zip(times, data.messages):
            f, tq = m["force"], m["torque"]
            bag.add(topic, t, T[kind](header=bag.header(t, frame), wrench=T[
                "geometry_msgs/msg/Wrench"](force=bag.vec(f["x"], f["y"], f["z"]),
                                            torque=bag.vec(tq["x"], tq["y"], tq["z"]))))
    elif kind == "sensor_msgs/msg/Imu":
        unknown = np.zeros(9)
        no_orientation = np.zeros(9)
        no_orientation[0] = -1.0           # REP 145: orientation not measured
        for t, m in zip(times, data.messages):
            bag.add(topic, t, T[kind](
                header=bag.header(t, "imu"), orientation=bag.quat(0, 0, 0, 1),
                orientation_covariance=no_orientation,
                angular_velocity=bag.vec(m["gyro.x"], m["gyro.y"], m["gyro.z"]),
                angular_velocity_covariance=unknown,
                linear_acceleration=bag.vec(m["accel.x"], m["accel.y"], m["accel.z"]),
                linear_acceleration_covariance=unknown))
    elif kind == "tf2_msgs/msg/TFMessage":
        first = True
        for t, m in zip(times, data.messages):
            moving: list[Any] = []      # geometry_msgs/msg/TransformStamped (rosbags types)
            fixed: list[Any] = []
            for tf in m["transforms"]:
                tr, r = tf["translation"], tf["rotation"]
                msg = T["geometry_msgs/msg/TransformStamped"](
                    header=bag.header(t, tf["parent_frame_id"]),
                    child_frame_id=tf["child_frame_id"],
                    transform=T["geometry_msgs/msg/Transform"](
                        translation=bag.vec(tr["x"], tr["y"], tr["z"]),
                        rotation=bag.quat(r["x"], r["y"], r["z"], r["w"])))
                (fixed if tf["child_frame_id"] in static else moving).append(msg)
            if first and fixed:
                bag.add("/tf_static", t, T[kind](transforms=fixed))
            first = False
            bag.add(topic, t, T[kind](transforms=moving))
    elif kind == "rcl_interfaces/msg/Log":
        levels = {1: 10, 2: 20, 3: 30, 4: 40, 5: 50}   # foxglove.LogLevel -> rcl Log level
        for t, m in zip(times, data.messages):
            bag.add(topic, t, T[kind](
                stamp=T["builtin_interfaces/msg/Time"](sec=t // 10**9, nanosec=t % 10**9),
                level=levels.get(int(m.get("level", 2)), 20), name=m.get("name", ""),
                msg=m.get("message", ""), file=m.get("file", ""), function="",
                line=int(m.get("line", 0))))
    elif kind == "visualization_msgs/msg/MarkerArray":
        for t, m in zip(times, data.messages):
            bag.add(topic, t, T[kind](markers=scene_markers(bag, m)))
    elif topic == "/robot_description":
        for t, m in zip(times, data.messages):
            bag.add(topic, t, bag.string(m["data"]))
    else:                           # std_msgs/String holding the JSON message
        for t, m in zip(times, data.messages):
            bag.add(topic, t, bag.string(json.dumps(m, separators=(",", ":"))))


def _marker(bag: _Bag, entity: dict[str, Any], number: int, kind: int, prim: dict[str, Any],
            scale: tuple[float, float, float], action: int = 0, **fields: Any) -> Any:
    """One ``visualization_msgs/msg/Marker`` of a primitive of a scene entity (``action``
    ADD, or DELETE / DELETEALL)."""
    T = bag.T
    stamp, life = entity.get("timestamp") or {}, entity.get("lifetime") or {}
    pose = prim.get("pose") or {}
    p, o = pose.get("position") or {}, pose.get("orientation") or {}
    color = prim.get("color") or {}
    return T["visualization_msgs/msg/Marker"](
        header=T["std_msgs/msg/Header"](
            stamp=T["builtin_interfaces/msg/Time"](sec=int(stamp.get("sec", 0)),
                                                   nanosec=int(stamp.get("nsec", 0))),
            frame_id=entity.get("frame_id", "")),
        ns=entity.get("id", ""), id=number, type=kind, action=action,
        pose=T["geometry_msgs/msg/Pose"](
            position=bag.point(p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0)),
            orientation=bag.quat(o.get("x", 0.0), o.get("y", 0.0), o.get("z", 0.0),
                                 o.get("w", 1.0))),
        scale=bag.vec(*scale), color=_rgba(bag, color),
        lifetime=T["builtin_interfaces/msg/Duration"](sec=int(life.get("sec", 0)),
                                                      nanosec=int(life.get("nsec", 0))),
        frame_locked=bool(entity.get("frame_locked", False)),
        points=fields.get("points", []), colors=fields.get("colors", []),
        texture_resource="", texture=T["sensor_msgs/msg/CompressedImage"](
            header=bag.header(0, ""), format="", data=np.zeros(0, dtype=np.uint8)),
        uv_coordinates=[], text=fields.get("text", ""), mesh_resource="",
        mesh_file=T["visualization_msgs/msg/MeshFile"](filename="",
                                                       data=np.zeros(0, dtype=np.uint8)),
        mesh_use_embedded_materials=False)


def _rgba(bag: _Bag, c: dict[str, Any]) -> Any:
    return bag.T["std_msgs/msg/ColorRGBA"](r=float(c.get("r", 0.0)), g=float(c.get("g", 0.0)),
                                           b=float(c.get("b", 0.0)), a=float(c.get("a", 0.0)))


def _points(bag: _Bag, prim: dict[str, Any]) -> tuple[list[Any], list[Any]]:
    """A line or triangle primitive's points and colours, as markers list them (the
    primitive's ``indices``, when it has them, picked out)."""
    pts = [bag.point(p.get("x", 0.0), p.get("y", 0.0), p.get("z", 0.0))
           for p in prim.get("points") or []]
    cols = [_rgba(bag, c) for c in prim.get("colors") or []]
    index = prim.get("indices") or []
    if index:
        pts = [pts[i] for i in index]
        cols = [cols[i] for i in index] if cols else cols
    return pts, cols


def _size(prim: dict[str, Any]) -> tuple[float, float, float]:
    s = prim.get("size") or {}
    return float(s.get("x", 0.0)), float(s.get("y", 0.0)), float(s.get("z", 0.0))


#: visualization_msgs/msg/Marker types
_CUBE, _SPHERE, _CYLINDER, _LINE_STRIP, _LINE_LIST, _TEXT, _TRIANGLES = 1, 2, 3, 4, 5, 9, 11
_DELETE, _DELETEALL = 2, 3


def scene_markers(bag: _Bag, update: dict[str, Any]) -> list[Any]:
    """The ``Marker`` list of one ``foxglove.SceneUpdate`` (as decoded: a dict), see the
    module docstring."""
    markers: list[Any] = []
    for d in update.get("deletions") or []:
        every = int(d.get("type", 0)) == 1            # foxglove: 0 MATCHING_ID, 1 ALL
        entity = {"timestamp": d.get("timestamp"), "id": "" if every else d.get("id", "")}
        markers.append(_marker(bag, entity, 0, 0, {}, (0.0, 0.0, 0.0),
                               action=_DELETEALL if every else _DELETE))
    for e in update.get("entities") or []:
        own: list[Any] = []                # this entity's markers, numbered in order

        def add(kind: int, prim: dict[str, Any], scale, entity=e, out=own, **fields: Any
                ) -> None:
            out.append(_marker(bag, entity, len(out), kind, prim, scale, **fields))

        for prim in e.get("cubes") or []:
            add(_CUBE, prim, _size(prim))
        for prim in e.get("spheres") or []:
            add(_SPHERE, prim, _size(prim))
        for prim in e.get("cylinders") or []:
            if float(prim.get("bottom_scale", 1.0)) == float(prim.get("top_scale", 1.0)) == 1.0:
                add(_CYLINDER, prim, _size(prim))
        for prim in e.get("lines") or []:
            pts, cols = _points(bag, prim)
            kind = int(prim.get("type", 0))           # 0 LINE_STRIP, 1 LINE_LOOP, 2 LINE_LIST
            if kind == 1 and pts:
                pts, cols = pts + pts[:1], cols + cols[:1] if cols else cols
            width = float(prim.get("thickness", 0.0))
            add(_LINE_LIST if kind == 2 else _LINE_STRIP, prim, (width, 0.0, 0.0),
                points=pts, colors=cols)
        for prim in e.get("triangles") or []:
            pts, cols = _points(bag, prim)
            add(_TRIANGLES, prim, (1.0, 1.0, 1.0), points=pts, colors=cols)
        for prim in e.get("texts") or []:
            add(_TEXT, prim, (0.0, 0.0, float(prim.get("font_size", 0.0))),
                text=prim.get("text", ""))
        markers += own
    return markers


def export_ros2(src: str, out: str) -> dict[str, int]:
    """Write the ROS 2 bag ``out`` from the hubowalk log ``src``; returns topic -> messages.

    ``out`` is written completely or not at all."""
    try:
        import rosbags  # noqa: F401
    except ImportError:
        raise Ros2ExportError("export ros2 needs the rosbags package: pip install "
                              "'hubowalk[ros2]'") from None
    if not out:
        raise Ros2ExportError("the output path is empty")
    directory = os.path.dirname(os.path.abspath(out))
    if not os.path.isdir(directory):
        raise Ros2ExportError(f"{out}: the directory {directory} does not exist")
    if os.path.isdir(out):
        raise Ros2ExportError(f"{out}: is a directory")
    data = read_topics(src)
    if not data:
        raise LogError(f"{src}: no messages to export")
    static: set[str] = set()
    if "/robot_description" in data:
        static = _fixed_children(data["/robot_description"].messages[0].get("data", ""))
    try:
        work = tempfile.mkdtemp(prefix=f".{os.path.basename(out)}.", dir=directory)
    except OSError as exc:
        raise Ros2ExportError(f"{out}: cannot write here: {exc.strerror}") from None
    counts: dict[str, int] = {}
    try:
        bag_dir = os.path.join(work, "bag")
        bag = _Bag(bag_dir)
        for topic in data:
            if topic not in MAPPING:
                continue
            kind = MAPPING[topic]
            latched = topic in LATCHED
            bag.connect(topic, kind, latched=latched)
            if topic == "/tf" and static:
                bag.connect("/tf_static", kind, latched=True)
        for topic, td in data.items():
            if topic in MAPPING:
                _export_topic(bag, topic, td, static)
        bag.close()
        for _, _, topic, _ in bag.rows:
            counts[topic] = counts.get(topic, 0) + 1
        publish(os.path.join(bag_dir, "bag.mcap"), out)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return counts
