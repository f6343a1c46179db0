"""The paper's walking controllers (section III), as the HUBO software ran them.

All four act on the references, never on the torques: the joint servos follow what they
command (Fig. 7). Each is a small object updated once per control period ``dt`` with scalar
arithmetic (no allocation on the online path), with a ``reset`` and an ``active`` flag for
the logs. Their timing is Fig. 12 of the paper.

- :class:`Damping` (ankle roll and pitch, support phase, recovered in swing). The support leg
  is an inverted pendulum on the compliant ankle, ``T = m g l theta - m l^2 theta'' =
  K (theta - u)`` (eq. 5), and the control ``u_m = u - k_d theta'`` (eq. 6) estimates
  ``theta'`` from the measured ankle torque ``T``. As coded in the HUBO software, per period
  ``dt`` (the KAIST control code, models/README.md "[code]")::

      x+ = (1 - dt pa) x + dt (pb - pa) M,      du = -pc (x+ + M)       (rad; M in N m, |M| <= 25)

  i.e. ``du/M = -pc (s + pb)/(s + pa)``, with the coded roll and pitch constants and gains
  1.0 (roll) and 0.6 (pitch).
- :class:`LandingOrientation` (ankle roll and pitch, a short time from touch-down):
  ``u_m = u + T(s) / (C_L s + K_L)`` (eq. 7): the ankle yields to the landing torque like a
  spring-damper, so that the sole settles flat on an inclined or uneven spot; afterwards the
  offset is recovered (Fig. 12).
- :class:`LandingTiming` (the time scheduler): if the swing foot has not touched the ground
  at the end of the swing, the schedule halts and the foot keeps reaching down until contact,
  for at most ``max_wait`` seconds and ``max_reach`` metres (event "A" of Fig. 17).
- :class:`ZmpControl` (pelvis, double support at the stop): moves the pelvis so that the
  measured ZMP comes to the centre of the support polygon, ``dp/dt = k (p_des - p_zmp)``.

Beyond the paper, the balance a walking controller has while walking (each switchable by its
name in :data:`CONTROLLERS`, like the paper's):

- :class:`TorsoAttitude` (ankle roll and pitch of every loaded foot, whenever it carries
  weight): the torso's measured inclination, low-pass filtered, turns the loaded ankles
  against it, ``du = k theta_f`` (a lean forward pitches the feet toward the toes, which
  pushes the body back), saturated. The HUBO walkers fed the torso's IMU into the ankles the
  same way (the Georgia Tech hubo-motion-rt walker).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .sensing import CONTACT_FORCE

CONTROLLERS = ("damping", "landing_orientation", "landing_timing", "zmp", "torso_attitude",
               "step_placement", "dcm", "compliance", "load_transfer", "support",
               "velocity_feedforward", "swing_height", "swing_level", "ground_found")
#: the controllers that run only when a run enables them (``SimOptions.enable``,
#: ``simulate --enable``): step placement, beside the DCM feedback, changes no fall rate that
#: 100 paired courses per plan can tell (79 falls in 500 at 10 mm without it, 83 with), costs
#: a quarter of a control tick's Python and shortens the side step on a flat floor; the load
#: transfer (the landing scheduler's, :mod:`landing`) lands the 40 mm pit at 1.7x the weight
#: instead of 3.1x with the load feed-forward off, changes no fall rate on seeded courses (84
#: against 79 falls in 500 at 10 mm, p = 0.52), and with the feed-forward on (a default since
#: it walks that pit at 2.3x) the forward walk over a 50 mm pit falls with it. (The load
#: feed-forward, ``compliance``, and the partial-support shift, ``support``, are defaults:
#: benchmarks/README.md, walk_as_planned.py and robustness.py; so is the ground found,
#: ``ground_found``, the landing scheduler's millimetres of terrain, :mod:`landing`: on the
#: paired claim courses 205 falls against 238 in 1000 at 10 and 15 mm, p = 0.008.) The servo
#: velocity feed-forward (:mod:`feedforward`) takes the servos' 20 ms lag out of the swing foot
#: and the sway, but on a flat floor the fast walk leaves the ground with it and the side step falls
#: short of its travel (benchmarks/README.md, walk_as_planned.py). The swing foot's height and
#: level (:mod:`swing`) change no fall rate either: 229 falls against 238 in 1000 paired
#: courses at 10 and 15 mm with ``swing_height``; ``swing_level`` makes the flat backward
#: walk's lift-offs 80 ms late.
OPT_IN = ("step_placement", "load_transfer", "velocity_feedforward", "swing_height",
          "swing_level")


@dataclass(frozen=True)
class DampingGains:
    """The damping controller's constants as coded in the HUBO software (models/README.md)."""

    pa_roll: float = 3.939
    pb_roll: float = -4.333
    pc_roll: float = 7.567e-4
    pa_pitch: float = 4.238
    pb_pitch: float = -5.712
    pc_pitch: float = 6.317e-4
    gain_roll: float = 1.0
    gain_pitch: float = 0.6
    saturation: float = 25.0        # N m
    recovery: float = 0.08          # s: time constant of the return to zero in swing


