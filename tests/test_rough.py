"""Rough ground (issue 8): step placement from the measured DCM, and why the runs of a sweep
fell, counted by cause."""

from __future__ import annotations

import math
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

from hubowalk.controllers import CONTROLLERS, OPT_IN
from hubowalk.dcm import GRAVITY, DcmError, DcmFeedback, DcmGains
from hubowalk.gait import LEFT, RIGHT
from hubowalk.joints import gait_config
from hubowalk.model import RobotModel
from hubowalk.placement import PlacementGains, StepPlacement
from hubowalk.plan import load_plan
from hubowalk.simscene import footholds, random_course
from hubowalk.simulate import SimOptions, Simulator
from hubowalk.support import FootSupport, SupportGains
from hubowalk.sweep import causes_text, fall_cause_key, parse_sweep, summarize

ROOT = Path(__file__).resolve().parent.parent

PLANS_DIR = ROOT / "plans"


# ---------------------------------------------------------------------- the DCM and the offset

def test_the_dcm_error_is_the_error_plus_its_rate_over_omega():
    """xi = e + e'/omega, omega = sqrt(g / z_c) (the capture point of the LIPM), with e' the
    pelvis's measured velocity less its reference's rate, both filtered: a steady state gives
    xi -> e + (v - v_ref) / omega."""
    z_c, dt = 0.6, 0.01
    err = DcmError(z_c, 0.03)
    omega = math.sqrt(9.81 / z_c)
    assert err.omega == pytest.approx(omega) and GRAVITY == 9.81
    v, v_ref = (0.2, -0.1), (0.05, 0.02)
    for i in range(300):
        err.measure(0.01, -0.02, v[0], v[1], 1.0 + v_ref[0] * i * dt, v_ref[1] * i * dt, dt)
    assert err.xi[0] == pytest.approx(0.01 + (v[0] - v_ref[0]) / omega, abs=1e-9)
    assert err.xi[1] == pytest.approx(-0.02 + (v[1] - v_ref[1]) / omega, abs=1e-9)


def test_dcm_feedback_moves_the_pelvis_against_the_error_beyond_its_band():
    """dp = -k (xi - band) per axis, at most ``limit``, at most ``rate`` per second; after
    the walk it returns to zero with its time constant."""
    g = DcmGains(gain=1.0, gain_forward=0.5, deadband=0.03, deadband_forward=0.05,
                 limit=0.03, rate=1.0, recovery=0.2)
    for xi, want in (((0.0, 0.02), (0.0, 0.0)), ((0.07, 0.045), (-0.01, -0.015)),
                     ((-0.2, -0.5), (0.03, 0.03))):
        fb = DcmFeedback(g, 0.6)
        fb.error.xi = list(xi)
        fb.update(True, 0.01)                  # one tick: at most 10 mm
        assert abs(fb.dx) <= 0.01 + 1e-12 and abs(fb.dy) <= 0.01 + 1e-12
        for _ in range(20):
            fb.update(True, 0.01)
        assert (fb.dx, fb.dy) == pytest.approx(want, abs=1e-12)
    fb.update(False, 0.1)
    assert fb.dy == pytest.approx(0.03 * math.exp(-0.1 / 0.2))


def _fly(p: StepPlacement, side: str, yaw: float, ticks: int = 100, dt: float = 0.01) -> None:
    for i in range(ticks):
        p.update(side, True, 0.5 * i / ticks, yaw, dt)


