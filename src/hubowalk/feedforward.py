"""Velocity feed-forward of the planned motion into the position servos: the servo a PD on the
tracking error, as the paper's (Fig. 7), with the model's gains unchanged.

MuJoCo's ``<position kp kv>`` actuator applies ``kp (ctrl - q) - kv q'``: it damps the
joint's velocity, not the error's. Following a reference ``q_r(t)`` that moves at ``q_r'``,
its steady error is ``kv / kp q_r'``: it lags the plan by ``kv / kp`` (20 ms for every KHR-3
joint: 60 / 3000 and 40 / 2000, models/README.md). The paper's servo is a PD on the error,
``tau = kp (q_r - q) + kv (q_r' - q')``; the command that makes the MuJoCo actuator exactly
that is::

    ctrl = q_r + (kv / kp) q_r'                                                  (rad)

The command is also held over the control period ``dt`` (a zero-order hold), a further lag
of ``dt / 2`` on average: the lead is ``tau_j = kv_j / kp_j + ZOH dt`` with :data:`ZOH` = 0.5
(``0``: the PD alone).

``q_r'`` is the velocity of the *planned* joint trajectory only, not of the controllers'
feedback (a derivative of their corrections would be a new feedback loop with a gain nobody
chose): the online generator's analytic velocity of the 12 planned channels
(:meth:`~hubowalk.gait.WalkGenerator.sample_with_velocity`, schedule time) carried through
the legs' inverse kinematics by a finite difference over the lead itself, at the reference the
loop commands (the pelvis stage's offsets included)::

    dq_j = (tau_j / h) (IK(r + h v) - IK(r))_j,     h = max_j tau_j             (rad; (6,) a leg)

which for equal leads is the inverse kinematics of the planned reference ``h`` ahead, less
that of now. While a landing hold stops the schedule clock the planned motion stands: the
feed-forward fades out (and back in after the hold) with the time constant :data:`FADE`
(cut in one tick, the command jumps by ``tau q_r'``, 6-12 mm of pelvis); a swing foot that met
the ground early is not led further down.

The robot is not changed: ``kp`` and ``kv`` are read from the model's actuators.

Measured (benchmarks/README.md, walk_as_planned.py, ``--delays``): it takes the lag out of
the swing foot (marking time 31-38 ms behind its reference without it, 0-5 ms with it) and of
the pelvis's sway (37-44 ms, 8-13 ms), on every shipped and unseen plan. It does not put
touch-downs and lift-offs within 40 ms of the plan (at its landing time the swing foot is still
~2.7 mm high, an offset of the pelvis's height and roll; without double support the load needs
~50 ms to move to the landed foot), the sway then overshoots (1.1-1.2 of the plan), the fast
walk leaves the ground for 0.3 s on a flat floor, and on the seeded 10 mm courses the robot
falls more often with it (62 against 41 in 500, the fast walk 29 against 10): hence opt-in
(``--enable velocity_feedforward``).
"""

from __future__ import annotations

import math
from typing import ClassVar

from .control import Stage, Tick
from .errors import HubowalkError
from .gait import LEFT, PELVIS, RIGHT, WalkGenerator
from .kinematics import leg_ik_tick_yaw, yaw_tick_constants
from .model import LEG_JOINTS, RobotModel

#: the time constant (s) with which the feed-forward fades out while a landing hold stops
#: the schedule clock and back in after it (0: in one tick)
FADE = 0.03
#: the part of the control period added to the servos' own lead (the zero-order hold's
#: average lag is half the period)
ZOH = 0.5


class FeedForwardError(HubowalkError):
    """A model whose leg servos this feed-forward cannot read."""


def servo_leads(mj, model: RobotModel) -> dict[str, list[float]]:
    """Each leg's six ``kv / kp`` (s), in :data:`~hubowalk.model.LEG_JOINTS` order, from the
    model's position actuators (``gainprm[0] = kp``, ``biasprm[2] = -kv``)."""
    import mujoco

    by_joint: dict[int, int] = {}
    for a in range(mj.nu):
        if mj.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT:
            by_joint[int(mj.actuator_trnid[a, 0])] = a
    out: dict[str, list[float]] = {}
    for side in ("left", "right"):
        leads = []
        for name in LEG_JOINTS[side]:
            j = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
            act = by_joint.get(j)
            if act is None:
                raise FeedForwardError(f"no actuator on the leg joint {name}")
            kp, kv = float(mj.actuator_gainprm[act, 0]), -float(mj.actuator_biasprm[act, 2])
            if not kp > 0.0 or kv < 0.0:
                raise FeedForwardError(f"{name}: not a position servo (kp {kp}, kv {kv})")
            leads.append(kv / kp)
        out[side] = leads
    return out


