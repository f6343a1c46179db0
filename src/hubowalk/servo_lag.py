"""Feed-forward of the joint servos' lag: the planned joint velocity, ahead of the servo.

A MuJoCo position servo pushes ``tau = kp (q_cmd - q) - kv qdot``: its damping acts on the
joint's own velocity, not on the error's, so a joint that follows a reference moving at
``qdot_ref`` settles ``kv / kp`` seconds behind it (20 ms for the built-in robot's
``kv / kp = 60 / 3000`` and ``40 / 2000``), and the control period's zero-order hold adds
half a period. The HUBO software drives each joint with the next position of its walking
pattern; the walk here asks the same of the servo by commanding ahead of the lag::

    q_cmd = q_ref + (kv / kp + dt / 2) * qdot_ref,      qdot_ref = (q_ref(t) - q_ref(t - dt)) / dt

with ``q_ref`` the inverse kinematics' joint references of the planned motion (before any
feedback controller adds to them; their outputs are not led). The lead is what makes the
servo track like a PD on the error (``kv`` on ``qdot_ref - qdot``): in steady tracking
``kp (q_cmd - q) - kv qdot = 0`` gives ``q = q_ref`` exactly when ``qdot = qdot_ref``.
"""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from .model import LEG_JOINTS


#: the largest lead (rad): a reference that jumps (a ground offset settling) is not thrown
#: ahead by its one-tick "velocity"
LEAD_LIMIT = 0.05


def servo_lead_times(mj, dt: float) -> np.ndarray:
    """(12,) the lead (s) of each leg joint, left leg then right leg in the order of
    :data:`~hubowalk.model.LEG_JOINTS`: ``kv / kp`` of the position servo that drives it, plus
    half the control period ``dt`` (the hold). A joint without a position servo: 0."""
    import mujoco

    lead = np.zeros(12)
    for k, name in enumerate(LEG_JOINTS["left"] + LEG_JOINTS["right"]):
        j = mujoco.mj_name2id(mj, mujoco.mjtObj.mjOBJ_JOINT, name)
        for a in range(mj.nu):
            if mj.actuator_trntype[a] == mujoco.mjtTrn.mjTRN_JOINT and \
                    mj.actuator_trnid[a, 0] == j:
                kp = float(mj.actuator_gainprm[a, 0])
                kv = -float(mj.actuator_biasprm[a, 2])
                if kp > 0.0:
                    lead[k] = kv / kp + 0.5 * dt
    return lead


class ServoLagFeedForward:
    """The servo lag feed-forward on every leg joint, always (the planned motion's velocity
    does not depend on contact). Runs first in the ankle stage, where ``tick.q`` holds the
    inverse kinematics' references alone. See the module doc."""

    name: ClassVar[str] = "servo_lag"
    stage: ClassVar[str] = "ankle"

    def __init__(self, lead: np.ndarray, limit: float = LEAD_LIMIT) -> None:
        self.lead = np.asarray(lead, dtype=float)     # (12,) s
        self.limit = limit
        self.prev = np.empty(12)                      # (12,) last tick's references
        self.lead_q = np.zeros(12)                    # (12,) rad: the offsets last added
        self.active = False

    def reset(self) -> None:
        self.active = False
        self.lead_q[:] = 0.0

    def update(self, tick) -> None:
        q = tick.q
        if self.active:
            np.subtract(q, self.prev, out=self.lead_q)
            self.lead_q *= self.lead
            self.lead_q *= 1.0 / tick.dt
            np.clip(self.lead_q, -self.limit, self.limit, out=self.lead_q)
        self.prev[:] = q
        self.active = True
        q += self.lead_q


__all__ = ["ServoLagFeedForward", "servo_lead_times"]
