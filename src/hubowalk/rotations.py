"""Rotations, in one place: quaternions (w, x, y, z) to roll, pitch, yaw and tilt, and yaw
quaternions, for the per-tick path (scalars) and the batch paths (arrays)."""

from __future__ import annotations

import math

import numpy as np


def quat_rpy(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad, Z-Y-X convention, R = Rz(yaw) Ry(pitch) Rx(roll)) of a unit
    quaternion::

        roll  = atan2(2 (w x + y z), 1 - 2 (x^2 + y^2))
        pitch = asin(2 (w y - z x))
        yaw   = atan2(2 (w z + x y), 1 - 2 (y^2 + z^2))
    """
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


def quat_tilt(x: float, y: float) -> float:
    """The angle (rad) between a body's Z axis and the world's Z, from the x and y parts of
    its unit quaternion: ``tilt = 2 asin(sqrt(x^2 + y^2))``."""
    return 2.0 * math.asin(min(1.0, math.hypot(x, y)))


def yaw_quat_wxyz(yaw: np.ndarray) -> np.ndarray:
    """(N,) yaw -> (N, 4) quaternions (w, x, y, z) about Z."""
    q = np.zeros((len(yaw), 4))
    q[:, 0] = np.cos(0.5 * yaw)
    q[:, 3] = np.sin(0.5 * yaw)
    return q
