"""The controllers of the closed loop, each behind one interface.

Every control period the loop fills a :class:`Tick` (what was measured, what the schedule
says) and runs the enabled controllers in two stages (Fig. 12 of the paper):

- ``stage = "pelvis"``: Cartesian controllers, before the inverse kinematics; they add to
  the pelvis reference offset ``tick.pelvis_dx``, ``tick.pelvis_dy`` (m).
- ``stage = "ankle"``: joint controllers, after it; they add to each ankle's roll and pitch
  joint references ``tick.ankle_roll[side]``, ``tick.ankle_pitch[side]`` (rad).

A controller is any object with a ``name`` (the ``--disable`` name), a ``stage``, an
``update(tick)`` and a ``reset()``; it keeps its own state between ticks and allocates nothing
per tick. The landing timing controller is not here: it stops the schedule clock, so it lives
in the landing scheduler (:mod:`landing`).
"""

from __future__ import annotations

import math
from typing import ClassVar, Literal, Protocol

import numpy as np

from .controllers import (
    AttitudeGains,
    Damping,
    DampingGains,
    LandingGains,
    LandingOrientation,
    TorsoAttitude,
    TorsoFilter,
    ZmpControl,
    ZmpGains,
)
from .dcm import DcmError, DcmFeedback, DcmGains
from .landing import ANKLE_CHANNEL, LandingScheduler
from .placement import PlacementGains, StepPlacement
from .sensing import Reading
from .sides import SIDES, Side

Stage = Literal["pelvis", "ankle"]


class Tick:
    """What the controllers see and write in one control period (reused every tick).

    Read: ``d`` (the MuJoCo data), ``reading`` (:class:`~hubowalk.sensing.Reading`),
    ``schedule`` (:class:`~hubowalk.landing.LandingScheduler`: support legs, at rest),
    ``ref`` (12,) the generator's references with the ground offsets, and ``r`` the same 12
    values as Python floats (a list: the arithmetic is done on them), ``dt`` (s). A
    pelvis-stage controller that moves a reference says so (``writes_ref``); it writes it
    into both (and says ``keeps_r``), or the loop reads ``ref`` back into ``r`` after it.
    Written: ``pelvis_dx``, ``pelvis_dy`` (m); ``ankle_roll[side]``, ``ankle_pitch[side]``
    (rad), cleared at the start of the stage that writes them; in the ankle stage ``q``
    (12,) the leg joints' references (left leg, then right, in the order of
    :data:`~hubowalk.model.LEG_JOINTS`), the inverse kinematics' until a controller adds to
    them (the feed-forward controllers, which run first)."""

    __slots__ = ("d", "reading", "schedule", "ref", "r", "dt", "pelvis_dx", "pelvis_dy",
                 "ankle_roll", "ankle_pitch", "q")

    def __init__(self, d, reading: Reading, schedule: LandingScheduler, ref, dt: float) -> None:
        self.d = d
        self.reading = reading
        self.schedule = schedule
        self.ref = ref
        self.r: list[float] = ref.tolist()
        self.dt = dt
        self.pelvis_dx = self.pelvis_dy = 0.0
        self.ankle_roll = {s: 0.0 for s in SIDES}
        self.ankle_pitch = {s: 0.0 for s in SIDES}
        self.q: np.ndarray | None = None


class Controller(Protocol):
    name: ClassVar[str]
    stage: ClassVar[Stage]

    def reset(self) -> None: ...

    def update(self, tick: Tick) -> None: ...


class DampingControl:
    """The damping controller (eqs. 5-6) on both ankles, while the foot supports and touches;
    recovered in swing (Fig. 12). See :class:`~hubowalk.controllers.Damping`."""

    name: ClassVar[str] = "damping"
    stage: ClassVar[Stage] = "ankle"

    def __init__(self, gains: DampingGains) -> None:
        self.ankles = {s: Damping(gains) for s in SIDES}
        self._ankles = tuple(self.ankles.items())       # (side, ankle), in SIDES order

    def reset(self) -> None:
        for a in self.ankles.values():
            a.reset()

    def update(self, tick: Tick) -> None:
        r, sch, dt = tick.reading, tick.schedule, tick.dt
        w, touching, roll, pitch = r.wrench, r.touching, tick.ankle_roll, tick.ankle_pitch
        for s, a in self._ankles:
            _, _, _, tx, ty, _ = w[s]
            a.update(tx, ty, sch.support(s) and touching[s], dt)
            roll[s] += a.roll
            pitch[s] += a.pitch