def _decay(dt: float, tau: float) -> float | None:
    """The first-order return to zero over one period ``dt``, ``x+ = x exp(-dt / tau)``: the
    factor ``exp(-dt / tau)``, computed once per period; None for ``tau = 0`` (``x+ = 0``)."""
    return math.exp(-dt / tau) if tau > 0.0 else None


class Damping:
    """Damping controller of one ankle (roll and pitch).

    ``M`` is the ground's moment on the foot about the sensor's X (roll) and Y (pitch) axes,
    and the output adds to the ankle roll and pitch joint references (both about +X and +Y):
    with these conventions the coded law damps the oscillation as it is (``sign`` = 1; the
    simulation test ``test_damping_lowers_the_single_support_oscillation`` measures it). A
    model with other sensor or joint conventions flips it with ``sign``."""

    def __init__(self, gains: DampingGains | None = None, sign: float = 1.0) -> None:
        self.g = gains or DampingGains()
        self.sign = sign
        self.reset()

    def reset(self) -> None:
        self.x_roll = self.x_pitch = 0.0
        self.roll = self.pitch = 0.0
        self.active = False
        self._dt = math.nan             # the period the constants below are for

    def _constants(self, dt: float) -> None:
        """The coded law's per-period factors for ``dt``: the same expressions (and
        association) as written out in :meth:`update`'s formula, computed once per period."""
        g = self.g
        self._dt = dt
        self._ax_roll, self._bx_roll = 1.0 - dt * g.pa_roll, dt * (g.pb_roll - g.pa_roll)
        self._ax_pitch, self._bx_pitch = 1.0 - dt * g.pa_pitch, dt * (g.pb_pitch - g.pa_pitch)
        self._k_roll = -self.sign * g.gain_roll * g.pc_roll
        self._k_pitch = -self.sign * g.gain_pitch * g.pc_pitch
        self._decay = _decay(dt, g.recovery)
        self._sat = (-g.saturation, g.saturation)

    def update(self, m_roll: float, m_pitch: float, support: bool, dt: float) -> None:
        """``m_roll``, ``m_pitch``: the ground's moment about the ankle axes (N m)::

            x+ = (1 - dt pa) x + dt (pb - pa) M,    u = -sign gain pc (x+ + M)
        """
        if dt != self._dt:
            self._constants(dt)
        self.active = support
        if support:
            # mr = min(max(m_roll, -sat), sat), as the builtins decide (ties and NaN included)
            lo, sat = self._sat
            mr = lo if lo > m_roll else m_roll
            mr = sat if sat < mr else mr
            mp = lo if lo > m_pitch else m_pitch
            mp = sat if sat < mp else mp
            self.x_roll = xr = self._ax_roll * self.x_roll + self._bx_roll * mr
            self.x_pitch = xp = self._ax_pitch * self.x_pitch + self._bx_pitch * mp
            self.roll = self._k_roll * (xr + mr)
            self.pitch = self._k_pitch * (xp + mp)
        elif (k := self._decay) is not None:
            self.x_roll *= k
            self.x_pitch *= k
            self.roll *= k
            self.pitch *= k
        else:
            self.x_roll = self.x_pitch = self.roll = self.pitch = 0.0


@dataclass(frozen=True)
class LandingGains:
    """Landing orientation: the ankle's yielding stiffness K_L (N m/rad) and damping C_L
    (N m s/rad) of eq. (7), how long after touch-down it acts, and its limit (rad)."""

    stiffness: float = 1000.0
    damping: float = 30.0
    window: float = 0.15
    limit: float = 0.08
    recovery: float = 0.1


