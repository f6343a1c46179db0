"""The robot does what the plan says: the load feed-forward (``compliance``, on by default)
against ``--disable compliance``.

Truth here is independent of the controller's own arithmetic: the joint deflections come from
MuJoCo's joint positions and the passive compliance joints, lift-offs and touch-downs from the
ankle F/T sensors (the swing foot under 30 N, then over a fifth of the weight) against the
plan's step times, as ``benchmarks/walk_as_planned.py`` measures them.
"""

import math

import numpy as np
import pytest
from conftest import PLANS

from hubowalk.compliance import LegLoads
from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step, load_plan
from hubowalk.simulate import SimOptions, Simulator

MODEL = RobotModel.load()
WEIGHT = 9.81 * MODEL.mass


def simulate(plan, on=True):
    """With the load feed-forward (a default controller) or without it."""
    disable = frozenset() if on else frozenset({"compliance"})
    return Simulator(plan, MODEL, SimOptions(disable=disable, settle=0.5)).run()


def test_the_loads_are_read_from_the_model():
    """The servo stiffness and the compliance springs the MJCF gives (models/khr3.xml: kp 3000
    for hip roll, hip pitch, knee, 2000 for hip yaw and ankles; compliance 1500 pitch and 1200
    roll N m/rad behind each ankle)."""
    loads = LegLoads(MODEL.mj)
    for s in ("left", "right"):
        np.testing.assert_allclose(1.0 / loads.inv_k[s], [2000, 3000, 3000, 3000, 2000, 2000])
        springs = sorted((j, round(1.0 / inv)) for _, inv, j in loads.comp[s])
        assert springs == [(4, 1500), (5, 1200)]
        assert MODEL.mj.body(loads.foot[s]).name == f"{s}_foot"


def _timing(res):
    """Lift-off and touch-down errors (s) of every step, from the ankle F/T (as
    benchmarks/walk_as_planned.py)."""
    t, log = res.t, res.log
    sched = log["sched"][:, 0]
    lift, land = [], []
    for rec in res.records:
        fz = log[f"ft_{rec.swing}"][:, 2]
        i1 = int(np.searchsorted(sched, rec.t1 - 1e-9))
        i2 = int(np.searchsorted(sched, rec.t2 - 1e-9))
        lo, hi = max(i1 - 30, 0), min(i2 + 30, len(t) - 1)
        under = lo + np.flatnonzero(fz[lo:hi] < 30.0)
        if under.size == 0:
            continue
        a = int(under[0])
        over = a + np.flatnonzero(fz[a:hi + 20] > WEIGHT / 5.0)
        if over.size == 0:
            continue
        lift.append(t[a] - t[i1])
        land.append(t[int(over[0])] - t[i2])
    return np.array(lift), np.array(land)


@pytest.fixture(scope="module")
def marking_runs():
    plan = Plan(steps=(Step(period=0.8),) * 6)
    return simulate(plan), simulate(plan, on=False)


def test_the_feed_forward_takes_the_sag_out_of_the_stance_leg(marking_runs):
    """Standing on one leg the pelvis sinks as the knee servo and the ankle give under the
    load; the feed-forward brings it back to the planned height (the pelvis's measured height
    against its reference, mid single support)."""
    def sag(res):
        log, sched = res.log, res.log["sched"][:, 0]
        out = []
        for rec in res.records[1:-1]:
            i = int(np.searchsorted(sched, 0.5 * (rec.t1 + rec.t2) - 1e-9))
            out.append(log["ref"][i, 2] - log["pelvis"][i, 2])
        return float(np.median(out))

    on, off = marking_runs
    assert not on.fell and not off.fell
    assert sag(off) > 0.0015            # the stance leg gives ~2 mm without it
    assert abs(sag(on)) < 0.5 * sag(off)


