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
from hubowalk.landing import FOUND_DEADBAND, GROUND_DEADBAND, OFFSET_BLEND, LandingScheduler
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

    ground_found = ground_height      # the same scripted ground (for ``ground_found``)


class Walk:
    """A scheduler over four 0.8 s steps of 0.1 m, with scripted contact."""

    def __init__(self, use_timing: bool = True, gains: TimingGains | None = None,
                 ground_found: bool = False) -> None:
        self.config = GaitConfig()
        steps = [Step(stride=0.1, period=0.8)] * 4
        self.gen = WalkGenerator(self.config)
        self.gen.push(steps[0])
        self.events: list = []
        self.sensors = FakeSensors()
        self.gains = gains or TimingGains()
        self.sched = LandingScheduler(self.gen, steps[1:], self.sensors,
                                      self.config.ankle_height, self.gains, use_timing, DT,
                                      self.events, ground_found=ground_found)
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
    for _ in range(1, 21):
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


def _touch_down_early(bump: float, at: float, **walk) -> tuple[Walk, str]:
    """A walk whose first swing foot meets a bump ``bump`` high at phase ``at`` of its swing,
    run to its ``early_touch_down`` event; the walk and the swing side."""
    w = Walk(**walk)
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    rec = w.gen.records[w.sched.step]
    w.sensors.ground[side] = bump

    def contact(s, sched):
        if s != side or sched.swing != side:
            return w.on_flat_ground(s, sched)
        return (sched.t_sched - rec.t1) / (rec.t2 - rec.t1) > at

    w.contact = contact
    w.until(lambda: any(e.kind == "early_touch_down" for e in w.events))
    return w, side


def _walk_to_the_landing_on_top(w: Walk, side: str, bump: float) -> None:
    """From the early touch-down to the landing the foot's reference stays at or above the
    bump's top (checked every tick)."""
    while w.sched.checked == 0:
        w.tick()
        assert w.ref[Z[side]] >= w.config.ankle_height + bump - 1e-12
        w.sched.advance()
        w.d.time += DT


def test_an_early_touch_down_on_a_bump_stops_the_foot_where_it_met_the_ground():
    bump = 0.015
    w, side = _touch_down_early(bump, 0.7)  # the foot meets the bump at 70 % of its swing
    assert w.sched.early[side] == pytest.approx(bump)
    assert w.sched.support(side)            # an early touch-down is a support foot
    _walk_to_the_landing_on_top(w, side, bump)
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


def test_a_hold_that_finds_the_ground_lands_softly_without_a_jump():
    from hubowalk.landing import SOFT_LANDING

    w = Walk()
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    found = {"now": False}
    w.contact = lambda s, sched: s != side or found["now"]
    w.until(lambda: w.sched.holding)
    for _ in range(30):                              # 30 mm down, then the ground at -12 mm
        w.step()
    w.sensors.ground[side] = -0.012
    z_before = w.ref[Z[side]]
    found["now"] = True
    zs = []
    for _ in range(int(SOFT_LANDING / DT) + 3):
        w.step()
        zs.append(w.ref[Z[side]])
    # no jump where the hold ends (it had reached 31 mm down; the ground is 12 mm down) ...
    assert abs(zs[0] - z_before) < 0.003
    assert np.max(np.abs(np.diff(zs))) < 0.004
    # ... and after the soft landing the foot stands on the ground it found
    assert zs[-1] == pytest.approx(w.config.ankle_height - 0.012, abs=1e-6)


def test_a_swing_foot_that_touches_early_in_its_swing_has_tripped():
    w = Walk()
    w.until(lambda: w.sched.swing is not None)
    rec = w.gen.records[w.sched.step]
    w.until(lambda: w.sched.t_sched > rec.t1 + 0.2 * (rec.t2 - rec.t1))   # it left the ground
    w.contact = lambda s, sched: True                                     # and hits a bump
    w.step()
    assert [e.kind for e in w.events][-1] == "swing_contact"
    assert w.events[-1].step == rec.index


