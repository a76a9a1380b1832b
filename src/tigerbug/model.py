"""The TigerBug robot model as data: every number the thesis gives, in SI units, in one place.

Sources (thesis "Omnidirectional Control of the Hexapod Robot TigerBug", RIT 2014):
  Table C1  link lengths D, L1, L2, L3 (mm in the thesis, metres here)
  Table 1   servo angle limits
  Table 2   DH table; Figure 10 leg placement (leg k's hip at (k-1)*60 deg on radius D)
  Table B1  SSC-32 pin of each servo
  Table B2  centre / max / min pulse width of each servo
  Eq. B1    PWM = 286.48 * theta + centre
The DH zero offsets are not in the thesis: the project fixes them so that every servo at its centre
is the standing pose (theta3 = ankle + pi/2); docs/model.md says why.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

LEG_COUNT = 6
JOINTS = ('hip', 'knee', 'ankle')
LEGS = tuple(range(1, LEG_COUNT + 1))


def joint_name(leg: int, joint: str) -> str:
    """ROS joint name of a servo, e.g. ``leg3_knee`` (docs/interface.md)."""
    return f'leg{leg}_{joint}'


#: The 18 joint names in canonical order: leg1_hip, leg1_knee, leg1_ankle, leg2_hip, ...
JOINT_NAMES = tuple(joint_name(k, j) for k in LEGS for j in JOINTS)


def anterior(leg: int) -> int:
    """Anterior neighbour of a leg (4.2.3): k+1, 6 -> 1."""
    return leg % LEG_COUNT + 1


def posterior(leg: int) -> int:
    """Posterior neighbour of a leg (4.2.3): k-1, 1 -> 6."""
    return (leg - 2) % LEG_COUNT + 1


@dataclass(frozen=True)
class JointLimit:
    lower: float
    upper: float

    def clamp(self, value: float) -> float:
        return min(max(value, self.lower), self.upper)


@dataclass(frozen=True)
class ServoCalibration:
    """One servo on the SSC-32: pin (Table B1), pulse widths in microseconds (Table B2)."""
    channel: int
    centre_us: int
    min_us: int
    max_us: int
    direction: int = 1          # +1 / -1, for a servo mounted the other way
    offset_us: float = 0.0      # trim added to the centre for re-calibration


@dataclass(frozen=True)
class RobotModel:
    # Table C1, metres.
    body_radius: float = 0.096          # D: body centre to hip axis
    coxa: float = 0.042                 # L1: hip to knee ("femur" in 2.2.1)
    femur: float = 0.101                # L2: knee to ankle ("shin")
    tibia: float = 0.106                # L3: ankle to foot tip ("foot")
    # Table 1, radians: (hip, knee, ankle).
    joint_limits: tuple[JointLimit, JointLimit, JointLimit] = (
        JointLimit(-1.05, 1.05), JointLimit(-0.785, 0.785), JointLimit(-0.785, 0.785))
    # DH variable = servo angle + zero offset (docs/model.md): theta1, theta2, theta3.
    zero_offsets: tuple[float, float, float] = (0.0, 0.0, math.pi / 2)
    # Eq. B1 slope, microseconds per radian.
    pwm_per_rad: float = 286.48
    # Tables B1 and B2, per leg: (hip, knee, ankle).
    servos: dict[int, tuple[ServoCalibration, ServoCalibration, ServoCalibration]] = field(
        default_factory=lambda: {
            1: (ServoCalibration(0, 1500, 1050, 1950), ServoCalibration(1, 1470, 1050, 1950),
                ServoCalibration(10, 1500, 1050, 1950)),
            2: (ServoCalibration(17, 1470, 1050, 1950), ServoCalibration(18, 1500, 1050, 1950),
                ServoCalibration(19, 1500, 1050, 1950)),
            3: (ServoCalibration(20, 1500, 1050, 1950), ServoCalibration(21, 1475, 1050, 1950),
                ServoCalibration(22, 1500, 1050, 1950)),
            4: (ServoCalibration(23, 1500, 1050, 1950), ServoCalibration(24, 1475, 1050, 1950),
                ServoCalibration(25, 1500, 1050, 1950)),
            5: (ServoCalibration(6, 1570, 1050, 1950), ServoCalibration(7, 1500, 1050, 1950),
                ServoCalibration(8, 1500, 1050, 1950)),
            6: (ServoCalibration(3, 1500, 1050, 1950), ServoCalibration(4, 1475, 1050, 1950),
                ServoCalibration(5, 1500, 1050, 1950)),
        })

    # ---- derived arrays, computed once (the control loop reads them every cycle) ----
    def __post_init__(self):
        phi = np.array([(k - 1) * math.pi / 3 for k in LEGS])      # Table 2 row 0: i*pi/3
        object.__setattr__(self, 'leg_angles', phi)
        object.__setattr__(self, 'hip_positions', np.stack(
            [self.body_radius * np.cos(phi), self.body_radius * np.sin(phi), np.zeros(6)], axis=1))
        object.__setattr__(self, 'lower_limits', np.array([lim.lower for lim in self.joint_limits]))
        object.__setattr__(self, 'upper_limits', np.array([lim.upper for lim in self.joint_limits]))
        object.__setattr__(self, 'offsets', np.array(self.zero_offsets, dtype=float))

    leg_angles: np.ndarray = field(init=False, repr=False, compare=False)
    hip_positions: np.ndarray = field(init=False, repr=False, compare=False)
    lower_limits: np.ndarray = field(init=False, repr=False, compare=False)
    upper_limits: np.ndarray = field(init=False, repr=False, compare=False)
    offsets: np.ndarray = field(init=False, repr=False, compare=False)

    def dh_table(self, leg: int, q) -> list[tuple[float, float, float, float]]:
        """Table 2 rows (theta, d, a, alpha) for leg ``leg`` at servo angles ``q``."""
        t1, t2, t3 = (q[i] + self.zero_offsets[i] for i in range(3))
        return [((leg - 1) * math.pi / 3, 0.0, self.body_radius, 0.0),
                (t1, 0.0, self.coxa, math.pi / 2),
                (t2, 0.0, self.femur, math.pi),
                (t3, 0.0, self.tibia, 0.0)]

    def clamp_joints(self, q: np.ndarray) -> np.ndarray:
        """Clamp servo angles (..., 3) to the Table 1 limits."""
        return np.minimum(np.maximum(q, self.lower_limits), self.upper_limits)     # = np.clip, cheaper

    def within_limits(self, q: np.ndarray, tol: float = 1e-9) -> np.ndarray:
        q = np.asarray(q)
        return np.all((q >= self.lower_limits - tol) & (q <= self.upper_limits + tol), axis=-1)


#: The robot as built in the thesis.
TIGERBUG = RobotModel()

#: Servo angles of the standing pose: every servo at its centre (docs/model.md).
STANDING_ANGLES = np.zeros((LEG_COUNT, 3))
