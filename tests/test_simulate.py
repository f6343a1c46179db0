"""Closed-loop simulation: the paper's experiments walk, and each controller proves its
effect on against off, in short simulations (a second or so each)."""

import math

import mujoco
import numpy as np
import pytest
from conftest import PLANS

from hubowalk.gait import WalkGenerator, generate
from hubowalk.joints import gait_config
from hubowalk.model import RobotModel, builtin_scene
from hubowalk.plan import Plan, Step, load_plan
from hubowalk.simscene import build_scene, random_course
from hubowalk.simulate import SimOptions, SimulationError, Simulator
from hubowalk.terrain import Bump, parse_bump_spec

MODEL = RobotModel.load()
#: a pit 40 mm deep under the left foot's landing of step 19 of the forward walk (150 mm steps)
PIT = "x=1.27,y=0.1,length=0.4,width=0.18,height=-0.04"


def simulate(plan, **kw):
    if "disable" in kw:
        kw["disable"] = frozenset(kw["disable"])
    return Simulator(plan, MODEL, SimOptions(**kw)).run()


@pytest.fixture(scope="module")
def forward():
    return load_plan(PLANS / "forward_walk.yaml")


@pytest.fixture(scope="module")
def marking():
    return load_plan(PLANS / "marking_time.yaml")


@pytest.fixture(scope="module")
def marking_run(marking):
    return simulate(marking)


def test_forward_walk_walks_to_the_end_where_planned(forward):
    res = simulate(forward)
    planned = generate(forward, config=gait_config(forward, MODEL))
    assert not res.fell and res.steps_done == len(forward.steps)
    s = res.summary()
    assert s["distance"] == pytest.approx(planned.distance(), rel=0.1)
    end = res.log["pelvis"][-1, :2]
    assert np.hypot(*(end - planned.pos[-1, :2])) < 0.1
    assert math.degrees(s["max_tilt"]) < 15


def test_marking_time_steps_in_place_to_the_end(marking_run, marking):
    assert not marking_run.fell and marking_run.steps_done == len(marking.steps)
    end = marking_run.log["pelvis"][-1, :2]
    assert np.hypot(*end) < 0.15


def test_damping_lowers_the_single_support_oscillation():
    """The turning plan's roll rate in single support (the gyro, RMS) and its largest tilt,
    with the damping controller and without. Measured on turning since the load
    feed-forward became a default: with the stance ankle no longer bent by the planned load,
    marking time in place barely rocks (roll rate 0.060 with damping against 0.066 rad/s
    without, 9 % less, and the largest tilt no lower); the turning plan, whose steps turn and
    sway the body, rocks more and the damping takes a quarter of it out (0.057 against
    0.077 rad/s; forward walk 0.053 against 0.064)."""
    turning = load_plan(PLANS / "turning.yaml")
    on = simulate(turning)
    off = simulate(turning, disable=["damping"])

    def roll_rate(res):
        ss = res.log["support"][:, 0] != 0
        return float(np.sqrt(np.mean(res.log["imu"][ss, 0] ** 2)))

    assert roll_rate(on) < 0.85 * roll_rate(off)
    assert on.summary()["max_tilt"] < off.summary()["max_tilt"]


def test_landing_orientation_lowers_the_landing_moment_on_an_uneven_landing():
    """A 10 mm bump under the outer half of the sole where step 3 lands, and one where
    step 4 lands (the other foot), one at a time: the peak ankle moment over the landing,
    summed over the two, with landing orientation and without. Since the load feed-forward
    became a default the effect depends on the landing (peaks with / without, N m): 6 mm,
    steps 2, 3, 4: 23 / 34, 31 / 31, 32 / 32; 10 mm: step 2 falls without it, steps 3 and
    4: 28 / 32 and 25 / 40. The 6 mm bump at step 3 alone (this test before) no longer
    shows it."""
    # walking on (marking time would land where it started: the robot would stand on it)
    plan = Plan(steps=(Step(stride=0.1),) * 6 + (Step(),))
    peaks = {"on": 0.0, "off": 0.0}
    for k in (3, 4):
        rec = generate(plan, config=gait_config(plan, MODEL)).steps[k]
        side = 1.0 if rec.swing == "left" else -1.0
        bump = Bump(x=rec.landing[0] + 0.036, y=rec.landing[1] + side * 0.06, length=0.3,
                    width=0.06, height=0.01)
        for key, disable in (("on", []), ("off", ["landing_orientation"])):
            res = simulate(plan, bumps=(bump,), disable=disable)
            assert not res.fell
            i = np.searchsorted(res.log["sched"][:, 0], rec.t2 - 0.2)
            w = res.log[f"ft_{rec.swing}"][i:i + 50]
            peaks[key] += np.hypot(w[:, 3], w[:, 4]).max()
    assert peaks["on"] < 0.9 * peaks["off"]


