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
from conftest import PLANS

from hubowalk import balance as bl
from hubowalk.errors import PlanError
from hubowalk.gait import (
    LEFT,
    PELVIS,
    RIGHT,
    GaitConfig,
    InfeasibleStepError,
    PieceTable,
    WalkGenerator,
    build,
    generate,
)
from hubowalk.joints import UnreachableError, gait_config, solve_joints
from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step, load_plan, parse_plan
from hubowalk.random_plans import random_plan, random_side_walk
from hubowalk.zmp import (
    PinocchioModel,
    plan_zmp,
    planned_margins,
    support_margins,
    zmp_on_pieces,
)

MODEL = RobotModel.load()
PM = PinocchioModel(MODEL)
H = 1e-4

#: shipped plans the balanced mode keeps inside the support polygon: every one of them,
#: side_step.yaml in test_side_steps_are_walked_on_the_sole_with_the_two_step_horizon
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
    """ZMP (N, 2) from the floor's wrench on the root, by RNEA, at times t on pieces k
    (central differences of the joints, a step of ``H`` or a quarter of the piece, so that
    a double support of 0.1 ms is not read off its closed form's extrapolation)."""
    h = np.minimum(H, 0.25 * (table.t_end - table.t_start)[k])            # (N,)
    qs = []
    for sign in (-1.0, 0.0, 1.0):
        pos, _ = table.evaluate_on(k, t + sign * h)
        qs.append(PM.q(solve_joints(MODEL, t + sign * h, pos).qpos()))
    model, data = PM.model, PM.data
    out = np.empty((len(t), 2))
    for i in range(len(t)):
        dm = pin.difference(model, qs[0][i], qs[1][i])
        dp = pin.difference(model, qs[1][i], qs[2][i])
        tau = pin.rnea(model, data, qs[1][i], (dm + dp) / (2 * h[i]), (dp - dm) / h[i] ** 2)
        M = pin.XYZQUATToSE3(qs[1][i][:7])             # the free flyer's frame in the world
        f = M.rotation @ tau[:3]
        n = M.rotation @ tau[3:6] + np.cross(M.translation, f)   # about the world origin
        out[i] = -n[1] / f[2], n[0] / f[2]
    return out