class LandingOrientationControl:
    """The landing orientation controller (eq. 7) on both ankles, from each touch-down.
    See :class:`~hubowalk.controllers.LandingOrientation`."""

    name: ClassVar[str] = "landing_orientation"
    stage: ClassVar[Stage] = "ankle"

    def __init__(self, gains: LandingGains) -> None:
        self.ankles = {s: LandingOrientation(gains) for s in SIDES}
        self._ankles = tuple(self.ankles.items())       # (side, ankle), in SIDES order
        self.was_touching = {s: True for s in SIDES}

    def reset(self) -> None:
        for a in self.ankles.values():
            a.reset()
        self.was_touching = {s: True for s in SIDES}

    def update(self, tick: Tick) -> None:
        r, sch, dt, was = tick.reading, tick.schedule, tick.dt, self.was_touching
        w, roll, pitch = r.wrench, tick.ankle_roll, tick.ankle_pitch
        for s, a in self._ankles:
            touching = r.touching[s]
            if touching and not was[s]:
                a.touch_down()
            was[s] = touching
            _, _, _, tx, ty, _ = w[s]
            a.update(tx, ty, sch.support(s) and touching, dt)
            roll[s] += a.roll
            pitch[s] += a.pitch


class ZmpPelvisControl:
    """The ZMP controller on the pelvis, in double support at the stop: it brings the
    measured ZMP to the centre of the soles as they stand (measured, not as planned).
    See :class:`~hubowalk.controllers.ZmpControl`."""

    name: ClassVar[str] = "zmp"
    stage: ClassVar[Stage] = "pelvis"

    def __init__(self, gains: ZmpGains, ankle_body: dict[Side, int],
                 sole_center: dict[str, float], left_yaw: int, right_yaw: int) -> None:
        self.zmp = ZmpControl(gains)
        self.ankle_body = ankle_body
        self.forward = 0.5 * (sole_center["left"] + sole_center["right"])
        self.left_yaw, self.right_yaw = left_yaw, right_yaw

    def reset(self) -> None:
        self.zmp.reset()

    def update(self, tick: Tick) -> None:
        z = self.zmp
        if tick.schedule.at_rest:
            ref, ankle = tick.ref, tick.reading.ankle
            la, ra = ankle["left"], ankle["right"]
            yaw = 0.5 * (ref[self.left_yaw] + ref[self.right_yaw])
            want_x = 0.5 * (la[0] + ra[0]) + self.forward * math.cos(yaw)
            want_y = 0.5 * (la[1] + ra[1]) + self.forward * math.sin(yaw)
            z.update(tick.reading.zmp_x, tick.reading.zmp_y, want_x, want_y, True, tick.dt)
        else:
            z.active = False
        tick.pelvis_dx += z.dx
        tick.pelvis_dy += z.dy


class TorsoAttitudeControl:
    """Torso attitude feedback on the ankles of the feet that carry weight (measured: the F/T
    sensor over the contact threshold), whatever the schedule says, except while a landing
    hold searches the ground (the body must be let down into a pit). The torso's roll and
    pitch come from its orientation (the inclination sensor), their rates from the gyro.
    See :class:`~hubowalk.controllers.TorsoAttitude`."""

    name: ClassVar[str] = "torso_attitude"
    stage: ClassVar[Stage] = "ankle"

    def __init__(self, gains: AttitudeGains) -> None:
        self.torso = TorsoFilter(gains)
        self.ankles = {s: TorsoAttitude(gains) for s in SIDES}
        self._ankles = tuple(self.ankles.items())       # (side, ankle), in SIDES order

    def reset(self) -> None:
        self.torso.reset()
        for a in self.ankles.values():
            a.reset()

    def update(self, tick: Tick) -> None:
        r, dt, torso = tick.reading, tick.dt, self.torso
        gx, gy, _ = r.gyro
        torso.update(r.roll, r.pitch, dt, gx, gy)     # once: both ankles read the same
        holding = tick.schedule.holding       # the foot searches the ground: let the body go
        w, touching, roll, pitch = r.wrench, r.touching, tick.ankle_roll, tick.ankle_pitch
        # each foot's max(fz, 0.0) as the builtin decides (a tie and NaN included), written
        # out, in SIDES order (left, right)
        fl, fr = w["left"][2], w["right"][2]
        loads = (0.0 if 0.0 > fl else fl, 0.0 if 0.0 > fr else fr)
        total = loads[0] + loads[1]
        for (s, a), load in zip(self._ankles, loads):
            share = load / total if total > 0.0 else 0.0
            a.update(torso, touching[s] and not holding, dt, share)
            roll[s] += a.roll
            pitch[s] += a.pitch


_NO_OFFSET = {s: (0.0, 0.0) for s in SIDES}
#: each ankle's first channel in the references
_LEFT, _RIGHT = ANKLE_CHANNEL["left"], ANKLE_CHANNEL["right"]


