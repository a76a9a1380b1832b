"""The swing trajectory (thesis 4.5.3): a foot returns through the air on a sine arch.

Equation 14, ``curHght = amp * sin(omega * diffChng)``: the foot's height above the ground is a
sine of the horizontal distance ``s`` it has covered along the swing so far, with ``omega`` from the
reciprocal of the total swing distance ``S`` (half a sine period over the swing: ``omega = pi / S``),
so the height is 0 at lift-off (s = 0), ``amp`` half way and 0 again at touch-down (s = S).

Shared by the fixed gaits and the free gait. Two levels of API:

* ``swing_omega(distance)``, ``swing_height(s, distance, amp)``: Eq. 14 itself, for a gait that
  walks its foot along the swing by distance (the thesis' free gait: each cycle the foot moves a
  differential step, the height follows from the distance covered).
* ``swing_point(start, target, progress, foot_height)``: the 3-D foot position at swing progress
  ``progress`` in [0, 1] from ``start`` to ``target`` (vectorised over legs), and the
  ``SwingTrajectory`` dataclass around it; ``swing_rows`` is the same in plain floats, leg by
  leg, for a gait that keeps its legs' state that way (the periodic gaits). The horizontal
  motion is eased (zero horizontal speed at lift-off and touch-down), the height is Eq. 14 of the
  horizontal distance covered. A swing may start in the air (a gait switched mid-swing): the
  start height then decays linearly to the target's while the arch adds only what is missing up
  to ``foot_height``.

All positions in metres, in the neutral body frame of ``tigerbug.gait.base``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


def swing_omega(distance: float) -> float:
    """omega of Eq. 14 for a swing of total horizontal ``distance`` (m): half a sine period."""
    if not distance > 0.0:
        raise ValueError(f'swing distance must be positive, got {distance}')
    return math.pi / distance


def swing_height(s, distance: float, amp: float | np.ndarray):
    """Eq. 14: the foot height (m) above the ground after ``s`` m of a ``distance`` m swing.

    ``s`` may be an array; outside [0, distance] the height is 0 (the foot is on the ground)."""
    omega = swing_omega(distance)
    s = np.asarray(s, dtype=float)
    h = amp * np.sin(omega * s.clip(0.0, distance))         # (the method: np.clip's ufunc, cheaper)
    return h if h.ndim else float(h)


def ease(progress):
    """Horizontal progress along the swing for time progress ``progress`` in [0, 1]: a cosine
    ramp, 0 -> 1 with zero slope at both ends (no horizontal jerk at lift-off or touch-down)."""
    u = np.minimum(np.maximum(np.asarray(progress, dtype=float), 0.0), 1.0)     # = np.clip, cheaper
    return 0.5 - 0.5 * np.cos(math.pi * u)


def swing_point(start, target, progress, foot_height, ground_z=None):
    """Foot position(s) at ``progress`` (0..1) of the swing from ``start`` to ``target``.

    ``start``, ``target``: (3,) or (n, 3); ``progress``, ``foot_height``: scalar or (n,).
    ``ground_z``: height of the ground the foot lands on (default: the target's z). The horizontal
    fraction covered is ``e = ease(progress)``; with S = |target - start| horizontally and
    s = e * S, the height above the ground line from start to target is Eq. 14,
    ``amp * sin(omega s)`` with ``omega = pi / S`` (for S -> 0 the limit ``amp * sin(pi e)``).
    A start above the ground (h0 > 0) decays as h0 * (1 - e) and the arch amplitude becomes
    max(foot_height - h0, 0), so the foot never rises above the higher of the two.
    """
    start = np.asarray(start, dtype=float)
    target = np.asarray(target, dtype=float)
    if start.ndim <= 2 and start.shape == target.shape and start.size <= _FEW:
        return _swing_rows(start, target, progress, foot_height, ground_z)
    e = ease(progress)
    e_col = e[..., None] if np.ndim(e) else e
    out = start + (target - start) * e_col
    z_ground = target[..., 2] if ground_z is None else np.asarray(ground_z, dtype=float)
    h0 = np.maximum(start[..., 2] - z_ground, 0.0)
    z_line = start[..., 2] - h0                      # the start's ground height (= start z on the ground)
    amp = np.maximum(np.asarray(foot_height, dtype=float) - h0, 0.0)
    # sin(omega * s) with omega = pi / S and s = e * S is sin(pi * e) for every S > 0 (Eq. 14).
    out[..., 2] = z_line + (z_ground - z_line) * e + h0 * (1.0 - e) + amp * np.sin(math.pi * e)
    return out


#: Up to this many coordinates (a hexapod's legs), ``swing_point`` computes in plain floats: the
#: same operations in the same order (so the same values to the bit), without the overhead of some
#: twenty numpy calls on a few numbers.
_FEW = 24


def _swing_rows(start: np.ndarray, target: np.ndarray, progress, foot_height, ground_z) -> np.ndarray:
    """``swing_point`` for a (3,) or (n, 3) ``start`` and ``target`` of the same shape, row by row."""
    rows = start.reshape(-1, 3).tolist()
    n = len(rows)
    ends = target.reshape(-1, 3).tolist()

    def per_row(v) -> list[float]:
        if isinstance(v, (int, float)):
            return [float(v)] * n
        a = np.asarray(v, dtype=float)
        return (a if a.shape == (n,) else np.broadcast_to(a, (n,))).tolist()

    grounds = [t[2] for t in ends] if ground_z is None else per_row(ground_z)
    out = swing_rows(rows, ends, per_row(progress), per_row(foot_height), grounds)
    return np.array(out).reshape(start.shape)


def swing_rows(starts, targets, progress, foot_heights, grounds) -> list[tuple[float, float, float]]:
    """``swing_point`` in plain floats, one leg per row: ``starts``, ``targets`` sequences of
    (x, y, z), ``progress``, ``foot_heights`` and ``grounds`` (the ground z) one float per leg;
    the same operations in the same order as the vectorised ``swing_point`` (the same values to
    the bit). For a gait that keeps its legs' state in plain floats."""
    out = []
    pi = math.pi
    for (sx, sy, sz), (tx, ty, _), u, fh, zg in zip(starts, targets, progress, foot_heights, grounds):
        # the clamps written out (min(max(u, 0), 1), max(x, 0)), without a builtin call each
        u = 0.0 if 0.0 > u else u
        e = 0.5 - 0.5 * math.cos(pi * (1.0 if 1.0 < u else u))     # ease
        h0 = sz - zg
        h0 = 0.0 if 0.0 > h0 else h0
        z_line = sz - h0
        amp = fh - h0
        amp = 0.0 if 0.0 > amp else amp
        out.append((sx + (tx - sx) * e, sy + (ty - sy) * e,
                    z_line + (zg - z_line) * e + h0 * (1.0 - e) + amp * math.sin(pi * e)))
    return out


@dataclass(frozen=True)
class SwingTrajectory:
    """One leg's swing from ``start`` to ``target`` (3,) with apex ``foot_height`` (Eq. 14)."""
    start: np.ndarray
    target: np.ndarray
    foot_height: float

    @property
    def distance(self) -> float:
        """Total horizontal swing distance S (m)."""
        return float(math.hypot(*(np.asarray(self.target)[:2] - np.asarray(self.start)[:2])))

    def at(self, progress: float) -> np.ndarray:
        """Foot position at time progress ``progress`` in [0, 1]."""
        return swing_point(self.start, self.target, progress, self.foot_height)

    def at_distance(self, s: float) -> np.ndarray:
        """Foot position after ``s`` m of horizontal travel (the free gait's view of Eq. 14)."""
        d = self.distance
        if d <= 0.0:
            return np.array(self.target, dtype=float)
        frac = min(max(s / d, 0.0), 1.0)
        # invert the cosine ease: e = frac  <=>  progress = acos(1 - 2 frac) / pi
        return self.at(math.acos(1.0 - 2.0 * frac) / math.pi)
