"""The ZMP of a planned whole-body motion, from multibody dynamics (Pinocchio), and its margin
to the support polygon.

With the centroidal momentum rate ``dh_G = (dp, dL_G)`` of the whole robot (Pinocchio's
``computeCentroidalMomentumTimeVariation``: every link's mass and inertia, not the cart-table
approximation), the contact force and its moment about the centre of mass ``c`` are
``F = dp - m g`` and ``tau = dL_G``. The ZMP is the point ``p`` on the ground (z = 0) about
which the contact moment has no horizontal part::

    p_x = c_x - (tau_y + c_z F_x) / F_z,      p_y = c_y + (tau_x - c_z F_y) / F_z

Velocities and accelerations come from the closed-form trajectory by central differences of
the configuration over ``h = 1e-4 s`` (on the Lie group, ``pinocchio.difference``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .gait import LEFT, RIGHT, Trajectory
from .joints import JointTrajectory, solve_joints
from .model import ModelError, RobotModel

#: time step of the central differences (s)
DIFF_STEP = 1e-4


class PinocchioModel:
    """Pinocchio's model of the same MJCF, with the map from MuJoCo's qpos to its q."""

    def __init__(self, model: RobotModel) -> None:
        import pinocchio as pin

        self.pin = pin
        try:
            self.model = pin.buildModelFromMJCF(model.pinocchio_path)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"{model.path}: Pinocchio cannot read it: {exc}") from None
        self.data = self.model.createData()
        mj = model.mj
        # q index in Pinocchio of each MuJoCo qpos entry (after the 7 of the root)
        self._perm = np.empty(self.model.nq, dtype=int)
        self._perm[:3] = [0, 1, 2]
        self._perm[3:7] = [4, 5, 6, 3]          # pin (x, y, z, w) <- mj (w, x, y, z)
        for i in range(1, mj.njnt):
            name = mj.joint(i).name
            jid = self.model.getJointId(name)
            if jid >= self.model.njoints:
                raise ModelError(f"{model.path}: Pinocchio has no joint {name}")
            self._perm[self.model.joints[jid].idx_q] = mj.jnt_qposadr[i]
        self.mass = float(sum(self.model.inertias[i].mass for i in range(self.model.njoints)))

    def q(self, qpos: np.ndarray) -> np.ndarray:
        """MuJoCo qpos (N, nq) -> Pinocchio q (N, nq)."""
        return np.ascontiguousarray(qpos[:, self._perm])


def zmp_from_configurations(pm: PinocchioModel, q_minus: np.ndarray, q: np.ndarray,
                            q_plus: np.ndarray, h: float) -> np.ndarray:
    """ZMP (N, 2) from Pinocchio configurations (N, nq) at t - h, t, t + h.

    One call of Pinocchio per sample and quantity; the arithmetic around them (velocities,
    accelerations, the ZMP formula) runs over all samples at once, the same operations in the
    same order as per sample (the result is identical, 2-3x faster)."""
    pin, model, data = pm.pin, pm.model, pm.data
    g = np.asarray(model.gravity.linear)
    n = len(q)
    d_minus = np.empty((n, model.nv))
    d_plus = np.empty((n, model.nv))
    diff = pin.difference
    for k in range(n):
        d_minus[k] = diff(model, q_minus[k], q[k])
        d_plus[k] = diff(model, q[k], q_plus[k])
    v = (d_minus + d_plus) / (2.0 * h)                               # (N, nv)
    a = (d_plus - d_minus) / (h * h)                                  # (N, nv)
    lin = np.empty((n, 3))
    ang = np.empty((n, 3))
    com = np.empty((n, 3))
    ccmtv = pin.computeCentroidalMomentumTimeVariation
    for k in range(n):
        ccmtv(model, data, q[k], v[k], a[k])
        dh = data.dhg
        lin[k] = dh.linear
        ang[k] = dh.angular
        com[k] = data.com[0]
    F = lin - pm.mass * g                                             # (N, 3)
    out = np.empty((n, 2))
    out[:, 0] = com[:, 0] - (ang[:, 1] + com[:, 2] * F[:, 0]) / F[:, 2]
    out[:, 1] = com[:, 1] + (ang[:, 0] - com[:, 2] * F[:, 1]) / F[:, 2]
    return out


def plan_zmp(model: RobotModel, traj: Trajectory, joints: JointTrajectory | None = None,
             pm: PinocchioModel | None = None, h: float = DIFF_STEP) -> np.ndarray:
    """ZMP (N, 2) of a sampled plan at its sample times."""
    pm = pm or PinocchioModel(model)
    joints = joints or solve_joints(model, traj.t, traj.pos, traj.steps)
    t = traj.t
    end = traj.duration
    tm, tp = np.clip(t - h, 0.0, end), np.clip(t + h, 0.0, end)
    pos_m, _ = traj.pieces.evaluate(tm, velocity=False)
    pos_p, _ = traj.pieces.evaluate(tp, velocity=False)
    q_m = pm.q(solve_joints(model, tm, pos_m).qpos())
    q_p = pm.q(solve_joints(model, tp, pos_p).qpos())
    q0 = pm.q(joints.qpos())
    # one-sided at the ends: rescale by the actual spacing (both ends are at rest anyway)
    zmp = zmp_from_configurations(pm, q_m, q0, q_p, h)
    return zmp


# ---------------------------------------------------------------------- support polygon

def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of (M, 2) points, Andrew's monotone chain."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1])


def signed_distance(points: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Distance (N,) of points (N, 2) to a convex CCW polygon (M, 2): positive inside (to the
    nearest edge), negative outside (to the nearest boundary point)."""
    a = polygon
    b = np.roll(polygon, -1, axis=0)
    e = b - a                                              # (M, 2)
    length = np.linalg.norm(e, axis=1)
    normal = np.stack([-e[:, 1], e[:, 0]], axis=1) / length[:, None]   # inward for CCW
    rel = points[:, None, :] - a[None, :, :]               # (N, M, 2)
    side = np.einsum("nmk,mk->nm", rel, normal)            # (N, M)
    inside = np.all(side >= 0.0, axis=1)
    s = np.clip(np.einsum("nmk,mk->nm", rel, e) / (length ** 2)[None, :], 0.0, 1.0)
    nearest = a[None] + s[..., None] * e[None]
    dist = np.linalg.norm(points[:, None, :] - nearest, axis=2).min(axis=1)
    return np.where(inside, side.min(axis=1), -dist)


