"""The paper's walking trajectory generator: swing-ankle cycloids and pelvis cubics.

Three position parameters, as in section II of the paper: the pelvis point and the two ankle
points, each with x, y, z and yaw, in the world frame (X forward, Y left, Z up). Twelve
channels in this order (:data:`CHANNELS`)::

    pelvis.{x,y,z,yaw}  left.{x,y,z,yaw}  right.{x,y,z,yaw}

**One step** (support ankle ``s``, swing ankle from ``a`` to landing ``l``) is generated in the
paper's local frame: x~ along the support foot's heading with its origin on the support ankle,
y~ across it. With ``tau = (t - t1)/(t2 - t1)``:

- swing ankle x~: eq. (1), the cycloid from ``-b`` to ``f`` (:func:`profiles.cycloid`);
- swing ankle y~: a cycloid too (its velocity is the paper's 1 - cos profile), from where the
  foot lifted to where it lands (``foot_spacing + side`` from the support ankle);
- swing ankle z: ``ankle_height + lift (1 - cos 2 pi tau)/2`` (the paper leaves z open);
- swing ankle yaw: a cycloid from its old heading to ``support heading + turn``;
- pelvis x~: eq. (2), one cubic from ``(-b/2, alpha b)`` to ``(f/2, alpha f)``; when
  ``b f > 0`` two cubics that meet over the support ankle at the crossing time t0 with speed
  ``beta |f - b|`` (signed like f) -- t0 solved exactly from eq. (1) (:mod:`crossing`). Where
  that printed speed would make the pelvis run backward (a sharp cut in stride), it is
  limited to the largest speed that keeps both cubics monotone
  (:func:`_monotone_knot_speed`); and where the state handed over from a much faster step is
  too fast to stop where the paper says, the end moves on just enough
  (:func:`_monotone_end`) or the knot at t0 is dropped. A walk with constant parameters is
  never touched;
- pelvis y~: the centre line between the feet (a cycloid, constant unless the step is a side
  step) plus the sway of eq. (4): two cubics, 0 at t1, ``Sy`` toward the support foot at
  ``tm = (t1+t2)/2`` with zero speed, 0 at t2; speed ``alpha_1`` toward the support foot at
  t1 and away from it at t2;
- pelvis z: constant ``height``; pelvis yaw: the mean of the two ankle yaws.

The axes are generated independently ("decoupled"), then rotated into the world frame.

**What the paper leaves open** (docs/paper.md), chosen here so that every channel is C1:

- *State handed over.* A step's pelvis starts from the position and velocity the previous
  phase ended with; the paper's conditions fix its end. With constant parameters and no double
  support the hand-over is exactly the paper's ``(-b/2, alpha b)`` and ``alpha_1``; when
  alpha, alpha_1 or the heading change it keeps the pelvis C1 where the printed conditions
  would jump.
- *Double support* (``dsp_ratio > 0``): the pelvis glides at constant velocity, and the
  glide is centred on the paper's point: the swing ends ``V D/2`` short of the midpoint of the
  feet and the next swing begins ``V D/2`` past it (``V`` the paper's end velocity, ``D`` the
  double-support time). At ``D = 0`` this is the paper exactly; for ``D > 0`` it never moves
  the pelvis backward in a forward walk.
- *Turning*: the end velocity is the paper's, ``(alpha d, -+alpha_1)``, in the frame of the
  pelvis heading at landing (``d`` the spacing of the ankles along it; ``d = f`` when not
  turning), so it is the same vector whichever step's frame it is seen from.
- *Start*: the half sway that would have come before the first step: the pelvis shifts
  toward the first swing foot, then swings back and lifts off crossing toward the support
  foot at ``alpha_1``, the state every later step starts from (:meth:`_build_start`).
- *Stop*: when no step follows, the pelvis finishes its sway, then shifts back to the centre
  line between the feet; along the walking direction it comes to rest ``v T/3`` further on
  with zero velocity and zero acceleration (:meth:`_build_stop`).

**Pelvis modes.** All of the above is ``pelvis: paper`` (the default). ``pelvis: balanced``
(plan-wide, in ``defaults`` or per step) keeps the ankles, the knots t0 and tm and the frames,
and chooses the pelvis speeds, the sway and the double support for the ZMP instead
(:mod:`balance`, :meth:`WalkGenerator._balanced_pelvis`, :meth:`WalkGenerator._balanced_dsp`):
C2 everywhere but at lift-offs without double support.

**Online.** :class:`WalkGenerator` takes each next step while walking, up to the moment that
step starts, and is sampled tick by tick with no allocation; :func:`generate` is the batch path
that ``hubowalk plan`` uses and gives the same samples (:class:`Trajectory`).
"""

from __future__ import annotations

import bisect
import math
import struct
from collections import deque
from collections.abc import Iterable
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from . import balance as bl
from . import profiles as pr
from .crossing import CrossingMethod, crossing, crossing_exists
from .errors import HubowalkError, LateStepError
from .plan import PelvisMode, Plan, Side, Step

CHANNELS: tuple[str, ...] = tuple(
    f"{body}.{axis}" for body in ("pelvis", "left", "right") for axis in ("x", "y", "z", "yaw"))
NCH = len(CHANNELS)
PELVIS, LEFT, RIGHT = 0, 4, 8
X, Y, Z, YAW = 0, 1, 2, 3
_BODY = {"left": LEFT, "right": RIGHT}

PhaseKind = Literal["start", "swing", "dsp", "stop"]

#: writes the basis B(u) = (1, u, u^2, u^3, sin w, cos w) into a (6,) float64 array's memory
#: as native doubles in one call (the per-tick sample; the same bits as six item assignments)
_PACK_B = struct.Struct(f"{pr.NBASIS}d").pack_into
_sin, _cos = math.sin, math.cos


#: the last half sway of a stop goes this far (a fraction of the last step's Sy)
STOP_SWAY = 0.5
#: ... or further, so that it stops the sway at no more than this deceleration (m/s^2):
#: about 3x what a linear inverted pendulum (CoM 0.75 m, ZMP on the ankle 0.0885 m out) does;
#: a faster sway (a larger alpha_1) would otherwise stop within a few milliseconds
STOP_DECEL = 4.0

#: a balanced double support shorter than this (s) ends where its end accelerations put it
SHORT_DSP = 0.05

#: the two-step horizon (:meth:`WalkGenerator._across_pair`) takes the next swing's
#: frame as this one's moved across (rad): for turns up to this, either step's or between
#: the feet
PAIR_TURN = math.radians(10)

#: the default pelvis height puts the hip-ankle distance at this fraction of the leg's reach
#: (knees bent by about 44 degrees), which for KHR-3 is 0.083 + 0.928 * 0.6 = 0.640 m
HEIGHT_FRACTION = 0.9283


class InfeasibleStepError(HubowalkError):
    """A step the balanced pelvis mode cannot make walkable: its modelled ZMP would leave
    the support sole (:attr:`balance.BalanceModel.refuse_beyond`)."""


@dataclass(frozen=True)
class GaitConfig:
    """Geometry the generator needs: where the ground is for the ankles and pelvis.

    Defaults are the built-in KHR-3 (models/README.md): ankle point 0.083 m above the sole,
    ankles 0.177 m apart (under the hips), pelvis point 0.640 m high while walking.
    """

    height: float = 0.64
    ankle_height: float = 0.083
    foot_spacing: float = 0.177
    crossing: CrossingMethod = "exact"
    first_swing: Side = "right"
    start_duration: float = 0.4
    stop_duration: float = 0.8
    pelvis: PelvisMode = "paper"
    balance: bl.BalanceModel = field(default_factory=bl.BalanceModel)
    #: the leg's reach, hip to ankle (m): the balanced mode keeps the pelvis within it
    reach: float = 0.6

    @classmethod
    def from_plan(cls, plan: Plan, ankle_height: float = 0.083, hip_spacing: float = 0.177,
                  reach: float = 0.6) -> "GaitConfig":
        """The plan's geometry, with what it leaves out taken from the robot: the ankle height
        above the sole, the spacing of the hips and the leg's reach (KHR-3 by default)."""
        height = plan.height if plan.height is not None \
            else ankle_height + HEIGHT_FRACTION * reach
        spacing = plan.foot_spacing if plan.foot_spacing is not None else hip_spacing
        # a built Plan has both durations (Plan.__post_init__ derives them when left out)
        assert plan.start_duration is not None and plan.stop_duration is not None
        return cls(height=height, ankle_height=ankle_height, foot_spacing=spacing,
                   crossing=plan.crossing, first_swing=plan.first_swing,
                   start_duration=plan.start_duration, stop_duration=plan.stop_duration,
                   pelvis=plan.pelvis, reach=reach)


@dataclass(frozen=True)
class StepRecord:
    """What one step became: its timing and the paper's quantities, world poses ``(x, y, yaw)``.

    ``b`` and ``f`` are the swing ankle's x~ at t1 (behind the support ankle, positive) and t2
    (ahead); ``t0`` is None when the swing ankle does not pass the support ankle.
    """

    index: int
    swing: Side
    t1: float
    t2: float
    t0: float | None
    b: float
    f: float
    step: Step
    support: tuple[float, float, float]
    landing: tuple[float, float, float]

    @property
    def t_end(self) -> float:
        """End of the double support that follows the swing."""
        return self.t2 + self.step.dsp_time


@dataclass(frozen=True)
class Piece:
    """One interval ``[t_start, t_end)`` on which every channel is ``coef @ B(u)``,
    ``u = (t - t_start) / duration`` (:mod:`profiles`). ``coef`` has shape (12, 6)."""

    kind: PhaseKind
    step: int
    t_start: float
    t_end: float
    omega: float
    coef: np.ndarray

    @property
    def duration(self) -> float:
        return self.t_end - self.t_start


def _monotone_knot_speed(v0: float, p1: float, v1: float, d1: float, p2: float, v2: float,
                         d2: float) -> float:
    """The pelvis speed at t0: the paper's ``beta |f - b|`` unless it would make one of the two
    cubics (p1 -> 0 over d1, 0 -> p2 over d2) run backward, then the largest that keeps both
    monotone.

    A cubic from ``p_a`` to ``p_b`` with end slopes ``m_a, m_b`` (times its duration, over
    ``p_b - p_a``) ``a, b >= 0`` is monotone when ``a + b <= 3`` (Fritsch and Carlson 1980),
    so ``v0 <= (3 - a1) (0 - p1) / d1`` and ``v0 <= (3 - b2) p2 / d2``. This only applies
    where the pelvis moves one way over the step (``-p1`` and ``p2`` of the sign of ``v0``);
    the paper's Fig. 5 and every steady walk are left exactly as printed.
    """
    if v0 == 0.0:
        return v0
    s = math.copysign(1.0, v0)
    gap1, gap2 = -p1 * s, p2 * s            # distances to go, in the walking direction
    if gap1 <= 0.0 or gap2 <= 0.0:
        return v0
    a1 = max(0.0, s * v1 * d1 / gap1)
    b2 = max(0.0, s * v2 * d2 / gap2)
    limit = min(max(0.0, 3.0 - a1) * gap1 / d1, max(0.0, 3.0 - b2) * gap2 / d2)
    return s * min(abs(v0), limit)


def _monotone_slope(p_a: float, v_a: float, p_b: float, d: float, direction: float) -> float:
    """The start slope ``a = v_a d / (p_b - p_a)`` of a cubic, in the walking direction
    (inf when the cubic must go the wrong way or nowhere)."""
    gap = direction * (p_b - p_a)
    if direction == 0.0:
        return 0.0
    if gap <= 0.0:
        return math.inf
    return max(0.0, direction * v_a * d / gap)


