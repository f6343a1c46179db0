"""Fall detection, and why a simulated walk fell.

:class:`FallDetector`: the run ends when the torso tilts past a limit or the pelvis sinks.

A fall is told by its first cause among what the simulation noticed in the seconds before it
(the events of the run), and by the direction it fell (the torso's roll and pitch when the
fall was declared):

- ``trip``: the swing foot met the ground or a bump in the first part of its swing;
- ``hold timeout``: a landing hold ran out of time with the foot still in the air;
- ``bump landing``: a foot landed early, on something higher than the plan's ground;
- ``pit landing``: a foot found no ground at the end of its swing (a landing hold);
- otherwise the direction alone (``pitched back``, ``pitched forward``, ``rolled left``,
  ``rolled right``).

The text reads, e.g., "pitched back after a landing on a bump at step 12" or "tripped: the
swing foot hit a bump at step 7, then rolled right".
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Protocol

from .events import Event

#: how far back before the fall an event may be its cause (s)
LOOKBACK = 3.0

#: event kinds that can start a fall, the cause they name, and how it reads
_CAUSES = {
    "swing_contact": ("trip", "tripped: the swing foot hit the ground or a bump at step {step}"),
    "landing_hold_timeout": ("hold timeout", "a landing hold timed out at step {step}"),
    "early_touch_down": ("bump landing", "a landing on a bump at step {step}"),
    "landing_hold_start": ("pit landing", "a landing that found no ground (a pit) at step "
                                          "{step}"),
}
#: when several happened, the earliest of these wins; a timeout outranks the hold it ends
_RANK = ("swing_contact", "early_touch_down", "landing_hold_timeout", "landing_hold_start")


class EventLike(Protocol):
    """What fall_cause reads of an event (read-only, as :class:`Event` has it)."""

    @property
    def t(self) -> float: ...

    @property
    def kind(self) -> str: ...

    @property
    def step(self) -> int: ...

    @property
    def detail(self) -> str: ...


@dataclass(frozen=True)
class FallCause:
    """``key`` names the cause for counting (see the module doc); ``text`` says it whole."""

    key: str
    direction: str
    text: str


def direction(roll: float, pitch: float) -> str:
    """Which way the torso went: the larger of its roll and pitch (rad; pitch > 0 is nose
    down, roll > 0 lifts the left side, i.e. the body goes to the right)."""
    if abs(pitch) >= abs(roll):
        return "pitched forward" if pitch > 0 else "pitched back"
    return "rolled right" if roll > 0 else "rolled left"


def fall_cause(events: Iterable[EventLike], t_fall: float, roll: float, pitch: float
               ) -> FallCause:
    """The first cause of a fall at ``t_fall`` among ``events`` (see the module doc)."""
    way = direction(roll, pitch)
    recent = [e for e in events if t_fall - LOOKBACK <= e.t <= t_fall and e.kind in _CAUSES]
    if not recent:
        return FallCause(way, way, way)
    # the earliest event; between events of the same step, the one that explains most
    first_t = min(e.t for e in recent)
    first_step = min(e.step for e in recent if e.t == first_t)
    same = [e for e in recent if e.step == first_step]
    e = min(same, key=lambda e: (_RANK.index(e.kind), e.t))
    key, text = _CAUSES[e.kind]
    what = text.format(step=e.step)
    if key == "trip":
        return FallCause(key, way, f"{what}, then {way}")
    return FallCause(key, way, f"{way} after {what}")


class FallDetector:
    """A fall: tilt (the angle between the pelvis's Z axis and the world's) over ``max_tilt``
    (rad), or the pelvis below ``min_height`` (m)."""

    def __init__(self, max_tilt: float, min_height: float) -> None:
        self.max_tilt = max_tilt
        self.min_height = min_height

    def check(self, t: float, tilt: float, height: float, step: int) -> Event | None:
        """The fall event if this state is a fall, else None."""
        if tilt > self.max_tilt or height < self.min_height:
            return Event(t, "fall", step, f"tilt {math.degrees(tilt):.1f} deg, pelvis height "
                                          f"{height:.3f} m")
        return None
