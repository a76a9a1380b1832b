"""The thesis' 3.3 problem, measurable: drift of the differential IK over a repeated motion.

The differential method (Eq. 8) integrates dq = J^-1 dp from the current angles. Each step is only
first-order exact, so over a closed foot path that is repeated (a gait) the foot wanders off. The
thesis' remedy is to re-home the legs from absolute joint angles now and then; the closed-form IK
has no drift at all.
"""
from __future__ import annotations

import numpy as np

from .kinematics import differential_ik_step, foot_positions, inverse_kinematics
from .model import STANDING_ANGLES, TIGERBUG, RobotModel


def step_cycle(step: float = 0.005, stroke: int = 6) -> list[np.ndarray]:
    """A closed rectangular foot path in small moves: stroke forward, lift, back, lower (m)."""
    moves = []
    for d in (np.array([step, 0, 0]), np.array([0, 0, step]), np.array([-step, 0, 0]), np.array([0, 0, -step])):
        moves += [d] * stroke
    return moves


def repeat_differential(cycles: int, leg: int = 1, moves=None, home_every: int = 0,
                        model: RobotModel = TIGERBUG) -> np.ndarray:
    """Foot error (m) after each repetition of ``moves`` with the differential IK.

    ``home_every`` > 0 re-homes the leg to its absolute home angles every that many repetitions
    (the thesis' remedy)."""
    moves = step_cycle() if moves is None else moves
    q = STANDING_ANGLES[leg - 1].copy()
    home = foot_positions(STANDING_ANGLES, model)[leg - 1]
    all_q = STANDING_ANGLES.copy()
    errors = np.empty(cycles)
    for n in range(cycles):
        for dp in moves:
            q = differential_ik_step(leg, q, dp, model)
        if home_every and (n + 1) % home_every == 0:
            q = STANDING_ANGLES[leg - 1].copy()
        all_q[leg - 1] = q
        errors[n] = np.linalg.norm(foot_positions(all_q, model)[leg - 1] - home)
    return errors


def repeat_closed_form(cycles: int, leg: int = 1, moves=None, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Foot error (m) after each repetition of ``moves`` with the closed-form IK of the target."""
    moves = step_cycle() if moves is None else moves
    feet = foot_positions(STANDING_ANGLES, model)
    home = feet[leg - 1].copy()
    errors = np.empty(cycles)
    for n in range(cycles):
        for dp in moves:
            feet[leg - 1] += dp
            q = inverse_kinematics(feet, model).angles
        errors[n] = np.linalg.norm(foot_positions(q, model)[leg - 1] - home)
    return errors


__all__ = ['step_cycle', 'repeat_differential', 'repeat_closed_form']