def _measure_dcm(tick: Tick, error: DcmError, pelvis: int, ref: list[float],
                 foot_offset=_NO_OFFSET, pelvis_offset=(0.0, 0.0)) -> float:
    """Feed ``error`` the pelvis's error relative to the loaded feet: the measured pelvis
    against its reference (with the pelvis stage's offsets so far and ``pelvis_offset``),
    less the loaded feet's measured ankles against their references (with ``foot_offset``),
    weighted by their normal force. ``ref``: ``tick.r``, the references as Python floats
    (12,). Returns that total force (N; 0: no foot loaded, nothing measured).

    Python floats throughout (``tolist``): the same IEEE doubles as numpy's scalars, without
    their per-operation cost."""
    r = tick.reading
    w, touching = r.wrench, r.touching
    ax = ay = tot = 0.0
    # each foot in SIDES order (left, right), written out
    fz = w["left"][2]
    if touching["left"] and fz > 0.0:
        p0, p1, _ = r.ankle["left"]
        fo = foot_offset["left"]
        ax += fz * (p0 - ref[_LEFT] - fo[0])
        ay += fz * (p1 - ref[_LEFT + 1] - fo[1])
        tot += fz
    fz = w["right"][2]
    if touching["right"] and fz > 0.0:
        p0, p1, _ = r.ankle["right"]
        fo = foot_offset["right"]
        ax += fz * (p0 - ref[_RIGHT] - fo[0])
        ay += fz * (p1 - ref[_RIGHT + 1] - fo[1])
        tot += fz
    if tot > 0.0:
        pel = r.pelvis
        v0, v1, _ = r.velocity
        px = ref[pelvis] + tick.pelvis_dx + pelvis_offset[0]
        py = ref[pelvis + 1] + tick.pelvis_dy + pelvis_offset[1]
        error.measure(pel[0] - px - ax / tot, pel[1] - py - ay / tot, v0, v1, px, py, tick.dt)
    return tot


class StepPlacementControl:
    """Step placement (beyond the paper) on the swing foot's reference, while it is in the
    air by its F/T sensor (lifted, not yet down again): the plan's foothold moves by the
    measured DCM error, the pelvis measured against the loaded feet. Runs after the pelvis
    stage's offsets (it writes the swing ankle's x, y in ``tick.ref``).
    See :class:`~hubowalk.placement.StepPlacement`."""

    name: ClassVar[str] = "step_placement"
    stage: ClassVar[Stage] = "pelvis"
    #: it moves the swing ankle's reference, in ``tick.ref`` and ``tick.r`` both
    writes_ref: ClassVar[bool] = True
    keeps_r: ClassVar[bool] = True

    def __init__(self, gains: PlacementGains, ankle_body: dict[Side, int], height: float,
                 pelvis: int) -> None:
        self.place = StepPlacement(gains, height)
        self.ankle_body = ankle_body
        self.pelvis = pelvis
        #: (side, its ankle's first channel in the references), in SIDES order
        self._channels = tuple((s, ANKLE_CHANNEL[s]) for s in SIDES)

    def reset(self) -> None:
        self.place.reset()

    def update(self, tick: Tick) -> None:
        r, sch, ref, rl, pl = tick.reading, tick.schedule, tick.ref, tick.r, self.place
        off, sh, dt = pl.offset, pl.shift, tick.dt
        tot = _measure_dcm(tick, pl.error, self.pelvis, rl, off, sh)
        if tot > 0.0:
            fl = r.wrench["left"][2]
            pl.follow(fl / tot if r.touching["left"] and fl > 0.0 else 0.0, dt)
        tick.pelvis_dx += sh[0]
        tick.pelvis_dy += sh[1]
        walking = not sch.at_rest
        swing, k = sch.swing, sch.step
        u = 0.0
        if swing in off:                        # a foot swings: its phase in the swing
            rec = sch.gen.records[k]
            u = (sch.t_sched - rec.t1) / (rec.t2 - rec.t1)
        lifted, landed, early, touching = sch.lifted, sch.landed, sch.early, r.touching
        active = False
        for s, c in self._channels:
            flying = walking and swing == s and lifted[s] == k and \
                landed[s] != k and early[s] is None and not touching[s]
            pl.update(s, flying, u if swing == s else 0.0, rl[c + 3], dt)
            active |= flying
            o = off[s]
            ref[c] = rl[c] = rl[c] + o[0]
            ref[c + 1] = rl[c + 1] = rl[c + 1] + o[1]
        pl.active = active


class DcmPelvisControl:
    """DCM feedback (beyond the paper) on the pelvis reference while walking: the measured
    DCM error (the pelvis against the loaded feet, after the step placement's references)
    moves the pelvis back, ``dp = -k xi_err``; once the walk is over it lets go to the ZMP
    controller. See :class:`~hubowalk.dcm.DcmFeedback`."""

    name: ClassVar[str] = "dcm"
    stage: ClassVar[Stage] = "pelvis"

    def __init__(self, gains: DcmGains, ankle_body: dict[Side, int], height: float,
                 pelvis: int) -> None:
        self.dcm = DcmFeedback(gains, height)
        self.ankle_body = ankle_body
        self.pelvis = pelvis

    def reset(self) -> None:
        self.dcm.reset()

    def update(self, tick: Tick) -> None:
        c = self.dcm
        _measure_dcm(tick, c.error, self.pelvis, tick.r)
        c.update(not tick.schedule.at_rest, tick.dt)
        tick.pelvis_dx += c.dx
        tick.pelvis_dy += c.dy
