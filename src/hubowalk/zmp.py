"""The ZMP of a planned whole-body motion, from multibody dynamics, and its margin to the
support polygon.

With the centroidal momentum rate ``dh_G = (dp, dL_G)`` of the whole robot (Pinocchio's
``computeCentroidalMomentumTimeVariation``: every link's mass and inertia, not the cart-table
approximation), the contact force and its moment about the centre of mass ``c`` are
``F = dp - m g`` and ``tau = dL_G``. The ZMP is the point ``p`` on the ground (z = 0) about
which the contact moment has no horizontal part::

    p_x = c_x - (tau_y + c_z F_x) / F_z,      p_y = c_y + (tau_x - c_z F_y) / F_z

Two implementations of the same quantity: :func:`zmp_from_configurations` calls Pinocchio
once per sample (the reference), :class:`hubowalk.centroidal.CentroidalDynamics` computes
all samples at once in numpy (6x faster, ``benchmarks/bench_logs.py``; the tests hold the two
to 1e-9 m). The planner takes the second unless it is given a :class:`PinocchioModel` or the
model has joints the batched form does not handle.

Velocities and accelerations come from the closed-form trajectory by central differences of
the configuration over ``h = 1e-4 s`` (on the Lie group, ``pinocchio.difference``). The three
configurations of a sample are evaluated on *one* piece of the trajectory, the one the sample
lies in, extended past its ends by its own closed form: so a sample at the first instant, the
last, or a piece boundary gets the one-sided limit (the motion of that piece), never a
difference clipped at the ends or straddling an acceleration jump.

:func:`planned_margins` evaluates the ZMP on a grid of every piece (both its ends included)
fine enough that the worst margin does not depend on any output rate.
"""

from __future__ import annotations

import math
import weakref
from dataclasses import dataclass

import numpy as np

from .centroidal import CentroidalDynamics, UnsupportedModelError
from .gait import LEFT, RIGHT, GaitConfig, PieceTable, StepRecord, Trajectory, build
from .joints import JointTrajectory, UnreachableError, solve_joints
from .model import LEG_JOINTS, ModelError, RobotModel
from .plan import Plan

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
        # MuJoCo's free joint places the root body in the world; Pinocchio's free flyer moves
        # it relative to the joint's placement, which some versions of its MJCF reader set to
        # the body's pos (pin 3.8: z = 0.64 for KHR-3, pin 4: identity)
        place = self.model.jointPlacements[1]
        self._place_t = np.array(place.translation)
        self._place_R = np.array(place.rotation)
        self._place_identity = bool(np.allclose(self._place_R, np.eye(3))
                                    and not np.any(self._place_t))

    def q(self, qpos: np.ndarray) -> np.ndarray:
        """MuJoCo qpos (N, nq) -> Pinocchio q (N, nq): the root's world pose taken back
        through the free flyer's placement (``M(q) = placement^-1 * pose``)."""
        q = np.ascontiguousarray(qpos[:, self._perm])
        if not self._place_identity:
            Rt = self._place_R.T
            q[:, :3] = (q[:, :3] - self._place_t) @ Rt.T
            if not np.allclose(self._place_R, np.eye(3)):
                for row in q:
                    M = self.pin.XYZQUATToSE3(row[:7])
                    M = self.pin.SE3(Rt @ M.rotation, M.translation)
                    row[:7] = self.pin.SE3ToXYZQUAT(M)
        return q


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
    joints = joints or solve_joints(model, traj.t, traj.pos, traj.steps)
    return zmp_on_pieces(model, traj.pieces, traj.t, piece_index(traj.pieces, traj.t), pm=pm,
                         h=h, joints=joints)


def _qpos_rows(joints: JointTrajectory, s: int, e: int) -> np.ndarray:
    """MuJoCo qpos (e - s, nq) of the samples s:e of ``joints`` (a block at a time: the
    whole walk's qpos at once is 30 MB of fresh memory to fault in, 0.06 s at 1 kHz)."""
    return np.concatenate([joints.root_pos[s:e], joints.root_quat[s:e], joints.q[s:e]],
                          axis=1)


def piece_index(table: PieceTable, t: np.ndarray) -> np.ndarray:
    """The piece (N,) each time (N,) lies in (``t_start <= t < t_end``; the ends clamped)."""
    return np.clip(np.searchsorted(table.t_start, t, side="right") - 1, 0,
                   len(table.t_start) - 1)


