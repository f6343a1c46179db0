"""The sensors' torso attitude is the rotations module's, bit for bit: roll, pitch, yaw and
tilt of the free joint's quaternion as :func:`hubowalk.rotations.quat_rpy` and
:func:`~hubowalk.rotations.quat_tilt` give them, on random orientations and at the edges of
the clamps (pitch at +-90 degrees, where rounding puts the asin's argument past 1)."""

import mujoco
import numpy as np

from hubowalk.model import RobotModel
from hubowalk.plan import Plan, Step
from hubowalk.rotations import quat_rpy, quat_tilt
from hubowalk.sensing import Reading
from hubowalk.simulate import Simulator

MODEL = RobotModel.load()


def bits(*xs: float) -> list[int]:
    return np.array(xs, dtype=float).view(np.int64).tolist()


def test_read_attitude_is_quat_rpy_and_quat_tilt_bit_for_bit():
    sim = Simulator(Plan(steps=(Step(),)), MODEL)
    m, d = sim.mj, sim.data
    rng = np.random.default_rng(4)
    quats = list(rng.normal(size=(300, 4)))
    h = np.sqrt(0.5)
    # pitch +-90 degrees (2 (w y - z x) rounds to just over 1), and the identity, signed
    quats += [np.array([h, 0.0, h, 0.0]), np.array([h, 0.0, -h, 0.0]),
              np.array([0.5, 0.5, 0.5, -0.5]), np.array([1.0, 0.0, 0.0, 0.0]),
              np.array([1.0, -0.0, -0.0, -0.0])]
    reading = Reading()
    seen_clamp = False
    for q in quats:
        q = q / np.linalg.norm(q) if np.linalg.norm(q) != 1.0 else q
        d.qpos[3:7] = q
        mujoco.mj_kinematics(m, d)
        sim.sensors.read(d, reading)
        w, x, y, z = d.qpos[3:7].tolist()
        seen_clamp |= abs(2 * (w * y - z * x)) >= 1.0
        assert bits(reading.roll, reading.pitch, reading.yaw) == bits(*quat_rpy(w, x, y, z))
        assert bits(reading.tilt) == bits(quat_tilt(x, y))
    assert seen_clamp