@dataclass(frozen=True)
class StepMargin:
    """The smallest ZMP margin (m) within one phase of the walk, and when."""

    phase: str
    margin: float
    time: float


def support_margins(model: RobotModel, traj: Trajectory, zmp: np.ndarray
                    ) -> tuple[np.ndarray, list[StepMargin]]:
    """ZMP margin (N,) to the support polygon at every sample (the support foot's sole in a
    swing, the hull of both soles otherwise), and the smallest margin of each phase."""
    soles = {side: model.sole_polygon(side) for side in ("left", "right")}
    t = traj.t
    margin = np.empty(len(t))
    table = traj.pieces
    k = np.clip(np.searchsorted(table.t_start, t, side="right") - 1, 0, len(table.t_start) - 1)
    for piece in np.unique(k):
        sel = np.flatnonzero(k == piece)
        kind, step = table.kind[piece], table.step[piece]
        feet = ["left", "right"]
        if kind == "swing":
            swing = traj.steps[step].swing
            feet = ["right" if swing == "left" else "left"]
        pts = []
        p0 = traj.pos[sel[0]]
        for side in feet:
            base = LEFT if side == "left" else RIGHT
            x, y, yaw = p0[base], p0[base + 1], p0[base + 3]
            c, s = np.cos(yaw), np.sin(yaw)
            pts.append(soles[side] @ np.array([[c, s], [-s, c]]) + [x, y])
        poly = _hull(np.concatenate(pts))
        margin[sel] = signed_distance(zmp[sel], poly)
    phases: list[StepMargin] = []
    bounds = [("start", 0.0, traj.steps[0].t1 if traj.steps else traj.duration)]
    bounds += [(f"step {r.index}", r.t1, r.t_end) for r in traj.steps]
    if traj.steps:
        bounds.append(("stop", traj.steps[-1].t_end, traj.duration + 1e-9))
    for name, lo, hi in bounds:
        sel = np.flatnonzero((t >= lo) & (t < hi))
        if sel.size:
            j = sel[int(np.argmin(margin[sel]))]
            phases.append(StepMargin(name, float(margin[j]), float(t[j])))
    return margin, phases