@pytest.fixture(scope="module")
def pit_run(forward):
    """The forward walk over the pit, with the paper's controllers and torso attitude
    (beyond them, the feet land elsewhere and the hold comes a step earlier)."""
    return simulate(forward, bumps=(parse_bump_spec(PIT),), disable=["step_placement", "dcm"])


def test_landing_timing_holds_over_a_pit_and_walks_on(forward, pit_run, pit_fall):
    res = pit_run
    kinds = [e.kind for e in res.events]
    assert "landing_hold_start" in kinds and "landing_hold_end" in kinds
    # with the load feed-forward (a default) every flat landing is a short hold, ~30 ms
    # (the swing foot ~2 mm high at its planned landing: benchmarks/README.md); the pit's
    # landing, step 19, is the long one, and none before it is
    ends = [e for e in res.events if e.kind == "landing_hold_end"]
    waited = {e.step: w for e, w in zip(ends, res.hold_times)}
    assert max(waited, key=waited.get) == 19 and waited[19] >= 0.1
    assert all(w <= 0.05 for k, w in waited.items() if k < 19)
    assert not res.fell and res.steps_done == len(forward.steps)
    # the schedule stood still while holding
    held = np.flatnonzero(res.log["ctrl"][:, 8] == 1)
    for run_ in np.split(held, np.flatnonzero(np.diff(held) > 1) + 1):
        assert np.ptp(res.log["sched"][run_, 0]) < 1e-9
    # the paper's controllers alone (the DCM feedback and step placement walk over this pit
    # even without the hold) fall without it: the run `simulate` writes for the next test
    events = read(pit_fall[1], ["/sim/events"])["/sim/events"]
    assert "fall" in [m["kind"] for m in events]


def test_zmp_controller_centres_the_zmp_at_the_stop(marking):
    """After the first three steps of marking time, standing: the error at the stop is the
    stance's own (off 25.3 mm, on 3.1 mm after 2, 3, 6, 12 and all 24 steps of the plan
    alike), so three steps show what the whole walk does, in a quarter of its time."""
    import dataclasses

    def error(res):
        la, ra = res.log["ankle_left"][-1], res.log["ankle_right"][-1]
        centre = 0.5 * (la[:2] + ra[:2]) + [MODEL.sole_center["left"], 0.0]
        return float(np.linalg.norm(res.log["zmp"][-20:, :2].mean(0) - centre))

    walk = dataclasses.replace(marking, steps=marking.steps[:3])
    on = simulate(walk, settle=2.0)
    off = simulate(walk, settle=2.0, disable=["zmp"])
    assert error(on) < 0.5 * error(off)
    assert error(on) < 0.01


def test_a_simulation_is_a_deterministic_function_of_its_inputs():
    plan = Plan(steps=(Step(stride=0.05),) * 3)
    a = simulate(plan, seed=3)
    b = simulate(plan, seed=3)
    assert np.array_equal(a.log["qpos"], b.log["qpos"])
    assert a.terrain == b.terrain and len(a.terrain) > 0
    assert random_course(3, 2.0) != random_course(4, 2.0)