def test_the_feed_forward_brings_lift_off_and_touch_down_nearer_the_plan(marking_runs):
    on, off = marking_runs
    lift_on, land_on = _timing(on)
    lift_off, land_off = _timing(off)
    assert len(lift_on) >= 4 and len(lift_off) >= 4
    err_on = np.median(np.abs(np.r_[lift_on, land_on]))
    err_off = np.median(np.abs(np.r_[lift_off, land_off]))
    assert err_on < 0.7 * err_off


def _turn(res):
    """The pelvis's yaw, start to end, over the plan's."""
    pel, ref = res.log["pelvis"], res.log["ref"]
    return float((pel[-1, 5] - pel[0, 5]) / (ref[-1, 3] - ref[0, 3]))


def _travel(res):
    """The pelvis's travel, start to end, along the plan's, over the plan's."""
    pel, ref = res.log["pelvis"], res.log["ref"]
    d = ref[-1, :2] - ref[0, :2]
    return float((pel[-1, :2] - pel[0, :2]) @ d / (d @ d))


def test_a_quick_turn_reaches_its_angle_with_the_feed_forward_only():
    """8 turns of 15 deg at 0.7 s (not a shipped plan): the pelvis's yaw at the end against
    the plan's; without the feed-forward the lightly loaded feet slip their yaw away."""
    plan = Plan(steps=(Step(period=0.7, turn=math.radians(15.0)),) * 8 + (Step(period=0.7),))
    on, off = simulate(plan), simulate(plan, on=False)
    assert not on.fell
    assert _turn(on) >= 0.97
    assert _turn(off) < _turn(on) - 0.05


def test_a_side_walk_reaches_its_lateral_travel():
    """Side steps of 60 mm at 0.9 s (not a shipped plan): at least 95 % of the planned
    lateral travel of the pelvis, start to end."""
    plan = Plan(first_swing="left",
                steps=(Step(period=0.9, side=0.06), Step(period=0.9)) * 3)
    on, off = simulate(plan), simulate(plan, on=False)
    assert not on.fell
    assert _travel(on) >= 0.95
    assert _travel(on) > _travel(off)


def test_simulate_runs_the_feed_forward_by_default_and_disables_it_on_request(run, tmp_path):
    """A default controller: a plain ``simulate`` runs it (the summary lists it),
    ``--disable compliance`` leaves the other default controllers; it is no longer opt-in, so
    ``--enable compliance`` is refused with exit 2, as is any controller that is not opt-in."""
    plan = tmp_path / "p.yaml"
    plan.write_text("steps:\n  - {stride: 0.05, repeat: 2}\n")
    on = run("simulate", plan, "-o", tmp_path / "on.mcap", "--settle", "0.2")
    assert on.exit_code == 0, on.output

    def ran(output: str) -> str:
        # the summary's controllers row, which the table may wrap onto the next lines
        return output[output.index(" controllers "):output.index(" fell ")]

    assert "compliance" in ran(on.output)
    off = run("simulate", plan, "-o", tmp_path / "off.mcap", "--settle", "0.2",
              "--disable", "compliance")
    assert off.exit_code == 0, off.output
    assert "compliance" not in ran(off.output) and "damping" in ran(off.output)
    for name in ("compliance", "damping"):
        bad = run("simulate", plan, "-o", tmp_path / "bad.mcap", "--enable", name)
        assert bad.exit_code == 2
        assert "Traceback" not in bad.output


