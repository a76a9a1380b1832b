"""Forward and inverse kinematics of TigerBug's six 3-DOF legs, in base_link, SI units.

Angles ``q`` are servo joint angles (hip, knee, ankle), 0 = servo centre; the DH variables of
Table 2 are ``q + model.offsets``. Arrays of all six legs have shape (6, 3); leg k is row k-1.

Three ways to get joint angles for foot positions:
  * ``inverse_kinematics``: exact closed form for this leg: one stance leg by leg in plain floats
    (a control cycle's call), batches of stances vectorised, the same values either way;
  * ``differential_ik_step``: the thesis' method (3.2.4), Eq. 8 dq = J^-1 dp from the current
    angles, which accumulates error over repeated motions (3.3) unless the legs are re-homed;
  * ``walk_ik``: the IK of one walk cycle, either of the two (``IK_METHODS``), the differential
    one re-homed from the closed form every ``rehome_every`` cycles -- the one routine the walk
    runner and the gait controller use.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from .model import LEG_COUNT, TIGERBUG, RobotModel


class KinematicsError(ValueError):
    """A target the legs cannot reach, or a singular Jacobian."""


def dh_matrix(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """Eq. 2: A = Rot(z, theta) Trans(0, 0, d) Trans(a, 0, 0) Rot(x, alpha)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct],
                     [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d],
                     [0.0, 0.0, 0.0, 1.0]])