def test_pits_and_bumps_are_where_the_spec_says():
    scene = build_scene(builtin_scene(), (Bump(x=1.0, height=-0.03), Bump(x=2.0, height=0.02,
                                                                         y=0.5, width=0.2)))
    data = mujoco.MjData(scene)
    mujoco.mj_forward(scene, data)
    geomid = np.zeros(1, dtype=np.int32)

    def ground(x, y):
        dist = mujoco.mj_ray(scene, data, np.array([x, y, 1.0]), np.array([0, 0, -1.0]),
                             None, 1, -1, geomid)
        return 1.0 - dist

    assert ground(1.0, 0.0) == pytest.approx(-0.03, abs=1e-9)      # in the pit
    assert ground(1.2, 0.0) == pytest.approx(0.0, abs=1e-9)        # beside it
    assert ground(1.0, 0.35) == pytest.approx(0.0, abs=1e-9)       # past its width
    assert ground(2.0, 0.5) == pytest.approx(0.02, abs=1e-9)       # on the bump
    assert ground(5.0, -3.0) == pytest.approx(0.0, abs=1e-9)


def test_bad_options_are_refused():
    with pytest.raises(SimulationError, match="unknown controller"):
        SimOptions(disable=frozenset({"damper"}))
    with pytest.raises(SimulationError, match="whole number"):
        SimOptions(control_period=0.0105)


# ---------------------------------------------------------------------- the command line

def read(path, topics=None):
    """topic -> messages as dicts, read with the mcap reader (JSON, and protobuf through the
    file's own descriptors); only ``topics`` when given."""
    from readers import read_raw

    return {topic: [m for _, _, m in msgs] for topic, msgs in read_raw(path, topics).items()}


def test_simulate_writes_every_interface_topic(run, tmp_path):
    out = tmp_path / "s.mcap"
    plan = tmp_path / "p.yaml"
    plan.write_text("steps:\n  - {stride: 0.05, repeat: 3}\n  - {}\n")
    res = run("simulate", plan, "-o", out, "--seed", "1")
    assert res.exit_code == 0, res.output
    assert "landing holds" in res.stdout and "fell" in res.stdout
    from readers import message_counts

    counts = message_counts(out)      # the messages of every topic (their decoding: test_logs)
    for topic in ("/sim/pelvis", "/sim/ankle/left", "/sim/ankle/right", "/sim/joints",
                  "/sim/command", "/sim/ft/left", "/sim/ft/right", "/sim/zmp", "/sim/events",
                  "/tf", "/plan/pelvis", "/plan/steps", "/robot_description", "/terrain"):
        assert counts.get(topic, 0) > 0, topic
    n = counts["/sim/pelvis"]
    assert counts["/sim/joints"] == n and counts["/tf"] == n
    joints = read(out, ["/sim/joints"])["/sim/joints"][0]["joints"]
    assert {j["name"] for j in joints} >= {"RHY", "LAR", "LAR_comp"}
    assert all(j["velocity"] is not None and j["effort"] is not None for j in joints)
    res = run("export", "csv", out, "-o", tmp_path / "c")
    assert res.exit_code == 0
    with open(tmp_path / "c" / "sim.ft.left.csv") as fh:
        assert fh.readline().strip() == ("time,force.x,force.y,force.z,torque.x,torque.y,"
                                         "torque.z")
    with open(tmp_path / "c" / "sim.joints.csv") as fh:
        header = fh.readline().strip().split(",")
    assert "position.RKN" in header and "velocity.RKN" in header and "effort.RKN" in header
    with open(tmp_path / "c" / "sim.pelvis.csv") as fh:
        assert fh.readline().strip() == "time,x,y,z,roll,pitch,yaw"
    assert run("check", "continuity", out).exit_code == 0


@pytest.fixture(scope="module")
def pit_fall(tmp_path_factory):
    """`hubowalk simulate` of the forward walk over the pit with the landing timing off (and
    the controllers beyond the paper's, which walk over it without the hold): it falls. The
    command's result and its file."""
    from click.testing import CliRunner

    from hubowalk.cli import main

    out = tmp_path_factory.mktemp("fall") / "fall.mcap"
    res = CliRunner().invoke(main, [
        "simulate", str(PLANS / "forward_walk.yaml"), "-o", str(out), "--bump", PIT,
        "--disable", "landing_timing", "--disable", "step_placement", "--disable", "dcm"],
        catch_exceptions=False)
    return res, out


