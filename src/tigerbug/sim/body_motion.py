"""The virtual body: from the 18 joint angles of each step to the body's pose in the world.

Quasi-static model (no dynamics; the legs are massless, the centre of mass is a fixed point of the
body, ``com``): each step the feet are computed in base_link by forward kinematics (Eq. A2), and
the body is moved so that the support points in contact stay where they are on the ground: a
weighted least-squares rigid fit (Kabsch/Umeyama, no scale) of the contact points in base_link onto
their ground anchors. Support points are the six feet and six belly points (the body plate's
underside below the hips) on which the body rests when the legs are limp or cannot carry it.

Per step: contacts the legs raised above the plane (seen from the old pose) lift off; then, until
settled (bounded): fit; release the contact the fit leaves highest above the plane (beyond
``ContactTolerances.lift``: the body rocked off it); add points that touch or are pushed into the
plane; then check static stability. If the centre of mass projection (along gravity onto the plane) is outside the
support polygon, the body falls: it tips about the polygon edge it crossed until the next point
touches the ground (a fall is counted and reported, the body ends where it lands); moving less
than ``ContactTolerances.fall`` to find support (a foot a hair above the ground) is settling, not a
fall. What the contact
points cannot follow rigidly (the legs moved the feet relative to each other) shows as slip: the
in-plane residual of each contact beyond ``ContactTolerances.slip``, after which the foot's anchor
moves to where the foot is (a smaller residual, e.g. from the servos' 1 us quantisation, leaves the
anchor where it was, so such noise does not accumulate into the odometry).

Frames: the world is ``odom`` (gravity-aligned, z up, origin on the ground under the start
position); the pose is base_link in it. ``SimState.attitude`` (roll, pitch) is what an inclinometer
on the body reads.
"""
from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..body import BodyPose, rotation_rpy, rpy_from_rotation
from ..kinematics import foot_positions
from ..model import LEG_COUNT, TIGERBUG, RobotModel
from ..support import edge_distances, stability_margin, support_polygon
from ..urdf import BODY_MASS, SERVO_MASS
from .contact import (
    ContactTolerances,
    static_normal_forces,
    support_facet,
    touching,
    worst_lifted,
)
from .ground import GRAVITY, Ground
from .terrain import Terrain, TerrainError

#: kg per carbon-fibre leg link (coxa bracket, shin pair, foot link): an estimate for this build.
LINK_MASS = 0.015
#: kg, the whole robot: body (estimate) + 18 RS-1270 servos at 70 g (thesis 2.2.2) + 18 links.
ROBOT_MASS = BODY_MASS + 3 * LEG_COUNT * (SERVO_MASS + LINK_MASS)

_DOWN = GRAVITY / np.linalg.norm(GRAVITY)


def rigid_fit(src: np.ndarray, dst: np.ndarray, weights: np.ndarray | None = None
              ) -> tuple[np.ndarray, np.ndarray]:
    """Kabsch/Umeyama without scale: R, t minimising sum w_i |R src_i + t - dst_i|^2."""
    if weights is None:
        cs, cd = src.sum(axis=0) / len(src), dst.sum(axis=0) / len(dst)
        h = (src - cs).T @ (dst - cd)
    else:
        w = weights / weights.sum()
        cs, cd = w @ src, w @ dst
        h = ((src - cs) * w[:, None]).T @ (dst - cd)
    u, _, vt = _svd(h)
    r = vt.T @ u.T
    if _det3(r) < 0.0:                      # a reflection: flip the weakest axis
        vt[2] *= -1.0
        r = vt.T @ u.T
    return r, cd - r @ cs


try:
    # numpy.linalg.svd's own LAPACK gufunc, without the wrapper's type and stacking checks (two
    # thirds of the call for a 3 x 3): the same routine, the same values
    from numpy.linalg import _umath_linalg
    _SVD_GUFUNC: Any = _umath_linalg.svd_f
except (ImportError, AttributeError):   # pragma: no cover - another numpy's layout
    _SVD_GUFUNC = None