def margins(table: PieceTable, gen: WalkGenerator, t: np.ndarray, k: np.ndarray,
            zmp: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Margin (N,) of the ZMP inside the hull of the soles on the ground (positive inside),
    and whether each sample is in single support (N,)."""
    from scipy.spatial import ConvexHull  # here: its import costs 0.8 s per xdist worker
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
    assert margin.min() > 0.0, \
        f"{name}: {margin.min() * 1000:.1f} mm at t = {t[margin.argmin()]:.3f}"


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


#: placo 0.10.2's 5th percentile margin in single support on the same footsteps (issue 12,
#: its own whole-body solver): the balanced mode is to beat it
PLACO_P05 = 0.0596


def test_steady_150_mm_walk_beats_placos_5th_percentile_margin_in_single_support():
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
    assert p05 >= max(0.030, PLACO_P05), f"p05 {p05 * 1000:.1f} mm"
    assert margin[sel].min() > 0.02


def accelerations_at_boundaries(table: PieceTable, h: float = 1e-4
                                ) -> tuple[np.ndarray, np.ndarray]:
    """Left and right pelvis (x, y) accelerations (P-1, 2) at every interior boundary, by
    one-sided second differences of each side's own piece, second-order accurate
    (``f''(0) = (2 f(0) - 5 f(h) + 4 f(2h) - f(3h)) / h^2 + O(h^2)``: the first-order one
    reads a jerk of 10^4 m/s^3, a double support of 0.1 ms, as a jump of jerk * h)."""
    tb = table.t_start[1:]
    kl, kr = np.arange(len(tb)), np.arange(1, len(tb) + 1)
    def second(k, ts):
        p = [table.evaluate_on(k, t)[0][:, PELVIS:PELVIS + 2] for t in ts]
        return (2 * p[0] - 5 * p[1] + 4 * p[2] - p[3]) / h ** 2
    return (second(kl, [tb - j * h for j in range(4)]),
            second(kr, [tb + j * h for j in range(4)]))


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


def test_switching_paper_to_balanced_mid_walk_keeps_the_balanced_steps_on_the_sole():
    """Two balanced steps, two paper ones, and again: the double support before a balanced
    step is the balanced mode's (shaped for it, C2 from the paper swing's end), so the first
    balanced step after paper ones keeps its ZMP on the sole (before: it started from the
    paper's glide, on the centre line and slow, and was refused, 15 mm off by the model)."""
    steps = tuple(Step(stride=0.1, pelvis="balanced" if i % 4 < 2 else "paper", sway=0.05)
                  for i in range(8)) + (Step(),)
    plan = Plan(steps=steps)
    table, gen = walk(plan)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    for r in gen.records:
        if r.step.pelvis == "balanced":
            sel = (t >= r.t1) & (t <= r.t2)
            assert margin[sel].min() > 0.0, f"step {r.index}: {margin[sel].min() * 1000:.1f} mm"
    # C1 everywhere, C2 into every balanced step (its double support and its lift-off)
    pl, vl, pr_, vr = table.evaluate_at_boundaries()
    assert np.abs(pl - pr_).max() < 1e-9 and np.abs(vl - vr).max() < 1e-9
    left, right = accelerations_at_boundaries(table)
    jump = np.abs(right - left).max(axis=1)
    into = [r for r in gen.records if r.step.pelvis == "balanced" and r.index > 0]
    for r in into:
        prev = gen.records[r.index - 1]
        for tb in (prev.t2, r.t1):
            j = int(np.argmin(np.abs(table.t_start[1:] - tb)))
            assert abs(table.t_start[1 + j] - tb) < 1e-9 and jump[j] < 0.1, (r.index, tb)


def test_a_balanced_step_after_a_paper_glide_is_refused_not_planned_off_the_sole():
    """Online, a balanced step pushed only after the paper step before it has started finds
    the paper's glide built: from its slow state on the centre line the ZMP cannot stay on
    the sole, and the step is refused, named (the oracle: planned anyway, it leaves)."""
    cfg = gait_config(Plan(steps=(Step(),)), MODEL)
    paper, bal = Step(stride=0.1, sway=0.05, pelvis="paper"), Step(stride=0.1,
                                                                     pelvis="balanced")

    def online(config: GaitConfig) -> WalkGenerator:
        gen = WalkGenerator(config)
        gen.push(paper)
        gen.sample(0.0)                              # the start
        gen.sample(gen.end_time)                     # the paper step, nothing queued after it
        for st in (bal, bal, Step()):
            gen.push(st)
            gen.sample(gen.end_time)
        gen.finish()
        return gen
    with pytest.raises(InfeasibleStepError, match=r"^step 1 "):
        online(cfg)
    gen = online(dataclasses.replace(cfg, balance=dataclasses.replace(
        cfg.balance, refuse_beyond=math.inf)))
    table = PieceTable.from_pieces(gen.pieces)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    r = gen.records[1]
    sel = (t >= r.t1) & (t <= r.t2)
    assert margin[sel].min() < 0.0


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
    return dataclasses.replace(cfg, balance=dataclasses.replace(
        cfg.balance, refuse_beyond=math.inf, refuse_beyond_across=math.inf))


def side_steps(period: float = 0.9, side: float = 0.08) -> Plan:
    text = (PLANS / "side_step.yaml").read_text().replace("side: 0.08", f"side: {side}")
    return balanced(parse_plan(text.replace("period: 0.9", f"period: {period}")))


def test_side_steps_are_walked_on_the_sole_with_the_two_step_horizon():
    """side_step.yaml's 80 mm side steps: each swing's across axis chosen with the next
    one's (the swing out ends moving fast enough toward the wide foot for the closing step
    to come over it): inside the support polygon by the RNEA oracle, every step. The
    closing steps, once 14 mm past the sole's edge, are now well inside it."""
    plan = side_steps()
    table, gen = walk(plan)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))   # joints within limits
    assert margin.min() > 0.0, f"{margin.min() * 1000:.1f} mm at t = {t[margin.argmin()]:.3f}"
    closing = np.isin(table.step[k], [1, 3, 5])
    assert margin[closing].min() > 0.01
    left, right = accelerations_at_boundaries(table)     # and C2 (a double support each)
    assert np.abs(right - left).max() < 0.1


