"""The batched centroidal dynamics (numpy, all samples at once) against Pinocchio's
``computeCentroidalMomentumTimeVariation`` called once per sample on the same configurations:
walks with turns, side steps and the balanced pelvis, the planned-margin grid (piece ends
included), and random whole-body motions far from walking (every joint moving, the root
tumbling, large differences)."""

import dataclasses

import numpy as np
import pinocchio as pin
import pytest

from hubowalk.centroidal import CentroidalDynamics
from hubowalk.gait import PieceTable, build, generate
from hubowalk.joints import gait_config, plan_joints
from hubowalk.model import RobotModel
from hubowalk.plan import parse_plan
from hubowalk.zmp import (
    DIFF_STEP,
    PinocchioModel,
    batched_dynamics,
    piece_index,
    plan_zmp,
    planned_margins,
    zmp_from_configurations,
    zmp_on_pieces,
)

MODEL = RobotModel.load()
PM = PinocchioModel(MODEL)

#: turns both ways, side steps both ways, strides forward and back, a change of period
WALK = """
name: turns and side steps
first_swing: left
defaults: {period: 0.8, dsp_ratio: 0.2}
steps:
  - {stride: 0.1, turn: 15}
  - {stride: 0.1, turn: 15}
  - {stride: 0.05, side: 0.04}
  - {stride: 0.0, side: 0.0}
  - {stride: 0.08, turn: -10, period: 0.9}
  - {stride: 0.08, turn: -10}
  - {stride: -0.05, side: 0.0}
  - {stride: 0.0}
"""


def pinocchio_zmp(traj, joints):
    """The ZMP by Pinocchio, per sample, on the same pieces and differences."""
    k = piece_index(traj.pieces, traj.t)
    return zmp_on_pieces(MODEL, traj.pieces, traj.t, k, pm=PM, q0=joints.qpos())


@pytest.mark.parametrize("pelvis", ["paper", "balanced"])
def test_a_walk_with_turns_and_side_steps_has_pinocchios_zmp(pelvis):
    plan = parse_plan(WALK, "walk.yaml")
    plan = dataclasses.replace(plan, pelvis=pelvis)
    traj = generate(plan, rate=500, config=gait_config(plan, MODEL))
    joints = plan_joints(MODEL, traj)
    assert np.ptp(traj.pos[:, 3]) > 0.3          # the pelvis turns (yaw, rad)
    batched = plan_zmp(MODEL, traj, joints)
    reference = pinocchio_zmp(traj, joints)
    assert np.ptp(reference[:, 1]) > 0.05        # the ZMP goes from foot to foot
    np.testing.assert_allclose(batched, reference, rtol=0, atol=1e-9)


def test_the_planned_margins_are_pinocchios():
    """The margins the balanced mode is judged by: on every piece's grid, both ends."""
    plan = dataclasses.replace(parse_plan(WALK, "walk.yaml"), pelvis="balanced")
    a = planned_margins(plan, MODEL, resolution=2e-3)
    b = planned_margins(plan, MODEL, resolution=2e-3, pm=PM)
    for field in ("worst", "single_worst", "single_p05", "outside"):
        assert getattr(a, field) == pytest.approx(getattr(b, field), abs=1e-9), field
    assert a.worst_time == b.worst_time


def random_motion(rng, n, h, speed, acceleration=1.0):
    """Configurations (n, nq) at t - h, t, t + h: every joint (ankle compliance included)
    and the root's full orientation moving, with velocities ``speed`` (rad/s, m/s) and
    accelerations ``acceleration`` (rad/s^2, m/s^2) times a unit normal: small enough that
    the floor carries the robot (F_z near m g; where it does not, the ZMP is far away and
    ill-conditioned, in both computations alike)."""
    nq = MODEL.mj.nq
    q0 = np.zeros((n, nq))
    q0[:, :3] = rng.normal(size=(n, 3)) + [0, 0, 0.6]
    quat = rng.normal(size=(n, 4))
    q0[:, 3:7] = quat / np.linalg.norm(quat, axis=1, keepdims=True)
    q0[:, 7:] = rng.uniform(-0.5, 0.5, (n, nq - 7))
    v = speed * rng.normal(size=(n, 6 + nq - 7))
    a = acceleration * rng.normal(size=(n, 6 + nq - 7))

    def moved(sign):
        q = q0.copy()
        dq = sign * h * v + 0.5 * h * h * a
        q[:, :3] += dq[:, :3]
        q[:, 7:] += dq[:, 6:]
        # root orientation: q0 * exp(dq_ang / 2), as a quaternion product (w, x, y, z)
        ang = dq[:, 3:6]
        theta = np.linalg.norm(ang, axis=1)
        half = 0.5 * theta
        axis = ang / np.where(theta > 0, theta, 1.0)[:, None]
        e = np.column_stack([np.cos(half), np.sin(half)[:, None] * axis])
        w0, x0, y0, z0 = q0[:, 3:7].T
        w1, x1, y1, z1 = e.T
        q[:, 3:7] = np.column_stack([w0 * w1 - x0 * x1 - y0 * y1 - z0 * z1,
                                     w0 * x1 + x0 * w1 + y0 * z1 - z0 * y1,
                                     w0 * y1 - x0 * z1 + y0 * w1 + z0 * x1,
                                     w0 * z1 + x0 * y1 - y0 * x1 + z0 * w1])
        return q

    return moved(-1.0), q0, moved(+1.0)


