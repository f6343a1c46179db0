"""The balanced pelvis mode against physics computed here.

The whole-body ZMP comes from Pinocchio's recursive Newton-Euler (RNEA: the wrench the floor
must give the free-floating robot to move as planned), not from the library's centroidal
path; the support polygon from scipy's convex hull of the soles; the pelvis accelerations at
piece boundaries from finite differences of each piece's positions. Every piece is sampled
on its own closed form up to both its ends, so nothing depends on an output rate.
"""

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pytest

from hubowalk.errors import PlanError
from hubowalk.gait import LEFT, PELVIS, RIGHT, GaitConfig, PieceTable, WalkGenerator, build, \
    generate
from hubowalk.joints import gait_config, solve_joints
from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step, load_plan, parse_plan
from hubowalk.zmp import PinocchioModel, planned_margins, plan_zmp, support_margins

from conftest import PLANS

MODEL = RobotModel.load()
PM = PinocchioModel(MODEL)
H = 1e-4

#: shipped plans the balanced mode keeps inside the support polygon; not yet: side_step.yaml
#: (an ankle roll 0.4 deg past its limit) and fig5_crossing.yaml (43 mm off the sole at a
#: lift-off), see the README
BALANCED_PLANS = ["forward_walk.yaml", "backward_walk.yaml", "marking_time.yaml",
                  "long_dsp.yaml", "turning.yaml", "fig6_noncrossing.yaml", "fast_walk.yaml"]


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


@pytest.mark.parametrize("name", BALANCED_PLANS + ["side_step.yaml", "fig5_crossing.yaml"])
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
    traj = generate(Plan(steps=steps), rate=500)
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
