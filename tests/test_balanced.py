"""The balanced pelvis mode against physics computed here.

The whole-body ZMP comes from Pinocchio's recursive Newton-Euler (RNEA: the wrench the floor
must give the free-floating robot to move as planned), not from the library's centroidal
path; the support polygon from scipy's convex hull of the soles; the pelvis accelerations at
piece boundaries from finite differences of each piece's positions. Every piece is sampled
on its own closed form up to both its ends, so nothing depends on an output rate.
"""

import dataclasses
import math
import re

import numpy as np
import pinocchio as pin
import pytest

from hubowalk.errors import PlanError
from hubowalk.gait import LEFT, PELVIS, RIGHT, GaitConfig, InfeasibleStepError, PieceTable, \
    WalkGenerator, build, generate
from hubowalk.joints import UnreachableError, gait_config, solve_joints
from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step, load_plan, parse_plan
from hubowalk.zmp import PinocchioModel, planned_margins, plan_zmp, support_margins

from conftest import PLANS

MODEL = RobotModel.load()
PM = PinocchioModel(MODEL)
H = 1e-4

#: shipped plans the balanced mode keeps inside the support polygon; side_step.yaml it
#: refuses (test_side_steps_are_refused_naming_the_step)
BALANCED_PLANS = ["forward_walk.yaml", "backward_walk.yaml", "marking_time.yaml",
                  "long_dsp.yaml", "turning.yaml", "fig6_noncrossing.yaml", "fast_walk.yaml",
                  "fig5_crossing.yaml"]


def balanced(plan: Plan) -> Plan:
    return dataclasses.replace(plan, pelvis="balanced")


def walk(plan: Plan) -> tuple[PieceTable, WalkGenerator]:
    gen = build(plan.steps, gait_config(plan, MODEL))
    return PieceTable.from_pieces(gen.pieces), gen


def grid(table: PieceTable, spacing: float) -> tuple[np.ndarray, np.ndarray]:
    """Times and pieces: every piece from its start to its end, at most ``spacing`` apart."""
    ts, ks = [], []
    for k, (a, b) in enumerate(zip(table.t_start, table.t_end)):
        n = max(2, int(math.ceil((b - a) / spacing)) + 1)
        ts.append(np.linspace(a, b, n))
        ks.append(np.full(n, k))
    return np.concatenate(ts), np.concatenate(ks)


def rnea_zmp(table: PieceTable, t: np.ndarray, k: np.ndarray) -> np.ndarray:
    """ZMP (N, 2) from the floor's wrench on the root, by RNEA, at times t on pieces k."""
    qs = []
    for dt in (-H, 0.0, H):
        pos, _ = table.evaluate_on(k, t + dt)
        qs.append(PM.q(solve_joints(MODEL, t + dt, pos).qpos()))
    model, data = PM.model, PM.data
    out = np.empty((len(t), 2))
    for i in range(len(t)):
        dm = pin.difference(model, qs[0][i], qs[1][i])
        dp = pin.difference(model, qs[1][i], qs[2][i])
        tau = pin.rnea(model, data, qs[1][i], (dm + dp) / (2 * H), (dp - dm) / H ** 2)
        M = pin.XYZQUATToSE3(qs[1][i][:7])             # the free flyer's frame in the world
        f = M.rotation @ tau[:3]
        n = M.rotation @ tau[3:6] + np.cross(M.translation, f)   # about the world origin
        out[i] = -n[1] / f[2], n[0] / f[2]
    return out