def _standing_offsets(fz_left: float, fz_right: float, ticks: int = 60) -> np.ndarray:
    """(12,) rad: what the feed-forward adds to the leg joints of the robot standing in its
    first pose (double support, the plan's ZMP between the feet), with the ankle F/T sensors
    reading ``fz_left`` and ``fz_right`` (N), after its filters have settled."""
    from types import SimpleNamespace

    from hubowalk.control import Tick
    from hubowalk.gait import WalkGenerator
    from hubowalk.sensing import Reading

    plan = Plan(steps=(Step(period=0.8),) * 2)
    sim = Simulator(plan, MODEL, SimOptions())
    sim._initial_state()
    ff = sim.controllers()["compliance"]
    gen = WalkGenerator(sim.config)
    gen.push(plan.steps[0])
    reading = Reading()
    reading.wrench = {"left": (0.0, 0.0, fz_left, 0.0, 0.0, 0.0),
                      "right": (0.0, 0.0, fz_right, 0.0, 0.0, 0.0)}
    reading.touching = {"left": fz_left > 60.0, "right": fz_right > 60.0}
    tick = Tick(sim.data, reading, SimpleNamespace(holding=False, swing=None),
                gen.sample(0.0), 0.01)
    for _ in range(ticks):
        tick.q = np.zeros(12)
        ff.update(tick)
    return tick.q.copy()


def test_a_foot_is_compensated_only_for_the_load_it_carries():
    """Standing, the plan puts half the weight on each foot. A foot whose F/T says it carries
    15 % of the weight (a sole on a bump's edge, one just landed in a pit) gets the load part
    of the feed-forward of 15 % over CARRIED of the weight, not of half of it: the joint
    torques ``J^T F`` are linear in the force, so the load part of each joint's offset (the
    offset less the one with no load, the links' own weight) scales by that ratio. A foot
    carrying its planned half in full gets its planned half."""
    from hubowalk.compliance import CARRIED

    half = 0.5 * WEIGHT
    full = _standing_offsets(half, half)
    unloaded = _standing_offsets(0.0, half)        # the left foot in the air: no load part
    light = _standing_offsets(0.15 * WEIGHT, half)
    load_full = full[:6] - unloaded[:6]
    load_light = light[:6] - unloaded[:6]
    assert np.abs(load_full).max() > 2e-3           # the planned half bends the left leg
    np.testing.assert_allclose(load_light, load_full * (0.15 / CARRIED) / 0.5, atol=2e-5)
    # the right foot carries its half either way: its offsets do not depend on the left's
    np.testing.assert_allclose(light[6:], full[6:], atol=1e-9)


def test_the_pit_of_the_readme_lands_softer_with_it_and_never_airborne():
    """The README's 40 mm pit under a landing of the forward walk (the foot searches 0.2 s
    for the ground): with the feed-forward, whose offsets follow the standing plan's load
    through the hold (HOLD_FILTER; kept as they were, the robot left the ground for 60 ms
    after the hold), never both feet under 20 N and the landing under 2.5x the weight;
    without it the landing hits 3.1x."""
    from hubowalk.terrain import parse_bump_spec

    plan = load_plan(PLANS / "forward_walk.yaml")
    pit = (parse_bump_spec("x=1.27,y=0.1,length=0.4,width=0.18,height=-0.04"),)

    def walk(disable):
        res = Simulator(plan, MODEL, SimOptions(bumps=pit, settle=0.5,
                                                disable=frozenset(disable))).run()
        assert not res.fell and res.steps_done == len(plan.steps)
        fz_l, fz_r = res.log["ft_left"][:, 2], res.log["ft_right"][:, 2]
        return res, int(np.sum((fz_l < 20.0) & (fz_r < 20.0))), max(fz_l.max(), fz_r.max())

    res, airborne, peak = walk(())
    assert max(res.hold_times) >= 0.1                   # the pit's hold
    assert airborne == 0 and peak < 2.5 * WEIGHT
    _, _, peak_off = walk(("compliance",))
    assert peak_off > 2.5 * WEIGHT


# ---------------------------------------------------------------- the servo velocity feed-forward
# (``velocity_feedforward``, opt-in: hubowalk.feedforward)

def test_the_servo_leads_are_kv_over_kp_of_the_model():
    """models/README.md: kp 3000 N m/rad (hip roll, hip pitch, knee), 2000 (hip yaw, ankles),
    kv 60 and 40 N m s/rad: every joint's servo lags a ramp by kv / kp = 20 ms."""
    from hubowalk.feedforward import servo_leads

    leads = servo_leads(MODEL.mj, MODEL)
    for s in ("left", "right"):
        np.testing.assert_allclose(leads[s], [40 / 2000, 60 / 3000, 60 / 3000, 60 / 3000,
                                              40 / 2000, 40 / 2000], rtol=1e-12)


