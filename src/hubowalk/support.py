"""The support a foot really has, measured online, and the pelvis feedback that keeps the body
from rolling over the edge it pivots on.

Beyond the paper. The plan (and the DCM feedback's 40 mm band, :mod:`dcm`) assume that a
loaded foot stands on its whole sole. On a course a sole often stands across an edge: part of
it on a box, the rest in the air or over a pit. Such a foot is a rigid body on a line: it
tilts (its inclinometer reads a roll or pitch that a loaded sole on a level floor never
shows) while its centre of pressure (CoP, from the ankle F/T sensor, :mod:`sensing`) sits on
the edge it pivots about; the sole is supported only on the high side of that edge.

The estimate (:class:`FootSupport`), per foot, in its own frame (x forward, y left, about the
ankle point), with ``s_x``, ``s_y`` the z components of the sole's x and y axes (the sines
of its pitch and roll) and ``p`` the CoP through a first-order filter::

    loaded (f_z > w m g)  and  s_y < -s0  ->  y_hi = p_y    (its +y side hangs)
                               s_y >  s0  ->  y_lo = p_y
                               s_x < -s0  ->  x_hi = p_x    (its toe hangs)
                               s_x >  s0  ->  x_lo = p_x

otherwise the whole sole (once the sole has been level for ``hold``, or at once when it
unloads).

The feedback (:class:`SupportControl`): while a loaded foot pivots, the measured DCM error
``xi`` (:class:`~hubowalk.dcm.DcmError`: the pelvis against the loaded feet, relative to the
plan) toward the side its sole hangs over is taken back at the pelvis, without the DCM
feedback's dead band (the edge is not where the plan thinks the sole ends)::

    u_i   = the foot's downhill direction, per axis of its frame (-sign s, where |s| > s0)
    d_i   = -(xi . u_i) u_i      where xi . u_i > 0         (2,) foot frame, to the world
    dp    = k sum_i share_i d_i                              saturated at ``limit``, rate limited

``share_i`` each foot's measured share of the load. Along the foot's x, by the sole's
pitch: a sole standing toe-up (its heel hangs: ``s_x > s0``, the pitched-back falls' case,
benchmarks/README.md "Sagittal balance") takes the backward DCM error back with ``heel``;
a toe that hangs (``s_x < -s0``) with ``forward`` (0: along x, for both edges at once, it
made the fast walk fall more, as the DCM feedback's own forward gain did). Optionally
(``shift`` > 0, off by default) the ankle point is also brought inside the supported part,
``d_i += c clamp(0, lo + m, hi - m)``: it pushed the body of marking time on seed 16 over
onto the other foot. The DCM feedback runs after this controller and takes
its shift as part of the reference.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .control import Stage, Tick, _measure_dcm
from .dcm import DcmError
from .sides import Side


@dataclass(frozen=True)
class SupportGains:
    """``load``: the fraction of the robot's weight from which a foot's tilt is read as
    pivoting (a lightly touching foot tilts freely); ``tilt``: the sine of the sole's
    inclination beyond which a loaded sole stands on an edge (3 deg: on a flat floor the
    loaded soles of every shipped plan stay under it, so that there it never acts; at 2 deg
    the side step's soles, rolling on their own edges, crossed it and the pelvis shift made
    a landing 2.3x the weight and 20 ms airborne; on the 500 seeded 10 mm courses 3 deg
    falls 41 times, 2 deg 34, neither 78: benchmarks/README.md); ``gain`` (m/m) on the DCM
    error toward the side that hangs; ``limit`` (m, each axis) and ``rate`` (m/s) of the
    pelvis shift; ``filter`` (s) on the CoP, the DCM error and the shift; ``forward``: the
    share of it all that acts along the foot's x (toe and heel edges; 0, sideways only:
    along x it made the fast walk fall more, 15 against 11 of 40 tuning courses at 10 mm, as
    the DCM feedback's own forward gain did); ``inside`` (m): when positive, a tilted sole
    counts as pivoting on an edge of the course only while its CoP is at least this far
    inside the sole's own edge on the side that hangs (a sole rolling on its own edge is the
    whole robot leaning); ``hold`` (s): how long an edge is remembered once the sole is
    level again (it settled onto the lower ground: the edge still bounds the support);
    ``shift`` (m/m, 0: off) the gain of the static shift of the ankle point into the
    supported part, less ``margin`` (m); ``heel`` (m/m) the gain along the foot's x while
    the sole stands toe-up (its heel hangs, the CoP on the edge it pivots about) on the DCM
    error backward (``forward`` then does not apply: it stays the gain of a hanging toe),
    while the CoP is more than ``heel_inside`` (m; 0: always) inside the sole's heel edge
    (a toe-up sole with its CoP on its own heel edge is a heel strike or a roll on the heel:
    on a flat floor the Fig. 5 crossing's soles do that, CoP within 6 mm of the heel, and
    acting there lands it airborne for 30 ms)."""

    load: float = 0.2
    tilt: float = 0.052
    margin: float = 0.015
    gain: float = 1.0
    limit: float = 0.03
    rate: float = 0.3
    filter: float = 0.03
    hold: float = 0.3
    shift: float = 0.0
    forward: float = 0.0
    inside: float = 0.0
    heel: float = 1.0
    heel_inside: float = 0.02


class FootSupport:
    """One foot's supported part of the sole (foot frame, m): ``x_lo, x_hi, y_lo, y_hi``,
    the whole sole's ``(back, front, right, left)`` until an edge is measured."""

    def __init__(self, gains: SupportGains, sole: tuple[float, float, float, float]) -> None:
        self.g = gains
        self.sole = sole
        self.reset()

    def reset(self) -> None:
        self.x_lo, self.x_hi, self.y_lo, self.y_hi = self.sole
        self.px = self.py = 0.0
        self.loaded = False
        self.edge = False
        self._level = 0.0         # time level since the last edge (s)

    def update(self, fz: float, px: float, py: float, sx: float, sy: float, min_load: float,
               a: float, dt: float) -> None:
        """``fz`` (N), the CoP ``px``, ``py`` (m, foot frame), the sole's slopes ``sx``,
        ``sy`` (the z components of its x and y axes), ``a`` the CoP filter's factor."""
        g = self.g
        if fz < min_load:
            if self.loaded or self.edge:
                self.reset()
            return
        if not self.loaded:                   # first loaded tick: start the filter at the CoP
            self.px, self.py = px, py
            self.loaded = True
        else:
            self.px += a * (px - self.px)
            self.py += a * (py - self.py)
        s0 = g.tilt
        b_lo, b_hi, r_lo, r_hi = self.sole
        tilted = False
        k = g.inside                          # > 0: an edge only this far inside the sole
        if sy < -s0 and (k <= 0.0 or self.py < r_hi - k):
            self.y_hi, tilted = max(self.py, r_lo), True
        elif sy > s0 and (k <= 0.0 or self.py > r_lo + k):
            self.y_lo, tilted = min(self.py, r_hi), True
        if sx < -s0 and (k <= 0.0 or self.px < b_hi - k):
            self.x_hi, tilted = max(self.px, b_lo), True
        elif sx > s0 and (k <= 0.0 or self.px > b_lo + k):
            self.x_lo, tilted = min(self.px, b_hi), True
        if tilted:
            self.edge = True
            self._level = 0.0
        elif self.edge:
            self._level += dt
            if self._level > g.hold:
                self.x_lo, self.x_hi, self.y_lo, self.y_hi = self.sole
                self.edge = False