def margins(table: PieceTable, gen: WalkGenerator, t: np.ndarray, k: np.ndarray,
            zmp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Margin (N,) of the ZMP inside the hull of the soles on the ground (positive inside),
    and whether each sample is in single support (N,)."""
    from scipy.spatial import ConvexHull      # here: its import costs 0.8 s per xdist worker
    out = np.empty(len(t))
    single = np.zeros(len(t), bool)
    for piece in np.unique(k):
        sel = k == piece
        feet = ["left", "right"]
        if table.kind[piece] == "swing":
            swing = gen.records[table.step[piece]].swing
            feet = ["left" if swing == "right" else "right"]
            single[sel] = True
        pos, _ = table.evaluate_on(np.array([piece]), np.array([table.t_start[piece]]))
        corners = []
        for side in feet:
            base = LEFT if side == "left" else RIGHT
            c, s = math.cos(pos[0, base + 3]), math.sin(pos[0, base + 3])
            for x, y in MODEL.sole_polygon(side):
                corners.append((pos[0, base] + c * x - s * y, pos[0, base + 1] + s * x + c * y))
        hull = ConvexHull(np.array(corners))
        # equations: n . p + d <= 0 inside, n unit: the margin is the nearest edge's distance
        out[sel] = -(zmp[sel] @ hull.equations[:, :2].T + hull.equations[:, 2]).max(axis=1)
    return out, single


def test_the_rnea_oracle_agrees_with_the_planned_zmp():
    plan = balanced(load_plan(PLANS / "turning.yaml"))
    traj = generate(plan, rate=10, config=gait_config(plan, MODEL))
    k = np.clip(np.searchsorted(traj.pieces.t_start, traj.t, side="right") - 1, 0, None)
    ref = rnea_zmp(traj.pieces, traj.t, k)
    np.testing.assert_allclose(plan_zmp(MODEL, traj), ref, atol=2e-4)


@pytest.mark.parametrize("name", BALANCED_PLANS)
def test_shipped_plans_keep_the_zmp_inside_the_support_polygon(name):
    plan = balanced(load_plan(PLANS / name))
    table, gen = walk(plan)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    assert margin.min() > 0.0, f"{name}: {margin.min() * 1000:.1f} mm at t = {t[margin.argmin()]:.3f}"


def test_the_paper_mode_of_the_forward_walk_leaves_the_sole():
    """The oracle can fail: the same check on the paper mode finds the ZMP off the sole."""
    plan = load_plan(PLANS / "forward_walk.yaml")
    table, gen = walk(plan)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    assert margin.min() < -0.03


def steady_walk(stride: float = 0.15, period: float = 0.8, n: int = 20) -> Plan:
    return Plan(steps=(Step(stride=stride, period=period),) * n + (Step(period=period),),
                pelvis="balanced")


def test_steady_150_mm_walk_has_a_5th_percentile_margin_of_30_mm_in_single_support():
    plan = steady_walk()
    table, gen = walk(plan)
    t, k = grid(table, 2e-3)
    margin, single = margins(table, gen, t, k, rnea_zmp(table, t, k))
    steady = np.zeros(len(t), bool)
    for r in gen.records[2:-2]:                   # the steps after the first and before the last
        steady |= (t >= r.t1) & (t <= r.t2)
    sel = single & steady
    # time-weighted: the grid is uniform within each piece
    w = np.array([(table.t_end[j] - table.t_start[j]) for j in k[sel]]) / np.bincount(k)[k[sel]]
    order = np.argsort(margin[sel])
    p05 = margin[sel][order][np.searchsorted(np.cumsum(w[order]), 0.05 * w.sum())]
    assert p05 >= 0.030, f"p05 {p05 * 1000:.1f} mm"
    assert margin[sel].min() > 0.02


def accelerations_at_boundaries(table: PieceTable, h: float = 1e-4
                                ) -> tuple[np.ndarray, np.ndarray]:
    """Left and right pelvis (x, y) accelerations (P-1, 2) at every interior boundary, by
    second differences of each side's own piece."""
    tb = table.t_start[1:]
    kl, kr = np.arange(len(tb)), np.arange(1, len(tb) + 1)
    def second(k, t0, t1, t2):
        p = [table.evaluate_on(k, t)[0][:, PELVIS:PELVIS + 2] for t in (t0, t1, t2)]
        return (p[0] - 2 * p[1] + p[2]) / h ** 2
    return second(kl, tb - 2 * h, tb - h, tb), second(kr, tb, tb + h, tb + 2 * h)


@pytest.mark.parametrize("name", BALANCED_PLANS)
def test_pelvis_acceleration_is_continuous_where_there_is_double_support(name):
    plan = balanced(load_plan(PLANS / name))
    table, gen = walk(plan)
    left, right = accelerations_at_boundaries(table)
    jump = np.abs(right - left).max(axis=1)
    # with no double support the ZMP must jump from one sole to the other at lift-off: the
    # one place the acceleration may jump
    liftoff = {r.t1 for r in gen.records if r.index == 0 and r.step.dsp_time == 0.0} | \
        {r.t2 for r in gen.records if r.step.dsp_time == 0.0}
    allowed = np.array([any(abs(tb - x) < 1e-9 for x in liftoff) for tb in table.t_start[1:]])
    assert jump[~allowed].max() < 0.1, f"{jump[~allowed].max():.3f} m/s^2"
    if "fig" not in name:
        assert not allowed.any()


def test_paper_mode_jumps_at_mid_swing():
    """The same finite differences find the paper mode's jump where the pelvis stops."""
    plan = load_plan(PLANS / "forward_walk.yaml")
    table, _ = walk(plan)
    left, right = accelerations_at_boundaries(table)
    assert np.abs(right - left).max() > 1.0


def test_a_plan_is_paper_unless_it_says_balanced():
    text = "steps:\n  - {stride: 0.1}\n  - {stride: 0.1}\n"
    plan = parse_plan(text)
    assert plan.pelvis == "paper" and GaitConfig.from_plan(plan).pelvis == "paper"
    default = generate(plan, rate=100)
    explicit = generate(parse_plan("pelvis: paper\n" + text), rate=100)
    np.testing.assert_array_equal(default.pos, explicit.pos)
    other = generate(parse_plan("pelvis: balanced\n" + text), rate=100)
    assert np.abs(other.pos - default.pos).max() > 1e-3


def test_the_pelvis_key_in_defaults_and_steps():
    plan = parse_plan("defaults: {pelvis: balanced}\n"
                      "steps:\n  - {stride: 0.1}\n  - {stride: 0.1, pelvis: paper}\n")
    assert [s.pelvis for s in plan.steps] == ["balanced", "paper"]
    with pytest.raises(PlanError) as exc:
        parse_plan("steps:\n  - {stride: 0.1, pelvis: wobbly}\n")
    assert exc.value.line == 2 and "balanced" in str(exc.value)
    with pytest.raises(PlanError):
        parse_plan("pelvis: 3\nsteps:\n  - {stride: 0.1}\n")


def test_online_pushes_give_the_batch_walk():
    plan = dataclasses.replace(load_plan(PLANS / "turning.yaml"), pelvis="balanced")
    traj = generate(plan, rate=200)
    gen = WalkGenerator(GaitConfig.from_plan(plan))
    pending = list(plan.steps)
    gen.push(pending.pop(0))
    for k, t in enumerate(traj.t):
        if pending and gen.queued == 0:      # each step handed over while walking
            gen.push(pending.pop(0))
        p, v = gen.sample_with_velocity(float(t))
        np.testing.assert_allclose(p, traj.pos[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(v, traj.vel[k], rtol=0, atol=1e-12)


def test_mixed_modes_stay_c1_and_the_paper_steps_keep_their_sway_peak():
    steps = tuple(Step(stride=0.1, pelvis="balanced" if i % 4 < 2 else "paper", sway=0.05)
                  for i in range(8)) + (Step(),)
    plan = Plan(steps=steps)
    # the first balanced step after two paper ones starts from the paper's slow sway and
    # cannot keep its ZMP on the sole (14 mm off, the oracle says): refused by default
    with pytest.raises(InfeasibleStepError, match=r"^step 4 "):
        generate(plan, rate=500)
    traj = generate(plan, rate=500, config=without_refusal(plan))
    pl, vl, pr_, vr = traj.pieces.evaluate_at_boundaries()
    assert np.abs(pl - pr_).max() < 1e-9 and np.abs(vl - vr).max() < 1e-9


def test_planned_margins_do_not_depend_on_the_rate():
    plan = balanced(load_plan(PLANS / "forward_walk.yaml"))
    a = planned_margins(plan.with_rate(10), MODEL, resolution=2e-3, pm=PM)
    b = planned_margins(plan.with_rate(1000), MODEL, resolution=2e-3, pm=PM)
    assert a == b
    assert a.worst > 0.0 and a.single_p05 > 0.03
    # at least as severe as what sampling at 1 kHz finds
    traj = generate(plan.with_rate(1000), config=gait_config(plan, MODEL))
    sampled, _ = support_margins(MODEL, traj, plan_zmp(MODEL, traj))
    assert a.worst <= sampled.min() + 1e-4


def test_planned_margins_find_at_least_what_any_sampling_finds():
    """The paper mode's worst lies right at lift-off; whatever the rate, sampling the plan
    finds no worse margin than the grid of pieces."""
    plan = load_plan(PLANS / "forward_walk.yaml")
    fine = planned_margins(plan, MODEL, resolution=2e-3, pm=PM)
    for rate in (37, 100, 1000):
        traj = generate(plan, rate=rate, config=gait_config(plan, MODEL))
        sampled, _ = support_margins(MODEL, traj, plan_zmp(MODEL, traj))
        assert fine.worst <= sampled.min() + 1e-9
    assert fine.worst < -0.03 and fine.outside > 0.01


def without_refusal(plan: Plan) -> GaitConfig:
    cfg = gait_config(plan, MODEL)
    return dataclasses.replace(cfg, balance=dataclasses.replace(cfg.balance,
                                                                refuse_beyond=math.inf))


def test_side_steps_are_refused_naming_the_step():
    """80 mm side steps: with the swing ankle's roll within KHR-3's 11 degrees the pelvis
    cannot come over the support foot at lift-off, so the ZMP cannot stay on the sole;
    refused, the step named, rather than planned off the sole (the paper mode plans it)."""
    plan = balanced(load_plan(PLANS / "side_step.yaml"))
    with pytest.raises(InfeasibleStepError, match=r"^step 0 \(left swing, t = 1\.350 s\)"):
        walk(plan)
    # rightly: planned anyway (the legs within their limits), its ZMP leaves the sole
    gen = build(plan.steps, without_refusal(plan))
    table = PieceTable.from_pieces(gen.pieces)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))   # joints within limits
    assert margin.min() < -0.02


def test_hubowalk_plan_refuses_a_balanced_plan_it_cannot_keep_on_the_sole(run, tmp_path):
    """Exit 2, one line naming the file and the step, no traceback, no file written."""
    text = (PLANS / "side_step.yaml").read_text().replace("first_swing: left",
                                                            "first_swing: left\npelvis: balanced")
    plan = tmp_path / "side.yaml"
    plan.write_text(text)
    res = run("plan", plan, "-o", tmp_path / "side.mcap")
    assert res.exit_code == 2
    assert "step 0 (left swing, t = 1.350 s)" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "side.mcap").exists()


