"""The balanced pelvis mode: the speeds the paper leaves free, chosen for the ZMP.

The paper fixes the pelvis *positions* at the knots of each step (eq. (2): midway between the
ankles at t1 and t2, over the support ankle at t0; eq. (4): on the centre line at t1 and t2,
``Sy`` toward the support foot at ``tm`` with zero speed) and leaves the *speeds* to constants
(alpha, beta, alpha_1). ``pelvis: balanced`` keeps the same closed forms (cubic pieces with
those knots, cycloid ankles) and chooses the speeds and the sway so that the whole-body ZMP of
the planned motion stays on the support foot.

**The model** (:class:`BalanceModel`): KHR-3's whole-body ZMP is, to 2 mm rms, a linear
inverted pendulum corrected for the legs: linear in the pelvis position and acceleration
and the swing ankle's position and acceleration, with small quadratic terms along x.

**One swing** (:func:`zmp_spline`): each axis is a chain of cubics (the paper's knots and a
few more), C2 at every knot, from the state handed over at t1 to the steady state at t2
(:func:`steady_x`, :func:`steady_y`: one step repeated; along, the ZMP on the support ankle
at the knots; across, the pendulum's orbit that keeps it there the whole swing); of all such
chains, the one whose modelled ZMP stays nearest the support ankle,
within bounds held at every sample: the ZMP inside the sole, both legs within their reach and
the ankle roll limit (:class:`LegLimits`; :func:`gait.leg_bounds`). The steady states
themselves respect the legs: the sway capped at the swing ankle's roll limit, the speed at
lift-off and landing at the swing leg's reach, the double support's glide at the stance
reach. A step whose model ZMP stays off the sole all the same is refused
(:attr:`BalanceModel.refuse_beyond`, ``gait.InfeasibleStepError``).

**Double support** (``D`` > 0) is where the ZMP goes from one foot to the other: the pelvis
acceleration changes sign there. The paper has no formula for it; the balanced mode joins the
end of one swing to the start of the next with one :func:`profiles.hermite6` piece (value,
velocity and acceleration at both ends), aimed at the next step (:mod:`gait`), so the
pelvis is C2 across it. With ``D = 0`` the ZMP must jump from one sole to the other at
lift-off, so the pelvis acceleration jumps there: the one boundary that cannot be C2.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.linalg.lapack import dposv as _dposv
from scipy.linalg.lapack import dpotrf as _dpotrf
from scipy.linalg.lapack import dtrtrs as _dtrtrs

#: the balanced sway is what puts the ZMP on the support ankle (:func:`steady_y`), held
#: within the range of the ``sway`` key; the step's own ``sway`` is not used
SWAY_RANGE = (0.0, 0.15)

#: a double support this long (s) or longer brings the pelvis to the next step's steady
#: speeds; a shorter one the fraction D / ADAPT_TIME of the way
ADAPT_TIME = 0.25

#: the crossing knot t0 is kept only when both its pieces last this fraction of the swing;
#: nearer the ends one cubic over the swing (a knot a few ms from t1 would need a huge speed)
MIN_KNOT_FRACTION = 0.2


@dataclass(frozen=True)
class BalanceModel:
    """What the balanced mode knows of the robot: a model of its whole-body ZMP in the
    support frame (support ankle at the origin), for the pelvis point ``p`` (its acceleration
    ``p''``) and the swing ankle ``s`` (``s''``; ``z''`` its vertical acceleration)::

        zmp_x = gain_x p - tau2_x p'' + swing_x s + swing_acc_x s'' + lift_acc_x z''
                + quad_xx p^2 + quad_xs p s + quad_ss s^2 + offset_x
        zmp_y = gain_y p - tau2_y p'' + swing_y s + swing_acc_y s''

    The sole, the hips and the ankle roll limit bound what :func:`zmp_spline` may choose
    (:func:`gait.WalkGenerator._balanced_pelvis`).

    The linear inverted pendulum is ``gain = 1``, ``tau2 = z_c / g`` and nothing else; the
    legs make the real robot differ (the support leg tilts and bends, the swing leg is
    carried and thrown forward). The defaults are a least-squares fit of the built-in KHR-3's
    whole-body ZMP (Pinocchio, single supports of five shipped plans in both modes, 150 to
    300 mm strides, 0.65 to 1.6 s periods): rms error 2 mm along and across (11 and 9 mm at
    worst). ``tau2`` comes out at 0.063 s^2, near the pendulum's ``z_c / g`` = 0.066 s^2.
    """

    gain_x: float = 0.8298
    tau2_x: float = 0.0631
    swing_x: float = 0.0906
    swing_acc_x: float = -0.00176
    lift_acc_x: float = -0.00403
    quad_xx: float = 2.360
    quad_xs: float = -0.8344
    quad_ss: float = -0.1118
    offset_x: float = 0.01236
    gain_y: float = 0.8686
    tau2_y: float = 0.0626
    swing_y: float = 0.0775
    swing_acc_y: float = 0.0
    #: KHR-3's sole about its ankle point (m): behind, ahead, half its width
    sole_back: float = 0.081
    sole_front: float = 0.153
    sole_half_width: float = 0.070
    #: how far inside the sole's edges the modelled ZMP is kept (m): the model's worst
    #: error (11 mm) and more
    zmp_margin: float = 0.025
    #: KHR-3's hips, this far across from the pelvis point (m), and its ankle roll limit
    #: (rad, 11 deg) less a margin for the curve between the samples (0.3 deg)
    hip_offset: float = 0.0885
    ankle_roll: float = 0.18675
    #: the legs are kept this much short of their reach (m)
    reach_margin: float = 0.003
    #: a swing whose modelled ZMP, with the legs within their limits, is further than this
    #: (m) past the sole's edge is refused (gait.InfeasibleStepError): the model's worst
    #: error (11 mm) and more, so that a plan it cannot tell is not refused
    refuse_beyond: float = 0.011
    #: the same across, for a swing where the stance changes width (a side step begun or
    #: closed): there the legs are at their ankle roll limits, outside the walks the model
    #: was fitted on, so a ZMP past the edge at all is refused (a 1.2 s step out to a
    #: 257 mm stance modelled 3.7 mm past the edge is 3.0 mm off the sole for Pinocchio)
    refuse_beyond_across: float = 0.0

    @property
    def omega2(self) -> float:
        """The pendulum's ``w^2 = 1 / tau2`` across the walking direction (1/s^2)."""
        return 1.0 / self.tau2_y


@dataclass(frozen=True)
class SteadyX:
    """Steady walking along x~ with stride ``s`` (support frame, support ankle at 0).

    ``p1, v1, a1``: pelvis at t1 (``-s/2 + c``, ``c`` the double support's share);
    ``v0``: the knot speed at t0; at t2 the pelvis is at ``-p1`` with ``v1`` and ``-a1``.
    """

    p1: float
    v1: float
    a1: float
    v0: float