def floor_force_z(qm, q0, qp, h):
    """The vertical force (N,) the floor must give, by Pinocchio: m (c_z'' + g)."""
    out = []
    for a, b, c in zip(PM.q(qm), PM.q(q0), PM.q(qp)):
        dm, dp = pin.difference(PM.model, a, b), pin.difference(PM.model, b, c)
        pin.computeCentroidalMomentumTimeVariation(PM.model, PM.data, b, (dm + dp) / (2 * h),
                                                   (dp - dm) / (h * h))
        out.append(PM.data.dhg.linear[2] + PM.mass * 9.81)
    return np.array(out)


@pytest.mark.parametrize("h, speed", [(1e-4, 3.0), (0.05, 8.0)])
def test_random_whole_body_motions_have_pinocchios_zmp(h, speed):
    """Far from a plan: every joint and the root's full orientation moving; with h = 0.05 s
    the root turns by up to ~1 rad between configurations (log6 away from its series)."""
    rng = np.random.default_rng(7)
    qm, q0, qp = random_motion(rng, 400, h, speed)
    dynamics = CentroidalDynamics(MODEL)
    batched = dynamics.zmp(qm, q0, qp, h)
    reference = zmp_from_configurations(PM, PM.q(qm), PM.q(q0), PM.q(qp), h)
    # where the floor carries the robot (F_z > m g / 2; below, the ZMP goes to infinity and
    # the differences' rounding with it, in both computations)
    carried = floor_force_z(qm, q0, qp, h) > 0.5 * PM.mass * 9.81
    assert carried.sum() > 200
    scale = np.maximum(1.0, np.abs(reference))    # far from walking the ZMP can be anywhere
    np.testing.assert_array_less((np.abs(batched - reference) / scale)[carried], 1e-9)


def test_a_plan_joint_held_at_zero_that_moves_is_not_left_out():
    """The plan's dynamics merge the ankle compliance (always 0 in a plan) into the feet; a
    batch where it moves is computed with it, and is still Pinocchio's."""
    dynamics = batched_dynamics(MODEL)
    rng = np.random.default_rng(3)
    qm, q0, qp = random_motion(rng, 50, DIFF_STEP, 2.0)
    for q in (qm, q0, qp):
        for name in ("LAP_comp", "RAR_comp"):
            q[:, MODEL.mj.jnt_qposadr[MODEL.mj.joint(name).id]] = 0.0
    still = dynamics.zmp(qm, q0, qp, DIFF_STEP)
    reference = zmp_from_configurations(PM, PM.q(qm), PM.q(q0), PM.q(qp), DIFF_STEP)
    np.testing.assert_array_less(np.abs(still - reference), 1e-9 * np.maximum(1, abs(reference)))
    adr = MODEL.mj.jnt_qposadr[MODEL.mj.joint("LAP_comp").id]
    qp[:, adr] += 1e-5                           # now it moves: its link's inertia counts
    moved = dynamics.zmp(qm, q0, qp, DIFF_STEP)
    reference = zmp_from_configurations(PM, PM.q(qm), PM.q(q0), PM.q(qp), DIFF_STEP)
    np.testing.assert_array_less(np.abs(moved - reference), 1e-9 * np.maximum(1, abs(reference)))
    assert np.abs(moved - still).max() > 1e-6


