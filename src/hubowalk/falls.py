"""Fall detection: the run ends when the torso tilts past a limit or the pelvis sinks."""

from __future__ import annotations

import math

from .events import Event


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