@dataclass(frozen=True)
class SteadyY:
    """Steady swaying across y~, toward the support foot positive, from the centre line.

    ``e, v1, a1``: pelvis at t1 (``e`` past the centre line, ``v1`` toward the support foot,
    ``a1`` its acceleration); ``sway``: the peak at tm (zero speed, acceleration
    ``a_peak``); at t2 the pelvis is back at ``e`` with ``-v1`` and ``a1`` (the motion is
    symmetric about tm).
    """

    e: float
    v1: float
    a1: float
    sway: float
    a_peak: float


@dataclass(frozen=True)
class LegLimits:
    """What bounds a steady step's free speeds and sway: the hip above the ankle on the
    ground (``height``, m), the leg's reach less a margin (``reach``), the swing ankle's
    ``lift`` at mid-swing, the hips ``hip_offset`` across from the pelvis point and the
    tangent of the ankle roll limit ``tan_roll`` (see :func:`gait.leg_bounds`, which holds
    the same limits at every sample of a swing)."""

    height: float
    reach: float
    lift: float
    hip_offset: float
    tan_roll: float

    @property
    def stance(self) -> float:
        """How far along (m) a hip may be from its ankle on the ground, both feet down:
        the reach's share along less :data:`STANCE_MARGIN` (a knee nearly straight turns a
        small pelvis motion into fast joints)."""
        return math.sqrt(max(0.0, self.reach ** 2 - self.height ** 2)) - STANCE_MARGIN

    def along(self, lift_share: np.ndarray) -> np.ndarray:
        """How far along (m) the hip may be from the swing ankle (right under it across)
        with the ankle lifted ``lift_share`` (M,) of its lift: ``sqrt(reach^2 - r_z^2)``,
        ``r_z`` the hip above the lifted ankle."""
        rz = self.height - self.lift * lift_share
        return np.sqrt(np.maximum(0.0, self.reach ** 2 - rz * rz))


#: what :attr:`LegLimits.stance` keeps short of the reach, along (m)
STANCE_MARGIN = 0.03

#: swing fractions (the first half) at which :func:`steady_x` checks the reach
_REACH_TAU = np.linspace(0.02, 0.5, 25)
# and what they need, once: the first cubic's Hermite basis (u = 2 tau), the cycloid's
# share of the way and the lift's
_U = 2.0 * _REACH_TAU
_H00 = 2 * _U ** 3 - 3 * _U ** 2 + 1
_H10 = _U ** 3 - 2 * _U ** 2 + _U
_H11 = _U ** 3 - _U ** 2
_CYCLOID = _REACH_TAU - np.sin(2.0 * np.pi * _REACH_TAU) / (2.0 * np.pi)
_LIFT = 0.5 * (1.0 - np.cos(2.0 * np.pi * _REACH_TAU))


@lru_cache(maxsize=1024)
def steady_x(stride: float, swing_time: float, dsp_time: float, bm: BalanceModel,
             legs: LegLimits | None = None) -> SteadyX:
    """The pelvis x~ of one step repeated, balanced.

    Two cubics split at t0 = (t1 + t2)/2 (b = f = s: the crossing is mid-swing), with the
    paper's positions ``P(t1) = -b/2 + c``, ``P(t0) = 0``, ``P(t2) = f/2 - c`` (``c = v1 D/2``:
    the double support's share). The free speeds ``v1 = alpha f`` and ``v0`` (the knot speed,
    beta |f - b| in the paper, where it is 0) are chosen so that, with ``h = Ts/2`` and
    ``E = s/2 - c``:

    - C2 at t0: the motion is odd about t0, so ``P''(t0) = 0``, i.e. ``2 v0 + v1 = 3 E/h``
      (the ZMP at t0 is then ``offset``, just ahead of the support ankle);
    - the ZMP (:class:`BalanceModel`, swing ankle at ``-s``) at t1 at the same point::

          -gain E - tau2 P''(t1) - swing s = 0,   P''(t1) = 3 E/h^2 - 3 v1/h

      (and by symmetry at t2), which is linear in ``v1``.

    The double support then turns ``-a1`` at t2 into ``a1`` (:func:`profiles.hermite6`).

    **Reach** (``legs``): at t1 the swing ankle is ``s`` behind and hardly moves at first
    (the cycloid starts with zero speed and acceleration), so a pelvis leaving at ``v1`` may
    take the hip beyond the swing leg's reach (:meth:`LegLimits.along`; by symmetry the
    same before landing). The first cubic is linear in ``v1``::

        P(u) = -E H00(u) + (3E/2) H11(u) + v1 h (H10(u) - H11(u)/2),  u = 2 tau

    (Hermite basis), so ``v1`` is capped, in closed form, at the largest speed that keeps
    ``P - ankle <= along`` at the samples (the ZMP at t1 then a little behind the ankle).

    Cached (a pure function of frozen values): a walk asks for the same steps' steady
    states two or three times a step.
    """
    s, h, Dt = stride, 0.5 * swing_time, dsp_time
    g, t2, mu = bm.gain_x, bm.tau2_x, bm.swing_x
    k = g + 3.0 * t2 / h ** 2
    # -g E - t2 (3E/h^2 - 3 v1/h) = mu s  with  E = s/2 - v1 Dt/2
    v1 = (mu * s + 0.5 * s * k) / (3.0 * t2 / h + 0.5 * Dt * k)
    c_max = None
    if legs is not None and abs(s) > 0.0:
        # both feet down, the pelvis c past the midpoint: the rear hip s/2 + c along from
        # its ankle, within the stance reach; a longer glide is cut (its speed dips)
        c_max = max(0.0, legs.stance - 0.5 * abs(s))
        if 0.5 * v1 * Dt > c_max:
            E = 0.5 * s - math.copysign(c_max, s)
            v1 = h * (mu * s + k * E) / (3.0 * t2)
    if legs is not None and s > 0.0:
        H00, H10, H11 = _H00, _H10, _H11
        room = legs.along(_LIFT) + 2.0 * s * _CYCLOID - s
        B = h * (H10 - 0.5 * H11)
        if c_max is not None and 0.5 * v1 * Dt >= c_max:
            E = 0.5 * s - c_max                        # the glide cut: E fixed
            A0, B1 = E * (-H00 + 1.5 * H11), B
        else:
            # E = s/2 - v1 Dt/2: P = s/2 (-H00 + 1.5 H11) + v1 (B + Dt/2 (H00 - 1.5 H11))
            A0 = 0.5 * s * (-H00 + 1.5 * H11)
            B1 = B + 0.5 * Dt * (H00 - 1.5 * H11)
        pos = B1 > 1e-12
        if pos.any():
            v1 = min(v1, max(0.0, float(((room - A0)[pos] / B1[pos]).min())))
    c = 0.5 * v1 * Dt
    if c_max is not None:
        c = math.copysign(min(abs(c), c_max), c)
    delta = 0.5 * s - c
    v0 = 0.5 * (3.0 * delta / h - v1)
    a1 = 3.0 * delta / h ** 2 - 3.0 * v1 / h
    return SteadyX(p1=-delta, v1=v1, a1=a1, v0=v0)


