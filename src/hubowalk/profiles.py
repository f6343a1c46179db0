"""The closed-form profiles of the paper, as coefficient vectors over one basis.

Every trajectory piece hubowalk generates is, on its interval ``[t_a, t_a + d]``, a linear
combination of six functions of the piece's own normalised time ``u = (t - t_a) / d``::

    B(u) = [1, u, u**2, u**3, sin(omega u), cos(omega u)]        # shape (6,)

``omega`` is the piece's frequency: a swing lasts ``T`` and a piece of it covers the fraction
``w = d / T``, so its cycloid terms ``sin(2 pi tau)`` with ``tau = tau_a + w u`` have
``omega = 2 pi w`` (:func:`restrict` rewrites a whole-swing profile for one piece of it).
The paper's cycloid (eq. 1), its cubic polynomials (eqs. 2 and 4), the swing lift and any
rotation of them into the world frame all stay in this span, so a whole walk is a table of
coefficients (pieces x channels x 6) that numpy evaluates in one gather and one product, and
that the online path evaluates one piece at a time with no allocation. Each piece's cubic is
in its own ``u`` in [0, 1], so short pieces stay well conditioned.
"""

from __future__ import annotations

import math

import numpy as np

TWO_PI = 2.0 * math.pi
NBASIS = 6


def basis(u: np.ndarray, omega: np.ndarray | float = TWO_PI) -> np.ndarray:
    """B(u) for arrays of normalised times and frequencies: shapes (N,), (N,) -> (N, 6)."""
    u = np.asarray(u, dtype=float)
    out = np.empty(u.shape + (NBASIS,))
    out[..., 0] = 1.0
    out[..., 1] = u
    np.multiply(u, u, out=out[..., 2])
    np.multiply(out[..., 2], u, out=out[..., 3])
    w = np.multiply(omega, u)
    np.sin(w, out=out[..., 4])
    np.cos(w, out=out[..., 5])
    return out


def basis_rate(u: np.ndarray, omega: np.ndarray | float = TWO_PI) -> np.ndarray:
    """dB/du for arrays of normalised times and frequencies: (N,), (N,) -> (N, 6).

    Divide by the piece's duration ``d`` to get the time derivative.
    """
    u = np.asarray(u, dtype=float)
    omega = np.broadcast_to(np.asarray(omega, dtype=float), u.shape)
    out = np.empty(u.shape + (NBASIS,))
    out[..., 0] = 0.0
    out[..., 1] = 1.0
    np.multiply(u, 2.0, out=out[..., 2])
    np.multiply(u, u, out=out[..., 3])
    out[..., 3] *= 3.0
    w = omega * u
    np.cos(w, out=out[..., 4])
    out[..., 4] *= omega
    np.sin(w, out=out[..., 5])
    out[..., 5] *= -omega
    return out


def basis_accel(u: np.ndarray, omega: np.ndarray | float = TWO_PI) -> np.ndarray:
    """d2B/du2 for arrays of normalised times and frequencies: (N,), (N,) -> (N, 6).

    Divide by the piece's duration squared to get the second time derivative.
    """
    u = np.asarray(u, dtype=float)
    omega = np.broadcast_to(np.asarray(omega, dtype=float), u.shape)
    out = np.zeros(u.shape + (NBASIS,))
    out[..., 2] = 2.0
    out[..., 3] = 6.0 * u
    w = omega * u
    out[..., 4] = -omega * omega * np.sin(w)
    out[..., 5] = -omega * omega * np.cos(w)
    return out


def end_state(coef: np.ndarray, duration: float, omega: float = TWO_PI,
              u: float = 1.0) -> tuple[float, float, float]:
    """Value, time derivative and second time derivative of one profile (6,) at ``u``."""
    w = omega * u
    sw, cw = math.sin(w), math.cos(w)
    c0, c1, c2, c3, cs, cc = coef
    p = c0 + u * (c1 + u * (c2 + u * c3)) + cs * sw + cc * cw
    v = (c1 + u * (2.0 * c2 + 3.0 * c3 * u) + omega * (cs * cw - cc * sw)) / duration
    a = (2.0 * c2 + 6.0 * c3 * u - omega * omega * (cs * sw + cc * cw)) / duration ** 2
    return p, v, a


#: the frequency of the sinusoid in :func:`hermite6` pieces (half a period over the piece)
BLEND_OMEGA = math.pi


def _blend_inverse(omega: float) -> np.ndarray:
    # rows: value, rate, curvature (per unit u) at u = 0 and u = 1, of the six basis functions
    B = np.stack([basis(np.array([0.0, 1.0]), omega), basis_rate(np.array([0.0, 1.0]), omega),
                  basis_accel(np.array([0.0, 1.0]), omega)], axis=1)   # (2, 3, 6)
    return np.linalg.inv(B.reshape(6, 6))


_BLEND_INV = _blend_inverse(BLEND_OMEGA)


