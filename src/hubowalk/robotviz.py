"""What Foxglove's 3D panel needs to show the robot: ``/tf``, ``/robot_description``, ``/scene``.

- ``/tf`` (``foxglove.FrameTransforms``, protobuf): every body of the model relative to its
  parent body, the pelvis relative to ``world``, at a rate of the caller's choice (viewing
  needs 50-100 Hz, not the planner's 1 kHz).
- ``/robot_description`` (``std_msgs/msg/String``, JSON ``{"data": URDF}``): a URDF generated
  from the MJCF (:func:`urdf`), for the 3D panel's URDF layer (source: topic).
- ``/scene`` (``foxglove.SceneUpdate``, protobuf, once): every geom of the model as a box,
  sphere or cylinder (a capsule is a cylinder and two spheres) locked to its body's frame, so
  the robot shows without any configuration.
"""

from __future__ import annotations

import math
from xml.sax.saxutils import quoteattr

import numpy as np

from .mcaplog import LogWriter, foxglove_schema, json_schema, to_ns
from .model import RobotModel
from .protowire import RowEncoder, frame_transforms
from .rotations import quat_mul, quat_rpy

STRING_SCHEMA = {"data": {"type": "string"}}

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
                quat = quat_mul(quat, q)
            out.append((pos, quat))
        return out


def sample_rate(t: np.ndarray, rate: float | None) -> np.ndarray:
    """Indices of the samples ``t`` (N,) s to keep for a stream at ``rate`` Hz (None or at
    least the samples' own rate: every sample); the first and last sample are kept."""
    n = len(t)
    if n < 2 or rate is None:
        return np.arange(n)
    dt = float(np.median(np.diff(t)))
    step = max(1, int(round(1.0 / (rate * dt)))) if dt > 0 else 1
    idx = np.arange(0, n, step)
    if idx[-1] != n - 1:
        idx = np.append(idx, n - 1)
    return idx


_TF_ENCODERS: dict[tuple[tuple[str, str], ...], RowEncoder] = {}


def write_tf(log: LogWriter, model: RobotModel, t: np.ndarray, qpos: np.ndarray,
             frames: BodyFrames | None = None, topic: str = "/tf",
             rate: float | None = None) -> None:
    """``foxglove.FrameTransforms`` of every body, at ``rate`` Hz (default: every sample);
    times t (N,) s, configurations qpos (N, nq)."""
    frames = frames or BodyFrames(model)
    idx = sample_rate(t, rate)
    t, qpos = t[idx], qpos[idx]
    cid = log.channel(topic, foxglove_schema("FrameTransforms"))
    rel = frames.relative(qpos)
    values = np.concatenate([np.column_stack([pos, quat[:, 1:], quat[:, :1]])
                             for pos, quat in rel], axis=1)                # (N, 7 B)
    pairs = tuple(zip(frames.parents[1:], frames.names[1:]))
    enc = _TF_ENCODERS.get(pairs)
    if enc is None:                 # kept: its templates are built once
        enc = _TF_ENCODERS[pairs] = RowEncoder(frame_transforms(list(pairs)))
    ns = to_ns(t)
    log.add(cid, ns, enc.encode(ns, values))


def _geoms(model: RobotModel, body: int) -> list[tuple[str, np.ndarray, np.ndarray, tuple,
                                                        np.ndarray]]:
    """The shapes of one body's geoms: (kind, position (3,), quaternion (4, wxyz),
    dimensions, rgba (4,)); kind box (dims: full sizes x y z), sphere (radius,), cylinder
    (radius, length along the local Z); a capsule is a cylinder and two spheres."""
    import mujoco

    mj = model.mj
    out = []
    for g in range(mj.ngeom):
        if mj.geom_bodyid[g] != body:
            continue
        size, pos, quat = mj.geom_size[g], mj.geom_pos[g].copy(), mj.geom_quat[g].copy()
        rgba = mj.geom_rgba[g].copy()
        # as a plain int: `np.uint8 in (mjtGeom, ...)` is False (the enum's == does not
        # know numpy scalars), which once left the capsules (legs, arms) out
        kind = int(mj.geom_type[g])
        G = mujoco.mjtGeom
        if kind == int(G.mjGEOM_BOX):
            out.append(("box", pos, quat, tuple(2 * size), rgba))
        elif kind == int(G.mjGEOM_SPHERE):
            out.append(("sphere", pos, quat, (float(size[0]),), rgba))
        elif kind in (int(G.mjGEOM_CAPSULE), int(G.mjGEOM_CYLINDER)):
            out.append(("cylinder", pos, quat, (float(size[0]), float(2 * size[1])), rgba))
            if kind == int(G.mjGEOM_CAPSULE):
                R = np.zeros(9)
                mujoco.mju_quat2Mat(R, quat)
                axis = R.reshape(3, 3)[:, 2]
                for sgn in (-1.0, 1.0):
                    out.append(("sphere", pos + sgn * size[1] * axis, quat,
                                (float(size[0]),), rgba))
        elif kind == int(G.mjGEOM_ELLIPSOID):
            out.append(("sphere", pos, quat, (float(max(size)),), rgba))
    return out


