"""The robot model: the built-in KHR-3 MJCF, or a user's, and the leg geometry read from it.

A model must have the structure docs/interfaces.md fixes: a root body on a free joint (the pelvis
point is its origin) and per leg the chain hip yaw (Z), hip roll (X), hip pitch (Y), knee (Y),
ankle pitch (Y), ankle roll (X) with joints named ``RHY RHR RHP RKN RAP RAR`` and
``LHY ... LAR``; hip yaw, roll and pitch meeting at the hip centre, ankle pitch and roll at the
ankle point. The geometry the analytic kinematics needs (:class:`LegGeometry`) is read from
the file, so a user's model with other lengths works as long as it has this structure.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from functools import cached_property
from importlib import resources
from typing import TYPE_CHECKING

import numpy as np

from .errors import HubowalkError

if TYPE_CHECKING:
    from .gait import GaitConfig
    from .plan import Plan

LEG_JOINTS = {"right": ("RHY", "RHR", "RHP", "RKN", "RAP", "RAR"),
              "left": ("LHY", "LHR", "LHP", "LKN", "LAP", "LAR")}
#: the axis each leg joint must have, in its body frame at zero angle
LEG_AXES = ((0, 0, 1), (1, 0, 0), (0, 1, 0), (0, 1, 0), (0, 1, 0), (1, 0, 0))
BUILTIN = "khr3"


class ModelError(HubowalkError):
    """A model file is missing, does not load, or lacks the structure hubowalk needs."""


def descends(mj, body: int, ancestor: int) -> bool:
    """Whether ``body`` is ``ancestor`` or below it in the kinematic tree of MuJoCo model
    ``mj``."""
    while body > 0:
        if body == ancestor:
            return True
        body = int(mj.body_parentid[body])
    return False


def _package_file(name: str) -> str:
    """Path of a file of the package ``hubowalk.models`` (installed as files, not zipped)."""
    path = resources.files("hubowalk.models") / name
    if not isinstance(path, os.PathLike):
        raise ModelError(f"hubowalk.models/{name}: the package is not installed as files")
    return os.fspath(path)


def builtin_path(name: str = BUILTIN) -> str:
    """Path of a built-in model file (``khr3`` -> .../models/khr3.xml)."""
    return _package_file(f"{name}.xml")


def builtin_scene() -> str:
    return _package_file("scene.xml")


def resolve_model(spec: str | None, base_dir: str | None = None) -> str:
    """The MJCF path for a model spec: ``None`` or ``khr3`` is the built-in robot; anything
    else is a path (relative paths from ``base_dir``, the plan's folder, when given)."""
    if spec is None or spec == BUILTIN:
        return builtin_path()
    path = spec
    if not os.path.isabs(path) and base_dir and not os.path.exists(path):
        candidate = os.path.join(base_dir, path)
        if os.path.exists(candidate):
            path = candidate
    if not os.path.isfile(path):
        raise ModelError(f"{spec}: no such model file (use 'khr3' for the built-in robot)")
    return path


@dataclass(frozen=True)
class LegGeometry:
    """The numbers of one leg the closed-form kinematics needs (metres, radians).

    ``hip`` is the hip centre in the pelvis frame; ``thigh`` and ``shank`` the hip-knee and
    knee-ankle lengths; ``sole`` the height of the ankle point above the sole; ``lower`` and
    ``upper`` (6,) the joint limits in the order of :data:`LEG_JOINTS`.
    """

    side: str
    hip: tuple[float, float, float]
    thigh: float
    shank: float
    sole: float
    lower: tuple[float, ...]
    upper: tuple[float, ...]

    @property
    def reach(self) -> float:
        return self.thigh + self.shank


def _v(values) -> str:
    return " ".join(repr(float(v)) for v in values)


def compiled_mjcf(m) -> str:
    """A plain MJCF of a compiled MuJoCo model (MjModel): the body tree with each body's pose
    in its parent, its joints and its inertia, exactly as compiled (``repr`` of every double),
    in radians; no geometry, no assets. What Pinocchio needs for the dynamics, and nothing
    its MJCF parser could miss."""
    from xml.sax.saxutils import quoteattr

    import mujoco

    kinds = {mujoco.mjtJoint.mjJNT_HINGE: "hinge", mujoco.mjtJoint.mjJNT_SLIDE: "slide",
             mujoco.mjtJoint.mjJNT_BALL: "ball"}
    children: dict[int, list[int]] = {}
    for b in range(1, m.nbody):
        children.setdefault(int(m.body_parentid[b]), []).append(b)

    def name(obj, i: int, prefix: str) -> str:
        return quoteattr(obj(i).name or f"{prefix}{i}")

    def body(b: int, depth: int) -> list[str]:
        pad = "  " * depth
        lines = [f"{pad}<body name={name(m.body, b, 'body')} pos=\"{_v(m.body_pos[b])}\" "
                 f"quat=\"{_v(m.body_quat[b])}\">"]
        for j in range(m.body_jntadr[b], m.body_jntadr[b] + m.body_jntnum[b]):
            if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE:
                lines.append(f"{pad}  <freejoint name={name(m.joint, j, 'joint')}/>")
                continue
            limit = (f' limited="true" range="{_v(m.jnt_range[j])}"' if m.jnt_limited[j]
                     else ' limited="false"')
            lines.append(f"{pad}  <joint name={name(m.joint, j, 'joint')} "
                         f"type=\"{kinds[int(m.jnt_type[j])]}\" pos=\"{_v(m.jnt_pos[j])}\" "
                         f"axis=\"{_v(m.jnt_axis[j])}\"{limit}/>")
        if m.body_mass[b] > 0.0:
            lines.append(f"{pad}  <inertial pos=\"{_v(m.body_ipos[b])}\" "
                         f"quat=\"{_v(m.body_iquat[b])}\" mass=\"{float(m.body_mass[b])!r}\" "
                         f"diaginertia=\"{_v(m.body_inertia[b])}\"/>")
        for c in children.get(b, []):
            lines += body(c, depth + 1)
        lines.append(f"{pad}</body>")
        return lines

    lines = ['<mujoco model="hubowalk compiled">', '  <compiler angle="radian"/>',
             "  <worldbody>"]
    for c in children.get(0, []):
        lines += body(c, 2)
    lines += ["  </worldbody>", "</mujoco>", ""]
    return "\n".join(lines)


class RobotModel:
    """A loaded model: MuJoCo's view of it, its leg geometry, and its joint names."""

    def __init__(self, path: str) -> None:
        import mujoco

        self.path = os.fspath(path)
        try:
            self.mj = mujoco.MjModel.from_xml_path(self.path)
        except (ValueError, OSError) as exc:
            msg = str(exc).strip().splitlines()
            raise ModelError(f"{self.path}: MuJoCo cannot load it: "
                             f"{msg[0] if msg else exc}") from None
        self._check()
        self.legs = {side: self._leg(side) for side in ("right", "left")}
        #: :meth:`sole_polygon` by side, computed once (the model does not change)
        self._soles: dict[str, np.ndarray] = {}

    @classmethod
    def load(cls, spec: str | None = None, base_dir: str | None = None) -> "RobotModel":
        return cls(resolve_model(spec, base_dir))

    # ------------------------------------------------------------------ Pinocchio
    @cached_property
    def pinocchio_path(self) -> str:
        """An MJCF file of this robot that Pinocchio's parser (``buildModelFromMJCF``) reads.

        Pinocchio's parser knows neither ``<include>``, nor ``<frame>``, nor MuJoCo's compiler
        steps (inertias from meshes, asset directories relative to the file), and it silently
        leaves out what it does not know. So hubowalk gives it MuJoCo's compiled model written
        out plainly: every body with its compiled pose, joints (name, type, axis, position,
        range) and inertia (mass, centre, principal axes and moments), nothing else. The
        dynamics Pinocchio computes from it are its own (an independent second opinion); the
        numbers it starts from are the ones MuJoCo simulates. The built-in robot is read as
        it is. The file lives in a private temporary directory removed with this object."""
        if os.path.abspath(self.path) == os.path.abspath(builtin_path()):
            return self.path
        import tempfile
        import weakref

        self._pin_dir = tempfile.TemporaryDirectory(prefix="hubowalk-model-")
        weakref.finalize(self, self._pin_dir.cleanup)
        out = os.path.join(self._pin_dir.name, "compiled.xml")
        with open(out, "w", encoding="utf-8") as fh:
            fh.write(compiled_mjcf(self.mj))
        return out

    def check_simulation(self) -> None:
        """Refuse (:class:`ModelError`) a model that lacks what the simulation needs, naming
        every missing piece: a position actuator on each leg joint, an F/T site with its
        force and torque sensors under each foot, and the torso IMU's gyro and
        accelerometer."""
        import mujoco

        m = self.mj
        missing = []
        acted = {m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu)
                 if m.actuator_trntype[i] == mujoco.mjtTrn.mjTRN_JOINT}
        legs = [n for side in ("right", "left") for n in LEG_JOINTS[side]]
        no_act = [n for n in legs if n not in acted]
        if no_act:
            missing.append(f"actuators on {' '.join(no_act)}")
        for side in ("left", "right"):
            if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f"{side}_ft") < 0:
                missing.append(f"the site {side}_ft (the {side} F/T sensor)")
        sensors = [f"{s}_ft_{q}" for s in ("left", "right") for q in ("force", "torque")]
        sensors += ["imu_gyro", "imu_accel"]
        no_sensor = [n for n in sensors if mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SENSOR, n) < 0]
        if no_sensor:
            missing.append(f"the sensors {' '.join(no_sensor)}")
        if missing:
            raise ModelError(f"{self.path}: cannot be simulated: it lacks "
                             + "; ".join(missing))
        other = sorted({m.joint(m.actuator_trnid[i, 0]).name for i in range(m.nu)} - set(legs))
        if other or len(acted) != m.nu:
            raise ModelError(f"{self.path}: cannot be simulated: it has an actuator "
                             f"{'on ' + other[0] if other else 'not on a joint'}; hubowalk "
                             "drives only the leg joints")

    # ------------------------------------------------------------------ structure
    def _joint(self, name: str) -> int:
        import mujoco

        jid = mujoco.mj_name2id(self.mj, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise ModelError(f"{self.path}: no joint named {name!r} (hubowalk needs the leg "
                             f"joints {' '.join(LEG_JOINTS['right'] + LEG_JOINTS['left'])})")
        return jid

    def _check(self) -> None:
        import mujoco

        m = self.mj
        if m.njnt == 0 or m.jnt_type[0] != mujoco.mjtJoint.mjJNT_FREE or m.jnt_bodyid[0] != 1:
            raise ModelError(f"{self.path}: the root body must be the pelvis on a free joint")
        for names in LEG_JOINTS.values():
            parent = None
            for name, axis in zip(names, LEG_AXES):
                jid = self._joint(name)
                if m.jnt_type[jid] != mujoco.mjtJoint.mjJNT_HINGE:
                    raise ModelError(f"{self.path}: joint {name} must be a hinge")
                if not np.allclose(m.jnt_axis[jid], axis, atol=1e-9):
                    raise ModelError(f"{self.path}: joint {name} must turn about "
                                     f"{axis}, not {tuple(m.jnt_axis[jid])}")
                body = m.jnt_bodyid[jid]
                if parent is not None and m.body_parentid[body] != parent:
                    raise ModelError(f"{self.path}: joint {name} must be on the child body of "
                                     "the previous leg joint")
                if not np.allclose(m.body_quat[body], (1, 0, 0, 0), atol=1e-9):
                    raise ModelError(f"{self.path}: the body of joint {name} must not be "
                                     "rotated")
                parent = body

    def _leg(self, side: str) -> LegGeometry:
        m = self.mj
        ids = [self._joint(n) for n in LEG_JOINTS[side]]
        bodies = [m.jnt_bodyid[j] for j in ids]
        hy, hr, hp, kn, ap, ar = bodies
        for b, name in ((hr, "hip roll"), (hp, "hip pitch"), (ar, "ankle roll")):
            if not np.allclose(m.body_pos[b], 0.0, atol=1e-9):
                raise ModelError(f"{self.path}: the {name} axis of the {side} leg must meet "
                                 "the previous one (body offset 0)")
        for b in (hy, hr, hp, kn, ap, ar):
            if not np.allclose(m.jnt_pos[ids[bodies.index(b)]], 0.0, atol=1e-9):
                raise ModelError(f"{self.path}: leg joints must sit at their body's origin")
        knee, ankle = m.body_pos[kn], m.body_pos[ap]
        if not (np.allclose(knee[:2], 0.0) and np.allclose(ankle[:2], 0.0)
                and knee[2] < 0 and ankle[2] < 0):
            raise ModelError(f"{self.path}: knee and ankle must lie straight below the hip "
                             "at zero angles")
        sole = self._sole_height(ar)
        lower, upper = [], []
        for j in ids:
            lo, hi = (m.jnt_range[j] if m.jnt_limited[j] else (-np.pi, np.pi))
            lower.append(float(lo))
            upper.append(float(hi))
        hip = m.body_pos[hy]                    # (3,) m, pelvis frame
        return LegGeometry(side=side, hip=(float(hip[0]), float(hip[1]), float(hip[2])),
                           thigh=float(-knee[2]), shank=float(-ankle[2]), sole=sole,
                           lower=tuple(lower), upper=tuple(upper))

    def _sole_height(self, ankle_body: int) -> float:
        """Height of the ankle point above the lowest contact geom of the foot (at rest)."""
        import mujoco

        m = self.mj
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        lowest = None
        sub = [b for b in range(m.nbody) if self._descends(b, ankle_body)]
        for g in range(m.ngeom):
            if m.geom_bodyid[g] in sub and (m.geom_contype[g] or m.geom_conaffinity[g]):
                if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1)
                                        for sz in (-1, 1)]) * m.geom_size[g]
                    z = (d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T)[:, 2].min()
                else:
                    z = d.geom_xpos[g][2] - m.geom_rbound[g]
                lowest = z if lowest is None else min(lowest, z)
        if lowest is None:
            raise ModelError(f"{self.path}: the feet have no contact geometry")
        return float(d.xpos[ankle_body][2] - lowest)

    def sole_polygon(self, side: str) -> np.ndarray:
        """Corners (M, 2) of the sole's contact area, x and y in the ankle frame (the
        footprint of the foot's contact geoms, as a convex polygon's vertices); a copy of
        the one computed at the first call."""
        if side not in self._soles:
            self._soles[side] = self._sole_polygon(side)
        return self._soles[side].copy()

    def _sole_polygon(self, side: str) -> np.ndarray:
        import mujoco

        m = self.mj
        d = mujoco.MjData(m)
        mujoco.mj_kinematics(m, d)
        ankle = m.jnt_bodyid[self._joint(LEG_JOINTS[side][5])]
        R_a = d.xmat[ankle].reshape(3, 3)
        pts = []
        for g in range(m.ngeom):
            if self._descends(m.geom_bodyid[g], ankle) and (m.geom_contype[g]
                                                             or m.geom_conaffinity[g]):
                if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX:
                    corners = np.array([[sx, sy, -1] for sx in (-1, 1) for sy in (-1, 1)]) \
                        * m.geom_size[g]
                else:
                    r = m.geom_rbound[g]
                    corners = np.array([[sx * r, sy * r, 0.0] for sx in (-1, 1)
                                        for sy in (-1, 1)])
                world = d.geom_xpos[g] + corners @ d.geom_xmat[g].reshape(3, 3).T
                pts.append((world - d.xpos[ankle]) @ R_a)
        if not pts:
            raise ModelError(f"{self.path}: the {side} foot has no contact geometry")
        return np.concatenate(pts)[:, :2]

    @cached_property
    def sole_center(self) -> dict[str, float]:
        """How far ahead of the ankle point the centre of each sole is (m)."""
        return {side: float(np.mean(self.sole_polygon(side)[:, 0])) for side in ("left", "right")}

    def _descends(self, body: int, ancestor: int) -> bool:
        return descends(self.mj, body, ancestor)

    # ------------------------------------------------------------------ names
    @cached_property
    def joint_names(self) -> tuple[str, ...]:
        """Every joint but the free root, in the model's order (qpos[7:])."""
        return tuple(self.mj.joint(i).name for i in range(1, self.mj.njnt))

    @cached_property
    def leg_qpos_index(self) -> dict[str, np.ndarray]:
        """qpos index of the six joints of each leg."""
        return {side: np.array([self.mj.jnt_qposadr[self._joint(n)] for n in names])
                for side, names in LEG_JOINTS.items()}

    @property
    def ankle_height(self) -> float:
        """Height of the ankle point above the ground when the foot is flat."""
        return self.legs["left"].sole

    @property
    def mass(self) -> float:
        return float(self.mj.body_mass.sum())

    def gait_config(self, plan: "Plan") -> "GaitConfig":
        """The plan's gait geometry on this robot: what the plan leaves out (ankle height
        above the sole, hip spacing, the leg's reach) comes from the model."""
        from .gait import GaitConfig

        left, right = self.legs["left"], self.legs["right"]
        return GaitConfig.from_plan(plan, ankle_height=self.ankle_height,
                                    hip_spacing=left.hip[1] - right.hip[1],
                                    reach=min(left.reach, right.reach))