def steady_y(half_spacing: float, swing_time: float, dsp_time: float, bm: BalanceModel,
             legs: LegLimits | None = None) -> SteadyY:
    """The sway of eq. (4) of one step repeated, balanced.

    The paper's conditions, from ``(e, v1)`` at t1 to ``(Sy, 0)`` at tm = (t1 + t2)/2,
    mirrored to t2, with ``e = v1 D/2`` the double support's share of the centre line (it
    glides across it at about ``v1``). The free ``v1`` (alpha_1) and ``Sy`` are those of the
    motion whose modelled ZMP (:class:`BalanceModel`; ``d`` half the spacing of the ankles,
    the swing ankle at ``2 d`` from the support one) stays *on the support ankle the whole
    swing*, not only at the knots::

        gain P - tau2 P'' = d (gain + 2 swing)      (the ZMP on the ankle)
        P(t) = c + A cosh(w (t - tm)),  c = d (gain + 2 swing) / gain,  w^2 = gain / tau2

    (the linear inverted pendulum's orbit, ``P'(tm) = 0`` by symmetry), and ``e = v1 D/2``
    with ``e = P(t1)``, ``v1 = P'(t1) = -A w sinh(w h)``, ``h = Ts/2``::

        A = -c / (cosh(w h) + w sinh(w h) D/2),   Sy = c + A

    The swing's chain of cubics (:func:`zmp_spline`) then follows that orbit to within a
    fraction of a millimetre; a steady state that only put the ZMP on the ankle at t1 and tm
    (one cubic each half) left it up to 17 mm toward the outer edge in between.

    **Ankle roll** (``legs``): at tm the swing ankle is ``2 d`` across, so the swing hip is
    ``d + Sy - hip_offset`` from it and its ankle roll stays within the limit while
    ``Sy <= tan_roll (height - lift) + hip_offset - d``. A wider stance (a side step) or a
    slower step may want more: then ``Sy`` is that cap and the orbit the one through it
    whose ZMP stays at one point (a little inside the ankle) the whole swing::

        A = -Sy / (cosh(w h) - 1 + w sinh(w h) D/2),   c = Sy - A
    """
    h, Dt, d = 0.5 * swing_time, dsp_time, half_spacing
    g, t2 = bm.gain_y, bm.tau2_y
    w = math.sqrt(g / t2)
    ch, sh = math.cosh(w * h), math.sinh(w * h)
    c = d * (g + 2.0 * bm.swing_y) / g
    A = -c / (ch + 0.5 * w * sh * Dt)
    sway = c + A
    if legs is not None:
        cap = legs.tan_roll * (legs.height - legs.lift) + legs.hip_offset - d
        if sway > cap:
            sway = max(cap, 0.0)
            A = -sway / (ch - 1.0 + 0.5 * w * sh * Dt)
            c = sway - A
    v1 = -A * w * sh
    e = 0.5 * v1 * Dt
    a1 = w * w * A * ch
    return SteadyY(e=float(e), v1=float(v1), a1=float(a1), sway=float(sway),
                   a_peak=float(w * w * A))


def sway_limits(step_sway: float) -> tuple[float, float]:
    """The sway the balanced mode may choose (m): :data:`SWAY_RANGE`, whatever the step's
    ``sway`` (``step_sway``, kept for the paper mode) says: the balanced sway is the one
    that puts the ZMP on the support ankle at tm for the step's period and spacing."""
    return SWAY_RANGE


def liftoff_acceleration(p_x: float, b: float, dist_y: float, half_spacing: float,
                         lift: float, swing_time: float, bm: BalanceModel
                         ) -> tuple[float, float]:
    """The pelvis acceleration at lift-off that puts the modelled ZMP (:class:`BalanceModel`)
    on the new support ankle, along (``p_x``: the pelvis ahead of the ankle, the swing ankle
    at ``-b``; the lift's share, a few mm, left out so that a walk in place keeps the pelvis
    still along; ``lift`` and ``swing_time`` unused) and across (the pelvis ``dist_y`` from
    the ankle toward the swing foot, which is ``2 d`` away), solving ``zmp = 0`` (along:
    ``zmp = offset``) for ``p''``; across, toward the support foot::

        p''_x = (gain p - swing b + quad_xx p^2 - quad_xs p b + quad_ss b^2) / tau2
        p''_y = -(gain dist_y + 2 swing d) / tau2
    """
    ax = (bm.gain_x * p_x - bm.swing_x * b + bm.quad_xx * p_x ** 2
          - bm.quad_xs * p_x * b + bm.quad_ss * b * b) / bm.tau2_x
    ay = -(bm.gain_y * dist_y + 2.0 * bm.swing_y * half_spacing) / bm.tau2_y
    return float(ax), float(ay)


def end_acceleration(p_a: float, v_a: float, p_b: float, v_b: float, d: float) -> float:
    """``P''(d)`` of the cubic from ``(p_a, v_a)`` to ``(p_b, v_b)`` over ``d``::

        P''(d) = -6 (p_b - p_a)/d^2 + (2 v_a + 4 v_b)/d
    """
    return -6.0 * (p_b - p_a) / d ** 2 + (2.0 * v_a + 4.0 * v_b) / d


__all__ = ["BalanceModel", "LegLimits", "SteadyX", "SteadyY", "steady_x", "steady_y",
           "sway_limits", "liftoff_acceleration", "end_acceleration", "zmp_spline",
           "sample_fractions", "spline_values", "chain_rows", "ADAPT_TIME",
           "MIN_KNOT_FRACTION", "Chain", "zmp_spline_pair", "PAIR_END_WEIGHT", "PAIR_PASSES"]


#: samples per cubic piece at which :func:`zmp_spline` weighs the ZMP's distance to its target
ZMP_SAMPLES = 8
#: weight of the acceleration (s^2, relative to the ZMP's metres) that keeps
#: :func:`zmp_spline` well posed where the ZMP alone does not decide
ACCEL_WEIGHT = 1e-5


