"""Closed-form leg kinematics: pelvis and ankle poses to the six joint angles, and back.

The leg (:class:`~hubowalk.model.LegGeometry`) is, from the pelvis::

    T_ankle = T_pelvis . Trans(hip) . Rz(q1) Rx(q2) Ry(q3) . Trans(0, 0, -thigh) . Ry(q4)
              . Trans(0, 0, -shank) . Ry(q5) Rx(q6)

(hip yaw, roll, pitch meeting at the hip centre; knee; ankle pitch and roll meeting at the
ankle point). Inverse kinematics, with ``r = R_ankle^T (p_hip - p_ankle)`` the hip seen from
the ankle frame and ``C = |r|``::

    q4 = acos((C^2 - thigh^2 - shank^2) / (2 thigh shank))            (>= 0: the knee bends forward)
    q6 = atan2(r_y, r_z)
    q5 = atan2(-r_x, sqrt(r_y^2 + r_z^2)) - atan2(thigh sin q4, thigh cos q4 + shank)
    Rz(q1) Rx(q2) Ry(q3) = R_pelvis^T R_ankle Rx(-q6) Ry(-q4 - q5) =: M
    q1 = atan2(-M01, M11),  q2 = atan2(M21, hypot(M01, M11)),  q3 = atan2(-M20, M22)

Every function is vectorized over a leading axis of N poses. A straight knee (C = reach) is
the boundary of the domain, not a division by zero: ``acos`` of 1 is 0 and nothing divides by
``sin q4``. Beyond the reach (C > thigh + shank) the pose is unreachable: :func:`leg_ik`
reports by how much rather than guessing.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from math import acos, atan2, cos, sin, sqrt

import numpy as np

from .model import LegGeometry
from .rotations import rot_x, rot_y, rot_z


@dataclass(frozen=True)
class LegSolution:
    """Joint angles (N, 6) in the order hip yaw, roll, pitch, knee, ankle pitch, roll, and
    ``excess`` (N,): how far the hip-ankle distance is beyond the leg's reach (m; <= 0 when
    reachable)."""

    q: np.ndarray
    excess: np.ndarray

    @property
    def reachable(self) -> np.ndarray:
        return self.excess <= 1e-12


def leg_ik(leg: LegGeometry, pelvis_pos: np.ndarray, pelvis_rot: np.ndarray,
           ankle_pos: np.ndarray, ankle_rot: np.ndarray) -> LegSolution:
    """Joint angles of one leg for N pelvis and ankle poses.

    Args:
        pelvis_pos, ankle_pos: (N, 3) positions in the world.
        pelvis_rot, ankle_rot: (N, 3, 3) orientations in the world.

    Unreachable poses get the straight-leg solution pointing at the ankle, and their
    ``excess`` says by how much they are out of reach.
    """
    L1, L2 = leg.thigh, leg.shank
    hip = pelvis_pos + np.einsum("nij,j->ni", pelvis_rot, np.asarray(leg.hip))    # (N, 3)
    r = np.einsum("nji,nj->ni", ankle_rot, hip - ankle_pos)                        # R^T (h - a)
    C = np.linalg.norm(r, axis=1)
    excess = C - (L1 + L2)
    cos4 = (C * C - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    q4 = np.arccos(np.clip(cos4, -1.0, 1.0))
    q6 = np.arctan2(r[:, 1], r[:, 2])
    q5 = np.arctan2(-r[:, 0], np.hypot(r[:, 1], r[:, 2])) \
        - np.arctan2(L1 * np.sin(q4), L1 * np.cos(q4) + L2)
    # M = R_p^T R_a Rx(-q6) Ry(-(q4 + q5))
    M = np.einsum("nji,njk->nik", pelvis_rot, ankle_rot) @ rot_x(-q6) @ rot_y(-(q4 + q5))
    q1 = np.arctan2(-M[:, 0, 1], M[:, 1, 1])
    q2 = np.arctan2(M[:, 2, 1], np.hypot(M[:, 0, 1], M[:, 1, 1]))
    q3 = np.arctan2(-M[:, 2, 0], M[:, 2, 2])
    return LegSolution(np.stack([q1, q2, q3, q4, q5, q6], axis=1), excess)


def leg_ik_yaw(leg: LegGeometry, pelvis_pos: np.ndarray, pelvis_yaw: np.ndarray,
               ankle_pos: np.ndarray, ankle_yaw: np.ndarray) -> LegSolution:
    """:func:`leg_ik` for a pelvis and an ankle turned about the vertical only (what the
    planner gives: ``R_pelvis = Rz(yaw_p)``, ``R_ankle = Rz(yaw_a)``), in component
    arithmetic.

    Args:
        pelvis_pos, ankle_pos: (N, 3) positions in the world.
        pelvis_yaw, ankle_yaw: (N,) yaws (rad).

    The same closed form, with the products by the rotations' zeros and ones left out::

        hip = p_pelvis + Rz(yaw_p) hip_offset,  w = hip - p_ankle
        r = Rz(yaw_a)^T w = (ca wx + sa wy, -sa wx + ca wy, wz)
        A = Rz(yaw_p)^T Rz(yaw_a),  M = A Rx(-q6) Ry(-(q4 + q5)):
        M01 = A01 cos(-q6),  M11 = A11 cos(-q6),  M21 = sin(-q6),
        M20 = -cos(-q6) sin(b),  M22 = cos(-q6) cos(b),  b = -(q4 + q5)

    Every sum left has at most two nonzero terms, added in :func:`leg_ik`'s order, so the
    angles are the same numbers (the tests compare them); 3-4x faster, no (N, 3, 3) arrays.
    """
    L1, L2 = leg.thigh, leg.shank
    hx, hy, hz = (float(v) for v in leg.hip)
    cp, sp = np.cos(pelvis_yaw), np.sin(pelvis_yaw)                                # (N,)
    ca, sa = np.cos(ankle_yaw), np.sin(ankle_yaw)
    wx = pelvis_pos[:, 0] + (cp * hx + -sp * hy) - ankle_pos[:, 0]
    wy = pelvis_pos[:, 1] + (sp * hx + cp * hy) - ankle_pos[:, 1]
    wz = pelvis_pos[:, 2] + hz - ankle_pos[:, 2]
    rx = ca * wx + sa * wy
    ry = -sa * wx + ca * wy
    rz = wz
    C = np.sqrt(rx * rx + ry * ry + rz * rz)
    excess = C - (L1 + L2)
    cos4 = (C * C - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    q4 = np.arccos(np.clip(cos4, -1.0, 1.0))
    q6 = np.arctan2(ry, rz)
    q5 = np.arctan2(-rx, np.hypot(ry, rz)) - np.arctan2(L1 * np.sin(q4), L1 * np.cos(q4) + L2)
    A01 = cp * -sa + sp * ca + 0.0
    A11 = -sp * -sa + cp * ca + 0.0
    cx, sx = np.cos(-q6), np.sin(-q6)
    b = -(q4 + q5)
    cb, sb = np.cos(b), np.sin(b)
    # + 0.0: the general product adds the zeros of the rotations too, which turns a -0.0
    # into 0.0 (the sign of a zero angle would differ otherwise)
    M01, M11, M21 = A01 * cx + 0.0, A11 * cx + 0.0, sx + 0.0
    M20, M22 = cx * -sb + 0.0, cx * cb + 0.0
    q1 = np.arctan2(-M01, M11)
    q2 = np.arctan2(M21, np.hypot(M01, M11))
    q3 = np.arctan2(-M20, M22)
    return LegSolution(np.stack([q1, q2, q3, q4, q5, q6], axis=1), excess)


def leg_fk(leg: LegGeometry, pelvis_pos: np.ndarray, pelvis_rot: np.ndarray,
           q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Ankle point position (N, 3) and orientation (N, 3, 3) from N sets of six joint angles."""
    q = np.asarray(q, dtype=float)
    R_hip = pelvis_rot @ rot_z(q[:, 0]) @ rot_x(q[:, 1]) @ rot_y(q[:, 2])
    hip = pelvis_pos + np.einsum("nij,j->ni", pelvis_rot, np.asarray(leg.hip))
    knee = hip + R_hip[:, :, 2] * -leg.thigh
    R_knee = R_hip @ rot_y(q[:, 3])
    ankle = knee + R_knee[:, :, 2] * -leg.shank
    R_ankle = R_knee @ rot_y(q[:, 4]) @ rot_x(q[:, 5])
    return ankle, R_ankle


