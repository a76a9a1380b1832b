"""Support polygon and static stability margin (thesis 4.2.2), in a plane's 2-D coordinates.

The support polygon is the convex hull of the contact points; the static stability margin is the
distance from the centre of mass projection to the nearest polygon edge: positive inside, negative
outside (minus the distance to the polygon), 0 on an edge. With one or two contact points the
polygon is a point or a segment and the margin is minus the distance to it (never positive).

The one implementation for the gaits (``tigerbug.gait.base.stability_margin`` of the stance
feet), the controller's GaitState and the simulated bodies (``tigerbug.sim``). Plain floats: the
polygon has at most six corners, where numpy's per-call cost would dominate.
"""
from __future__ import annotations

import math
from collections.abc import Iterable, Sequence

import numpy as np

Point = tuple[float, float]


def convex_hull(points: Iterable[Sequence[float]], eps: float = 1e-9) -> list[Point]:
    """Convex hull (Andrew's monotone chain) of 2-D points, counter-clockwise, collinear and
    repeated points dropped."""
    return _hull(sorted({(float(p[0]), float(p[1])) for p in points}), eps)


def _hull(pts: list[Point], eps: float) -> list[Point]:
    """``convex_hull`` of sorted distinct points."""
    if len(pts) <= 2:
        return pts
    return _chain(pts, eps)[:-1] + _chain(pts[::-1], eps)[:-1]


def _chain(pts: list[Point], eps: float) -> list[Point]:
    """One half of the monotone chain: the points kept while the turn o -> a -> p is to the left
    (the cross product (a - o) x (p - o) above ``eps``)."""
    out: list[Point] = []
    for p in pts:
        px, py = p
        while len(out) >= 2:
            (ox, oy), (ax, ay) = out[-2], out[-1]
            if (ax - ox) * (py - oy) - (ay - oy) * (px - ox) > eps:
                break
            out.pop()
        out.append(p)
    return out


def support_polygon(points: np.ndarray, eps: float = 1e-9) -> np.ndarray:
    """The convex hull of points (n, >=2) as an array (m, 2), counter-clockwise."""
    hull = convex_hull(np.asarray(points, dtype=float)[:, :2].tolist(), eps)
    return np.array(hull, dtype=float).reshape(-1, 2)


def _segment_distance(p, a, b) -> float:
    ax, ay = b[0] - a[0], b[1] - a[1]
    ll = ax * ax + ay * ay
    s = 0.0 if ll == 0.0 else max(0.0, min(1.0, ((p[0] - a[0]) * ax + (p[1] - a[1]) * ay) / ll))
    return math.hypot(p[0] - a[0] - s * ax, p[1] - a[1] - s * ay)


def edge_distances(polygon, p) -> list[float]:
    """Signed distance of ``p`` to each edge line (i -> i+1) of a ccw polygon, positive inside."""
    px, py = p[0], p[1]
    return [((bx - ax) * (py - ay) - (by - ay) * (px - ax)) / math.hypot(bx - ax, by - ay)
            for (ax, ay), (bx, by) in zip(polygon, [*polygon[1:], polygon[0]])]


def stability_margin(polygon, p) -> float:
    """Static stability margin of the point ``p`` (2,) over the ccw ``polygon`` (m, 2), metres."""
    m = len(polygon)
    if m == 0:
        return -math.inf
    if m == 1:
        return -math.hypot(p[0] - polygon[0][0], p[1] - polygon[0][1])
    if m == 2:
        return -_segment_distance(p, polygon[0], polygon[1])
    d = min(edge_distances(polygon, p))
    if d >= 0.0:
        return d
    return -min(_segment_distance(p, polygon[i], polygon[(i + 1) % m]) for i in range(m))


def points_margin(points: Iterable[Sequence[float]], p) -> float:
    """``stability_margin`` of ``p`` over the support polygon of ``points``."""
    return stability_margin(convex_hull(points), (float(p[0]), float(p[1])))


def float_points_margin(points: set[Point], p) -> float:
    """``points_margin`` of a set of (x, y) tuples of floats (no conversion needed)."""
    return stability_margin(_hull(sorted(points), 1e-9), (float(p[0]), float(p[1])))


__all__ = ['convex_hull', 'edge_distances', 'points_margin', 'stability_margin', 'support_polygon']