@lru_cache(maxsize=512)
def _chain_rows(knots: tuple[float, ...], Ts: float
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Linear maps from the knot values and speeds ``x = (P_0..P_n, V_0..V_n)`` of a cubic
    chain to: its values (M, 2n+2) and accelerations (M, 2n+2) at the samples of
    :func:`sample_fractions`, its C2 conditions at the interior knots (n-1, 2n+2), and its
    accelerations at the first and the last knot (2n+2,) each. Cached: a walk of repeated
    steps reuses them."""
    n = len(knots) - 1
    N = 2 * (n + 1)
    d = np.diff(np.asarray(knots)) * Ts                                      # (n,)
    u = np.arange(ZMP_SAMPLES) / ZMP_SAMPLES
    k = np.append(np.repeat(np.arange(n), ZMP_SAMPLES), n - 1)
    uu = np.append(np.tile(u, n), 1.0)
    dk = d[k]
    M = len(k)
    val = np.zeros((M, N))
    acc = np.zeros((M, N))
    r = np.arange(M)
    val[r, k] = 2 * uu ** 3 - 3 * uu ** 2 + 1
    val[r, k + 1] = -2 * uu ** 3 + 3 * uu ** 2
    val[r, n + 1 + k] = dk * (uu ** 3 - 2 * uu ** 2 + uu)
    val[r, n + 2 + k] = dk * (uu ** 3 - uu ** 2)
    acc[r, k] = (12 * uu - 6) / dk ** 2
    acc[r, k + 1] = (6 - 12 * uu) / dk ** 2
    acc[r, n + 1 + k] = (6 * uu - 4) / dk
    acc[r, n + 2 + k] = (6 * uu - 2) / dk

    def acc_at(piece: int, at: float) -> np.ndarray:
        row = np.zeros(N)
        dd = d[piece]
        row[piece] = (12 * at - 6) / dd ** 2
        row[piece + 1] = (6 - 12 * at) / dd ** 2
        row[n + 1 + piece] = (6 * at - 4) / dd
        row[n + 2 + piece] = (6 * at - 2) / dd
        return row

    c2 = np.array([acc_at(q - 1, 1.0) - acc_at(q, 0.0) for q in range(1, n)]).reshape(-1, N)
    for a in (val, acc, c2):
        a.flags.writeable = False
    return val, acc, c2, acc_at(0, 0.0), acc_at(n - 1, 1.0)


def chain_rows(knots: list[float], Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """The linear maps (M, 2n+2) from a chain's knot values and speeds ``x = (P_0..P_n,
    V_0..V_n)`` to its values and accelerations at the samples of :func:`sample_fractions`
    (read-only, cached): what bounds on the pelvis or its modelled ZMP at the samples are
    written in (``G x <= h`` for :func:`zmp_spline`)."""
    val, acc, _, _, _ = _chain_rows(tuple(knots), Ts)
    return val, acc


#: a bound of :func:`zmp_spline` counts as met within this (m)
BOUND_TOLERANCE = 1e-5
#: a bound exceeded is penalised (its weight relative to the ZMP's, per sample) toward
#: ``BOUND_SLACK`` (m) inside it; at most ``BOUND_PASSES`` passes (each one KKT solve).
#: The legs' bounds outweigh the ZMP's: a pose out of reach is no plan at
#: all, a ZMP nearer the sole's edge than the margin still one
LEG_WEIGHT = 1e6
ZMP_WEIGHT = 1e3
BOUND_SLACK = 1e-3
BOUND_PASSES = 8
#: weight of the steady end speed of a swing followed by a double support (relative to
#: the ZMP's, per sample; the speed over half a swing, in metres): asked for, not imposed,
#: so that a swing whose bounds the steady speed cannot meet lands a little slower or
#: faster, and the double support takes what it gets; without a double support the speed
#: is imposed (the next swing starts from it at once)
END_SPEED_WEIGHT = 3e3
#: what the end speed's weight is multiplied by when, asked for with
#: :data:`END_SPEED_WEIGHT`, it put the ZMP past its bound (the swing solved again)
END_SPEED_RELAX = 0.1


def zmp_spline(knots: list[float], Ts: float, start: tuple[float, float, float | None],
               end: tuple[float, float, float | None], positions: dict[int, float],
               velocities: dict[int, float], gain: "float | np.ndarray", tau2: float,
               known: "np.ndarray | None", target: float,
               bounds: "tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None" = None,
               end_speed_weight: float | None = None
               ) -> tuple[np.ndarray, np.ndarray, float]:
    """The C2 chain of cubics over the swing's ``knots`` (fractions of the swing time
    ``Ts``) whose ZMP stays nearest ``target`` within ``bounds``: knot values ``P`` and
    speeds ``V`` (n+1,), and how far the worst bound is still exceeded (<= 0: all met).

    The constraints (an acceleration given as None is free): the state handed over at t1
    ``start = (P, P', P'')``, the steady state at t2 ``end`` (its speed only asked for,
    with ``end_speed_weight``), the paper's knots
    (``positions``: ``P_k``, e.g. ``P(t0) = 0``; ``velocities``: ``P'_k``, e.g. ``P'(tm) =
    0``), C2 at every interior knot. Of
    the cubics that meet them, the one minimising, over :data:`ZMP_SAMPLES` points per piece,
    ``sum (gain P - tau2 P'' + known - target)^2 + ACCEL_WEIGHT sum P''^2`` (the ZMP model
    of :class:`BalanceModel`; ``known`` (n * ZMP_SAMPLES + 1,) the swing ankle's share and
    the offset at the samples, in order; ``gain`` a number or one per sample, for a model
    linearised about a first solution). An equality-constrained least squares, solved in
    the unknowns the equalities leave free (``x = P e + Z z``, :func:`_chain_space`,
    cached per chain shape): one Cholesky solve of a few unknowns.

    ``bounds = (R, lo, hi, w)``, (B, 2n+2) and (B,) each: ``lo <= R x <= hi`` (the ZMP
    inside the sole, the legs within their joint limits and reach, at the samples: rows of
    :func:`chain_rows`), held by a one-sided quadratic penalty ``w_j max(0, R_j x - hi_j +
    BOUND_SLACK)^2`` (and below ``lo``; :data:`LEG_WEIGHT`, :data:`ZMP_WEIGHT`) minimised
    by a semismooth Newton iteration: the bounds the last solution exceeds (within the
    slack) are penalised in the next, until that set stays the same (at most
    :data:`BOUND_PASSES` solves, then at most :data:`PAIR_PASSES` cut back until the
    objective falls: :class:`_Penalty`). A penalty, not a hard constraint, so that bounds the
    chain's few free speeds cannot all meet trade off smoothly instead of clashing; what
    is still exceeded is returned for the caller to act on.

    Raises:
        numpy.linalg.LinAlgError: the conditions clash (or leave the system singular).
    """
    n = len(knots) - 1
    N = 2 * (n + 1)
    kt = tuple(knots)
    soft = end_speed_weight is not None
    free0, free1 = start[2] is None, end[2] is None
    fixed_at = (0, n + 1, n) + (() if soft else (2 * n + 1,)) + tuple(positions) \
        + tuple(n + 1 + k for k in velocities)
    sp = _chain_space(kt, Ts, fixed_at, free0, free1)
    e = np.array([start[0], start[1], end[0]] + ([] if soft else [end[1]])
                 + list(positions.values()) + list(velocities.values())
                 + ([] if free0 else [start[2]]) + ([] if free1 else [end[2]]), dtype=float)
    x_p, Hz, gz = _chain_objective(sp, e, gain, tau2, known, target)
    if end_speed_weight is not None:
        # the end speed asked for rather than imposed (over half a swing: metres)
        i, wt = 2 * n + 1, end_speed_weight * (0.5 * Ts) ** 2
        Zi = sp.Z[i]
        Hz += 2.0 * wt * np.outer(Zi, Zi)
        gz += 2.0 * wt * (end[1] - x_p[i]) * Zi
    if bounds is None or not len(bounds[1]):
        z = _spd_solve(Hz, gz)
        x = x_p + sp.Z @ z
        return x[:n + 1], x[n + 1:N], -np.inf
    R, lo, hi, weight = bounds
    z = _spd_solve(Hz, gz)
    x = x_p + sp.Z @ z
    r = R @ x
    if ((r - hi).max() + BOUND_SLACK > BOUND_TOLERANCE
            or (lo - r).max() + BOUND_SLACK > BOUND_TOLERANCE):
        RZ = R @ sp.Z
        r_p = R @ x_p
        pen = _Penalty(Hz, gz, RZ, lo - r_p, hi - r_p, weight)
        z, converged = pen.newton(z, BOUND_PASSES)
        if not converged:
            # the set of bounds still changing (it may cycle: a swing after a side step
            # was left 227 mm off): go on with each pass cut back until the objective falls
            z = pen.cut_back(z, PAIR_PASSES)
        x = x_p + sp.Z @ z
        r = R @ x
    return x[:n + 1], x[n + 1:N], float(max((r - hi).max(), (lo - r).max()))


@dataclass(frozen=True)
class _ChainSpace:
    """A chain's equalities eliminated (:func:`_chain_space`): every chain meeting them is
    ``x = P e + Z z`` (``e`` the given values, in :func:`zmp_spline`'s order; ``Z`` (N, k)
    an orthonormal basis of the null space of the equalities), with the chain's sample
    rows ``val``, ``acc`` (M, N) and their products with ``Z`` (M, k), and
    ``ACCEL_WEIGHT accZ^T accZ`` (k, k)."""

    P: np.ndarray
    Z: np.ndarray
    val: np.ndarray
    acc: np.ndarray
    valZ: np.ndarray
    accZ: np.ndarray
    accH: np.ndarray


def _null_space(E: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(P, Z)`` of the equalities ``E x = e`` (m, N), full row rank: ``x = P e + Z z``
    meets them for every ``z`` (a QR of ``E^T``, ``Z`` orthonormal (N, N - m)).

    Raises:
        numpy.linalg.LinAlgError: the equalities are not independent (they clash)."""
    m = len(E)
    Q, T = np.linalg.qr(E.T, mode="complete")
    if m and np.abs(np.diag(T[:m])).min() < 1e-12:
        raise np.linalg.LinAlgError("the chain's conditions clash")
    P = Q[:, :m] @ np.linalg.inv(T[:m].T) if m else np.zeros((E.shape[1], 0))
    return P, Q[:, m:]


