"""Homing: the walk has stopped; step the legs that are off their home positions back there, one
tripod at a time (each swing on the Eq. 14 arch, ``tigerbug.gait.swing``)."""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..gait.base import STANCE, SWING
from ..gait.swing import swing_point
from ..model import LEG_COUNT

TRIPODS = ((0, 2, 4), (1, 3, 5))


def off_home(feet: np.ndarray, home: np.ndarray) -> np.ndarray:
    """(6,) bool: the feet more than 1 mm (x-y) or 0.1 mm (z) away from home."""
    off = np.hypot(*(feet[:, :2] - home[:, :2]).T) > 1e-3
    return off | (np.abs(feet[:, 2] - home[:, 2]) > 1e-4)


@dataclass
class HomingPlan:
    """The swings still to make: ``groups`` of legs (a tripod's legs that are off home) in order;
    the group ``index`` in the air is ``progress`` (0..1) of the way from ``start`` to ``home``."""
    groups: list[tuple[int, ...]]
    cycles: float                       # algorithm cycles per swing
    start: np.ndarray                   # (6, 3) where the current group's swings began
    feet: np.ndarray                    # (6, 3) the feet now
    home: np.ndarray                    # (6, 3) the home stance
    index: int = 0
    progress: float = 0.0

    @classmethod
    def plan(cls, feet: np.ndarray, home: np.ndarray, cycles: float) -> HomingPlan:
        needs = off_home(feet, home)
        groups = [g for g in (tuple(k for k in t if needs[k]) for t in TRIPODS) if g]
        return cls(groups, max(1.0, cycles), feet.copy(), feet.copy(), home)

    @property
    def group(self) -> tuple[int, ...]:
        return self.groups[self.index] if self.index < len(self.groups) else ()

    @property
    def done(self) -> bool:
        return self.index >= len(self.groups)

    def at(self, fraction: float, foot_height: float, ground_z: float) -> tuple[float, np.ndarray, np.ndarray]:
        """(progress, feet, modes) ``fraction`` of a cycle further on."""
        feet = self.feet.copy()
        modes = np.zeros(LEG_COUNT, dtype=np.uint8)
        progress = self.progress
        group = self.group
        if group:
            progress = min(1.0, progress + fraction / self.cycles)
            idx = list(group)
            feet[idx] = swing_point(self.start[idx], self.home[idx], np.full(len(idx), progress),
                                    foot_height, ground_z)
            modes[idx] = SWING if progress < 1.0 else STANCE
        return progress, feet, modes

    def advance(self, progress: float, feet: np.ndarray) -> None:
        """Take a cycle that got the swing to ``progress`` with the feet at ``feet``."""
        self.progress = progress
        self.feet = feet
        if self.group and progress >= 1.0:
            self.index += 1
            self.progress = 0.0
            self.start = feet.copy()


__all__ = ['TRIPODS', 'HomingPlan', 'off_home']
