"""Feed-forward of the load: each leg joint commanded ahead of how far the load of the planned
motion will bend it (the servo's stiffness and the ankle's compliance), as the HUBO software
compensated its ankle compliance (ankle roll command plus the expected torque over K).

The planned motion says where the contact force is and how large it is. The centre of mass
``c`` (x, y) is the pelvis reference plus the centre of mass's offset from the pelvis point
(as the robot stands at the start, turned with the pelvis), at its height ``z_c`` over the
ground; ``c''`` is the reference's acceleration (backward differences over the control
period). The cart-table model gives the planned ZMP and the ground's total force::

    p = c - k (z_c / g) c'',        F = m (c''_x, c''_y, g)                      (N)

with ``k`` = :data:`DYNAMIC` = 0.5, the part of the planned acceleration's moment the
compliant robot is expected to carry at its ankles (``k = 1``: the plan's moment in full;
measured on the shipped plans and others, ``benchmarks/README.md``: with ``k = 1`` the
compensated ankles push the measured ZMP past the planned one and the robot rocks, the
Fig. 5 crossing falls; 0.3 lets the fast walk fall, 0.7 the Fig. 5 crossing).

The foot the schedule calls swinging carries nothing; in double support the feet share it by
where the ZMP lies between the planned ankles, ``w_left = clip((p - a_R).(a_L - a_R) /
|a_L - a_R|^2, 0, 1)`` (a lever rule), each foot's share acting at its ankle plus the ZMP's
offset across the line between the ankles (in single support: at the ZMP). A foot that does
not touch the ground (its F/T under the contact threshold: over a pit, beside a bump)
carries nothing whatever the plan says, and the feet that touch carry the whole force. And
no foot is compensated for more than it measurably carries (the controllers act on the
measured contact state): with ``F_z,i`` its F/T normal force, low-pass filtered
(:data:`LOAD_FILTER`), its share is capped::

    w_i <= F_z,i / (CARRIED m g)

so a sole on a bump's edge, a foot just landed in a pit or one the body rocks off is not bent
for the planned load it does not carry, while a foot carrying :data:`CARRIED` of the weight
gets its whole planned share (the plan's anticipation of the load, which puts lift-offs and
touch-downs near the plan, stays; ``CARRIED = 1`` loses it and the Fig. 5 crossing falls on a
flat floor, as with 0.95; measured, ``benchmarks/README.md``). A foot's force
``F_i = w_i F`` at its point ``p_i`` (on the sole, carried to where the foot
stands) loads the leg's joints by ``tau_i = J(p_i)^T F_i`` (MuJoCo's point Jacobian on the
foot), and the links below each joint load it by their weight (the gravity part of
``qfrc_bias``, see :meth:`ComplianceFeedForward.gravity`). In statics the servo of joint
``j`` (``kp_j (q_cmd - q)``) and the passive compliance ``c`` behind the ankle
(``-K_c q_c``, zero in the plan) hold::

    kp_j (q_cmd,j - q_j) = bias_j - tau_j,         K_c q_c = tau_c - bias_c

so the command that puts the joint where the plan wants it, and the sole where the plan
wants it (ankle plus compliance, about the same axis), is::

    q_cmd,j = q_ref,j + (bias_j - tau_j) / kp_j  [+ (bias_c - tau_c) / K_c for the ankle]

The ground force's part along the walking direction (the pelvis's heading) is expected at
:data:`FORWARD` = 0.7 of the plan's ``m c''``, across it in full (all of it, with the
offsets held through landing holds, lifted the pelvis over the fast walk's first long
stride and the next landing hit 2.7x the weight).
While a landing hold stops the schedule clock the planned motion stands (its acceleration
zero, the body still moves): the offsets move to that standing load through a slow filter,
:data:`HOLD_FILTER` (kept as they were, the 40 mm pit of the README threw the robot 60 ms into
the air after its 0.2 s hold; at the walking filter every flat landing's short hold makes the
next lift-off late). Otherwise the offsets are filtered with the control period's time
constant (the load model's acceleration jumps where the plan's does) and limited to
:data:`LIMIT`. The robot is not changed: the servo gains and the springs are read from the
model (:class:`LegLoads`).

A default controller (``--disable compliance`` switches it off): on a flat floor it brings
the lift-offs and touch-downs of the shipped plans from 40-180 ms to 0-80 ms off the plan
(median), the side step to 319 of its 320 mm, every plan walks with a 60 mm lift; on 100
paired seeded 10 mm courses per walking plan as many falls in all as without it (78 against
79 in 500), but more on the forward walk (26 against 14: pit landings) and fewer marking
time (11 against 23) (benchmarks/README.md, walk_as_planned.py). Its touch-downs are 30-50
ms late: every flat landing is a ~30 ms landing hold, because the body rolls ~0.5 deg toward
the stance foot late in the swing (the feed-forward's ZMP, ``DYNAMIC`` = 0.5, lies 10-17 mm
inside the measured one then, so the stance ankle and hip roll are commanded for a moment
the foot does not carry), which keeps the swing foot ~2 mm high at its planned landing. A
larger ``DYNAMIC`` across the walk, or one growing over the swing, lands on time but lifts off
60-70 ms late: the hold is what gives the load time to move before the next lift-off
(the plans' double support is 0-40 ms).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from typing import Any, ClassVar

import numpy as np

from .control import Stage, Tick
from .gait import LEFT, PELVIS, RIGHT
from .mjgather import Gather
from .model import LEG_JOINTS
from .sides import SIDES, Side

#: gravity (m/s^2)
G = 9.81
#: the largest offset of one joint (rad)
LIMIT = 0.08
#: the part of the planned acceleration's moment the feed-forward expects (see the module
#: doc: measured, benchmarks/walk_as_planned.py)
DYNAMIC = 0.5
#: the part of the planned acceleration's force along the walking direction (the pelvis's
#: heading) the feed-forward expects; across it the whole (measured, benchmarks/README.md
#: walk_as_planned.py: with 1, and the offsets held through landing holds as they were then,
#: the fast walk's first 300 mm stride lifted the pelvis 8 mm over its reference and the next
#: landing hit 2.7x the weight; with HOLD_FILTER it is 2.2x with 1 and 2.1x with 0.7; 0.5
#: leaves the fast walk 4 % long. Across the walk the lateral force is what moves the load
#: off the foot about to lift: less of it makes every lift-off 50 ms later)
FORWARD = 0.7
#: the time constant of the offsets' filter (s)
FILTER = 0.01
#: ... while a landing hold stops the schedule clock (s): the offsets move slowly to the load
#: of the standing plan (measured, benchmarks/README.md walk_as_planned.py: held as they were,
#: the README's 40 mm pit throws the robot 60 ms into the air after its 0.2 s hold; followed
#: at FILTER, every flat landing's 30 ms hold makes the next lift-off 60 ms later)
HOLD_FILTER = 0.4
#: the part of the robot's weight a foot must measurably carry (F/T Fz, filtered) to get its
#: whole planned share; below it the share is capped at ``Fz / (CARRIED m g)`` (measured on
#: the seeded courses and the shipped plans: benchmarks/README.md, walk_as_planned.py)
CARRIED = 0.7
#: the time constant of the measured normal force's filter (s)
LOAD_FILTER = 0.02
#: each ankle's first channel in the generator's 12
_ANKLE = {"left": LEFT, "right": RIGHT}


class LegLoads:
    """Where the loads of one model act: per side the foot body, the MuJoCo dof of each of
    the 6 leg joints, their servo stiffness, and the passive compliance dofs behind each
    ankle (dof, stiffness, and the ankle joint, 4 pitch or 5 roll, whose axis it shares)."""

    def __init__(self, mj) -> None:
        import mujoco

        def jid(name: str) -> int:
            return mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)

        kp = {}
        for a in range(mj.nu):
            if mj.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
                kp[int(mj.actuator_trnid[a, 0])] = float(mj.actuator_gainprm[a, 0])
        self.dofs: dict[str, np.ndarray] = {}       # (6,) the leg joints' dofs
        self.joints: dict[str, np.ndarray] = {}     # the 6 leg joints, then the compliance
        self.bodies: dict[str, np.ndarray] = {}     # ... the body each moves
        self.weight: dict[str, np.ndarray] = {}     # ... the weight below each (N)
        self.inv_k: dict[str, np.ndarray] = {}      # (6,) 1 / kp (0 without a servo)
        self.comp: dict[str, list[tuple[int, float, int]]] = {}
        self.foot: dict[str, int] = {}
        for s in SIDES:
            ids = [jid(n) for n in LEG_JOINTS[s]]
            self.dofs[s] = np.array([mj.jnt_dofadr[j] for j in ids])
            self.inv_k[s] = np.array([1.0 / kp[j] if kp.get(j, 0.0) > 0.0 else 0.0
                                      for j in ids])
            ankle_body = int(mj.jnt_bodyid[ids[5]])
            comp, foot = [], ankle_body
            for j in range(mj.njnt):
                b = int(mj.jnt_bodyid[j])
                if j in ids or mj.jnt_type[j] != mujoco.mjtJoint.mjJNT_HINGE or \
                        not _below(mj, b, ankle_body) or mj.jnt_stiffness[j] <= 0.0:
                    continue
                axis = np.asarray(mj.jnt_axis[j])
                k = 4 if abs(axis[1]) >= abs(axis[0]) else 5
                comp.append((int(mj.jnt_dofadr[j]), 1.0 / float(mj.jnt_stiffness[j]), k))
                foot = b if _below(mj, b, foot) else foot
            self.comp[s] = comp
            cj = [int(np.flatnonzero(mj.jnt_dofadr == dof)[0]) for dof, _, _ in comp]
            self.joints[s] = np.array(ids + cj)
            self.bodies[s] = np.array([mj.jnt_bodyid[j] for j in self.joints[s]])
            self.weight[s] = G * np.array([mj.body_subtreemass[b] for b in self.bodies[s]])
            # the body the sole belongs to: the deepest body under the ankle with a joint
            self.foot[s] = foot


def _below(mj, body: int, ancestor: int) -> bool:
    while body > 0:
        if body == ancestor:
            return True
        body = int(mj.body_parentid[body])
    return ancestor == 0


class ComplianceFeedForward:
    """The load feed-forward on every leg joint (see the module doc), from the plan and the
    schedule's support legs. Runs in the ankle stage; it adds to ``tick.q``."""

    name: ClassVar[str] = "compliance"
    stage: ClassVar[Stage] = "ankle"
    #: it adds to any leg joint's command (``tick.q``), not only the ankles'
    adds_q: ClassVar[bool] = True

    def __init__(self, mj, loads: LegLoads, mass: float, com_height: float,
                 ankle_height: float, ankle_body: Mapping[Side, int],
                 com_offset: tuple[float, float] = (0.0, 0.0)) -> None:
        """``com_offset``: where the centre of mass stands from the pelvis point, in the pelvis
        frame (m; forward, left), as the robot stands at the start."""
        import mujoco

        self.com_offset = com_offset
        self.mj = mj
        self.loads = loads
        self.mass = mass
        self.zc = com_height
        self.ankle_height = ankle_height
        self.ankle_body = ankle_body
        self.jacp = np.zeros((3, mj.nv))
        # the planned point (3,) and the force there (3,), views of one buffer: both written
        # in one call a tick
        self._point_force = np.zeros(6)
        self.point, self.force = self._point_force[:3], self._point_force[3:]
        self._pack6 = struct.Struct("6d").pack_into
        # no load: tau (6,), tau_c (comp,)
        self._zeros = [0.0] * (6 + max(len(c) for c in loads.comp.values()))
        self._jacp_t = self.jacp.T                                  # (nv, 3) view
        # each side's leg dofs, then its compliance dofs
        self._cols = {s: np.concatenate([loads.dofs[s], [dof for dof, _, _ in loads.comp[s]]])
                      .astype(int) for s in SIDES}
        # the rows of J^T for one foot, (6 + comp, 3) C order (``jacp_t.take(cols, 0)``'s
        # layout, so the same BLAS calls and bits): the leg's six as one view (a gemv), each
        # compliance dof's as its own (a dot)
        self._tau = np.empty(6)
        rows = {s: np.empty((len(self._cols[s]), 3)) for s in SIDES}
        self._d = None
        self._mj_jac = mujoco.mj_jac
        self._inv_k = {s: loads.inv_k[s].tolist() for s in SIDES}
        # both sides' joints, bodies and weights end to end (left's first), for gravity;
        # self.start: where each side's begin
        self._joints = np.concatenate([loads.joints[s] for s in SIDES])
        self._bodies = np.concatenate([loads.bodies[s] for s in SIDES])
        self._weight = np.concatenate([loads.weight[s] for s in SIDES])
        n = len(self._joints)
        self._bias = np.zeros(n)
        # (2, n) buffers of the gravity terms: r = c - o (x, y), then (e_x r_y, e_y r_x)
        self._r, self._p = np.empty((2, n)), np.empty((2, n))
        self._r_yx = self._r[::-1]                      # (r_y, r_x), a view
        self._p0, self._p1 = self._p[0], self._p[1]
        self._add = np.empty(12)
        self._pack12 = struct.Struct("12d").pack_into
        self.start = {"left": 0, "right": len(loads.joints["left"])}
        # per side, in SIDES order: (side, its ankle's first channel, its compliance dofs'
        # (inv_k, joint) pairs, its inverse servo stiffnesses, its first gravity entry, foot
        # body, J^T's columns, J^T's rows (6 + comp, 3), the leg's six of them, each
        # compliance dof's)
        self._sides = tuple(
            (s, _ANKLE[s], tuple((ik, j) for _, ik, j in loads.comp[s]), self._inv_k[s],
             self.start[s], loads.foot[s], self._cols[s], rows[s], rows[s][:6],
             tuple(rows[s][6 + i] for i in range(len(loads.comp[s])))) for s in SIDES)
        self._lever = DYNAMIC * self.zc / G
        self._full = CARRIED * self.mass * G
        self._dt = math.nan                 # the period the filters' constants are for
        self.reset()

    def _bind(self, d) -> None:
        """One :class:`~hubowalk.mjgather.Gather` of ``d`` for the tick: the x and y of the
        centre of mass below each leg joint (``subtree_com``), of the joint's anchor and its
        axis (``xanchor``, ``xaxis``), for both sides' joints, then each ankle body's
        position (``xpos``)."""
        self._d = d
        spec: list[tuple[str, int]] = []
        for name, ids in (("subtree_com", self._bodies), ("xanchor", self._joints),
                          ("xaxis", self._joints)):
            for c in (0, 1):
                spec += [(name, 3 * int(i) + c) for i in ids]
        for s in SIDES:
            spec += [("xpos", 3 * self.ankle_body[s] + c) for c in (0, 1, 2)]
        self._gather = Gather(d, spec)
        n = len(self._joints)
        g = self._gather.take()
        # (2, n) views of the gathered values: the com's x and y, the anchor's, the axis's
        self._g = tuple(g[2 * k * n:2 * (k + 1) * n].reshape(2, n) for k in range(3))
        # (6,) left ankle, then right (a memoryview: its tolist gives floats, typeshed says int)
        self._ankles: Any = memoryview(g[6 * n:])  # type: ignore[arg-type]  # an ndarray is a buffer (numpy's stubs lack __buffer__)

    def reset(self) -> None:
        self.hist: list[tuple[float, float]] = []
        self.off = {s: [0.0] * 6 for s in SIDES}                   # (6,) rad each
        self.zmp = (math.nan, math.nan)
        self.active = False
        self.fz = {s: 0.0 for s in SIDES}

    def gravity(self, d) -> list[float]:
        """(both sides' 6 + compliance, left's first; :attr:`start`) N m: the generalised
        gravity force each leg joint's servo (or spring) holds, from the links below it: with
        ``M`` their mass, ``c`` their centre of mass, ``o`` and ``e`` the joint's anchor and
        axis, ``bias = M g e . ((c - o) x z)`` (the static part of MuJoCo's ``qfrc_bias``,
        without the velocity terms, which would turn the feed-forward into a feedback of the
        measured motion). Both feet in one numpy pass over views of ``d``'s arrays (MuJoCo
        makes a new array object at each attribute access; the views stay valid for the life
        of ``d``)."""
        if d is not self._d:
            self._bind(d)
        self._gather.take()
        return self._bias_of_gathered()

    def _bias_of_gathered(self) -> list[float]:
        """:meth:`gravity` from the values :meth:`_bind`'s gather took this tick: per joint
        ``r = c - o``, ``(e_x r_y - e_y r_x) M g`` (the same elementwise operations, in the
        same order, as on the (n, 3) rows: the same doubles)."""
        c, o, e = self._g                                       # (2, n) each
        out = self._bias
        np.subtract(c, o, out=self._r)                          # r_x, r_y
        np.multiply(e, self._r_yx, out=self._p)                 # e_x r_y, e_y r_x
        np.subtract(self._p0, self._p1, out=out)
        out *= self._weight
        return out.tolist()

    def update(self, tick: Tick) -> None:
        # Python floats on the 2-, 3- and 6-vectors (numpy's overhead on so few elements is
        # most of the cost); the operations and their order are those of the numpy version
        # (elementwise IEEE), except the dot products, still numpy's (their summation order
        # is BLAS's: the leg's six a gemv, each compliance dof a dot, as always)
        d, dt = tick.d, tick.dt
        q = tick.q
        assert q is not None    # the loop sets it before the ankle stage
        if dt != self._dt:      # once per period: the same doubles every tick
            self._dt = dt
            self._a_f = dt / (LOAD_FILTER + dt)
            self._f_walk = dt / (FILTER + dt)
            self._f_hold = dt / (HOLD_FILTER + dt)
            self._dt2 = dt * dt
        if d is not self._d:
            self._bind(d)
        # every value of d this tick reads, in one call: the gravity terms' inputs, the ankles
        self._gather.take()
        ank_all = self._ankles.tolist()                     # (6,) left ankle, then right
        rf = tick.r                 # the references as Python floats (tick.ref's values)
        yaw = rf[PELVIS + 3]
        cy, sy = math.cos(yaw), math.sin(yaw)
        fx, fy = self.com_offset
        c0, c1 = rf[PELVIS] + cy * fx - sy * fy, rf[PELVIS + 1] + sy * fx + cy * fy
        h = self.hist
        h.append((c0, c1))
        if len(h) > 3:
            del h[0]
        if len(h) == 3:
            (h0x, h0y), (h1x, h1y), _ = h
            dt2 = self._dt2
            ax = (c0 - 2.0 * h1x + h0x) / dt2
            ay = (c1 - 2.0 * h1y + h0y) / dt2
        else:
            ax = ay = 0.0
        # the forward part of the acceleration the feed-forward does not expect
        af = (FORWARD - 1.0) * (cy * ax + sy * ay)
        lever = self._lever
        px, py = c0 - lever * ax, c1 - lever * ay
        self.zmp = (px, py)
        sch = tick.schedule
        swing = sch.swing
        alx, aly, arx, ary = rf[LEFT], rf[LEFT + 1], rf[RIGHT], rf[RIGHT + 1]
        ex, ey = alx - arx, aly - ary
        n2 = ex * ex + ey * ey
        u = ((px - arx) * ex + (py - ary) * ey) / n2 if n2 > 0.0 else 0.5
        # the ZMP's offset across the line between the ankles
        ox, oy = px - (arx + u * ex), py - (ary + u * ey)
        if swing == "left":
            sl, sr = 0.0, 1.0
        elif swing == "right":
            sl, sr = 1.0, 0.0
        else:
            # min(max(u, 0.0), 1.0) as the builtins decide (ties and NaN included)
            w = 0.0 if 0.0 > u else u
            w = 1.0 if 1.0 < w else w
            sl, sr = w, 1.0 - w
        # a foot that does not touch (a pit, a bump under the other) carries nothing: the
        # weight is on the feet that do
        reading = tick.reading
        touching = reading.touching
        tl, tr = touching["left"], touching["right"]
        total: float = 0                  # as sum() starts: 0 + the first share
        if tl:
            total = total + sl
        if tr:
            total = total + sr
        sl = sl / total if tl and total > 0.0 else 0.0
        sr = sr / total if tr and total > 0.0 else 0.0
        # ... and no foot is compensated for more than it measurably carries: its share at
        # most its filtered normal force over CARRIED of the weight (a foot on a bump's edge,
        # one just landed in a pit, one the body rocks off); max(fz, 0.0) and min(share, cap)
        # as the builtins decide, written out
        wr = reading.wrench
        fz = self.fz
        a_f, full = self._a_f, self._full
        x = float(wr["left"][2])
        fz["left"] += ((0.0 if 0.0 > x else x) - fz["left"]) * a_f
        x = fz["left"] / full
        sl = x if x < sl else sl
        x = float(wr["right"][2])
        fz["right"] += ((0.0 if 0.0 > x else x) - fz["right"]) * a_f
        x = fz["right"] / full
        sr = x if x < sr else sr
        m = self.mass
        f = self._f_hold if sch.holding else self._f_walk
        bias_all = self._bias_of_gathered()                         # (both sides,) N m
        jacp, point, force, pf = self.jacp, self.point, self.force, self._point_force
        mj, mj_jac, jacp_t, tau_buf = self.mj, self._mj_jac, self._jacp_t, self._tau
        zeros, offs, add = self._zeros, self.off, []                # add: (12,) left, right
        for (s, base, comp, inv_k, i0, foot, cols, rows, leg_rows, comp_rows), w in \
                zip(self._sides, (sl, sr)):
            if w > 0.0:
                if swing is None:
                    qx, qy = (alx + ox, aly + oy) if s == "left" else (arx + ox, ary + oy)
                else:
                    qx, qy = px, py
                # the planned point, carried to where the foot stands
                k = 3 if s == "right" else 0
                wm = w * m
                self._pack6(pf, 0,  # type: ignore[arg-type]  # an ndarray is a buffer
                            ank_all[k] + qx - rf[base], ank_all[k + 1] + qy - rf[base + 1],
                            ank_all[k + 2] - self.ankle_height,
                            wm * (ax + cy * af), wm * (ay + sy * af), wm * G)
                mj_jac(mj, d, jacp, None, point, foot)
                # the leg's then the compliance's columns, as rows: (6 + comp, 3) C order
                jacp_t.take(cols, 0, out=rows, mode="clip")
                tau = leg_rows.dot(force, out=tau_buf).tolist()     # (6,) N m
                tau_c = [float(r.dot(force)) for r in comp_rows]
            else:
                tau = tau_c = zeros
            off = [(b - t) * i for b, t, i in zip(bias_all[i0:i0 + 6], tau, inv_k)]   # (6,) rad
            for k_c, (ik, j) in enumerate(comp):
                off[j] += (bias_all[i0 + 6 + k_c] - tau_c[k_c]) * ik
            # clipped to LIMIT (as np.clip: a NaN stays NaN), then filtered
            a = [x + ((-LIMIT if o < -LIMIT else (LIMIT if o > LIMIT else o)) - x) * f
                 for x, o in zip(offs[s], off)]
            offs[s] = a
            add += a
        self._pack12(self._add, 0, *add)  # type: ignore[arg-type]  # an ndarray is a buffer
        q += self._add
        self.active = True
