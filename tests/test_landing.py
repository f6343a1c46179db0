"""The landing scheduler on its own: a real online generator, fake feet (no physics).

Each test drives :class:`LandingScheduler` tick by tick with a scripted contact state and
ground height, and checks the paper's time scheduler (Fig. 12, event "A" of Fig. 17) against
what it must do: hold the schedule clock while a foot searches, reach down at the set speed,
stand a foot where it found the ground, stop a foot that touched down early, and bring a foot
back to the plan's ground on a cycloid over the first part of its next swing.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hubowalk.controllers import TimingGains
from hubowalk.gait import LEFT, RIGHT, GaitConfig, WalkGenerator
from hubowalk.landing import GROUND_DEADBAND, OFFSET_BLEND, LandingScheduler
from hubowalk.plan import Step
from hubowalk.sensing import Reading

DT = 0.01
Z = {"left": LEFT + 2, "right": RIGHT + 2}


class FakeSensors:
    """The ground height each foot finds (m, relative to the plan's ground)."""

    def __init__(self) -> None:
        self.ground = {"left": 0.0, "right": 0.0}

    def ground_height(self, d, side: str, ankle_height: float) -> float:
        return self.ground[side]


class Walk:
    """A scheduler over four 0.8 s steps of 0.1 m, with scripted contact."""

    def __init__(self, use_timing: bool = True, gains: TimingGains | None = None) -> None:
        self.config = GaitConfig()
        steps = [Step(stride=0.1, period=0.8)] * 4
        self.gen = WalkGenerator(self.config)
        self.gen.push(steps[0])
        self.events: list = []
        self.sensors = FakeSensors()
        self.gains = gains or TimingGains()
        self.sched = LandingScheduler(self.gen, steps[1:], self.sensors,
                                      self.config.ankle_height, self.gains, use_timing, DT,
                                      self.events)
        self.reading = Reading()
        self.ref = np.full(12, np.nan)
        self.d = SimpleNamespace(time=0.0)
        #: the contact of each foot: called with the scheduler, returns touching (default: a
        #: foot touches unless its last reference was more than 1 mm above the flat ground)
        self.contact = self.on_flat_ground

    def on_flat_ground(self, side: str, sched) -> bool:
        z = self.ref[Z[side]]
        return not z > self.config.ankle_height + 1e-3 + sched.offset[side]

    def tick(self) -> None:
        for s in ("left", "right"):
            self.reading.touching[s] = self.contact(s, self.sched)
        self.sched.update(self.d, self.reading, self.ref)

    def step(self) -> None:
        self.tick()
        self.sched.advance()
        self.d.time += DT

    def until(self, cond, limit: int = 2000) -> None:
        for _ in range(limit):
            if cond():
                return
            self.step()
        raise AssertionError("condition never met")


def planned_z(walk: Walk, side: str, t: float) -> float:
    other = WalkGenerator(walk.config)
    for _ in range(4):
        other.push(Step(stride=0.1, period=0.8))
    return float(other.sample(t)[Z[side]])


def test_a_foot_on_the_ground_at_its_landing_walks_on_without_a_hold():
    w = Walk()
    w.until(lambda: w.sched.checked == 2)
    assert not w.sched.holding and w.sched.hold_total == 0.0
    assert [e.kind for e in w.events] == []
    # the schedule clock ran with the simulation clock
    assert w.sched.t_sched == pytest.approx(w.d.time, abs=1e-9)


def test_a_foot_that_finds_no_ground_holds_the_schedule_and_reaches_down():
    w = Walk()
    first = w.gen.records  # filled as the walk goes
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    # this foot never touches until told to
    found = {"now": False}
    w.contact = lambda s, sched: s != side or found["now"]
    w.until(lambda: w.sched.holding)
    assert w.events[-1].kind == "landing_hold_start"
    t_held = w.sched.t_sched
    for k in range(1, 21):
        w.step()
        assert w.sched.t_sched == t_held            # the schedule clock stands still
    # the foot reaches down at the set speed from the tick the hold started, below its
    # planned landing height
    assert w.sched.timing.reach == pytest.approx(21 * DT * w.gains.reach_speed)
    assert w.ref[Z[side]] == pytest.approx(planned_z(w, side, t_held) - w.sched.timing.reach)
    w.sensors.ground[side] = -0.021                 # it finds the ground 21 mm down
    found["now"] = True
    w.step()
    assert not w.sched.holding
    assert [e.kind for e in w.events][-1] == "landing_hold_end"
    assert w.sched.hold_times == pytest.approx([21 * DT])
    assert w.sched.hold_total == pytest.approx(21 * DT)   # the clock stood for 21 ticks
    assert w.sched.offset[side] == pytest.approx(-0.021)
    assert first[0].swing == side


def test_a_hold_gives_up_after_max_wait_and_the_foot_stays_where_it_reached():
    gains = TimingGains(max_wait=0.3, reach_speed=0.1)
    w = Walk(gains=gains)
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    w.contact = lambda s, sched: s != side
    w.until(lambda: w.sched.holding)
    w.until(lambda: not w.sched.holding)
    kinds = [e.kind for e in w.events]
    assert kinds[-2:] == ["landing_hold_timeout", "landing_hold_end"]
    assert w.sched.offset[side] == pytest.approx(-0.03, abs=1e-9)   # 0.3 s at 0.1 m/s
    assert w.sched.hold_times == pytest.approx([0.3])


def test_without_landing_timing_a_missing_ground_does_not_stop_the_clock():
    w = Walk(use_timing=False)
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    w.contact = lambda s, sched: s != side
    w.until(lambda: w.sched.checked == 2)
    assert w.sched.hold_total == 0.0 and not w.events
    assert w.sched.t_sched == pytest.approx(w.d.time, abs=1e-9)


def test_a_small_height_found_at_landing_is_the_plans_ground():
    w = Walk()
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    w.sensors.ground[side] = 0.9 * GROUND_DEADBAND
    w.until(lambda: w.sched.checked == 1)
    assert w.sched.offset[side] == 0.0
    w2 = Walk()
    w2.until(lambda: w2.sched.swing is not None)
    w2.sensors.ground[side] = 1.5 * GROUND_DEADBAND
    w2.until(lambda: w2.sched.checked == 1)
    assert w2.sched.offset[side] == pytest.approx(1.5 * GROUND_DEADBAND)


def test_an_early_touch_down_on_a_bump_stops_the_foot_where_it_met_the_ground():
    w = Walk()
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    rec = w.gen.records[w.sched.step]
    bump = 0.015
    w.sensors.ground[side] = bump

    def contact(s, sched):
        if s != side or sched.swing != side:
            return w.on_flat_ground(s, sched)
        u = (sched.t_sched - rec.t1) / (rec.t2 - rec.t1)
        return u > 0.7                      # the foot meets the bump at 70 % of its swing

    w.contact = contact
    w.until(lambda: any(e.kind == "early_touch_down" for e in w.events))
    assert w.sched.early[side] == pytest.approx(bump)
    assert w.sched.support(side)            # an early touch-down is a support foot
    # from now to the landing the foot's reference stays at or above the bump's top
    while w.sched.checked == 0:
        w.tick()
        assert w.ref[Z[side]] >= w.config.ankle_height + bump - 1e-12
        w.sched.advance()
        w.d.time += DT
    assert w.sched.offset[side] == pytest.approx(bump) and w.sched.early[side] is None


def test_an_offset_returns_to_the_plans_ground_on_a_cycloid_over_the_next_swing():
    w = Walk()
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    w.sensors.ground[side] = 0.02
    w.until(lambda: w.sched.checked == 1)
    w.sensors.ground[side] = 0.0
    # the next swing of the same foot (two steps later)
    w.until(lambda: w.sched.swing == side and w.sched.step == 2)
    rec = w.gen.records[2]
    seen = 0
    while w.sched.swing == side:
        w.tick()
        u = (w.sched.t_sched - rec.t1) / (rec.t2 - rec.t1)
        v = min(max(u / OFFSET_BLEND, 0.0), 1.0)
        expect = 0.02 * (1.0 - (v - math.sin(2 * math.pi * v) / (2 * math.pi)))
        assert w.sched.offset[side] == pytest.approx(expect, abs=1e-12)
        seen += 1
        w.sched.advance()
        w.d.time += DT
    assert seen > 50 and w.sched.offset[side] == 0.0
