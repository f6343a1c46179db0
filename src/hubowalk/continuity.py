"""Continuity checks: is every signal C1 (position and velocity continuous)?

Two kinds of evidence:

**Analytic** (a plan): every piece of a walk is closed form, so the left and right limits of
position and velocity at every piece boundary are evaluated exactly on the two pieces that
meet there (:func:`check_pieces`). A jump larger than round-off (1e-9) is a violation.

**Sampled** (a file, or a plan sampled at its rate): with samples ``p_k`` every ``dt`` and
differences ``d_k = p_{k+1} - p_k``, for a signal whose acceleration is bounded by ``A``:

- the *velocity jump* across sample k is estimated by ``|d_{k+1} - d_{k-1}| / dt``: about
  ``2 a dt`` on a C1 signal, and the full ``dv`` where the velocity jumps by ``dv`` between
  samples k and k+1 (wherever in between);
- the *position jump* by ``|d_k - (d_{k-1} + d_{k+1})/2| - |d_{k+1} - d_{k-1}|/2``: at most
  ``A dt^2`` on a C1 signal, not raised by a kink, and the full ``J`` where the position
  jumps by ``J`` between k and k+1.

The tolerances follow the sample rate and the signal's own acceleration *where it is
judged*: ``tol_v = 6 A_k dt`` and ``tol_p = 3 A_k dt^2``, with ``A_k`` the largest acceleration
``|d_{j+1} - d_j| / dt^2`` among the :data:`WINDOW` second differences on either side of the
two that a discontinuity between samples k and k+1 would raise (at least :data:`MIN_ACCEL`).
On a C1 signal ``|d_{k+1} - d_{k-1}| <= 2 a dt^2`` with ``a`` the largest acceleration over
the four samples, and the neighbours see that acceleration too (a short phase of large
acceleration lasts more than a sample or two), so the check is sound for short phases where a
global percentile is not; a planted jump or kink raises only the two second differences left
out, and cannot raise its own tolerance. A phase shorter than the sample period cannot be
judged from samples: for a plan, :func:`check_pieces` is exact.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

#: floor of the acceleration scale A (units/s^2), so that a still signal is not judged on noise
MIN_ACCEL = 0.05
#: second differences on each side that set the local acceleration scale
WINDOW = 4
#: analytic tolerance at piece boundaries (units and units/s): round-off only
ANALYTIC_TOL = 1e-9


@dataclass(frozen=True)
class SignalReport:
    """The largest position and velocity jump of one signal, where, and the verdict."""

    signal: str
    pos_jump: float
    pos_time: float
    vel_jump: float
    vel_time: float
    pos_tol: float
    vel_tol: float

    @property
    def ok(self) -> bool:
        return self.pos_jump <= self.pos_tol and self.vel_jump <= self.vel_tol

    @property
    def badness(self) -> float:
        """How far past its tolerances (ratio; <= 1 is fine)."""
        return max(self.pos_jump / self.pos_tol, self.vel_jump / self.vel_tol)


def check_samples(t: np.ndarray, signals: dict[str, np.ndarray],
                  exclude: Sequence[tuple[float, float]] = ()) -> list[SignalReport]:
    """Sampled check of each signal (N,) on the time grid ``t`` (N,), see the module doc.

    ``exclude``: time windows not judged (where a simulation's controllers moved the
    references on purpose: landing holds, touch-downs)."""
    t = np.asarray(t, dtype=float)
    reports = []
    if len(t) < 5:
        return [SignalReport(name, 0.0, 0.0, 0.0, 0.0, np.inf, np.inf) for name in signals]
    dt = float(np.median(np.diff(t)))
    if not dt > 0.0:
        raise ValueError("sample times must increase")
    for name, p in signals.items():
        p = np.asarray(p, dtype=float)
        good = np.isfinite(p)
        if not good.all():
            p = np.where(good, p, np.interp(t, t[good], p[good]) if good.any() else 0.0)
        d = np.diff(p)                                 # (N-1,)
        dd = np.abs(np.diff(d))                        # (N-2,) |a| dt^2
        A = np.maximum(MIN_ACCEL, _neighbour_max(dd) / (dt * dt))   # (N-3,)
        span = np.abs(d[2:] - d[:-2])                  # (N-3,) |d_{k+1} - d_{k-1}|, k = 1..N-3
        vj = span / dt
        pj = np.abs(d[1:-1] - 0.5 * (d[:-2] + d[2:])) - 0.5 * span
        np.maximum(pj, 0.0, out=pj)
        mid = 0.5 * (t[1:-2] + t[2:-1])                # between samples k and k+1
        if exclude:
            keep = np.ones(len(mid), bool)
            for a, b in exclude:
                keep &= ~((mid >= a) & (mid <= b))
            vj = np.where(keep, vj, 0.0)
            pj = np.where(keep, pj, 0.0)
        tol_p = np.maximum(1e-9, 3.0 * A * dt * dt)
        tol_v = np.maximum(1e-6, 6.0 * A * dt)
        # the worst sample is the one furthest past its own tolerance
        kv, kp = int(np.argmax(vj / tol_v)), int(np.argmax(pj / tol_p))
        reports.append(SignalReport(
            name, float(pj[kp]), float(mid[kp]), float(vj[kv]), float(mid[kv]),
            float(tol_p[kp]), float(tol_v[kv])))
    return reports


def _neighbour_max(dd: np.ndarray, w: int = WINDOW) -> np.ndarray:
    """For each k = 1..N-3 (index i = k-1), the largest of ``dd[i-w:i]`` and
    ``dd[i+2:i+2+w]``: the second differences around the pair ``dd[i], dd[i+1]`` that a
    discontinuity between samples k and k+1 raises. ``dd`` (N-2,) -> (N-3,)."""
    from numpy.lib.stride_tricks import sliding_window_view

    n = len(dd) - 1
    padded = np.concatenate([np.zeros(w), dd, np.zeros(w)])     # dd[j] at padded[j + w]
    win = sliding_window_view(padded, w).max(axis=1)             # win[m] = max padded[m:m+w]
    left = win[:n]                                               # padded[i:i+w] = dd[i-w:i]
    right = win[w + 2:w + 2 + n]                                 # dd[i+2:i+2+w]
    return np.maximum(left, right)


def check_pieces(table, channels: tuple[str, ...]) -> list[SignalReport]:
    """Analytic check at every boundary of a :class:`~hubowalk.gait.PieceTable`."""
    pl, vl, pr, vr = table.evaluate_at_boundaries()
    tb = table.t_start[1:]
    reports = []
    for c, name in enumerate(channels):
        if len(tb) == 0:
            reports.append(SignalReport(name, 0.0, 0.0, 0.0, 0.0, ANALYTIC_TOL, ANALYTIC_TOL))
            continue
        jp, jv = np.abs(pl[:, c] - pr[:, c]), np.abs(vl[:, c] - vr[:, c])
        kp, kv = int(np.argmax(jp)), int(np.argmax(jv))
        reports.append(SignalReport(name, float(jp[kp]), float(tb[kp]), float(jv[kv]),
                                    float(tb[kv]), ANALYTIC_TOL, ANALYTIC_TOL))
    return reports


#: largest difference between a file's sample and its plan's closed form that is still the
#: same number (units): the writers keep 17 significant digits, round-off of the evaluation
#: and of the yaw read back from a quaternion stays below 1e-12
FIDELITY_TOL = 1e-9


def check_against(t: np.ndarray, signals: dict[str, np.ndarray], t_ref: np.ndarray,
                  reference: dict[str, np.ndarray], angles: tuple[str, ...] = ()
                  ) -> list[SignalReport]:
    """Exact check of a file written from a plan: every sample (N,) of each signal against
    the plan's closed form evaluated at the same times (``reference``, (N,) on ``t_ref``).
    The plan's pieces are checked C1 by :func:`check_pieces`; a sample that differs from
    them (a planted jump or kink, a damaged number) is a violation at its time, reported as
    a position jump of that size. Signals named in ``angles`` compare modulo 2 pi."""
    t = np.asarray(t, dtype=float)
    t_ref = np.asarray(t_ref, dtype=float)
    reports = []
    same_grid = len(t) == len(t_ref) and (len(t) == 0 or np.allclose(t, t_ref, atol=1e-9))
    for name, p in signals.items():
        ref = reference.get(name)
        if ref is None or not same_grid:
            reports.append(SignalReport(name, np.inf, float(t[0]) if len(t) else 0.0, 0.0,
                                        0.0, FIDELITY_TOL, np.inf))
            continue
        diff = np.asarray(p, dtype=float) - np.asarray(ref, dtype=float)
        if name in angles:
            diff = (diff + np.pi) % (2 * np.pi) - np.pi
        diff = np.where(np.isfinite(diff), np.abs(diff), np.inf)
        k = int(np.argmax(diff)) if len(diff) else 0
        reports.append(SignalReport(name, float(diff[k]) if len(diff) else 0.0,
                                    float(t[k]) if len(t) else 0.0, 0.0, 0.0,
                                    FIDELITY_TOL, np.inf))
    return reports


#: a phase shorter than this many sample periods cannot be judged from samples
MIN_PHASE_SAMPLES = 5


def short_phases(boundaries, dt: float, min_samples: int = MIN_PHASE_SAMPLES
                 ) -> list[tuple[float, float]]:
    """Time windows the sampled check cannot judge: around each phase (between consecutive
    ``boundaries``, seconds) shorter than ``min_samples`` sample periods ``dt``, widened by
    two samples each side (the reach of the second differences). Inside such a phase the
    acceleration may be large for fewer samples than the neighbour window sees, so a C1
    signal can look like a kink there; only the exact check (a plan's pieces) can tell."""
    b = np.unique(np.asarray([x for x in boundaries if x is not None and np.isfinite(x)],
                             dtype=float))
    windows = []
    for a, c in zip(b[:-1], b[1:]):
        if c - a < min_samples * dt:
            windows.append((float(a - 2.0 * dt), float(c + 2.0 * dt)))
    return windows