def _svd(h: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``np.linalg.svd(h)`` of a real 3 x 3 (u, s, vt); through the checked call whenever the
    fast one gives anything but finite numbers (a non-finite input, no convergence: its error)."""
    if _SVD_GUFUNC is not None:
        u, sv, vt = _SVD_GUFUNC(h, signature='d->ddd')
        if np.isfinite(sv).all():
            return u, sv, vt
    u, sv, vt = np.linalg.svd(h)
    return u, sv, vt


def _det3(m: np.ndarray) -> float:
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    return a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)


def axis_angle(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: rotation by ``angle`` about the unit vector ``axis``."""
    x, y, z = axis
    k = np.array([[0.0, -z, y], [z, 0.0, -x], [-y, x, 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def rotation_vector(r: np.ndarray) -> np.ndarray:
    """Log map of a rotation matrix: axis * angle (rad)."""
    c = max(-1.0, min(1.0, (np.trace(r) - 1.0) / 2.0))
    angle = math.acos(c)
    v = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    if angle < 1e-9:
        return v / 2.0
    s = math.sin(angle)
    if s < 1e-6:                                   # near pi: axis from the symmetric part
        axis = np.sqrt(np.maximum((np.diag(r) + 1.0) / 2.0, 0.0))
        axis *= np.sign(v) + (v == 0)
        return axis / np.linalg.norm(axis) * angle
    return v * (angle / (2.0 * s))


@dataclass
class SimState:
    """The virtual body after one step."""
    time: float
    position: np.ndarray                # (3,) base_link origin in odom, m
    rotation: np.ndarray                # (3, 3) base_link -> odom
    linear_velocity: np.ndarray         # (3,) m/s, odom frame
    angular_velocity: np.ndarray        # (3,) rad/s, base_link frame
    contacts: np.ndarray                # (6,) bool, foot k-1 touches the ground
    belly_contact: bool                 # the body plate rests on the ground
    margin: float                       # m, static stability margin of the support the legs gave
    slip: np.ndarray                    # (6,) m, in-plane slide of each contact foot this step
    slip_total: np.ndarray              # (6,) m, accumulated since reset
    fell: bool                          # the body tipped over this step
    falls: int                          # fall events since reset
    powered: np.ndarray                 # (6,) bool, leg k-1 has all three servos driven
    feet: np.ndarray | None = field(repr=False, default=None)     # (6, 3) feet in odom
    #: (6,) N, normal force on foot k-1 (0 when it does not touch). Kinematic body: the static
    #: load share (``contact.static_normal_forces``); MuJoCo body: the contact solver's force.
    forces: np.ndarray | None = field(repr=False, default=None)
    #: (18,) rad, the joints' actual angles (JOINT_NAMES order): ground truth, which the SSC-32
    #: cannot report. Kinematic body: = ``commanded`` (ideal servos; NaN where limp).
    joint_angles: np.ndarray | None = field(repr=False, default=None)
    #: (18,) rad, the angles the last step was given (NaN = relaxed channel).
    commanded: np.ndarray | None = field(repr=False, default=None)
    #: (18,) rad/s and N m: the joints' actual velocities and servo torques (MuJoCo body; None for
    #: the kinematic body, which has neither)
    joint_velocities: np.ndarray | None = field(repr=False, default=None)
    joint_torques: np.ndarray | None = field(repr=False, default=None)
    #: (3,) m/s^2 in base_link: the specific force an accelerometer at the body reads (noise-free).
    #: Kinematic body: quasi-static R^T (0, 0, g).
    specific_force: np.ndarray | None = field(repr=False, default=None)
    #: tip-overs since reset (MuJoCo body: ``tigerbug.sim.mujoco_body``'s stricter reading of a
    #: fall, counted beside ``falls``); None: the body has one fall rule only (kinematic: it tips)
    tipovers: int | None = None

    @property
    def rpy(self) -> tuple[float, float, float]:
        return rpy_from_rotation(self.rotation)

    @property
    def attitude(self) -> tuple[float, float]:
        """(roll, pitch) of the body w.r.t. gravity: the inclinometer's reading."""
        roll, pitch, _ = rpy_from_rotation(self.rotation)
        return roll, pitch

    @property
    def pose(self) -> BodyPose:
        roll, pitch, yaw = rpy_from_rotation(self.rotation)
        x, y, z = (float(v) for v in self.position)
        return BodyPose(x, y, z, roll, pitch, yaw)

    @property
    def lying(self) -> bool:
        """No leg is carrying the body: it lies on its belly."""
        return self.belly_contact and not self.contacts.any()

    @property
    def slipping(self) -> np.ndarray:
        return self.slip > 0.0

    @property
    def powered_down(self) -> bool:
        """Every servo is relaxed (no pulse): the robot is powered down, a resting body is no fall."""
        return not self.powered.any()

    @property
    def stall(self) -> np.ndarray:
        """(18,) rad, commanded minus actual joint angle (NaN where relaxed): a stalled or lagging
        servo shows here."""
        if self.commanded is None or self.joint_angles is None:
            raise ValueError('this SimState carries no joint angles')
        return self.commanded - self.joint_angles


def _computed_when_read(name: str) -> property:
    """A ``KinematicState`` field that is computed the first time it is read, from what the step
    left in the state's ``_pending`` (a function and its arguments)."""
    key = '_' + name

    def get(self):
        d = self.__dict__
        value = d.get(key)
        if value is None:
            pending = d.get('_pending')
            if pending and name in pending:
                fn, args = pending.pop(name)
                value = d[key] = fn(*args)
        return value

    def put(self, value) -> None:
        self.__dict__[key] = value

    return property(get, put)


class KinematicState(SimState):
    """The kinematic body's ``SimState``. Three fields that most callers never read (a walk
    without contact sensing, the bench) are computed the first time they are read, from the
    step's pose, contacts and time step kept with the state: ``forces`` (the static load shares,
    ``contact.static_normal_forces``: a least-squares solve, a third of the step),
    ``angular_velocity`` (the log map of the step's rotation) and ``specific_force``. The values
    are those an eager computation gives, bit for bit."""
    forces = _computed_when_read('forces')
    angular_velocity = _computed_when_read('angular_velocity')
    specific_force = _computed_when_read('specific_force')


_WEIGHT_PER_KG = float(np.linalg.norm(GRAVITY))


def _static_forces(rotation: np.ndarray, position: np.ndarray, ground: Ground, contact: np.ndarray,
                   anchors: np.ndarray, com: np.ndarray, mass: float) -> np.ndarray:
    """(6,) N on the feet: the static load share of the ``contact`` support points (anchored at
    ``anchors``, those in contact only) with the body at ``rotation``, ``position``."""
    com_xy = ground.to_plane(ground.project_along_gravity(rotation @ com + position))
    share = static_normal_forces(ground.to_plane(anchors), com_xy, mass * _WEIGHT_PER_KG)
    every = np.zeros(2 * LEG_COUNT)
    every[contact] = share
    return every[:LEG_COUNT]


def _angular_velocity(r_old: np.ndarray, r: np.ndarray, dt: float) -> np.ndarray:
    """(3,) rad/s in base_link: the rotation from ``r_old`` to ``r`` over ``dt``."""
    return rotation_vector(r_old.T @ r) / dt if dt > 0 else np.zeros(3)


def _specific_force(rotation: np.ndarray) -> np.ndarray:
    """(3,) m/s^2 in base_link, quasi-static: gravity's reaction."""
    return rotation.T @ -GRAVITY


@dataclass(frozen=True, eq=False)
class KinematicSnapshot:
    """``VirtualBody.snapshot()``: a deep copy of the body's state (opaque)."""
    owner: VirtualBody
    attributes: dict


class VirtualBody:
    """The kinematic body (``physics='kinematic'``, a ``tigerbug.sim.Body``): takes the 18 joint
    angles each step and returns where the body is (``SimState``).

    ``angles``: (18,) in ``JOINT_NAMES`` order or (6, 3), servo angles in rad; NaN = that servo is
    off: its leg is limp and carries nothing. Until the first pose the body lies on the ground.
    Terrain: a plane only (``flat`` or ``slope``); ``ground`` or ``terrain`` gives it.
    ``mass`` (kg) only scales the reported foot forces.
    """
    physics = 'kinematic'

    def __init__(self, model: RobotModel = TIGERBUG, ground: Ground | None = None,
                 tolerances: ContactTolerances = ContactTolerances(), belly_height: float = 0.03,
                 com=(0.0, 0.0, 0.0), max_settle: int = 32, terrain: Terrain | None = None,
                 mass: float = ROBOT_MASS):
        self.model = model
        if terrain is not None:
            if ground is not None:
                raise TypeError('VirtualBody: give ground or terrain, not both')
            if not terrain.planar:
                raise TerrainError(f'terrain: the kinematic body supports only a plane (flat, slope), '
                                   f'not {terrain.kind!r}: use physics=mujoco')
            ground = Ground(terrain.roll, terrain.pitch)
        self.ground = ground if ground is not None else Ground()
        self.mass = float(mass)
        self.tol = tolerances
        self.belly_height = belly_height
        self.com = np.asarray(com, dtype=float)
        self.max_settle = max_settle
        self._belly = np.column_stack([model.hip_positions[:, :2], np.full(LEG_COUNT, -belly_height)])
        # Regularisation points of the fit when the contacts do not fix the pose (collinear).
        self._ref = np.array([[0.0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]])
        self._pts = np.vstack([np.zeros((LEG_COUNT, 3)), self._belly])
        self._active = np.ones(2 * LEG_COUNT, dtype=bool)
        self.reset()

    @property
    def terrain(self) -> Terrain:
        """The plane the body stands on, as a terrain description."""
        g = self.ground
        kind = 'flat' if g.slope_roll == 0.0 and g.slope_pitch == 0.0 else 'slope'
        return Terrain(kind, roll=float(g.slope_roll), pitch=float(g.slope_pitch))

    # ---- state ----
    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        """Body lying on its belly at plane coordinates (x, y), heading ``yaw`` in the plane."""
        g = self.ground
        self._R = g.rotation @ rotation_rpy(0.0, 0.0, yaw)
        self._t = g.rotation @ np.array([x, y, 0.0]) + g.normal * self.belly_height
        self._hull_cache: dict[bytes, np.ndarray] = {}
        self._hull_src: dict[bytes, np.ndarray] = {}
        self._contact = np.zeros(2 * LEG_COUNT, dtype=bool)
        self._contact[LEG_COUNT:] = True
        self._anchors = np.zeros((2 * LEG_COUNT, 3))
        self._anchors[LEG_COUNT:] = g.project(self._belly @ self._R.T + self._t)
        self.time = 0.0
        self.falls = 0
        self._falling = False
        self.slip_total = np.zeros(LEG_COUNT)
        nan18 = np.full(3 * LEG_COUNT, math.nan)
        self.state = self._make_state(np.zeros(3), np.zeros(3), math.nan, np.zeros(LEG_COUNT), False,
                                      np.zeros(LEG_COUNT, dtype=bool),
                                      self._belly[:0], nan18)

    def snapshot(self) -> KinematicSnapshot:
        """The body's whole state, for ``restore`` (the same angles then give the same steps)."""
        return KinematicSnapshot(self, copy.deepcopy(self.__dict__, {id(self.model): self.model}))

    def restore(self, snapshot: KinematicSnapshot) -> None:
        """Back to a ``snapshot`` of this body (a ValueError for another body's)."""
        if not isinstance(snapshot, KinematicSnapshot) or snapshot.owner is not self:
            raise ValueError('restore: the snapshot was not taken of this body')
        self.__dict__.update(copy.deepcopy(snapshot.attributes, {id(self.model): self.model}))

    def _make_state(self, v, w, margin, slip, fell, powered, feet, q) -> SimState:
        """The state after a step; ``w``: the angular velocity (3,), or the step's (r_old, dt)
        to compute it from when it is read."""
        contact = self._contact
        rotation = self._R.copy()
        position = self._t.copy()
        w_now: Any = None if isinstance(w, tuple) else w
        state = KinematicState(self.time, position, rotation, v, w_now,
                               contact[:LEG_COUNT].copy(), bool(contact[LEG_COUNT:].any()),
                               margin, slip, self.slip_total.copy(), fell, self.falls, powered,
                               feet if len(feet) else None, joint_angles=q.copy(), commanded=q.copy())
        pending: dict = {'specific_force': (_specific_force, (rotation,))}
        if isinstance(w, tuple):
            pending['angular_velocity'] = (_angular_velocity, (w[0], rotation, w[1]))
        if contact.any():
            pending['forces'] = (_static_forces, (rotation, position, self.ground, contact.copy(),
                                                  self._anchors[contact], self.com, self.mass))
        else:
            state.forces = np.zeros(LEG_COUNT)
        state.__dict__['_pending'] = pending
        return state

    # ---- one step ----
    def step(self, angles, dt: float) -> SimState:
        q = np.asarray(angles, dtype=float).reshape(LEG_COUNT, 3)
        powered = np.isfinite(q).all(axis=1)
        pts = self._pts                                           # support points in base_link
        pts[:LEG_COUNT] = foot_positions(q if powered.all() else np.where(powered[:, None], q, 0.0),
                                         self.model)
        active = self._active
        active[:LEG_COUNT] = powered
        anchors = self._anchors.copy()
        r_old, t_old = self._R, self._t
        r, t = r_old, t_old
        g = self.ground
        n = g.normal
        # Which contacts the legs raised: heights at the old pose against the support facet
        # under the centre of mass (a body that turned or sank is linear in x, y: no lift).
        old_world = pts @ r_old.T + t_old
        h_old = old_world @ n
        contact = self._contact & active
        margin = None
        fell = False
        idx = np.flatnonzero(contact)
        hi = h_old[idx]
        # (three contacts or fewer, or all at one height: nothing to tell apart)
        if len(idx) > 3 and hi.max() - hi.min() > self.tol.lift:
            com_xy = g.to_plane(g.project_along_gravity(r_old @ self.com + t_old))
            xy = g.to_plane(old_world[idx])
            facet = support_facet(xy, h_old[idx], com_xy)
            low = h_old[idx] <= h_old[idx].min() + self.tol.fall
            if facet is None:
                keep = h_old[idx] <= h_old[idx].min() + self.tol.lift
            else:
                res = h_old[idx] - (facet[0] + xy @ facet[1:])
                keep = res <= self.tol.lift
                if not keep.all() and np.any(keep & ~low):
                    # the body would tip onto feet the legs had raised: what carries it is the
                    # lowest ones (their support fails the stability check below: a fall)
                    keep &= low
            contact[idx[~keep]] = False
        world_of: tuple = (None, None)              # the pose ``world`` was computed at
        for _ in range(self.max_settle):
            idx = np.flatnonzero(contact)
            hull = self._hull(idx, anchors)
            if len(idx):
                if len(hull) >= 3:
                    r, t = rigid_fit(pts[idx], anchors[idx])
                else:                       # contacts on a line: keep the rest of the old pose
                    src = np.vstack([pts[idx], self._ref])
                    dst = np.vstack([anchors[idx], self._ref @ r.T + t])
                    w = np.concatenate([np.ones(len(idx)), np.full(len(self._ref), 1e-4)])
                    r, t = rigid_fit(src, dst, w)
            world = pts @ r.T + t
            world_of = (r, t)
            h = world @ n
            i = worst_lifted(h, contact, self.tol.lift)
            if i >= 0:
                contact[i] = False
                continue
            new = touching(h, contact, active, self.tol.touch)
            if new.any():
                anchors[new] = g.project(world[new])
                contact |= new
                continue
            com_w = r @ self.com + t
            p = g.to_plane(g.project_along_gravity(com_w))
            m = stability_margin(hull, p)
            if margin is None:
                margin = m
            if m >= 0.0:
                break
            r, t, contact, moved = self._tip(world, h, active, contact, anchors, hull, p, com_w, r, t)
            # settling onto a foot that was a hair above the ground (joint quantisation) is not a fall
            fell |= moved > self.tol.fall
        if not fell and margin is not None and margin < 0.0:
            margin = m          # it settled: report the support it settled on
        # slip: where the contacts could not stay put
        if world_of[0] is not r or world_of[1] is not t:       # the pose changed after it
            world = pts @ r.T + t
        keep = contact & self._contact & active
        res = world - anchors
        res -= (res @ n)[:, None] * n
        dist = np.where(keep, np.sqrt(np.einsum('ij,ij->i', res, res)), 0.0)
        slid = dist > self.tol.slip
        slide = np.where(slid, dist, 0.0)[:LEG_COUNT]
        self.slip_total += slide
        # a foot that slid is where it slid to; one within the tolerance (joint quantisation,
        # rounding) keeps its place on the ground, so that such noise does not accumulate
        moved = contact & (slid | ~keep)
        if moved.any():
            anchors[moved] = g.project(world[moved])
            self._hull_cache.clear()
        # commit
        if fell and not self._falling:
            self.falls += 1
        self._falling = fell
        self._contact, self._anchors, self._R, self._t = contact, anchors, r, t
        self.time += dt
        v = (t - t_old) / dt if dt > 0 else np.zeros(3)
        self.state = self._make_state(v, (r_old, dt), math.nan if margin is None else float(margin), slide,
                                      fell, powered, world[:LEG_COUNT], q.reshape(-1))
        return self.state

    def _hull(self, idx: np.ndarray, anchors: np.ndarray) -> np.ndarray:
        """Support polygon of the contacts ``idx`` (cached while their anchors stay put)."""
        key = idx.tobytes()
        hull = self._hull_cache.get(key)
        src = anchors[idx]                                  # (fancy indexing: a copy)
        # (the same contacts: the same shapes; == and all() is array_equal without its checks)
        if hull is None or not (self._hull_src[key] == src).all():
            hull = support_polygon(self.ground.to_plane(src)) if len(idx) else np.zeros((0, 2))
            self._hull_cache[key] = hull
            self._hull_src[key] = src
        return hull

    def _tip(self, world, h, active, contact, anchors, hull, p, com_w, r, t):
        """Tip the body about the support edge the centre of mass crossed until the next support
        point touches the ground. Returns the new pose, the contacts left on the pivot and how far
        (m) the body's farthest support point moved."""
        g = self.ground
        n = g.normal
        if len(hull) == 0:                       # nothing touches: drop until something does
            lowest = np.min(np.where(active, h, np.inf))
            return r, t - n * lowest, contact, float(lowest)
        def to3d(q2):
            return g.rotation @ np.array([q2[0], q2[1], 0.0])
        if len(hull) == 1:
            a = to3d(hull[0])
            u = np.cross(com_w - a, _DOWN)
            if np.linalg.norm(u) < 1e-12:
                u = np.cross(n, r[:, 0])
            u /= np.linalg.norm(u)
        else:
            if len(hull) == 2:
                i = 0
            else:
                i = int(np.argmin(edge_distances(hull, p)))
            a, b = to3d(hull[i]), to3d(hull[(i + 1) % len(hull)])
            u = (b - a) / np.linalg.norm(b - a)
            if u @ np.cross(com_w - a, _DOWN) < 0.0:
                u = -u
        # contacts not on the pivot line lift off as the body turns
        on_line = np.zeros_like(contact)
        for k in np.flatnonzero(contact):
            d = anchors[k] - a
            on_line[k] = np.linalg.norm(d - u * (d @ u)) < 1e-6
        best = math.pi / 2
        for k in np.flatnonzero(active & ~on_line):
            v = world[k] - a
            v_par = u * (u @ v)
            v_perp = v - v_par
            cc, aa, bb = n @ v_par, n @ v_perp, n @ np.cross(u, v_perp)
            rad = math.hypot(aa, bb)
            if rad < 1e-12 or abs(cc) > rad:
                continue
            phi = math.atan2(bb, aa)
            delta = math.acos(max(-1.0, min(1.0, -cc / rad)))
            for th in (phi + delta, phi - delta):
                th %= 2 * math.pi
                if 1e-9 < th < best:
                    best = th
        rot = axis_angle(u, best)
        lever = float(np.max(np.linalg.norm(np.where(active[:, None], world - a, 0.0), axis=1)))
        return rot @ r, a + rot @ (t - a), on_line, best * lever