def _monotone_end(p_a: float, v_a: float, p_b: float, v_b: float, d: float,
                  direction: float) -> float:
    """Where a cubic must end so that it does not run backward: ``p_b`` (the paper's) when the
    cubic from ``(p_a, v_a)`` to ``(p_b, v_b)`` is monotone by the Fritsch-Carlson test
    ``a + b <= 3``; otherwise moved on in the walking direction just far enough that
    ``a + b = 3``. This acts only when the state handed over from a faster step is too fast
    to stop where the paper says; it never touches a walk with constant parameters."""
    if direction == 0.0:
        return p_b
    sa, sb = max(0.0, direction * v_a), max(0.0, direction * v_b)
    gap = direction * (p_b - p_a)
    need = (sa + sb) * d / 3.0
    if gap > 0.0 and gap >= need - 1e-15:
        return p_b
    return p_a + direction * max(need, gap, 0.0)


def _rot(theta: float) -> np.ndarray:
    c, s = math.cos(theta), math.sin(theta)
    return np.array([[c, -s], [s, c]])


def _wrap(angle: float) -> float:
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


#: a sub-piece of one swing: ``(tau_a, tau_b, coef)``, coef (6,) over its own u in [0, 1]
SubPiece = tuple[float, float, np.ndarray]


@dataclass(frozen=True)
class StepFrame:
    """The paper's local frame of one step (section II, Figs. 2 and 3) and what it fixes.

    x~ along the support foot's heading, origin on the support ankle ``s``; y~ across it.
    ``a`` is where the swing ankle lifts, ``l`` where it lands: ``l~ = (f, +-(spacing +
    side))``. ``b = -a~_x`` (behind the support ankle, positive) and ``f`` (ahead) are eq.
    (1)'s. Shapes: ``*_xy`` and ``*_loc`` (2,), ``R`` (2, 2) (support frame to world).
    """

    index: int
    swing: Side
    support: Side
    sigma_s: float          # the support leg's side (+1: left, +y)
    s_xy: np.ndarray
    s_yaw: float
    R: np.ndarray
    a_loc: np.ndarray
    a_yaw: float            # the swing ankle's yaw at lift-off, the short way round to l_yaw
    l_loc: np.ndarray
    l_xy: np.ndarray
    l_yaw: float
    b: float
    f: float
    t1: float
    Ts: float
    D: float
    th_b: float             # the pelvis heading at landing: the mean of the two ankle yaws

    @property
    def t2(self) -> float:
        return self.t1 + self.Ts


def step_frame(feet: dict[str, np.ndarray], swing: Side, step: Step, t1: float,
               foot_spacing: float, index: int) -> StepFrame:
    """Frame maths of one step: the support frame, the landing pose ``s + R(s_yaw) l~`` with
    ``l~ = (f, sigma_sw (spacing + side))`` and yaw ``s_yaw + turn``, and the paper's ``b``
    (``feet``: world ``(x, y, yaw)`` of each ankle, ``index`` the step's number)."""
    support: Side = "left" if swing == "right" else "right"
    sigma_sw = 1.0 if swing == "left" else -1.0   # the swing leg's side (+y: left)
    s_xy, s_yaw = feet[support][:2].copy(), float(feet[support][2])
    a_xy, a_yaw = feet[swing][:2].copy(), float(feet[swing][2])
    R = _rot(s_yaw)
    f = step.stride
    l_loc = np.array([f, sigma_sw * (foot_spacing + step.side)])
    l_xy = s_xy + R @ l_loc
    l_yaw = s_yaw + step.turn
    a_loc = R.T @ (a_xy - s_xy)
    b = -float(a_loc[0]) + 0.0   # + 0.0: no signed zero in the records
    return StepFrame(index=index, swing=swing, support=support, sigma_s=-sigma_sw, s_xy=s_xy,
                     s_yaw=s_yaw, R=R, a_loc=a_loc, a_yaw=l_yaw + _wrap(a_yaw - l_yaw),
                     l_loc=l_loc, l_xy=l_xy, l_yaw=l_yaw, b=b, f=f, t1=t1,
                     Ts=step.swing_time, D=step.dsp_time, th_b=0.5 * (s_yaw + l_yaw))


def paper_end_state(fr: StepFrame, step: Step) -> tuple[np.ndarray, np.ndarray]:
    """The paper's end conditions at t2 (eqs. (2) and (4)), world ``(p2, v2)`` (2,) each.

    In the frame of the pelvis heading at landing ``th_b`` (``e_b`` along, ``n_b`` across),
    with ``d`` the spacing of the ankles along ``e_b`` (``d = f`` when not turning)::

        v2 = alpha d e_b - sigma_s alpha_1 n_b        (eq. 2: alpha f; eq. 4: -alpha_1)
        p2 = (s + l)/2 - v2 D/2                       (eq. 2: f/2; eq. 4: 0, centre line)

    The ``- v2 D/2`` centres the double support's glide on the paper's point (``D = 0``:
    exactly the paper's ``P(t2) = f/2`` and the centre line).
    """
    e_b = np.array([math.cos(fr.th_b), math.sin(fr.th_b)])
    n_b = np.array([-math.sin(fr.th_b), math.cos(fr.th_b)])
    d = float((fr.l_xy - fr.s_xy) @ e_b)
    # a built Step has every derived key (Step.__post_init__)
    assert step.alpha is not None and step.sway_velocity is not None
    v2 = step.alpha * d * e_b - fr.sigma_s * step.sway_velocity * n_b
    p2 = 0.5 * (fr.s_xy + fr.l_xy) - 0.5 * fr.D * v2
    return p2, v2


def pelvis_x_eq2(fr: StepFrame, step: Step, p1: float, v1: float, p2: float, v2: float,
                 direction: float, method: CrossingMethod
                 ) -> tuple[list[SubPiece], float | None, float]:
    """Pelvis x~ of the paper mode: eq. (2), the cubic(s) of one swing, support frame.

    **Eq. (2)'s boundary conditions are set here.** With ``tau = (t - t1)/(t2 - t1)``:

    - ``P(t1) = -b/2``, ``P'(t1) = alpha b``: handed over by the step before (``p1``, ``v1``;
      exactly these with constant parameters and no double support);
    - ``P(t2) = f/2``, ``P'(t2) = alpha f``: ``p2``, ``v2`` from :func:`paper_end_state`;
    - when ``b f > 0`` (the swing ankle passes the support ankle, at ``t0``: eq. (3), solved
      exactly by :func:`crossing.crossing` unless ``method`` is ``"paper"``) two cubics,
      on ``[t1, t0]`` and ``[t0, t2]``, with ``P(t0) = 0`` and ``P'(t0) = beta |f - b|``
      signed like f.

    Guards (never acting on a walk with constant parameters, nor on Fig. 5): where
    ``beta |f - b|`` would make a cubic run backward, the knot speed is limited
    (:func:`_monotone_knot_speed`); where the handed-over state is too fast to stop where the
    paper says, the end moves on (:func:`_monotone_end`), or the knot at t0 is dropped.
    Returns the sub-pieces, t0 (None without a crossing) and the (possibly moved) end ``p2``.
    """
    t0: float | None = None
    x_pieces: list[SubPiece] | None = None
    Ts = fr.Ts
    b, f = fr.b, fr.f
    p2x = p2
    if crossing_exists(b, f):
        tau0 = crossing(b, f, method)
        if abs(tau0 - 0.5) < 1e-12:   # one knot, not a sliver of a piece between two
            tau0 = 0.5
        t0 = fr.t1 + tau0 * Ts
        d1, d2 = tau0 * Ts, (1.0 - tau0) * Ts
        if _monotone_slope(p1, v1, 0.0, d1, direction) <= 3.0:
            assert step.beta is not None  # a built Step has every derived key
            v0 = _monotone_knot_speed(math.copysign(step.beta * abs(f - b), f),
                                      p1, v1, d1, p2, v2, d2)
            p2x = _monotone_end(0.0, v0, p2, v2, d2, direction)
            x_pieces = [(0.0, tau0, pr.hermite(p1, 0.0, v1, v0, d1)),
                        (tau0, 1.0, pr.hermite(0.0, p2x, v0, v2, d2))]
    if x_pieces is None:
        p2x = _monotone_end(p1, v1, p2, v2, Ts, direction)
        x_pieces = [(0.0, 1.0, pr.hermite(p1, p2x, v1, v2, Ts))]
    return x_pieces, t0, p2x


def sway_eq4(fr: StepFrame, step: Step, p1: float, v1: float, p2: float, v2: float
             ) -> list[SubPiece]:
    """Pelvis y~ sway of the paper mode: eq. (4), two cubics about the centre line.

    With ``tm = (t1 + t2)/2`` and the centre line at ``mid1`` (t1) and ``mid2`` (t2), the
    sway (added to the centre-line cycloid by :meth:`WalkGenerator._add_swing`) has
    ``P(t1) = p1 - mid1`` (0 with the paper's hand-over), ``P'(t1) = v1`` (alpha_1 toward the
    support foot), ``P(tm) = Sy`` toward the support foot with ``P'(tm) = 0``, and
    ``P(t2) = p2 - mid2``, ``P'(t2) = v2`` (alpha_1 away from it, :func:`paper_end_state`).
    """
    mid1, mid2 = 0.5 * fr.a_loc[1], 0.5 * fr.l_loc[1]
    assert step.sway is not None  # a built Step has every derived key
    peak = fr.sigma_s * step.sway
    h = 0.5 * fr.Ts
    return [(0.0, 0.5, pr.hermite(p1 - mid1, peak, v1, 0.0, h)),
            (0.5, 1.0, pr.hermite(peak, p2 - mid2, 0.0, v2, h))]


#: the knots of the balanced sway (fractions of the swing): tm and two more in each half
_SWAY_KNOTS = [0.0, 1.0 / 6.0, 1.0 / 3.0, 0.5, 2.0 / 3.0, 5.0 / 6.0, 1.0]


def _zmp_pieces(knots: list[float], Ts: float, start: tuple[float, float, float | None],
                end: tuple[float, float, float | None], positions: dict[int, float],
                velocities: dict[int, float], gain: float | np.ndarray, tau2: float,
                known: np.ndarray, target: float,
                bounds: Band | None = None,
                end_speed_weight: float | None = None
                ) -> tuple[list[SubPiece], tuple[float, float, float], np.ndarray, np.ndarray,
                           float]:
    """Sub-pieces ``(tau_a, tau_b, coef)`` of :func:`balance.zmp_spline` over the swing's
    ``knots`` (fractions of ``Ts``), the value, speed and acceleration at the last, the
    knot values and speeds (n+1,) each, and the excess of the worst bound."""
    d = [(b - a) * Ts for a, b in zip(knots[:-1], knots[1:])]
    P, V, excess = bl.zmp_spline(knots, Ts, start, end, positions, velocities, gain, tau2,
                                 known, target, bounds, end_speed_weight)
    pieces = [(knots[k], knots[k + 1], pr.hermite(P[k], P[k + 1], V[k], V[k + 1], d[k]))
              for k in range(len(d))]
    a_end = bl.end_acceleration(P[-2], V[-2], P[-1], V[-1], d[-1])
    return pieces, (float(P[-1]), float(V[-1]), a_end), P, V, excess


Band = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]


def _band(rows: np.ndarray, lo: np.ndarray, hi: np.ndarray, weight: float,
          offset: np.ndarray | float = 0.0) -> Band:
    """``lo <= rows x + offset <= hi`` as :func:`balance.zmp_spline` takes it: rows (M, N),
    lower and upper bounds and a weight per row (M,) each."""
    return rows, lo - offset, hi - offset, np.full(len(rows), weight)


def _stack(*bands: Band) -> Band:
    return (np.vstack([b[0] for b in bands]), np.concatenate([b[1] for b in bands]),
            np.concatenate([b[2] for b in bands]), np.concatenate([b[3] for b in bands]))


def _cubic(p0: float, v0: float, p1: float, v1: float, d: float, u: np.ndarray) -> np.ndarray:
    """The cubic from ``(p0, v0)`` to ``(p1, v1)`` over ``d`` seconds at ``u`` in [0, 1]."""
    u2 = u * u
    u3 = u2 * u
    return ((2 * u3 - 3 * u2 + 1) * p0 + (3 * u2 - 2 * u3) * p1
            + d * ((u3 - 2 * u2 + u) * v0 + (u3 - u2) * v1))


