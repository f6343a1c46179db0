"""The generator against the paper's equations, written out here independently.

For an interior step with zero double support the output must be the paper's exactly:
swing ankle x is eq. (1); pelvis x is eq. (2) with its boundary conditions, split at t0 when
b f > 0; pelvis y is eq. (4); ankle y is a cycloid; the swing lifts the foot by ``lift``.
"""

import math

import numpy as np
import pytest
from conftest import PLANS

from hubowalk.crossing import crossing_phase
from hubowalk.gait import LEFT, PELVIS, RIGHT, generate
from hubowalk.plan import Plan, Step, load_plan

RATE = 2000.0


def eq1(b, f, tau):
    """Eq. (1): Ank(t) = (b+f)(tau - sin(2 pi tau)/(2 pi)) - b."""
    return (b + f) * (tau - np.sin(2 * np.pi * tau) / (2 * np.pi)) - b


def paper_cubic(tau_a, p_a, v_a, tau_b, p_b, v_b, T):
    """The cubic a3 tau^3 + a2 tau^2 + a1 tau + a0 of eqs. (2)/(4) through the boundary
    conditions (positions, and velocities per second with dtau/dt = 1/T), solved as the
    paper says: four conditions, four coefficients."""
    A = np.array([[tau_a ** 3, tau_a ** 2, tau_a, 1.0],
                  [tau_b ** 3, tau_b ** 2, tau_b, 1.0],
                  [3 * tau_a ** 2 / T, 2 * tau_a / T, 1 / T, 0.0],
                  [3 * tau_b ** 2 / T, 2 * tau_b / T, 1 / T, 0.0]])
    a = np.linalg.solve(A, [p_a, p_b, v_a, v_b])
    return lambda tau: ((a[0] * tau + a[1]) * tau + a[2]) * tau + a[3]


def swing_samples(traj, record):
    m = (traj.t >= record.t1) & (traj.t <= record.t2)
    tau = (traj.t[m] - record.t1) / (record.t2 - record.t1)
    return m, tau


def legs(record):
    swing = LEFT if record.swing == "left" else RIGHT
    support = RIGHT if record.swing == "left" else LEFT
    return swing, support


@pytest.mark.parametrize("index", [1, 2])
def test_fig5_steps_are_eqs_1_and_2_split_at_t0(index):
    plan = load_plan(PLANS / "fig5_crossing.yaml")
    traj = generate(plan, rate=RATE)
    r = traj.steps[index]
    b, f = [(0.1, 0.4), (0.4, 0.2)][index - 1]    # the figure's b1, f1, b2, f2
    assert (r.b, r.f) == pytest.approx((b, f), abs=1e-12)
    st = r.step
    assert st.dsp_ratio == 0.0
    T = r.t2 - r.t1
    tau0 = crossing_phase(b, f)
    assert r.t0 == pytest.approx(r.t1 + tau0 * T, abs=1e-9)
    m, tau = swing_samples(traj, r)
    sw, sup = legs(r)
    sx = traj.pos[m, sup]                          # the support ankle stands still
    assert np.ptp(sx) < 1e-12
    ank = traj.pos[m, sw] - sx
    np.testing.assert_allclose(ank, eq1(b, f, tau), atol=1e-9)
    # eq. (2), the t0 case: P(t1) = -b/2, P(t0) = 0, P(t2) = f/2; P' = alpha b, beta|f-b|,
    # alpha f
    first = paper_cubic(0.0, -b / 2, st.alpha * b, tau0, 0.0, st.beta * abs(f - b), T)
    second = paper_cubic(tau0, 0.0, st.beta * abs(f - b), 1.0, f / 2, st.alpha * f, T)
    expected = np.where(tau <= tau0, first(tau), second(tau))
    np.testing.assert_allclose(traj.pos[m, PELVIS] - sx, expected, atol=1e-9)
    # the pelvis is over the support ankle exactly when the swing ankle passes it
    assert eq1(b, f, tau0) == pytest.approx(0.0, abs=1e-12)


