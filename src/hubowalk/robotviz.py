"""What Foxglove's 3D panel needs to show the robot: ``/tf``, ``/robot_description``, ``/scene``.

- ``/tf`` (``foxglove.FrameTransforms``): every body of the model relative to its parent body,
  the pelvis relative to ``world``, at every sample.
- ``/robot_description`` (``std_msgs/msg/String``, JSON ``{"data": URDF}``): a URDF generated
  from the MJCF (links named as the bodies, joints as the joints), for the 3D panel's URDF
  layer (source: topic).
- ``/scene`` (``foxglove.SceneUpdate``, once): the model's geoms as boxes, spheres and
  cylinders locked to their bodies' frames, so the robot shows without any configuration.
"""

from __future__ import annotations

import json
import math
from xml.sax.saxutils import quoteattr

import numpy as np

from .mcaplog import _QUAT, _TIME, _VEC3, SCHEMAS, LogWriter, number_format
from .model import RobotModel

_POSE = {"type": "object", "properties": {"position": _VEC3, "orientation": _QUAT}}
_COLOR = {"type": "object", "properties": {k: {"type": "number"} for k in "rgba"}}
_PRIM = {"type": "object", "properties": {"pose": _POSE, "size": _VEC3, "color": _COLOR}}
SCENE_SCHEMA = {
    "title": "foxglove.SceneUpdate", "type": "object",
    "properties": {
        "deletions": {"type": "array", "items": {"type": "object"}},
        "entities": {"type": "array", "items": {"type": "object", "properties": {
            "timestamp": _TIME, "frame_id": {"type": "string"}, "id": {"type": "string"},
            "lifetime": _TIME, "frame_locked": {"type": "boolean"},
            "metadata": {"type": "array"},
            "arrows": {"type": "array"}, "cubes": {"type": "array", "items": _PRIM},
            "spheres": {"type": "array", "items": _PRIM},
            "cylinders": {"type": "array", "items": _PRIM},
            "lines": {"type": "array"}, "triangles": {"type": "array"},
            "texts": {"type": "array"}, "models": {"type": "array"}}}}}}
STRING_SCHEMA = {"title": "std_msgs/msg/String", "type": "object",
                 "properties": {"data": {"type": "string"}}}
SCHEMAS.setdefault("foxglove.SceneUpdate", SCENE_SCHEMA)


def _quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


