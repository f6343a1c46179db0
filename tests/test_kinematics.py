"""Closed-form leg kinematics, held to Pinocchio on the same MJCF."""

import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from hubowalk.kinematics import leg_fk, leg_ik
from hubowalk.model import LEG_JOINTS, RobotModel, builtin_path
from hubowalk.rotations import rot_x, rot_y, rot_z

MODEL = RobotModel.load()
PIN = pin.buildModelFromMJCF(builtin_path())
PIN_DATA = PIN.createData()


def pinocchio_ankle(side, pelvis_pos, pelvis_rot, q):
    """Ankle roll joint frame by Pinocchio's forward kinematics (the second opinion)."""
    config = pin.neutral(PIN)
    config[:3] = pelvis_pos
    config[3:7] = pin.Quaternion(pelvis_rot).coeffs()
    for name, value in zip(LEG_JOINTS[side], q):
        config[PIN.joints[PIN.getJointId(name)].idx_q] = value
    pin.forwardKinematics(PIN, PIN_DATA, config)
    M = PIN_DATA.oMi[PIN.getJointId(LEG_JOINTS[side][5])]
    return M.translation.copy(), M.rotation.copy()


# walking-range joint angles: the IK's branch (hip above ankle, |hip roll| < 90 deg)
joint_angles = st.tuples(st.floats(-0.8, 0.8), st.floats(-0.5, 0.5), st.floats(-1.2, 0.6),
                         st.floats(0.0, 2.2), st.floats(-0.9, 0.9), st.floats(-0.34, 0.34))
poses = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.floats(0.3, 1.0),
                  st.floats(-3.1, 3.1), st.floats(-0.2, 0.2), st.floats(-0.2, 0.2))


def pelvis(pose):
    x, y, z, yaw, roll, pitch = pose
    return np.array([[x, y, z]]), rot_z([yaw]) @ rot_x([roll]) @ rot_y([pitch])


@settings(max_examples=150, deadline=None)
@given(joint_angles, poses, st.sampled_from(["left", "right"]))
def test_fk_agrees_with_pinocchio(q, pose, side):
    P, R = pelvis(pose)
    ank, Ra = leg_fk(MODEL.legs[side], P, R, np.array([q]))
    p_pin, R_pin = pinocchio_ankle(side, P[0], R[0], q)
    assert np.max(np.abs(ank[0] - p_pin)) < 1e-9
    assert np.max(np.abs(Ra[0] - R_pin)) < 1e-9


@settings(max_examples=150, deadline=None)
@given(joint_angles, poses, st.sampled_from(["left", "right"]))
def test_ik_inverts_fk_and_pinocchio_lands_the_ankle_there(q, pose, side):
    leg = MODEL.legs[side]
    P, R = pelvis(pose)
    q = np.array([q])
    vz = leg.thigh * np.cos(q[0, 3] + q[0, 4]) + leg.shank * np.cos(q[0, 4])
    ank, Ra = leg_fk(leg, P, R, q)
    sol = leg_ik(leg, P, R, ank, Ra)
    assert sol.reachable[0]
    p_pin, R_pin = pinocchio_ankle(side, P[0], R[0], sol.q[0])
    assert np.max(np.abs(p_pin - ank[0])) < 1e-9
    assert np.max(np.abs(R_pin - Ra[0])) < 1e-9
    if vz > 1e-3 and q[0, 3] > 1e-3:
        np.testing.assert_allclose(sol.q, q, atol=1e-7)


def test_straight_knee_is_solved_not_divided_by_zero():
    leg = MODEL.legs["left"]
    P, R = np.array([[0.0, 0.0, 0.683]]), rot_z([0.0])
    ankle = np.array([[0.0, 0.0885, 0.083]])
    sol = leg_ik(leg, P, R, ankle, rot_z([0.0]))
    assert np.all(np.isfinite(sol.q)) and sol.reachable[0]
    assert np.abs(sol.q).max() < 1e-6
    ank, _ = leg_fk(leg, P, R, sol.q)
    assert np.abs(ank - ankle).max() < 1e-9


def test_unreachable_pose_reports_by_how_much():
    leg = MODEL.legs["right"]
    P, R = np.array([[0.0, 0.0, 0.70]]), rot_z([0.0])
    sol = leg_ik(leg, P, R, np.array([[0.0, -0.0885, 0.083]]), rot_z([0.0]))
    assert sol.excess[0] == pytest.approx(0.70 - 0.083 - 0.6)
    assert not sol.reachable[0]


def test_ik_is_vectorized_over_a_walk():
    rng = np.random.default_rng(3)
    n = 1000
    q = np.column_stack([rng.uniform(-0.3, 0.3, n), rng.uniform(-0.2, 0.2, n),
                         rng.uniform(-0.8, 0.2, n), rng.uniform(0.2, 1.5, n),
                         rng.uniform(-0.6, 0.3, n), rng.uniform(-0.2, 0.2, n)])
    P = rng.normal(size=(n, 3))
    R = rot_z(rng.uniform(-3, 3, n))
    leg = MODEL.legs["left"]
    ank, Ra = leg_fk(leg, P, R, q)
    sol = leg_ik(leg, P, R, ank, Ra)
    np.testing.assert_allclose(sol.q, q, atol=1e-9)