class VelocityFeedForward:
    """The planned joint velocity times each servo's lead, added to the leg joints' commands
    (see the module doc). Runs in the ankle stage; it adds to ``tick.q``."""

    name: ClassVar[str] = "velocity_feedforward"
    stage: ClassVar[Stage] = "ankle"
    #: it adds to any leg joint's command (``tick.q``)
    adds_q: ClassVar[bool] = True

    def __init__(self, gen: WalkGenerator, model: RobotModel, mj, dt: float,
                 zoh: float | None = None,
                 ik: tuple[list[float], list[float]] | None = None) -> None:
        """``ik``: the loop's (left, right) six joint commands, the inverse kinematics of this
        tick's reference when the ankle stage runs (``IK(r)``, not computed again); without
        it the controller solves them itself."""
        self.gen = gen
        self.ik = {"left": ik[0], "right": ik[1]} if ik is not None else None
        leads = servo_leads(mj, model)
        extra = (ZOH if zoh is None else zoh) * dt
        self.h = h = max(max(v) for v in leads.values()) + extra      # s
        # each joint's lead over the difference's step (1.0 for equal leads)
        self.scale = {s: [(x + extra) / h for x in leads[s]] for s in leads}
        self._legs = tuple((s, yaw_tick_constants(model.legs[s]), b, b + 1, b + 2, b + 3,
                            0 if s == "left" else 6) for s, b in (("left", LEFT),
                                                                 ("right", RIGHT)))
        self._q0 = [0.0] * 6
        self._q1 = [0.0] * 6
        self.reset()

    def reset(self) -> None:
        self.add = [0.0] * 12          # (12,) rad, left leg then right: this tick's lead
        self.active = False
        self.gain = 1.0                # faded out through a landing hold, back in after
        self._dt = math.nan            # the period the fade's factor is for

    def update(self, tick: Tick) -> None:
        sch = tick.schedule
        q = tick.q
        assert q is not None    # the loop sets it before the ankle stage
        if sch.at_rest:
            self.active = False
            return
        if tick.dt != self._dt:        # once per period: the same double every tick
            self._dt = tick.dt
            self._fade = math.exp(-tick.dt / FADE) if FADE > 0.0 else 0.0
        target = 0.0 if sch.holding else 1.0
        self.gain = g = target + (self.gain - target) * self._fade
        self.active = g > 1e-3
        if not self.active:
            return
        _, v = self.gen.sample_with_velocity(sch.t_sched)
        v = v.tolist()                                  # (12,) m/s, rad/s
        r, h = tick.r, self.h * g
        cos, sin = math.cos, math.sin
        yaw = r[PELVIS + 3]
        yaw1 = yaw + h * v[PELVIS + 3]
        px, py, pz = r[PELVIS] + tick.pelvis_dx, r[PELVIS + 1] + tick.pelvis_dy, r[PELVIS + 2]
        px1, py1, pz1 = px + h * v[PELVIS], py + h * v[PELVIS + 1], pz + h * v[PELVIS + 2]
        c0, s0, c1, s1 = cos(yaw), sin(yaw), cos(yaw1), sin(yaw1)  # (c0, s0: without ik)
        q0, q1, add = self._q0, self._q1, self.add
        early, ik = sch.early, self.ik
        for side, k, ix, iy, iz, iyaw, o in self._legs:
            ya = r[iyaw]
            ya1 = ya + h * v[iyaw]
            vz = 0.0 if early[side] is not None else v[iz]
            if ik is None:
                leg_ik_tick_yaw(k, px, py, pz, c0, s0, r[ix], r[iy], r[iz], cos(ya), sin(ya),
                                q0)
            else:
                q0 = ik[side]
            leg_ik_tick_yaw(k, px1, py1, pz1, c1, s1, r[ix] + h * v[ix], r[iy] + h * v[iy],
                            r[iz] + h * vz, cos(ya1), sin(ya1), q1)
            sc = self.scale[side]
            for j in range(6):
                add[o + j] = sc[j] * (q1[j] - q0[j])
        q += add
