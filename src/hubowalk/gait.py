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

**What the paper leaves open** (PAPER-NOTES), chosen here so that every channel is C1:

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

**Online.** :class:`WalkGenerator` takes each next step while walking, up to the moment that
step starts, and is sampled tick by tick with no allocation; :func:`generate` is the batch path
that ``hubowalk plan`` uses and gives the same samples (:class:`Trajectory`).
"""

from __future__ import annotations

import bisect
import math
from collections import deque
from dataclasses import dataclass, field
from typing import Iterable, Literal

import numpy as np

from . import profiles as pr
from .crossing import CrossingMethod, crossing, crossing_exists
from .errors import LateStepError
from .plan import Plan, Side, Step

CHANNELS: tuple[str, ...] = tuple(
    f"{body}.{axis}" for body in ("pelvis", "left", "right") for axis in ("x", "y", "z", "yaw"))
NCH = len(CHANNELS)
PELVIS, LEFT, RIGHT = 0, 4, 8
X, Y, Z, YAW = 0, 1, 2, 3
_BODY = {"left": LEFT, "right": RIGHT}

PhaseKind = Literal["start", "swing", "dsp", "stop"]


#: the last half sway of a stop goes this far (a fraction of the last step's Sy)
STOP_SWAY = 0.5
#: ... or further, so that it stops the sway at no more than this deceleration (m/s^2):
#: about 3x what a linear inverted pendulum (CoM 0.75 m, ZMP on the ankle 0.0885 m out) does;
#: a faster sway (a larger alpha_1) would otherwise stop within a few milliseconds
STOP_DECEL = 4.0

#: the default pelvis height puts the hip-ankle distance at this fraction of the leg's reach
#: (knees bent by about 44 degrees), which for KHR-3 is 0.083 + 0.928 * 0.6 = 0.640 m
HEIGHT_FRACTION = 0.9283


@dataclass(frozen=True)
class GaitConfig:
    """Geometry the generator needs: where the ground is for the ankles and pelvis.

    Defaults are the built-in KHR-3 (MODEL-FACTS.md): ankle point 0.083 m above the sole,
    ankles 0.177 m apart (under the hips), pelvis point 0.640 m high while walking.
    """

    height: float = 0.64
    ankle_height: float = 0.083
    foot_spacing: float = 0.177
    crossing: CrossingMethod = "exact"
    first_swing: Side = "right"
    start_duration: float = 0.4
    stop_duration: float = 0.8

    @classmethod
    def from_plan(cls, plan: Plan, ankle_height: float = 0.083, hip_spacing: float = 0.177,
                  reach: float = 0.6) -> "GaitConfig":
        """The plan's geometry, with what it leaves out taken from the robot: the ankle height
        above the sole, the spacing of the hips and the leg's reach (KHR-3 by default)."""
        height = plan.height if plan.height is not None \
            else ankle_height + HEIGHT_FRACTION * reach
        spacing = plan.foot_spacing if plan.foot_spacing is not None else hip_spacing
        return cls(height=height, ankle_height=ankle_height, foot_spacing=spacing,
                   crossing=plan.crossing, first_swing=plan.first_swing,
                   start_duration=plan.start_duration, stop_duration=plan.stop_duration)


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