def limit_violation(leg: LegGeometry, q: np.ndarray) -> np.ndarray:
    """How far each joint is past its limits (N, 6), radians; 0 inside."""
    lo, hi = np.asarray(leg.lower), np.asarray(leg.upper)
    return np.maximum(lo - q, 0.0) + np.maximum(q - hi, 0.0)


def leg_ik_tick(leg: LegGeometry, pelvis_pos, pelvis_rot, ankle_pos, ankle_rot,
                out: np.ndarray | list[float]) -> float:
    """The same closed form as :func:`leg_ik` for one pose, in scalar arithmetic (the online
    path: no temporary arrays). Writes the six angles into ``out`` (6,; an array or a list of
    floats) and returns the excess over the leg's reach (m).

    ``pelvis_rot`` and ``ankle_rot`` are 3x3 (nested sequences or arrays); positions (3,).
    """
    acos, atan2, cos, sin, sqrt = math.acos, math.atan2, math.cos, math.sin, math.sqrt
    L1, L2 = leg.thigh, leg.shank
    # every element once into a local: the arithmetic below is the closed form term by term,
    # in the same order (so the same bits), without a subscript per use
    (p00, p01, p02), (p10, p11, p12), (p20, p21, p22) = pelvis_rot
    (a00, a01, a02), (a10, a11, a12), (a20, a21, a22) = ankle_rot
    px, py, pz = pelvis_pos
    ax, ay, az = ankle_pos
    hx, hy, hz = leg.hip
    # hip in the world, then r = Ra^T (hip - ankle)
    wx = px + p00 * hx + p01 * hy + p02 * hz - ax
    wy = py + p10 * hx + p11 * hy + p12 * hz - ay
    wz = pz + p20 * hx + p21 * hy + p22 * hz - az
    rx = a00 * wx + a10 * wy + a20 * wz
    ry = a01 * wx + a11 * wy + a21 * wz
    rz = a02 * wx + a12 * wy + a22 * wz
    C2 = rx * rx + ry * ry + rz * rz
    C = sqrt(C2)
    c4 = (C2 - L1 * L1 - L2 * L2) / (2.0 * L1 * L2)
    q4 = acos(min(1.0, max(-1.0, c4)))
    q6 = atan2(ry, rz)
    q5 = atan2(-rx, sqrt(ry * ry + rz * rz)) - atan2(L1 * sin(q4), L1 * cos(q4) + L2)
    # M = Rp^T Ra Rx(-q6) Ry(-(q4 + q5)); only M01, M11, M21, M20, M22 are needed
    c6, s6 = cos(q6), sin(q6)
    a = -(q4 + q5)
    ca, sa = cos(a), sin(a)
    # B = Rx(-q6) Ry(a), with Rx(-q6) = [[1, 0, 0], [0, c6, s6], [0, -s6, c6]]
    # B = ((ca, 0, sa), (-s6 sa, c6, s6 ca), (-c6 sa, -s6, c6 ca)), written out
    b00, b01, b02 = ca, 0.0, sa
    b10, b11, b12 = -s6 * sa, c6, s6 * ca
    b20, b21, b22 = -c6 * sa, -s6, c6 * ca
    # N = Ra B (columns N0, N1, N2; the products by b01 = 0 stay: they set the sign of a
    # zero); M = Rp^T N
    n00 = a00 * b00 + a01 * b10 + a02 * b20
    n01 = a10 * b00 + a11 * b10 + a12 * b20
    n02 = a20 * b00 + a21 * b10 + a22 * b20
    n10 = a00 * b01 + a01 * b11 + a02 * b21
    n11 = a10 * b01 + a11 * b11 + a12 * b21
    n12 = a20 * b01 + a21 * b11 + a22 * b21
    n20 = a00 * b02 + a01 * b12 + a02 * b22
    n21 = a10 * b02 + a11 * b12 + a12 * b22
    n22 = a20 * b02 + a21 * b12 + a22 * b22
    M01 = p00 * n10 + p10 * n11 + p20 * n12
    M11 = p01 * n10 + p11 * n11 + p21 * n12
    M21 = p02 * n10 + p12 * n11 + p22 * n12
    M20 = p02 * n00 + p12 * n01 + p22 * n02
    M22 = p02 * n20 + p12 * n21 + p22 * n22
    out[0] = atan2(-M01, M11)
    out[1] = atan2(M21, sqrt(M01 * M01 + M11 * M11))
    out[2] = atan2(-M20, M22)
    out[3] = q4
    out[4] = q5
    out[5] = q6
    return C - (L1 + L2)