class LandingOrientation:
    """Landing orientation controller of one ankle (roll and pitch), eq. (7)."""

    def __init__(self, gains: LandingGains | None = None, sign: float = 1.0) -> None:
        self.g = gains or LandingGains()
        self.sign = sign
        self.reset()

    def reset(self) -> None:
        self.roll = self.pitch = 0.0
        self.since = math.inf
        self.active = False
        self._dt = math.nan             # the period ``_decay`` is for

    def touch_down(self) -> None:
        self.since = 0.0

    def update(self, m_roll: float, m_pitch: float, support: bool, dt: float) -> None:
        g = self.g
        if dt != self._dt:
            self._dt, self._decay = dt, _decay(dt, g.recovery)
        if support and self.since < g.window:
            self.active = True
            # C_L theta' + K_L theta = s T: the offset follows the torque through a first order lag
            self.roll += dt * (self.sign * m_roll - g.stiffness * self.roll) / g.damping
            self.pitch += dt * (self.sign * m_pitch - g.stiffness * self.pitch) / g.damping
            # min(max(x, -limit), limit) as the builtins decide (ties and NaN included)
            lim = g.limit
            lo = -lim
            x = self.roll
            x = lo if lo > x else x
            self.roll = lim if lim < x else x
            x = self.pitch
            x = lo if lo > x else x
            self.pitch = lim if lim < x else x
            self.since += dt
            return
        # in swing, or after the short landing period: recover (Fig. 12)
        self.active = False
        if support:
            self.since += dt
        else:
            self.since = math.inf
        if (k := self._decay) is not None:
            self.roll *= k
            self.pitch *= k
        else:
            self.roll = self.pitch = 0.0


@dataclass(frozen=True)
class TimingGains:
    """Landing timing: contact threshold (N), how fast the foot keeps reaching down (m/s),
    how far (m) and how long (s) at most."""

    contact_force: float = CONTACT_FORCE
    reach_speed: float = 0.1
    max_reach: float = 0.08
    max_wait: float = 1.0


class LandingTiming:
    """The time scheduler's hold: the schedule clock stops while the swing foot searches."""

    def __init__(self, gains: TimingGains | None = None) -> None:
        self.g = gains or TimingGains()
        self.reset()

    def reset(self) -> None:
        self.holding = False
        self.waited = 0.0
        self.reach = 0.0
        self.timed_out = False

    @property
    def active(self) -> bool:
        return self.holding

    def start(self) -> None:
        self.holding, self.waited, self.reach, self.timed_out = True, 0.0, 0.0, False

    def update(self, touching: bool, dt: float) -> bool:
        """Advance a hold; True when it ends (contact, or the wait ran out)."""
        if not self.holding:
            return False
        if touching:
            self.holding = False
            return True
        self.waited += dt
        self.reach = min(self.g.max_reach, self.reach + self.g.reach_speed * dt)
        if self.waited >= self.g.max_wait:
            self.holding = False
            self.timed_out = True
            return True
        return False


@dataclass(frozen=True)
class ZmpGains:
    """ZMP controller: gain (1/s) on the ZMP error, the time constant (s) of the low-pass
    filter that keeps it from chasing the robot's rocking, and the largest pelvis offset (m)."""

    gain: float = 0.8
    filter: float = 0.25
    limit: float = 0.04


class ZmpControl:
    """Pelvis offset that brings the measured ZMP to a desired point (double support, stop):
    ``d offset/dt = k (p_des - p_zmp_filtered)``, saturated."""

    def __init__(self, gains: ZmpGains | None = None) -> None:
        self.g = gains or ZmpGains()
        self.reset()

    def reset(self) -> None:
        self.dx = self.dy = 0.0
        self.fx = self.fy = math.nan
        self.active = False

    def update(self, zmp_x: float, zmp_y: float, want_x: float, want_y: float, on: bool,
               dt: float) -> None:
        self.active = on
        if not on or math.isnan(zmp_x):
            return
        g = self.g
        if math.isnan(self.fx):
            self.fx, self.fy = zmp_x, zmp_y
        a = dt / (g.filter + dt)
        self.fx += a * (zmp_x - self.fx)
        self.fy += a * (zmp_y - self.fy)
        self.dx = min(max(self.dx + dt * g.gain * (want_x - self.fx), -g.limit), g.limit)
        self.dy = min(max(self.dy + dt * g.gain * (want_y - self.fy), -g.limit), g.limit)


