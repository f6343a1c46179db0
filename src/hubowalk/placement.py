"""Step placement: the swing foot lands where the measured body needs it (capture point).

Beyond the paper. The body over its support foot is a linear inverted pendulum of height
``z_c`` (``omega = sqrt(g / z_c)``); its divergent component of motion (the capture point,
DCM) is ``xi = c + c' / omega``. A foot set down at the DCM stops the body; the plan's own
footholds do that for the planned motion, so what the measured motion needs is the plan's
foothold moved by the DCM's error::

    e      = (p_pelvis - p_pelvis_ref) - (p_stance - p_stance_ref)      (2,) m, world x, y
    xi_err = e + e' / omega                                              (Englsberger et al.
    dp     = k xi_err                                                     2011, eq. 10-11)

``e`` is the pelvis's error relative to the loaded feet (the feet weighted by their measured
normal force), so a foot that crept or a course that drifted is not an error; ``e'`` is its
rate through a first-order filter (:class:`hubowalk.dcm.DcmError`). While a foot is in the air
(it has left the ground, by its
F/T sensor, and not yet touched down again) its reference moves toward ``planned + dp``, rate
limited, and clipped in the foot's own frame (forward and back, outward, inward (0 by default):
the legs must not cross); at touch-down the offset freezes, the foot stands there, and over
its next swing the offset returns to the plan's footholds (the same cycloid as the ground
offsets, :mod:`landing`) while a new one builds up.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .dcm import GRAVITY, DcmError, dead_band
from .sides import SIDES, Side

__all__ = ["GRAVITY", "PlacementGains", "StepPlacement"]


@dataclass(frozen=True)
class PlacementGains:
    """Step placement: ``gain`` (m/m) on the DCM error beyond a dead band (m, sideways and
    forward in the swing foot's frame: on a flat floor the walk's own rocking stays inside
    it), the filter (s) on the error's rate, how fast the foot's offset may move (m/s), its
    limits in the foot's frame (m: forward and back, outward, inward: the legs must not
    cross), the part of the swing (0-1) after which the offset freezes, the filter (s) that
    keeps the
    reference smooth (no jump in position or velocity), and the filter (s) with which the
    pelvis follows the offsets of the feet it stands on."""

    gain: float = 1.5
    deadband: float = 0.02
    deadband_forward: float = 0.05
    filter: float = 0.03
    shift_filter: float = 0.1
    rate: float = 0.4
    forward: float = 0.06
    outward: float = 0.08
    inward: float = 0.0
    freeze: float = 0.85
    smooth: float = 0.05


def _cycloid(v: float) -> float:
    v = min(max(v, 0.0), 1.0)
    return v - math.sin(2.0 * math.pi * v) / (2.0 * math.pi)


class StepPlacement:
    """The DCM error and each foot's placement offset (world x, y, m) of one run."""

    def __init__(self, gains: PlacementGains, height: float) -> None:
        self.g = gains
        self.error = DcmError(height, gains.filter)
        self.omega = self.error.omega
        self.reset()

    def reset(self) -> None:
        self.held = {s: [0.0, 0.0] for s in SIDES}       # offset a foot stands at
        self.adj = {s: [0.0, 0.0] for s in SIDES}        # offset built in this swing
        self.raw = {s: [0.0, 0.0] for s in SIDES}        # what is wanted
        self.mid = {s: [0.0, 0.0] for s in SIDES}        # ... after the first filter stage
        self.offset = {s: [0.0, 0.0] for s in SIDES}     # what the reference gets (smooth)
        self.u0 = {s: 0.0 for s in SIDES}                # the swing phase it lifted at
        self.flying = {s: False for s in SIDES}
        self.error.reset()
        self.shift = [0.0, 0.0]
        self.active = False
        self._dt = math.nan                              # the period the constants are for

    def _constants(self, dt: float) -> None:
        """The filters' per-period constants for ``dt`` (the same expressions, computed once
        per period instead of every tick: the same doubles)."""
        g = self.g
        self._dt = dt
        self._a_shift = dt / (g.shift_filter + dt)
        self._a_smooth = dt / (g.smooth + dt) if g.smooth > 0.0 else 1.0
        self._step = g.rate * dt

    def follow(self, share_left: float, dt: float) -> None:
        """The pelvis follows the feet it stands on: the offsets of the feet weighted by their
        share of the weight (measured), through a first-order filter."""
        if dt != self._dt:
            self._constants(dt)
        a, sh = self._a_shift, self.shift
        sl, sr = share_left, 1.0 - share_left
        hl, hr = self.held["left"], self.held["right"]
        sh[0] += a * ((sl * hl[0] + sr * hr[0]) - sh[0])
        sh[1] += a * ((sl * hl[1] + sr * hr[1]) - sh[1])

    @property
    def xi(self) -> list[float]:
        """The DCM error (m, world x and y; :class:`~hubowalk.dcm.DcmError`)."""
        return self.error.xi

    @xi.setter
    def xi(self, value: list[float]) -> None:
        self.error.xi = list(value)


    def _clip(self, side: Side, yaw: float, fx: float, fy: float) -> tuple[float, float]:
        """An offset given in the foot's frame (forward, left), clipped to the limits, in
        the world frame."""
        return self._clip_cs(side, math.cos(yaw), math.sin(yaw), fx, fy)

    def _clip_cs(self, side: Side, c: float, s_: float, fx: float,
                 fy: float) -> tuple[float, float]:
        """:meth:`_clip` with the heading's cosine ``c`` and sine ``s_`` given."""
        g = self.g
        fx = min(max(fx, -g.forward), g.forward)
        lo, hi = (-g.inward, g.outward) if side == "left" else (-g.outward, g.inward)
        fy = min(max(fy, lo), hi)
        return c * fx - s_ * fy, s_ * fx + c * fy

    def update(self, side: Side, flying: bool, u: float, yaw: float, dt: float) -> None:
        """One foot: ``flying`` (in the air, by its sensor), ``u`` the phase of its swing
        (0-1, the schedule's), ``yaw`` its heading (rad). The reference's offset follows
        what is wanted through two first-order filters (``smooth`` each): it has no jump in
        position or velocity, whenever the foot lifts, freezes or lands."""
        if dt != self._dt:
            self._constants(dt)
        g, held, raw = self.g, self.held[side], self.raw[side]
        if flying:
            adj = self.adj[side]
            if not self.flying[side]:
                adj[0] = adj[1] = 0.0
                self.u0[side] = u           # the foot left the ground here (late or not)
            c, s_ = math.cos(yaw), math.sin(yaw)
            if u < g.freeze:
                # the target in the foot's frame, clipped, back to the world
                x, y = self.error.xi
                wx, wy = self._clip_cs(side, c, s_,
                                       g.gain * dead_band(c * x + s_ * y, g.deadband_forward),
                                       g.gain * dead_band(-s_ * x + c * y, g.deadband))
                step = self._step
                adj[0] += min(max(wx - adj[0], -step), step)
                adj[1] += min(max(wy - adj[1], -step), step)
            # the offset it stood at goes back to the plan over the swing's first part
            b = _cycloid((u - self.u0[side]) / 0.4)
            x, y = held[0] * (1.0 - b) + adj[0], held[1] * (1.0 - b) + adj[1]
            raw[0], raw[1] = self._clip_cs(side, c, s_, c * x + s_ * y, -s_ * x + c * y)
        elif self.flying[side]:          # touched down: it stands where it landed
            held[0], held[1] = raw
        self.flying[side] = flying
        if not flying:
            raw[0], raw[1] = held
        off, mid = self.offset[side], self.mid[side]
        a = self._a_smooth
        # two first-order stages: no jump in position or rate
        mid[0] += a * (raw[0] - mid[0])
        off[0] += a * (mid[0] - off[0])
        mid[1] += a * (raw[1] - mid[1])
        off[1] += a * (mid[1] - off[1])
