"""Batched margins to convex hulls against a hull built point by point (Andrew's monotone
chain) and the distance to each of its edges."""

from __future__ import annotations

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from hubowalk.polygon import hull_margin


def _reference(p: np.ndarray, cloud: np.ndarray) -> float:
    pts = sorted(map(tuple, cloud))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    for q in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], q) <= 0:
            lower.pop()
        lower.append(q)
    upper: list = []
    for q in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], q) <= 0:
            upper.pop()
        upper.append(q)
    hull = np.array(lower[:-1] + upper[:-1])
    inside, inner, outer = True, np.inf, np.inf
    for a, b in zip(hull, np.roll(hull, -1, axis=0)):
        e = b - a
        side = (e[0] * (p[1] - a[1]) - e[1] * (p[0] - a[0])) / np.hypot(*e)
        inside &= side >= 0
        inner = min(inner, side)
        s = np.clip(np.dot(p - a, e) / np.dot(e, e), 0.0, 1.0)
        outer = min(outer, float(np.hypot(*(p - (a + s * e)))))
    return inner if inside else -outer


def _soles(x, y, yaw, dx, dy, dyaw):
    """Two 0.234 x 0.14 m soles, as a pair of feet in double support."""
    rect = np.array([[-0.081, -0.07], [0.153, -0.07], [0.153, 0.07], [-0.081, 0.07]])
    out = []
    for px, py, a in ((x, y, yaw), (x + dx, y + dy, yaw + dyaw)):
        c, s = np.cos(a), np.sin(a)
        out.append(rect @ np.array([[c, s], [-s, c]]) + (px, py))
    return np.concatenate(out)


coord = st.floats(-0.5, 0.5)


@given(st.lists(st.tuples(coord, coord, st.floats(-1, 1), st.floats(-0.3, 0.3),
                          st.floats(0.1, 0.3), st.floats(-0.5, 0.5), coord, coord),
                min_size=1, max_size=12))
def test_margins_to_two_soles_match_the_hull_built_point_by_point(cases):
    clouds = np.array([_soles(x, y, a, dx, dy, da) for x, y, a, dx, dy, da, _, _ in cases])
    points = np.array([[x + px, y + py] for x, y, *_, px, py in cases])
    got = hull_margin(points, clouds)
    want = [_reference(p, c) for p, c in zip(points, clouds)]
    np.testing.assert_allclose(got, want, atol=1e-12)


def test_a_shared_cloud_serves_many_points_and_collinear_edges_count_once():
    # two soles side by side, toes and heels in line: the hull is one rectangle
    cloud = _soles(0.0, 0.1, 0.0, 0.0, -0.2, 0.0)[None]          # (1, 8, 2)
    points = np.array([[0.0, 0.0], [0.153, 0.0], [0.2, 0.0], [0.0, 0.3]])
    got = hull_margin(points, cloud, np.zeros(4, dtype=int))
    np.testing.assert_allclose(got, [0.081, 0.0, -0.047, -0.13], atol=1e-12)
