"""The landing scheduler: the schedule clock, the landing timing controller's hold, and the
ground each foot found.

The paper's time scheduler runs the walking pattern on its own clock (the *schedule time*):

- At the end of each swing (the first control tick at or after its ``t2``) the landing is
  checked. A foot that touches stands where it is: the height of the ground it found becomes
  its offset from the plan's ground (within :data:`GROUND_DEADBAND` it is the plan's ground).
  A foot that does not touch starts a hold (landing timing, the experiment's event "A"): the
  schedule clock stops while the foot keeps reaching down (:class:`LandingTiming`) until it
  touches or the wait runs out.
- A swing foot that meets the ground before its landing, in the second half of its swing and
  above the deadband (a bump), stops where it met it (an *early touch-down*), its reference
  levelling off smoothly (a soft maximum over :data:`EARLY_SMOOTH`, not a kink).
- When a hold ends on contact the foot's reference does not jump to the ground it found: it
  starts from where the hold had reached and comes to the ground over :data:`SOFT_LANDING`
  seconds on a cycloid (a soft landing instead of a slam).
- The *load transfer* (beyond the paper, the opt-in ``load_transfer``): that soft landing
  advances only as the foot's measured normal force ``F`` leaves room under the weight
  ``W``, its cycloid's phase at the rate
  ``clip((TRANSFER_STOP W - F) / (TRANSFER_BAND W), 0, 1) / SOFT_LANDING``. A foot that
  found the pit's floor on its toe and already carries the weight is not pushed further down
  (the leg would extend under the whole body and throw it up: the README's 40 mm pit landed
  at 3.1x the weight that way); the height where its load stopped it is its ground until it
  lifts, then it returns to the plan's as any offset does (below). Without it the paper's
  fixed soft landing runs as it always did, whatever the load.
- Contact, not only the schedule, says which foot supports: a foot that has not left the
  ground since its lift-off time (its F/T under :data:`LIFT_FORCE`) still supports. A swing
  foot that touches in the first part of its swing, after it left the ground, has hit
  something: a ``swing_contact`` event (a trip).
- *The ground found* (beyond the paper, ``ground_found``, a default): millimetres of terrain
  are the ground, :data:`FOUND_DEADBAND` instead of :data:`GROUND_DEADBAND` (which took 70 %
  of a 10 mm course's boxes and pits, 2.5-10 mm, for the plan's floor: a foot that landed on
  a 6 mm box kept its reference 6 mm into it, one that a hold brought onto a 6 mm pit's floor
  was pulled back up), and the ground is :meth:`Sensors.ground_found`, the highest of the
  sole's contacts with the world (where a flat sole across an edge rests; not the other
  foot), instead of the mean of all its contacts (:meth:`Sensors.ground_height`).
- A foot that stood off the plan's ground returns to it over the first :data:`OFFSET_BLEND`
  of its next swing, on a cycloid ``b(u) = u - sin(2 pi u) / 2 pi``, while it has hardly moved
  forward (so that it clears the edge of the pit or bump it stood on).

:meth:`LandingScheduler.update` runs once per control period before the controllers and
writes the offsets into the reference; :meth:`LandingScheduler.advance` moves the clock.
"""

from __future__ import annotations

import math

import numpy as np

from .controllers import LandingTiming, TimingGains
from .events import Event
from .gait import LEFT, RIGHT, WalkGenerator
from .plan import Step
from .sensing import Reading, Sensors
from .sides import SIDES, Side

#: a landed foot's height is taken as the ground's only beyond this (m): below it, servo lag
#: and the ankle's compliance, not terrain
GROUND_DEADBAND = 0.008
#: ... with ``ground_found``: the sole's contacts, which servo lag and the ankle's compliance
#: do not move, read a flat floor within 0.7 mm; a 5 mm course's smallest box is 1.25 mm
FOUND_DEADBAND = 0.001
#: a foot that stood off the plan's ground returns to it over this fraction of its next swing
OFFSET_BLEND = 0.4
#: a swing foot has left the ground once its normal force is under this (N)
LIFT_FORCE = 30.0
#: how long a foot takes to come to the ground a landing hold found (s)
SOFT_LANDING = 0.15
#: the width of the soft maximum that levels an early touch-down's reference off (m)
EARLY_SMOOTH = 0.002
#: a swing foot touching before this fraction of its swing has tripped
TRIP_PHASE = 0.6
#: load transfer: a landing hold's soft landing stops at this load (times the weight) ...
TRANSFER_STOP = 1.0
#: ... and goes at full speed under ``TRANSFER_STOP - TRANSFER_BAND`` times the weight
TRANSFER_BAND = 0.5


def _soft_max(a: float, b: float, eps: float) -> float:
    """``max(a, b)`` with a continuous slope: ``b + eps log(1 + exp((a - b) / eps))``."""
    x = (a - b) / eps
    return a + eps * math.log1p(math.exp(-x)) if x > 0.0 else b + eps * math.log1p(math.exp(x))
