"""Properties of the generator over random plans (hypothesis).

C1 everywhere (exactly, at every piece boundary), batch equals online, feet still when not
swinging, landings at the sum of the strides, forward walks never move the pelvis backward
(the paper mode's guards), and rest at both ends; in both pelvis modes.
"""

import math
import os

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hubowalk.errors import LateStepError
from hubowalk.gait import (
    LEFT,
    PELVIS,
    RIGHT,
    GaitConfig,
    InfeasibleStepError,
    WalkGenerator,
    build,
    generate,
    time_grid,
)
from hubowalk.plan import Plan, Step

SETTINGS = settings(max_examples=int(os.environ.get("HUBOWALK_EXAMPLES", "60")), deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def steps(draw, forward=False, straight=False):
    n = draw(st.integers(1, 8))
    out = []
    for _ in range(n):
        period = draw(st.floats(0.5, 1.6))
        kw = dict(
            period=period,
            dsp_ratio=draw(st.sampled_from([0.0, 0.0, 0.05, 0.2, 0.5])),
            stride=draw(st.floats(0.0, 0.3) if forward else st.floats(-0.2, 0.3)),
            sway=draw(st.floats(0.0, 0.08)),
            lift=draw(st.floats(0.0, 0.06)),
        )
        if not straight:
            kw["side"] = draw(st.floats(0.0, 0.1))
            kw["turn"] = math.radians(draw(st.floats(-20, 20)))
        out.append(Step(**kw))
    return out


def walkable(plan: Plan, rate: float):
    """``generate``, the balanced plans that mode refuses (``InfeasibleStepError``: their ZMP
    cannot stay on the sole) left out: nobody walks their geometry."""
    try:
        return generate(plan, rate=rate)
    except InfeasibleStepError:
        assume(False)


@st.composite
def plans(draw, forward=False, straight=False, modes=("paper", "balanced")):
    return Plan(steps=tuple(draw(steps(forward, straight))),
                first_swing=draw(st.sampled_from(["left", "right"])),
                start_duration=draw(st.floats(0.2, 1.0)),
                stop_duration=draw(st.floats(0.3, 1.5)),
                pelvis=draw(st.sampled_from(modes)))


@SETTINGS
@given(plans())
def test_every_channel_is_c1_at_every_piece_boundary(plan):
    traj = walkable(plan, rate=50)
    pl, vl, pr, vr = traj.pieces.evaluate_at_boundaries()
    assert np.max(np.abs(pl - pr)) < 1e-9
    assert np.max(np.abs(vl - vr)) < 1e-9


@SETTINGS
@given(plans())
def test_starts_and_ends_at_rest(plan):
    traj = walkable(plan, rate=50)
    _, vel = traj.pieces.evaluate(np.array([0.0, traj.duration]))
    assert np.max(np.abs(vel)) < 1e-12
    # and ends standing with the pelvis on the centre line between the feet
    end, _ = traj.pieces.evaluate(np.array([traj.duration]), velocity=False)
    mid = 0.5 * (end[0, LEFT:LEFT + 2] + end[0, RIGHT:RIGHT + 2])
    yaw = end[0, PELVIS + 3]
    n = np.array([-math.sin(yaw), math.cos(yaw)])
    assert abs((end[0, PELVIS:PELVIS + 2] - mid) @ n) < 1e-9


@SETTINGS
@given(plans(), st.sampled_from([100.0, 333.0]))
def test_online_ticks_equal_the_batch_path(plan, rate):
    traj = walkable(plan, rate=rate)
    gen = WalkGenerator(GaitConfig.from_plan(plan))
    pending = list(plan.steps)
    gen.push(pending.pop(0))
    pos = np.empty_like(traj.pos)
    vel = np.empty_like(traj.vel)
    # the balanced mode chooses a step that changes the stance width with its successor,
    # when that is queued (README.md, "Pelvis modes"): there, one step more is queued ahead
    ahead = 2 if plan.pelvis == "balanced" and len({s.side for s in plan.steps}) > 1 else 1
    for k, t in enumerate(traj.t):
        # hand over the next step only now, while walking, before it starts
        while pending and gen.queued < ahead:
            gen.push(pending.pop(0))
        p, v = gen.sample_with_velocity(float(t))
        pos[k], vel[k] = p, v
    np.testing.assert_allclose(pos, traj.pos, rtol=0, atol=1e-12)
    np.testing.assert_allclose(vel, traj.vel, rtol=0, atol=1e-12)


@SETTINGS
@given(plans())
def test_feet_stand_still_except_in_their_own_swing(plan):
    traj = walkable(plan, rate=200)
    for side, base in (("left", LEFT), ("right", RIGHT)):
        swinging = np.zeros(len(traj.t), bool)
        for r in traj.steps:
            if r.swing == side:
                swinging |= (traj.t >= r.t1) & (traj.t <= r.t2)
        assert np.max(np.abs(traj.vel[~swinging, base:base + 4]), initial=0.0) < 1e-12
        assert np.max(np.abs(traj.pos[~swinging, base + 2] - 0.083), initial=0.0) < 1e-12


@SETTINGS
@given(plans(straight=True))
def test_straight_walk_lands_each_foot_at_the_sum_of_the_strides(plan):
    traj = walkable(plan, rate=50)
    x = {"left": 0.0, "right": 0.0}
    support = {"left": "right", "right": "left"}
    for r, step in zip(traj.steps, plan.steps):
        x[r.swing] = x[support[r.swing]] + step.stride
        assert r.landing[0] == pytest.approx(x[r.swing], abs=1e-12)
        k = np.searchsorted(traj.t, r.t2 + 1e-9)
        if k < len(traj.t):
            base = LEFT if r.swing == "left" else RIGHT
            assert traj.pos[k, base] == pytest.approx(x[r.swing], abs=1e-12)
    assert traj.pos[-1, LEFT] == pytest.approx(x["left"], abs=1e-12)
    assert traj.pos[-1, RIGHT] == pytest.approx(x["right"], abs=1e-12)


@SETTINGS
@given(plans(forward=True, straight=True, modes=("paper",)))
def test_forward_walk_pelvis_never_moves_backward(plan):
    traj = walkable(plan, rate=50)
    assert traj.pieces.t_start.size
    # velocity on a fine grid, from the closed form
    t = time_grid(traj.duration, 2000.0)
    _, vel = traj.pieces.evaluate(t)
    assert np.min(vel[:, PELVIS]) >= -1e-12


def test_marking_time_keeps_the_pelvis_between_the_feet():
    traj = generate(Plan(steps=(Step(),) * 6), rate=200)
    assert np.max(np.abs(traj.pos[:, PELVIS])) < 1e-12
    assert np.max(np.abs(traj.pos[:, PELVIS + 1])) <= 0.05 + 1e-12


def test_a_step_pushed_after_the_walk_stopped_is_refused():
    gen = WalkGenerator()
    gen.push(Step(stride=0.1))
    gen.sample(10.0)          # past the end of the only step: the generator stops
    assert gen.stopped
    with pytest.raises(LateStepError):
        gen.push(Step())


def test_a_step_pushed_while_walking_is_taken():
    gen = WalkGenerator()
    gen.push(Step(stride=0.1))
    gen.sample(0.5)           # in the first swing; the next step is not known yet
    gen.push(Step(stride=0.1))
    gen.sample(3.0)
    assert len(gen.records) == 2 and gen.stopped
    assert gen.records[1].b == pytest.approx(0.1)


@pytest.mark.parametrize("pelvis", ["paper", "balanced"])
def test_batch_generation_matches_build(pelvis):
    """The vectorized batch path (PieceTable.evaluate) against the generator's own sampling
    of the same pieces, one time at a time, positions and velocities."""
    plan = Plan(steps=(Step(stride=0.1), Step(stride=0.2, dsp_ratio=0.2), Step(stride=0.1)),
                pelvis=pelvis)
    gen = build(plan.steps, GaitConfig.from_plan(plan))
    assert gen.end_time == pytest.approx(plan.duration)
    traj = generate(plan, rate=250)
    assert len(traj.t) == int(plan.duration * 250 + 1e-9) + 1
    for k, t in enumerate(traj.t):
        p, v = gen.sample_with_velocity(float(t))
        np.testing.assert_allclose(traj.pos[k], p, rtol=0, atol=1e-12)
        np.testing.assert_allclose(traj.vel[k], v, rtol=0, atol=1e-12)