@dataclass(frozen=True)
class LegsAt:
    """Both legs at the samples of a swing, support frame (:func:`legs_at`): for the
    support and the swing leg, the point ``c`` (M,) each axis the pelvis point is measured
    from (the ankle less the hip's offset, ``R(psi) (0, +-hip_offset)``), ``rho2`` (M,) the
    horizontal reach squared left above the ankle, the swing ankle's yaw ``cos``, ``sin``
    (M,) and the ankle roll's room ``tan(limit) r_z`` (M,)."""

    cx: tuple[np.ndarray, np.ndarray]
    cy: tuple[np.ndarray, np.ndarray]
    rho2: tuple[np.ndarray, np.ndarray]
    cos: tuple[np.ndarray, np.ndarray]
    sin: tuple[np.ndarray, np.ndarray]
    roll: tuple[np.ndarray, np.ndarray]


def legs_at(fr: "StepFrame", step: Step, cfg: "GaitConfig", tau: np.ndarray) -> LegsAt:
    """The legs' geometry at swing fractions ``tau`` (M,) that :func:`leg_bounds` needs.

    For a leg with its ankle at ``a`` (yaw ``theta``, height ``z``), its hip at
    ``p + R(psi) (0, +-hip_offset)`` (``psi`` the pelvis yaw, the mean of the ankles'), the
    hip seen from the ankle is ``r = R(theta)^T (p - c)``, ``c = a - R(psi) (0,
    +-hip_offset)``, and ``r_z = height - z``; the closed-form IK (:mod:`kinematics`) has
    the ankle roll ``atan2(r_y, r_z)`` and the reach ``|r|``."""
    bm = cfg.balance
    w = pr.TWO_PI * tau
    cyc = tau - np.sin(w) / pr.TWO_PI
    phi = (fr.a_yaw - fr.s_yaw) + (fr.l_yaw - fr.a_yaw) * cyc        # swing ankle's yaw
    sp, cp = np.sin(0.5 * phi), np.cos(0.5 * phi)
    t = math.tan(bm.ankle_roll)
    rz0 = cfg.height - cfg.ankle_height
    rz1 = rz0 - step.lift * 0.5 * (1.0 - np.cos(w))
    r2 = (cfg.reach - bm.reach_margin) ** 2
    h_s, h_w = fr.sigma_s * bm.hip_offset, -fr.sigma_s * bm.hip_offset
    ones = np.ones_like(tau)
    return LegsAt(
        cx=(h_s * sp, (fr.b + fr.f) * cyc - fr.b + h_w * sp),
        cy=(-h_s * cp, fr.a_loc[1] + (fr.l_loc[1] - fr.a_loc[1]) * cyc - h_w * cp),
        rho2=((r2 - rz0 * rz0) * ones, r2 - rz1 * rz1),
        cos=(ones, np.cos(phi)), sin=(0.0 * ones, np.sin(phi)),
        roll=(t * rz0 * ones, t * rz1))


