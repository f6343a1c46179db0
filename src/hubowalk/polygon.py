"""Signed distances to convex hulls of small point sets, many at once (the support polygon
of two soles, one per row of a log).

For a point ``p`` and the convex hull of points ``c_1..c_K`` (counter-clockwise), the margin is
the distance to the nearest edge when ``p`` is inside (positive) and minus the distance to the
nearest boundary point when outside. A directed pair ``(c_i, c_j)`` is an edge of the hull iff
every point lies on its left or on it: ``cross(c_j - c_i, c_k - c_i) >= 0`` for all ``k``
(collinear points give edges along the same line, which give the same distances).
"""

from __future__ import annotations

import numpy as np

#: points closer than this (m) are one point; a point this close to an edge's line is on it
EPS = 1e-12


def hull_margin(points: np.ndarray, clouds: np.ndarray,
                which: np.ndarray | None = None) -> np.ndarray:
    """Margins (N,) of points (N, 2) to the convex hulls of clouds (S, K, 2): point ``n``
    against cloud ``which[n]`` (default: cloud ``n``, S = N)."""
    _, k, _ = clouds.shape
    i, j = np.nonzero(~np.eye(k, dtype=bool))                  # (E,) ordered pairs i != j
    a, b = clouds[:, i], clouds[:, j]                          # (S, E, 2)
    e = b - a
    length = np.hypot(e[..., 0], e[..., 1])                    # (S, E)
    rel = clouds[:, None, :, :] - a[:, :, None, :]             # (S, E, K, 2)
    cross = e[..., None, 0] * rel[..., 1] - e[..., None, 1] * rel[..., 0]   # (S, E, K)
    edge = (length > EPS) & np.all(cross >= -EPS * np.maximum(length, 1.0)[..., None], axis=2)
    # only the pairs that are edges of some hull matter: each cloud's edges first, as many
    # columns as the most edges any cloud has (E' <= E; the rest masked as before)
    m = max(int(edge.sum(axis=1).max(initial=0)), 1)
    if m < edge.shape[1]:
        first = np.argsort(~edge, axis=1, kind="stable")[:, :m]               # (S, E')
        a = np.take_along_axis(a, first[..., None], axis=1)
        e = np.take_along_axis(e, first[..., None], axis=1)
        length = np.take_along_axis(length, first, axis=1)
        edge = np.take_along_axis(edge, first, axis=1)
    if which is not None:
        a, e, length, edge = a[which], e[which], length[which], edge[which]   # (N, E, ...)
    rp = points[:, None, :] - a                                # (N, E, 2)
    with np.errstate(invalid="ignore", divide="ignore"):
        side = (e[..., 0] * rp[..., 1] - e[..., 1] * rp[..., 0]) / length      # (N, E)
        s = np.clip((rp[..., 0] * e[..., 0] + rp[..., 1] * e[..., 1]) / length ** 2, 0.0, 1.0)
    near = a + s[..., None] * e
    dist = np.hypot(points[:, None, 0] - near[..., 0], points[:, None, 1] - near[..., 1])
    inside = np.all(np.where(edge, side >= 0.0, True), axis=1)
    inner = np.min(np.where(edge, side, np.inf), axis=1)
    outer = np.min(np.where(edge, dist, np.inf), axis=1)
    return np.where(inside, inner, -outer)
