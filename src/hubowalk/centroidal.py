"""The ZMP of a whole-body motion from the robot's centroidal dynamics, for many samples at
once in numpy: the same quantity as Pinocchio's ``computeCentroidalMomentumTimeVariation``
(:func:`hubowalk.zmp.zmp_from_configurations`, which calls Pinocchio once per sample), from
the same configurations and the same differences, without a call per sample.

Inputs: MuJoCo configurations (N, nq) at ``t - h``, ``t`` and ``t + h``. Velocities and
accelerations are the central differences Pinocchio's path takes on the Lie group::

    d- = q(t) (-) q(t - h),   d+ = q(t + h) (-) q(t),   v = (d- + d+) / 2h,   a = (d+ - d-) / h^2

(``(-)``: ``q1 - q0`` for a hinge; for the free root ``log6(M0^-1 M1)``, the twist in the
root's own frame, Pinocchio's ``difference``). Then, exactly for these ``(q, v, a)``,
recursive Newton-Euler in every body's own joint frame (its Z the hinge axis; ``R = C
Rz(q)`` the rotation from a body's frame to its parent's, ``C`` and the offset ``o``
constant). Down the tree, the angular velocity ``w``, angular acceleration ``w'`` and the
classical acceleration ``a`` of the origin *minus gravity* (the root's: ``R0^T (p'' - g)``,
so that gravity needs no term of its own)::

    w_c  = R^T w_p + e_z qd
    w'_c = R^T w'_p + e_z qdd + w_c x e_z qd
    a_c  = R^T (a_p + w'_p x o + w_p x (w_p x o))

each body's wrench about its origin (mass ``m``, centre ``d``, inertia ``I`` about the
centre, all in its frame)::

    f = m (a + w' x d + w x (w x d)),      n = I w' + w x I w + d x f

and up the tree, children to parents: ``f_p += R f_c``, ``n_p += R n_c + o x R f_c``. At the
root this is the wrench the floor must give, about the root's origin ``o`` (world axes: ``F =
R0 f``, ``tau = R0 n``; ``F = dp - m g`` and ``tau`` the rate of the momentum's moment about
``o`` less gravity's, what Pinocchio's centroidal momentum rate gives moved from the centre
of mass to ``o``). The ZMP (ground z = 0) is the point where the wrench's moment has no
horizontal part::

    p_x = o_x - (tau_y + o_z F_x) / F_z,      p_y = o_y + (tau_x - o_z F_y) / F_z

Bodies without a joint (the torso and arms) and bodies whose joints are declared ``still``
(held at 0, such as a plan's ankle compliance) are merged into their moving parent as one
rigid body (mass, centre, inertia by the parallel-axis theorem), which changes nothing but
the work; a batch in which a still joint is not at 0 is computed with every joint moving.
Models this module does not handle (a moving joint that is not a hinge at its body's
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
        self._trees: dict[frozenset[int], tuple[_Step, ...]] = {}
        self.mass = float(sum(mj.body_mass[b] for b in range(1, mj.nbody) if root_of[b] == 1))

    def _tree(self, moving: frozenset[int]) -> tuple["_Step", ...]:
        """The merged tree when the bodies ``moving`` have a moving hinge (cached)."""
        if moving in self._trees:
            return self._trees[moving]
        mj = self._mj
        # per MuJoCo body: the moving body it is fixed to (its anchor), and its pose in the
        # anchor's joint frame (rotation, position)
        anchor = np.full(mj.nbody, -1)
        pose: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        frames: list[np.ndarray] = []          # joint frame B (3, 3) of each moving body
        specs: list[tuple[int, np.ndarray, np.ndarray, int]] = []
        inertias: list[_Inertia] = []
        for b in range(1, mj.nbody):
            parent = int(mj.body_parentid[b])
            if parent == 0 and b != 1:
                continue                       # a static body of the world, massless
            R_off, p_off = _quat_mat(mj.body_quat[b]), mj.body_pos[b].copy()
            if b == 1:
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
        self._trees[moving] = _steps(tuple(bodies))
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
        steps = self._tree(moving)
        n = len(qpos)
        out = np.empty((n, 2))
        for s in range(0, n, BLOCK):
            e = min(n, s + BLOCK)
            out[s:e] = _zmp_block(steps, self.mass, qpos_m[s:e], qpos[s:e], qpos_p[s:e], h)
        return out


# ---------------------------------------------------------------------- arithmetic
# A vector of n samples is a tuple of three (n,) arrays (the root's, in log6, a (3, n) array);
# a rotation of n samples the list of its three columns, each (3, n). Products with the
# constant matrices of the tree skip their zeros and ones (a robot's offsets and axes are
# mostly axis-aligned: a signed permutation costs at most its negations).

def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty_like(a)
    out[0] = a[1] * b[2] - a[2] * b[1]
    out[1] = a[2] * b[0] - a[0] * b[2]
    out[2] = a[0] * b[1] - a[1] * b[0]
    return out


def _apply(F: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """F v, v (3, n)."""
    return F[0] * v[0] + F[1] * v[1] + F[2] * v[2]


def _apply_t(F: list[np.ndarray], v: np.ndarray) -> np.ndarray:
    """F^T v, v (3, n)."""
    out = np.empty_like(v)
    for k in range(3):
        out[k] = F[k][0] * v[0] + F[k][1] * v[1] + F[k][2] * v[2]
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


def _sparse(M: np.ndarray) -> tuple[tuple[tuple[float, int], ...], ...]:
    """For each row i of a constant M (3, 3): its nonzero (coefficient, column) pairs."""
    return tuple(tuple((float(M[i, k]), k) for k in range(3) if M[i, k] != 0.0)
                 for i in range(3))


def _lin(terms: tuple[tuple[float, int], ...], v: tuple, zero: np.ndarray) -> np.ndarray:
    out = None
    for coef, k in terms:
        x = v[k]
        term = x if coef == 1.0 else -x if coef == -1.0 else coef * x
        out = term if out is None else out + term
    return zero if out is None else out


def _mv(S, v: tuple, zero: np.ndarray) -> tuple:
    """M v for a constant M given by :func:`_sparse`, v a tuple of three (n,) arrays."""
    return (_lin(S[0], v, zero), _lin(S[1], v, zero), _lin(S[2], v, zero))


def _cr(a: tuple, b: tuple) -> tuple:
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def _add(a: tuple, b: tuple) -> tuple:
    return (a[0] + b[0], a[1] + b[1], a[2] + b[2])


def _skew(o: np.ndarray) -> np.ndarray:
    """[o]x (3, 3): [o]x f = o x f."""
    return np.array([[0.0, -o[2], o[1]], [o[2], 0.0, -o[0]], [-o[1], o[0], 0.0]])


@dataclass(frozen=True)
class _Step:
    """One body of the merged tree as the arithmetic uses it: sparse constant matrices."""

    parent: int
    qadr: int
    to_child: tuple          # C^T
    to_parent: tuple         # C
    cross_o: tuple | None    # w -> w x o  (-[o]x), None when o = 0
    o_cross: tuple | None    # f -> o x f  ([o]x)
    mass: float
    cross_d: tuple | None    # w -> w x d
    d_cross: tuple | None    # f -> d x f
    inertia: tuple


def _steps(tree: tuple[_Body, ...]) -> tuple[_Step, ...]:
    out = []
    for b in tree:
        has_o, has_d = bool(np.any(b.o)), bool(np.any(b.d))
        out.append(_Step(b.parent, b.qadr, _sparse(b.C.T), _sparse(b.C),
                         _sparse(-_skew(b.o)) if has_o else None,
                         _sparse(_skew(b.o)) if has_o else None, b.mass,
                         _sparse(-_skew(b.d)) if has_d else None,
                         _sparse(_skew(b.d)) if has_d else None, _sparse(b.inertia)))
    return tuple(out)


def _zmp_block(steps: tuple[_Step, ...], mass: float, qm: np.ndarray, q0: np.ndarray,
                      qp: np.ndarray, h: float) -> np.ndarray:
    """ZMP (n, 2) of one block of samples, by recursive Newton-Euler in the bodies' own
    frames; configurations (n, nq); vectors as tuples of three (n,) arrays."""
    qm, q0, qp = (np.ascontiguousarray(q.T) for q in (qm, q0, qp))       # (nq, n)
    zero = np.zeros(q0.shape[1])
    Rm, R0, Rp = (quat_to_mat(q[3:7]) for q in (qm, q0, qp))
    vm, wm = _root_difference(qm[:3], Rm, q0[:3], R0)
    vp, wp = _root_difference(q0[:3], R0, qp[:3], Rp)
    v_lin, v_ang = (vm + vp) / (2.0 * h), (wm + wp) / (2.0 * h)       # root twist (local)
    a_lin, a_ang = (vp - vm) / (h * h), (wp - wm) / (h * h)
    up = np.stack([R0[0][2], R0[1][2], R0[2][2]])                     # R0^T e_z
    a0 = a_lin + _cross(v_ang, v_lin) + GRAVITY * up                  # R0^T (p'' - g)
    omega = [tuple(v_ang)]
    alpha = [tuple(a_ang)]
    acc = [tuple(a0)]
    rot: list[tuple[np.ndarray, np.ndarray]] = [(zero, zero)]
    two_h, hh = 2.0 * h, h * h
    for b in steps[1:]:
        p = b.parent
        wpar, apar = omega[p], alpha[p]
        qa = q0[b.qadr]
        d_minus = qa - qm[b.qadr]
        d_plus = qp[b.qadr] - qa
        qd = (d_minus + d_plus) / two_h
        qdd = (d_plus - d_minus) / hh
        c, s = np.cos(qa), np.sin(qa)
        rot.append((c, s))
        x, y, z = _mv(b.to_child, wpar, zero)
        w = (c * x + s * y, c * y - s * x, z + qd)
        x, y, z = _mv(b.to_child, apar, zero)
        alpha.append((c * x + s * y + w[1] * qd, c * y - s * x - w[0] * qd, z + qdd))
        omega.append(w)
        if b.cross_o is not None:
            ao = _add(_add(acc[p], _mv(b.cross_o, apar, zero)),
                      _cr(wpar, _mv(b.cross_o, wpar, zero)))
        else:
            ao = acc[p]
        x, y, z = _mv(b.to_child, ao, zero)
        acc.append((c * x + s * y, c * y - s * x, z))
    force: list[tuple] = []
    moment: list[tuple] = []
    for k, b in enumerate(steps):
        w, al, a = omega[k], alpha[k], acc[k]
        if b.mass <= 0.0:
            force.append((zero, zero, zero))
            moment.append((zero, zero, zero))
            continue
        if b.cross_d is not None:
            cdd = _add(_add(a, _mv(b.cross_d, al, zero)), _cr(w, _mv(b.cross_d, w, zero)))
        else:
            cdd = a
        m = b.mass
        f = (m * cdd[0], m * cdd[1], m * cdd[2])
        n = _add(_mv(b.inertia, al, zero), _cr(w, _mv(b.inertia, w, zero)))
        if b.d_cross is not None:
            n = _add(n, _mv(b.d_cross, f, zero))
        force.append(f)
        moment.append(n)
    for k in range(len(steps) - 1, 0, -1):          # children to parents
        b = steps[k]
        c, s = rot[k]
        fx, fy, fz = force[k]
        f = _mv(b.to_parent, (c * fx - s * fy, s * fx + c * fy, fz), zero)
        nx, ny, nz = moment[k]
        n = _mv(b.to_parent, (c * nx - s * ny, s * nx + c * ny, nz), zero)
        if b.o_cross is not None:
            n = _add(n, _mv(b.o_cross, f, zero))
        force[b.parent] = _add(force[b.parent], f)
        moment[b.parent] = _add(moment[b.parent], n)
    F, tau = _apply(R0, np.stack(force[0])), _apply(R0, np.stack(moment[0]))
    o = q0[:3]
    out = np.empty((len(o[0]), 2))
    out[:, 0] = o[0] - (tau[1] + o[2] * F[0]) / F[2]
    out[:, 1] = o[1] + (tau[0] - o[2] * F[1]) / F[2]
    return out
