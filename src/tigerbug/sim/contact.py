"""Which support points touch the ground.

Heights are signed distances above the ground plane of the support points (the six feet, then the
belly points) with the body at a candidate pose. A point joins the contact set when it is at or
below the plane within ``touch`` (it touched down or is pushed into the ground); a point in contact
leaves it when the best rigid fit of the contacts leaves it more than ``lift`` above the plane (the
leg lifted it, or the body rocked off it). ``lift`` > ``touch`` is a hysteresis so that a foot
resting on the plane does not chatter in and out of contact.
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import cache
from itertools import combinations

import numpy as np


@dataclass(frozen=True)
class ContactTolerances:
    touch: float = 0.0001       # m: at most this far above the plane counts as touching
    lift: float = 0.0002        # m: a contact more than this above the plane has lifted
    slip: float = 0.0005        # m per step: a contact point sliding further than this is slipping
    fall: float = 0.003         # m: tipping onto a point this much higher than the lowest is a fall

    @classmethod
    def scaled(cls, touch: float) -> ContactTolerances:
        """Tolerances for feet known to within about ``touch`` m (e.g. angles quantised to the
        SSC-32's 1 us: 3.5 mrad per step, up to ~0.8 mm at the foot): lift 2x, slip 2x, fall 5x.
        Touching stays strict (0.1x): a swing foot must not count as down while it still moves
        forward just above the ground (that would drag the body back); a stance foot that noise
        holds a hair above the ground joins as soon as the body settles onto it."""
        return cls(touch=0.1 * touch, lift=2 * touch, slip=2 * touch, fall=5 * touch)


def worst_lifted(heights: np.ndarray, contact: np.ndarray, lift: float) -> int:
    """Index of the contact point highest above the plane if it is beyond ``lift``, else -1."""
    h = np.where(contact, heights, -np.inf)             # (no contact: all -inf, none beyond)
    i = int(h.argmax())
    return i if h[i] > lift else -1


def touching(heights: np.ndarray, contact: np.ndarray, active: np.ndarray, touch: float) -> np.ndarray:
    """Mask of active points not yet in contact that touch (or are pushed into) the ground."""
    return active & ~contact & (heights <= touch)


@cache
def _triples(n: int) -> np.ndarray:
    return np.array(list(combinations(range(n), 3)), dtype=int).reshape(-1, 3)


def support_facet(xy: np.ndarray, h: np.ndarray, com_xy) -> np.ndarray | None:
    """The facet of the lower convex hull of the points (x, y, h) that lies under the centre of
    mass: the plane h = a + b x + c y below every point, highest at ``com_xy`` (the support the
    body settles on; rotations and height changes of the body are linear in x, y to first order,
    so a foot the legs raised shows as a point above this plane). Returns (a, b, c), or None when
    the centre of mass is outside the points' hull (nothing can carry the body)."""
    n = len(h)
    if n < 3:
        return None
    tri = _triples(n)
    a = np.ones((len(tri), 3, 3))
    a[:, :, 1:] = xy[tri]
    det = np.linalg.det(a)
    ok = np.abs(det) > 1e-10
    if not ok.any():
        return None
    tri, a = tri[ok], a[ok]
    coef = np.linalg.solve(a, h[tri][:, :, None])[:, :, 0]                  # (m, 3)
    res = h[None, :] - (coef[:, :1] + xy[None, :, 0] * coef[:, 1:2] + xy[None, :, 1] * coef[:, 2:3])
    below = np.all(res >= -1e-9, axis=1)
    # the centre of mass inside the triangle: barycentric coordinates >= 0
    bary = np.linalg.solve(np.transpose(a, (0, 2, 1)), np.array([1.0, com_xy[0], com_xy[1]])[None, :, None])
    inside = np.all(bary[:, :, 0] >= -1e-9, axis=1)
    good = below & inside
    if not good.any():
        return None
    value = coef[:, 0] + coef[:, 1] * com_xy[0] + coef[:, 2] * com_xy[1]
    value = np.where(good, value, -np.inf)
    return coef[int(np.argmax(value))]


def static_normal_forces(points_xy: np.ndarray, com_xy, weight: float) -> np.ndarray:
    """Normal forces (n,) in N with which contact points at ``points_xy`` (n, 2) carry ``weight``
    (N) with the centre of mass over ``com_xy``: the least-norm non-negative solution of the static
    equilibrium sum f = W, sum f (p - c) = 0 (forces and moments; a statically indeterminate
    stance shares the load as evenly as equilibrium allows). Where no non-negative solution exists
    (the centre of mass outside the support) the points nearest to it carry the weight."""
    p = np.asarray(points_xy, dtype=float).reshape(-1, 2)
    n = len(p)
    f = np.zeros(n)
    if n == 0 or weight <= 0.0:
        return f
    active = np.ones(n, dtype=bool)
    d = p - np.asarray(com_xy, dtype=float)
    for _ in range(n):
        idx = np.flatnonzero(active)
        a = np.vstack([np.ones(len(idx)), d[idx].T])                    # (3, m)
        sol, *_ = np.linalg.lstsq(a, np.array([weight, 0.0, 0.0]), rcond=None)
        if (sol >= -1e-9).all():
            f[:] = 0.0
            f[idx] = np.maximum(sol, 0.0)
            return f
        active[idx[np.argmin(sol)]] = False
        if not active.any():
            break
    near = np.argmin(np.einsum('ij,ij->i', d, d))
    f[:] = 0.0
    f[near] = weight
    return f