def random_plan(seed: int, per_step: bool) -> Plan:
    """The issue's family of random plans: periods 0.6-1.2 s, DSP 0-30 %, strides -0.1 to
    0.3 m, 30 % with side steps (to 50 mm; 60 mm when every step is drawn), 30 % with turns
    (to 10 deg; 15): four steps of one draw and a closing step, or six drawn anew."""
    rng = np.random.default_rng(seed)

    def draw(side_max: float, turn_max: float) -> Step:
        return Step(period=rng.uniform(0.6, 1.2), dsp_ratio=rng.uniform(0.0, 0.3),
                    stride=rng.uniform(-0.1, 0.3),
                    side=rng.uniform(0, side_max) if rng.random() < 0.3 else 0.0,
                    turn=math.radians(rng.uniform(-turn_max, turn_max))
                    if rng.random() < 0.3 else 0.0)
    if per_step:
        return Plan(steps=tuple(draw(0.06, 15.0) for _ in range(6)) + (Step(),),
                    pelvis="balanced")
    st = draw(0.05, 10.0)
    return Plan(steps=(st,) * 4 + (Step(period=st.period, dsp_ratio=st.dsp_ratio),),
                pelvis="balanced")


#: random plans of the family the balanced mode neither keeps inside nor refuses rightly
#: (README, "Pelvis modes"), as strict xfails naming why; none of these twelve today
RANDOM_NOT_YET: dict[tuple[int, bool], str] = {}