def geom_bodies(model: RobotModel) -> list[int]:
    """The bodies that have at least one geom hubowalk can draw."""
    return [b for b in range(1, model.mj.nbody) if _geoms(model, b)]


def scene_update(model: RobotModel):
    """A ``foxglove.SceneUpdate`` (foxglove-sdk message) with every geom of the model, each
    entity locked to its body's frame."""
    from foxglove.messages import (
        Color,
        CubePrimitive,
        CylinderPrimitive,
        Duration,
        Pose,
        Quaternion,
        SceneEntity,
        SceneUpdate,
        SpherePrimitive,
        Timestamp,
        Vector3,
    )

    entities = []
    for b in range(1, model.mj.nbody):
        cubes, spheres, cylinders = [], [], []
        for kind, pos, quat, dims, rgba in _geoms(model, b):
            pose = Pose(position=Vector3(x=float(pos[0]), y=float(pos[1]), z=float(pos[2])),
                        orientation=Quaternion(x=float(quat[1]), y=float(quat[2]),
                                               z=float(quat[3]), w=float(quat[0])))
            color = Color(r=float(rgba[0]), g=float(rgba[1]), b=float(rgba[2]),
                          a=float(rgba[3]) if rgba[3] > 0 else 1.0)
            if kind == "box":
                cubes.append(CubePrimitive(pose=pose, size=Vector3(
                    x=float(dims[0]), y=float(dims[1]), z=float(dims[2])), color=color))
            elif kind == "sphere":
                d = 2 * dims[0]
                spheres.append(SpherePrimitive(pose=pose, size=Vector3(x=d, y=d, z=d),
                                               color=color))
            else:
                d = 2 * dims[0]
                cylinders.append(CylinderPrimitive(pose=pose, size=Vector3(x=d, y=d, z=dims[1]),
                                                   bottom_scale=1.0, top_scale=1.0,
                                                   color=color))
        if not (cubes or spheres or cylinders):
            continue
        name = model.mj.body(b).name
        entities.append(SceneEntity(timestamp=Timestamp(sec=0, nsec=0), frame_id=name, id=name,
                                    lifetime=Duration(sec=0, nsec=0), frame_locked=True,
                                    cubes=cubes, spheres=spheres, cylinders=cylinders))
    return SceneUpdate(entities=entities)


def joint_limits(model: RobotModel, joint: int) -> tuple[float, float]:
    """(effort N m, velocity rad/s) limits of an actuated joint, from its actuator: the
    effort is the actuator's force range; the velocity is where the position servo's damping
    alone, kv * qdot, reaches that force (the servo cannot drive the joint faster)."""
    mj = model.mj
    for a in range(mj.nu):
        if mj.actuator_trnid[a, 0] == joint:
            lo, hi = mj.actuator_forcerange[a]
            effort = float(max(abs(lo), abs(hi))) if mj.actuator_forcelimited[a] else math.inf
            kv = -float(mj.actuator_biasprm[a, 2])
            velocity = effort / kv if kv > 0 and math.isfinite(effort) else math.inf
            return effort, velocity
    return 0.0, math.inf


def _f(v: float) -> str:
    return f"{v:.9g}"


def _xyz(v) -> str:
    return " ".join(_f(float(x)) for x in v)