def test_side_steps_the_model_puts_past_the_edge_are_refused_rightly():
    """The same side steps at 1.2 s: the first swing out, modelled past the sole's edge
    (a few mm, under the 11 mm the model may err elsewhere: where the stance changes width
    nothing past the edge is kept), is refused naming it; rightly: planned anyway, its ZMP
    leaves the sole."""
    plan = side_steps(period=1.2)
    with pytest.raises(InfeasibleStepError, match=r"^step 0 \(left swing, t = 1\.800 s\).*across"):
        walk(plan)
    gen = build(plan.steps, without_refusal(plan))
    table = PieceTable.from_pieces(gen.pieces)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    assert margin.min() < 0.0


def test_a_side_step_chosen_before_the_next_is_known_names_why_it_is_refused():
    """Online, the two-step horizon needs the next step queued when a step is chosen (at
    the end of the swing before it; the start with the first step). Pushed one at a time,
    each only when the queue is empty, the start prepares the standing stance, not the wide
    one the first swing lands in, which cannot keep its ZMP on the sole: refused, and the
    refusal says what to do; kept one step ahead, the online walk is the batch walk."""
    plan = side_steps()
    gen = WalkGenerator(gait_config(plan, MODEL))
    pending = list(plan.steps)
    gen.push(pending.pop(0))
    with pytest.raises(InfeasibleStepError, match=r"^step 0 .*the start was chosen before "
                                                  r"step 1 was pushed: push each step before"):
        for t in np.arange(0.0, 10.0, 0.01):
            if pending and gen.queued == 0:
                gen.push(pending.pop(0))
            gen.sample(float(t))
    traj = generate(plan, rate=100, config=gait_config(plan, MODEL))
    gen = WalkGenerator(gait_config(plan, MODEL))
    pending = list(plan.steps)
    gen.push(pending.pop(0))
    for k, t in enumerate(traj.t):
        while pending and gen.queued < 2:    # the next step and the one after it
            gen.push(pending.pop(0))
        np.testing.assert_allclose(gen.sample(float(t)), traj.pos[k], rtol=0, atol=1e-12)