@pytest.mark.parametrize("yaw", [0.0, math.radians(90.0), math.radians(-30.0)])
def test_a_swinging_foot_moves_by_the_gain_times_the_dcm_error_beyond_the_dead_band(yaw):
    """In the foot's frame: dp = k (xi - band) forward and sideways, outward at most
    ``outward``, never inward; the pelvis follows the feet it stands on."""
    g = PlacementGains(gain=1.5, deadband=0.02, deadband_forward=0.05, rate=10.0,
                       forward=0.06, outward=0.08, inward=0.0, freeze=0.85, smooth=0.0)
    c, s = math.cos(yaw), math.sin(yaw)
    for side, out in (("right", -1.0), ("left", 1.0)):
        for fwd, lat in ((0.07, 0.03 * out), (0.0, 0.2 * out), (-0.2, -0.05 * out)):
            p = StepPlacement(g, 0.6)
            p.xi = [c * fwd - s * lat, s * fwd + c * lat]      # given in the foot's frame
            _fly(p, side, yaw)
            want_f = min(max(1.5 * (fwd - math.copysign(0.05, fwd)) if abs(fwd) > 0.05
                             else 0.0, -0.06), 0.06)
            want_l = 1.5 * (lat - math.copysign(0.02, lat)) if abs(lat) > 0.02 else 0.0
            want_l = min(max(want_l * out, 0.0), 0.08) * out   # outward only, at most 80 mm
            dx, dy = p.offset[side]
            assert c * dx + s * dy == pytest.approx(want_f, abs=1e-9)
            assert -s * dx + c * dy == pytest.approx(want_l, abs=1e-9)
            # touched down: the foot stands at its offset, the other stays on the plan
            p.update(side, False, 0.6, yaw, 0.01)
            assert p.held[side] == pytest.approx([dx, dy])
            other = "left" if side == "right" else "right"
            assert p.offset[other] == [0.0, 0.0]
            for _ in range(200):       # standing on that foot alone: the pelvis goes with it
                p.follow(1.0 if side == "left" else 0.0, 0.01)
            assert p.shift == pytest.approx([dx, dy], abs=1e-9)


def test_an_offset_returns_to_the_plan_over_the_next_swing():
    """From where the foot lifted (late or not), over 40 % of the swing, on a cycloid; the
    reference follows through its filter, without a jump."""
    p = StepPlacement(PlacementGains(smooth=0.03), 0.6)
    p.held["left"] = [0.0, 0.05]
    p.update("left", False, 0.0, 0.0, 0.01)
    for _ in range(200):
        p.update("left", False, 0.1, 0.0, 0.01)
    assert p.offset["left"][1] == pytest.approx(0.05, abs=1e-9)
    last = p.offset["left"][1]
    p.update("left", True, 0.25, 0.0, 0.01)       # lifted late, at a quarter of the swing
    assert abs(p.offset["left"][1] - last) < 1e-6     # no jump
    for i in range(1, 200):                           # xi = 0: nothing new builds up
        p.update("left", True, 0.25 + 0.4 * min(i / 40, 1.0), 0.0, 0.01)
    assert p.raw["left"] == pytest.approx([0.0, 0.0], abs=1e-12)
    assert p.offset["left"] == pytest.approx([0.0, 0.0], abs=1e-6)


# ---------------------------------------------------------------------- on against off

def _run(name: str, seed: int, rough: float, disable: frozenset[str] = frozenset(),
         enable: frozenset[str] = frozenset()):
    plan = load_plan(PLANS_DIR / f"{name}.yaml")
    model = RobotModel.load()
    course = random_course(seed, footholds(plan, gait_config(plan, model)), rough)
    return plan, Simulator(plan, model, SimOptions(bumps=course, settle=0.5, disable=disable,
                                                   enable=enable)).run(log="none")


@pytest.mark.parametrize("name,seed", [("marking_time", 5), ("forward_walk", 23)])
def test_step_placement_keeps_the_robot_up_where_it_falls_without(name, seed):
    """Seeded 10 mm courses where the body falls sideways without step placement (it stands
    with gains from 1.2 to 1.8: not a knife edge); with it the swing feet land outward of
    the plan's footholds and the walk ends on its feet. The DCM feedback and the support
    controller (which takes the same DCM error back while a sole pivots) are off in both runs
    (on these courses each saves the robot on its own: the effect measured is the step's).
    Step placement is opt-in (``enable``): beside the DCM feedback it changes no fall rate.
    (The forward walk's course 1 no longer rolls over without it since the load
    feed-forward became a default; of courses 0-27, 5 and 23 roll over without it and stand
    with it, and only 23 stands at every gain from 1.2 to 1.8. Marking time's course 3 no
    longer falls without it since landings take millimetres of terrain as the ground,
    ``ground_found``; of courses 0-19, 5 and 9 fall without it and stand with it, and 5 rolls
    over.)"""
    assert "step_placement" in CONTROLLERS and "step_placement" in OPT_IN
    plan, off = _run(name, seed, 0.01, frozenset({"dcm", "support"}))
    assert off.fell
    fall = [e for e in off.events if e.kind == "fall"][-1]
    assert "rolled" in fall.detail
    _, on = _run(name, seed, 0.01, frozenset({"dcm", "support"}), frozenset({"step_placement"}))
    assert not on.fell and on.steps_done == len(plan.steps)
    # the executed references: the feet went sideways off the plan's footholds, by at most
    # the outward limit, and never inward
    ref, sup = on.log["ref"], on.log["support"][:, 0]
    held = footholds(plan, gait_config(plan, RobotModel.load()))
    ys = sorted({round(f.y, 6) for f in held})
    moved = 0.0
    for base, side in ((LEFT, 1.0), (RIGHT, -1.0)):
        y = ref[:, base + 1]
        near = np.array([min(ys, key=lambda v: abs(v - yy)) for yy in y])
        dev = (y - near) * side                      # outward positive
        assert dev.min() > -1e-6 and dev.max() <= 0.08 + 1e-6
        moved = max(moved, float(dev.max()))
    assert moved > 0.01
    assert sup.size