def urdf(model: RobotModel) -> str:
    """A URDF of the model.

    Links are named after the bodies, with their mass, centre of mass and principal inertia
    (rotated by the inertial frame's orientation); every geom is a ``<visual>`` and a
    ``<collision>`` (a capsule as a cylinder and two spheres). Actuated hinges are
    ``revolute`` with the model's range and the limits of :func:`joint_limits`; hinges without
    an actuator (the ankle compliance, a spring in the MJCF) are ``revolute`` with effort 0
    and a comment saying so; bodies without a joint hang on ``fixed`` joints.
    """
    import mujoco

    mj = model.mj
    name = mj.names[:mj.names.find(b"\0")].decode() or "robot"
    lines = ['<?xml version="1.0"?>', f'<robot name={quoteattr(name)}>']
    for b in range(1, mj.nbody):
        body = mj.body(b).name
        lines.append(f'  <link name={quoteattr(body)}>')
        I = mj.body_inertia[b]
        lines.append(f'    <inertial><origin xyz="{_xyz(mj.body_ipos[b])}" '
                     f'rpy="{_rpy(mj.body_iquat[b])}"/><mass value="{_f(mj.body_mass[b])}"/>'
                     f'<inertia ixx="{_f(I[0])}" iyy="{_f(I[1])}" izz="{_f(I[2])}" ixy="0" '
                     'ixz="0" iyz="0"/></inertial>')
        for k, (kind, pos, quat, dims, rgba) in enumerate(_geoms(model, b)):
            if kind == "box":
                shape = f'<box size="{_xyz(dims)}"/>'
            elif kind == "sphere":
                shape = f'<sphere radius="{_f(dims[0])}"/>'
            else:
                shape = f'<cylinder radius="{_f(dims[0])}" length="{_f(dims[1])}"/>'
            origin = f'<origin xyz="{_xyz(pos)}" rpy="{_rpy(quat)}"/>'
            a = rgba[3] if rgba[3] > 0 else 1.0
            lines.append(f'    <visual name="{body}_{k}">{origin}<geometry>{shape}</geometry>'
                         f'<material name="{body}_{k}"><color rgba="{_f(rgba[0])} '
                         f'{_f(rgba[1])} {_f(rgba[2])} {_f(a)}"/></material></visual>')
            lines.append(f'    <collision name="{body}_{k}">{origin}<geometry>{shape}'
                         '</geometry></collision>')
        lines.append('  </link>')
    for b in range(2, mj.nbody):
        body, parent = mj.body(b).name, mj.body(mj.body_parentid[b]).name
        origin = f'<origin xyz="{_xyz(mj.body_pos[b])}" rpy="{_rpy(mj.body_quat[b])}"/>'
        joints = [j for j in range(mj.njnt) if mj.jnt_bodyid[j] == b
                  and mj.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE]
        links = f'<parent link={quoteattr(parent)}/><child link={quoteattr(body)}/>'
        if not joints:
            lines.append(f'  <joint name={quoteattr(body + "_fixed")} type="fixed">{links}'
                         f'{origin}</joint>')
            continue
        j = joints[0]
        lo, hi = mj.jnt_range[j] if mj.jnt_limited[j] else (-math.pi, math.pi)
        effort, velocity = joint_limits(model, j)
        dyn = (f'<dynamics damping="{_f(mj.dof_damping[mj.jnt_dofadr[j]])}" '
               f'friction="{_f(mj.dof_frictionloss[mj.jnt_dofadr[j]])}"/>')
        if effort == 0.0:
            stiffness = float(mj.jnt_stiffness[j])
            lines.append(f'  <!-- {mj.joint(j).name}: passive, no actuator: a torsional spring '
                         f'of {stiffness:g} N m/rad in the MJCF (URDF cannot say so) -->')
            velocity = 100.0
        lines.append(f'  <joint name={quoteattr(mj.joint(j).name)} type="revolute">{links}'
                     f'{origin}<axis xyz="{_xyz(mj.jnt_axis[j])}"/>'
                     f'<limit lower="{_f(lo)}" upper="{_f(hi)}" effort="{_f(effort)}" '
                     f'velocity="{_f(velocity)}"/>{dyn}</joint>')
    lines.append('</robot>')
    return "\n".join(lines) + "\n"


def _rpy(quat: np.ndarray) -> str:
    roll, pitch, yaw = quat_rpy(*(float(v) for v in quat))
    return f"{roll:.9g} {pitch:.9g} {yaw:.9g}"


ROBOT_DESCRIPTION = json_schema("std_msgs/msg/String", STRING_SCHEMA,
                                "The robot's URDF (std_msgs/String as JSON)")


def write_robot(log: LogWriter, model: RobotModel) -> None:
    """``/robot_description`` and ``/scene`` at time 0."""
    import json

    cid = log.channel("/robot_description", ROBOT_DESCRIPTION)
    log.write(cid, 0, json.dumps({"data": urdf(model)}))
    cid = log.channel("/scene", foxglove_schema("SceneUpdate"))
    log.write(cid, 0, scene_update(model).encode())