class BodyFrames:
    """Each body's pose relative to its parent, vectorized over samples.

    A body's transform to its parent is its fixed offset (``body_pos``, ``body_quat``) times
    the rotation of its hinge joints about their axes (joints sit at the body origin); the
    root's is the free joint's pose in the world.
    """

    def __init__(self, model: RobotModel) -> None:
        import mujoco

        self.model = model
        mj = model.mj
        self.names = [mj.body(b).name for b in range(mj.nbody)]
        self.parents = [self.names[mj.body_parentid[b]] if b > 1 else "world"
                        for b in range(mj.nbody)]
        self._hinges: dict[int, list[tuple[int, np.ndarray]]] = {}
        for j in range(1, mj.njnt):
            if mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE:
                self._hinges.setdefault(int(mj.jnt_bodyid[j]), []).append(
                    (int(mj.jnt_qposadr[j]), mj.jnt_axis[j].copy()))

    def relative(self, qpos: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """For every body but the world: translation (N, 3) and quaternion (N, 4, wxyz)
        relative to its parent."""
        mj = self.model.mj
        n = len(qpos)
        out = []
        for b in range(1, mj.nbody):
            if b == 1:
                out.append((qpos[:, 0:3], qpos[:, 3:7]))
                continue
            pos = np.broadcast_to(mj.body_pos[b], (n, 3))
            quat = np.broadcast_to(mj.body_quat[b], (n, 4))
            for adr, axis in self._hinges.get(b, []):
                half = 0.5 * qpos[:, adr]
                q = np.zeros((n, 4))
                q[:, 0] = np.cos(half)
                q[:, 1:] = np.sin(half)[:, None] * axis
                quat = _quat_mul(quat, q)
            out.append((pos, quat))
        return out


def write_tf(log: LogWriter, model: RobotModel, t: np.ndarray, qpos: np.ndarray,
             frames: BodyFrames | None = None, topic: str = "/tf",
             digits: int | None = None) -> None:
    """``foxglove.FrameTransforms`` of every body at every sample."""
    frames = frames or BodyFrames(model)
    cid = log.channel(topic, "foxglove.FrameTransforms")
    rel = frames.relative(qpos)
    ns = np.round(t * 1e9).astype(np.int64)
    parts = []
    for (pos, quat), child, parent in zip(rel, frames.names[1:], frames.parents[1:]):
        parts.append((np.column_stack([pos, quat[:, 1:], quat[:, :1]]), child, parent))
    f = number_format(digits)
    tmpl = ('{"timestamp":{"sec":%d,"nsec":%d},"parent_frame_id":"%s","child_frame_id":"%s",'
            '"translation":{"x":%r,"y":%r,"z":%r},"rotation":{"x":%r,"y":%r,"z":%r,"w":%r}}'
            ).replace("%r", f)
    # one format for the whole message, every body's seven numbers in a row (N, 7 B)
    fmt = '{"transforms":[' + ",".join(
        tmpl.replace('"%s","child_frame_id":"%s"', f'"{parent}","child_frame_id":"{child}"')
        for _, child, parent in parts) + "]}"
    nb = len(parts)
    values = np.concatenate([arr for arr, _, _ in parts], axis=1).tolist()      # (N, 7 B)
    stamps = np.column_stack([ns // 1_000_000_000, ns % 1_000_000_000]).tolist()
    texts = []
    for (sec, nsec), v in zip(stamps, values):
        args = []
        for b in range(nb):
            args.append(sec)
            args.append(nsec)
            args.extend(v[7 * b:7 * b + 7])
        texts.append(fmt % tuple(args))
    log.write_many(cid, ns, texts)


def _color(rgba) -> dict[str, float]:
    return {"r": float(rgba[0]), "g": float(rgba[1]), "b": float(rgba[2]), "a": float(rgba[3])}


def scene_update(model: RobotModel) -> dict:
    """A ``foxglove.SceneUpdate`` with the model's geoms, each locked to its body's frame."""
    import mujoco

    mj = model.mj
    entities = []
    for b in range(1, mj.nbody):
        cubes, spheres, cylinders = [], [], []
        for g in range(mj.ngeom):
            if mj.geom_bodyid[g] != b or mj.geom_rgba[g][3] == 0:
                continue
            pose = {"position": dict(zip("xyz", map(float, mj.geom_pos[g]))),
                    "orientation": dict(zip("wxyz", map(float, mj.geom_quat[g])))}
            size = mj.geom_size[g]
            color = _color(mj.geom_rgba[g])
            kind = mj.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                cubes.append({"pose": pose, "size": dict(zip("xyz", map(float, 2 * size))),
                              "color": color})
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                d = float(2 * size[0])
                spheres.append({"pose": pose, "size": {"x": d, "y": d, "z": d}, "color": color})
            elif kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
                d, h = float(2 * size[0]), float(2 * size[1])
                cylinders.append({"pose": pose, "size": {"x": d, "y": d, "z": h},
                                  "bottom_scale": 1.0, "top_scale": 1.0, "color": color})
                if kind == mujoco.mjtGeom.mjGEOM_CAPSULE:
                    R = np.zeros(9)
                    mujoco.mju_quat2Mat(R, mj.geom_quat[g])
                    axis = R.reshape(3, 3)[:, 2]
                    for sgn in (-1.0, 1.0):
                        c = mj.geom_pos[g] + sgn * size[1] * axis
                        spheres.append({"pose": {"position": dict(zip("xyz", map(float, c))),
                                                 "orientation": pose["orientation"]},
                                        "size": {"x": d, "y": d, "z": d}, "color": color})
        if not (cubes or spheres or cylinders):
            continue
        entities.append({"timestamp": {"sec": 0, "nsec": 0}, "frame_id": mj.body(b).name,
                         "id": mj.body(b).name, "lifetime": {"sec": 0, "nsec": 0},
                         "frame_locked": True, "metadata": [], "arrows": [], "cubes": cubes,
                         "spheres": spheres, "cylinders": cylinders, "lines": [],
                         "triangles": [], "texts": [], "models": []})
    return {"deletions": [], "entities": entities}


def urdf(model: RobotModel) -> str:
    """A URDF of the model: links named after the bodies (with their mass and inertia),
    revolute joints named after the hinges, fixed joints for bodies without one."""
    import mujoco

    mj = model.mj
    name = mj.names[:mj.names.find(b"\0")].decode() or "robot"
    lines = ['<?xml version="1.0"?>', f'<robot name={quoteattr(name)}>']
    for b in range(1, mj.nbody):
        body = mj.body(b).name
        lines.append(f'  <link name={quoteattr(body)}>')
        ipos = " ".join(f"{v:.6g}" for v in mj.body_ipos[b])
        I = mj.body_inertia[b]
        lines.append(f'    <inertial><origin xyz="{ipos}"/><mass value="{mj.body_mass[b]:.6g}"/>'
                     f'<inertia ixx="{I[0]:.6g}" iyy="{I[1]:.6g}" izz="{I[2]:.6g}" ixy="0" '
                     'ixz="0" iyz="0"/></inertial>')
        for g in range(mj.ngeom):
            if mj.geom_bodyid[g] != b:
                continue
            size = mj.geom_size[g]
            kind = mj.geom_type[g]
            if kind == mujoco.mjtGeom.mjGEOM_BOX:
                shape = '<box size="%s"/>' % " ".join(f"{2 * v:.6g}" for v in size)
            elif kind == mujoco.mjtGeom.mjGEOM_SPHERE:
                shape = f'<sphere radius="{size[0]:.6g}"/>'
            elif kind in (mujoco.mjtGeom.mjGEOM_CAPSULE, mujoco.mjtGeom.mjGEOM_CYLINDER):
                shape = f'<cylinder radius="{size[0]:.6g}" length="{2 * size[1]:.6g}"/>'
            else:
                continue
            rpy = _rpy(mj.geom_quat[g])
            xyz = " ".join(f"{v:.6g}" for v in mj.geom_pos[g])
            r, gc, bc, a = mj.geom_rgba[g]
            lines.append(f'    <visual><origin xyz="{xyz}" rpy="{rpy}"/><geometry>{shape}'
                         f'</geometry><material name="m{g}"><color rgba="{r:.3g} {gc:.3g} '
                         f'{bc:.3g} {a:.3g}"/></material></visual>')
        lines.append('  </link>')
    for b in range(2, mj.nbody):
        body, parent = mj.body(b).name, mj.body(mj.body_parentid[b]).name
        xyz = " ".join(f"{v:.6g}" for v in mj.body_pos[b])
        rpy = _rpy(mj.body_quat[b])
        joints = [j for j in range(mj.njnt) if mj.jnt_bodyid[j] == b]
        if joints:
            j = joints[0]
            lo, hi = mj.jnt_range[j] if mj.jnt_limited[j] else (-math.pi, math.pi)
            axis = " ".join(f"{v:.6g}" for v in mj.jnt_axis[j])
            lines.append(f'  <joint name={quoteattr(mj.joint(j).name)} type="revolute">'
                         f'<parent link={quoteattr(parent)}/><child link={quoteattr(body)}/>'
                         f'<origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                         f'<limit lower="{lo:.6g}" upper="{hi:.6g}" effort="400" velocity="10"/>'
                         '</joint>')
        else:
            lines.append(f'  <joint name={quoteattr(body + "_fixed")} type="fixed">'
                         f'<parent link={quoteattr(parent)}/><child link={quoteattr(body)}/>'
                         f'<origin xyz="{xyz}" rpy="{rpy}"/></joint>')
    lines.append('</robot>')
    return "\n".join(lines) + "\n"


def _rpy(quat: np.ndarray) -> str:
    w, x, y, z = quat
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return f"{roll:.6g} {pitch:.6g} {yaw:.6g}"


def write_robot(log: LogWriter, model: RobotModel) -> None:
    """``/robot_description`` and ``/scene`` at time 0."""
    cid = log.channel("/robot_description", "std_msgs/msg/String", STRING_SCHEMA)
    log.write(cid, 0, json.dumps({"data": urdf(model)}))
    cid = log.channel("/scene", "foxglove.SceneUpdate", SCENE_SCHEMA)
    log.write(cid, 0, json.dumps(_scene_json(scene_update(model)), separators=(",", ":")))


def _scene_json(scene: dict) -> dict:
    """Foxglove's JSON quaternions are objects with x, y, z, w: reorder from (w, x, y, z)."""
    for ent in scene["entities"]:
        for group in ("cubes", "spheres", "cylinders"):
            for prim in ent[group]:
                o = prim["pose"]["orientation"]
                prim["pose"]["orientation"] = {"x": o["x"], "y": o["y"], "z": o["z"],
                                               "w": o["w"]}
    return scene