def leg_transform(leg: int, q, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Eq. A1: body centre to foot frame of ``leg`` as the product of the Table 2 A-matrices."""
    t = np.eye(4)
    for row in model.dh_table(leg, q):
        t = t @ dh_matrix(*row)
    return t


def foot_positions(q: np.ndarray, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Eq. A2 for all legs at once: foot tip of each leg in base_link, shape (6, 3)."""
    q = np.asarray(q, dtype=float)
    t1 = q[..., 0] + model.offsets[0]
    t2 = q[..., 1] + model.offsets[1]
    t23 = t2 - (q[..., 2] + model.offsets[2])           # c23 = cos(theta2 - theta3)
    reach = model.coxa + model.femur * np.cos(t2) + model.tibia * np.cos(t23)
    heading = model.leg_angles + t1
    out = np.empty(q.shape)
    out[..., 0] = model.hip_positions[:, 0] + reach * np.cos(heading)
    out[..., 1] = model.hip_positions[:, 1] + reach * np.sin(heading)
    out[..., 2] = model.femur * np.sin(t2) + model.tibia * np.sin(t23)
    return out


def jacobian(leg: int, q, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Eq. 6: J = d(foot position)/d(servo angles) of one leg, 3x3 (partials of Eq. A2)."""
    t1 = q[0] + model.offsets[0]
    t2 = q[1] + model.offsets[1]
    t23 = t2 - (q[2] + model.offsets[2])
    h = model.leg_angles[leg - 1] + t1
    ch, sh = math.cos(h), math.sin(h)
    reach = model.coxa + model.femur * math.cos(t2) + model.tibia * math.cos(t23)
    dr2 = -model.femur * math.sin(t2) - model.tibia * math.sin(t23)     # d reach / d theta2
    dr3 = model.tibia * math.sin(t23)                                    # d reach / d theta3
    dz2 = model.femur * math.cos(t2) + model.tibia * math.cos(t23)
    dz3 = -model.tibia * math.cos(t23)
    return np.array([[-reach * sh, dr2 * ch, dr3 * ch],
                     [reach * ch, dr2 * sh, dr3 * sh],
                     [0.0, dz2, dz3]])


def jacobians(q: np.ndarray, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Eq. 6 for all legs: shape (6, 3, 3)."""
    return np.stack([jacobian(k + 1, q[k], model) for k in range(LEG_COUNT)])


class IKResult:
    """The joint angles for a stance and how well they reach it.

    ``angles`` (6, 3) servo angles, always inside the Table 1 limits; ``reachable`` (6,) bool: the
    exact target was reached within the limits; ``error`` (6,) m: distance from the target to the
    foot at ``angles``. ``error`` may be given as ``error_of``, a function computing it on first
    use (a control cycle whose IK clamped nothing knows every leg reachable without it)."""
    __slots__ = ('angles', 'reachable', '_error', '_error_of')

    def __init__(self, angles: np.ndarray, reachable: np.ndarray, error: np.ndarray | None = None,
                 error_of: Callable[[], np.ndarray] | None = None):
        if (error is None) == (error_of is None):
            raise ValueError('IKResult needs error or error_of (one of them)')
        self.angles = angles
        self.reachable = reachable
        self._error = error
        self._error_of = error_of

    @property
    def error(self) -> np.ndarray:
        if self._error is None:
            assert self._error_of is not None
            self._error, self._error_of = self._error_of(), None
        return self._error

    def __repr__(self) -> str:
        return f'IKResult(angles={self.angles!r}, reachable={self.reachable!r}, error={self.error!r})'


def inverse_kinematics(feet: np.ndarray, model: RobotModel = TIGERBUG,
                       strict: bool = False, tol: float = 1e-6) -> IKResult:
    """Closed-form IK for all six legs: ``feet`` (6, 3), or (..., 6, 3) for several stances at once
    (the result's arrays then have the same leading shape).

    For a foot at horizontal distance rho from the hip axis and height z below the hip plane,
    with r = rho - L1: cos(theta3) = (r^2 + z^2 - L2^2 - L3^2) / (2 L2 L3); theta3 lies in
    [0.785, 2.356] inside the limits, so it is the arccos (one solution). Then
    theta2 = atan2(z, r) + atan2(L3 sin theta3, L2 + L3 cos theta3), theta1 = heading - leg angle.
    An unreachable target gives the nearest pose inside the limits (``reachable`` False), or a
    KinematicsError when ``strict``. Non-finite targets always raise.
    """
    feet = np.asarray(feet, dtype=float)
    if feet.shape == (LEG_COUNT, 3):
        result = _ik_one_stance(feet, model, tol)
    else:
        result = _ik_batch(feet, model, tol)
    if strict and not np.all(result.reachable):
        legs = np.flatnonzero(~result.reachable) % LEG_COUNT
        bad = [f'leg {k + 1} ({e * 1000:.1f} mm off)' for k, e in zip(legs, result.error[~result.reachable])]
        raise KinematicsError('unreachable foot target: ' + ', '.join(bad))
    return result


def _ik_batch(feet: np.ndarray, model: RobotModel, tol: float) -> IKResult:
    """``inverse_kinematics`` of (..., 6, 3) feet, vectorised."""
    raw, _ = _batch_closed_form(feet, model)
    return _batch_clamped(raw, feet, model, tol)


def _batch_closed_form(feet: np.ndarray, model: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """The closed form of ``_ik_batch`` before the joint clamps: (the servo angles (..., 6, 3),
    cos(theta3) (..., 6) before its clamp to [-1, 1]: outside it, the foot is out of reach)."""
    if not np.isfinite(feet).all():
        raise KinematicsError('foot target is not finite (NaN or inf)')
    rel = feet - model.hip_positions
    heading = np.arctan2(rel[..., 1], rel[..., 0])
    t1 = (heading - model.leg_angles + math.pi) % (2 * math.pi) - math.pi
    rho = np.hypot(rel[..., 0], rel[..., 1])
    r = rho - model.coxa
    z = rel[..., 2]
    l2, l3 = model.femur, model.tibia
    c3 = (r * r + z * z - l2 * l2 - l3 * l3) / (2 * l2 * l3)
    t3 = np.arccos(np.minimum(np.maximum(c3, -1.0), 1.0))
    t2 = np.arctan2(z, r) + np.arctan2(l3 * np.sin(t3), l2 + l3 * np.cos(t3))
    raw = np.empty(feet.shape)
    raw[..., 0], raw[..., 1], raw[..., 2] = t1, t2, t3
    raw -= model.offsets
    return raw, c3


def _batch_clamped(raw: np.ndarray, feet: np.ndarray, model: RobotModel, tol: float) -> IKResult:
    """The rest of ``_ik_batch``: the joint clamps, and the error of the feet at the clamped angles."""
    angles = model.clamp_joints(raw)
    d = foot_positions(angles, model) - feet
    error = np.sqrt(np.einsum('...j,...j->...', d, d))
    return IKResult(angles, error <= tol, error)


def all_reachable(feet: np.ndarray, model: RobotModel = TIGERBUG, tol: float = 1e-6) -> bool:
    """``inverse_kinematics(feet, model, tol=tol).reachable.all()`` for (..., 6, 3) feet (e.g.
    every stance variant of a posture at once), the same answer: where no clamp acts (no foot out
    of reach, no joint at a limit) the angles are the exact solution and every leg is reachable
    (as ``unclamped`` says of one stance), so the clamped angles' feet and their errors are
    computed only where a clamp acted. Non-finite targets raise KinematicsError."""
    feet = np.asarray(feet, dtype=float)
    raw, c3 = _batch_closed_form(feet, model)
    if bool((np.abs(c3) <= 1.0).all()) and bool(((raw >= model.lower_limits) & (raw <= model.upper_limits)).all()):
        return True
    return bool(_batch_clamped(raw, feet, model, tol).reachable.all())


#: Per model: the numbers ``_ik_one_stance`` reads, as plain floats (model, constants).
_STANCE_CONSTANTS: dict[int, tuple[RobotModel, tuple]] = {}


def _stance_constants(model: RobotModel) -> tuple:
    cached = _STANCE_CONSTANTS.get(id(model))
    if cached is None or cached[0] is not model:
        cached = _STANCE_CONSTANTS[id(model)] = (model, (
            model.hip_positions.tolist(), model.leg_angles.tolist(), model.offsets.tolist(),
            model.lower_limits.tolist(), model.upper_limits.tolist()))
    return cached[1]


def _ik_one_stance(feet: np.ndarray, model: RobotModel, tol: float) -> IKResult:
    """``inverse_kinematics`` of one stance (6, 3), leg by leg in plain floats: the same
    operations in the same order as ``_ik_batch`` (so the same values to the bit), the horizontal
    distances np.hypot's (``abs(complex(x, y))`` is the same C hypot); a cycle's IK without some
    sixty numpy calls' overhead on 18 numbers. Where no clamp acted (no leg out of reach, no joint at a limit) the
    angles are the exact solution, every leg is reachable (the feet at them are within rounding,
    ~1e-16 m, of the targets) and the error is computed only if asked for."""
    rows = feet.tolist()
    # one sum is finite when every value is (else check them one by one: a huge finite sum overflows)
    if not math.isfinite(sum(map(sum, rows))) and not np.isfinite(feet).all():
        raise KinematicsError('foot target is not finite (NaN or inf)')
    hips, leg_angles = _stance_constants(model)[:2]
    leg = _leg_solver(model)
    angles: list[float] = []            # flat, leg by leg (one array of them at the end)
    clamped = False
    try:
        for f, h, phi in zip(rows, hips, leg_angles):
            q1, q2, q3, c = leg(f[0] - h[0], f[1] - h[1], f[2] - h[2], phi)
            clamped = clamped or c
            angles += q1, q2, q3
    except OverflowError:                # a distance beyond the largest float (np.hypot: inf)
        return _ik_batch(feet, model, tol)
    angles_array = np.array(angles).reshape(LEG_COUNT, 3)

    def error() -> np.ndarray:
        return _one_stance_error(angles, rows, model)

    if clamped:
        e = error()
        return IKResult(angles_array, e <= tol, e)
    return IKResult(angles_array, _ALL_REACHABLE.copy(), error_of=error)


_ALL_REACHABLE = np.ones(LEG_COUNT, dtype=bool)


def unclamped(rows: list, legs: list[int], model: RobotModel = TIGERBUG) -> bool:
    """Whether the closed-form IK clamps nothing for the target feet (``rows``: six (x, y, z),
    base_link) of ``legs``: ``_ik_one_stance``'s closed form for those legs alone. True: each is
    reachable in ``inverse_kinematics`` (its angles the exact solution: within rounding of the
    target, whatever the other legs do); False: a clamp acted (``inverse_kinematics`` tells the
    rest). Non-finite targets: False."""
    hips, leg_angles = _stance_constants(model)[:2]
    leg = _leg_solver(model)
    try:
        for k in legs:
            f, h = rows[k], hips[k]
            rx, ry, z = f[0] - h[0], f[1] - h[1], f[2] - h[2]
            if not math.isfinite(rx + ry + z) or leg(rx, ry, z, leg_angles[k])[3]:
                return False
    except OverflowError:
        return False
    return True


def _leg_solver(model: RobotModel) -> '_LegSolver':
    """The closed-form IK of one leg in plain floats for ``model`` (made once per model): ``(rx,
    ry, z, phi) -> (q1, q2, q3, clamped)``, the foot relative to its hip in base_link and the
    leg's mounting angle in, the servo angles out (inside the Table 1 limits) and whether a clamp
    acted (the foot out of reach, or a joint at a limit). The operations of ``_ik_batch`` in the
    same order (so the same values to the bit), the horizontal distance np.hypot's
    (``abs(complex(x, y))`` is the same C hypot; OverflowError beyond the largest float)."""
    cached = _LEG_SOLVERS.get(id(model))
    if cached is not None and cached[0] is model:
        return cached[1]
    (o1, o2, o3), (lo1, lo2, lo3), (hi1, hi2, hi3) = _stance_constants(model)[2:]
    coxa, l2, l3 = model.coxa, model.femur, model.tibia
    l22, l33, l23 = l2 * l2, l3 * l3, 2 * l2 * l3
    two_pi, pi = 2 * math.pi, math.pi

    def leg(rx: float, ry: float, z: float, phi: float) -> tuple[float, float, float, bool]:
        t1 = (math.atan2(ry, rx) - phi + pi) % two_pi - pi
        r = abs(complex(rx, ry)) - coxa                 # rho - L1 (rho: np.hypot's value)
        c3 = (r * r + z * z - l22 - l33) / l23
        clamped = False
        # the clamps written out: x = min(max(x, lo), hi), without two builtin calls each
        if not -1.0 <= c3 <= 1.0:
            clamped = True
            c3 = -1.0 if -1.0 > c3 else 1.0
        t3 = math.acos(c3)
        t2 = math.atan2(z, r) + math.atan2(l3 * math.sin(t3), l2 + l3 * math.cos(t3))
        q1, q2, q3 = t1 - o1, t2 - o2, t3 - o3
        if not (lo1 <= q1 <= hi1 and lo2 <= q2 <= hi2 and lo3 <= q3 <= hi3):
            clamped = True
            q1 = lo1 if lo1 > q1 else q1
            q1 = hi1 if hi1 < q1 else q1
            q2 = lo2 if lo2 > q2 else q2
            q2 = hi2 if hi2 < q2 else q2
            q3 = lo3 if lo3 > q3 else q3
            q3 = hi3 if hi3 < q3 else q3
        return q1, q2, q3, clamped

    _LEG_SOLVERS[id(model)] = (model, leg)
    return leg


_LegSolver = Callable[[float, float, float, float], tuple[float, float, float, bool]]
_LEG_SOLVERS: dict[int, tuple[RobotModel, _LegSolver]] = {}


def _one_stance_error(angles: list[float], rows: list[list[float]], model: RobotModel) -> np.ndarray:
    """(6,) m: the distance from each target foot (``rows``) to the foot at the servo ``angles``
    (flat, leg by leg): ``foot_positions`` (Eq. A2) in plain floats, as ``_ik_one_stance`` needs it."""
    hips, leg_angles, (o1, o2, o3), _, _ = _stance_constants(model)
    coxa, l2, l3 = model.coxa, model.femur, model.tibia
    miss: list[float] = []
    for k, (phi, h, f) in enumerate(zip(leg_angles, hips, rows)):
        q1, q2, q3 = angles[3 * k:3 * k + 3]
        a1, a2 = q1 + o1, q2 + o2
        a23 = a2 - (q3 + o3)
        reach = coxa + l2 * math.cos(a2) + l3 * math.cos(a23)
        heading = phi + a1
        miss += ((h[0] + reach * math.cos(heading)) - f[0], (h[1] + reach * math.sin(heading)) - f[1],
                 (l2 * math.sin(a2) + l3 * math.sin(a23)) - f[2])
    d = np.array(miss).reshape(LEG_COUNT, 3)
    return np.sqrt(np.einsum('ij,ij->i', d, d))        # as _ik_batch sums (its order is numpy's)


def differential_ik_step(leg: int, q, dp, model: RobotModel = TIGERBUG,
                         min_det: float = 1e-9) -> np.ndarray:
    """Eq. 8: one step of the thesis' differential IK, q + J^-1 dp, clamped to the limits.

    Raises KinematicsError on a (near-)singular Jacobian (3.3), never returns NaN.
    """
    q = np.asarray(q, dtype=float)
    j = jacobian(leg, q, model)
    if abs(np.linalg.det(j)) < min_det:
        raise KinematicsError(f'leg {leg}: Jacobian is singular at {np.round(q, 4).tolist()}')
    dq = np.linalg.solve(j, np.asarray(dp, dtype=float))
    return model.clamp_joints(q + dq)


def differential_ik(q: np.ndarray, dp: np.ndarray, model: RobotModel = TIGERBUG) -> np.ndarray:
    """Eq. 8 for all six legs: move each foot by dp (6, 3) from the angles q (6, 3)."""
    return np.stack([differential_ik_step(k + 1, q[k], dp[k], model) for k in range(LEG_COUNT)])


#: The IK a walk can use: the closed form, or the thesis' differential IK (Eq. 8).
IK_METHODS = ('closed', 'differential')


def walk_ik(feet: np.ndarray, method: str = 'closed', last_angles: np.ndarray | None = None,
            last_feet: np.ndarray | None = None, cycle: int = 0, rehome_every: int = 0,
            model: RobotModel = TIGERBUG) -> IKResult:
    """The joint angles of one walk cycle for the feet ``feet`` (6, 3), base_link.

    ``method='closed'``: ``inverse_kinematics``. ``'differential'``: the thesis' 3.2.4, Eq. 8
    from ``last_angles`` by the feet's move since ``last_feet`` (what the last cycle commanded),
    so its error accumulates (3.3); re-homed -- the closed form -- in every cycle with
    (cycle + 1) % rehome_every == 0 (``rehome_every`` > 0, 3.3's remedy), in a cycle with no
    last angles, and when the Jacobian is singular. Either way ``reachable`` is the closed form's
    (the target inside the workspace and limits; the angles are always within the limits) and
    ``error`` the distance from each target to the foot at the angles returned (the drift).
    """
    if method not in IK_METHODS:
        raise ValueError(f'ik must be one of {IK_METHODS}, got {method!r}')
    if not (isinstance(rehome_every, int) and not isinstance(rehome_every, bool) and rehome_every >= 0):
        raise ValueError(f'rehome_every must be an integer >= 0, got {rehome_every!r}')
    closed = inverse_kinematics(feet, model)
    rehome = rehome_every > 0 and (cycle + 1) % rehome_every == 0
    if method == 'closed' or rehome or last_angles is None or last_feet is None:
        return closed
    try:
        q = differential_ik(np.asarray(last_angles, dtype=float),
                            np.asarray(feet, dtype=float) - np.asarray(last_feet, dtype=float), model)
    except KinematicsError:                     # a singular Jacobian (3.3): re-home this cycle
        return closed
    error = np.linalg.norm(foot_positions(q, model) - np.asarray(feet, dtype=float), axis=1)
    return IKResult(q, closed.reachable, error)