def test_narrower_side_steps_are_walked_on_the_sole():
    """The same plan with 60 mm side steps: kept, and inside the support polygon."""
    plan = side_steps(side=0.06)
    table, gen = walk(plan)
    t, k = grid(table, 6e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    assert margin.min() > 0.0, f"{margin.min() * 1000:.1f} mm at t = {t[margin.argmin()]:.3f}"


#: a plan of the random family that the balanced mode once kept 3 mm off the sole, at the
#: landing of a 289 mm stride after a -94 mm one (the swing's soft end speed won over the
#: ZMP's bound, and the model's error there let the refusal pass it)
LANDING_AFTER_REVERSAL = Plan(steps=tuple(
    Step(period=T, dsp_ratio=d, stride=s_, side=y, turn=math.radians(a))
    for T, d, s_, y, a in [(1.1565, 0.2904, -0.0941, 0.0, 0.0), (1.1743, 0.0446, 0.2891, 0.0, 0.0),
                           (0.8880, 0.0697, 0.2208, 0.0, 1.168),
                           (0.8657, 0.2793, -0.0838, 0.0, 0.0),
                           (0.6170, 0.2158, -0.0936, 0.0, 0.0),
                           (1.1575, 0.0198, 0.2365, 0.0207, 0.0),
                           (1.1796, 0.1687, 0.0035, 0.0533, -11.26),
                           (0.7730, 0.1758, 0.1216, 0.0, 0.0)]) + (Step(),), pelvis="balanced")


def test_a_landing_after_a_reversal_stays_on_the_sole():
    table, gen = walk(LANDING_AFTER_REVERSAL)
    t, k = grid(table, 3e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    assert margin.min() > 0.0, f"{margin.min() * 1000:.1f} mm at t = {t[margin.argmin()]:.3f}"


@pytest.mark.parametrize("change", [("stride: 0.4}", "stride: 0.38}"),
                                    ("stride: 0.4}", "stride: 0.415}"),
                                    ("period: 0.8", "period: 0.78"),
                                    ("period: 0.8", "period: 0.85")])
def test_the_refusal_near_fig5_agrees_with_the_oracle(change):
    """fig5_crossing's 400 mm strides with no double support sit near the refusal's
    threshold; a little change either way must be judged as the oracle judges it: kept and
    inside, or refused and, planned anyway, outside."""
    plan = balanced(parse_plan((PLANS / "fig5_crossing.yaml").read_text().replace(*change, 1)))
    try:
        table, gen = walk(plan)
        refused = False
    except InfeasibleStepError:
        gen = build(plan.steps, without_refusal(plan))
        table = PieceTable.from_pieces(gen.pieces)
        refused = True
    t, k = grid(table, 3e-3)
    margin, _ = margins(table, gen, t, k, rnea_zmp(table, t, k))
    assert (margin.min() < 0.0) == refused, f"refused {refused}, {margin.min() * 1000:.1f} mm"


def test_hubowalk_plan_refuses_a_balanced_plan_it_cannot_keep_on_the_sole(run, tmp_path):
    """Exit 2, one line naming the file and the step, no traceback, no file written."""
    text = (PLANS / "side_step.yaml").read_text().replace("first_swing: left",
                                                            "first_swing: left\npelvis: balanced")
    plan = tmp_path / "side.yaml"
    plan.write_text(text.replace("period: 0.9", "period: 1.2"))
    res = run("plan", plan, "-o", tmp_path / "side.mcap")
    assert res.exit_code == 2
    assert "step 0 (left swing, t = 1.800 s)" in res.output and "Traceback" not in res.output
    assert not (tmp_path / "side.mcap").exists()


#: random plans of the family the balanced mode neither keeps inside nor refuses rightly
#: (README, "Pelvis modes"), as strict xfails naming why; none of these thirteen today (the
#: family: :mod:`hubowalk.random_plans`, shared with benchmarks/bench_balanced.py)
RANDOM_NOT_YET: dict[tuple[int, bool], str] = {}


@pytest.mark.parametrize("seed,per_step", [
    pytest.param(s, p, marks=pytest.mark.xfail(strict=True, reason=RANDOM_NOT_YET[s, p]))
    if (s, p) in RANDOM_NOT_YET else (s, p)
    # and plan 25: double supports of 0.1 ms, the start's included
    for s, p in [(s, False) for s in range(6)] + [(s, True) for s in range(6)] + [(25, False)]])
def test_random_plans_are_inside_or_refused_rightly(seed, per_step):
    """Each plan of the family either keeps the ZMP inside the support polygon with every
    joint within its limits (the RNEA oracle, the IK strict) and its pelvis acceleration
    continuous (finite differences), or is refused naming the step; and a refusal must be
    right: planned anyway, its ZMP leaves the sole (or a leg goes past a limit)."""
    inside_or_refused_rightly(random_plan(seed, per_step))


@pytest.mark.parametrize("seed", [0, 3, 5, 9, 18, 26])
def test_random_side_walks_are_inside_or_refused_rightly(seed):
    """Side walks like side_step.yaml (:func:`hubowalk.random_plans.random_side_walk`: a
    foot out, the other in, at random periods, double supports, widths, some walking along
    or turning): the same judgement. Of these six, four kept (0: turning, +27 mm; 9: 73 mm
    out, +14 mm; 18: 61 mm out and 71 mm along, +3 mm; 26: once kept 1 mm off between two
    samples of its double support, now +23 mm) and two refused at their first swing out
    (3: 69 mm at 0.62 s, 46 mm off the sole planned anyway; 5: 55 mm at 0.74 s, 3 mm off)."""
    inside_or_refused_rightly(random_side_walk(seed))


def inside_or_refused_rightly(plan: Plan) -> None:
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
    # and C2 but where there is no double support (a 2 us step: some double supports of
    # the family last 0.1 ms)
    left, right = accelerations_at_boundaries(table, h=2e-6)
    jump = np.abs(right - left).max(axis=1)
    liftoff = {r.t1 for r in gen.records if r.index == 0 and r.step.dsp_time == 0.0} | \
        {r.t2 for r in gen.records if r.step.dsp_time == 0.0}
    allowed = np.array([any(abs(tb - x) < 1e-9 for x in liftoff) for tb in table.t_start[1:]])
    assert jump[~allowed].max() < 0.1, f"{jump[~allowed].max():.3f} m/s^2"


def test_planned_zmp_is_right_on_pieces_of_a_tenth_of_a_millisecond():
    """``hubowalk.zmp`` (what `plan` reports) agrees with the RNEA oracle on random plan 25,
    whose double supports last 0.1 ms: a fixed 0.1 ms difference step read those pieces'
    closed forms outside them and put the ZMP 316 mm off the sole there."""
    plan = random_plan(25, False)
    table, gen = walk(plan)
    short = np.flatnonzero(table.t_end - table.t_start < 4 * H)
    assert short.size, "plan 25 no longer has pieces shorter than 0.4 ms"
    t, k = grid(table, 6e-3)
    pick = np.isin(k, short) | (np.arange(len(t)) % 7 == 0)
    t, k = t[pick], k[pick]
    library = zmp_on_pieces(MODEL, table, t, k)
    np.testing.assert_allclose(library, rnea_zmp(table, t, k), rtol=0, atol=1e-9)
    assert planned_margins(plan, MODEL).worst > 0.0


def _penalised(x: np.ndarray, A: np.ndarray, b: np.ndarray, acc: np.ndarray, R: np.ndarray,
               lo: np.ndarray, hi: np.ndarray, w: np.ndarray) -> tuple[float, np.ndarray]:
    """zmp_spline's objective written out from its docstring (value and gradient): the ZMP's
    squared distance to its target at the samples, ACCEL_WEIGHT times the squared
    accelerations, and the one-sided penalties w (max(0, R x - hi + slack) + max(0, lo +
    slack - R x))^2."""
    r = R @ x
    up = np.maximum(0.0, r - hi + bl.BOUND_SLACK)
    dn = np.maximum(0.0, lo + bl.BOUND_SLACK - r)
    e, ea = A @ x - b, acc @ x
    f = e @ e + bl.ACCEL_WEIGHT * (ea @ ea) + w @ ((up + dn) ** 2)
    grad = 2.0 * (A.T @ e + bl.ACCEL_WEIGHT * (acc.T @ ea) + R.T @ (w * (up - dn)))
    return float(f), grad


def test_zmp_spline_is_the_minimum_scipy_finds_with_bounds_that_bind():
    """The cached null space, the objective in its unknowns and the Cholesky passes
    (balance._chain_space, _chain_objective, _Penalty) against an independent solution of
    the same problem: the chain's equalities (C2 at the interior knots, the start, the
    end, P'(tm) = 0) eliminated with scipy.linalg.null_space and the penalised objective,
    written out above, minimised by scipy.optimize (BFGS, analytic gradient). The bounds
    bind: the ZMP 12 mm either side of the ankle and the pelvis under 45 mm, which the
    chain without them leaves."""
    from scipy.linalg import null_space
    from scipy.optimize import minimize

    knots, Ts = [0.0, 1 / 6, 1 / 3, 0.5, 2 / 3, 5 / 6, 1.0], 0.7
    n = len(knots) - 1
    val, acc = bl.chain_rows(knots, Ts)
    gain, tau2 = 0.8686, 0.0626
    tau = bl.sample_fractions(knots)
    known = 0.03 * np.sin(np.pi * tau)                       # a swing leg's share (m)
    A = gain * val - tau2 * acc
    M = len(tau)
    # lo <= R x <= hi: the ZMP (A x + known) within 12 mm of the ankle, the pelvis under 45 mm
    bounds = (np.vstack([A, val]), np.concatenate([-0.012 - known, np.full(M, -1.0)]),
              np.concatenate([0.012 - known, np.full(M, 0.045)]),
              np.concatenate([np.full(M, bl.ZMP_WEIGHT), np.full(M, bl.LEG_WEIGHT)]))
    start, end = (0.0, 0.25, 0.4), (0.02, -0.2, None)
    args = (knots, Ts, start, end, {}, {3: 0.0}, gain, tau2, known, 0.0)
    P, V, excess = bl.zmp_spline(*args, bounds=bounds)
    x = np.concatenate([P, V])
    P0, V0, _ = bl.zmp_spline(*args)
    x0 = np.concatenate([P0, V0])
    R, lo, hi, w = bounds
    assert max((R @ x0 - hi).max(), (lo - R @ x0).max()) > 0.005, "the bounds do not bind"
    # the equalities, as zmp_spline's docstring states them
    _, _, c2, acc0, _ = bl._chain_rows(tuple(knots), Ts)
    E = np.vstack([c2, np.eye(2 * n + 2)[[0, n + 1, n, 2 * n + 1, n + 1 + 3]], acc0])
    e = np.concatenate([np.zeros(len(c2)), [start[0], start[1], end[0], end[1], 0.0],
                        [start[2]]])
    x_p = np.linalg.lstsq(E, e, rcond=None)[0]
    Z = null_space(E)
    b = -known

    def f(z: np.ndarray) -> tuple[float, np.ndarray]:
        val_, grad = _penalised(x_p + Z @ z, A, b, acc, R, lo, hi, w)
        return val_, Z.T @ grad

    z0 = np.linalg.lstsq(Z, x0 - x_p, rcond=None)[0]
    res = minimize(f, z0, jac=True, method="BFGS", options={"gtol": 1e-10, "maxiter": 10000})
    x_ref = x_p + Z @ res.x
    assert np.abs(E @ x - e).max() < 1e-9
    assert f(np.linalg.lstsq(Z, x - x_p, rcond=None)[0])[0] <= res.fun + 1e-9 * abs(res.fun)
    np.testing.assert_allclose(x[:n + 1], x_ref[:n + 1], atol=1e-6)        # metres
    np.testing.assert_allclose(x[n + 1:], x_ref[n + 1:], atol=1e-5)        # m/s
    r = R @ x
    assert excess == pytest.approx(max((r - hi).max(), (lo - r).max()), abs=1e-12)
    assert excess > -bl.BOUND_SLACK                    # some bound is held at its aim


def test_the_penalty_passes_cut_back_reach_the_minimum_of_a_small_problem():
    """balance._Penalty.cut_back (the passes of the two-step horizon), from the free
    minimum, on a random convex quadratic in 5 unknowns with 60 two-sided bounds, a third
    of them exceeded there, against the objective written out here: its gradient (C1 and
    convex: zero only at the minimum) and scipy.optimize (BFGS, from the free minimum and
    from near the answer), which finds nothing lower."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(12)
    k, B = 5, 60
    M = rng.normal(size=(k, k))
    H = M @ M.T + k * np.eye(k)
    g = rng.normal(size=k) * 5.0
    R = rng.normal(size=(B, k))
    z_free = np.linalg.solve(H, g)
    r_free = R @ z_free
    lo = r_free - 0.01 - 0.5 * np.abs(rng.normal(size=B))
    hi = r_free + 0.01 + 0.5 * np.abs(rng.normal(size=B))
    pick, side = rng.random(B) < 0.35, rng.random(B) < 0.5
    shift = np.where(side, -1.0, 1.0) * pick   # exceeded above (or below) at the free minimum
    lo, hi = lo + shift, hi + shift
    w = np.full(B, 10.0)
    s_ = bl.BOUND_SLACK

    def f(z: np.ndarray) -> tuple[float, np.ndarray]:
        r = R @ z
        up, dn = np.maximum(0.0, r - hi + s_), np.maximum(0.0, lo + s_ - r)
        return (float(0.5 * z @ H @ z - g @ z + w @ (up + dn) ** 2),
                H @ z - g + 2.0 * R.T @ (w * (up - dn)))

    z = bl._Penalty(H, g, R, lo, hi, w).cut_back(z_free, bl.PAIR_PASSES)
    assert f(z_free)[0] > f(z)[0] + 1.0                        # the bounds matter
    assert np.abs(f(z)[1]).max() < 1e-9

    for start in (z_free, z + rng.normal(size=k) * 0.1):
        res = minimize(f, start, jac=True, method="BFGS", options={"gtol": 1e-10})
        assert f(z)[0] <= res.fun + 1e-9 * abs(res.fun)       # scipy finds nothing lower
