"""The two legs, named once."""

from __future__ import annotations

from typing import Literal

Side = Literal["left", "right"]
#: the legs in the order every per-leg loop and log uses
SIDES: tuple[Side, Side] = ("left", "right")


def other(side: Side) -> Side:
    """The opposite leg."""
    return "right" if side == "left" else "left"