# --------------------------------------------------------------------- load transfer
def _hold_then_ground(w: Walk, ground: float = -0.012) -> str:
    """Walk into a hold, reach down 30 mm, then let the swing foot find ``ground``; returns
    the side (the step after the contact is not taken)."""
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    found = {"now": False}
    w.contact = lambda s, sched: s != side or found["now"]
    w.until(lambda: w.sched.holding)
    for _ in range(30):
        w.step()
    w.sensors.ground[side] = ground
    found["now"] = True
    return side


def _soft_landing(transfer_weight: float | None, force: float, ticks: int) -> list[float]:
    w = Walk()
    w.sched.transfer_weight = transfer_weight
    side = _hold_then_ground(w)
    w.reading.wrench[side] = (0.0, 0.0, force, 0.0, 0.0, 0.0)
    zs = []
    for _ in range(ticks):
        w.step()
        zs.append(float(w.ref[Z[side]]))
    return zs


def test_load_transfer_off_is_the_papers_fixed_soft_landing_and_unloaded_the_same():
    """Without the load transfer the soft landing is the fixed cycloid over SOFT_LANDING (the
    test above); with it, a foot that carries nothing yet follows exactly the same path."""
    from hubowalk.landing import SOFT_LANDING

    n = int(SOFT_LANDING / DT) + 3
    paper = _soft_landing(None, 0.0, n)
    assert _soft_landing(500.0, 0.0, n) == paper
    assert paper[-1] == pytest.approx(GaitConfig().ankle_height - 0.012, abs=1e-6)
    # the paper's path does not look at the load: a loaded foot lands the same way
    assert _soft_landing(None, 800.0, n) == paper


