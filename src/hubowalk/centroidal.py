"""The ZMP of a whole-body motion from the robot's centroidal dynamics, for many samples at
once in numpy: the same quantity as Pinocchio's ``computeCentroidalMomentumTimeVariation``
(:func:`hubowalk.zmp.zmp_from_configurations`, which calls Pinocchio once per sample), from
the same configurations and the same differences, without a call per sample.

Inputs: MuJoCo configurations (N, nq) at ``t - h``, ``t`` and ``t + h``. Velocities and
accelerations are the central differences Pinocchio's path takes on the Lie group::

    d- = q(t) (-) q(t - h),   d+ = q(t + h) (-) q(t),   v = (d- + d+) / 2h,   a = (d+ - d-) / h^2

(``(-)``: ``q1 - q0`` for a hinge; for the free root ``log6(M0^-1 M1)``, the twist in the
root's own frame, Pinocchio's ``difference``). Then, exactly for these ``(q, v, a)``, a
forward pass down the tree (every body's world frame ``F``, angular velocity ``w`` and
acceleration ``w'``, the classical acceleration ``p''`` of its origin)::

    F_b  = F_p C_b Rz(q_b)                       (joint frame: its Z is the hinge axis)
    w_b  = w_p + z_b qd_b,        w'_b = w'_p + z_b qdd_b + (w_p x z_b) qd_b
    p''_b = p''_p + w'_p x r + w_p x (w_p x r),   r = F_p o_b (the body's offset)

and each body's centre of mass ``c_i = p_i + F_i d_i`` with ``c''_i = p''_i + w'_i x e +
w_i x (w_i x e)`` (``e = F_i d_i``). The rate of the centroidal momentum::

    dp    = sum_i m_i c''_i = m c''
    dL_G  = sum_i [ m_i (c_i - c) x c''_i + F_i (I_i w_i' + w_i x I_i w_i) ]   (I_i, w_i in F_i)

The contact wrench is ``F = dp - m g``, ``tau = dL_G`` about the centre of mass ``c``, and
the ZMP (ground z = 0) the point where its moment has no horizontal part::

    p_x = c_x - (tau_y + c_z F_x) / F_z,      p_y = c_y + (tau_x - c_z F_y) / F_z

Bodies without a joint (the torso and arms) and bodies whose joints are declared ``still``
(held at 0, such as a plan's ankle compliance) are merged into their moving parent as one
rigid body (mass, centre, inertia by the parallel-axis theorem), which changes nothing but
the work; a batch in which a still joint is not at 0 is computed with every joint moving. Models this module does not handle (a moving joint that is not a hinge at its body's
origin, two moving hinges on one body, mass fixed to the world) raise
:class:`UnsupportedModelError`; :mod:`hubowalk.zmp` then takes Pinocchio's path.

The arithmetic is elementwise over the samples (no BLAS call whose blocking could depend on
N): a sample's ZMP is the same whether computed alone or among others.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .errors import HubowalkError
from .model import RobotModel

#: gravity (m/s^2) of Pinocchio's models (``model.gravity``), which the ZMP is checked against
GRAVITY = 9.81

#: samples computed together (the arrays of a block stay in the CPU's cache)
BLOCK = 4096


class UnsupportedModelError(HubowalkError):
    """A model whose joints the batched dynamics do not handle (see the module docstring)."""


@dataclass(frozen=True)
class _Body:
    """One moving body of the merged tree: its parent (index in the moving list, -1 for the
    root), the constant rotation ``C`` (3, 3) and offset ``o`` (3,) from the parent's joint
    frame to this body's at a zero joint angle, its hinge's qpos address, and the merged
    inertia in its joint frame: mass, centre ``d`` (3,), inertia about the centre (3, 3)."""

    parent: int
    C: np.ndarray
    o: np.ndarray
    qadr: int
    mass: float
    d: np.ndarray
    inertia: np.ndarray


def _quat_mat(q: np.ndarray) -> np.ndarray:
    """Rotation (3, 3) of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                     [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                     [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]])