@pytest.mark.parametrize("seed,per_step", [
    pytest.param(s, p, marks=pytest.mark.xfail(strict=True, reason=RANDOM_NOT_YET[s, p]))
    if (s, p) in RANDOM_NOT_YET else (s, p)
    for s, p in [(s, False) for s in range(6)] + [(s, True) for s in range(6)]])
def test_random_plans_are_inside_or_refused_rightly(seed, per_step):
    """Each plan of the family either keeps the ZMP inside the support polygon with every
    joint within its limits (the RNEA oracle, the IK strict) and its pelvis acceleration
    continuous (finite differences), or is refused naming the step; and a refusal must be right: planned anyway, its ZMP leaves the sole (or a leg
    goes past a limit)."""
    plan = random_plan(seed, per_step)
    try:
        table, gen = walk(plan)
    except InfeasibleStepError as exc:
        assert re.match(r"step \d+ \((left|right) swing, t = ", str(exc))
        gen = build(plan.steps, without_refusal(plan))
        table = PieceTable.from_pieces(gen.pieces)
        t, k = grid(table, 6e-3)
        try:
            margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
        except UnreachableError:
            return
        assert margin.min() < 0.0, f"refused, yet {margin.min() * 1000:.1f} mm inside"
        return
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))   # IK strict: in limits
    assert margin.min() > 0.0, f"{margin.min() * 1000:.1f} mm at t = {t[margin.argmin()]:.3f}"
    # and C2 but where there is no double support (a 10 us step: some double supports of
    # the family last 1 ms)
    left, right = accelerations_at_boundaries(table, h=1e-5)
    jump = np.abs(right - left).max(axis=1)
    liftoff = {r.t1 for r in gen.records if r.index == 0 and r.step.dsp_time == 0.0} | \
        {r.t2 for r in gen.records if r.step.dsp_time == 0.0}
    allowed = np.array([any(abs(tb - x) < 1e-9 for x in liftoff) for tb in table.t_start[1:]])
    assert jump[~allowed].max() < 0.1, f"{jump[~allowed].max():.3f} m/s^2"