def test_a_samples_zmp_does_not_depend_on_its_neighbours():
    """Computed in one batch or in pieces of any size: the same numbers, bit for bit."""
    plan = parse_plan(WALK, "walk.yaml")
    traj = generate(plan, rate=1000, config=gait_config(plan, MODEL))
    k = piece_index(traj.pieces, traj.t)
    whole = zmp_on_pieces(MODEL, traj.pieces, traj.t, k)
    assert len(traj.t) > 5000
    for lo, hi in ((0, 1), (17, 5017), (4095, 4097), (len(k) - 300, len(k))):
        part = zmp_on_pieces(MODEL, traj.pieces, traj.t[lo:hi], k[lo:hi])
        assert np.array_equal(part, whole[lo:hi]), (lo, hi)


def test_the_piece_ends_are_one_sided():
    """At a piece boundary the batched ZMP, like Pinocchio's, is each piece's own limit: the
    two sides differ where the acceleration jumps."""
    plan = parse_plan(WALK, "walk.yaml")
    table = PieceTable.from_pieces(build(plan.steps, gait_config(plan, MODEL)).pieces)
    tb = table.t_start[1:]
    left = zmp_on_pieces(MODEL, table, tb, np.arange(len(tb)))
    right = zmp_on_pieces(MODEL, table, tb, np.arange(1, len(tb) + 1))
    ref = zmp_on_pieces(MODEL, table, tb, np.arange(len(tb)), pm=PM)
    np.testing.assert_allclose(left, ref, rtol=0, atol=1e-9)
    assert np.abs(left - right).max() > 1e-3


def test_computed_in_blocks_the_zmp_and_its_refusals_are_those_of_one_go(monkeypatch):
    """zmp_on_pieces works through long inputs in blocks: the same numbers, and a pose out
    of reach names the worst sample of all, not the worst of the first block that has one."""
    import hubowalk.zmp as zmp_module
    from hubowalk.joints import UnreachableError

    plan = parse_plan(WALK, "walk.yaml")
    table = PieceTable.from_pieces(build(plan.steps, gait_config(plan, MODEL)).pieces)
    t = np.linspace(0.0, float(table.t_end[-1]), 3001)
    k = piece_index(table, t)
    monkeypatch.setattr(zmp_module, "BLOCK", 10**9)
    whole = zmp_on_pieces(MODEL, table, t, k)
    monkeypatch.setattr(zmp_module, "BLOCK", 256)
    assert np.array_equal(zmp_on_pieces(MODEL, table, t, k), whole)
    # the pelvis 50 mm higher: out of reach in several blocks, worst in a later one than the
    # first of them
    high = dataclasses.replace(plan, height=gait_config(plan, MODEL).height + 0.05)
    table = PieceTable.from_pieces(build(high.steps, gait_config(high, MODEL)).pieces)
    messages = []
    for block in (10**9, 256):
        monkeypatch.setattr(zmp_module, "BLOCK", block)
        with pytest.raises(UnreachableError) as err:
            zmp_on_pieces(MODEL, table, t, k)
        messages.append(str(err.value))
    assert messages[0] == messages[1]
    with pytest.raises(UnreachableError) as first:       # what the first block alone says
        zmp_on_pieces(MODEL, table, t[:256], k[:256])
    assert str(first.value) != messages[0]


def test_a_model_the_batched_form_does_not_handle_gets_pinocchios_zmp(tmp_path):
    """A shoulder hinge away from its body's origin: the batched dynamics refuse the model and
    the plan's ZMP is Pinocchio's, per sample; a shoulder hinge at the origin (held at 0 in a
    plan) is merged into the torso, and the ZMP is still Pinocchio's."""
    from hubowalk.centroidal import UnsupportedModelError
    from hubowalk.model import builtin_path

    text = open(builtin_path(), encoding="utf-8").read()
    arm = '<body name="left_arm" pos="0 0.2 0.28">'
    assert arm in text
    plan = parse_plan(WALK, "walk.yaml")
    for pos, handled in (("0 0 0.05", False), ("0 0 0", True)):
        path = tmp_path / f"arm_{handled}.xml"
        path.write_text(text.replace(arm, arm + f'<joint name="LSP" axis="0 1 0" pos="{pos}"/>'))
        model = RobotModel.load(str(path))
        if handled:
            CentroidalDynamics(model)
        else:
            with pytest.raises(UnsupportedModelError):
                CentroidalDynamics(model)
        assert (batched_dynamics(model) is not None) == handled
        traj = generate(plan, rate=200, config=gait_config(plan, model))
        joints = plan_joints(model, traj)
        got = plan_zmp(model, traj, joints)
        pm = PinocchioModel(model)
        k = piece_index(traj.pieces, traj.t)
        want = zmp_on_pieces(model, traj.pieces, traj.t, k, pm=pm, q0=joints.qpos())
        if handled:
            np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
        else:
            assert np.array_equal(got, want)
