"""The reachable-step search: of what a cycle asks for (a body step, a posture change, a rise),
the largest fraction whose feet every leg reaches exactly within its joint limits and without a
joint faster than the servos (``JointSpeedLimit``). So the angles commanded are always inside
the limits and always exactly what the feet need; when nothing works the previous pose is held.

Each try is an ``Attempt``: the fractions tried, the feet (neutral frame and base_link), the
posture, the IK, and for a walk the gait's pending ``GaitTransition``.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from ..body import BodyPose
from ..gait.base import BodyStep, GaitTransition
from ..kinematics import IKResult
from ..workspace import largest_fraction


@dataclass
class Attempt:
    """One candidate of a cycle (a record, not changed once made; not frozen: a frozen dataclass
    is built field by field, and a cycle makes at least one)."""
    feet: np.ndarray                    # (6, 3) neutral body frame
    modes: np.ndarray                   # (6,) STANCE / SWING
    pose: BodyPose                      # the posture applied (base_link in the neutral frame)
    feet_body: np.ndarray               # (6, 3) base_link: pose.feet_in_body(feet)
    ik: IKResult
    a_step: float = 1.0                 # fraction of the cycle's step (or rise / homing swing)
    a_pose: float = 1.0                 # fraction of the cycle's posture change
    progress: float = 0.0               # rise/sit: the lift 0..1; homing: the swing's progress
    step: BodyStep = BodyStep()         # walk: the body step tried
    transition: GaitTransition | None = None    # walk: the gait's cycle, committed if chosen
    slow: bool = False                  # walk, last resort: body and posture still, slowest swings

    @property
    def fraction(self) -> float:
        """The part of the cycle's change applied (1: all of it)."""
        return min(self.a_step, self.a_pose)


Acceptable = Callable[[IKResult], bool]


def largest_acceptable(candidate: Callable[[float], Attempt], acceptable: Acceptable) -> Attempt | None:
    """The ``candidate(f)`` with the largest f in [0, 1] that is acceptable (bisection), None when
    not even f = 0 is (only if the last output itself was off: the caller holds it)."""
    cache: dict[float, Attempt] = {}

    def ok(f: float) -> bool:
        if f not in cache:
            cache[f] = candidate(f)
        return acceptable(cache[f].ik)

    if ok(1.0):
        return cache[1.0]
    if not ok(0.0):
        return None
    f = largest_fraction(ok)
    ok(f)
    return cache[f]


def search_walk(attempt: Callable[[float, float], Attempt], last_resort: Callable[[], Attempt],
                acceptable: Acceptable, a_max: float) -> Attempt | None:
    """A walking cycle: everything it asks for (``a_max`` of the step, all of the posture change);
    else the walk first (posture held), then the posture; else ``last_resort()``; None if that
    fails too (the caller holds the pose)."""
    cache: dict[tuple[float, float], Attempt] = {}

    def ok(a_step: float, a_pose: float) -> bool:
        key = (a_step, a_pose)
        if key not in cache:
            cache[key] = attempt(a_step, a_pose)
        return acceptable(cache[key].ik)

    if ok(a_max, 1.0):
        return cache[(a_max, 1.0)]
    if ok(0.0, 0.0):
        a_step = a_max * largest_fraction(lambda a: ok(a * a_max, 0.0))
        a_pose = largest_fraction(lambda a: ok(a_step, a))
        ok(a_step, a_pose)
        return cache[(a_step, a_pose)]
    slow = last_resort()
    return slow if acceptable(slow.ik) else None


__all__ = ['Attempt', 'largest_acceptable', 'search_walk']