def _axis_frame(axis: np.ndarray) -> np.ndarray:
    """A rotation (3, 3) whose third column is the unit ``axis`` (identity for +Z)."""
    a = axis / np.linalg.norm(axis)
    if np.allclose(a, [0.0, 0.0, 1.0]):
        return np.eye(3)
    helper = np.array([1.0, 0.0, 0.0]) if abs(a[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = np.cross(helper, a)
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(a, x), a])


class _Inertia:
    """A rigid collection of masses in one frame: mass, first moment, inertia about the
    frame's origin."""

    def __init__(self) -> None:
        self.mass = 0.0
        self.moment = np.zeros(3)
        self.origin_inertia = np.zeros((3, 3))

    def add(self, mass: float, centre: np.ndarray, inertia: np.ndarray) -> None:
        """A body of ``mass`` with its centre at ``centre`` and ``inertia`` about it (this
        frame's axes)."""
        self.mass += mass
        self.moment += mass * centre
        self.origin_inertia += inertia + mass * (centre @ centre * np.eye(3)
                                                 - np.outer(centre, centre))

    def about_centre(self) -> tuple[float, np.ndarray, np.ndarray]:
        if self.mass <= 0.0:
            return 0.0, np.zeros(3), np.zeros((3, 3))
        c = self.moment / self.mass
        return self.mass, c, self.origin_inertia - self.mass * (c @ c * np.eye(3)
                                                                 - np.outer(c, c))