@dataclass(frozen=True)
class AttitudeGains:
    """Torso attitude feedback: ankle offset per radian of torso roll and pitch (rad/rad) and
    per rad/s of their rates (s, from the gyro), the time constant (s) of the filter on the
    inclination, the largest offset (rad) and the time constant (s) with which an ankle
    engages when it carries weight and lets go when it does not."""

    roll: float = 0.5
    pitch: float = 1.0
    roll_rate: float = 0.15
    pitch_rate: float = 0.3
    filter: float = 0.08
    deadband: float = 0.0
    limit: float = 0.1
    recovery: float = 0.1


class TorsoFilter:
    """The torso's roll and pitch (the inclination sensor) and their rates (the gyro), each
    through a first-order filter, ``x_f += a (x - x_f)`` with ``a = dt / (filter + dt)``
    (unfiltered, the gyro's landing impacts make the loaded ankles chatter), and the offset
    they ask of a foot that carries all the weight, ``u = k theta_f + k_d omega_f`` (beyond
    the dead band). One per run: every ankle's :class:`TorsoAttitude` reads the same."""

    def __init__(self, gains: AttitudeGains | None = None) -> None:
        self.g = gains or AttitudeGains()
        self.reset()

    def reset(self) -> None:
        self.f_roll = self.f_pitch = self.w_roll = self.w_pitch = 0.0
        self.u_roll = self.u_pitch = 0.0
        self._dt = math.nan             # the period the filter's constant is for

    def update(self, torso_roll: float, torso_pitch: float, dt: float,
               roll_rate: float = 0.0, pitch_rate: float = 0.0) -> None:
        if dt != self._dt:              # once per period: the same doubles every tick
            g = self.g
            self._dt = dt
            self._a = dt / (g.filter + dt) if g.filter > 0.0 else 1.0
        a = self._a
        self.f_roll += a * (torso_roll - self.f_roll)
        self.f_pitch += a * (torso_pitch - self.f_pitch)
        self.w_roll += a * (roll_rate - self.w_roll)
        self.w_pitch += a * (pitch_rate - self.w_pitch)
        g = self.g
        # dcm.dead_band(x, band), written out (one call less per signal and tick)
        band, x = g.deadband, self.f_roll
        x = x - band if x > band else (x + band if x < -band else 0.0)
        self.u_roll = g.roll * x + g.roll_rate * self.w_roll
        x = self.f_pitch
        x = x - band if x > band else (x + band if x < -band else 0.0)
        self.u_pitch = g.pitch * x + g.pitch_rate * self.w_pitch


class TorsoAttitude:
    """Torso attitude feedback on one ankle (roll and pitch): while the foot carries weight,
    ``u_m = u + k theta_f + k_d omega_f`` with ``theta_f`` the torso's roll or pitch (the
    inclination sensor) and ``omega_f`` its rate (the gyro), each through a first-order
    filter (:class:`TorsoFilter`); the sign turns the ankle so that the floor's reaction
    rights the torso. The offset scales with the foot's share of the weight and engages or
    lets go smoothly."""

    def __init__(self, gains: AttitudeGains | None = None) -> None:
        self.g = gains or AttitudeGains()
        self.reset()

    def reset(self) -> None:
        self.roll = self.pitch = 0.0
        self.engaged = 1.0
        self.active = False
        self._dt = math.nan             # the period the engagement's constant is for

    def update(self, torso: TorsoFilter, loaded: bool, dt: float, share: float = 1.0) -> None:
        """``torso``: the filtered torso signals, updated for this tick; ``share``: the part
        of the robot's weight this foot carries (0..1); the offset scales with it, so that a
        lightly loaded foot (landing, lifting) is not turned on the ground (it would creep)."""
        if dt != self._dt:              # once per period: the same double every tick
            g = self.g
            self._dt = dt
            self._k = math.exp(-dt / g.recovery) if g.recovery > 0.0 else math.nan
            self._smooth = g.recovery > 0.0
            self._lim = (-g.limit, g.limit)
        self.active = loaded
        # engaged while loaded, let go when not, both over ``recovery`` (no kick either way)
        target = 1.0 if loaded else 0.0
        self.engaged = e = target + (self.engaged - target) * self._k \
            if self._smooth else target
        # min(max(.), .) as the builtins decide (ties and NaN included), written out
        share = 0.0 if 0.0 > share else share
        share = e * (1.0 if 1.0 < share else share)
        lo, lim = self._lim
        x = share * torso.u_roll
        x = lo if lo > x else x
        self.roll = lim if lim < x else x
        x = share * torso.u_pitch
        x = lo if lo > x else x
        self.pitch = lim if lim < x else x
