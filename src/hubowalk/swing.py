"""The swing foot on rough ground: its height taken back from the measured ankle, a reflex
after a trip, and the sole kept level in the air.

Beyond the paper (its swing ankle follows the pattern open-loop); both opt-in. On the seeded
courses the swing sole scuffs the floor soon after lift-off far more often than the plan's
``lift`` suggests (benchmarks/README.md, "Trips and the fast walk"): the leg lags its rising
reference (the position servos; 5-26 mm under it at the fatal scuffs, when the body has
sagged or rolled) and the sole follows the torso's pitch (the toe dips ``0.153 sin(theta)``:
7 mm at 2.7 deg). Both act on what the sensors measure of a foot that has left the ground
(its F/T under the lift-off force since its lift-off,
:class:`~hubowalk.landing.LandingScheduler`'s ``lifted``), never on the schedule alone.
Measured: neither lowers the trips on 100 paired courses per plan; ``swing_height`` trades
falls between plans and seed sets (the fast walk at 15 mm 48 falls against 63 on the claim
seeds, 33 against 31 on the tuning seeds; the forward walk 53 against 47), and
``swing_level`` costs the backward walk's flat-floor lift-offs.

**Swing height** (``swing_height``, pelvis stage, before the inverse kinematics), on the
swing ankle's height reference ``z_r`` against its measured height ``z`` (the ankle point,
world), with the swing's schedule phase ``u`` (0 at lift-off, 1 at the planned landing)::

    e     = z_r - z                       (the deficit, through a first-order filter)
    h*    = w(u) (clip(k (e - e0), 0, h_max) + h_trip [tripped this swing]
                  + T max(z_r', 0) [u < 1/2])
    w(u)  = 1 for u <= u0, (1 + cos(pi (u - u0) / (u1 - u0))) / 2 up to u1, 0 after
    z_cmd = z_r + h,    h -> h* at most ``rate`` (m/s)

so the foot gets back the clearance the plan asked for beyond a dead band ``e0`` (the
servo's lag behind a rising reference is some 5-10 mm early in a flat swing: taking that
back too landed the fast walk at 2.8x the weight instead of 2.1x), lifts ``h_trip``
higher for the rest of a swing whose foot has touched in its first part (the scheduler's
``swing_contact``, a trip; off by default: 15 mm made the forward walk fall more), and
comes down to the plan's height by ``u1``, ahead of its landing: the landing
and its timing stay the plan's.

**Swing level** (``swing_level``, ankle stage): while the foot is in the air (lifted, its
normal force under ``level_force``), its ankle roll and pitch turn the sole back to level, an
integral on the foot's measured inclination (its inclinometer: the F/T site's rotation;
``s_x``, ``s_y`` the z components of the sole's x and y axes), faded like the height::

    p' = s_x / tau,   r' = -s_y / tau   (each clipped to ``limit``);   offsets w(u) (p, r)

so the foot lands as the plan has it (the landing controllers' business); once it touches or
the swing is over the integrals go back to zero over ``release`` seconds. (Held level to the
touch-down and released after it, the side step on a flat floor landed at 2.6x the weight and
was 30 ms airborne; as it is, the backward walk's lift-offs come 80 ms late instead of 20.)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from .control import Stage, Tick
from .landing import ANKLE_CHANNEL
from .sides import SIDES, Side


@dataclass(frozen=True)
class SwingGains:
    """``gain`` (m/m) on the filtered height deficit beyond ``deadband`` (m), at most
    ``clear_max`` (m); ``trip`` (m) the extra height for the rest of a tripped swing (0: off;
    15 mm made the forward walk fall on 30 of 48 tuning courses at 15 mm against 20 without
    it, benchmarks/README.md); ``fade_start``, ``fade_end``: the swing phases between which
    both come down to nothing; ``rate`` (m/s) the rate limit of the height offset;
    ``filter`` (s) on the deficit; ``lead`` (s, 0: off) the reference's rising speed times
    this added in the rising half of the swing (the servo's lag taken ahead of it);
    ``level_tau`` (s) the levelling integral's time constant, at most ``level_limit`` (rad),
    only under ``level_force`` (N) on the foot, released over ``release`` (s)."""

    gain: float = 1.0
    deadband: float = 0.008
    lead: float = 0.0
    clear_max: float = 0.02
    trip: float = 0.0
    fade_start: float = 0.6
    fade_end: float = 0.85
    rate: float = 0.3
    filter: float = 0.02
    level_tau: float = 0.04
    level_limit: float = 0.15
    level_force: float = 20.0
    release: float = 0.1


def fade(u: float, u0: float, u1: float) -> float:
    """``w(u)``: 1 up to ``u0``, a half cosine down to 0 at ``u1``, 0 after (module doc)."""
    if u <= u0:
        return 1.0
    if u >= u1:
        return 0.0
    return 0.5 * (1.0 + math.cos(math.pi * (u - u0) / (u1 - u0)))


def _flying(tick: Tick, s: str) -> tuple[bool, float]:
    """The schedule's swing foot ``s`` has left the ground and not yet landed (no early
    touch-down, its landing not yet checked); and its swing phase ``u``."""
    sch = tick.schedule
    k = sch.step
    if sch.swing != s or sch.at_rest or k < sch.checked or sch.lifted[s] != k or \
            sch.landed[s] == k or sch.early[s] is not None:
        return False, 0.0
    rec = sch.gen.records[k]
    return True, (sch.t_sched - rec.t1) / (rec.t2 - rec.t1)


class SwingHeight:
    """The ``swing_height`` controller (pelvis stage): see the module doc. It moves the swing
    ankle's height reference, in ``tick.ref`` and ``tick.r`` both."""

    name: ClassVar[str] = "swing_height"
    stage: ClassVar[Stage] = "pelvis"
    writes_ref: ClassVar[bool] = True
    keeps_r: ClassVar[bool] = True

    def __init__(self, gains: SwingGains) -> None:
        self.g = gains
        self._z = tuple((s, ANKLE_CHANNEL[s] + 2) for s in SIDES)
        self._dt = math.nan
        self.reset()

    def reset(self) -> None:
        self.h = {s: 0.0 for s in SIDES}        # the height offset (m)
        self.e = {s: 0.0 for s in SIDES}        # the filtered deficit (m)
        self._last = {s: math.nan for s in SIDES}   # the last tick's reference (m)
        self.active = False

    def update(self, tick: Tick) -> None:
        g, dt = self.g, tick.dt
        if dt != self._dt:
            self._dt = dt
            self._a = dt / (g.filter + dt) if g.filter > 0.0 else 1.0
            self._step = g.rate * dt
        sch, ankle, ref, rl = tick.schedule, tick.reading.ankle, tick.ref, tick.r
        active = False
        last, lead = self._last, g.lead
        for s, c in self._z:
            flying, u = _flying(tick, s)
            h = self.h[s]
            z_r = rl[c]
            if flying:
                e = self.e[s] = self.e[s] + self._a * (z_r - ankle[s][2] - self.e[s])
                want = g.gain * (e - g.deadband)
                want = 0.0 if want < 0.0 else (g.clear_max if want > g.clear_max else want)
                if sch.tripped[s] == sch.step:
                    want += g.trip
                if lead > 0.0 and u < 0.5:
                    # the servo's lag behind a rising reference, ahead of it: T z_r'
                    v = (z_r - last[s]) / dt
                    if v > 0.0:
                        want += lead * v
                want *= fade(u, g.fade_start, g.fade_end)
                active = True
            else:
                self.e[s] = 0.0
                want = 0.0
            last[s] = z_r
            if h != want:
                st = self._step
                h = want if abs(want - h) <= st else (h + st if want > h else h - st)
                self.h[s] = h
            if h != 0.0:
                ref[c] = rl[c] = rl[c] + h
        self.active = active