def zmp_on_pieces(model: RobotModel, table: PieceTable, t: np.ndarray, k: np.ndarray,
                  pm: PinocchioModel | None = None, h: float = DIFF_STEP,
                  q0: np.ndarray | None = None, joints: JointTrajectory | None = None
                  ) -> np.ndarray:
    """ZMP (N, 2) at times ``t`` (N,), each on piece ``k`` (N,): the configurations at
    ``t - h``, ``t``, ``t + h`` all from that piece's closed form (``q0``: MuJoCo qpos at
    ``t`` when already solved, or ``joints``: the solved joints at ``t``). With ``pm``
    Pinocchio computes it (once per sample), else the batched dynamics
    (:func:`batched_dynamics`) do.

    Long inputs are computed in blocks of :data:`BLOCK` samples (their arrays stay in the
    CPU's cache: the trajectory and the kinematics run 1.5-3x faster), which gives the same
    numbers, each sample's being its own; a pose out of reach is reported as in one go (the
    worst of all samples)."""
    n = len(t)

    def rows(s: int, e: int) -> np.ndarray | None:
        if joints is not None:
            return _qpos_rows(joints, s, e)
        return None if q0 is None else q0[s:e]

    if n > BLOCK:
        try:
            return np.concatenate([
                _zmp_on_pieces(model, table, t[s:s + BLOCK], k[s:s + BLOCK], pm, h,
                               rows(s, s + BLOCK))
                for s in range(0, n, BLOCK)])
        except UnreachableError:
            pass                        # raised again below, naming the worst of them all
    return _zmp_on_pieces(model, table, t, k, pm, h, rows(0, n))


#: samples of :func:`zmp_on_pieces` computed together
BLOCK = 8192


def _zmp_on_pieces(model: RobotModel, table: PieceTable, t: np.ndarray, k: np.ndarray,
                   pm: PinocchioModel | None, h: float, q0: np.ndarray | None) -> np.ndarray:
    """The ZMP of :func:`zmp_on_pieces`; a sample on a piece shorter than ``4 h`` (a 0.1 ms
    double support) is differentiated with a quarter of its piece as the step, so that
    ``t +- h`` stay near the piece whose closed form is read there."""
    d = table.t_end[k] - table.t_start[k]                              # (N,)
    short = d < 4.0 * h
    if short.any():
        out = np.empty((len(t), 2))
        long_ = ~short
        if long_.any():
            out[long_] = _zmp_fixed_step(model, table, t[long_], k[long_], pm, h,
                                        None if q0 is None else q0[long_])
        for dk in np.unique(d[short]):
            m = short & (d == dk)
            out[m] = _zmp_fixed_step(model, table, t[m], k[m], pm, 0.25 * float(dk),
                                     None if q0 is None else q0[m])
        return out
    return _zmp_fixed_step(model, table, t, k, pm, h, q0)


def _zmp_fixed_step(model: RobotModel, table: PieceTable, t: np.ndarray, k: np.ndarray,
                    pm: PinocchioModel | None, h: float, q0: np.ndarray | None) -> np.ndarray:
    pos_m, _ = table.evaluate_on(k, t - h)
    pos_p, _ = table.evaluate_on(k, t + h)
    if q0 is None:
        pos0, _ = table.evaluate_on(k, t)
        q0 = solve_joints(model, t, pos0).qpos()
    q_m = solve_joints(model, t - h, pos_m).qpos()
    q_p = solve_joints(model, t + h, pos_p).qpos()
    if pm is None:
        dynamics = batched_dynamics(model)
        if dynamics is not None:
            try:
                return dynamics.zmp(q_m, q0, q_p, h)
            except UnsupportedModelError:
                pass
        pm = PinocchioModel(model)
    return zmp_from_configurations(pm, pm.q(q_m), pm.q(q0), pm.q(q_p), h)


_DYNAMICS: "weakref.WeakKeyDictionary[RobotModel, CentroidalDynamics | None]" = \
    weakref.WeakKeyDictionary()


def batched_dynamics(model: RobotModel) -> CentroidalDynamics | None:
    """The batched centroidal dynamics of ``model`` (made once per model), or None when the
    model has joints they do not handle (then Pinocchio computes the ZMP). The joints a plan
    holds at 0 (all but the legs') are declared still."""
    if model not in _DYNAMICS:
        legs = {name for names in LEG_JOINTS.values() for name in names}
        still = tuple(name for name in model.joint_names if name not in legs)
        try:
            _DYNAMICS[model] = CentroidalDynamics(model, still)
        except UnsupportedModelError:
            _DYNAMICS[model] = None
    return _DYNAMICS[model]


# ---------------------------------------------------------------------- support polygon

def _hull(points: np.ndarray) -> np.ndarray:
    """Convex hull (counter-clockwise) of (M, 2) points, Andrew's monotone chain."""
    pts = sorted(set(map(tuple, np.round(points, 12))))
    if len(pts) < 3:
        return np.array(pts)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list[tuple[float, ...]] = []
    upper: list[tuple[float, ...]] = []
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
    length = np.sqrt(e[:, 0] * e[:, 0] + e[:, 1] * e[:, 1])
    nx, ny = -e[:, 1] / length, e[:, 0] / length           # inward normals for CCW (M,)
    # in components, (N, M) each: side = rel . normal, s = clip(rel . e / |e|^2, 0, 1)
    px, py = points[:, :1], points[:, 1:2]                 # (N, 1)
    rx, ry = px - a[:, 0], py - a[:, 1]                    # (N, M)
    side = rx * nx + ry * ny
    inside = np.all(side >= 0.0, axis=1)
    s = np.clip((rx * e[:, 0] + ry * e[:, 1]) / (length ** 2), 0.0, 1.0)
    dx, dy = px - (a[:, 0] + s * e[:, 0]), py - (a[:, 1] + s * e[:, 1])
    dist = np.sqrt(dx * dx + dy * dy).min(axis=1)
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
    ordered = bool(np.all(np.diff(t) >= 0))    # then each piece's samples are one slice
    for piece in np.unique(k):
        if ordered:
            sel = np.arange(np.searchsorted(k, piece, side="left"),
                            np.searchsorted(k, piece, side="right"))
        else:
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
        if ordered:
            sel = np.arange(np.searchsorted(t, lo, side="left"),
                            np.searchsorted(t, hi, side="left"))
        else:
            sel = np.flatnonzero((t >= lo) & (t < hi))
        if sel.size:
            j = sel[int(np.argmin(margin[sel]))]
            phases.append(StepMargin(name, float(margin[j]), float(t[j])))
    return margin, phases