@pytest.mark.parametrize("name,seed", [("marking_time", 9), ("forward_walk", 7)])
def test_dcm_feedback_keeps_the_robot_up_where_it_falls_without(name, seed):
    """Seeded 10 mm courses where the robot falls without the DCM feedback (the default
    controllers otherwise, but for ``support``, which takes the same DCM error back while a
    sole pivots on an edge and on these courses saves the robot too: it is off in both runs,
    the effect measured is the DCM feedback's); with it the walk ends on its feet. Not a
    coin-flip: on these two
    courses the outcome is the same with the course scaled to 9 and 11 mm (of the first 20
    courses of each plan, the only others like it are marking time 8 and forward walk 16,
    found before the load feed-forward became a default; since then the forward walk's
    course 0 no longer falls without it, and of its courses 3, 4, 5, 7 and 16, which do, only
    3 does so at 9 and 11 mm too). Since landings take millimetres of terrain as the ground
    (``ground_found``) the courses are marking time 9 (of 0-19, 5 and 9 fall without it and
    stand with it; only 9 at 9 and 11 mm too) and the forward walk 7 (of 0-19: 1, 7, 12, 13,
    15, 16, 17 and 18; of 1, 7, 12, 16 and 17 checked, 7 and 16 at 9 and 11 mm too)."""
    assert "dcm" in CONTROLLERS
    plan, off = _run(name, seed, 0.01, frozenset({"dcm", "support"}))
    assert off.fell
    _, on = _run(name, seed, 0.01, frozenset({"support"}))
    assert not on.fell and on.steps_done == len(plan.steps)


def test_a_loaded_sole_that_tilts_is_supported_only_on_the_high_side_of_its_cop():
    """A rigid sole across an edge tilts about it while loaded, its CoP on the edge: the
    support ends there on the side that hangs (y_hi = p_y when its +y side is down, sin
    roll < -tilt; x_lo = p_x when its heel is down); a level or unloaded sole is supported
    whole again (after ``hold`` level)."""
    g = SupportGains(load=0.2, tilt=0.035, filter=0.0, hold=0.05)
    sole = (-0.081, 0.153, -0.07, 0.07)
    f = FootSupport(g, sole)
    load = 0.2 * 9.81 * 55.0
    f.update(300.0, 0.01, -0.035, 0.0, -math.sin(math.radians(4.0)), load, 1.0, 0.01)
    assert f.edge and (f.y_lo, f.y_hi) == pytest.approx((-0.07, -0.035))
    assert (f.x_lo, f.x_hi) == pytest.approx((-0.081, 0.153))
    f.update(300.0, 0.04, -0.035, math.sin(math.radians(3.0)), 0.0, load, 1.0, 0.01)
    assert f.x_lo == pytest.approx(0.04) and f.y_hi == pytest.approx(-0.035)   # held
    for _ in range(6):                         # level for longer than hold: the whole sole
        f.update(300.0, 0.0, 0.0, 0.0, 0.0, load, 1.0, 0.01)
    assert not f.edge and (f.x_lo, f.x_hi, f.y_lo, f.y_hi) == pytest.approx(sole)
    # a tilted sole that carries less than ``load`` of the weight measures nothing
    f.update(50.0, 0.01, -0.035, 0.0, -0.1, load, 1.0, 0.01)
    assert not f.edge and f.y_hi == pytest.approx(0.07)