@pytest.mark.parametrize("t", [1.05, 1.3, 1.5, 2.0])
def test_the_feed_forward_is_the_planned_joint_velocity_times_the_lead(t):
    """``dq = (kv / kp + dt / 2) q_r'``: against the planned joints' velocity computed another
    way, a central difference of the batch inverse kinematics (:func:`solve_joints`) of the
    batch generator's pieces (:func:`gait.build`, not the online generator the controller
    samples), forward walk, in double and single support."""
    from types import SimpleNamespace

    from hubowalk.control import Tick
    from hubowalk.feedforward import ZOH, VelocityFeedForward
    from hubowalk.gait import PieceTable, WalkGenerator, build
    from hubowalk.joints import solve_joints
    from hubowalk.model import LEG_JOINTS

    plan = load_plan(PLANS / "forward_walk.yaml")
    config = MODEL.gait_config(plan)
    dt = 0.01
    gen = WalkGenerator(config)
    gen.extend(plan.steps)
    ff = VelocityFeedForward(gen, MODEL, MODEL.mj, dt)
    ref = gen.sample(t).copy()
    sched = SimpleNamespace(holding=False, at_rest=False, t_sched=t,
                            early={"left": None, "right": None}, swing=None)
    tick = Tick(None, None, sched, ref, dt)
    tick.q = np.zeros(12)
    ff.update(tick)

    table = PieceTable.from_pieces(build(plan.steps, config).pieces)
    lead = 0.02 + ZOH * dt                          # kv / kp + half the period (s)
    names = MODEL.joint_names
    columns = [names.index(n) for s in ("left", "right") for n in LEG_JOINTS[s]]

    def legs(pos):                                  # (N, 12) -> (N, 12) rad
        return solve_joints(MODEL, np.zeros(len(pos)), pos).q[:, columns]

    # the module doc's formula exactly: IK(r + h v) - IK(r), h = the lead
    pos, vel = table.evaluate(np.array([t]))        # (1, 12) each
    step = legs(pos + lead * vel)[0] - legs(pos)[0]
    np.testing.assert_allclose(tick.q, step, atol=1e-9)
    # ... which is the lead times the planned joint velocity, to first order in the lead
    e = 1e-4
    pos, _ = table.evaluate(np.array([t - e, t + e]))
    q = legs(pos)
    expected = lead * (q[1] - q[0]) / (2 * e)       # (12,) rad
    assert np.abs(expected).max() > 1e-3            # the plan moves the legs here
    np.testing.assert_allclose(tick.q, expected, atol=0.05 * np.abs(expected).max())


def _delay(t, measured, reference, i1, i2):
    """The time shift (s) of ``reference`` that fits ``measured`` best over rows i1..i2."""
    shifts = np.arange(-0.02, 0.08, 0.001)
    err = [np.mean((measured[i1:i2] - np.interp(t[i1:i2] - s, t, reference)) ** 2)
           for s in shifts]
    return float(shifts[int(np.argmin(err))])


@pytest.fixture(scope="module")
def lead_runs():
    plan = Plan(steps=(Step(period=0.8),) * 6)
    return [Simulator(plan, MODEL, SimOptions(settle=0.3, enable=frozenset(on))).run()
            for on in ((), ("velocity_feedforward",))]


