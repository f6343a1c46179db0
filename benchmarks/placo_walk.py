"""The issue's placo comparison: placo's walk pattern generator on KHR-3's footsteps.

Used by bench_balanced.py when ``import placo`` works (placo pins its own Pinocchio; give it
its own environment: ``python -m venv V && V/bin/pip install -e . placo``). placo plans the
centre of mass (an optimisation of the LIPM over the footsteps) and the feet; the whole-body
motion here is that centre of mass carried by the pelvis point (KHR-3's centre of mass is
11 mm ahead of it) and the feet, through hubowalk's leg IK, and its ZMP is computed the same
way as hubowalk's own (Pinocchio, central differences of 0.1 ms), sampled every 0.5 ms.
"""

from __future__ import annotations

import math
import tempfile
import time
from pathlib import Path

import numpy as np

from hubowalk.gait import LEFT, PELVIS, RIGHT
from hubowalk.joints import solve_joints
from hubowalk.model import RobotModel
from hubowalk.robotviz import urdf
from hubowalk.zmp import PinocchioModel, _hull, signed_distance, zmp_from_configurations

COM_AHEAD = 0.011
H = 1e-4


def _placo_urdf(model: RobotModel) -> str:
    """hubowalk's URDF of the model with the frames placo's HumanoidRobot looks for: the
    feet (``left_foot``, ``right_foot``: already bodies) and ``trunk`` (on the pelvis)."""
    text = urdf(model)
    extra = ('  <link name="trunk"/>\n  <joint name="trunk_fixed" type="fixed">'
             '<parent link="pelvis"/><child link="trunk"/><origin xyz="0 0 0"/></joint>\n')
    return text.replace("</robot>", extra + "</robot>")


def placo_steady_walk(model: RobotModel, pm: PinocchioModel, n: int = 20,
                      stride: float = 0.15, period: float = 0.8, dsp: float = 0.05
                      ) -> dict[str, float]:
    import placo

    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "khr3.urdf"
        path.write_text(_placo_urdf(model))
        robot = placo.HumanoidRobot(str(path))
    p = placo.HumanoidParameters()
    p.single_support_duration = period * (1 - dsp)
    p.double_support_ratio = dsp / (1 - dsp)
    p.startend_double_support_ratio = 1.5
    p.planned_timesteps = 48
    p.walk_com_height = 0.643
    p.walk_foot_height = 0.03
    p.walk_trunk_pitch = 0.0
    p.walk_foot_rise_ratio = 0.2
    p.feet_spacing = 0.177
    p.foot_length = 0.234
    p.foot_width = 0.14
    p.foot_zmp_target_x = 0.036          # KHR-3's sole centre is 36 mm ahead of the ankle
    p.zmp_margin = 0.02
    p.walk_max_dx_forward = 0.3
    robot.set_T_world_fbase(np.eye(4) @ np.array([[1, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, 0.64],
                                                  [0, 0, 0, 1.0]]))
    for name in robot.joint_names():
        robot.set_joint(name, 0.0)
    robot.update_kinematics()
    T_left = np.eye(4)
    T_left[:3, 3] = [0.0, 0.0885, 0.0]
    T_right = np.eye(4)
    T_right[:3, 3] = [0.0, -0.0885, 0.0]
    planner = placo.FootstepsPlannerRepetitive(p)
    planner.configure(stride, 0.0, 0.0, n)
    footsteps = planner.plan(placo.HumanoidRobot_Side.left, T_left, T_right)
    supports = placo.FootstepsPlanner.make_supports(footsteps, 0.0, True, p.has_double_support(),
                                                    True)
    walk = placo.WalkPatternGenerator(robot, p)
    t0 = time.perf_counter()
    traj = walk.plan(supports, np.array([0.0, 0.0, 0.643]), 0.0)
    plan_ms = 1000 * (time.perf_counter() - t0)
    # online replanning as the issue measured it: a 4-step horizon replanned once a step
    replans = []
    for k in range(4):
        t_r = traj.t_start + 1.0 + k * period
        if walk.can_replan_supports(traj, t_r):
            t0 = time.perf_counter()
            sup = walk.replan_supports(planner, traj, t_r, t_r)
            walk.replan(sup, traj, t_r)
            replans.append(time.perf_counter() - t0)
    # the whole-body ZMP of that motion on KHR-3, every 0.5 ms
    t = np.arange(traj.t_start, traj.t_end, 5e-4)
    def pose(ts: np.ndarray) -> np.ndarray:
        pos = np.zeros((len(ts), 12))
        for i, ti in enumerate(ts):
            c = traj.get_p_world_CoM(ti)
            pos[i, PELVIS:PELVIS + 3] = c[0] - COM_AHEAD, c[1], 0.64
            for base, T in ((LEFT, traj.get_T_world_left(ti)), (RIGHT, traj.get_T_world_right(ti))):
                pos[i, base:base + 3] = T[0, 3], T[1, 3], T[2, 3] + model.ankle_height
                pos[i, base + 3] = math.atan2(T[1, 0], T[0, 0])
        return pos
    qs = [pm.q(solve_joints(model, t + dt, pose(t + dt), strict=False).qpos())
          for dt in (-H, 0.0, H)]
    zmp = zmp_from_configurations(pm, qs[0], qs[1], qs[2], H)
    pos = pose(t)
    soles = {s: model.sole_polygon(s) for s in ("left", "right")}
    margin = np.empty(len(t))
    single = np.zeros(len(t), bool)
    for i in range(len(t)):
        down = [s for s, b in (("left", LEFT), ("right", RIGHT))
                if pos[i, b + 2] - model.ankle_height < 1e-4]
        single[i] = len(down) == 1
        pts = []
        for s in down:
            b = LEFT if s == "left" else RIGHT
            c, sn = math.cos(pos[i, b + 3]), math.sin(pos[i, b + 3])
            pts.append(soles[s] @ np.array([[c, sn], [-sn, c]]) + pos[i, b:b + 2])
        margin[i] = signed_distance(zmp[i:i + 1], _hull(np.concatenate(pts)))[0]
    # steady: the single supports after the first two steps and before the last two
    t_a, t_b = traj.t_start + 1.5 + 2 * period, traj.t_end - 2.5 * period
    steady = single & (t > t_a) & (t < t_b)
    acc = np.diff(pos[:, PELVIS:PELVIS + 2], 2, axis=0) / 5e-4 ** 2
    return {"outside": 100.0 * float(np.mean(margin < 0)), "worst": 1000 * float(margin.min()),
            "p05": 1000 * float(np.percentile(margin[steady], 5)),
            "jump": float(np.abs(np.diff(acc, axis=0)).max()), "plan_ms": plan_ms,
            "replan_ms": 1000 * float(np.median(replans)) if replans else float("nan")}
