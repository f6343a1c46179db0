"""What happened during a simulation, as the ``/sim/events`` topic carries it."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Event:
    """One event: simulation time ``t`` (s), its ``kind`` (``start``, ``landing_hold_start``,
    ``landing_hold_end``, ``landing_hold_timeout``, ``early_touch_down``, ``fall``,
    ``interrupted``, ``end``), the step it belongs to (-1: none) and a human-readable detail."""

    t: float
    kind: str
    step: int
    detail: str