@pytest.mark.parametrize("rough", [0.0095, 0.01, 0.0105])
def test_the_support_controller_keeps_the_robot_up_where_a_sole_pivots_on_an_edge(rough):
    """Marking time, seed 68: the right foot's box (9 mm at 10 mm roughness) reaches 16 mm
    under the inner edge of the left sole, whose outer 43 mm hang over a pit, so the left sole
    pivots about the box's edge, inside its ankle, as it is loaded; with the other default
    controllers alone the body rolls out over it and falls at step 0. With ``support`` (measuring
    that pivot from the F/T CoP and the sole's tilt, and taking the DCM error toward the
    hanging side back at the pelvis) the walk ends on its feet; the same with the course scaled
    to 9.5, 10, 10.5, 11 and 11.5 mm (not a coin flip; measured when the load feed-forward
    became a default: seed 16, this test's course before, stands at 9 mm without ``support``
    since). Since landings take millimetres of terrain as the ground (``ground_found``) seed
    68 falls with ``support`` at 9.5, 10.5 and 11 mm, and the course is seed 16 again: of
    marking time's courses 0-99, 16, 51, 52, 62, 68 and 75 fall without it and stand with it
    at 10 mm; 16 does at 9.5, 10, 10.5 and 11.5 mm too, but falls with it at 11 mm (none of
    the six holds at both 9.5 and 11 mm)."""
    assert "support" in CONTROLLERS and "support" not in OPT_IN     # on by default
    plan, off = _run("marking_time", 16, rough, disable=frozenset({"support"}))
    assert off.fell
    _, on = _run("marking_time", 16, rough)
    assert not on.fell and on.steps_done == len(plan.steps)


@pytest.mark.parametrize("rough", [0.01, 0.0105, 0.011])
def test_the_heel_pivot_gain_keeps_the_robot_up_where_it_pitches_back(rough):
    """Forward walk, tuning seed 169: after a landing on a bump, a loaded sole stands toe-up
    (the CoP on the edge it pivots about) with the DCM behind that edge; with the support
    controller sideways only (``heel`` 0) the robot pitches back and falls. Taking the backward
    DCM error back at the pelvis while a sole stands toe-up (``support_gains.heel``) walks the
    course to its end; the same with the course scaled to 10.5 and 11 mm (at 9.5 mm the walk
    stands either way). (Seed 134, this test's course before, walks without the gain since
    landings take millimetres of terrain as the ground, ``ground_found``: of seeds 100-199 at
    10 mm, 108 and 169 fall pitched back without it and walk with it; 108 falls otherwise at
    9.5, 10.5 and 11 mm.)"""
    def run(heel: float):
        plan = load_plan(PLANS_DIR / "forward_walk.yaml")
        model = RobotModel.load()
        course = random_course(169, footholds(plan, gait_config(plan, model)), rough)
        opt = SimOptions(bumps=course, settle=0.5, support_gains=SupportGains(heel=heel))
        return plan, Simulator(plan, model, opt).run(log="none")

    plan, off = run(0.0)
    fall = next(e for e in off.events if e.kind == "fall")
    assert off.fell and "pitched back" in fall.detail
    _, on = run(1.0)
    assert not on.fell and on.steps_done == len(plan.steps)


# ---------------------------------------------------------------------- falls by cause

def test_the_summary_counts_falls_by_their_first_cause():
    sweep = parse_sweep("plans: [../plans/forward_walk.yaml]\nseeds: 6\nroughness: [0.01]\n",
                        str(ROOT / "sweeps" / "causes.yaml"))
    plan = sweep.runs()[0].key()[0]
    details = ["pit landing: rolled right after a landing that found no ground (a pit) at "
               "step 7; tilt 40.5 deg", "", "bump landing: pitched back after a landing on a "
               "bump at step 12; tilt 41 deg", "pit landing: rolled left after ...",
               "trip: tripped: the swing foot hit the ground or a bump at step 3, then "
               "rolled right", ""]
    rows = []
    for seed, d in enumerate(details):
        rows.append({"plan": plan, "seed": str(seed), "roughness": "0.01",
                     "disabled": "none", "fell": "1" if d else "0", "fall_cause": d,
                     "error": ""})
    [g] = summarize(sweep, rows)
    assert g["falls"] == "4"
    # by hand: pit landing twice, then bump landing and trip once each (ties by name)
    assert g["fall_causes"] == "pit landing 2; bump landing 1; trip 1"
    assert fall_cause_key("rolled right: rolled right; tilt 40 deg") == "rolled right"
    assert causes_text(Counter()) == ""


# ---------------------------------------------------------------------- the swing foot