#: how many steps the generator holds queued ahead of the one it walks: the balanced pelvis
#: chooses a swing that changes the stance width together with the step after it (the
#: two-step horizon), so that step must be known when the swing is built, as in `plan`'s
#: batch generation; the paper's mode looks at no step ahead (the same references either way)
AHEAD = 2
#: index of each ankle's first channel in the generator's 12 channels
ANKLE_CHANNEL = {"left": LEFT, "right": RIGHT}
_ANKLE_Z = tuple((s, ANKLE_CHANNEL[s] + 2) for s in SIDES)


class LandingScheduler:
    """The schedule clock and the landings of one run (see the module doc).

    ``t_sched``: the schedule time; ``checked``: landings checked so far (steps done);
    ``hold_total``: the time the schedule has been held; ``hold_times``: each finished hold's
    length (s); ``early[side]``: the ground height where an early touch-down stopped a foot."""

    def __init__(self, gen: WalkGenerator, steps: list[Step], sensors: Sensors,
                 ankle_height: float, gains: TimingGains, use_timing: bool, dt: float,
                 events: list[Event], transfer_weight: float | None = None,
                 ground_found: bool = False) -> None:
        self.gen = gen
        #: ``ground_found``: the ground a foot found, its dead band and reading (module doc)
        self.deadband = FOUND_DEADBAND if ground_found else GROUND_DEADBAND
        self._read_ground = sensors.ground_found if ground_found else sensors.ground_height
        #: the robot's weight (N) for the load transfer (None: the fixed soft landing)
        self.transfer_weight = transfer_weight
        self.pending = list(steps)
        self.sensors = sensors
        self.ankle_height = ankle_height
        self.timing = LandingTiming(gains)
        self.use_timing = use_timing
        self.dt = dt
        self.events = events
        self.t_sched = 0.0
        self.checked = 0                # landings checked (the next one to check)
        self.last_checked = -1          # the step of the landing checked last
        self.hold_total = 0.0
        self.hold_times: list[float] = []
        self.offset = {"left": 0.0, "right": 0.0}        # ground found under each foot (m)
        self.offset_from = {"left": 0.0, "right": 0.0}   # ... when its swing began
        self.early: dict[str, float | None] = {"left": None, "right": None}
        self.soft: dict[str, list[float] | None] = {"left": None, "right": None}
        self._last_z = {"left": math.nan, "right": math.nan}   # each ankle's last reference
        self.lifted = {"left": -1, "right": -1}   # the step whose swing left the ground
        self.landed = {"left": -1, "right": -1}   # ... and touched it again (a landing)
        self.tripped = {"left": -1, "right": -1}
        self.swing: str | None = None   # the swinging leg at this tick (None: both support)
        self.step = -1                  # the step at this tick
        self.at_rest = False            # the walk is over: the robot stands

    def stand_on(self, ground: dict[str, float]) -> None:
        """The feet start on the ground found under their soles (m, from the plan's)."""
        for s, h in ground.items():
            self.offset[s] = self.offset_from[s] = h

    @property
    def holding(self) -> bool:
        return self.timing.holding

    def _ground(self, d, side: Side) -> float:
        """The ground under a foot relative to the plan's ground, within the reach limits."""
        z = self._read_ground(d, side, self.ankle_height)
        return min(max(z, -self.timing.g.max_reach), 0.1)

    def _settle(self, side: str, found: float) -> None:
        if abs(found) < self.deadband:         # flat ground: the plan's height
            found = 0.0
        self.offset[side] = self.offset_from[side] = found

    def update(self, d, reading: Reading, ref: np.ndarray) -> list[float]:
        """One control period: sample the generator at the schedule time into ``ref`` (12,),
        check a due landing, run a hold, and add each foot's ground offset to ``ref``.
        Returns the same 12 values as Python floats (the arithmetic is done on them: the same
        IEEE doubles as numpy's, without numpy's cost per element)."""
        gen, touching, timing = self.gen, reading.touching, self.timing
        r = gen.sample(self.t_sched).tolist()
        if self.pending and gen.queued < AHEAD:
            gen.push(self.pending.pop(0))
        records = gen.records
        t = self.t_sched
        if self.checked < len(records) and t >= records[self.checked].t2 - 1e-9:
            rec = records[self.checked]
            self.last_checked = self.checked
            self.checked += 1
            early = self.early[rec.swing]
            if early is not None or (self.use_timing and touching[rec.swing]):
                if early is not None:
                    self.offset[rec.swing] = self.offset_from[rec.swing] = early
                    self.early[rec.swing] = None
                else:
                    # landed: the foot now stands where it is (a bump, a shallow dip)
                    self._settle(rec.swing, self._ground(d, rec.swing))
                # where the reference was and where the ground is: what is left to go (the
                # soft maximum of an early touch-down had not quite reached the bump's top; a
                # sole over a pit's edge stands lower) goes over the soft landing, never in
                # one jump
                gap = self._last_z[rec.swing] - (r[ANKLE_CHANNEL[rec.swing] + 2]
                                                 + self.offset[rec.swing])
                if math.isfinite(gap) and gap != 0.0:
                    self.soft[rec.swing] = [gap, 0.0, 0.0]
            elif self.use_timing:
                timing.start()
                self.events.append(Event(d.time, "landing_hold_start", rec.index,
                                         f"{rec.swing} foot not on the ground at the end "
                                         "of its swing"))
        if timing.holding:
            side = records[self.last_checked].swing
            if timing.update(touching[side], self.dt):
                before = self.offset[side] - timing.reach     # where the hold had reached
                self._settle(side, self._ground(d, side) if touching[side] else -timing.reach)
                if touching[side]:
                    # from there to the ground it found, not in one jump
                    # (with the load transfer: as the foot takes its load, see update)
                    self.soft[side] = [before - self.offset[side], 0.0, 1.0]
                self.hold_times.append(timing.waited)
                text = f"waited {timing.waited:.3f} s, reached {timing.reach * 1000:.1f} mm lower"
                if timing.timed_out:
                    self.events.append(Event(d.time, "landing_hold_timeout", self.last_checked,
                                             text))
                    self.events.append(Event(d.time, "landing_hold_end", self.last_checked,
                                             text + " (gave up)"))
                else:
                    self.events.append(Event(d.time, "landing_hold_end", self.last_checked,
                                             text))
        _, k, swing = gen.swing_at(t)
        self.swing, self.step = swing, k
        offset, offset_from, softs = self.offset, self.offset_from, self.soft
        transfer = self.transfer_weight
        blend = 0.0
        for s, z in _ANKLE_Z:
            lifted = swing == s and k >= self.checked     # lifted, not yet landed
            if lifted:
                rec = records[k]
                u = (t - rec.t1) / (rec.t2 - rec.t1)
                # back to the plan's height over the first part of the swing
                v = min(max(u / OFFSET_BLEND, 0.0), 1.0)
                blend = v - math.sin(2 * math.pi * v) / (2 * math.pi)
                offset[s] = offset_from[s] * (1.0 - blend)
            elif swing != s:
                offset_from[s] = offset[s]
            r[z] += offset[s]
            if lifted:
                if self.lifted[s] != k and not touching[s] and \
                        reading.wrench[s][2] < LIFT_FORCE:
                    self.lifted[s] = k
                if self.lifted[s] == k and touching[s]:
                    if u > 0.5:
                        self.landed[s] = k
                    elif u < TRIP_PHASE and self.tripped[s] != k:
                        self.tripped[s] = k
                        self.events.append(Event(d.time, "swing_contact", k,
                                                 f"{s} foot met the ground at {u:.0%} of "
                                                 "its swing"))
                # early touch-down (a bump): the foot stops where it met the ground
                if self.early[s] is None and touching[s] and u > 0.5 and \
                        (found := self._ground(d, s)) >= self.deadband:
                    self.early[s] = found
                    self.events.append(Event(d.time, "early_touch_down", k,
                                             f"{s} foot met the ground {found * 1000:+.1f}"
                                             " mm from the plan's height before the end of "
                                             "its swing"))
                early = self.early[s]
                if early is not None:
                    r[z] = _soft_max(r[z], self.ankle_height + early, EARLY_SMOOTH)
            soft = softs[s]
            if soft is not None:
                v = min(soft[1] / SOFT_LANDING, 1.0)
                rest = soft[0] * (1.0 - (v - math.sin(2 * math.pi * v) / (2 * math.pi)))
                if lifted and soft[2] and transfer is not None:
                    # the foot lifts again where its load stopped it: that is its ground now,
                    # and it goes back to the plan's over the swing's first part
                    offset_from[s] += rest
                    offset[s] += rest * (1.0 - blend)
                    r[z] += rest * (1.0 - blend)
                    softs[s] = None
                    continue
                r[z] += rest
                if transfer is None or not soft[2]:
                    soft[1] += self.dt
                else:
                    # load transfer: the cycloid advances only while the foot carries less than
                    # the weight (full speed under half of it)
                    gate = (TRANSFER_STOP * transfer - reading.wrench[s][2]) \
                        / (TRANSFER_BAND * transfer)
                    soft[1] += self.dt * (0.0 if gate < 0.0 else (1.0 if gate > 1.0 else gate))
                if v >= 1.0:
                    softs[s] = None
        if timing.holding:
            r[ANKLE_CHANNEL[records[self.last_checked].swing] + 2] -= timing.reach
        for s, z in _ANKLE_Z:
            self._last_z[s] = r[z]
        self.at_rest = gen.stopped and t >= gen.end_time - 1e-9
        ref[:] = r
        return r

    def support(self, side: str) -> bool:
        """This foot supports: the schedule says so, or it touched down early on a bump, or it
        has not left the ground since its lift-off time."""
        return self.swing != side or self.early[side] is not None or \
            self.lifted[side] != self.step

    def advance(self) -> None:
        """After a control period: the schedule moves on, unless a landing holds it (it keeps
        the control grid: a landing is checked on the first tick at or after its ``t2``)."""
        if self.timing.holding:
            self.hold_total += self.dt
        else:
            gen = self.gen
            self.t_sched = min(self.t_sched + self.dt, gen.end_time) if gen.stopped \
                else self.t_sched + self.dt
