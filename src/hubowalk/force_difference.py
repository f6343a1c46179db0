"""Foot force difference control: in double support, the difference of the feet's measured
vertical forces is driven to the planned split by moving the two ankles' heights in opposite
directions.

Beyond the paper. Kajita et al. 2010 ("Biped walking stabilization based on linear inverted
pendulum tracking", section IV-C; the same law as the ``dfz`` part of mc_rtc's LIPM
stabilizer, S. Caron et al. 2019): with the planned split ``a`` (the left foot's part of the
weight, 0..1), the measured normal forces ``F_l``, ``F_r`` and their sum ``F``::

    dF_ref = (2 a - 1) F                        (the planned difference, F_l_ref - F_r_ref)
    e      = (F_l - F_r) - dF_ref               (N: > 0, the left foot carries too much)
    z'     = k e - z / T                        (m/s, while both feet touch; else z' = -z / T)
    z_l   += z / 2,   z_r -= z / 2              (the ankles' height references, |z| <= limit)

A foot that carries more than planned (it stands on a bump, or the other foot over a pit has
not taken its share yet) is raised and the other lowered by as much, so that the pelvis does
not tilt and the load moves as planned; the leak ``T`` brings the height difference back to
zero once the feet share the load as planned, or when one foot is in the air. It acts on the
measured contact (both feet over the contact threshold), not on the schedule.

The planned split is the plan's ZMP between the feet (Kajita's): in a swing the stance foot
carries all of it (``a`` = 1 or 0); over a double support the load passes from the foot that
stood to the one that landed, linearly in time; at the start, the stop and at rest, the
pelvis reference's place between the two ankles (its projection on the segment between
them, clipped to 0..1).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from .gait import LEFT, PELVIS, RIGHT
from .sensing import Reading


@dataclass(frozen=True)
class ForceDifferenceGains:
    """Foot force difference control: admittance ``k`` (m/s per N of force difference error,
    mc_rtc's ``dfzAdmittance`` default 1e-4), leak time constant ``T`` (s), the largest
    height difference between the ankles (m)."""

    admittance: float = 1e-4
    leak: float = 1.0
    limit: float = 0.03


class ForceDifference:
    """The law of the module doc, one state: ``z`` (m), the left ankle's height above the
    right's that the control adds (``+z/2`` left, ``-z/2`` right)."""

    def __init__(self, gains: ForceDifferenceGains | None = None) -> None:
        self.g = gains or ForceDifferenceGains()
        self.reset()

    def reset(self) -> None:
        self.z = 0.0
        self.error = 0.0
        self.active = False

    def update(self, f_left: float, f_right: float, share_left: float, both: bool,
               dt: float) -> None:
        """``f_left``, ``f_right``: measured normal forces (N); ``share_left``: the planned
        split (0..1); ``both``: both feet touch (measured)."""
        g = self.g
        self.active = both
        if both:
            self.error = e = (f_left - f_right) - (2.0 * share_left - 1.0) * (f_left + f_right)
            dz = g.admittance * e - self.z / g.leak
        else:
            self.error = 0.0
            dz = -self.z / g.leak
        z = self.z + dt * dz
        lim = g.limit
        self.z = lim if z > lim else (-lim if z < -lim else z)


def planned_share(schedule, r: list[float], pelvis_dx: float, pelvis_dy: float) -> float:
    """The left foot's planned part of the weight (0..1) at this tick (see the module doc).
    ``schedule``: the :class:`~hubowalk.landing.LandingScheduler` after its update; ``r``:
    the references (12,) as Python floats."""
    if not schedule.at_rest:
        kind, k = schedule.kind, schedule.step
        if kind == "swing":
            return 0.0 if schedule.swing == "left" else 1.0
        if kind == "dsp" and k >= 0:
            rec = schedule.gen.records[k]
            st = rec.step
            d = st.dsp_ratio * st.period
            u = (schedule.t_sched - rec.t2) / d if d > 0.0 else 1.0
            u = 0.0 if u < 0.0 else (1.0 if u > 1.0 else u)
            return u if rec.swing == "left" else 1.0 - u
    # the pelvis between the ankles
    lx, ly, rx, ry = r[LEFT], r[LEFT + 1], r[RIGHT], r[RIGHT + 1]
    px, py = r[PELVIS] + pelvis_dx, r[PELVIS + 1] + pelvis_dy
    ax, ay = lx - rx, ly - ry
    n = ax * ax + ay * ay
    if n <= 0.0:
        return 0.5
    a = ((px - rx) * ax + (py - ry) * ay) / n
    return 0.0 if a < 0.0 else (1.0 if a > 1.0 else a)


class ForceDifferenceControl:
    """Foot force difference control on the two ankles' height references (pelvis stage:
    before the inverse kinematics), see the module doc. Registered as ``force_difference``."""

    name: ClassVar[str] = "force_difference"
    stage: ClassVar[str] = "pelvis"
    #: it moves the ankles' height references, in ``tick.ref`` and ``tick.r`` both
    writes_ref: ClassVar[bool] = True
    keeps_r: ClassVar[bool] = True

    def __init__(self, gains: ForceDifferenceGains) -> None:
        self.fdc = ForceDifference(gains)

    @property
    def active(self) -> bool:
        return self.fdc.active

    def reset(self) -> None:
        self.fdc.reset()

    def update(self, tick) -> None:
        reading: Reading = tick.reading
        w, touching = reading.wrench, reading.touching
        fl, fr = w["left"][2], w["right"][2]
        both = touching["left"] and touching["right"]
        a = planned_share(tick.schedule, tick.r, tick.pelvis_dx, tick.pelvis_dy) if both \
            else 0.5
        c = self.fdc
        c.update(fl, fr, a, both, tick.dt)
        h = 0.5 * c.z
        if h != 0.0:
            ref, r = tick.ref, tick.r
            zl, zr = LEFT + 2, RIGHT + 2
            ref[zl] = r[zl] = r[zl] + h
            ref[zr] = r[zr] = r[zr] - h