def test_a_fall_exits_1_with_the_run_up_to_it(pit_fall):
    res, out = pit_fall
    assert res.exit_code == 1 and "fell" in res.stderr
    events = read(out, ["/sim/events"])["/sim/events"]
    assert [m["kind"] for m in events][-2:] == ["fall", "end"]
    # the fall says what happened first: the foot found no ground at the pit (no hold: the
    # landing timing is off, so it is the direction the robot went)
    fall = next(m for m in events if m["kind"] == "fall")
    assert fall["detail"].split(":")[0] in ("pitched back", "pitched forward", "rolled left",
                                            "rolled right")


@pytest.mark.parametrize("args, needle", [
    (["--bump", "x=1"], "height"), (["--bump", "x=1,height=0.02,colour=3"], "colour"),
    (["--bump", "x=one,height=0.1"], "not a number"), (["--disable", "damper"], "damper"),
    (["--seed", "-4"], "seed"), (["--model", "nothing.xml"], "nothing.xml")])
def test_bad_simulate_options_exit_2(run, tmp_path, args, needle):
    out = tmp_path / "o.mcap"
    res = run("simulate", PLANS / "marking_time.yaml", "-o", out, *args)
    assert res.exit_code == 2 and needle in res.stderr and "Traceback" not in res.stderr
    assert not out.exists()


def test_fast_walk_reaches_khr3s_top_speed_of_table_1():
    plan = load_plan(PLANS / "fast_walk.yaml")
    res = simulate(plan)
    assert not res.fell
    rec = res.records
    first, last = rec[3], rec[18]          # the 300 mm strides
    sched = res.log["sched"][:, 0]
    k1, k2 = np.searchsorted(sched, [first.t1, last.t2])
    pel = res.log["pelvis"]
    speed = (pel[k2, 0] - pel[k1, 0]) / (res.t[k2] - res.t[k1])
    assert speed * 3.6 >= 1.25


def test_torso_attitude_keeps_the_robot_up_on_the_same_seeded_courses():
    """The turning plan on the same seeded 10 mm courses with and without it, the other
    default controllers on. Of the first sixteen seeds (with the load feed-forward on by
    default), without it 13 fell and with it 2 (12 and 14, which fall without it too);
    these three courses are where the outcome is not a coin-flip: the robot falls without
    it at 9, 10 and 11 mm (the course scaled by +-10 %) and stays up with it at all three
    (largest tilt 3-8 deg. Course 3, chosen before the feed-forward was a default, and
    course 8, chosen before support's heel-pivot gain was, no longer fall without it at
    10 mm: they are not used; course 1 took 8's place)."""
    plan = load_plan(PLANS / "turning.yaml")
    tilt = {}
    for seed in (1, 5, 10):
        opt = dict(seed=seed, roughness=0.01, settle=0.5)
        on = Simulator(plan, MODEL, SimOptions(**opt)).run(log="none")
        off = Simulator(plan, MODEL, SimOptions(**opt, disable=frozenset({"torso_attitude"}))
                        ).run(log="none")
        assert not on.fell, seed
        assert off.fell, seed
        tilt[seed] = on.summary()["max_tilt"], off.summary()["max_tilt"]
    # upright with it (under 11.5 deg), down without it (past 34 deg)
    assert all(a < 0.2 and b > 0.6 for a, b in tilt.values()), tilt


def test_the_seeded_course_lies_along_the_plans_own_footholds():
    from hubowalk.simscene import footholds

    plan = load_plan(PLANS / "side_step.yaml")
    sim = Simulator(plan, MODEL, SimOptions(seed=4, roughness=0.01))
    assert sim.terrain == random_course(4, footholds(plan, gait_config(plan, MODEL)), 0.01)
    # some box reaches the side step's far footholds (0.24 m and more to the left)
    assert any(b.y + b.width / 2 > 0.24 for b in sim.terrain)


def test_the_robot_is_set_down_on_its_course():
    plan = Plan(steps=(Step(),) * 4)
    # a 10 mm bump under the whole left sole where the robot starts
    bump = Bump(x=0.036, y=0.0885, length=0.3, width=0.2, height=0.01)
    res = simulate(plan, bumps=(bump,), settle=0.3)
    assert not res.fell
    assert res.log["ankle_left"][0, 2] == pytest.approx(MODEL.ankle_height + 0.01, abs=1e-3)
    assert res.log["ankle_right"][0, 2] == pytest.approx(MODEL.ankle_height, abs=1e-3)
    # it stood, rather than being thrown off a foot sunk into the bump
    assert np.max(np.abs(res.log["ft_left"][:20, 2])) < 1.5 * 9.81 * MODEL.mass