@settings(max_examples=100, deadline=None)
@given(joint_angles, poses, st.sampled_from(["left", "right"]))
def test_online_ik_tick_equals_the_vectorized_solution(q, pose, side):
    from hubowalk.kinematics import leg_ik_tick

    leg = MODEL.legs[side]
    P, R = pelvis(pose)
    ank, Ra = leg_fk(leg, P, R, np.array([q]))
    sol = leg_ik(leg, P, R, ank, Ra)
    out = np.empty(6)
    excess = leg_ik_tick(leg, P[0], R[0].tolist(), ank[0], Ra[0].tolist(), out)
    if sol.q[0, 3] > 1e-3:     # at a straight knee acos is flat: compare where it lands
        # angles equal as angles: -pi and pi are the same yaw
        diff = (out - sol.q[0] + np.pi) % (2 * np.pi) - np.pi
        np.testing.assert_allclose(diff, 0.0, atol=1e-12)
    back, _ = leg_fk(leg, P, R, out[None])
    assert np.max(np.abs(back - ank)) < 1e-9
    assert excess == pytest.approx(sol.excess[0], abs=1e-12)


def yaw_only_poses(rng, n, leg):
    """Planner-like poses (pelvis and ankle turned about Z only), with exact zeros and equal
    yaws mixed in: the signs of zero angles are part of the bytes a log holds."""
    P = np.column_stack([rng.uniform(-1, 1, n), rng.uniform(-1, 1, n), rng.uniform(0.6, 0.66, n)])
    yp = rng.uniform(-3.1, 3.1, n)
    ya = yp + rng.uniform(-0.4, 0.4, n)
    yp[: n // 4] = 0.0
    yp[n // 4: n // 3] = -0.0
    ya[: n // 3: 2] = yp[: n // 3: 2]        # equal yaws: A01 is an exact zero
    off = np.column_stack([rng.uniform(-0.15, 0.15, n), rng.uniform(-0.15, 0.15, n),
                           np.full(n, -0.55)])
    A = P + np.einsum("nij,nj->ni", rot_z(yp), off)
    A[: n // 5, :2] = P[: n // 5, :2]         # ankles under the pelvis
    # ankles right under the hip (as the IK computes the hip): r_x = r_y = 0 exactly, so the
    # ankle roll is a zero whose sign comes from sin(-0.0)
    k = slice(n // 5, n // 4)
    ya[k] = yp[k]
    cp, sp = np.cos(yp[k]), np.sin(yp[k])
    hx, hy, _ = leg.hip
    A[k, 0] = P[k, 0] + (cp * hx + -sp * hy)
    A[k, 1] = P[k, 1] + (sp * hx + cp * hy)
    return P, yp, A, ya


@pytest.mark.parametrize("side", ["left", "right"])
def test_yaw_only_ik_is_the_general_solution_bit_for_bit(side):
    from hubowalk.kinematics import leg_ik_yaw

    leg = MODEL.legs[side]
    P, yp, A, ya = yaw_only_poses(np.random.default_rng(11), 4000, leg)
    general = leg_ik(leg, P, rot_z(yp), A, rot_z(ya))
    fast = leg_ik_yaw(leg, P, yp, A, ya)
    # the same float64 bits, signs of zero included
    np.testing.assert_array_equal(fast.q.view(np.int64), general.q.view(np.int64))
    np.testing.assert_array_equal(fast.excess.view(np.int64), general.excess.view(np.int64))
    # and, independently, Pinocchio puts the ankle at the asked pose
    for k in np.flatnonzero(fast.reachable)[::200]:
        p_pin, R_pin = pinocchio_ankle(side, P[k], rot_z([yp[k]])[0], fast.q[k])
        assert np.max(np.abs(p_pin - A[k])) < 1e-9
        assert np.max(np.abs(R_pin - rot_z([ya[k]])[0])) < 1e-9


@pytest.mark.parametrize("side", ["left", "right"])
def test_yaw_only_ik_tick_is_the_general_tick_bit_for_bit(side):
    """The online loop's yaw-only IK tick against the general one fed the rotations as the
    loop built them (``-sin`` above the diagonal, literal zeros and one): the same bits,
    signs of zero included, on planner-like poses with exact zeros and equal yaws."""
    import math

    from hubowalk.kinematics import leg_ik_tick, leg_ik_tick_yaw, yaw_tick_constants

    leg = MODEL.legs[side]
    k_leg = yaw_tick_constants(leg)
    P, yp, A, ya = yaw_only_poses(np.random.default_rng(12), 4000, leg)
    general, fast = np.empty((len(P), 6)), np.empty((len(P), 6))
    ex_g, ex_f = np.empty(len(P)), np.empty(len(P))
    z_row = (0.0, 0.0, 1.0)
    for k, (p, y1, a, y2) in enumerate(zip(P.tolist(), yp.tolist(), A.tolist(), ya.tolist())):
        cp, sp, ca, sa = math.cos(y1), math.sin(y1), math.cos(y2), math.sin(y2)
        ex_g[k] = leg_ik_tick(leg, tuple(p), ((cp, -sp, 0.0), (sp, cp, 0.0), z_row), tuple(a),
                              ((ca, -sa, 0.0), (sa, ca, 0.0), z_row), general[k])
        ex_f[k] = leg_ik_tick_yaw(k_leg, *p, cp, sp, *a, ca, sa, fast[k])
    assert (fast == 0.0).any() and (np.signbit(fast) & (fast == 0.0)).any()  # zeros of both signs
    np.testing.assert_array_equal(fast.view(np.int64), general.view(np.int64))
    np.testing.assert_array_equal(ex_f.view(np.int64), ex_g.view(np.int64))