@lru_cache(maxsize=512)
def _chain_space(knots: tuple[float, ...], Ts: float, fixed_at: tuple[int, ...],
                 free0: bool, free1: bool) -> _ChainSpace:
    """The equalities of :func:`zmp_spline`'s chain eliminated: C2 at the interior knots,
    the unknowns ``fixed_at`` given, and the acceleration at the first (unless ``free0``)
    and the last knot (unless ``free1``) given. Cached: a walk of repeated steps reuses
    it; only the given values change from step to step."""
    val, acc, c2, acc0, acc1 = _chain_rows(knots, Ts)
    N = val.shape[1]
    E = np.zeros((len(c2) + len(fixed_at) + (not free0) + (not free1), N))
    nc = len(c2)
    E[:nc] = c2
    E[np.arange(nc, nc + len(fixed_at)), list(fixed_at)] = 1.0
    row = nc + len(fixed_at)
    for free, a in ((free0, acc0), (free1, acc1)):
        if not free:
            E[row] = a
            row += 1
    P, Z = _null_space(E)
    valZ, accZ = val @ Z, acc @ Z
    out = _ChainSpace(P=P[:, nc:], Z=Z, val=val, acc=acc, valZ=valZ, accZ=accZ,
                      accH=ACCEL_WEIGHT * (accZ.T @ accZ))
    for a in (out.P, out.Z, out.valZ, out.accZ, out.accH):
        a.flags.writeable = False
    return out