def clamp(x: float, lo: float, hi: float) -> float:
    """``x`` into ``[lo, hi]`` (the middle when the interval is empty)."""
    if lo > hi:
        return 0.5 * (lo + hi)
    return lo if x < lo else (hi if x > hi else x)


class SupportShift:
    """The pelvis shift ``dp`` toward the supported parts of the loaded feet (module doc)."""

    def __init__(self, gains: SupportGains) -> None:
        self.g = gains
        self.reset()

    def reset(self) -> None:
        self.dx = self.dy = 0.0
        self.active = False
        self._dt = math.nan

    def update(self, want_x: float, want_y: float, dt: float) -> None:
        g = self.g
        if dt != self._dt:
            self._dt = dt
            self._a = dt / (g.filter + dt) if g.filter > 0.0 else 1.0
            self._step = g.rate * dt
        lim, a, step = g.limit, self._a, self._step
        wx = min(max(g.gain * want_x, -lim), lim)
        wy = min(max(g.gain * want_y, -lim), lim)
        self.dx += min(max(a * (wx - self.dx), -step), step)
        self.dy += min(max(a * (wy - self.dy), -step), step)
        self.active = want_x != 0.0 or want_y != 0.0


class SupportControl:
    """The ``support`` controller (pelvis stage, before the DCM feedback): each foot's
    supported part measured from its F/T sensor's CoP and its inclinometer (the sole's
    rotation); while a loaded foot pivots on an edge, the measured DCM error toward the side
    it hangs over moves the pelvis back (no dead band: the sole's edge is not where the plan
    thinks; with ``shift`` > 0 the ankle point is also brought inside the supported part,
    module doc); while walking, let go at the stop.

    ``sites``: each foot's F/T sensor site (its frame is the foot's); ``depth``: the sensor's
    height above the sole (m); ``soles``: each sole's ``(back, front, right, left)`` about
    the ankle point (m); ``mass`` the robot's (kg); ``height`` the pelvis's (the pendulum's,
    m); ``pelvis`` its first channel in the references."""

    name: ClassVar[str] = "support"
    stage: ClassVar[Stage] = "pelvis"

    def __init__(self, gains: SupportGains, sites: dict[Side, int], depth: dict[Side, float],
                 soles: dict[Side, tuple[float, float, float, float]], mass: float,
                 height: float, pelvis: int) -> None:
        self.g = gains
        self.feet = {s: FootSupport(gains, soles[s]) for s in soles}
        self.shift = SupportShift(gains)
        self.error = DcmError(height, gains.filter)
        self.sites = sites
        self.depth = depth
        self.pelvis = pelvis
        self.min_load = gains.load * 9.81 * mass
        self._d = None
        self._dt = math.nan

    def reset(self) -> None:
        for f in self.feet.values():
            f.reset()
        self.shift.reset()
        self.error.reset()

    def update(self, tick: Tick) -> None:
        d, r, dt, g = tick.d, tick.reading, tick.dt, self.g
        if d is not self._d:                  # views of the sites' rotations (9,)
            self._d = d
            self._feet = tuple((s, self.feet[s], d.site_xmat[self.sites[s]], self.depth[s])
                               for s in self.feet)
        if dt != self._dt:
            self._dt = dt
            self._a = dt / (g.filter + dt) if g.filter > 0.0 else 1.0
        _measure_dcm(tick, self.error, self.pelvis, tick.r)
        xi0, xi1 = self.error.xi
        w, a, min_load, m = r.wrench, self._a, self.min_load, g.margin
        wx = wy = tot = 0.0
        walking = not tick.schedule.at_rest
        for s, foot, xmat, dd in self._feet:
            fx, fy, fz, tx, ty, _ = w[s]
            if fz < min_load:
                if foot.loaded:
                    foot.reset()
                continue
            R = xmat.tolist()
            sx, sy = R[6], R[7]
            foot.update(fz, (-ty - fx * dd) / fz, (tx - fy * dd) / fz, sx, sy, min_load, a, dt)
            if foot.edge and walking:
                c, s_ = R[0], R[3]                    # the foot's heading (cos, sin)
                # the ankle point into the supported part (foot frame)
                ex = g.shift * clamp(0.0, foot.x_lo + m, foot.x_hi - m)
                ey = g.shift * clamp(0.0, foot.y_lo + m, foot.y_hi - m)
                # the DCM error toward the side the sole hangs over (the downhill of its
                # slopes, foot frame), taken back
                hx = -1.0 if sx > g.tilt else (1.0 if sx < -g.tilt else 0.0)
                hy = -1.0 if sy > g.tilt else (1.0 if sy < -g.tilt else 0.0)
                ux = c * xi0 + s_ * xi1               # the DCM error in the foot frame
                uy = -s_ * xi0 + c * xi1
                if hx * ux > 0.0:
                    ex -= ux
                if hx < 0.0:      # toe-up: on an edge of the course, not its own heel
                    k = g.heel_inside
                    ex *= g.heel if k <= 0.0 or foot.px > foot.sole[0] + k else 0.0
                else:
                    ex *= g.forward
                if hy * uy > 0.0:
                    ey -= uy
                wx += fz * (c * ex - s_ * ey)
                wy += fz * (s_ * ex + c * ey)
            tot += fz
        sh = self.shift
        if tot > 0.0 and (wx != 0.0 or wy != 0.0):
            sh.update(wx / tot, wy / tot, dt)
        elif sh.dx != 0.0 or sh.dy != 0.0 or sh.active:
            sh.update(0.0, 0.0, dt)
        tick.pelvis_dx += sh.dx
        tick.pelvis_dy += sh.dy
