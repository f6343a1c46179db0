"""A planned walk in joint space: every joint of the model over time, checked for reach and
limits, plus the whole-body configurations that MuJoCo and Pinocchio take.

The generator's Cartesian trajectory (pelvis pose, ankle poses, feet flat) goes through the
closed-form inverse kinematics of each leg (:mod:`kinematics`); joints that are not leg joints
(the ankle compliance) are zero in a plan. A pose out of the leg's reach or past a joint limit
is refused with :class:`UnreachableError`, which names the step, the time and by how much.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import HubowalkError
from .gait import LEFT, PELVIS, RIGHT, GaitConfig, StepRecord, Trajectory
from .kinematics import LegSolution, leg_ik_yaw, limit_violation
from .model import LEG_JOINTS, RobotModel
from .plan import Plan
from .rotations import yaw_quat_wxyz

_BASE = {"left": LEFT, "right": RIGHT}


class UnreachableError(HubowalkError):
    """A planned pose is out of a leg's reach or past a joint limit."""


def gait_config(plan: Plan, model: RobotModel) -> GaitConfig:
    """The plan's gait geometry on this robot (see :meth:`RobotModel.gait_config`)."""
    return model.gait_config(plan)


@dataclass(frozen=True)
class JointTrajectory:
    """Joint angles (N, J) of every non-root joint of the model (``names``, qpos order), and
    the root (pelvis) pose: position (N, 3) and quaternion (N, 4) as (w, x, y, z)."""

    t: np.ndarray
    names: tuple[str, ...]
    q: np.ndarray
    root_pos: np.ndarray
    root_quat: np.ndarray

    def qpos(self) -> np.ndarray:
        """MuJoCo qpos (N, 7 + J)."""
        return np.concatenate([self.root_pos, self.root_quat, self.q], axis=1)

    def column(self, name: str) -> np.ndarray:
        return self.q[:, self.names.index(name)]


def _phase_at(t: float, steps: tuple[StepRecord, ...]) -> str:
    for r in steps:
        if r.t1 <= t < r.t_end or (r is steps[-1] and r.t1 <= t <= r.t_end):
            return f"step {r.index} ({r.swing} swing)"
    if steps and t < steps[0].t1:
        return "the start phase"
    return "the stop phase"


#: samples whose inverse kinematics are solved together (their arrays stay in the CPU's cache:
#: 1.5x faster than all at once; each sample's solution is its own, so the same numbers)
BLOCK = 8192


def _leg_ik_blocks(leg, pos: np.ndarray, base: int) -> LegSolution:
    """:func:`leg_ik` of one leg for the samples ``pos`` (N, 12), :data:`BLOCK` at a time
    (:func:`leg_ik_yaw`: the planner's poses turn about the vertical only; the same numbers)."""
    parts = [leg_ik_yaw(leg, p[:, PELVIS:PELVIS + 3], p[:, PELVIS + 3], p[:, base:base + 3],
                        p[:, base + 3])
             for p in (pos[s:s + BLOCK] for s in range(0, max(len(pos), 1), BLOCK))]
    if len(parts) == 1:
        return parts[0]
    return LegSolution(np.concatenate([x.q for x in parts]),
                       np.concatenate([x.excess for x in parts]))


def solve_joints(model: RobotModel, t: np.ndarray, pos: np.ndarray,
                 steps: tuple[StepRecord, ...] = (), strict: bool = True) -> JointTrajectory:
    """Joint trajectories for Cartesian samples ``pos`` (N, 12) in :data:`gait.CHANNELS` order.

    With ``strict`` (the default) a pose out of reach or past a limit raises; without, the
    straight-leg solution toward an unreachable ankle is kept (for references a simulation
    moved, such as a foot reaching into a pit).

    Raises:
        UnreachableError: naming the step, the time and by how much, for the worst offence.
    """
    n = len(t)
    pelvis_pos = pos[:, PELVIS:PELVIS + 3]
    q = np.zeros((n, len(model.joint_names)))
    index = {name: i for i, name in enumerate(model.joint_names)}
    for side, base in _BASE.items():
        leg = model.legs[side]
        sol = _leg_ik_blocks(leg, pos, base)
        k = int(np.argmax(sol.excess))
        if strict and sol.excess[k] > 1e-9:
            raise UnreachableError(
                f"{_phase_at(float(t[k]), steps)}, t = {t[k]:.3f} s: the {side} ankle is "
                f"{sol.excess[k] * 1000:.1f} mm beyond the leg's {leg.reach:.3f} m reach "
                "(lower the pelvis height, shorten the stride or the side step)")
        over = limit_violation(leg, sol.q)
        kj = np.unravel_index(int(np.argmax(over)), over.shape)
        k, j = int(kj[0]), int(kj[1])
        if strict and over[k, j] > 1e-9:
            name = LEG_JOINTS[side][j]
            lo, hi = leg.lower[j], leg.upper[j]
            raise UnreachableError(
                f"{_phase_at(float(t[k]), steps)}, t = {t[k]:.3f} s: joint {name} would be at "
                f"{math.degrees(sol.q[k, j]):.1f} deg, {math.degrees(over[k, j]):.1f} deg past "
                f"its limits [{math.degrees(lo):.1f}, {math.degrees(hi):.1f}] deg")
        for j, name in enumerate(LEG_JOINTS[side]):
            q[:, index[name]] = sol.q[:, j]
    return JointTrajectory(t=np.asarray(t), names=model.joint_names, q=q,
                           root_pos=pelvis_pos.copy(),
                           root_quat=yaw_quat_wxyz(pos[:, PELVIS + 3]))


def plan_joints(model: RobotModel, traj: Trajectory) -> JointTrajectory:
    """The joints of a sampled plan."""
    return solve_joints(model, traj.t, traj.pos, traj.steps)