def _swing_tick(u: float, deficit: float, tripped: bool, dt: float = 0.01):
    """A control tick in the middle of a right swing (step 3, t1 = 1 s, t2 = 1.5 s) at
    phase ``u``, the right ankle measured ``deficit`` under its height reference."""
    from types import SimpleNamespace

    from hubowalk.control import Tick

    rec = SimpleNamespace(t1=1.0, t2=1.5)
    sch = SimpleNamespace(swing="right", step=3, checked=3, at_rest=False,
                          lifted={"left": 2, "right": 3}, landed={"left": 2, "right": 2},
                          early={"left": None, "right": None},
                          tripped={"left": -1, "right": 3 if tripped else -1},
                          t_sched=1.0 + 0.5 * u, gen=SimpleNamespace(records={3: rec}))
    ref = np.zeros(12)
    ref[RIGHT + 2] = 0.12
    reading = SimpleNamespace(ankle={"left": [0.0, 0.1, 0.09], "right": [0.0, -0.1,
                                                                         0.12 - deficit]})
    return Tick(None, reading, sch, ref, dt)


def test_swing_height_takes_back_the_deficit_beyond_its_band_and_lifts_a_tripped_swing():
    """``h* = w(u) (clip(k (e - e0), 0, h_max) + h_trip)``, reached at ``rate`` (swing.py's
    formula, written out here): a right ankle 20 mm under its reference, k = 1, e0 = 8 mm,
    h_max = 20 mm, h_trip = 15 mm; no filter; the fade is 1 to u = 0.6 and 0 from 0.85."""
    from hubowalk.swing import SwingGains, SwingHeight, fade

    g = SwingGains(gain=1.0, deadband=0.008, clear_max=0.02, trip=0.015, filter=0.0,
                   rate=0.3, fade_start=0.6, fade_end=0.85)
    c = SwingHeight(g)
    z = RIGHT + 2
    heights = []
    for i in range(10):                       # u 0.2 .. 0.38: the deficit's 12 mm
        t = _swing_tick(0.2 + 0.02 * i, 0.02, False)
        c.update(t)
        heights.append(t.ref[z] - 0.12)
        assert t.r[z] == t.ref[z]                          # both references moved
        assert t.ref[LEFT + 2] == 0.0                       # the stance ankle never
    # 3 mm a tick (0.3 m/s over 10 ms) up to 12 mm, then held
    assert heights[:5] == pytest.approx([0.003, 0.006, 0.009, 0.012, 0.012])
    t = _swing_tick(0.4, 0.02, True)                       # a trip: 15 mm more, at the rate
    c.update(t)
    assert t.ref[z] - 0.12 == pytest.approx(0.015)
    for _ in range(5):
        t = _swing_tick(0.42, 0.02, True)
        c.update(t)
    assert t.ref[z] - 0.12 == pytest.approx(0.027)
    # the fade, half-cosine: at u = 0.725 half of it; past 0.85 nothing is left
    assert fade(0.725, 0.6, 0.85) == pytest.approx(0.5)
    assert fade(0.6, 0.6, 0.85) == 1.0 and fade(0.85, 0.6, 0.85) == 0.0
    for u in np.arange(0.44, 0.9, 0.01):
        t = _swing_tick(float(u), 0.02, True)
        c.update(t)
    assert t.ref[z] == pytest.approx(0.12)
    # an ankle that follows (within the band) or is above its reference gets nothing
    c2 = SwingHeight(g)
    for deficit in (0.007, -0.01):
        t = _swing_tick(0.3, deficit, False)
        c2.update(t)
        assert t.ref[z] == 0.12


def test_swing_height_leaves_a_foot_that_has_not_left_the_ground_or_has_landed():
    """Contact, not the schedule: a swing foot whose F/T never went under the lift-off force
    (``lifted`` is an older step) or that touched down early on a bump is not lifted."""
    from hubowalk.swing import SwingGains, SwingHeight

    c = SwingHeight(SwingGains(filter=0.0))
    for change in ({"lifted": {"left": 2, "right": 2}},
                   {"early": {"left": None, "right": 0.01}}):
        t = _swing_tick(0.3, 0.03, True)
        for k, v in change.items():
            setattr(t.schedule, k, v)
        c.update(t)
        assert t.ref[RIGHT + 2] == 0.12


