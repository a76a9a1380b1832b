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
    out: list[Point] = pts[:2]             # (the first two are kept unchecked)
    if len(out) < 2:
        return out
    (ox, oy), (ax, ay) = out                # the last two kept, o before a
    for p in pts[2:]:
        px, py = p
        while True:
            if (ax - ox) * (py - oy) - (ay - oy) * (px - ox) > eps:
                break
            out.pop()
            if len(out) < 2:
                break
            (ox, oy), (ax, ay) = out[-2], (ox, oy)
        ox, oy = out[-1]
        ax, ay = px, py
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


def _least_edge_distance(polygon, px: float, py: float) -> float:
    """``min(edge_distances(polygon, (px, py)))`` without the list: the same distances, edge by
    edge in the same order, the same comparison keeping the first of equal values (so the same
    zero's sign)."""
    hypot = math.hypot
    (ax, ay), (bx, by) = polygon[0], polygon[1]
    ex, ey = bx - ax, by - ay
    least = (ex * (py - ay) - ey * (px - ax)) / hypot(ex, ey)
    for cx, cy in [*polygon[2:], polygon[0]]:       # the edges b -> c after the first
        ex, ey = cx - bx, cy - by
        d = (ex * (py - by) - ey * (px - bx)) / hypot(ex, ey)
        if d < least:
            least = d
        bx, by = cx, cy
    return least


def stability_margin(polygon, p) -> float:
    """Static stability margin of the point ``p`` (2,) over the ccw ``polygon`` (m, 2), metres."""
    m = len(polygon)
    if m == 0:
        return -math.inf
    if m == 1:
        return -math.hypot(p[0] - polygon[0][0], p[1] - polygon[0][1])
    if m == 2:
        return -_segment_distance(p, polygon[0], polygon[1])
    d = _least_edge_distance(polygon, p[0], p[1])
    if d >= 0.0:
        return d
    return -min(_segment_distance(p, polygon[i], polygon[(i + 1) % m]) for i in range(m))


def points_margin(points: Iterable[Sequence[float]], p) -> float:
    """``stability_margin`` of ``p`` over the support polygon of ``points``."""
    return stability_margin(convex_hull(points), (float(p[0]), float(p[1])))


def float_points_margin(points: set[Point], p) -> float:
    """``points_margin`` of a set of (x, y) tuples of floats (no conversion needed)."""
    return stability_margin(_hull(sorted(points), 1e-9), (float(p[0]), float(p[1])))


def float_points_shortfall(points: set[Point], p) -> float:
    """``min(float_points_margin(points, p), 0.0)`` but for the sign of a zero: the margin where
    ``p`` is outside the support polygon (or there is none), 0.0 inside it -- the same answer to
    ``>= 0`` and ``< 0`` as the margin, for where only its sign is read. Inside a polygon of three
    or more corners every edge's cross product (the numerator of its signed distance, divided by
    the edge's length > 0) is >= 0: no square root or division is needed there."""
    hull = _hull(sorted(points), 1e-9)
    px, py = float(p[0]), float(p[1])
    if len(hull) >= 3:
        ax, ay = hull[-1]
        for bx, by in hull:
            if not (bx - ax) * (py - ay) - (by - ay) * (px - ax) >= 0.0:     # negative or NaN
                break
            ax, ay = bx, by
        else:
            return 0.0
    return min(stability_margin(hull, (px, py)), 0.0)


__all__ = ['convex_hull', 'edge_distances', 'float_points_shortfall', 'points_margin', 'stability_margin',
           'support_polygon']
