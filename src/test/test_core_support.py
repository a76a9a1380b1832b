"""tigerbug.support: the shortcuts give the full computation's answers (the margin's sign; the
least edge distance, zero's sign included; the hull); and the free gait's hypot is numpy's."""
import math
import random

from tigerbug.support import edge_distances, float_points_margin, float_points_shortfall, stability_margin, \
    support_polygon


def _cases(n: int, seed: int):
    rng = random.Random(seed)
    grid = [i * 0.01 for i in range(-3, 4)]
    for k in range(n):
        m = rng.randint(0, 6)
        if k % 3 == 0:          # a coarse grid: collinear and repeated points, the point on edges and corners
            yield {(rng.choice(grid), rng.choice(grid)) for _ in range(m)}, (rng.choice(grid), rng.choice(grid))
        else:
            yield ({(rng.uniform(-0.15, 0.15), rng.uniform(-0.15, 0.15)) for _ in range(m)},
                   (rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05)))


def test_the_shortfall_has_the_margins_sign_and_its_value_outside():
    inside = 0
    for points, p in _cases(20_000, 1):
        margin, short = float_points_margin(points, p), float_points_shortfall(points, p)
        assert (margin >= 0.0) == (short >= 0.0) and (margin < 0.0) == (short < 0.0)
        assert short == (margin if margin < 0.0 else 0.0)
        inside += margin >= 0.0
    assert inside > 2_000


def test_the_margin_is_the_least_edge_distance_with_its_zeros_sign():
    for points, p in _cases(20_000, 2):
        polygon = [tuple(c) for c in support_polygon(sorted(points)).tolist()] if points else []
        if len(polygon) < 3:
            continue
        least = min(edge_distances(polygon, p))
        if least >= 0.0:
            got = stability_margin(polygon, p)
            assert got == least and math.copysign(1.0, got) == math.copysign(1.0, least)


def test_the_hull_is_andrews_monotone_chain_corner_for_corner():
    """support._chain keeps the last two corners unpacked; the hull is the textbook chain's."""
    from tigerbug.support import _hull

    def chain(pts, eps):
        out = []
        for p in pts:
            while len(out) >= 2:
                (ox, oy), (ax, ay) = out[-2], out[-1]
                if (ax - ox) * (p[1] - oy) - (ay - oy) * (p[0] - ox) > eps:
                    break
                out.pop()
            out.append(p)
        return out

    for points, _ in _cases(20_000, 3):
        pts = sorted(points)
        expected = pts if len(pts) <= 2 else chain(pts, 1e-9)[:-1] + chain(pts[::-1], 1e-9)[:-1]
        assert _hull(pts, 1e-9) == expected


def test_the_free_gaits_hypot_is_numpys_even_where_it_overflows():
    import numpy as np

    from tigerbug.gait.free import _hypot
    rng = random.Random(4)
    for _ in range(20_000):
        x, y = rng.uniform(-0.1, 0.1) * 10 ** rng.uniform(-6, 0), rng.uniform(-0.1, 0.1) * 10 ** rng.uniform(-6, 0)
        assert _hypot(x, y) == float(np.hypot(x, y))
    for x, y in ((1e308, 1e308), (-1e308, 1e308), (math.inf, 1.0), (0.0, -0.0), (-0.0, 0.0)):
        assert _hypot(x, y) == float(np.hypot(x, y))
    assert math.isnan(_hypot(math.nan, 1.0)) and math.isnan(float(np.hypot(math.nan, 1.0)))
