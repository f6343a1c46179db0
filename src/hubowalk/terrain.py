"""Terrain: box bumps and pits on the floor, from ``--bump`` specs or a plan's ``terrain:``.

A bump is an axis-aligned box standing on the floor (``height > 0``) or a pit sunk into it
(``height < 0``), centred at ``(x, y)`` with extent ``length`` along X and ``width`` along Y,
all in metres (docs/interfaces.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import HubowalkError

BUMP_KEYS = ("x", "y", "length", "width", "height")
BUMP_DEFAULTS = {"y": 0.0, "length": 0.3, "width": 0.6}
BUMP_REQUIRED = ("x", "height")
#: largest bump or pit the command line accepts, metres (a pit deeper than a leg is a cliff)
MAX_BUMP_HEIGHT = 0.5
#: smallest bump or pit height, length and width, metres: below a tenth of a millimetre a
#: box is no terrain (and MuJoCo refuses a size that rounds to 0 in single precision)
MIN_BUMP_SIZE = 1e-4
#: the ground a bump may stand on, metres (the area the simulated scene tiles around pits)
GROUND_X = (-10.0, 60.0)
GROUND_Y = (-20.0, 20.0)


class BumpError(HubowalkError):
    """A bump spec is malformed or out of range. ``key`` names the offending key."""

    def __init__(self, reason: str, key: str | None = None) -> None:
        self.reason = reason
        self.key = key
        super().__init__(f"{key}: {reason}" if key else reason)


@dataclass(frozen=True)
class Bump:
    """One box bump (height > 0) or pit (height < 0) on the floor. Metres, world frame."""

    x: float
    height: float
    y: float = 0.0
    length: float = 0.3
    width: float = 0.6

    def __post_init__(self) -> None:
        for key in BUMP_KEYS:
            value = getattr(self, key)
            if isinstance(value, bool) or not isinstance(value, (int, float)):
                raise BumpError(f"must be a number, got {value!r}", key)
            if not math.isfinite(value):
                raise BumpError(f"must be finite, got {value!r}", key)
        for key, (ground_lo, ground_hi) in (("length", GROUND_X), ("width", GROUND_Y)):
            value = getattr(self, key)
            if not MIN_BUMP_SIZE <= value <= ground_hi - ground_lo:
                raise BumpError(f"must be from {MIN_BUMP_SIZE} to {ground_hi - ground_lo:g} m, got "
                                f"{value!r}", key)
        if not MIN_BUMP_SIZE <= abs(self.height) <= MAX_BUMP_HEIGHT:
            raise BumpError(f"must be from {MIN_BUMP_SIZE} to {MAX_BUMP_HEIGHT} m, or as "
                            f"deep for a pit (negative), got {self.height!r}", "height")
        for key, centre, half, (lo, hi) in (("x", self.x, self.length / 2, GROUND_X),
                                            ("y", self.y, self.width / 2, GROUND_Y)):
            if centre - half < lo or centre + half > hi:
                raise BumpError(f"the bump must lie on the ground from {lo:g} to {hi:g} m, "
                                f"got {centre!r} (extent {2 * half:g} m)", key)

    @property
    def box(self) -> tuple[float, float, float, float]:
        """Its footprint (x0, x1, y0, y1), metres."""
        return (self.x - self.length / 2, self.x + self.length / 2,
                self.y - self.width / 2, self.y + self.width / 2)

    @classmethod
    def from_mapping(cls, values: dict) -> "Bump":
        """Build from a mapping of the bump keys of docs/interfaces.md, with their defaults."""
        unknown = [k for k in values if k not in BUMP_KEYS]
        if unknown:
            raise BumpError(f"unknown key (known: {', '.join(BUMP_KEYS)})", unknown[0])
        for key in BUMP_REQUIRED:
            if key not in values:
                raise BumpError("is required", key)
        return cls(**{**BUMP_DEFAULTS, **values})


def under_the_feet(bump: Bump, feet: dict[str, np.ndarray]) -> str | None:
    """The foot a bump or pit would start under, or None. ``feet``: per foot the corners
    (M, 2) of its sole, x and y in the world, at the start of the walk. A robot whose feet
    start inside a box, or over a pit, is not standing on the ground it was planned for."""
    x0, x1, y0, y1 = bump.box
    for side, corners in feet.items():
        fx0, fy0 = corners.min(axis=0)
        fx1, fy1 = corners.max(axis=0)
        if fx0 < x1 and x0 < fx1 and fy0 < y1 and y0 < fy1:
            return side
    return None


def parse_bump_spec(spec: str) -> Bump:
    """Parse ``x=1.2,height=-0.03[,y=..][,length=..][,width=..]`` (metres)."""
    values: dict[str, float] = {}
    for part in spec.split(","):
        part = part.strip()
        if not part:
            continue
        key, sep, text = part.partition("=")
        key = key.strip()
        if not sep:
            raise BumpError(f"expected key=value, got {part!r}")
        if key in values:
            raise BumpError("given twice", key)
        try:
            values[key] = float(text)
        except ValueError:
            raise BumpError(f"not a number: {text.strip()!r}", key) from None
    return Bump.from_mapping(values)
