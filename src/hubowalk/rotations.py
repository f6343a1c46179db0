"""Rotations, in one place: elementary rotation matrices, quaternions (w, x, y, z) to and from
roll, pitch, yaw (R = Rz(yaw) Ry(pitch) Rx(roll)), their product, and the tilt, for the
per-tick path (scalars) and the batch paths (arrays)."""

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


def yaw_quaternion(yaw: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(z, w) of the quaternions of rotations by ``yaw`` (N,) about Z."""
    return np.sin(0.5 * yaw), np.cos(0.5 * yaw)


def rpy_quat_wxyz(roll, pitch, yaw) -> np.ndarray:
    """Quaternions (..., 4) (w, x, y, z) of R = Rz(yaw) Ry(pitch) Rx(roll)::

        w = cr cp cy + sr sp sy      x = sr cp cy - cr sp sy
        y = cr sp cy + sr cp sy      z = cr cp sy - sr sp cy

    with c., s. the cosines and sines of the half angles."""
    cr, sr = np.cos(np.multiply(roll, 0.5)), np.sin(np.multiply(roll, 0.5))
    cp, sp = np.cos(np.multiply(pitch, 0.5)), np.sin(np.multiply(pitch, 0.5))
    cy, sy = np.cos(np.multiply(yaw, 0.5)), np.sin(np.multiply(yaw, 0.5))
    return np.stack([cr * cp * cy + sr * sp * sy, sr * cp * cy - cr * sp * sy,
                     cr * sp * cy + sr * cp * sy, cr * cp * sy - sr * sp * cy], axis=-1)


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product of (..., 4) quaternions (w, x, y, z)."""
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def rot_x(a: np.ndarray) -> np.ndarray:
    """Rotations about X: (N,) -> (N, 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 0, 0] = 1.0
    R[..., 1, 1], R[..., 1, 2] = c, -s
    R[..., 2, 1], R[..., 2, 2] = s, c
    return R


def rot_y(a: np.ndarray) -> np.ndarray:
    """Rotations about Y: (N,) -> (N, 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 1, 1] = 1.0
    R[..., 0, 0], R[..., 0, 2] = c, s
    R[..., 2, 0], R[..., 2, 2] = -s, c
    return R


def rot_z(a: np.ndarray) -> np.ndarray:
    """Rotations about Z: (N,) -> (N, 3, 3)."""
    a = np.asarray(a, dtype=float)
    c, s = np.cos(a), np.sin(a)
    R = np.zeros(a.shape + (3, 3))
    R[..., 2, 2] = 1.0
    R[..., 0, 0], R[..., 0, 1] = c, -s
    R[..., 1, 0], R[..., 1, 1] = s, c
    return R