class WalkGenerator:
    """The online generator: give it steps while it walks, sample it tick by tick.

    >>> gen = WalkGenerator(GaitConfig())
    >>> gen.push(Step(stride=0.1)); gen.push(Step(stride=0.1)); gen.push(Step())
    >>> pos = gen.sample(0.5)          # (12,) positions at t = 0.5 s, see CHANNELS

    A step is taken when the schedule reaches the end of the previous one (the first one at
    the end of the start phase); give it any time before that with :meth:`push`. When the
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
            self._build_step(self._queue.popleft())
        else:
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
                       x_coef: np.ndarray, y_pieces: list[np.ndarray], heading: float,
                       origin: np.ndarray) -> None:
        """Pieces where only the pelvis moves: along the heading by one cubic ``x_coef`` over
        the whole phase, across it by one cubic per piece (in a frame at ``origin``)."""
        cfg = self.config
        c, s_ = math.cos(heading), math.sin(heading)
        total = sum(durations)
        start = 0.0
        for d, cy in zip(durations, y_pieces):
            cx = pr.restrict(x_coef, start / total, d / total)
            coef = np.zeros((NCH, pr.NBASIS))
            self._feet_coef(coef)
            coef[PELVIS + X] = c * cx - s_ * cy
            coef[PELVIS + Y] = s_ * cx + c * cy
            coef[PELVIS + X, 0] += origin[0]
            coef[PELVIS + Y, 0] += origin[1]
            coef[PELVIS + Z, 0] = cfg.height
            coef[PELVIS + YAW, 0] = heading
            self._add(kind, -1, t0 + start, t0 + start + d, coef)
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
        cfg = self.config
        j = self._steps_taken
        swing: Side = self._next_swing
        support: Side = "left" if swing == "right" else "right"
        sigma_sw = 1.0 if swing == "left" else -1.0   # the swing leg's side (+y: left)
        sigma_s = -sigma_sw                             # the support leg's side
        s_xy, s_yaw = self._feet[support][:2].copy(), float(self._feet[support][2])
        a_xy, a_yaw = self._feet[swing][:2].copy(), float(self._feet[swing][2])
        R = _rot(s_yaw)

        # landing pose, in the support frame and in the world
        f = step.stride
        l_loc = np.array([f, sigma_sw * (cfg.foot_spacing + step.side)])
        l_xy = s_xy + R @ l_loc
        l_yaw = s_yaw + step.turn
        a_loc = R.T @ (a_xy - s_xy)
        b = -float(a_loc[0]) + 0.0   # + 0.0: no signed zero in the records
        a_yaw = l_yaw + _wrap(a_yaw - l_yaw)   # the short way round

        t1 = self._cursor
        Ts, D = step.swing_time, step.dsp_time
        t2 = t1 + Ts

        # the paper's end conditions at t2, in the frame of the pelvis heading at landing
        th_b = 0.5 * (s_yaw + l_yaw)
        e_b = np.array([math.cos(th_b), math.sin(th_b)])
        n_b = np.array([-math.sin(th_b), math.cos(th_b)])
        d = float((l_xy - s_xy) @ e_b)
        v2 = step.alpha * d * e_b - sigma_s * step.sway_velocity * n_b
        p2 = 0.5 * (s_xy + l_xy) - 0.5 * D * v2

        # everything in the support frame (origin on the support ankle)
        p1_loc, v1_loc = R.T @ (self._p - s_xy), R.T @ self._v
        p2_loc, v2_loc = R.T @ (p2 - s_xy), R.T @ v2

        # pelvis x~: eq. (2), split at t0 when the swing ankle passes the support ankle
        t0: float | None = None
        x_pieces = None
        if f != 0.0 or b != 0.0:   # the way the walk goes, kept through steps in place
            self._direction = math.copysign(1.0, f if f != 0.0 else b)
        # b f < 0 turns the walk around: the pelvis is meant to reverse, nothing to guard
        direction = self._direction if b * f >= 0.0 else 0.0
        if crossing_exists(b, f):
            tau0 = crossing(b, f, cfg.crossing)
            if abs(tau0 - 0.5) < 1e-12:   # one knot, not a sliver of a piece between two
                tau0 = 0.5
            t0 = t1 + tau0 * Ts
            d1, d2 = tau0 * Ts, (1.0 - tau0) * Ts
            if _monotone_slope(p1_loc[0], v1_loc[0], 0.0, d1, direction) <= 3.0:
                v0 = _monotone_knot_speed(math.copysign(step.beta * abs(f - b), f),
                                          p1_loc[0], v1_loc[0], d1, p2_loc[0], v2_loc[0], d2)
                p2x = _monotone_end(0.0, v0, p2_loc[0], v2_loc[0], d2, direction)
                x_pieces = [(0.0, tau0, pr.hermite(p1_loc[0], 0.0, v1_loc[0], v0, d1)),
                            (tau0, 1.0, pr.hermite(0.0, p2x, v0, v2_loc[0], d2))]
        if x_pieces is None:
            p2x = _monotone_end(p1_loc[0], v1_loc[0], p2_loc[0], v2_loc[0], Ts, direction)
            x_pieces = [(0.0, 1.0, pr.hermite(p1_loc[0], p2x, v1_loc[0], v2_loc[0], Ts))]
        if p2x != p2_loc[0]:     # the end moved on: hand the moved state to what follows
            p2 = p2 + (p2x - p2_loc[0]) * R[:, 0]
            p2_loc = R.T @ (p2 - s_xy)

        # pelvis y~: centre line (cycloid) + sway of eq. (4), split at tm
        mid1, mid2 = 0.5 * a_loc[1], 0.5 * l_loc[1]
        centre = pr.cycloid(mid1, mid2)
        peak = sigma_s * step.sway
        y_pieces = [(0.0, 0.5, pr.hermite(p1_loc[1] - mid1, peak, v1_loc[1], 0.0, 0.5 * Ts)),
                    (0.5, 1.0, pr.hermite(peak, p2_loc[1] - mid2, 0.0, v2_loc[1], 0.5 * Ts))]
        # swing ankle: eq. (1) in x~, cycloid in y~ and yaw, lift in z
        ank_x = pr.cycloid(-b, f)
        ank_y = pr.cycloid(float(a_loc[1]), float(l_loc[1]))
        ank_yaw = pr.cycloid(a_yaw, l_yaw)

        cos_s, sin_s = math.cos(s_yaw), math.sin(s_yaw)
        breaks = sorted({0.0, 0.5, 1.0} | {a for a, _, _ in x_pieces})
        sb = _BODY[swing]
        def part(pieces, lo, hi):
            a, z, c = next(p for p in pieces if p[0] <= 0.5 * (lo + hi) <= p[1])
            return pr.restrict(c, (lo - a) / (z - a), (hi - lo) / (z - a))

        for lo, hi in zip(breaks[:-1], breaks[1:]):
            w = hi - lo
            cx = part(x_pieces, lo, hi)
            cy = pr.restrict(centre, lo, w) + part(y_pieces, lo, hi)
            a_x, a_y = pr.restrict(ank_x, lo, w), pr.restrict(ank_y, lo, w)
            a_yaw = pr.restrict(ank_yaw, lo, w)
            coef = np.zeros((NCH, pr.NBASIS))
            self._feet_coef(coef, skip=swing)
            coef[PELVIS + X] = cos_s * cx - sin_s * cy
            coef[PELVIS + Y] = sin_s * cx + cos_s * cy
            coef[PELVIS + X, 0] += s_xy[0]
            coef[PELVIS + Y, 0] += s_xy[1]
            coef[PELVIS + Z, 0] = cfg.height
            coef[sb + X] = cos_s * a_x - sin_s * a_y
            coef[sb + Y] = sin_s * a_x + cos_s * a_y
            coef[sb + X, 0] += s_xy[0]
            coef[sb + Y, 0] += s_xy[1]
            coef[sb + Z] = pr.restrict(pr.lift(step.lift), lo, w)
            coef[sb + Z, 0] += cfg.ankle_height
            coef[sb + YAW] = a_yaw
            coef[PELVIS + YAW] = 0.5 * a_yaw
            coef[PELVIS + YAW, 0] += 0.5 * s_yaw
            self._add("swing", j, t1 + lo * Ts, t1 + hi * Ts, coef, pr.TWO_PI * w)

        self._feet[swing] = np.array([l_xy[0], l_xy[1], l_yaw])
        # double support: constant-velocity glide, centred on the midpoint of the feet
        if D > 0.0:
            coef = np.zeros((NCH, pr.NBASIS))
            self._feet_coef(coef)
            coef[PELVIS + X] = pr.linear(p2[0], v2[0] * D)
            coef[PELVIS + Y] = pr.linear(p2[1], v2[1] * D)
            coef[PELVIS + Z, 0] = cfg.height
            coef[PELVIS + YAW, 0] = th_b
            self._add("dsp", j, t2, t2 + D, coef)
        self._p = p2 + D * v2
        self._v = v2
        self._cursor = t2 + D
        self.records.append(StepRecord(
            index=j, swing=swing, t1=t1, t2=t2, t0=t0, b=b, f=f, step=step,
            support=(float(s_xy[0]), float(s_xy[1]), s_yaw),
            landing=(float(l_xy[0]), float(l_xy[1]), l_yaw)))
        self._steps_taken += 1
        self._next_swing = support

    def _build_stop(self) -> None:
        """Come to rest: the last half sway, then back to the centre line.

        Across the walking direction the pelvis finishes the sway it is in (a cubic to rest at
        the last step's Sy over the feet it moves toward, over half the last swing, or further
        if that parabola would decelerate harder than :data:`STOP_DECEL`), then
        shifts smoothly back to the centre line between the feet. Along the walking
        direction one cubic brings it to rest ``v T / 3`` further on: monotone, and ending with
        zero velocity and zero acceleration.
        """
        T = self.config.stop_duration
        last = self.records[-1].step
        heading = 0.5 * (self._feet["left"][2] + self._feet["right"][2])
        R = _rot(heading)
        m = 0.5 * (self._feet["left"][:2] + self._feet["right"][:2])
        p_loc, v_loc = R.T @ (self._p - m), R.T @ self._v
        x_coef = pr.hermite(p_loc[0], p_loc[0] + v_loc[0] * T / 3.0, v_loc[0], 0.0, T)
        toward = math.copysign(1.0, v_loc[1]) if v_loc[1] != 0.0 else 0.0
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
    return Trajectory(t=t, pos=pos, vel=vel, steps=tuple(gen.records), pieces=table,
                      config=config)
