"""The ZMP of a plan from multibody dynamics (Pinocchio), against physics written out here:
a still robot's ZMP is its centre of mass; a moving one's follows from Newton and Euler
summed over MuJoCo's bodies."""

import dataclasses

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from conftest import PLANS

from hubowalk.gait import generate
from hubowalk.joints import gait_config, solve_joints
from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step, load_plan
from hubowalk.zmp import (
    PinocchioModel,
    plan_zmp,
    signed_distance,
    support_margins,
    zmp_from_configurations,
)

MODEL = RobotModel.load()
PM = PinocchioModel(MODEL)


def test_still_pose_zmp_is_the_centre_of_mass_projection():
    rng = np.random.default_rng(0)
    for _ in range(5):
        qpos = np.zeros(MODEL.mj.nq)
        qpos[:3] = rng.normal(size=3)
        quat = rng.normal(size=4)
        qpos[3:7] = quat / np.linalg.norm(quat)
        qpos[7:] = rng.uniform(-0.3, 0.3, MODEL.mj.nq - 7)
        q = PM.q(qpos[None])
        zmp = zmp_from_configurations(PM, q, q, q, 1e-4)
        com = pin.centerOfMass(PM.model, PM.data, q[0])
        np.testing.assert_allclose(zmp[0], com[:2], atol=1e-12)


def newton_euler_zmp(qpos_m, qpos_0, qpos_p, h):
    """ZMP from the rate of change of linear and angular momentum (about the world origin)
    of every MuJoCo body, by central differences; independent of Pinocchio."""
    mj = MODEL.mj
    d = mujoco.MjData(mj)
    frames = []
    for qpos in (qpos_m, qpos_0, qpos_p):
        d.qpos[:] = qpos
        mujoco.mj_kinematics(mj, d)
        frames.append((d.xipos.copy(), d.ximat.reshape(-1, 3, 3).copy()))
    m = mj.body_mass
    def momentum(a, b):
        (ra, Ra), (rb, Rb) = frames[a], frames[b]
        r, v = 0.5 * (ra + rb), (rb - ra) / h
        L = np.zeros(3)
        P = (m[:, None] * v).sum(0)
        for i in range(1, mj.nbody):
            W = (Rb[i] @ Ra[i].T - Ra[i] @ Rb[i].T) / (2 * h)   # skew(omega)
            w = np.array([W[2, 1], W[0, 2], W[1, 0]])
            R = 0.5 * (Ra[i] + Rb[i])
            I = R @ np.diag(mj.body_inertia[i]) @ R.T
            L += np.cross(r[i], m[i] * v[i]) + I @ w
        return P, L
    P1, L1 = momentum(0, 1)
    P2, L2 = momentum(1, 2)
    dP, dL = (P2 - P1) / h, (L2 - L1) / h
    M, g = m.sum(), np.array([0, 0, -9.81])
    com = (m[:, None] * frames[1][0]).sum(0) / M
    F = dP - M * g
    tau_O = dL - np.cross(com, M * g)
    return np.array([-tau_O[1] / F[2], tau_O[0] / F[2]])


def one_sided_zmp(table, k, t, h, direction):
    """Newton-Euler ZMP at ``t`` from the three configurations ``t, t + s h, t + 2 s h`` on
    piece ``k`` (``s = direction``), centred at ``t + s h``: the limit from one side, to
    first order in h."""
    times = t + direction * h * np.arange(3)
    pos, _ = table.evaluate_on(np.full(3, k), times)
    qp = solve_joints(MODEL, times, pos).qpos()
    return newton_euler_zmp(*(qp[::direction]), h)


@pytest.mark.parametrize("name", ["forward_walk.yaml", "turning.yaml"])
@pytest.mark.parametrize("pelvis", ["paper", "balanced"])
def test_zmp_of_a_moving_plan_agrees_with_newton_euler(name, pelvis):
    """At every third sample, the first and the last included: each sample's ZMP is that of
    the piece it lies in (its own closed form on both sides of it)."""
    plan = dataclasses.replace(load_plan(PLANS / name), pelvis=pelvis)
    traj = generate(plan, rate=20, config=gait_config(plan, MODEL))
    zmp = plan_zmp(MODEL, traj)
    h = 1e-3
    k_of = np.clip(np.searchsorted(traj.pieces.t_start, traj.t, side="right") - 1, 0, None)
    worst = 0.0
    for k in [*range(0, len(traj.t), 3), len(traj.t) - 1]:
        t = traj.t[k]
        times = np.array([t - h, t, t + h])
        pos, _ = traj.pieces.evaluate_on(np.full(3, k_of[k]), times)
        qp = solve_joints(MODEL, times, pos).qpos()
        ref = newton_euler_zmp(qp[0], qp[1], qp[2], h)
        worst = max(worst, np.max(np.abs(ref - zmp[k])))
    assert worst < 3e-4      # 0.3 mm: central differences of 1 ms against 0.1 ms


@pytest.mark.parametrize("name", ["forward_walk.yaml", "fig5_crossing.yaml"])
def test_zmp_is_right_at_the_first_and_the_last_sample(name):
    """The motion starts and ends at rest but not without acceleration (a rest-to-rest shift
    starts accelerating): a difference clipped at the ends halves it. Against one-sided
    Newton-Euler differences into the walk, extrapolated to the end (h and 2h)."""
    plan = load_plan(PLANS / name)
    traj = generate(plan, rate=50, config=gait_config(plan, MODEL))
    zmp = plan_zmp(MODEL, traj)
    table = traj.pieces
    for k, t, side in ((0, traj.t[0], 1), (len(table.t_start) - 1, traj.t[-1], -1)):
        # first-order one-sided estimates at h and 2h, extrapolated (Richardson) to h -> 0
        r1 = one_sided_zmp(table, k, t, 1e-3, side)
        r2 = one_sided_zmp(table, k, t, 2e-3, side)
        ref = 2.0 * r1 - r2
        got = zmp[0] if side == 1 else zmp[-1]
        np.testing.assert_allclose(got, ref, atol=2e-4)
    assert abs(zmp[0, 1]) > 0.005   # the start's first acceleration is not zero (KHR-3: 14 mm)


def test_signed_distance_to_a_square():
    sq = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)
    d = signed_distance(np.array([[0.5, 0.5], [0.5, 0.9], [2.0, 0.5], [2, 2]]), sq)
    np.testing.assert_allclose(d, [0.5, 0.1, -1.0, -np.sqrt(2)])


def test_standing_still_has_the_zmp_well_inside_both_feet():
    plan = Plan(steps=(Step(sway=0.0, sway_velocity=0.0, lift=0.0),), start_duration=0.5)
    traj = generate(plan, rate=50, config=gait_config(plan, MODEL))
    zmp = plan_zmp(MODEL, traj)
    margin, phases = support_margins(MODEL, traj, zmp)
    assert phases[0].phase == "start" and phases[0].margin > 0.06