def leg_bounds(legs: LegsAt, other: np.ndarray, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Where the pelvis point may be along ``axis`` (0: x~, 1: y~; support frame) at the
    samples of ``legs`` (:func:`legs_at`), given its other coordinate ``other`` (M,), for
    both legs to reach their ankles within the ankle roll limit: ``(lo, hi)`` (M,) each::

        |-sin(theta) (x - c_x) + cos(theta) (y - c_y)| <= tan(roll limit) r_z
        (x - c_x)^2 + (y - c_y)^2 <= (reach - margin)^2 - r_z^2

    the first only across (axis 1), both an interval in the coordinate sought.
    """
    lo = hi = None
    for i in (0, 1):
        cx, cy = legs.cx[i], legs.cy[i]
        if axis == 1:
            X = other - cx
            half = np.sqrt(np.maximum(0.0, legs.rho2[i] - X * X))
            s_ = legs.sin[i] * X
            c = legs.cos[i]
            lo_i = cy + np.maximum(-half, (s_ - legs.roll[i]) / c)
            hi_i = cy + np.minimum(half, (s_ + legs.roll[i]) / c)
        else:
            Y = other - cy
            half = np.sqrt(np.maximum(0.0, legs.rho2[i] - Y * Y))
            lo_i, hi_i = cx - half, cx + half
        lo = lo_i if lo is None else np.maximum(lo, lo_i)
        hi = hi_i if hi is None else np.minimum(hi, hi_i)
    assert lo is not None and hi is not None
    return lo, hi


def swing_ankle(fr: StepFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The swing ankle's x~, y~ and yaw over the swing (coefficients (6,) each, in tau).

    x~: eq. (1), the cycloid ``(b + f)(tau - sin(2 pi tau)/(2 pi)) - b``; y~: the "1 - cos"
    velocity profile (a cycloid) from where it lifted to where it lands; yaw: a cycloid from
    its old heading to ``s_yaw + turn``. All have zero velocity at t1 and t2."""
    return (pr.cycloid(-fr.b, fr.f), pr.cycloid(float(fr.a_loc[1]), float(fr.l_loc[1])),
            pr.cycloid(fr.a_yaw, fr.l_yaw))


class WalkGenerator:
    """The online generator: give it steps while it walks, sample it tick by tick.

    >>> gen = WalkGenerator(GaitConfig())
    >>> gen.push(Step(stride=0.1)); gen.push(Step(stride=0.1)); gen.push(Step())
    >>> pos = gen.sample(0.5)          # (12,) positions at t = 0.5 s, see CHANNELS

    A step is taken when the schedule reaches the end of the previous one (the first one at
    the end of the start phase; in the balanced mode the end of the previous swing, as the
    double support between them is shaped for it); give it any time before that with
    :meth:`push`. When the
    schedule reaches the end of a step and no step is queued, the generator stops: the stop
    phase brings the robot to rest and it stands still ever after.
    """

    def __init__(self, config: GaitConfig | None = None) -> None:
        self.config = config or GaitConfig()
        cfg = self.config
        half = 0.5 * cfg.foot_spacing
        # feet: (x, y, yaw) world, yaws unwrapped so that their mean stays continuous
        self._feet = {"left": np.array([0.0, half, 0.0]), "right": np.array([0.0, -half, 0.0])}
        self._p = np.zeros(2)   # pelvis x, y at the cursor
        self._v = np.zeros(2)   # pelvis x, y velocity at the cursor
        self._a = np.zeros(2)   # pelvis x, y acceleration at the cursor
        # how the state at the cursor was handed over: "balanced" (C2, by a balanced
        # double support or start), "jump" (no double support) or "paper"
        self._handover: Literal["balanced", "jump", "paper"] = "paper"
        #: how far past the sole's edge (m) the model put the ZMP of the balanced swings so
        #: far, at worst (negative: inside by that much)
        self.worst_beyond = -math.inf
        # the balanced mode builds a double support with the step that follows it: the
        # swing's (frame, step, p2, v2, a2) wait here for it
        self._pending_dsp: tuple[StepFrame, Step, np.ndarray, np.ndarray, np.ndarray] | None \
            = None
        # the state across the next double support is to hand over, chosen with the swing
        # before it (the two-step horizon): (the next step, position, speed, acceleration)
        self._planned: tuple[Step, float, float, float] | None = None
        # the last balanced step (or the start) was chosen with no step queued after it
        # (no two-step horizon)
        self._blind = False
        self._next_swing: Side = cfg.first_swing
        self._queue: deque[Step] = deque()
        self._cursor = 0.0      # end of the pieces built so far
        self._state: Literal["idle", "walking", "stopped"] = "idle"
        self._steps_taken = 0
        self._direction = 0.0
        self.pieces: list[Piece] = []
        self.records: list[StepRecord] = []
        self._starts: list[float] = []
        self._k = 0
        # the piece sampled last, (t_start, t_end, duration, omega, coef, kind, step, its
        # index, coef.dot): the next tick's time is most often on it (the per-tick fast path
        # of sample and swing_at, taken when _locate would start from it and find t on it)
        self._hot: tuple | None = None
        self._B = np.empty(pr.NBASIS)
        self._dB = np.empty(pr.NBASIS)
        self._pos = np.empty(NCH)
        self._vel = np.empty(NCH)

    # ------------------------------------------------------------------ feeding steps
    def push(self, step: Step) -> None:
        """Queue the next step. It must come before the schedule reaches its start.

        Raises:
            LateStepError: the generator has already stopped.
        """
        if self._state == "stopped":
            raise LateStepError(
                f"the walk stopped at t = {self._cursor:.3f} s because no step was queued; "
                "a step must be pushed before the moment it starts")
        self._queue.append(step)

    def extend(self, steps: Iterable[Step]) -> None:
        for step in steps:
            self.push(step)

    def finish(self) -> None:
        """Build every queued step and the stop phase now (the batch path)."""
        while self._state != "stopped":
            self._advance()

    @property
    def stopped(self) -> bool:
        """True once the stop phase has been built (no more steps are taken)."""
        return self._state == "stopped"

    @property
    def end_time(self) -> float:
        """End of the pieces built so far (the walk's end once :attr:`stopped`)."""
        return self._cursor

    @property
    def queued(self) -> int:
        return len(self._queue)

    # ------------------------------------------------------------------ sampling
    def sample(self, t: float) -> np.ndarray:
        """Positions of the 12 channels at schedule time ``t`` (shape (12,)).

        The returned array is the generator's own buffer, overwritten by the next call: copy it
        to keep it. Time may go back, but moving forward is the fast path.
        """
        h = self._hot
        if h is not None and h[0] <= t < h[1] and t < self._cursor and h[7] == self._k:
            # on the piece sampled last, before the next step is due: what _evaluate does
            # there, with the piece's constants kept (the same expressions, the same doubles)
            u = (t - h[0]) / h[2]
            w = h[3] * u
            uu = u * u
            B = self._B             # B(u), packed into the array's memory in one call
            _PACK_B(B, 0, 1.0, u, uu, uu * u, _sin(w), _cos(w))  # type: ignore[arg-type]  # an ndarray is a buffer (numpy's stubs lack __buffer__)
            return h[8](B, self._pos)   # coef.dot(B, out): np.dot's BLAS call, into _pos
        self._evaluate(t, want_velocity=False)
        return self._pos

    def sample_with_velocity(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """Positions and velocities (12,) each at ``t``; the generator's buffers."""
        self._evaluate(t, want_velocity=True)
        return self._pos, self._vel

    def _evaluate(self, t: float, want_velocity: bool) -> None:
        while t >= self._cursor and self._state != "stopped":
            self._advance()
        if not self.pieces:  # idle with nothing queued: standing
            self._standing_pose(self._pos)
            self._vel[:] = 0.0
            return
        k = self._locate(t)
        piece = self.pieces[k]
        d = piece.t_end - piece.t_start
        self._hot = (piece.t_start, piece.t_end, d, piece.omega, piece.coef, piece.kind,
                     piece.step, k, piece.coef.dot)
        u = (min(max(t, piece.t_start), piece.t_end) - piece.t_start) / d
        om = piece.omega
        w = om * u
        sw, cw = math.sin(w), math.cos(w)
        B = self._B
        B[0] = 1.0
        B[1] = u
        B[2] = u * u
        B[3] = B[2] * u
        B[4] = sw
        B[5] = cw
        np.dot(piece.coef, B, out=self._pos)
        if want_velocity:
            dB = self._dB
            inv = 1.0 / d
            dB[0] = 0.0
            dB[1] = inv
            dB[2] = 2.0 * u * inv
            dB[3] = 3.0 * u * u * inv
            dB[4] = om * cw * inv
            dB[5] = -om * sw * inv
            np.dot(piece.coef, dB, out=self._vel)

    def swing_at(self, t: float) -> tuple[PhaseKind | None, int, Side | None]:
        """(phase kind, step index, swinging leg or None) at schedule time ``t``, for what has
        been sampled; ``(None, -1, None)`` before anything was built."""
        h = self._hot
        if h is not None and h[0] <= t < h[1] and h[7] == self._k:   # on the piece sampled last
            return h[5], h[6], self.records[h[6]].swing if h[5] == "swing" else None
        if not self.pieces:
            return None, -1, None
        piece = self.pieces[self._locate(t)]
        if piece.kind == "swing":
            return piece.kind, piece.step, self.records[piece.step].swing
        return piece.kind, piece.step, None

    def _locate(self, t: float) -> int:
        pieces, k = self.pieces, self._k
        if k >= len(pieces):
            k = len(pieces) - 1
        if pieces[k].t_start <= t < pieces[k].t_end:
            return k
        if k + 1 < len(pieces) and pieces[k + 1].t_start <= t < pieces[k + 1].t_end:
            self._k = k + 1
            return k + 1
        k = bisect.bisect_right(self._starts, t) - 1
        self._k = k = min(max(k, 0), len(pieces) - 1)
        return k

    def _standing_pose(self, out: np.ndarray) -> None:
        cfg = self.config
        out[:] = 0.0
        out[PELVIS + X], out[PELVIS + Y] = self._p
        out[PELVIS + Z] = cfg.height
        for side, base in _BODY.items():
            fx, fy, fyaw = self._feet[side]
            out[base + X], out[base + Y], out[base + Z], out[base + YAW] = \
                fx, fy, cfg.ankle_height, fyaw
        out[PELVIS + YAW] = 0.5 * (self._feet["left"][2] + self._feet["right"][2])

    # ------------------------------------------------------------------ building pieces
    def _add(self, kind: PhaseKind, step: int, t0: float, t1: float, coef: np.ndarray,
             omega: float = pr.TWO_PI) -> None:
        self.pieces.append(Piece(kind, step, t0, t1, omega, coef))
        self._starts.append(t0)

    def _advance(self) -> None:
        if self._state == "idle":
            if not self._queue:
                self._state = "stopped"
                return
            self._build_start(self._queue[0])
            self._state = "walking"
        elif self._queue:
            step = self._queue.popleft()
            if self._pending_dsp is not None:
                self._balanced_dsp(*self._pending_dsp, following=step)
            self._build_step(step)
        else:
            if self._pending_dsp is not None:
                self._balanced_dsp(*self._pending_dsp, following=None)
            self._build_stop()
            self._state = "stopped"

    def _feet_coef(self, coef: np.ndarray, skip: str | None = None) -> None:
        """Constant coefficients for the feet that stand still (all but ``skip``)."""
        z = self.config.ankle_height
        for side, base in _BODY.items():
            if side == skip:
                continue
            fx, fy, fyaw = self._feet[side]
            coef[base + X, 0] = fx
            coef[base + Y, 0] = fy
            coef[base + Z, 0] = z
            coef[base + YAW, 0] = fyaw

    def _still(self, t0: float, t1: float, p: np.ndarray, heading: float) -> None:
        """A piece on which everything stands still, the pelvis at ``p``."""
        coef = np.zeros((NCH, pr.NBASIS))
        self._feet_coef(coef)
        coef[PELVIS + X, 0], coef[PELVIS + Y, 0] = p
        coef[PELVIS + Z, 0] = self.config.height
        coef[PELVIS + YAW, 0] = heading
        self._add("start" if not self.records else "stop", -1, t0, t1, coef)

    def _pelvis_pieces(self, kind: PhaseKind, t0: float, durations: list[float],
                       x_coef: np.ndarray | list[np.ndarray], y_pieces: list[np.ndarray],
                       heading: float, origin: np.ndarray, omega: float = pr.TWO_PI) -> None:
        """Pieces where only the pelvis moves: along the heading by one cubic ``x_coef`` over
        the whole phase (or one profile per piece, a list), across it by one profile per
        piece (in a frame at ``origin``); ``omega`` the pieces' frequency."""
        cfg = self.config
        c, s_ = math.cos(heading), math.sin(heading)
        total = sum(durations)
        start = 0.0
        for i, (d, cy) in enumerate(zip(durations, y_pieces)):
            cx = x_coef[i] if isinstance(x_coef, list) else \
                pr.restrict(x_coef, start / total, d / total)
            coef = np.zeros((NCH, pr.NBASIS))
            self._feet_coef(coef)
            coef[PELVIS + X] = c * cx - s_ * cy
            coef[PELVIS + Y] = s_ * cx + c * cy
            coef[PELVIS + X, 0] += origin[0]
            coef[PELVIS + Y, 0] += origin[1]
            coef[PELVIS + Z, 0] = cfg.height
            coef[PELVIS + YAW, 0] = heading
            self._add(kind, -1, t0 + start, t0 + start + d, coef, omega)
            start += d

    @staticmethod
    def _split(T: float, parabola: float) -> tuple[float, float]:
        """Durations of the smooth shift and of the parabola in a start or stop phase of
        length ``T``: the parabola keeps its length when it leaves the shift at least 40 %."""
        b = min(parabola, 0.6 * T)
        return T - b, b

    def _build_start(self, first: Step) -> None:
        """Standing to the first lift-off: a sway that sets the pelvis going.

        The paper's first swing starts with the pelvis crossing toward the support foot at
        speed alpha_1, so the start phase is the half sway that would have come before it:
        the pelvis shifts smoothly (rest to rest) toward the first swing foot by the first
        step's Sy, then swings back toward the support foot with constant acceleration (a
        parabola, the mirror of the sway's first half) and lifts off crossing at alpha_1,
        ``alpha_1 D/2`` past the centre line (``D`` the first step's double support), which is
        the state every later step starts from. Both feet stand all the while.
        """
        cfg = self.config
        T = cfg.start_duration
        sigma_s = 1.0 if cfg.first_swing == "right" else -1.0   # support left: toward +y
        if (first.pelvis or cfg.pelvis) == "balanced":
            self._build_start_balanced(first, sigma_s)
            return
        # a built Step has every derived key (Step.__post_init__)
        assert first.sway_velocity is not None and first.sway is not None
        speed = first.sway_velocity
        e = 0.5 * speed * first.dsp_time
        heading = 0.5 * (self._feet["left"][2] + self._feet["right"][2])
        t0 = self._cursor
        origin = self._p.copy()
        if speed <= 0.0:
            self._still(t0, t0 + T, origin, heading)
            self._cursor = t0 + T
            return
        peak = first.sway
        Ta, Tb = self._split(T, 2.0 * (peak + e) / speed)
        peak = 0.5 * speed * Tb - e          # the parabola's rest point for that duration
        y_pieces = [pr.hermite(0.0, -sigma_s * peak, 0.0, 0.0, Ta),
                    pr.hermite(-sigma_s * peak, sigma_s * e, 0.0, sigma_s * speed, Tb)]
        self._pelvis_pieces("start", t0, [Ta, Tb], pr.constant(0.0), y_pieces, heading, origin)
        n = np.array([-math.sin(heading), math.cos(heading)])
        self._p = origin + sigma_s * e * n
        self._v = sigma_s * speed * n
        self._cursor = t0 + T

    def _build_step(self, step: Step) -> None:
        """One step: the swing (t1 to t2) and the double support after it (t2 to t2 + D).

        The frame maths is :func:`step_frame`; the swing ankle :func:`swing_ankle` (eq. 1);
        the pelvis either the paper's (:func:`paper_end_state`, :func:`pelvis_x_eq2`,
        :func:`sway_eq4`) or the balanced mode's (:meth:`_balanced_pelvis`); the pieces are
        assembled in the world frame by :meth:`_add_swing`.
        """
        cfg = self.config
        fr = step_frame(self._feet, self._next_swing, step, self._cursor, cfg.foot_spacing,
                        self._steps_taken)
        if fr.f != 0.0 or fr.b != 0.0:   # the way the walk goes, kept through steps in place
            self._direction = math.copysign(1.0, fr.f if fr.f != 0.0 else fr.b)
        mode = step.pelvis or cfg.pelvis
        # the pelvis state handed over, in the support frame (origin on the support ankle)
        p1_loc, v1_loc = fr.R.T @ (self._p - fr.s_xy), fr.R.T @ self._v
        a1_loc = fr.R.T @ self._a
        if mode == "balanced":
            x_pieces, y_pieces, t0, end = self._balanced_pelvis(fr, step, p1_loc, v1_loc,
                                                                a1_loc)
        else:
            p2, v2 = paper_end_state(fr, step)
            p2_loc, v2_loc = fr.R.T @ (p2 - fr.s_xy), fr.R.T @ v2
            # b f < 0 turns the walk around: the pelvis is meant to reverse, nothing to guard
            direction = self._direction if fr.b * fr.f >= 0.0 else 0.0
            x_pieces, t0, p2x = pelvis_x_eq2(fr, step, p1_loc[0], v1_loc[0], p2_loc[0],
                                             v2_loc[0], direction, cfg.crossing)
            if p2x != p2_loc[0]:     # the end moved on: hand the moved state to what follows
                p2 = p2 + (p2x - p2_loc[0]) * fr.R[:, 0]
                p2_loc = fr.R.T @ (p2 - fr.s_xy)
            y_pieces = sway_eq4(fr, step, p1_loc[1], v1_loc[1], p2_loc[1], v2_loc[1])
            end = None
        self._add_swing(fr, step, x_pieces, y_pieces, centre_line=mode != "balanced")
        self._feet[fr.swing] = np.array([fr.l_xy[0], fr.l_xy[1], fr.l_yaw])
        if mode == "balanced":
            assert end is not None
            p2b, v2b, a2b = end
            if fr.D > 0.0:   # shaped for the step that follows: built with it (_advance)
                self._pending_dsp = (fr, step, p2b, v2b, a2b)
                self._p, self._v, self._a = p2b, v2b, a2b
                self._cursor = fr.t2
            else:            # the next step starts from the swing's end, its acceleration
                self._p, self._v, self._a = p2b, v2b, a2b     # jumps (the ZMP changes foot)
                self._handover = "jump"
                self._cursor = fr.t2
        elif fr.D > 0.0 and self._queue and \
                (self._queue[0].pelvis or cfg.pelvis) == "balanced":
            # a paper step handing over to a balanced one already queued: the double support
            # between them is the balanced mode's, shaped for the step that follows (the
            # paper's glide ends on the centre line too slow, and with no acceleration, for
            # the pelvis to come over the next support foot: the ZMP would leave its sole)
            last = self.pieces[-1]
            p2b, v2b, a2b = (np.array(c) for c in zip(*(
                pr.end_state(last.coef[PELVIS + i], last.duration, last.omega)
                for i in (X, Y))))
            self._pending_dsp = (fr, step, p2b, v2b, a2b)
            self._p, self._v, self._a = p2b, v2b, a2b
            self._cursor = fr.t2
        else:
            self._paper_dsp(fr, step, p2, v2)
        self.records.append(StepRecord(
            index=fr.index, swing=fr.swing, t1=fr.t1, t2=fr.t2, t0=t0, b=fr.b, f=fr.f,
            step=step, support=(float(fr.s_xy[0]), float(fr.s_xy[1]), fr.s_yaw),
            landing=(float(fr.l_xy[0]), float(fr.l_xy[1]), fr.l_yaw)))
        self._steps_taken += 1
        self._next_swing = fr.support

    def _add_swing(self, fr: "StepFrame", step: Step, x_pieces: list[SubPiece],
                   y_pieces: list[SubPiece], centre_line: bool = True) -> None:
        """Coefficient assembly of one swing, in the world frame.

        Each piece is cut where any of the sub-pieces ends (t0 in x~, tm in y~); on each, the
        pelvis is ``s + R(s_yaw) (x~, centre + y~)`` (``centre``: the cycloid between the
        centre lines at t1 and t2), the swing ankle the same rotation of eq. (1) and its y~
        and yaw cycloids (:func:`swing_ankle`), lifted by :func:`profiles.lift`; the pelvis
        yaw the mean of the two ankles' yaws, the pelvis height constant. Without
        ``centre_line`` the y~ sub-pieces are the whole y~ (the balanced mode).
        """
        cfg = self.config
        mid1, mid2 = 0.5 * fr.a_loc[1], 0.5 * fr.l_loc[1]
        centre = pr.cycloid(mid1, mid2) if centre_line else pr.constant(0.0)
        ank_x, ank_y, ank_yaw = swing_ankle(fr)
        cos_s, sin_s = math.cos(fr.s_yaw), math.sin(fr.s_yaw)
        breaks = sorted({0.0, 1.0} | {a for a, _, _ in x_pieces} | {a for a, _, _ in y_pieces})
        if not centre_line:   # balanced: no sliver of a piece between two knots a hair apart
            breaks = [x for i, x in enumerate(breaks) if i == 0 or x - breaks[i - 1] > 1e-9]
            breaks[-1] = 1.0
        sb = _BODY[fr.swing]
        s_xy, Ts = fr.s_xy, fr.Ts
        # on Python floats (profiles.restrict_values): the same operations as on the
        # coefficient arrays, element by element, at a fraction of the cost
        rv = pr.restrict_values
        x_l = [(a, z, c.tolist()) for a, z, c in x_pieces]
        y_l = [(a, z, c.tolist()) for a, z, c in y_pieces]
        centre_l, ank_l = centre.tolist(), [c.tolist() for c in (ank_x, ank_y, ank_yaw)]
        lift_l = pr.lift(step.lift).tolist()
        sx0, sx1 = float(s_xy[0]), float(s_xy[1])
        height, ankle_height, half_yaw = cfg.height, cfg.ankle_height, 0.5 * fr.s_yaw

        # the rows of a piece's coefficients (NCH, 6): the standing foot and the pelvis
        # height constant (as _feet_coef writes them), the rest set piece by piece
        rows: list[list[float]] = [[0.0] * pr.NBASIS for _ in range(NCH)]
        rows[PELVIS + Z][0] = height
        stand = _BODY[fr.support]
        for i, v in zip((X, Y, Z, YAW), (self._feet[fr.support][0], self._feet[fr.support][1],
                                         ankle_height, self._feet[fr.support][2])):
            rows[stand + i][0] = float(v)

        def part(pieces: list[tuple[float, float, list[float]]], lo: float, hi: float
                 ) -> list[float]:
            a, z, c = next(p for p in pieces if p[0] <= 0.5 * (lo + hi) <= p[1])
            return rv(c, (lo - a) / (z - a), (hi - lo) / (z - a))

        for lo, hi in zip(breaks[:-1], breaks[1:]):
            w = hi - lo
            cx = part(x_l, lo, hi)
            cy = [p + q for p, q in zip(rv(centre_l, lo, w), part(y_l, lo, hi))]
            a_x, a_y, a_yaw = (rv(c, lo, w) for c in ank_l)
            px = [cos_s * p - sin_s * q for p, q in zip(cx, cy)]
            py = [sin_s * p + cos_s * q for p, q in zip(cx, cy)]
            px[0] += sx0
            py[0] += sx1
            ax = [cos_s * p - sin_s * q for p, q in zip(a_x, a_y)]
            ay = [sin_s * p + cos_s * q for p, q in zip(a_x, a_y)]
            ax[0] += sx0
            ay[0] += sx1
            az = rv(lift_l, lo, w)
            az[0] += ankle_height
            pyaw = [0.5 * p for p in a_yaw]
            pyaw[0] += half_yaw
            rows[PELVIS + X], rows[PELVIS + Y], rows[PELVIS + YAW] = px, py, pyaw
            rows[sb + X], rows[sb + Y], rows[sb + Z], rows[sb + YAW] = ax, ay, az, a_yaw
            coef = np.array(rows)                                        # (NCH, 6)
            self._add("swing", fr.index, fr.t1 + lo * Ts, fr.t1 + hi * Ts, coef, pr.TWO_PI * w)

    def _paper_dsp(self, fr: "StepFrame", step: Step, p2: np.ndarray, v2: np.ndarray) -> None:
        """Double support of the paper mode: a constant-velocity glide ``p2 + v2 (t - t2)``,
        centred on the midpoint of the feet (:func:`paper_end_state`)."""
        D = fr.D
        if D > 0.0:
            coef = np.zeros((NCH, pr.NBASIS))
            self._feet_coef(coef)
            coef[PELVIS + X] = pr.linear(p2[0], v2[0] * D)
            coef[PELVIS + Y] = pr.linear(p2[1], v2[1] * D)
            coef[PELVIS + Z, 0] = self.config.height
            coef[PELVIS + YAW, 0] = fr.th_b
            self._add("dsp", fr.index, fr.t2, fr.t2 + D, coef)
        self._p = p2 + D * v2
        self._v = v2
        self._a = np.zeros(2)
        self._handover = "paper" if D > 0.0 else "jump"
        self._cursor = fr.t2 + D

    # ------------------------------------------------------------------ balanced mode
    def _legs(self, step: Step) -> bl.LegLimits:
        """The limits a steady ``step`` keeps (:class:`balance.LegLimits`)."""
        cfg, bm = self.config, self.config.balance
        return bl.LegLimits(height=cfg.height - cfg.ankle_height,
                            reach=cfg.reach - bm.reach_margin, lift=step.lift,
                            hip_offset=bm.hip_offset, tan_roll=math.tan(bm.ankle_roll))

    def _balanced_pelvis(self, fr: "StepFrame", step: Step, p1: np.ndarray, v1: np.ndarray,
                         a1: np.ndarray) -> tuple[list[SubPiece], list[SubPiece], float | None,
                                                  tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The pelvis of one swing in the balanced mode (:mod:`balance`), support frame.

        Each axis is a C2 chain of cubics from the state handed over at t1 (position, speed,
        acceleration) to the position and speed this step has at t2 in steady walking
        (:func:`balance.steady_x`, :func:`balance.steady_y`, in the frame of the pelvis
        heading at landing), the end acceleration free; of all such chains, the one whose
        modelled ZMP stays nearest the support ankle (:func:`balance.zmp_spline`). The
        paper's knots are kept:

        - x~ (eq. 2): ``P(t0) = 0`` where the swing ankle passes the support ankle, with two
          more knots on each side of it; without a crossing (or one within
          :data:`balance.MIN_KNOT_FRACTION` of an end) five cubics over the swing. The
          model's quadratic terms are linearised about the cubic from start to end. A walk in
          place that is at rest along stays still along;
        - y~ (eq. 4): ``P'(tm) = 0``, the whole y~ (the centre line's motion in a side step
          included), two more knots in each half; the sway ``P(tm)`` is what the ZMP wants,
          held within :func:`balance.sway_limits`.

        **Bounds**, at every sample of the chains (:func:`balance.sample_fractions`, the
        knots included), held by :func:`balance.zmp_spline`'s penalties: the modelled ZMP
        inside the support sole less :attr:`balance.BalanceModel.zmp_margin`; both legs
        within their reach and the ankle roll limit (:func:`leg_bounds`, the closed-form
        IK's ``|r|`` and ``atan2(r_y, r_z)``: linear or an interval in one coordinate given
        the other), weighted far above the ZMP's. x~ is solved first with y~ guessed (the
        cubic from start to end), y~ with x~ as solved; when the reach bound along came
        near, x~ again with y~ as solved. Where a double support follows, the end speed is
        asked for, not imposed (:data:`balance.END_SPEED_WEIGHT`). When the state handed
        over has no acceleration to join (no double support before this step: there the
        ZMP must jump from one sole to the other) the start acceleration is free.

        **Refusal:** when, with the legs within their limits, the model still puts the ZMP
        further than :attr:`balance.BalanceModel.refuse_beyond` past the sole's edge, the
        step is refused (:class:`InfeasibleStepError`, naming it) rather than planned off
        the sole.

        Returns the x~ and y~ sub-pieces, t0 (None when the ankle does not pass), and the
        state ``(p, v, a)`` at t2 (world).
        """
        bm = self.config.balance
        Ts, D = fr.Ts, fr.D
        sigma = fr.sigma_s
        mid1, mid2 = 0.5 * fr.a_loc[1], 0.5 * fr.l_loc[1]
        if self._handover == "jump":
            a1 = np.array([bl.steady_x(fr.b, Ts, D, bm, self._legs(step)).a1,
                           sigma * bl.steady_y(abs(mid1), Ts, D, bm, self._legs(step)).a1])
        sx = bl.steady_x(fr.f, Ts, D, bm, self._legs(step))
        sy = bl.steady_y(abs(mid2), Ts, D, bm, self._legs(step))
        # x~: eq. (2)'s knot P(t0) = 0, the speeds chosen for C2 and the steady end
        t0: float | None = None
        tau0 = crossing(fr.b, fr.f, self.config.crossing) if crossing_exists(fr.b, fr.f) \
            else None
        if tau0 is not None:
            if abs(tau0 - 0.5) < 1e-9:   # the knot at tm, not a sliver of a piece beside it
                tau0 = 0.5
            t0 = fr.t1 + tau0 * Ts
        if tau0 == 0.5:
            knots_x, fixed_x = _SWAY_KNOTS, {3: 0.0}
        elif tau0 is not None and min(tau0, 1.0 - tau0) >= bl.MIN_KNOT_FRACTION:
            knots_x = [0.0, tau0 / 3.0, 2.0 * tau0 / 3.0, tau0, (1.0 + 2.0 * tau0) / 3.0,
                       (2.0 + tau0) / 3.0, 1.0]
            fixed_x = {3: 0.0}
        else:
            knots_x = [0.0, 0.2, 0.4, 0.6, 0.8, 1.0]
            fixed_x = {}
        # the steady state at t2, in the frame of the pelvis heading at landing (the frame
        # of the double support that follows, so that a turn does not kink it)
        R_b = _rot(fr.th_b)
        m = 0.5 * (fr.s_xy + fr.l_xy)
        p_end = fr.R.T @ (m + R_b @ np.array([-(0.5 * fr.f + sx.p1), sigma * sy.e]) - fr.s_xy)
        v_end = fr.R.T @ R_b @ np.array([sx.v1, -sigma * sy.v1])
        a_start: list[float | None] = [None, None] if self._handover == "jump" \
            else [float(a1[0]), float(a1[1])]
        tx = bl.sample_fractions(knots_x)
        # the swing ankle at the samples: x~ (eq. 1) and its acceleration, the lift's
        w = pr.TWO_PI * tx
        sx_pos = (fr.b + fr.f) * (tx - np.sin(w) / pr.TWO_PI) - fr.b
        sx_acc = (fr.b + fr.f) * pr.TWO_PI * np.sin(w) / Ts ** 2
        lift_acc = step.lift * 0.5 * pr.TWO_PI ** 2 * np.cos(w) / Ts ** 2
        known_x = (bm.swing_x * sx_pos + bm.swing_acc_x * sx_acc + bm.lift_acc_x * lift_acc
                   + bm.quad_ss * sx_pos ** 2 + bm.offset_x)
        args_x: tuple[tuple[float, float, float | None], tuple[float, float, float | None],
                      dict[int, float], dict[int, float]] \
            = ((p1[0], v1[0], a_start[0]), (p_end[0], v_end[0], None), fixed_x, {})
        # the model's quadratic terms, linearised about the cubic from the start to the end
        gain = bm.gain_x + bm.quad_xs * sx_pos
        x0 = _cubic(p1[0], v1[0], p_end[0], v_end[0], Ts, tx)
        val_x, acc_x = bl.chain_rows(knots_x, Ts)
        lin_gain = gain + 2.0 * bm.quad_xx * x0
        lin_known = known_x - bm.quad_xx * x0 ** 2
        zmp_rows_x = lin_gain[:, None] * val_x - bm.tau2_x * acc_x
        zx = _band(zmp_rows_x, np.full(len(tx), bm.zmp_margin - bm.sole_back),
                   np.full(len(tx), bm.sole_front - bm.zmp_margin), bl.ZMP_WEIGHT, lin_known)
        # y~: eq. (4)'s knot P'(tm) = 0 (of the whole y~: the centre line moves in a side
        # step); the peak Sy = P(tm) what the ZMP wants, within balance.sway_limits
        knots_y = knots_x if tau0 == 0.5 else _SWAY_KNOTS   # the same pieces when they can
        ty = bl.sample_fractions(knots_y)
        wy = pr.TWO_PI * ty
        dy = float(fr.l_loc[1] - fr.a_loc[1])
        known_y = (bm.swing_y * (fr.a_loc[1] + dy * (ty - np.sin(wy) / pr.TWO_PI))
                   + bm.swing_acc_y * dy * pr.TWO_PI * np.sin(wy) / Ts ** 2)
        d_m = 0.5 * (abs(mid1) + abs(mid2))
        args = ((p1[1], v1[1], a_start[1]), (p_end[1], v_end[1], None))
        assert step.sway is not None  # a built Step has every derived key
        lo, hi = bl.sway_limits(step.sway)
        val_y, acc_y = bl.chain_rows(knots_y, Ts)
        zy = _band(bm.gain_y * val_y - bm.tau2_y * acc_y,
                   np.full(len(ty), bm.zmp_margin - bm.sole_half_width),
                   np.full(len(ty), bm.sole_half_width - bm.zmp_margin), bl.ZMP_WEIGHT,
                   known_y)
        # the sway sway = sigma P(tm) + d_m within [lo, hi]: a bound on the knot's value
        km = knots_y.index(0.5)
        row = np.zeros((1, len(val_y[0])))
        row[0, km] = sigma
        zs = _band(row, np.array([lo - d_m]), np.array([hi - d_m]), bl.ZMP_WEIGHT)
        # the pelvis across, first guessed: the cubic from the start to the end
        y_guess = _cubic(p1[1], v1[1], p_end[1], v_end[1], Ts, tx)
        at_rest = fr.b == 0.0 and fr.f == 0.0 and v1[0] == 0.0 and v_end[0] == 0.0 \
            and abs(p_end[0] - p1[0]) < 1e-12 and (a_start[0] or 0.0) == 0.0
        soft_end = bl.END_SPEED_WEIGHT if D > 0.0 else None
        legs_x = legs_at(fr, step, self.config, tx)
        legs_y = legs_x if knots_y is knots_x else legs_at(fr, step, self.config, ty)
        ahead = self._ahead(fr, step)
        self._planned = None
        for _ in range(2):
            if at_rest:
                # in place and at rest along: the pelvis stays (the swing leg's lift moves
                # the ZMP a few mm, not worth a pelvis that rocks back and forth)
                x_pieces = [(0.0, 1.0, pr.constant(float(p1[0])))]
                x_end = (float(p1[0]), 0.0, 0.0)
                x_tx, x_ty = np.full(len(tx), float(p1[0])), np.full(len(ty), float(p1[0]))
            else:
                # the ZMP inside the sole, the legs within reach (the pelvis across as
                # guessed), at the samples
                lo_x, hi_x = leg_bounds(legs_x, y_guess, 0)
                bounds_x = _stack(zx, _band(val_x, lo_x, hi_x, bl.LEG_WEIGHT))
                x_pieces, x_end, Px, Vx, _ = _zmp_pieces(
                    knots_x, Ts, *args_x, lin_gain, bm.tau2_x, lin_known, bm.offset_x,
                    bounds_x, soft_end)
                xs = np.concatenate([Px, Vx])
                if soft_end is not None:
                    z_ = zx[0] @ xs
                    if max((z_ - zx[2]).max(), (zx[1] - z_).max()) > 0.0:
                        # the end speed asked for pushed the ZMP past its bound: land
                        # slower or faster rather (the double support takes what it gets)
                        x_pieces, x_end, Px, Vx, _ = _zmp_pieces(
                            knots_x, Ts, *args_x, lin_gain, bm.tau2_x, lin_known,
                            bm.offset_x, bounds_x, soft_end * bl.END_SPEED_RELAX)
                        xs = np.concatenate([Px, Vx])
                x_tx = val_x @ xs
                x_ty = x_tx if knots_y is knots_x else \
                    bl.spline_values(knots_x, Ts, Px, Vx, ty)
            # across: the ZMP inside the sole, the sway in range, the legs within reach and
            # their ankle roll limits (the pelvis along as just chosen), at the samples
            lo_y, hi_y = leg_bounds(legs_y, x_ty, 1)
            bounds_y = _stack(zy, zs, _band(val_y, lo_y, hi_y, bl.LEG_WEIGHT))
            pair = None if ahead is None else self._across_pair(
                fr, step, ahead, knots_y, args, km, known_y, bounds_y, x_end, Ts)
            if pair is not None:
                Py, Vy, self._planned = pair
                d_y = [(b_ - a_) * Ts for a_, b_ in zip(knots_y[:-1], knots_y[1:])]
                y_pieces = [(knots_y[k], knots_y[k + 1],
                             pr.hermite(Py[k], Py[k + 1], Vy[k], Vy[k + 1], d_y[k]))
                            for k in range(len(d_y))]
                y_end = (float(Py[-1]), float(Vy[-1]),
                         bl.end_acceleration(Py[-2], Vy[-2], Py[-1], Vy[-1], d_y[-1]))
            else:
                y_pieces, y_end, Py, Vy, _ = _zmp_pieces(knots_y, Ts, *args, {}, {km: 0.0},
                                                         bm.gain_y, bm.tau2_y, known_y, 0.0,
                                                         bounds_y, soft_end)
            ys = np.concatenate([Py, Vy])
            if at_rest or np.minimum(hi_x - x_tx, x_tx - lo_x).min() > 0.02:
                break
            # the reach along was bounded with the pelvis across as guessed, and came near
            # it: again with the one chosen, when that moves the bound
            y_now = val_y @ ys if knots_y is knots_x else \
                bl.spline_values(knots_y, Ts, Py, Vy, tx)
            lo2, hi2 = leg_bounds(legs_x, y_now, 0)
            if (x_tx - hi2).max() <= 1e-4 and (lo2 - x_tx).max() <= 1e-4:
                break
            y_guess = y_now
        # what the model says of the result: refuse a step whose ZMP it puts off the sole
        z_y = zy[0] @ ys
        beyond = float(max((z_y - zy[2]).max(), (zy[1] - z_y).max()))
        axis = "across"
        if not at_rest:
            # along, the model itself (not linearised): its quadratic terms at the chain
            p_s, a_s = val_x @ xs, acc_x @ xs
            z_s = gain * p_s + bm.quad_xx * p_s ** 2 - bm.tau2_x * a_s + known_x
            bx_ = float(max((z_s - (bm.sole_front - bm.zmp_margin)).max(),
                            ((bm.zmp_margin - bm.sole_back) - z_s).max()))
            if bx_ > beyond:
                beyond, axis = bx_, "along"
        beyond -= bm.zmp_margin
        self.worst_beyond = max(self.worst_beyond, beyond)
        # where the stance changes width (a side step begun or closed) the legs work at
        # their roll limits, away from the walks the model was fitted on: no benefit of
        # its doubt across (refuse_beyond_across)
        before = self.records[-1].step.side if self.records else 0.0
        limit = bm.refuse_beyond_across if axis == "across" and step.side != before \
            else bm.refuse_beyond
        if beyond > limit:
            why = ""
            if self._blind and step.side != before:
                what = f"step {fr.index - 1}" if fr.index else "the start"
                nxt = "this one" if fr.index else "step 1"
                why = (f"; {what} was chosen before {nxt} was pushed: push each step before "
                       "the swing ahead of it starts, so that the two are chosen together")
            raise InfeasibleStepError(
                f"step {fr.index} ({fr.swing} swing, t = {fr.t1:.3f} s): the balanced pelvis "
                f"cannot keep the ZMP on the support sole ({axis} it would be "
                f"{beyond * 1000:.0f} mm past its edge, with the legs within their limits): "
                f"a {step.period:.3g} s step of stride {step.stride:.3g} m, side "
                f"{step.side:.3g} m after a stride of {fr.b:.3g} m; shorten the stride or the "
                "side step, or "
                f"bring the period nearer the steps around it{why}")
        # whether the next step was unknown when this one was chosen
        self._blind = not self._queue
        R = fr.R
        p2 = fr.s_xy + R @ np.array([x_end[0], y_end[0]])
        v2 = R @ np.array([x_end[1], y_end[1]])
        a2 = R @ np.array([x_end[2], y_end[2]])
        return x_pieces, y_pieces, t0, (p2, v2, a2)

    def _ahead(self, fr: "StepFrame", step: Step) -> "StepFrame | None":
        """The frame of the next step when this one's across axis is chosen with it (the
        two-step horizon, :meth:`_across_pair`): the next step queued, balanced, neither
        turning by more than :data:`PAIR_TURN` (the next support frame is then taken as
        this one moved), a double support between them, and the stance width changing (a
        side step begun or closed; in steady walking the steady state is the one the next
        step needs). Otherwise None: this swing is chosen alone."""
        if not self._queue or fr.D <= 0.0 or abs(step.turn) > PAIR_TURN:
            return None
        nxt = self._queue[0]
        if (nxt.pelvis or self.config.pelvis) != "balanced" or abs(nxt.turn) > PAIR_TURN \
                or nxt.side == step.side or abs(fr.a_yaw - fr.s_yaw) > PAIR_TURN:
            return None
        feet = {k: v.copy() for k, v in self._feet.items()}
        feet[fr.swing] = np.array([fr.l_xy[0], fr.l_xy[1], fr.l_yaw])
        return step_frame(feet, fr.support, nxt, fr.t2 + fr.D, self.config.foot_spacing,
                          fr.index + 1)

    def _across_pair(self, fr: "StepFrame", step: Step, nf: "StepFrame",
                     knots_y: list[float], args: tuple, km: int, known_y: np.ndarray,
                     bounds_y: Band, x_end: tuple[float, float, float], Ts: float
                     ) -> tuple[np.ndarray, np.ndarray, tuple[Step, float, float, float]] \
            | None:
        """This swing's across axis chosen together with the next one's (a two-step
        horizon, :func:`balance.zmp_spline_pair`), the double support between them
        included: where this swing ends and how the double support hands over are what the
        next swing needs, not this step's steady state (a side step: the swing out must end
        moving fast enough toward the wide foot for the closing step to come over it).
        The next swing is set up as :meth:`_balanced_pelvis` will set it up (its steady end,
        its ZMP and leg bounds, the pelvis along guessed: the cubic from this swing's end
        to its steady one). Returns this swing's knot values and speeds and the state
        across (support frame of this step) the double support is to hand over, for the
        next step; None when the pair cannot be solved (this swing is then chosen alone)."""
        bm, cfg = self.config.balance, self.config
        nxt = self._queue[0]
        Tn, Dn = nxt.swing_time, nxt.dsp_time
        legs = self._legs(nxt)
        sx = bl.steady_x(nf.f, Tn, Dn, bm, legs)
        sy = bl.steady_y(0.5 * abs(nf.l_loc[1]), Tn, Dn, bm, legs)
        R_b = _rot(nf.th_b)
        m = 0.5 * (nf.s_xy + nf.l_xy)
        p_end = nf.R.T @ (m + R_b @ np.array([-(0.5 * nf.f + sx.p1), nf.sigma_s * sy.e])
                          - nf.s_xy)
        v_end = nf.R.T @ R_b @ np.array([sx.v1, -nf.sigma_s * sy.v1])
        ty = bl.sample_fractions(_SWAY_KNOTS)
        wy = pr.TWO_PI * ty
        dy = float(nf.l_loc[1] - nf.a_loc[1])
        known = (bm.swing_y * (nf.a_loc[1] + dy * (ty - np.sin(wy) / pr.TWO_PI))
                 + bm.swing_acc_y * dy * pr.TWO_PI * np.sin(wy) / Tn ** 2)
        val, acc = bl.chain_rows(_SWAY_KNOTS, Tn)
        hw = bm.sole_half_width - bm.zmp_margin
        zy = _band(bm.gain_y * val - bm.tau2_y * acc, np.full(len(ty), -hw),
                   np.full(len(ty), hw), bl.ZMP_WEIGHT, known)
        lo, hi = bl.sway_limits(0.0)
        d_m = 0.5 * (0.5 * abs(nf.a_loc[1]) + 0.5 * abs(nf.l_loc[1]))
        row = np.zeros((1, len(val[0])))
        row[0, _SWAY_KNOTS.index(0.5)] = nf.sigma_s
        zs = _band(row, np.array([lo - d_m]), np.array([hi - d_m]), bl.ZMP_WEIGHT)
        # the pelvis along, guessed: from this swing's end (in the next frame) to its end
        x_start = x_end[0] - fr.f + x_end[1] * fr.D
        x_ty = _cubic(x_start, x_end[1], float(p_end[0]), float(v_end[0]), Tn, ty)
        lo_y, hi_y = leg_bounds(legs_at(nf, nxt, cfg, ty), x_ty, 1)
        b_bounds = _stack(zy, zs, _band(val, lo_y, hi_y, bl.LEG_WEIGHT))
        start, end = args
        a_chain = bl.Chain(tuple(knots_y), Ts, start, end[0], end[1], None, {}, {km: 0.0},
                           bm.gain_y, bm.tau2_y, known_y, 0.0, bounds_y)
        b_chain = bl.Chain(tuple(_SWAY_KNOTS), Tn, None, float(p_end[1]), float(v_end[1]),
                           bl.END_SPEED_WEIGHT if Dn > 0.0 else None, {},
                           {_SWAY_KNOTS.index(0.5): 0.0}, bm.gain_y, bm.tau2_y, known, 0.0,
                           b_bounds)
        l_y = float(fr.l_loc[1])
        # the two soles across, at the double support's fraction u: the ZMP goes from one
        # ankle to the other, so with the feet apart along (a stride longer than a sole)
        # the hull is the band u l_y +- hw; with them side by side, the whole width
        # between the soles' outer edges; in between, a share k of the latter
        k = max(0.0, 1.0 - abs(fr.f) / (bm.sole_back + bm.sole_front))

        def lo_d(u: np.ndarray) -> np.ndarray:
            return u * l_y - hw - k * (u * l_y - min(0.0, l_y))

        def hi_d(u: np.ndarray) -> np.ndarray:
            return u * l_y + hw + k * (max(0.0, l_y) - u * l_y)

        try:
            Pa, Va, Pb, Vb, _, _ = bl.zmp_spline_pair(
                a_chain, b_chain, fr.D, l_y, (bm.gain_y, bm.tau2_y, bm.swing_y * l_y),
                (lo_d, hi_d), bl.PAIR_END_WEIGHT)
        except np.linalg.LinAlgError:
            return None
        acc0 = bl._chain_rows(tuple(_SWAY_KNOTS), Tn)[3]   # the start acceleration row
        a3 = float(acc0 @ np.concatenate([Pb, Vb]))
        return Pa, Va, (nxt, float(Pb[0]) + l_y, float(Vb[0]), a3)

    def _balanced_dsp(self, fr: "StepFrame", step: Step, p2: np.ndarray, v2: np.ndarray,
                      a2: np.ndarray, following: Step | None) -> None:
        """Double support of the balanced mode, built with the step that follows it (or the
        stop): one :func:`profiles.hermite6` piece per axis, C2 at both ends, from the
        swing's end ``(p2, v2, a2)`` to the state the next swing starts from, in the frame of
        the pelvis heading at landing (the next support: the landing foot):

        - the speeds: those at landing, moved toward the steady speeds of the next step's
          period (:func:`balance.steady_x` for the stride ``b`` just made, the speed that
          carries the pelvis over the new support ankle; :func:`balance.steady_y`)
          by the fraction ``D / ADAPT_TIME`` (at most all the way): a short double support
          cannot change them much without throwing the ZMP off the feet;
        - the position: where those speeds take it (the trapezoid rule), near the paper's
          (midway between the ankles, on the centre line), past it by about ``v D/2``;
        - the acceleration that puts the modelled ZMP (:class:`balance.BalanceModel`) on the
          new support ankle at lift-off (:func:`balance.liftoff_acceleration`).

        With no step following (the stop) or a paper-mode one, this step taken as the next."""
        D = fr.D
        bm = self.config.balance
        R_l = _rot(fr.th_b)             # the pelvis heading at landing, as the swing's end
        toward = -fr.sigma_s            # the next support foot (the landing one)
        m = 0.5 * (fr.s_xy + fr.l_xy)
        half = 0.5 * abs(fr.l_loc[1])
        nxt = following if following is not None and \
            (following.pelvis or self.config.pelvis) == "balanced" else step
        Tn = nxt.swing_time
        b_next = fr.f
        legs = self._legs(nxt)
        sx = bl.steady_x(b_next, Tn, D, bm, legs)   # what takes the pelvis over the new ankle
        sy = bl.steady_y(half, Tn, D, bm, legs)
        # in the frame at the midpoint of the feet, along the heading and toward the new
        # support: speeds moved toward the steady ones as far as the double support allows
        q2 = R_l.T @ (p2 - m) * np.array([1.0, toward])
        w2 = R_l.T @ v2 * np.array([1.0, toward])
        lam = min(1.0, D / bl.ADAPT_TIME)
        w3 = w2 + lam * (np.array([sx.v1, sy.v1]) - w2)
        q3 = q2 + 0.5 * D * (w2 + w3)
        if D < SHORT_DSP:
            # a short double support: the end position the speeds and the accelerations at
            # both ends make (the trapezoid rule's end correction D^2/12 (a2 - a3)); one a few
            # micrometres off would swing the pelvis by metres per second squared inside it
            a2_l = R_l.T @ a2 * np.array([1.0, toward])
            for _ in range(2):
                a3_l = np.array(bl.liftoff_acceleration(q3[0] - 0.5 * b_next, b_next,
                                                        half - q3[1], half, nxt.lift, Tn, bm))
                q3 = q2 + 0.5 * D * (w2 + w3) + D * D / 12.0 * (a2_l - a3_l)
        # both hips within the stance reach of their ankles at lift-off (b_next/2 each way)
        stance = legs.stance
        q3[0] = min(max(q3[0], 0.5 * abs(b_next) - stance), stance - 0.5 * abs(b_next))
        ax, ay = bl.liftoff_acceleration(q3[0] - 0.5 * b_next, b_next, half - q3[1], half,
                                         nxt.lift, Tn, bm)
        p3 = m + R_l @ (q3 * np.array([1.0, toward]))
        v3 = R_l @ (w3 * np.array([1.0, toward]))
        a3 = R_l @ np.array([ax, toward * ay])
        planned = self._planned
        if planned is not None and following is planned[0]:
            # chosen with the swing before it (the two-step horizon, _across_pair): across
            # (the swing's support frame), the state the pair chose for the next swing
            loc_p, loc_v, loc_a = fr.R.T @ (p3 - fr.s_xy), fr.R.T @ v3, fr.R.T @ a3
            loc_p[1], loc_v[1], loc_a[1] = planned[1], planned[2], planned[3]
            p3, v3, a3 = fr.s_xy + fr.R @ loc_p, fr.R @ loc_v, fr.R @ loc_a
        self._planned = None
        coef = np.zeros((NCH, pr.NBASIS))
        self._feet_coef(coef)
        coef[PELVIS + X] = pr.hermite6(p2[0], v2[0], a2[0], p3[0], v3[0], a3[0], D)
        coef[PELVIS + Y] = pr.hermite6(p2[1], v2[1], a2[1], p3[1], v3[1], a3[1], D)
        coef[PELVIS + Z, 0] = self.config.height
        coef[PELVIS + YAW, 0] = fr.th_b
        self._add("dsp", fr.index, fr.t2, fr.t2 + D, coef, pr.BLEND_OMEGA)
        self._p, self._v, self._a = p3, v3, a3
        self._handover = "balanced"
        self._cursor = fr.t2 + D
        self._pending_dsp = None

    def _build_start_balanced(self, first: Step, sigma_s: float) -> None:
        """The start phase of the balanced mode: from rest, the end of the steady walk in
        place of the other foot (:func:`balance.steady_y`): a shift (:func:`profiles.hermite6`)
        to the steady sway ``Sy`` over the first swing foot, arriving with the acceleration
        of what follows; the steady second half of that sway (eq. (4)'s knots, the
        pendulum's orbit of :func:`balance.steady_y` as a :func:`profiles.hermite6` through
        its peak and its end: the ZMP on that foot); the steady double support
        (:func:`profiles.hermite6`) to the state the first swing starts from. C2
        throughout, from rest into the first swing."""
        cfg = self.config
        T = cfg.start_duration
        heading = 0.5 * (self._feet["left"][2] + self._feet["right"][2])
        t0 = self._cursor
        origin = self._p.copy()
        D = first.dsp_time
        Ds = min(D, T / 3.0)                 # a short start shortens its parts
        h = min(0.5 * first.swing_time, 0.5 * (T - Ds))
        # the steady sway of the standing stance; when the first swing begins a side step
        # the next one changes (it is chosen with the next, the two-step horizon), of the
        # stance it lands in: that swing must end with the wide stance's energy
        wide = len(self._queue) > 1 and self._queue[1].side != first.side
        self._blind = len(self._queue) < 2
        stance = abs(cfg.foot_spacing + first.side) if wide else cfg.foot_spacing
        sy = bl.steady_y(0.5 * stance, first.swing_time, D, cfg.balance, self._legs(first))
        sg = -sigma_s                      # the side of the first swing foot
        # the steady second half of a sway over the first swing foot (mirrored eq. (4)):
        # the pendulum's orbit's peak, speed and accelerations (balance.steady_y)
        half = pr.hermite6(sg * sy.sway, 0.0, sg * sy.a_peak, sg * sy.e, -sg * sy.v1,
                           sg * sy.a1, h)
        a_peak = pr.end_state(half, h, pr.BLEND_OMEGA, u=0.0)[2]
        a_end = pr.end_state(half, h, pr.BLEND_OMEGA, u=1.0)[2]
        Ta = T - h - Ds
        y_pieces = [pr.hermite6(0.0, 0.0, 0.0, sg * sy.sway, 0.0, a_peak, Ta), half]
        durations = [Ta, h]
        if D > 0.0:   # and the steady double support that takes it over the centre line
            y_pieces.append(pr.hermite6(sg * sy.e, -sg * sy.v1, a_end, -sg * sy.e,
                                        -sg * sy.v1, -sg * sy.a1, Ds))
            durations.append(Ds)
        self._pelvis_pieces("start", t0, durations, pr.constant(0.0), y_pieces, heading,
                            origin, pr.BLEND_OMEGA)
        n = np.array([-math.sin(heading), math.cos(heading)])
        self._p = origin + sigma_s * sy.e * n
        self._v = sigma_s * sy.v1 * n
        self._a = sigma_s * sy.a1 * n
        # with no double support the ZMP changes foot at the first lift-off: there the
        # acceleration jumps from the start's to the first swing's (the steady one)
        self._handover = "balanced" if D > 0.0 else "jump"
        self._cursor = t0 + T

    def _build_stop_balanced(self) -> None:
        """The stop phase of the balanced mode: across, the first half of the sway the next
        swing would have had (to the steady ``Sy`` over the landing foot, zero speed, over
        half a swing: the ZMP stays on that foot), then a shift back to rest on the centre
        line; along, the paper mode's stop cubic (:meth:`_build_stop`) followed through its
        value, speed and acceleration at the split. Each piece a :func:`profiles.hermite6`,
        C2 from the last double support to standing."""
        cfg = self.config
        T = cfg.stop_duration
        rec = self.records[-1]
        last = rec.step
        heading = 0.5 * (self._feet["left"][2] + self._feet["right"][2])
        R = _rot(heading)
        m = 0.5 * (self._feet["left"][:2] + self._feet["right"][:2])
        p_loc, v_loc, a_loc = R.T @ (self._p - m), R.T @ self._v, R.T @ self._a
        x_end = p_loc[0] + v_loc[0] * T / 3.0
        h = 0.5 * last.swing_time
        half = 0.5 * float(np.hypot(*(np.array(rec.landing[:2]) - np.array(rec.support[:2]))))
        sy = bl.steady_y(half, last.swing_time, last.dsp_time, cfg.balance, self._legs(last))
        toward = math.copysign(1.0, v_loc[1]) if v_loc[1] != 0.0 else 0.0
        if self._handover == "jump":
            # no double support before: the acceleration jumps at landing anyway, so the stop
            # starts with the steady one (the ZMP moving onto the landing foot), not the end
            # of a swing that expected another
            a_loc = np.array([bl.steady_x(rec.f, last.swing_time, 0.0, cfg.balance,
                                          self._legs(last)).a1,
                              toward * sy.a1])
        Tb = min(h, 0.6 * T)
        Ta = T - Tb
        if toward == 0.0:
            durations = [T]
            y_pieces = [pr.hermite6(p_loc[1], v_loc[1], a_loc[1], 0.0, 0.0, 0.0, T)]
            x_pieces = [pr.hermite6(p_loc[0], v_loc[0], a_loc[0], x_end, 0.0, 0.0, T)]
        else:
            durations = [Tb, Ta]
            peak = toward * max(sy.sway, abs(p_loc[1]))
            a_m = toward * bl.end_acceleration(sy.e, sy.v1, sy.sway, 0.0, h)
            y_pieces = [pr.hermite6(p_loc[1], v_loc[1], a_loc[1], peak, 0.0, a_m, Tb),
                        pr.hermite6(peak, 0.0, a_m, 0.0, 0.0, 0.0, Ta)]
            ref = pr.hermite(p_loc[0], x_end, v_loc[0], 0.0, T)
            xs, vs, acc = pr.end_state(ref, T, u=Tb / T)
            x_pieces = [pr.hermite6(p_loc[0], v_loc[0], a_loc[0], xs, vs, acc, Tb),
                        pr.hermite6(xs, vs, acc, x_end, 0.0, 0.0, Ta)]
        self._pelvis_pieces("stop", self._cursor, durations, x_pieces, y_pieces, heading, m,
                            pr.BLEND_OMEGA)
        self._p = m + R @ np.array([x_end, 0.0])
        self._v = np.zeros(2)
        self._a = np.zeros(2)
        self._cursor += T

    def _build_stop(self) -> None:
        """Come to rest: the last half sway, then back to the centre line.

        Across the walking direction the pelvis finishes the sway it is in (a cubic to rest at
        the last step's Sy over the feet it moves toward, over half the last swing, or further
        if that parabola would decelerate harder than :data:`STOP_DECEL`), then
        shifts smoothly back to the centre line between the feet. Along the walking
        direction one cubic brings it to rest ``v T / 3`` further on: monotone, and ending with
        zero velocity and zero acceleration.
        """
        last_step = self.records[-1].step
        if (last_step.pelvis or self.config.pelvis) == "balanced":
            self._build_stop_balanced()
            return
        T = self.config.stop_duration
        last = self.records[-1].step
        heading = 0.5 * (self._feet["left"][2] + self._feet["right"][2])
        R = _rot(heading)
        m = 0.5 * (self._feet["left"][:2] + self._feet["right"][:2])
        p_loc, v_loc = R.T @ (self._p - m), R.T @ self._v
        x_coef = pr.hermite(p_loc[0], p_loc[0] + v_loc[0] * T / 3.0, v_loc[0], 0.0, T)
        toward = math.copysign(1.0, v_loc[1]) if v_loc[1] != 0.0 else 0.0
        assert last.sway is not None  # a built Step has every derived key
        reach = max(STOP_SWAY * last.sway, abs(p_loc[1]))
        if reach > abs(p_loc[1]) + 1e-9:      # a parabola stops the sway: not too hard
            reach = max(reach, abs(p_loc[1]) + v_loc[1] ** 2 / (2.0 * STOP_DECEL))
        peak = toward * reach
        if toward == 0.0 or reach <= abs(p_loc[1]) + 1e-9:
            durations = [T]
            y_pieces = [pr.hermite(p_loc[1], 0.0, v_loc[1], 0.0, T)]
        else:
            # the parabola that stops the sway at ``peak``: 2 (peak - y) / v long
            Ta, Tb = self._split(T, 2.0 * (reach - abs(p_loc[1])) / abs(v_loc[1]))
            durations = [Tb, Ta]
            y_pieces = [pr.hermite(p_loc[1], peak, v_loc[1], 0.0, Tb),
                        pr.hermite(peak, 0.0, 0.0, 0.0, Ta)]
        self._pelvis_pieces("stop", self._cursor, durations, x_coef, y_pieces, heading, m)
        self._p = m + R @ np.array([p_loc[0] + v_loc[0] * T / 3.0, 0.0])
        self._v = np.zeros(2)
        self._cursor += T


# ---------------------------------------------------------------------- batch path

@dataclass(frozen=True)
class PieceTable:
    """All pieces of a walk as arrays, for vectorized evaluation.

    Shapes: ``t_start, t_end, inv_d, omega`` (P,); ``coef`` (P, 12, 6).
    """

    t_start: np.ndarray
    t_end: np.ndarray
    inv_d: np.ndarray
    omega: np.ndarray
    coef: np.ndarray
    kind: tuple[str, ...]
    step: np.ndarray

    @classmethod
    def from_pieces(cls, pieces: list[Piece]) -> "PieceTable":
        return cls(
            t_start=np.array([p.t_start for p in pieces]),
            t_end=np.array([p.t_end for p in pieces]),
            inv_d=np.array([1.0 / p.duration for p in pieces]),
            omega=np.array([p.omega for p in pieces]),
            coef=np.stack([p.coef for p in pieces]) if pieces else np.zeros((0, NCH, 6)),
            kind=tuple(p.kind for p in pieces),
            step=np.array([p.step for p in pieces], dtype=int))

    @property
    def end(self) -> float:
        return float(self.t_end[-1])

    def evaluate(self, t: np.ndarray, velocity: bool = True, chunk: int = 1 << 15
                 ) -> tuple[np.ndarray, np.ndarray | None]:
        """Positions (N, 12) and velocities (N, 12) at times ``t`` (N,).

        Times before the first piece or after the last are clamped to the ends.
        """
        t = np.asarray(t, dtype=float)
        n = t.shape[0]
        pos = np.empty((n, NCH))
        vel = np.empty((n, NCH)) if velocity else None
        for lo in range(0, n, chunk):
            hi = min(n, lo + chunk)
            tc = np.clip(t[lo:hi], self.t_start[0], self.t_end[-1])
            k = np.searchsorted(self.t_start, tc, side="right") - 1
            np.clip(k, 0, len(self.t_start) - 1, out=k)
            u = (tc - self.t_start[k]) * self.inv_d[k]
            om = self.omega[k]
            C = self.coef[k]                                   # (n, 12, 6)
            np.einsum("nck,nk->nc", C, pr.basis(u, om), out=pos[lo:hi])
            if vel is not None:
                dB = pr.basis_rate(u, om) * self.inv_d[k, None]
                np.einsum("nck,nk->nc", C, dB, out=vel[lo:hi])
        return pos, vel

    def evaluate_on(self, k: np.ndarray, t: np.ndarray, velocity: bool = False
                    ) -> tuple[np.ndarray, np.ndarray | None]:
        """Positions (N, 12) (and velocities) of piece ``k[i]``'s own formula at ``t[i]``,
        shapes (N,) each: times outside the piece extend its closed form (the one-sided
        limits at its ends, for differences that must not straddle a boundary)."""
        k = np.asarray(k, dtype=int)
        u = (np.asarray(t, dtype=float) - self.t_start[k]) * self.inv_d[k]
        om = self.omega[k]
        C = self.coef[k]
        pos = np.einsum("nck,nk->nc", C, pr.basis(u, om))
        vel = np.einsum("nck,nk->nc", C, pr.basis_rate(u, om) * self.inv_d[k, None]) \
            if velocity else None
        return pos, vel

    def acceleration_jumps(self) -> np.ndarray:
        """Right minus left second derivative (P-1, 12) of every channel at every interior
        piece boundary, from the closed forms of the two pieces that meet there."""
        tb = self.t_start[1:]
        out = []
        for sl in (slice(0, len(tb)), slice(1, len(tb) + 1)):
            u = (tb - self.t_start[sl]) * self.inv_d[sl]
            A = pr.basis_accel(u, self.omega[sl]) * (self.inv_d[sl] ** 2)[:, None]
            out.append(np.einsum("nck,nk->nc", self.coef[sl], A))
        return out[1] - out[0]

    def evaluate_at_boundaries(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Left and right limits at every interior piece boundary: positions and velocities
        (P-1, 12) each, evaluated analytically on the two pieces that meet there."""
        tb = self.t_start[1:]
        left = slice(0, len(tb))
        right = slice(1, len(tb) + 1)
        out = []
        for sl in (left, right):
            u = (tb - self.t_start[sl]) * self.inv_d[sl]
            om = self.omega[sl]
            C = self.coef[sl]
            out.append(np.einsum("nck,nk->nc", C, pr.basis(u, om)))
            out.append(np.einsum("nck,nk->nc", C, pr.basis_rate(u, om) * self.inv_d[sl, None]))
        pl, vl, pr_, vr = out
        return pl, vl, pr_, vr


