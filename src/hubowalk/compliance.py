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
from collections.abc import Mapping
from typing import ClassVar

import numpy as np

from .control import Stage, Tick
from .gait import LEFT, PELVIS, RIGHT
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
        self.point = np.zeros(3)
        self.force = np.zeros(3)
        # no load: tau (6,), tau_c (comp,)
        self._zeros = [0.0] * (6 + max(len(c) for c in loads.comp.values()))
        self._jacp_t = self.jacp.T                                  # (nv, 3) view
        # each side's leg dofs, then its compliance dofs
        self._cols = {s: np.concatenate([loads.dofs[s], [dof for dof, _, _ in loads.comp[s]]])
                      .astype(int) for s in SIDES}
        self._d = None
        self._mj_jac = mujoco.mj_jac
        self._inv_k = {s: loads.inv_k[s].tolist() for s in SIDES}
        # both sides' joints, bodies and weights end to end (left's first), for gravity;
        # self.start: where each side's begin
        self._joints = np.concatenate([loads.joints[s] for s in SIDES])
        self._bodies = np.concatenate([loads.bodies[s] for s in SIDES])
        self._weight = np.concatenate([loads.weight[s] for s in SIDES])
        self._bias = np.zeros(len(self._joints))
        self.start = {"left": 0, "right": len(loads.joints["left"])}
        self.reset()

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
            self._d = d
            self._subtree_com, self._xanchor = d.subtree_com, d.xanchor  # (nbody, 3), (njnt, 3)
            self._xaxis, self._xpos = d.xaxis, d.xpos                     # (njnt, 3), (nbody, 3)
        r = self._subtree_com.take(self._bodies, 0) - self._xanchor.take(self._joints, 0)
        e = self._xaxis.take(self._joints, 0)                   # (n, 3); r: (n, 3) m
        # e . (r x z) = e_x r_y - e_y r_x
        out = self._bias
        np.multiply(e[:, 0], r[:, 1], out=out)
        out -= e[:, 1] * r[:, 0]
        out *= self._weight
        return out.tolist()

    def update(self, tick: Tick) -> None:
        # Python floats on the 2-, 3- and 6-vectors (numpy's overhead on so few elements is
        # most of the cost); the operations and their order are those of the numpy version
        # (elementwise IEEE), except the two dot products, still numpy's (their summation
        # order is BLAS's)
        ref, d, dt = tick.ref, tick.d, tick.dt
        q = tick.q
        assert q is not None    # the loop sets it before the ankle stage
        rf = ref.tolist()
        yaw = rf[PELVIS + 3]
        cy, sy = math.cos(yaw), math.sin(yaw)
        fx, fy = self.com_offset
        c = (rf[PELVIS] + cy * fx - sy * fy, rf[PELVIS + 1] + sy * fx + cy * fy)
        h = self.hist
        h.append(c)
        if len(h) > 3:
            h.pop(0)
        if len(h) == 3:
            ax = (h[2][0] - 2.0 * h[1][0] + h[0][0]) / (dt * dt)
            ay = (h[2][1] - 2.0 * h[1][1] + h[0][1]) / (dt * dt)
        else:
            ax = ay = 0.0
        # the forward part of the acceleration the feed-forward does not expect
        af = (FORWARD - 1.0) * (cy * ax + sy * ay)
        lever = DYNAMIC * self.zc / G
        px, py = c[0] - lever * ax, c[1] - lever * ay
        self.zmp = (px, py)
        swing = tick.schedule.swing
        al = (rf[LEFT], rf[LEFT + 1])
        ar = (rf[RIGHT], rf[RIGHT + 1])
        ex, ey = al[0] - ar[0], al[1] - ar[1]
        n2 = ex * ex + ey * ey
        u = ((px - ar[0]) * ex + (py - ar[1]) * ey) / n2 if n2 > 0.0 else 0.5
        # the ZMP's offset across the line between the ankles
        ox, oy = px - (ar[0] + u * ex), py - (ar[1] + u * ey)
        if swing == "left":
            sl, sr = 0.0, 1.0
        elif swing == "right":
            sl, sr = 1.0, 0.0
        else:
            w = min(max(u, 0.0), 1.0)
            sl, sr = w, 1.0 - w
        # a foot that does not touch (a pit, a bump under the other) carries nothing: the
        # weight is on the feet that do
        touching = tick.reading.touching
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
        # one just landed in a pit, one the body rocks off)
        wr = tick.reading.wrench
        fz = self.fz
        a_f = dt / (LOAD_FILTER + dt)
        full = CARRIED * self.mass * G
        fz["left"] += (max(float(wr["left"][2]), 0.0) - fz["left"]) * a_f
        sl = min(sl, fz["left"] / full)
        fz["right"] += (max(float(wr["right"][2]), 0.0) - fz["right"]) * a_f
        sr = min(sr, fz["right"] / full)
        m = self.mass
        loads = self.loads
        lag = HOLD_FILTER if tick.schedule.holding else FILTER
        f = dt / (lag + dt)
        bias_all = self.gravity(d)                                  # (both sides,) N m
        jacp, point, force = self.jacp, self.point, self.force
        mj_jac, xpos, jacp_t = self._mj_jac, self._xpos, self._jacp_t
        add: list[float] = []                                       # (12,) left, then right
        feet: tuple[tuple[Side, float], ...] = (("left", sl), ("right", sr))
        for s, w in feet:
            base = _ANKLE[s]
            comp = loads.comp[s]
            if w > 0.0:
                if swing is None:
                    lx, ly = (al if s == "left" else ar)
                    qx, qy = lx + ox, ly + oy
                else:
                    qx, qy = px, py
                # the planned point, carried to where the foot stands
                ank = xpos[self.ankle_body[s]].tolist()
                point[0] = ank[0] + qx - rf[base]
                point[1] = ank[1] + qy - rf[base + 1]
                point[2] = ank[2] - self.ankle_height
                force[0], force[1], force[2] = w * m * (ax + cy * af), \
                    w * m * (ay + sy * af), w * m * G
                mj_jac(self.mj, d, jacp, None, point, loads.foot[s])
                # the leg's then the compliance's columns, as rows: (6 + comp, 3) C order,
                # the layout jacp[:, dofs] has (F order), so the same BLAS call and bits
                rows = jacp_t.take(self._cols[s], 0)
                tau = (rows[:6] @ force).tolist()                   # (6,) N m
                tau_c = [float(rows[6 + i] @ force) for i in range(len(comp))]
            else:
                tau = self._zeros
                tau_c = self._zeros
            i0 = self.start[s]
            bias = bias_all[i0:i0 + 6 + len(comp)]                  # (6 + comp,) N m
            inv_k = self._inv_k[s]
            off = [(b - t) * i for b, t, i in zip(bias, tau, inv_k)]    # (6,) rad
            for k_c, ((_, ik, j), tc) in enumerate(zip(comp, tau_c)):
                off[j] += (bias[6 + k_c] - tc) * ik
            # clipped to LIMIT (as np.clip: a NaN stays NaN), then filtered
            a = [x + ((-LIMIT if o < -LIMIT else (LIMIT if o > LIMIT else o)) - x) * f
                 for x, o in zip(self.off[s], off)]
            self.off[s] = a
            add += a
        q += add
        self.active = True