def test_a_landing_in_the_pit_is_soft_and_never_airborne(forward):
    res = simulate(forward, bumps=(parse_bump_spec(PIT),))       # every controller
    assert not res.fell
    fz_l, fz_r = res.log["ft_left"][:, 2], res.log["ft_right"][:, 2]
    assert not np.any((fz_l < 20.0) & (fz_r < 20.0))
    # the swing ankle's reference does not jump where the hold ends
    end = next(e for e in res.events if e.kind == "landing_hold_end")
    k = int(np.searchsorted(res.t, end.t - 1e-9))
    zref = res.log["ref"][k - 3:k + 4, 6]          # left ankle z (the pit is on the left)
    assert np.max(np.abs(np.diff(zref))) < 0.003
    # the peak at the landing: 6.3x the weight when the reference jumped to the pit's bottom
    assert max(fz_l.max(), fz_r.max()) < 3.5 * 9.81 * MODEL.mass


def test_an_early_touch_down_levels_the_reference_off_without_a_kink():
    # the early touch-down's reference is max(plan, ground) made smooth: its slope, taken
    # numerically across the crossing, changes by little per step and runs from 0 to 1
    from hubowalk.landing import EARLY_SMOOTH, _soft_max

    a = np.linspace(-5 * EARLY_SMOOTH, 5 * EARLY_SMOOTH, 2001)
    y = np.array([_soft_max(x, 0.0, EARLY_SMOOTH) for x in a])
    slope = np.diff(y) / np.diff(a)
    assert np.max(np.abs(np.diff(slope))) < 0.01
    assert slope[0] < 0.01 and slope[-1] > 0.99
    assert np.all(y >= np.maximum(a, 0.0))


@pytest.mark.parametrize("plan,seed", [("side_step.yaml", 4), ("marking_time.yaml", 1)])
def test_what_simulate_writes_on_a_seeded_course_passes_check_continuity(run, tmp_path, plan,
                                                                        seed):
    """Landings on bumps and across pit edges (these courses had a sole settle 8 mm lower at
    its landing, and an early touch-down's reference not yet on the bump's top): the reference
    goes to the ground it found over the soft landing, so the tool agrees with itself."""
    out = tmp_path / "s.mcap"
    res = run("simulate", PLANS / plan, "-o", out, "--seed", str(seed), "--roughness", "0.012")
    assert res.exit_code in (0, 1), res.output       # a fall is a verdict, the file is whole
    res = run("check", "continuity", out)
    assert res.exit_code == 0, res.output


def test_simulate_walks_a_balanced_side_step_on_the_references_plan_gives():
    """The balanced pelvis chooses a swing that changes the stance width together with the
    step after it (the two-step horizon): the simulator feeds its generator that step ahead,
    as `plan`'s batch generation has it, so that the online references are the plan's to the
    bit (fed one step at a time, the first side step was refused mid-run)."""
    plan = load_plan(PLANS / "side_step.yaml")
    plan = Plan(**{**plan.__dict__, "pelvis": "balanced"})
    sim = Simulator(plan, MODEL, SimOptions())
    # past the first swing (1.35-2.16 s) and its landing
    res = sim.run(should_stop=lambda: sim.data.time > 2.6)
    assert res.interrupted and not res.fell
    batch = WalkGenerator(sim.config)
    batch.extend(plan.steps)
    batch.finish()
    sched, ref = res.log["sched"], res.log["ref"]            # (n,), (n, 12)
    first_hold = min([e.t for e in res.events if e.kind == "landing_hold_start"] + [9.9])
    rows = np.flatnonzero(res.log["t"] < first_hold)          # schedule time = sim time
    assert res.log["t"][rows[-1]] > res.records[0].t2 - 0.015     # the whole first swing
    want = np.array([batch.sample(float(t)).copy() for t in sched[rows].ravel()])
    assert np.array_equal(ref[rows], want)