# ---------------------------------------------------------------------- planned margins

#: grid spacing of :func:`planned_margins` (s): every piece gets at least this density,
#: both its ends included
MARGIN_RESOLUTION = 5e-4


@dataclass(frozen=True)
class PlannedMargins:
    """The ZMP margin (m) of a planned motion to its support polygon, on a fine grid.

    ``worst``: the smallest margin anywhere (start, swings, double supports, stop), at
    ``worst_time`` (s); ``single_worst`` and ``single_p05``: the smallest and the 5th
    percentile (time-weighted: the grid is uniform within each piece) in single support;
    ``outside``: the fraction of the walk's time with the ZMP outside its polygon.
    """

    worst: float
    worst_time: float
    single_worst: float
    single_p05: float
    outside: float
    resolution: float


def support_polygon(model: RobotModel, pos: np.ndarray, feet: list[str]) -> np.ndarray:
    """Convex hull (M, 2) of the soles of ``feet`` at the ankle poses in ``pos`` (12,)."""
    pts = []
    for side in feet:
        base = LEFT if side == "left" else RIGHT
        x, y, yaw = pos[base], pos[base + 1], pos[base + 3]
        c, s = np.cos(yaw), np.sin(yaw)
        pts.append(model.sole_polygon(side) @ np.array([[c, s], [-s, c]]) + [x, y])
    return _hull(np.concatenate(pts))


def margins_on_grid(model: RobotModel, table: PieceTable, steps: tuple[StepRecord, ...],
                    resolution: float = MARGIN_RESOLUTION, pm: PinocchioModel | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Times (N,), pieces (N,), ZMP (N, 2), margins (N,) and single-support flags (N,) on a
    grid that has
    every piece's two ends and at least one point every ``resolution`` seconds inside it
    (each point evaluated on its own piece: :func:`zmp_on_pieces`)."""
    ts, ks = [], []
    for i in range(len(table.t_start)):
        a, b = float(table.t_start[i]), float(table.t_end[i])
        n = max(2, int(math.ceil((b - a) / resolution)) + 1)
        tk = np.linspace(a, b, n)
        ts.append(tk)
        ks.append(np.full(n, i))
    t, k = np.concatenate(ts), np.concatenate(ks)
    zmp = zmp_on_pieces(model, table, t, k, pm=pm)
    margin = np.empty(len(t))
    single = np.zeros(len(t), dtype=bool)
    for piece in range(len(table.t_start)):
        sel = k == piece
        feet = ["left", "right"]
        if table.kind[piece] == "swing":
            swing = steps[table.step[piece]].swing
            feet = ["right" if swing == "left" else "left"]
            single[sel] = True
        pos, _ = table.evaluate_on(np.array([piece]), np.array([table.t_start[piece]]))
        margin[sel] = signed_distance(zmp[sel], support_polygon(model, pos[0], feet))
    return t, k, zmp, margin, single


def planned_margins(plan: Plan, model: RobotModel, resolution: float = MARGIN_RESOLUTION,
                    config: GaitConfig | None = None, pm: PinocchioModel | None = None
                    ) -> PlannedMargins:
    """The planned ZMP margins of ``plan`` on ``model`` (:class:`PlannedMargins`), whatever
    rate the plan is sampled at: every piece on a grid of ``resolution`` seconds with both
    its ends (where the worst usually is: just after lift-off)."""
    config = config or model.gait_config(plan)
    gen = build(plan.steps, config)
    table = PieceTable.from_pieces(gen.pieces)
    t, k, _, margin, single = margins_on_grid(model, table, tuple(gen.records), resolution,
                                              pm)
    # time weights: the grid is uniform within a piece, so weight each point by its spacing
    counts = np.bincount(k, minlength=len(table.t_start))
    w = (table.t_end - table.t_start)[k] / counts[k]
    j = int(np.argmin(margin))
    ss = margin[single]
    if ss.size:
        order = np.argsort(ss)
        cw = np.cumsum(w[single][order])
        p05 = float(ss[order][np.searchsorted(cw, 0.05 * cw[-1])])
        single_worst = float(ss.min())
    else:
        p05 = single_worst = math.nan
    return PlannedMargins(worst=float(margin[j]), worst_time=float(t[j]),
                          single_worst=single_worst, single_p05=p05,
                          outside=float(w[margin < 0.0].sum() / w.sum()),
                          resolution=resolution)
