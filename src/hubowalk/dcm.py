"""The DCM (capture point) of the measured body against the plan's, and the pelvis feedback
that brings it back while walking.

Beyond the paper. The body over its support is a linear inverted pendulum of height ``z_c``
(``omega = sqrt(g / z_c)``); its divergent component of motion (DCM, the capture point) is
``xi = c + c' / omega`` (Englsberger et al. 2011, eq. 10). The plan's pelvis motion has its own
DCM; what feedback needs is the measured one's error::

    e      = (p_pelvis - p_pelvis_ref) - (p_stance - p_stance_ref)       (2,) m, world x, y
    xi_err = e + e' / omega

with ``e`` the pelvis's error relative to the loaded feet (weighted by their measured normal
force: a foot that crept or a course that drifted is not an error of the body) and ``e'`` its
rate through a first-order filter (:class:`DcmError`).

:class:`DcmFeedback` (the ``dcm`` controller) moves the pelvis reference against the error,
``dp = -k (xi_err - band)`` (beyond a dead band, saturated, rate limited): the legs carry the
pelvis back over the feet before the ankles' moment runs out at the sole's edge (the "ZMP
nudging" of the hips of the Georgia Tech Hubo walker; the DCM feedback of LIPM walking
controllers, e.g. mc_rtc's, acts on the same error).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

GRAVITY = 9.81


def dead_band(x: float, band: float) -> float:
    """``x`` less a dead band either side of zero."""
    return x - band if x > band else (x + band if x < -band else 0.0)


class DcmError:
    """The measured DCM's error from the plan's (see the module doc), updated per tick.

    The rate ``e'`` is the pelvis's measured velocity against its reference's (the feet
    stand still), not the difference of ``e``: which feet are loaded changes in a tick at
    every landing, and so would ``e``. Both go through the first-order ``filter`` (s)."""

    def __init__(self, height: float, filter: float) -> None:
        self.omega = math.sqrt(GRAVITY / height)
        self.filter = filter
        self.reset()

    def reset(self) -> None:
        self.e = [math.nan, math.nan]
        self.de = [0.0, 0.0]
        self.xi = [0.0, 0.0]
        self._ref = [math.nan, math.nan]
        self._dt = math.nan                  # the period the filter's constant is for
        self._a = 1.0

    def measure(self, ex: float, ey: float, vx: float, vy: float, ref_x: float, ref_y: float,
                dt: float) -> None:
        """``ex``, ``ey``: the pelvis's error relative to the loaded feet (m, world);
        ``vx``, ``vy``: its measured velocity (m/s, world); ``ref_x``, ``ref_y``: its
        reference (m, world), whose rate is subtracted from the velocity."""
        if math.isnan(self.e[0]):
            self.e = [ex, ey]
            self._ref = [ref_x, ref_y]
        if dt != self._dt:                   # once per period: the same double every tick
            self._dt = dt
            self._a = dt / (self.filter + dt) if self.filter > 0.0 else 1.0
        a, e, de, xi, rf, omega = self._a, self.e, self.de, self.xi, self._ref, self.omega
        rate = vx - (ref_x - rf[0]) / dt
        rf[0] = ref_x
        de[0] += a * (rate - de[0])
        e[0] += a * (ex - e[0])
        xi[0] = e[0] + de[0] / omega
        rate = vy - (ref_y - rf[1]) / dt
        rf[1] = ref_y
        de[1] += a * (rate - de[1])
        e[1] += a * (ey - e[1])
        xi[1] = e[1] + de[1] / omega


@dataclass(frozen=True)
class DcmGains:
    """DCM feedback on the pelvis: ``gain`` (m/m) on the DCM error sideways and
    ``gain_forward`` along x, each beyond a dead band (m: on a flat floor the walk's own
    rocking stays inside it), the filter (s) on the error and its rate, the largest offset
    (m, each axis), how fast it may move (m/s), an optional filter (s) on it, and the time
    constant (s) with which it returns to zero once the walk is over (the ZMP controller
    takes over). The forward gain is 0: along x it made the fast walk bounce on its stance
    leg (landings at 4-7x the weight on a flat floor)."""

    gain: float = 1.0
    gain_forward: float = 0.0
    deadband: float = 0.04
    deadband_forward: float = 0.05
    filter: float = 0.03
    limit: float = 0.03
    rate: float = 1.0
    smooth: float = 0.0
    recovery: float = 0.2


class DcmFeedback:
    """The pelvis offset ``dp = -k xi_err``, saturated, while walking (see the module doc)."""

    def __init__(self, gains: DcmGains, height: float) -> None:
        self.g = gains
        self.error = DcmError(height, gains.filter)
        self.reset()

    def reset(self) -> None:
        self.error.reset()
        self.dx = self.dy = 0.0
        self.active = False
        self._dt = math.nan                  # the period the constants are for

    def update(self, walking: bool, dt: float) -> None:
        g = self.g
        self.active = walking
        if dt != self._dt:                   # the per-period constants, once per period
            self._dt = dt
            self._a = dt / (g.smooth + dt) if g.smooth > 0.0 else 1.0
            self._step = g.rate * dt
            self._k = math.exp(-dt / g.recovery) if g.recovery > 0.0 else 0.0
        if walking:
            xi = self.error.xi
            a, step = self._a, self._step
            wx = min(max(-g.gain_forward * dead_band(xi[0], g.deadband_forward), -g.limit), g.limit)
            wy = min(max(-g.gain * dead_band(xi[1], g.deadband), -g.limit), g.limit)
            self.dx += min(max(a * (wx - self.dx), -step), step)
            self.dy += min(max(a * (wy - self.dy), -step), step)
        else:
            k = self._k
            self.dx *= k
            self.dy *= k
