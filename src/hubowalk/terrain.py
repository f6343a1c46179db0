"""Terrain: box bumps and pits on the floor, from ``--bump`` specs or a plan's ``terrain:``.

A bump is an axis-aligned box standing on the floor (``height > 0``) or a pit sunk into it
(``height < 0``), centred at ``(x, y)`` with extent ``length`` along X and ``width`` along Y,
all in metres (INTERFACES.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .errors import HubowalkError

BUMP_KEYS = ("x", "y", "length", "width", "height")
BUMP_DEFAULTS = {"y": 0.0, "length": 0.3, "width": 0.6}
BUMP_REQUIRED = ("x", "height")
#: largest bump or pit the command line accepts, metres (a pit deeper than a leg is a cliff)
MAX_BUMP_HEIGHT = 0.5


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
        if self.length <= 0.0:
            raise BumpError(f"must be > 0, got {self.length!r}", "length")
        if self.width <= 0.0:
            raise BumpError(f"must be > 0, got {self.width!r}", "width")
        if self.height == 0.0 or abs(self.height) > MAX_BUMP_HEIGHT:
            raise BumpError(f"must be non-zero and within ±{MAX_BUMP_HEIGHT} m, "
                            f"got {self.height!r}", "height")

    @classmethod
    def from_mapping(cls, values: dict) -> "Bump":
        """Build from a mapping of the INTERFACES keys, with their defaults."""
        unknown = [k for k in values if k not in BUMP_KEYS]
        if unknown:
            raise BumpError(f"unknown key (known: {', '.join(BUMP_KEYS)})", unknown[0])
        for key in BUMP_REQUIRED:
            if key not in values:
                raise BumpError("is required", key)
        return cls(**{**BUMP_DEFAULTS, **values})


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
