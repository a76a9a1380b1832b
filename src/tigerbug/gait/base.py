"""What every gait shares: leg modes, the per-cycle body motion command, the gait's output.

Frames: foot positions are in the *neutral body frame* (base_link of the body at its neutral
posture, i.e. before the posture of ``tigerbug.body.BodyPose`` is applied), in metres. A stance foot
is on the ground; each cycle the body moves by ``BodyStep`` so stance feet move the opposite way
in this frame. The gait controller applies the posture on top, then the inverse kinematics.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

from ..model import LEG_COUNT

STANCE = 0          # GaitState.STANCE
SWING = 1           # GaitState.SWING


@dataclass(frozen=True)
class BodyStep:
    """The body's motion over one algorithm cycle, base_link: dx, dy (m) and dyaw (rad).

    The gait controller makes it from cmd_vel / rate_hz, capped at ``step_length`` (the thesis'
    "differential leg motion")."""
    dx: float = 0.0
    dy: float = 0.0
    dyaw: float = 0.0

    def is_zero(self) -> bool:
        return self.dx == 0.0 and self.dy == 0.0 and self.dyaw == 0.0

    def is_finite(self) -> bool:
        return all(math.isfinite(v) for v in (self.dx, self.dy, self.dyaw))

    def ground_motion(self, feet: np.ndarray) -> np.ndarray:
        """Where points fixed on the ground are seen after the body made this step (6, 3):
        p' = Rz(-dyaw) (p - d)."""
        c, s = math.cos(self.dyaw), math.sin(self.dyaw)
        px = feet[:, 0] - self.dx
        py = feet[:, 1] - self.dy
        out = feet.copy()
        out[:, 0] = c * px + s * py
        out[:, 1] = -s * px + c * py
        return out


@dataclass
class GaitParams:
    """Gait parameters (node parameters of the same names); may change between cycles."""
    step_length: float = 0.006          # m per algorithm cycle: cap of the stance motion ("differential leg motion")
    stride_length: float = 0.05         # m: fixed gaits' stance stroke through the workspace centre
    swing_distance: float = 0.06        # m: free gait's swing length (sets omega of Eq. 14)
    foot_height: float = 0.03           # m: swing apex above the ground (amp of Eq. 14)
    max_restrictedness: float = 0.9     # free gait: R at which a stance leg wants to swing (4.4.3)
    smoothing: float = 0.1              # Eq. 12: the value inside ln(); 0.1 in the thesis


@dataclass
class GaitOutput:
    """One cycle of a gait."""
    feet: np.ndarray                        # (6, 3) foot targets, neutral body frame, m
    modes: np.ndarray                       # (6,) uint8, STANCE / SWING
    restrictedness: np.ndarray = field(default_factory=lambda: np.zeros(LEG_COUNT))
    phase: np.ndarray = field(default_factory=lambda: np.full(LEG_COUNT, np.nan))


class Gait(Protocol):
    """A gait generator. Gaits are switched at run time by building the new one from the old
    one's ``feet`` and ``modes`` (no reset of the legs)."""
    name: str

    @property
    def feet(self) -> np.ndarray: ...

    @property
    def modes(self) -> np.ndarray: ...

    def step(self, body_step: BodyStep) -> GaitOutput: ...
