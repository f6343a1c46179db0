"""Seeded courses follow the plan: bumps and pits under its own footholds and across its swing
paths, whatever the direction of the walk. The footholds are found here independently of
:func:`hubowalk.simscene.footholds`, from the batch trajectory's ankle points."""

import math

import numpy as np
import pytest
from conftest import PLANS

from hubowalk.gait import generate
from hubowalk.plan import Plan, Step, load_plan
from hubowalk.simscene import SOLE_BACK, SOLE_FRONT, SOLE_WIDTH, footholds, random_course

SEEDS = range(10)
PLAN_NAMES = ("forward_walk", "marking_time", "side_step", "turning", "backward_walk",
              "fast_walk")


def landings(plan):
    """(x, y, yaw) of every swing ankle at its landing, from the sampled trajectory."""
    traj = generate(plan, rate=200.0)
    out = []
    for rec in traj.steps:
        i = int(np.searchsorted(traj.t, rec.t2 - 1e-9))
        a = traj.left[i] if rec.swing == "left" else traj.right[i]
        out.append((float(a[0]), float(a[1]), float(a[3])))
    return out


def sole_points(x, y, yaw, n=7):
    """A grid of points (n*n, 2) over a sole's footprint at an ankle pose."""
    a = np.linspace(-SOLE_BACK, SOLE_FRONT, n)
    b = np.linspace(-SOLE_WIDTH / 2, SOLE_WIDTH / 2, n)
    A, B = np.meshgrid(a, b)
    c, s = math.cos(yaw), math.sin(yaw)
    return np.stack([x + c * A - s * B, y + s * A + c * B], -1).reshape(-1, 2)


def covered(points, bump):
    return (np.abs(points[:, 0] - bump.x) < bump.length / 2) & \
        (np.abs(points[:, 1] - bump.y) < bump.width / 2)


@pytest.fixture(scope="module", params=PLAN_NAMES)
def plan(request):
    return load_plan(PLANS / f"{request.param}.yaml")


def test_every_plan_meets_bumps_under_its_own_footholds(plan):
    land = landings(plan)
    for seed in SEEDS:
        course = random_course(seed, footholds(plan), 0.01)
        hit = [any(covered(sole_points(*p), b).any() for b in course) for p in land]
        # marking time lands on its few footholds over and over: one is enough there
        assert sum(hit) >= min(2, len(land)), (seed, sum(hit))


def test_the_course_runs_the_whole_length_of_the_walk(plan):
    land = landings(plan)
    last = np.array(land[-1][:2])
    near_end = 0
    for seed in SEEDS:
        course = random_course(seed, footholds(plan), 0.01)
        near_end += any(np.hypot(b.x - last[0], b.y - last[1]) < 0.6 for b in course)
    assert near_end >= 7


def test_some_bumps_lie_under_part_of_a_sole_across_its_edge():
    plan = load_plan(PLANS / "forward_walk.yaml")
    land = landings(plan)
    partial = 0
    for seed in SEEDS:
        for b in random_course(seed, footholds(plan), 0.01):
            for p in land:
                frac = covered(sole_points(*p, n=11), b).mean()
                partial += 0.1 < frac < 0.9
    assert partial >= 5


def test_a_course_is_a_deterministic_function_of_plan_seed_and_roughness():
    plan = load_plan(PLANS / "turning.yaml")
    a = random_course(3, footholds(plan), 0.01)
    assert a == random_course(3, footholds(plan), 0.01)
    assert a != random_course(4, footholds(plan), 0.01)
    other = Plan(steps=(Step(stride=0.1),) * 6)
    assert a != random_course(3, footholds(other), 0.01)
    for r in (0.005, 0.015):
        for b in random_course(3, footholds(plan), r):
            assert r / 4 - 1e-12 <= abs(b.height) <= r + 1e-12


def test_boxes_never_overlap():
    plan = load_plan(PLANS / "fast_walk.yaml")
    for seed in SEEDS:
        c = random_course(seed, footholds(plan), 0.015)
        for i, a in enumerate(c):
            for b in c[i + 1:]:
                apart_x = abs(a.x - b.x) >= (a.length + b.length) / 2
                apart_y = abs(a.y - b.y) >= (a.width + b.width) / 2
                assert apart_x or apart_y


def test_the_ground_under_a_sole_is_its_highest_support():
    from hubowalk.simscene import ground_under
    from hubowalk.terrain import Bump

    # a bump under the toe only: the sole rests on it
    toe = Bump(x=0.14, y=0.0, height=0.008, length=0.1, width=0.3)
    assert ground_under((toe,), 0.0, 0.0, 0.0) == pytest.approx(0.008)
    # a pit under half the sole: the rest stands on the floor
    half = Bump(x=0.1, y=0.0, height=-0.01, length=0.2, width=0.3)
    assert ground_under((half,), 0.0, 0.0, 0.0) == 0.0
    # a pit under all of it: its bottom; turned 90 deg, the sole no longer fits in the pit
    pit = Bump(x=0.036, y=0.0, height=-0.01, length=0.3, width=0.16)
    assert ground_under((pit,), 0.0, 0.0, 0.0) == pytest.approx(-0.01)
    assert ground_under((pit,), 0.0, 0.0, math.pi / 2) == 0.0
    # nothing near: the floor
    assert ground_under((toe, pit), 2.0, 2.0, 0.0) == 0.0