def test_load_transfer_stops_the_descent_of_a_foot_that_carries_the_weight():
    """With the load transfer the cycloid advances at the rate
    ``clip((W - F) / (W / 2), 0, 1) / SOFT_LANDING``: not at all while the foot carries the
    whole weight ``W`` or more, at half speed at three quarters of it."""
    from hubowalk.landing import SOFT_LANDING

    n = int(SOFT_LANDING / DT) + 3
    paper = _soft_landing(None, 0.0, 2 * n)
    loaded = _soft_landing(500.0, 600.0, n)
    # the first tick is where the hold had reached (the same start); then it stays
    assert loaded[0] == paper[0]
    assert max(loaded) - min(loaded) < 1e-12
    half = _soft_landing(500.0, 375.0, 2 * n)
    # at half speed the cycloid at tick i is the paper's at tick i / 2
    for i in range(2, 2 * n - 2, 2):
        assert half[i] == pytest.approx(paper[i // 2], abs=1e-9)


def test_a_landing_stopped_by_its_load_becomes_the_feet_ground_until_the_next_swing():
    """The foot lifts again from where its load stopped it (no jump) and comes back to the
    plan's height over the first OFFSET_BLEND of its next swing."""
    w = Walk()
    w.sched.transfer_weight = 500.0
    side = _hold_then_ground(w)
    w.reading.wrench[side] = (0.0, 0.0, 600.0, 0.0, 0.0, 0.0)
    w.step()
    stood = float(w.ref[Z[side]])
    # stopped where the hold had reached (31 mm down), not on the ground found (12 mm down)
    assert abs(stood - (w.config.ankle_height - 0.012)) > 0.01
    zs = []
    w.until(lambda: w.sched.swing == side)
    rec = w.gen.records[w.sched.step]
    while w.sched.t_sched < rec.t1 + OFFSET_BLEND * (rec.t2 - rec.t1) + DT:
        t = w.sched.t_sched
        w.step()                        # the references at schedule time t
        zs.append(float(w.ref[Z[side]]) - planned_z(w, side, t))
    assert abs(zs[0] - (stood - w.config.ankle_height)) < 1e-3    # no jump at the lift
    assert np.max(np.abs(np.diff(zs))) < 0.003
    assert abs(zs[-1]) < 1e-6                                     # back on the plan


def _pit_run(depth: float, enable: frozenset[str],
             disable: frozenset[str] = frozenset()) -> tuple[float, int]:
    from pathlib import Path

    from hubowalk.model import RobotModel
    from hubowalk.plan import load_plan
    from hubowalk.simulate import SimOptions, Simulator
    from hubowalk.terrain import Bump

    plan = load_plan(Path(__file__).resolve().parent.parent / "plans" / "forward_walk.yaml")
    model = RobotModel.load()
    pit = Bump(x=1.27, y=0.1, length=0.4, width=0.18, height=-depth)
    res = Simulator(plan, model, SimOptions(bumps=(pit,), enable=enable, disable=disable)
                    ).run(log="none")
    fl, fr = res.log["ft_left"][:, 2], res.log["ft_right"][:, 2]
    assert not res.fell
    return float(max(fl.max(), fr.max()) / (9.81 * model.mass)), int(((fl < 20) & (fr < 20)).sum())


def test_load_transfer_lands_in_the_readmes_40mm_pit_under_2_5_weights():
    """Item 3 of the walking issue on the README's 40 mm pit: the foot that finds the pit's
    floor on its toe no longer has its leg extended under the whole weight (the pelvis rose
    23 mm and came down at 3.1x): with the load transfer the largest normal force is under
    2.5x the weight and both feet are never off the ground; without it, over. Both with the
    load feed-forward and the support controller off: the feed-forward's offsets move the
    searching foot too (the default walks this pit at 1.9x, tests/test_as_planned.py), and
    this is the paper's soft landing against the load transfer, the rest alike."""
    no_ff = frozenset({"compliance", "support"})
    on = _pit_run(0.04, frozenset({"load_transfer"}), no_ff)
    off = _pit_run(0.04, frozenset(), no_ff)
    assert on[0] < 2.5 and on[1] == 0
    assert off[0] > 2.5


# --------------------------------------------------------------------- the ground found
def test_the_sole_contacts_read_the_floor_and_a_small_box_apart_by_more_than_the_deadband():
    """The ground a foot found, measured by MuJoCo (no scheduler): the robot stands with its
    left sole on a 2.5 mm box (the smallest box of a 10 mm course, whose heights are uniform
    in [2.5, 10] mm) and its right on the floor. The contact points' height is the box's
    within the penetration (under a millimetre), and the floor's within the same: both
    sides of ``ground_found``'s :data:`FOUND_DEADBAND`, so the scheduler takes the box and not
    the floor (the default's 8 mm :data:`GROUND_DEADBAND` takes the box for the floor)."""
    import mujoco

    from hubowalk.model import RobotModel
    from hubowalk.plan import Plan
    from hubowalk.simulate import SimOptions, Simulator
    from hubowalk.terrain import Bump

    box = 0.0025
    bump = Bump(x=0.036, y=0.0885, length=0.3, width=0.2, height=box)   # the whole left sole
    sim = Simulator(Plan(steps=(Step(),) * 2), RobotModel.load(), SimOptions(bumps=(bump,)))
    sim._initial_state()
    mujoco.mj_step(sim.mj, sim.data, 300)             # 0.3 s standing, the weight on both
    h = sim.config.ankle_height
    left = sim.sensors.ground_found(sim.data, "left", h)
    right = sim.sensors.ground_found(sim.data, "right", h)
    assert abs(left - box) < 0.001 and abs(right) < 0.001
    assert left >= FOUND_DEADBAND and abs(right) < FOUND_DEADBAND
    assert left < GROUND_DEADBAND


@pytest.mark.parametrize("box", [0.0025, 0.006, -0.004])
def test_millimetres_of_ground_found_at_a_landing_are_where_the_foot_stands(box):
    """A 10 mm course's boxes and pits are 2.5-10 mm high or deep: with ``ground_found`` one
    found at the end of a swing is the foot's ground (its reference stands there until its
    next swing), not the plan's floor (the default's 8 mm dead band keeps the reference on the
    floor: a 6 mm box's 6 mm into it)."""
    off = Walk()
    off.until(lambda: off.sched.swing is not None)
    off.sensors.ground[off.sched.swing] = box
    off.until(lambda: off.sched.checked == 1)
    assert off.sched.offset[off.gen.records[0].swing] == 0.0
    w = Walk(ground_found=True)
    w.until(lambda: w.sched.swing is not None)
    side = w.sched.swing
    w.sensors.ground[side] = box
    w.until(lambda: w.sched.checked == 1)
    assert w.sched.offset[side] == box
    # standing, once the soft landing from where the swing ended is over: the reference is
    # the plan's ankle height plus the box
    from hubowalk.landing import SOFT_LANDING

    for _ in range(int(SOFT_LANDING / DT) + 2):
        w.step()
    assert w.sched.swing != side
    assert w.ref[Z[side]] == pytest.approx(w.config.ankle_height + box, abs=1e-12)


def test_a_hold_that_finds_a_shallow_pit_floor_leaves_the_foot_on_it():
    """A hold that ends on a 4 mm pit's floor: after the soft landing the foot's reference is
    on that floor, not pulled back up to the plan's (the 8 mm dead band did that: the stance
    leg then stood 4 mm short)."""
    from hubowalk.landing import SOFT_LANDING

    w = Walk(ground_found=True)
    side = _hold_then_ground(w, ground=-0.004)
    for _ in range(int(SOFT_LANDING / DT) + 3):
        w.step()
    assert w.sched.offset[side] == -0.004
    assert w.ref[Z[side]] == pytest.approx(w.config.ankle_height - 0.004, abs=1e-6)


def test_an_early_touch_down_on_a_3mm_box_stops_the_foot_on_its_top():
    """With ``ground_found`` a swing foot that meets a 3 mm box in the second half of its swing
    stops there (an early touch-down), the reference never pushing it into the box."""
    bump = 0.003
    w, side = _touch_down_early(bump, 0.8, ground_found=True)
    assert w.sched.early[side] == bump
    _walk_to_the_landing_on_top(w, side, bump)
    assert w.sched.offset[side] == bump


def test_the_ground_found_is_the_highest_contact_with_the_world_not_the_other_foot():
    """``Sensors.ground_found`` on a constructed contact state: the left sole touches the
    floor at 0 mm, a box's top at 6 mm (a sole across its edge) and the right foot at 35 mm
    (brushing past it). The ground is the box's top: the highest contact with the world's
    geoms; the other foot is not ground (the mean of every contact, ``ground_height``, reads
    13.7 mm, a bump that is not there)."""
    from hubowalk.model import RobotModel
    from hubowalk.plan import Plan
    from hubowalk.simulate import SimOptions, Simulator
    from hubowalk.terrain import Bump

    box = Bump(x=0.5, y=0.0, length=0.2, width=0.2, height=0.006)
    sim = Simulator(Plan(steps=(Step(),) * 2), RobotModel.load(), SimOptions(bumps=(box,)))
    sensors, mj = sim.sensors, sim.mj
    left, right = min(sensors.sole_geoms["left"]), min(sensors.sole_geoms["right"])
    floor, top = sorted(sensors.ground_geoms)[:2]
    assert int(mj.geom_bodyid[left]) != 0 and int(mj.geom_bodyid[right]) != 0
    pairs = [(floor, left, 0.0), (left, top, 0.006), (right, left, 0.035)]   # (geom1, geom2, z)
    contact = SimpleNamespace(geom1=np.array([p[0] for p in pairs]),
                              geom2=np.array([p[1] for p in pairs]),
                              pos=np.array([[0.5, 0.0, p[2]] for p in pairs]))
    d = SimpleNamespace(ncon=3, contact=contact, xpos=sim.data.xpos)
    h = sim.config.ankle_height
    assert sensors.ground_found(d, "left", h) == 0.006
    assert sensors.ground_height(d, "left", h) == pytest.approx((0.0 + 0.006 + 0.035) / 3)