def test_swing_height_brings_a_lagging_swing_ankle_up_to_its_reference(monkeypatch):
    """On the simulated robot (the fast walk, flat floor): each tick a swing foot is in the
    air in the rising half of its swing (u 0.1-0.5), its ankle's measured height against the
    landing scheduler's reference (the plan's, before any raise). The position servos lag a
    rising reference by some millimetres; swing_height (here with no dead band) takes the
    deficit back: measured, the median 4.7 -> 3.1 mm and the upper decile 10.0 -> 5.4 mm
    (asserted with margin: under 0.8 and 0.7 of the run without).
    (With the default 8 mm band it acts only beyond it: on the seeded 15 mm courses 1-5 mm
    raises in the rising half of most swings.)"""
    from hubowalk.landing import ANKLE_CHANNEL, LandingScheduler
    from hubowalk.swing import SwingGains

    deficits: list[float] = []
    orig = LandingScheduler.update

    def update(self, d, reading, ref):
        r = orig(self, d, reading, ref)
        s, k = self.swing, self.step
        if s is not None and k >= self.checked and self.lifted[s] == k and \
                self.early[s] is None and not reading.touching[s]:
            rec = self.gen.records[k]
            if 0.1 <= (self.t_sched - rec.t1) / (rec.t2 - rec.t1) <= 0.5:
                deficits.append(r[ANKLE_CHANNEL[s] + 2] - reading.ankle[s][2])
        return r

    monkeypatch.setattr(LandingScheduler, "update", update)
    plan, model = load_plan(PLANS_DIR / "fast_walk.yaml"), RobotModel.load()
    out = {}
    for gain in (0.0, 1.0):
        deficits.clear()
        opt = SimOptions(settle=0.2, enable=frozenset({"swing_height"}),
                         swing_gains=SwingGains(gain=gain, deadband=0.0))
        res = Simulator(plan, model, opt).run(log="none")
        assert not res.fell and len(deficits) > 300
        out[gain] = (float(np.median(deficits)), float(np.percentile(deficits, 90)))
    (med0, p90_0), (med1, p90_1) = out[0.0], out[1.0]
    assert med0 > 0.002                     # the servos do lag: the ankle is under its reference
    assert med1 < 0.8 * med0 and p90_1 < 0.7 * p90_0


def test_swing_level_turns_an_airborne_sole_back_to_level_and_lets_go_after():
    """``p' = s_x / tau``, ``r' = -s_y / tau`` on the foot's inclinometer (swing.py's
    formula): a right sole in the air pitched 3 deg toe-down (its x axis's z component
    ``-sin 3 deg``) and rolled 2 deg left side up gets, after ``n`` ticks with the tilt
    held, ``n dt/tau`` times that turned the other way (toe up: a negative ankle pitch;
    a negative roll); the stance foot nothing; once the foot touches the offsets decay by
    ``exp(-dt / release)`` a tick."""
    from types import SimpleNamespace

    from hubowalk.swing import SwingGains, SwingLevel

    sx, sy = -math.sin(math.radians(3.0)), math.sin(math.radians(2.0))
    R = np.eye(3)
    R[2, 0], R[2, 1] = sx, sy                  # only the z components are read
    d = SimpleNamespace(site_xmat={1: np.zeros(9), 2: R.ravel().copy()})
    g = SwingGains(level_tau=0.1, level_limit=0.15, level_force=20.0, release=0.05)
    c = SwingLevel(g, {"left": 1, "right": 2})
    for _ in range(5):
        t = _swing_tick(0.3, 0.0, False)
        t.d = d
        t.reading.wrench = {"left": (0.0, 0.0, 500.0, 0.0, 0.0, 0.0),
                            "right": (0.0, 0.0, 5.0, 0.0, 0.0, 0.0)}
        c.update(t)
    assert t.ankle_pitch["right"] == pytest.approx(5 * 0.01 / 0.1 * sx)
    assert t.ankle_roll["right"] == pytest.approx(-5 * 0.01 / 0.1 * sy)
    assert t.ankle_pitch["left"] == 0.0 and t.ankle_roll["left"] == 0.0
    before = t.ankle_pitch["right"]
    t = _swing_tick(0.3, 0.0, False)
    t.d = d
    t.reading.wrench = {"left": (0.0, 0.0, 500.0, 0.0, 0.0, 0.0),
                        "right": (0.0, 0.0, 100.0, 0.0, 0.0, 0.0)}   # it touches
    c.update(t)
    assert t.ankle_pitch["right"] == pytest.approx(before * math.exp(-0.01 / 0.05))