@dataclass(frozen=True)
class Trajectory:
    """A sampled walk: times (N,), positions and velocities (N, 12) in :data:`CHANNELS` order,
    the steps as they were taken, and the pieces it was sampled from."""

    t: np.ndarray
    pos: np.ndarray
    vel: np.ndarray
    steps: tuple[StepRecord, ...]
    pieces: PieceTable
    config: GaitConfig = field(default_factory=GaitConfig)

    def channel(self, name: str) -> np.ndarray:
        return self.pos[:, CHANNELS.index(name)]

    @property
    def pelvis(self) -> np.ndarray:
        """(N, 4): x, y, z, yaw of the pelvis point."""
        return self.pos[:, PELVIS:PELVIS + 4]

    @property
    def left(self) -> np.ndarray:
        """(N, 4): x, y, z, yaw of the left ankle point."""
        return self.pos[:, LEFT:LEFT + 4]

    @property
    def right(self) -> np.ndarray:
        """(N, 4): x, y, z, yaw of the right ankle point."""
        return self.pos[:, RIGHT:RIGHT + 4]

    @property
    def duration(self) -> float:
        return self.pieces.end

    def distance(self) -> float:
        """Straight-line distance the pelvis moved, start to end (m)."""
        return float(np.hypot(*(self.pos[-1, :2] - self.pos[0, :2])))


def time_grid(duration: float, rate: float) -> np.ndarray:
    """Sample times ``k / rate`` from 0 through ``duration`` (the end included when it falls
    on the grid to 1e-9)."""
    n = int(math.floor(duration * rate + 1e-9)) + 1
    return np.arange(n) / rate


def build(steps: Iterable[Step], config: GaitConfig) -> WalkGenerator:
    """A generator that has taken every step and its stop phase."""
    gen = WalkGenerator(config)
    gen.extend(steps)
    gen.finish()
    return gen


def generate(plan: Plan, rate: float | None = None, config: GaitConfig | None = None
             ) -> Trajectory:
    """The batch path: every sample of a plan at ``rate`` (default the plan's), vectorized.

    ``config`` defaults to the plan's geometry on the built-in KHR-3."""
    config = config or GaitConfig.from_plan(plan)
    gen = build(plan.steps, config)
    table = PieceTable.from_pieces(gen.pieces)
    t = time_grid(table.end, rate or plan.rate)
    pos, vel = table.evaluate(t)
    assert vel is not None  # evaluate's velocity=True (the default) fills it
    return Trajectory(t=t, pos=pos, vel=vel, steps=tuple(gen.records), pieces=table,
                      config=config)