def test_the_swing_foot_and_the_sway_no_longer_lag_the_plan(lead_runs):
    """Marking time: the delay between the swing ankle's height as MuJoCo measures it and its
    reference (the middle 70 % of each swing), and between the pelvis's sway and the planned
    one. Without the feed-forward both lag by more than the servo's kv / kp = 20 ms (~30 and
    ~38 ms: the servo plus the zero-order hold plus the ankle's compliance); with it the swing
    foot is within 8 ms of its reference and the sway within 15 ms."""
    out = []
    for res in lead_runs:
        assert not res.fell
        log, t = res.log, res.t
        sched, ref, pel = log["sched"][:, 0], log["ref"], log["pelvis"]
        feet = []
        for rec in res.records[1:-1]:
            b = 6 if rec.swing == "left" else 10
            i1 = int(np.searchsorted(sched, rec.t1 + 0.15 * (rec.t2 - rec.t1)))
            i2 = int(np.searchsorted(sched, rec.t1 + 0.85 * (rec.t2 - rec.t1)))
            feet.append(_delay(t, log[f"ankle_{rec.swing}"][:, 2], ref[:, b], i1, i2))
        i1 = int(np.searchsorted(sched, res.records[1].t1))
        i2 = int(np.searchsorted(sched, res.records[-2].t2))
        mid = 0.5 * (ref[:, 5] + ref[:, 9])            # marking time: the sway is along y
        sway = _delay(t, pel[:, 1] - mid, ref[:, 1] - mid, i1, i2)
        out.append((float(np.median(feet)), sway))
    (foot_off, sway_off), (foot_on, sway_on) = out
    assert foot_off >= 0.02 and sway_off >= 0.025
    assert abs(foot_on) <= 0.008 and abs(sway_on) <= 0.015


def test_the_feed_forward_fades_out_while_a_landing_hold_stops_the_plan():
    """The planned motion stands during a hold: the lead goes to zero over FADE (no jump of
    ``tau q_r'`` in one tick), and comes back after it."""
    from types import SimpleNamespace

    from hubowalk.control import Tick
    from hubowalk.feedforward import FADE, VelocityFeedForward
    from hubowalk.gait import WalkGenerator

    plan = load_plan(PLANS / "forward_walk.yaml")
    gen = WalkGenerator(MODEL.gait_config(plan))
    gen.extend(plan.steps)
    ff = VelocityFeedForward(gen, MODEL, MODEL.mj, 0.01)
    sched = SimpleNamespace(holding=False, at_rest=False, t_sched=1.5,
                            early={"left": None, "right": None}, swing="left")
    tick = Tick(None, None, sched, gen.sample(1.5).copy(), 0.01)

    def lead() -> float:
        tick.q = np.zeros(12)
        ff.update(tick)
        return float(np.abs(tick.q).max())

    walking = lead()
    sched.holding = True
    first = lead()
    for _ in range(int(5 * FADE / 0.01)):
        held = lead()
    assert walking > 1e-3
    assert 0.5 * walking < first < walking          # no jump in one tick
    assert held < 0.01 * walking
    sched.holding = False
    for _ in range(int(5 * FADE / 0.01)):
        back = lead()
    assert abs(back - walking) < 0.01 * walking


def test_simulate_runs_the_velocity_feed_forward_only_when_enabled(run, tmp_path):
    """Opt-in: a plain ``simulate`` does not run it, ``--enable velocity_feedforward`` does
    (the summary's controllers row), the others as they are."""
    plan = tmp_path / "p.yaml"
    plan.write_text("steps:\n  - {stride: 0.05, repeat: 2}\n")

    def ran(output: str) -> set[str]:
        # the summary's controllers row, which the table may wrap onto the next lines
        row = output[output.index(" controllers ") + 13:output.index(" fell ")]
        return {name.strip() for name in " ".join(row.split()).split(",")}

    off = run("simulate", plan, "-o", tmp_path / "off.mcap", "--settle", "0.2")
    assert off.exit_code == 0, off.output
    assert "velocity_feedforward" not in ran(off.output) and "damping" in ran(off.output)
    on = run("simulate", plan, "-o", tmp_path / "on.mcap", "--settle", "0.2",
             "--enable", "velocity_feedforward")
    assert on.exit_code == 0, on.output
    assert ran(on.output) == ran(off.output) | {"velocity_feedforward"}