def test_noncrossing_step_is_one_cubic_of_eq2():
    plan = load_plan(PLANS / "fig6_noncrossing.yaml")
    traj = generate(plan, rate=RATE)
    r = traj.steps[2]
    b, f = 0.2, -0.1
    assert (r.b, r.f, r.t0) == (pytest.approx(b), pytest.approx(f), None)
    st, T = r.step, r.t2 - r.t1
    m, tau = swing_samples(traj, r)
    sw, sup = legs(r)
    sx = traj.pos[m, sup]
    np.testing.assert_allclose(traj.pos[m, sw] - sx, eq1(b, f, tau), atol=1e-9)
    cubic = paper_cubic(0.0, -b / 2, st.alpha * b, 1.0, f / 2, st.alpha * f, T)
    np.testing.assert_allclose(traj.pos[m, PELVIS] - sx, cubic(tau), atol=1e-9)


def test_marking_time_sway_is_eq4():
    step = Step(period=0.85, dsp_ratio=0.0, sway=0.06, stride=0.0)
    traj = generate(Plan(steps=(step,) * 6), rate=RATE)
    a1, Sy = step.sway_velocity, step.sway
    for r in traj.steps[1:5]:
        m, tau = swing_samples(traj, r)
        T = r.t2 - r.t1
        toward = 1.0 if r.swing == "right" else -1.0     # toward the support foot (+y: left)
        centre = 0.5 * (traj.pos[m, LEFT + 1] + traj.pos[m, RIGHT + 1])
        up = paper_cubic(0.0, 0.0, toward * a1, 0.5, toward * Sy, 0.0, T)
        down = paper_cubic(0.5, toward * Sy, 0.0, 1.0, 0.0, -toward * a1, T)
        expected = np.where(tau <= 0.5, up(tau), down(tau))
        np.testing.assert_allclose(traj.pos[m, PELVIS + 1] - centre, expected, atol=1e-9)


def test_side_step_ankle_y_is_a_cycloid_and_the_sway_rides_on_the_centre_line():
    step = Step(period=0.9, dsp_ratio=0.0, side=0.08)
    plan = Plan(steps=(step, Step(period=0.9, dsp_ratio=0.0), step, Step(period=0.9,
                                                                           dsp_ratio=0.0)),
                first_swing="left")
    traj = generate(plan, rate=RATE)
    r = traj.steps[2]                       # an interior step that widens the stance
    m, tau = swing_samples(traj, r)
    sw, sup = legs(r)
    y0, y1 = traj.pos[m, sw + 1][0], r.landing[1]
    assert y1 - traj.pos[m, sup + 1][0] == pytest.approx(0.177 + 0.08)
    cyc = y0 + (y1 - y0) * (tau - np.sin(2 * np.pi * tau) / (2 * np.pi))
    np.testing.assert_allclose(traj.pos[m, sw + 1], cyc, atol=1e-9)


def test_swing_lift_reaches_lift_at_mid_swing_with_zero_speed_at_both_ends():
    plan = Plan(steps=(Step(stride=0.1, lift=0.04),) * 4)
    traj = generate(plan, rate=RATE)
    for r in traj.steps:
        sw, _ = legs(r)
        m, tau = swing_samples(traj, r)
        z = traj.pos[m, sw + 2] - 0.083
        np.testing.assert_allclose(z, 0.04 * (1 - np.cos(2 * np.pi * tau)) / 2, atol=1e-12)
        # zero vertical speed at lift-off and landing, exactly there (closed form)
        _, v = traj.pieces.evaluate(np.array([r.t1 + 1e-12, r.t2 - 1e-12]))
        assert np.max(np.abs(v[:, sw + 2])) < 1e-9
        _, v_mid = traj.pieces.evaluate(np.array([0.5 * (r.t1 + r.t2)]))
        assert abs(v_mid[0, sw + 2]) < 1e-9          # the top of the lift
        assert np.max(z) == pytest.approx(0.04, abs=1e-6)


def test_paper_crossing_option_uses_eq3():
    plan = Plan(steps=(Step(stride=0.1), Step(stride=0.4), Step()), crossing="paper")
    traj = generate(plan)
    r = traj.steps[1]
    T = r.t2 - r.t1
    x = 2 * 0.1 / 0.5 - 1
    tau3 = math.acos(1 - 2 * math.sqrt(1 - x * x)) / (2 * math.pi)   # eq. (3) as printed
    assert r.t0 == pytest.approx(r.t1 + tau3 * T, abs=1e-12)