def yaw_tick_constants(leg: LegGeometry) -> tuple[float, ...]:
    """The per-leg numbers of :func:`leg_ik_tick_yaw`, once: ``(L1, L2, hx, hy, hz, 0 hx,
    0 hy, 0 hz, L1 L1, L2 L2, 2 L1 L2, L1 + L2)`` (thigh, shank, the hip offset), each the
    double :func:`leg_ik_tick` computes from them every call."""
    L1, L2 = leg.thigh, leg.shank
    hx, hy, hz = (float(v) for v in leg.hip)
    return (L1, L2, hx, hy, hz, 0.0 * hx, 0.0 * hy, 0.0 * hz, L1 * L1, L2 * L2,
            2.0 * L1 * L2, L1 + L2)


def leg_ik_tick_yaw(k: tuple[float, ...], px: float, py: float, pz: float, cp: float,
                    sp: float, ax: float, ay: float, az: float, ca: float, sa: float,
                    out: np.ndarray | list[float]) -> float:
    """:func:`leg_ik_tick` for a pelvis and an ankle turned about the vertical only (the
    online path: ``R_pelvis = Rz(yaw_p)``, ``R_ankle = Rz(yaw_a)``), from the leg's
    :func:`yaw_tick_constants` ``k``, the positions and the cosines and sines of the yaws;
    writes the six angles into ``out`` and returns the excess over the reach (m).

    The same operations on the same doubles as :func:`leg_ik_tick` with the rotations
    ``((cp, -sp, 0), (sp, cp, 0), (0, 0, 1))`` and ``((ca, -sa, 0), (sa, ca, 0), (0, 0, 1))``:
    each element substituted, the products by the ones dropped (``x * 1.0`` is ``x``, bit for
    bit), the products of the leg's constants taken once; a product of a zero and a varying
    number only where it can set the sign of a zero sum (which a log's bytes keep). So the
    same bits for finite inputs (``tests/test_kinematics.py``), without building and
    unpacking two 3x3 tuples.
    """
    L1, L2, hx, hy, hz, zhx, zhy, zhz, L11, L22, L12, reach = k
    nsp, nsa = -sp, -sa
    # A sum with a product of a zero, ``a + 0.0 * y`` (y finite), is ``a`` unless ``a`` is a
    # zero itself, and ``0.0 * x + 0.0 * y + w`` is ``w`` unless ``w`` is a zero: those sums
    # are computed only then, term by term as leg_ik_tick does (the sign of a zero is set
    # there). Every input is finite (a position, a cosine, a sine).
    # hip in the world, then r = Ra^T (hip - ankle)
    wx = px + cp * hx + nsp * hy + zhz - ax
    wy = py + sp * hx + cp * hy + zhz - ay
    wz = pz + zhx + zhy + hz - az
    rx = ca * wx + sa * wy
    if not rx:
        rx = ca * wx + sa * wy + 0.0 * wz
    ry = nsa * wx + ca * wy
    if not ry:
        ry = nsa * wx + ca * wy + 0.0 * wz
    rz = wz if wz else 0.0 * wx + 0.0 * wy + wz
    C2 = rx * rx + ry * ry + rz * rz
    # acos(min(1.0, max(-1.0, c4))) with the clamps as the builtins decide them (ties and NaN
    # included: max(-1.0, nan) is -1.0), written out: a builtin min or max parses its
    # keywords on every call
    c4 = (C2 - L11 - L22) / L12
    c4 = c4 if c4 > -1.0 else -1.0
    q4 = acos(c4 if c4 < 1.0 else 1.0)
    q6 = atan2(ry, rz)
    q5 = atan2(-rx, sqrt(ry * ry + rz * rz)) - atan2(L1 * sin(q4), L1 * cos(q4) + L2)
    c6, s6 = cos(q6), sin(q6)
    a = -(q4 + q5)
    cb, sb = cos(a), sin(a)
    # B = Rx(-q6) Ry(a) as in leg_ik_tick (b00 = cb, b01 = 0, b02 = sb, b11 = c6)
    b10, b12 = -s6 * sb, s6 * cb
    b20, b21, b22 = -c6 * sb, -s6, c6 * cb
    # N = Ra B, M = Rp^T N
    n00 = ca * cb + nsa * b10
    if not n00:
        n00 = ca * cb + nsa * b10 + 0.0 * b20
    n01 = sa * cb + ca * b10
    if not n01:
        n01 = sa * cb + ca * b10 + 0.0 * b20
    n02 = b20 if b20 else 0.0 * cb + 0.0 * b10 + b20
    n10 = nsa * c6
    if not n10:
        n10 = ca * 0.0 + nsa * c6 + 0.0 * b21
    n11 = ca * c6
    if not n11:
        n11 = sa * 0.0 + ca * c6 + 0.0 * b21
    n12 = b21 if b21 else 0.0 * 0.0 + 0.0 * c6 + b21
    n20 = ca * sb + nsa * b12
    if not n20:
        n20 = ca * sb + nsa * b12 + 0.0 * b22
    n21 = sa * sb + ca * b12
    if not n21:
        n21 = sa * sb + ca * b12 + 0.0 * b22
    n22 = b22 if b22 else 0.0 * sb + 0.0 * b12 + b22
    M01 = cp * n10 + sp * n11
    if not M01:
        M01 = cp * n10 + sp * n11 + 0.0 * n12
    M11 = nsp * n10 + cp * n11
    if not M11:
        M11 = nsp * n10 + cp * n11 + 0.0 * n12
    M21 = n12 if n12 else 0.0 * n10 + 0.0 * n11 + n12
    M20 = n02 if n02 else 0.0 * n00 + 0.0 * n01 + n02
    M22 = n22 if n22 else 0.0 * n20 + 0.0 * n21 + n22
    out[0] = atan2(-M01, M11)
    out[1] = atan2(M21, sqrt(M01 * M01 + M11 * M11))
    out[2] = atan2(-M20, M22)
    out[3] = q4
    out[4] = q5
    out[5] = q6
    return sqrt(C2) - reach