def hermite6(p_a: float, v_a: float, a_a: float, p_b: float, v_b: float, a_b: float,
             duration: float) -> np.ndarray:
    """The profile in the span of B(u) (frequency :data:`BLEND_OMEGA`) with given value,
    velocity and acceleration at both ends of ``duration`` seconds: coefficients (6,).

    Six conditions fix the six coefficients (a 6 x 6 system, inverted once): the piece joins
    what comes before and after it C2. hubowalk uses it only where the paper gives no
    formula: the double support and the start and stop phases of the balanced pelvis mode.
    """
    if not duration > 0.0:
        raise ValueError("hermite6 interval must have positive length")
    d = duration
    # relative to p_a (the constant is exact), in the inverse's row order (value, rate,
    # curvature at u = 0, then at u = 1)
    rhs = np.array([0.0, v_a * d, a_a * d * d, p_b - p_a, v_b * d, a_b * d * d])
    c = _BLEND_INV @ rhs
    c[0] += p_a
    return c


def constant(value: float) -> np.ndarray:
    """The constant ``value``: coefficients (6,)."""
    c = np.zeros(NBASIS)
    c[0] = value
    return c


def cycloid(p0: float, p1: float) -> np.ndarray:
    """Cycloid from ``p0`` at tau = 0 to ``p1`` at tau = 1, paper eq. (1)::

        p(tau) = (p1 - p0) * (tau - sin(2 pi tau) / (2 pi)) + p0

    With ``p0 = -b`` and ``p1 = f`` this is eq. (1) exactly. Its velocity,
    ``(p1 - p0) (1 - cos 2 pi tau) / T``, is the paper's "1 - cos" profile: zero at both ends.
    """
    d = p1 - p0
    c = np.zeros(NBASIS)
    c[0] = p0
    c[1] = d
    c[4] = -d / TWO_PI
    return c


def lift(height: float) -> np.ndarray:
    """Swing lift ``height * (1 - cos 2 pi tau) / 2``: zero value and zero velocity at both
    ends, ``height`` at mid-swing (the paper leaves the z axis open; docs/paper.md)."""
    c = np.zeros(NBASIS)
    c[0] = 0.5 * height
    c[5] = -0.5 * height
    return c


def linear(p0: float, rate: float) -> np.ndarray:
    """``p0 + rate * tau``: a straight line (rate is per unit tau)."""
    c = np.zeros(NBASIS)
    c[0] = p0
    c[1] = rate
    return c


def hermite(p_a: float, p_b: float, v_a: float, v_b: float, duration: float) -> np.ndarray:
    """The cubic in ``u`` in [0, 1] from ``p_a`` to ``p_b`` with time derivatives ``v_a`` and
    ``v_b`` (per second) over ``duration`` seconds: coefficients (6,).

    This is the 3rd-order polynomial of the paper's eqs. (2) and (4): four boundary
    conditions, positions and velocities at both ends, fix its four coefficients::

        p(u) = a0 + a1 u + a2 u^2 + a3 u^3,   d = duration
        a0 = p_a,  a1 = d v_a,  a2 = 3 (p_b - p_a) - d (2 v_a + v_b),
        a3 = -2 (p_b - p_a) + d (v_a + v_b)
    """
    if not duration > 0.0:
        raise ValueError("hermite interval must have positive length")
    d = duration
    dp = p_b - p_a
    c = np.zeros(NBASIS)
    c[0] = p_a
    c[1] = d * v_a
    c[2] = 3.0 * dp - d * (2.0 * v_a + v_b)
    c[3] = -2.0 * dp + d * (v_a + v_b)
    return c


def restrict(coef: np.ndarray, tau_a: float, w: float, omega: float = TWO_PI) -> np.ndarray:
    """Rewrite a profile given over a whole swing (in ``tau``, frequency ``omega``, 2 pi by
    default) for the piece ``tau = tau_a + w u``, u in [0, 1], whose frequency is
    ``omega w``.

    Polynomial part: ``sum c_k (tau_a + w u)^k`` expanded in powers of u (``w <= 1``: no
    amplification). Trigonometric part: ``sin(2 pi tau) = sin(omega u) cos(phi) +
    cos(omega u) sin(phi)`` and ``cos(2 pi tau) = cos(omega u) cos(phi) - sin(omega u)
    sin(phi)``, ``phi = omega tau_a`` (written for omega = 2 pi).
    """
    return np.array(restrict_values(coef.tolist(), tau_a, w, omega))


def restrict_values(coef: "list[float]", tau_a: float, w: float,
                    omega: float = TWO_PI) -> list[float]:
    """:func:`restrict` on Python floats: ``coef`` and the result as lists of six. The
    same IEEE operations as on numpy scalars or arrays of six (so the same bits), at a
    fraction of the cost: a swing's assembly restricts a few dozen profiles."""
    c0, c1, c2, c3, cs, cc = coef
    s = float(tau_a)
    w = float(w)
    phi = omega * s
    cp, sp = math.cos(phi), math.sin(phi)
    return [c0 + c1 * s + c2 * s * s + c3 * s * s * s,
            w * (c1 + 2.0 * c2 * s + 3.0 * c3 * s * s),
            w * w * (c2 + 3.0 * c3 * s),
            w * w * w * c3,
            cs * cp - cc * sp,
            cs * sp + cc * cp]


def evaluate(coef: np.ndarray, u: float, omega: float = TWO_PI) -> float:
    """Scalar value of one coefficient vector (6,) at u (for tests and tools)."""
    w = omega * u
    return float(coef[0] + u * (coef[1] + u * (coef[2] + u * coef[3]))
                 + coef[4] * math.sin(w) + coef[5] * math.cos(w))