class SwingLevel:
    """The ``swing_level`` controller (ankle stage): see the module doc. ``sites``: each
    foot's F/T sensor site (its frame is the foot's)."""

    name: ClassVar[str] = "swing_level"
    stage: ClassVar[Stage] = "ankle"

    def __init__(self, gains: SwingGains, sites: dict[Side, int]) -> None:
        self.g = gains
        self.sites = sites
        self._d = None
        self._dt = math.nan
        self.reset()

    def reset(self) -> None:
        self.roll = {s: 0.0 for s in SIDES}
        self.pitch = {s: 0.0 for s in SIDES}
        self.weight = {s: 0.0 for s in SIDES}   # the fade w(u) applied last (held in release)
        self.active = False

    def update(self, tick: Tick) -> None:
        d, g, dt = tick.d, self.g, tick.dt
        if d is not self._d:
            self._d = d
            self._feet = tuple((s, d.site_xmat[self.sites[s]]) for s in SIDES)
        if dt != self._dt:
            self._dt = dt
            self._k = dt / g.level_tau
            self._decay = math.exp(-dt / g.release) if g.release > 0.0 else 0.0
        w, lim, light = tick.reading.wrench, g.level_limit, g.level_force
        out_roll, out_pitch = tick.ankle_roll, tick.ankle_pitch
        active = False
        for s, xmat in self._feet:
            flying, u = _flying(tick, s)
            p, r = self.pitch[s], self.roll[s]
            f = 0.0
            if flying and w[s][2] < light:
                f = fade(u, g.fade_start, g.fade_end)
                R = xmat.tolist()
                # a toe down (s_x < 0) turns the ankle toe-up; the left side up (s_y > 0)
                # rolls it back
                p += self._k * R[6]
                r -= self._k * R[7]
                p = -lim if p < -lim else (lim if p > lim else p)
                r = -lim if r < -lim else (lim if r > lim else r)
                active = True
            elif p != 0.0 or r != 0.0:
                p *= self._decay
                r *= self._decay
                if abs(p) < 1e-6 and abs(r) < 1e-6:
                    p = r = 0.0
                f = self.weight[s]
            self.pitch[s], self.roll[s], self.weight[s] = p, r, f
            out_roll[s] += f * r
            out_pitch[s] += f * p
        self.active = active