class CentroidalDynamics:
    """The batched ZMP of one model (see the module docstring)."""

    def __init__(self, model: RobotModel, still: tuple[str, ...] = ()) -> None:
        import mujoco

        mj = model.mj
        self.nq = mj.nq
        J = mujoco.mjtJoint
        if mj.nbody < 2 or mj.body_jntnum[1] != 1 or \
                mj.jnt_type[mj.body_jntadr[1]] != J.mjJNT_FREE:
            raise UnsupportedModelError(f"{model.path}: the first body is not on a free joint")
        self._hinges: dict[int, tuple[int, np.ndarray]] = {}   # body -> (qpos adr, axis)
        self._others: dict[int, list[int]] = {}                # body -> qpos adrs of the rest
        for j in range(mj.njnt):
            b = int(mj.jnt_bodyid[j])
            if b == 1:
                continue
            kind = mj.jnt_type[j]
            if kind == J.mjJNT_HINGE and not np.any(mj.jnt_pos[j]):
                if b in self._hinges:
                    self._others.setdefault(b, []).append(int(mj.jnt_qposadr[j]))
                else:
                    self._hinges[b] = (int(mj.jnt_qposadr[j]), mj.jnt_axis[j].copy())
            else:
                raise UnsupportedModelError(f"{model.path}: joint {mj.joint(j).name} is not "
                                            "a hinge at its body's origin")
        root_of = np.zeros(mj.nbody, dtype=int)
        for b in range(1, mj.nbody):
            root_of[b] = b if mj.body_parentid[b] == 0 else root_of[mj.body_parentid[b]]
        for b in range(2, mj.nbody):
            if root_of[b] != 1 and mj.body_mass[b] > 0.0:
                raise UnsupportedModelError(f"{model.path}: body {mj.body(b).name} has mass "
                                            "but is not part of the robot")
        still_adr = {int(mj.jnt_qposadr[mj.joint(name).id]) for name in still}
        self._still = frozenset(b for b, (adr, _) in self._hinges.items() if adr in still_adr)
        self._mj = mj
        self._trees: dict[frozenset[int], tuple[_Body, ...]] = {}
        self.mass = float(sum(mj.body_mass[b] for b in range(1, mj.nbody) if root_of[b] == 1))

    def _tree(self, moving: frozenset[int]) -> tuple[_Body, ...]:
        """The merged tree when the bodies ``moving`` have a moving hinge (cached)."""
        if moving in self._trees:
            return self._trees[moving]
        mj = self._mj
        # per MuJoCo body: the moving body it is fixed to (its anchor), and its pose in the
        # anchor's joint frame (rotation, position)
        anchor = np.full(mj.nbody, -1)
        pose: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        index: dict[int, int] = {}
        frames: list[np.ndarray] = []          # joint frame B (3, 3) of each moving body
        specs: list[tuple[int, np.ndarray, np.ndarray, int]] = []
        inertias: list[_Inertia] = []
        for b in range(1, mj.nbody):
            parent = int(mj.body_parentid[b])
            if parent == 0 and b != 1:
                continue                       # a static body of the world, massless
            R_off, p_off = _quat_mat(mj.body_quat[b]), mj.body_pos[b].copy()
            if b == 1:
                index[b] = 0
                frames.append(np.eye(3))
                specs.append((-1, np.eye(3), np.zeros(3), -1))
                inertias.append(_Inertia())
                anchor[b], pose[b] = 0, (np.eye(3), np.zeros(3))
            elif b in moving:
                k = len(frames)
                a = anchor[parent]
                Ra, pa = pose[parent]              # parent body in the anchor's joint frame
                B = _axis_frame(self._hinges[b][1])
                frames.append(B)
                specs.append((int(a), Ra @ R_off @ B, pa + Ra @ p_off, self._hinges[b][0]))
                inertias.append(_Inertia())
                index[b] = k
                anchor[b], pose[b] = k, (B.T, np.zeros(3))    # body frame = B . joint frame
            else:
                a = anchor[parent]
                Ra, pa = pose[parent]
                anchor[b], pose[b] = a, (Ra @ R_off, pa + Ra @ p_off)
            if mj.body_mass[b] > 0.0:
                R, p = pose[b]
                Ri = R @ _quat_mat(mj.body_iquat[b])
                inertias[anchor[b]].add(float(mj.body_mass[b]), p + R @ mj.body_ipos[b],
                                        Ri @ np.diag(mj.body_inertia[b]) @ Ri.T)
        bodies = []
        for (parent, C, o, qadr), inertia in zip(specs, inertias):
            m, d, I = inertia.about_centre()
            bodies.append(_Body(parent, C, o, qadr, m, d, I))
        self._trees[moving] = tuple(bodies)
        return self._trees[moving]

    def zmp(self, qpos_m: np.ndarray, qpos: np.ndarray, qpos_p: np.ndarray, h: float
            ) -> np.ndarray:
        """ZMP (N, 2) from MuJoCo configurations (N, nq) at t - h, t, t + h."""
        qpos_m, qpos, qpos_p = (np.asarray(q, dtype=float).reshape(-1, self.nq)
                                for q in (qpos_m, qpos, qpos_p))
        moving = frozenset(self._hinges) - self._still
        if any(np.any(q[:, self._hinges[b][0]]) for b in self._still
               for q in (qpos_m, qpos, qpos_p)):
            moving = frozenset(self._hinges)
        for b, adrs in self._others.items():
            if any(np.any(q[:, adr]) for adr in adrs for q in (qpos_m, qpos, qpos_p)):
                raise UnsupportedModelError(f"body {self._mj.body(b).name}: more than one "
                                            "moving hinge")
        tree = self._tree(moving)
        n = len(qpos)
        out = np.empty((n, 2))
        for s in range(0, n, BLOCK):
            e = min(n, s + BLOCK)
            out[s:e] = _zmp_block(tree, self.mass, qpos_m[s:e], qpos[s:e], qpos_p[s:e], h)
        return out


# ---------------------------------------------------------------------- arithmetic
# vectors (3, n): one contiguous row per component; a rotation is the list of its three
# columns, each a vector (3, n). Everything is elementwise; products with constant matrices
# skip their zeros and ones (the offsets and axes of a robot are mostly axis-aligned).

def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(a)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


def _combine(terms: list[tuple[float, np.ndarray]], like: np.ndarray) -> np.ndarray:
    """sum of coefficient * array, skipping zero coefficients and multiplications by 1."""
    out = None
    for coef, x in terms:
        if coef == 0.0:
            continue
        term = x if coef == 1.0 else -x if coef == -1.0 else coef * x
        out = term if out is None else out + term
    return np.zeros_like(like) if out is None else out


