"""When the swing ankle passes the support ankle: the crossing time t0 of the paper.

With the swing ankle on the cycloid of eq. (1), the crossing ``Ank(t0) = 0`` is::

    tau0 - sin(2 pi tau0) / (2 pi) = q,      q = b / (b + f),   tau0 = (t0 - t1) / (t2 - t1)

It exists when ``b * f > 0`` (then ``0 < q < 1``). With ``E = 2 pi tau0`` and ``M = 2 pi q``
it is Kepler's equation ``E - sin E = M`` at eccentricity 1, which has no closed form: the
paper's eq. (3) is an approximation that is off by up to 0.02 in tau and takes the wrong
branch for ``b > f`` (docs/paper.md). :func:`crossing_phase` solves it to machine precision;
:func:`crossing_phase_eq3` reproduces the printed formula for those who ask for it.
"""

from __future__ import annotations

import math
from typing import Literal

CrossingMethod = Literal["exact", "paper"]


#: strides shorter than this (m) count as zero: a crossing a nanometre from lift-off or
#: landing is no crossing (and would make a zero-length cubic)
MIN_STRIDE = 1e-9


def crossing_exists(b: float, f: float) -> bool:
    """True when the swing ankle passes the support ankle: ``b * f > 0``, both at least
    :data:`MIN_STRIDE` long."""
    return b * f > 0.0 and min(abs(b), abs(f)) >= MIN_STRIDE


def crossing_phase(b: float, f: float) -> float:
    """tau0 in (0, 1) solving ``tau - sin(2 pi tau)/(2 pi) = b/(b+f)`` to ~1e-15.

    Newton's method on ``g(E) = E - sin E - M`` for ``M <= pi`` (the other half by the
    symmetry ``tau0(q) = 1 - tau0(1 - q)``). ``g`` is increasing and convex on ``[0, pi]``
    and the start ``E = (6 M)^(1/3)`` lies left of the root (``E - sin E <= E^3/6``), so after
    the first step the iterates decrease monotonically onto the root.

    Raises:
        ValueError: if ``b * f <= 0`` (no crossing).
    """
    if not crossing_exists(b, f):
        raise ValueError(f"no crossing for b={b!r}, f={f!r} (needs b*f > 0)")
    q = b / (b + f)
    mirrored = q > 0.5
    if mirrored:
        q = 1.0 - q
    m = 2.0 * math.pi * q
    e = min((6.0 * m) ** (1.0 / 3.0), math.pi)
    for _ in range(100):
        g = e - math.sin(e) - m
        dg = 1.0 - math.cos(e)
        if dg <= 0.0:
            break
        step = g / dg
        e_new = min(max(e - step, 0.0), math.pi)
        if abs(e_new - e) <= 1e-16 * max(1.0, e):
            e = e_new
            break
        e = e_new
    tau = e / (2.0 * math.pi)
    return 1.0 - tau if mirrored else tau


def crossing_phase_eq3(b: float, f: float) -> float:
    """tau0 from the paper's eq. (3), as printed::

        t0 = (t2 - t1) / (2 pi) * acos(1 - 2 sqrt(1 - (2 b / (b + f) - 1)^2)) + t1

    Only for reproducing the paper: it is not the crossing of eq. (1) (see module doc).
    """
    if not crossing_exists(b, f):
        raise ValueError(f"no crossing for b={b!r}, f={f!r} (needs b*f > 0)")
    x = 2.0 * b / (b + f) - 1.0
    arg = 1.0 - 2.0 * math.sqrt(max(0.0, 1.0 - x * x))
    return math.acos(min(1.0, max(-1.0, arg))) / (2.0 * math.pi)


def crossing(b: float, f: float, method: CrossingMethod = "exact") -> float:
    """tau0 by the chosen method: ``"exact"`` (default) or ``"paper"`` (eq. 3)."""
    if method == "exact":
        return crossing_phase(b, f)
    if method == "paper":
        return crossing_phase_eq3(b, f)
    raise ValueError(f"unknown crossing method {method!r}")