def _chain_objective(sp: _ChainSpace, e: np.ndarray, gain: "float | np.ndarray",
                     tau2: float, known: "np.ndarray | None", target: float
                     ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`zmp_spline`'s objective over the chains ``x = x_p + Z z`` of ``sp`` meeting
    the given values ``e``: ``x_p`` (N,), and ``H`` (k, k), ``g`` (k,) of ``0.5 z^T H z -
    g^T z``, equal (up to a constant) to::

        |A (x_p + Z z) - b|^2 + ACCEL_WEIGHT |acc (x_p + Z z)|^2,
        A = gain val - tau2 acc,  b = target - known"""
    x_p = sp.P @ e                                                           # (N,)
    ax = sp.acc @ x_p                                                        # (M,)
    if np.ndim(gain):
        g_ = np.asarray(gain, dtype=float)
        AZ = g_[:, None] * sp.valZ - tau2 * sp.accZ                          # (M, k)
        Ax = g_ * (sp.val @ x_p) - tau2 * ax                                 # (M,)
    else:
        AZ = float(gain) * sp.valZ - tau2 * sp.accZ
        Ax = float(gain) * (sp.val @ x_p) - tau2 * ax
    b = target - (known if known is not None else 0.0) - Ax
    return (x_p, 2.0 * (AZ.T @ AZ + sp.accH),
            2.0 * (AZ.T @ b - ACCEL_WEIGHT * (sp.accZ.T @ ax)))


def _spd_solve(A: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``A^{-1} b`` for a symmetric positive definite ``A`` (k, k) (LAPACK's Cholesky
    ``dposv``; a tenth of ``numpy.linalg.solve``'s overhead on these small systems).

    Raises:
        numpy.linalg.LinAlgError: ``A`` is singular."""
    _, x, info = _dposv(A, b)
    if info != 0:
        return np.linalg.solve(A, b)      # not positive definite: LU, or LinAlgError
    return x


class _Penalty:
    """:func:`zmp_spline`'s penalised objective in the unknowns ``z`` left free by the
    equalities (convex, piecewise quadratic)::

        f(z) = 0.5 z^T H z - g^T z + sum_j w_j (max(0, R_j z - hi_j + BOUND_SLACK)
                                               + max(0, lo_j + BOUND_SLACK - R_j z))^2

    ``H`` (k, k), ``g`` (k,), ``R`` (B, k), ``lo``, ``hi``, ``w`` (B,), and its semismooth
    Newton passes: the bounds the iterate exceeds (more than :data:`BOUND_TOLERANCE`
    within the slack) are penalised in the next system, until that set stays the same.

    Each bound is written twice, ``S = [R; -R]`` (2B, k) against ``thr = [hi - slack;
    -(lo + slack)]``, so that a pass is a few whole-array operations: the excess ``o = S z
    - thr`` (2B,), the held rows ``o > tol``, and the Newton system's added terms in one
    product of the held rows of ``[sqrt(2 w) S, sqrt(2 w) thr]`` (2B, k + 1) with
    themselves. (Where a bound's interval is narrower than twice the slack, both of its
    rows can exceed at once; the penalty then counts the upper one only, as written.)"""

    def __init__(self, H: np.ndarray, g: np.ndarray, R: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray, w: np.ndarray) -> None:
        k, B = len(g), len(lo)
        self.H, self.g, self.k, self.B = H, g, k, B
        self.w = np.concatenate((w, w))
        sw1 = np.sqrt(2.0 * w)                                           # (B,)
        # rows whose interval is narrower than twice the slack: both halves may exceed
        self.narrow = np.flatnonzero(lo - hi > -2.0 * BOUND_SLACK)
        # f(z) + c = 0.5 |U z - u|^2 + 0.5 sum max(0, sqrt(2 w) (S z - thr))^2, H = U^T U,
        # U^T u = g, S = [R; -R], thr = [hi - slack; -(lo + slack)]: every row of the
        # objective in one matrix evaluated at (z, -1) in one product, U's rows twice,
        # with either sign and over sqrt(2), so that with y = A (z, -1), f + c = sum cw
        # max(0, y)^2 (cw: 1 on U's rows, 1/2 on the bounds') whatever their signs, and
        # the held rows' Gram matrix is the Newton system:
        # A = [U, u; -U, -u] / sqrt(2) over [sqrt(2 w) S, sqrt(2 w) thr] (2k + 2B, k + 1)
        U, info = _dpotrf(H, lower=0, clean=1)                          # H = U^T U
        if info != 0:
            raise np.linalg.LinAlgError("the chain's objective is not positive definite")
        u, info = _dtrtrs(U, g, lower=0, trans=1)                       # U^T u = g
        A = np.empty((2 * k + 2 * B, k + 1))
        A[:k, :k] = U * math.sqrt(0.5)
        A[:k, k] = u * math.sqrt(0.5)
        A[k:2 * k] = -A[:k]
        up = A[2 * k:2 * k + B]
        up[:, :k] = R * sw1[:, None]
        up[:, k] = (hi - BOUND_SLACK) * sw1
        dn = A[2 * k + B:]
        dn[:, :k] = -up[:, :k]
        dn[:, k] = -(lo + BOUND_SLACK) * sw1
        self.A = A
        self.tol = BOUND_TOLERANCE * np.concatenate((sw1, sw1))          # (2B,)
        self.cw = np.full(2 * k + 2 * B, 0.5)
        self.cw[:2 * k] = 1.0
        self.rows = np.ones(2 * k + 2 * B, dtype=bool)                   # U's and the held
        self.zz = np.full(k + 1, -1.0)

    def excess(self, z: np.ndarray) -> np.ndarray:
        """``A (z, -1)`` (2k + 2B,): each row's share of the objective, the bounds'
        ``sqrt(2 w) (S z - thr)`` last (positive: penalised)."""
        self.zz[:self.k] = z
        return self.A @ self.zz

    def held(self, y: np.ndarray) -> np.ndarray:
        """The bound rows held (2B,), bool, given ``y = excess(z)``: past their aim by more
        than the tolerance (of a narrow interval's two rows, the upper one)."""
        act = y[2 * self.k:] > self.tol
        if len(self.narrow):
            act[self.B + self.narrow] &= ~act[self.narrow]
        return act

    def cost(self, z: np.ndarray, y: np.ndarray) -> float:
        """``f(z)`` (less a constant), given ``y = excess(z)``."""
        over = np.maximum(y, 0.0)
        if len(self.narrow):       # both rows of a narrow interval over: their sum squared
            o = over[2 * self.k:] / np.sqrt(2.0 * self.w)
            o[self.narrow] += o[self.B + self.narrow]
            o[self.B + self.narrow] = 0.0
            return float(over[:2 * self.k] @ over[:2 * self.k]) + float((o * o) @ self.w)
        return float(over @ (over * self.cw))

    def solve(self, act: np.ndarray) -> np.ndarray:
        """The minimum of the quadratic that penalises the rows ``act`` toward their aims."""
        self.rows[2 * self.k:] = act
        Aa = np.compress(self.rows, self.A, axis=0)
        M = Aa.T @ Aa                                                    # (k + 1, k + 1)
        k = self.k
        return _spd_solve(M[:k, :k], M[:k, k])

    def newton(self, z: np.ndarray, passes: int) -> tuple[np.ndarray, bool]:
        """At most ``passes`` plain passes from ``z``: the last iterate, and whether the
        set of held bounds stopped changing (converged)."""
        act = self.held(self.excess(z))
        if not act.any():
            return z, True
        for _ in range(passes):
            z = self.solve(act)
            now = self.held(self.excess(z))
            if np.array_equal(now, act):
                return z, True
            act = now
        return z, False

    def cut_back(self, z: np.ndarray, passes: int) -> np.ndarray:
        """At most ``passes`` passes from ``z``, each step halved (1, 1/2, ... above
        1e-3) until the objective is no larger, so that the set cannot cycle; stops where
        no step is."""
        y = self.excess(z)
        f = self.cost(z, y)
        act = self.held(y)
        last = np.zeros_like(act).tobytes()                  # nothing held yet
        for _ in range(passes):
            key = act.tobytes()
            if key == last:
                break
            z_new = self.solve(act)
            y = self.excess(z_new)
            f_new = self.cost(z_new, y)
            if f_new > f:
                found = self._shorter(z, z_new - z, f)
                if found is None:
                    break
                z_new, y, f_new = found
            last, z, f = key, z_new, f_new
            act = self.held(y)
        return z

    def _shorter(self, z: np.ndarray, step: np.ndarray, f: float
                 ) -> tuple[np.ndarray, np.ndarray, float] | None:
        """The first of ``z + t step``, t = 1/2, 1/4, ... (above 1e-3), whose objective is
        no larger than ``f``, with its excess and objective."""
        Zt = np.empty((len(_HALVES), self.k + 1))
        Zt[:, :self.k] = z + _HALVES[:, None] * step                     # (9, k)
        Zt[:, self.k] = -1.0
        Y = Zt @ self.A.T                                                # (9, 2k + 2B)
        if len(self.narrow):
            fs = np.array([self.cost(Zt[i, :self.k], Y[i]) for i in range(len(Y))])
        else:
            over = np.maximum(Y, 0.0)
            fs = np.einsum("ij,ij->i", over, over * self.cw)
        ok = np.flatnonzero(fs <= f)
        if not len(ok):
            return None
        i = int(ok[0])
        return Zt[i, :self.k].copy(), Y[i], float(fs[i])


#: the shorter Newton steps :meth:`_Penalty.cut_back` tries: 1/2, 1/4, ... 1/512
_HALVES = 0.5 ** np.arange(1, 10)


def spline_values(knots: list[float], Ts: float, P: np.ndarray, V: np.ndarray,
                  fractions: np.ndarray) -> np.ndarray:
    """Values (M,) of the cubic chain ``(P, V)`` over ``knots`` at swing ``fractions`` (M,)."""
    k = np.clip(np.searchsorted(knots, fractions, side="right") - 1, 0, len(knots) - 2)
    a, b = np.asarray(knots)[k], np.asarray(knots)[k + 1]
    u = (fractions - a) / (b - a)
    d = (b - a) * Ts
    return ((2 * u ** 3 - 3 * u ** 2 + 1) * P[k] + (-2 * u ** 3 + 3 * u ** 2) * P[k + 1]
            + d * (u ** 3 - 2 * u ** 2 + u) * V[k] + d * (u ** 3 - u ** 2) * V[k + 1])


def sample_fractions(knots: list[float]) -> np.ndarray:
    """The fractions of the swing (n * ZMP_SAMPLES + 1,) at which :func:`zmp_spline`
    samples: :data:`ZMP_SAMPLES` a piece from its start, and the last knot (every knot is a
    sample, where a bound held at the samples around it would let the ZMP swing out)."""
    return _sample_fractions(tuple(knots))


@lru_cache(maxsize=512)
def _sample_fractions(knots: tuple[float, ...]) -> np.ndarray:
    u = np.arange(ZMP_SAMPLES) / ZMP_SAMPLES
    return np.concatenate([a + (b - a) * u for a, b in zip(knots[:-1], knots[1:])]
                          + [np.array([knots[-1]])])


@dataclass(frozen=True)
class Chain:
    """One swing's across axis as :func:`zmp_spline_pair` takes it (what :func:`zmp_spline`
    takes as arguments): the ``knots`` (fractions of ``Ts``), the state at the start
    ``start`` (``(P, P', P'')``, an acceleration None free; ``start`` None: all free, set
    by the double support before), the end position ``end_p`` and the end speed ``end_v``
    (asked for with ``end_speed_weight``; None: imposed), the fixed knot values and speeds,
    the ZMP model (``gain``, ``tau2``, ``known`` (M,), ``target``) and ``bounds``
    (:func:`zmp_spline`'s ``(R, lo, hi, w)``)."""

    knots: tuple[float, ...]
    Ts: float
    start: "tuple[float, float, float | None] | None"
    end_p: float
    end_v: float
    end_speed_weight: float | None
    positions: dict[int, float]
    velocities: dict[int, float]
    gain: float
    tau2: float
    known: np.ndarray
    target: float
    bounds: "tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]"


#: a bound as a function of the double support's fraction u (S,) -> (S,)
Bound = Callable[[np.ndarray], np.ndarray]

#: weight of the steady end of this swing (position and speed over half a swing, in
#: metres; relative to the ZMP's, per sample) when :func:`zmp_spline_pair` chooses it with
#: the next swing: asked for, so that the pair moves it only where the next swing needs it
PAIR_END_WEIGHT = 1.0

#: at most this many Newton passes of :func:`zmp_spline_pair` (each cut back until its
#: objective falls)
PAIR_PASSES = 20

#: samples of the double support at which :func:`zmp_spline_pair` bounds its ZMP
#: (12: with 6, a double support swung its ZMP 300 mm across in 70 ms, 2 mm past the
#: soles between two samples)
DSP_SAMPLES = 12


def zmp_spline_pair(a: Chain, b: Chain, dsp_time: float, offset: float,
                    dsp_model: tuple[float, float, float],
                    dsp_bounds: "tuple[Bound, Bound]",
                    end_weight: float
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, float, float]:
    """Two swings chosen together (the two-step horizon of :mod:`gait`): the chain of
    cubics of swing ``a`` (this step) and of swing ``b`` (the next one, in its own frame:
    ``b``'s coordinate is ``a``'s less ``offset``), joined by the double support between
    them, one :func:`profiles.hermite6` piece of ``dsp_time`` s from ``a``'s end
    (value, speed, acceleration) to ``b``'s start. ``a``'s end is free (only asked for,
    ``end_weight`` on its position and speed, relative to the ZMP's, per sample: the steady
    state it would otherwise end in); ``b`` starts where the double support ends. The
    objective is :func:`zmp_spline`'s for both chains (the sum), the bounds both chains'
    and the double support's ZMP (``dsp_model = (gain, tau2, known)``: ``gain P - tau2 P''
    + known`` in ``a``'s frame, within ``dsp_bounds``: the two soles, lower and upper bound
    as functions of the double support's fraction u (S,)), held by the same
    one-sided penalties (:data:`ZMP_WEIGHT`) and semismooth Newton passes. The hermite6
    piece is linear in its six end values, which are linear in the knots: one system of
    both chains' unknowns. The chains' equalities do not couple them: each is eliminated in
    its own cached null space (:func:`_chain_space`), the double support's rows are cached
    (:func:`_dsp_rows`), and the passes are :meth:`_Penalty.cut_back`'s.

    Returns ``a``'s knot values and speeds, ``b``'s (in ``b``'s frame), the excess of the
    worst bound of ``a`` (with the double support's) and of ``b``'s.

    Raises:
        numpy.linalg.LinAlgError: the conditions clash.
    """
    N_: list[int] = []
    spaces, xps, Hs, gs = [], [], [], []
    for c, is_a in ((a, True), (b, False)):
        knots = tuple(c.knots)
        n = len(knots) - 1
        fixed_at: tuple[int, ...] = ()
        given: list[float] = []
        free0 = True
        if c.start is not None:
            fixed_at += (0, n + 1)
            given += [c.start[0], c.start[1]]
            free0 = c.start[2] is None
        if not is_a:   # b's end position imposed, its speed imposed or asked for
            fixed_at += (n,)
            given.append(c.end_p)
            if c.end_speed_weight is None:
                fixed_at += (2 * n + 1,)
                given.append(c.end_v)
        fixed_at += tuple(c.positions) + tuple(n + 1 + k for k in c.velocities)
        given += list(c.positions.values()) + list(c.velocities.values())
        if c.start is not None and c.start[2] is not None:
            given.append(c.start[2])
        sp = _chain_space(knots, c.Ts, fixed_at, free0, True)
        x_p, Hc, gc = _chain_objective(sp, np.array(given, dtype=float), c.gain, c.tau2,
                                       c.known, c.target)
        # a's end asked for (position and speed), b's end speed asked for when not imposed
        soft = [(n, c.end_p, end_weight), (2 * n + 1, c.end_v, end_weight * (0.5 * c.Ts) ** 2)] \
            if is_a else ([] if c.end_speed_weight is None else
                          [(2 * n + 1, c.end_v, c.end_speed_weight * (0.5 * c.Ts) ** 2)])
        if soft:
            idx = [i for i, _, _ in soft]
            Zs = sp.Z[idx]                                           # (s, k)
            wts = 2.0 * np.array([wt for _, _, wt in soft])
            ZW = Zs.T * wts
            Hc = Hc + ZW @ Zs
            gc = gc + ZW @ (np.array([v for _, v, _ in soft]) - x_p[idx])
        N_.append(n)
        spaces.append(sp)
        xps.append(x_p)
        Hs.append(Hc)
        gs.append(gc)
    na, nb = N_
    sa, sb = spaces
    ka, kb = sa.Z.shape[1], sb.Z.shape[1]
    Hz = np.zeros((ka + kb, ka + kb))
    Hz[:ka, :ka], Hz[ka:, ka:] = Hs
    gz = np.concatenate(gs)
    # the double support: hermite6 from a's end to b's start (+ offset), its ZMP at its
    # samples: rows (S, Na + Nb), linear in both chains' knots (cached), and a constant
    Rda, Rdb, cvec = _dsp_rows(tuple(a.knots), a.Ts, tuple(b.knots), b.Ts, dsp_time,
                               dsp_model[0], dsp_model[1])
    u = (np.arange(DSP_SAMPLES) + 0.5) / DSP_SAMPLES
    c_d = offset * cvec + dsp_model[2]
    xa, xb = xps
    r_pd = Rda @ xa + Rdb @ xb + c_d
    lo_d = dsp_bounds[0](u) - r_pd
    hi_d = dsp_bounds[1](u) - r_pd
    Ra, loa, hia, wa = a.bounds
    Rb, lob, hib, wb = b.bounds
    RZ = np.zeros((len(Ra) + DSP_SAMPLES + len(Rb), ka + kb))
    ia = len(Ra) + DSP_SAMPLES
    RZ[:len(Ra), :ka] = Ra @ sa.Z
    RZ[len(Ra):ia, :ka] = Rda @ sa.Z
    RZ[len(Ra):ia, ka:] = Rdb @ sb.Z
    RZ[ia:, ka:] = Rb @ sb.Z
    ra_p, rb_p = Ra @ xa, Rb @ xb
    lo_z = np.concatenate([loa - ra_p, lo_d, lob - rb_p])
    hi_z = np.concatenate([hia - ra_p, hi_d, hib - rb_p])
    weight = np.concatenate([wa, np.full(DSP_SAMPLES, ZMP_WEIGHT), wb])
    # the penalised objective is convex and piecewise quadratic: Newton steps on the set of
    # bounds the iterate exceeds, each step cut back (halved) until the objective falls,
    # so that the set cannot cycle
    z = _Penalty(Hz, gz, RZ, lo_z, hi_z, weight).cut_back(_spd_solve(Hz, gz), PAIR_PASSES)
    x_a = xa + sa.Z @ z[:ka]
    x_b = xb + sb.Z @ z[ka:]
    r = RZ @ z
    over = np.maximum(r - hi_z, lo_z - r)
    return (x_a[:na + 1], x_a[na + 1:], x_b[:nb + 1], x_b[nb + 1:],
            float(over[:ia].max()), float(over[ia:].max()))


@lru_cache(maxsize=256)
def _dsp_rows(knots_a: tuple[float, ...], Ts_a: float, knots_b: tuple[float, ...],
              Ts_b: float, D: float, gain: float, tau2: float
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The modelled ZMP ``gain P - tau2 P''`` of :func:`zmp_spline_pair`'s double support
    (one :func:`profiles.hermite6` piece of ``D`` s from the end of chain a to the start
    of chain b, b's coordinate shifted by ``offset``) at its :data:`DSP_SAMPLES` samples:
    rows on a's knot values and speeds (S, Na), on b's (S, Nb), and the share per metre
    of ``offset`` (S,). Cached: read-only."""
    from . import profiles as pr
    acc1a = _chain_rows(knots_a, Ts_a)[4]
    acc0b = _chain_rows(knots_b, Ts_b)[3]
    na, nb = len(knots_a) - 1, len(knots_b) - 1
    Na, Nb = 2 * (na + 1), 2 * (nb + 1)
    N = Na + Nb
    ends = np.zeros((6, N))     # rows: p_a, v_a, a_a, p_b, v_b, a_b in a's frame
    ends[0, na] = 1.0
    ends[1, 2 * na + 1] = 1.0
    ends[2, :Na] = acc1a
    ends[3, Na] = 1.0
    ends[4, Na + nb + 1] = 1.0
    ends[5, Na:] = acc0b
    # hermite6's coefficients, relative to p_a: INV @ (0, v_a D, a_a D^2, p_b - p_a, ...)
    rel = np.array([ends[0] * 0.0, ends[1] * D, ends[2] * D * D, ends[3] - ends[0],
                    ends[4] * D, ends[5] * D * D])
    coef = pr._BLEND_INV @ rel                                   # (6, N)
    coef_c = pr._BLEND_INV @ np.array([0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    u = (np.arange(DSP_SAMPLES) + 0.5) / DSP_SAMPLES
    Bv = pr.basis(u, pr.BLEND_OMEGA)
    Ba = pr.basis_accel(u, pr.BLEND_OMEGA) / (D * D)
    R_d = gain * (Bv @ coef + ends[0]) - tau2 * (Ba @ coef)      # (S, N)
    cvec = gain * (Bv @ coef_c) - tau2 * (Ba @ coef_c)
    out = (np.ascontiguousarray(R_d[:, :Na]), np.ascontiguousarray(R_d[:, Na:]), cvec)
    for x in out:
        x.flags.writeable = False
    return out