def _mat_const(F: list[np.ndarray], C: np.ndarray) -> list[np.ndarray]:
    """F C for a constant C (3, 3): column j is sum_k C[k, j] F_k."""
    return [_combine([(float(C[k, j]), F[k]) for k in range(3)], F[0]) for j in range(3)]


def _apply_const(F: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """F v for a constant v (3,)."""
    return _combine([(float(v[k]), F[k]) for k in range(3)], F[0])


def _apply(F: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """F v, v (3, n)."""
    return F[0] * v[0] + F[1] * v[1] + F[2] * v[2]


def _apply_t(F: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """F^T v, v (3, n)."""
    out = np.empty_like(v)
    for k in range(3):
        out[k] = F[k][0] * v[0] + F[k][1] * v[1] + F[k][2] * v[2]
    return out


def _const_apply(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """M v for a constant M (3, 3), v (3, n)."""
    out = np.empty_like(v)
    for i in range(3):
        out[i] = _combine([(float(M[i, k]), v[k]) for k in range(3)], v[0])
    return out


def quat_to_mat(q: np.ndarray) -> list[np.ndarray]:
    """Rotations (columns, each (3, n)) of unit quaternions (4, n) as (w, x, y, z)."""
    w, x, y, z = q
    return [np.stack([1 - 2 * (y * y + z * z), 2 * (x * y + w * z), 2 * (x * z - w * y)]),
            np.stack([2 * (x * y - w * z), 1 - 2 * (x * x + z * z), 2 * (y * z + w * x)]),
            np.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])]


def log6(R: list[np.ndarray], p: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pinocchio's ``log6`` of rigid motions (R: columns (3, n) each, p (3, n)): the twist
    (linear (3, n), angular (3, n)) whose exponential they are::

        w = theta / (2 sin theta) (R32 - R23, R13 - R31, R21 - R12),   theta = |w|
        v = alpha p - w x p / 2 + beta (w . p) w,
        alpha = theta sin theta / (2 (1 - cos theta)) = (theta / 2) cot(theta / 2),
        beta = 1/theta^2 - sin theta / (2 theta (1 - cos theta))

    (series in theta below 1e-3: alpha = 1 - theta^2/12 - theta^4/720, beta = 1/12 +
    theta^2/720, theta / sin theta = 1 + theta^2/6 + 7 theta^4/360)."""
    vee = np.stack([R[1][2] - R[2][1], R[2][0] - R[0][2], R[0][1] - R[1][0]])
    s = 0.5 * np.sqrt(vee[0] * vee[0] + vee[1] * vee[1] + vee[2] * vee[2])
    c = 0.5 * (R[0][0] + R[1][1] + R[2][2] - 1.0)
    theta = np.arctan2(s, c)
    t2 = theta * theta
    small = theta < 1e-3
    if small.all():
        ratio = 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0
        alpha = 1.0 - t2 / 12.0 - t2 * t2 / 720.0
        beta = 1.0 / 12.0 + t2 / 720.0
    else:
        # 1 - cos theta = 2 sin^2(theta / 2), not 1 - c: c carries the trace's rounding,
        # which 1 - c would amplify by 1 / theta^2
        half = 0.5 * theta
        sh = np.sin(half)
        with np.errstate(divide="ignore", invalid="ignore"):
            ratio = np.where(small, 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0, theta / s)
            alpha = np.where(small, 1.0 - t2 / 12.0 - t2 * t2 / 720.0,
                             half * np.cos(half) / sh)
            beta = np.where(small, 1.0 / 12.0 + t2 / 720.0,
                            1.0 / t2 - s / (4.0 * theta * sh * sh))
    w = (0.5 * ratio) * vee
    v = alpha * p - 0.5 * _cross(w, p) + (beta * (w[0] * p[0] + w[1] * p[1] + w[2] * p[2])) * w
    return v, w


def _root_difference(p0: np.ndarray, R0: list[np.ndarray], p1: np.ndarray,
                     R1: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """``log6(M0^-1 M1)`` of root poses: the twist from pose 0 to pose 1 in frame 0."""
    R = [_apply_t(R0, col) for col in R1]             # R0^T R1, column by column
    return log6(R, _apply_t(R0, p1 - p0))


def _zmp_block(tree: tuple[_Body, ...], mass: float, qm: np.ndarray, q0: np.ndarray,
               qp: np.ndarray, h: float) -> np.ndarray:
    """ZMP (n, 2) of one block of samples (see the module docstring); configurations
    (n, nq)."""
    qm, q0, qp = (np.ascontiguousarray(q.T) for q in (qm, q0, qp))       # (nq, n)
    Rm, R0, Rp = (quat_to_mat(q[3:7]) for q in (qm, q0, qp))
    vm, wm = _root_difference(qm[:3], Rm, q0[:3], R0)
    vp, wp = _root_difference(q0[:3], R0, qp[:3], Rp)
    v_lin, v_ang = (vm + vp) / (2.0 * h), (wm + wp) / (2.0 * h)       # root twist (local)
    a_lin, a_ang = (vp - vm) / (h * h), (wp - wm) / (h * h)
    F = [R0]
    pos = [q0[:3]]
    omega = [_apply(R0, v_ang)]
    alpha = [_apply(R0, a_ang)]
    acc = [_apply(R0, a_lin + _cross(v_ang, v_lin))]
    lin = np.zeros_like(pos[0])         # sum m_i c''_i
    first = np.zeros_like(pos[0])       # sum m_i c_i
    ang = np.zeros_like(pos[0])         # sum m_i c_i x c''_i + F_i (I w' + w x I w)
    for k, b in enumerate(tree):
        if k:
            p = b.parent
            Fp, wp_, ap = F[p], omega[p], alpha[p]
            d_minus = q0[b.qadr] - qm[b.qadr]
            d_plus = qp[b.qadr] - q0[b.qadr]
            qd = (d_minus + d_plus) / (2.0 * h)
            qdd = (d_plus - d_minus) / (h * h)
            G = _mat_const(Fp, b.C)
            c, s = np.cos(q0[b.qadr]), np.sin(q0[b.qadr])
            F.append([G[0] * c + G[1] * s, G[1] * c - G[0] * s, G[2]])
            z = G[2]
            omega.append(wp_ + z * qd)
            alpha.append(ap + z * qdd + _cross(wp_, z) * qd)
            if np.any(b.o):
                r = _apply_const(Fp, b.o)
                pos.append(pos[p] + r)
                acc.append(acc[p] + _cross(ap, r) + _cross(wp_, _cross(wp_, r)))
            else:
                pos.append(pos[p])
                acc.append(acc[p])
        if b.mass <= 0.0:
            continue
        Fb, w, wd = F[k], omega[k], alpha[k]
        if np.any(b.d):
            e = _apply_const(Fb, b.d)
            cb = pos[k] + e
            cdd = acc[k] + _cross(wd, e) + _cross(w, _cross(w, e))
        else:
            cb, cdd = pos[k], acc[k]
        wl, wdl = _apply_t(Fb, w), _apply_t(Fb, wd)
        tau = _const_apply(b.inertia, wdl) + _cross(wl, _const_apply(b.inertia, wl))
        lin += b.mass * cdd
        first += b.mass * cb
        ang += b.mass * _cross(cb, cdd) + _apply(Fb, tau)
    com = first / mass
    tau = ang - _cross(com, lin)        # dL about the centre of mass
    fx, fy, fz = lin[0], lin[1], lin[2] + mass * GRAVITY     # F = dp - m g, g = (0, 0, -9.81)
    out = np.empty((len(fx), 2))
    out[:, 0] = com[0] - (tau[1] + com[2] * fx) / fz
    out[:, 1] = com[1] + (tau[0] - com[2] * fy) / fz
    return out
