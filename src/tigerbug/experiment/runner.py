"""The headless walk runner: one walk of a core gait on a virtual body, measured.

    from tigerbug.experiment import run_walk
    from tigerbug.gait.base import BodyStep, GaitParams
    r = run_walk('free', GaitParams(step_length=0.005), BodyStep(0.0, 0.005, 0.0), cycles=250)
    r.distance, r.falls, r.min_margin, r.slip, r.pattern, r.recognised_cycle

Everything ``tigerbug tune`` and ``tigerbug experiment`` measure goes through ``run_walk``; there
is no second runner. A walk is (thesis 5.1):

1. the body rises from the resting pose to the starting pose over ``stand_time`` (the feet at
   home; legs that start in swing are lifted to where they start), then holds it ``hold_time`` s
   ("hold them there for two seconds while the robot was adjusted to the correct starting
   position");
2. ``cycles`` algorithm cycles of the gait (``tigerbug.gait.make_gait``): each cycle the gait
   moves the feet by the cycle's ``BodyStep`` (one "differential leg motion"), the feet are put
   under the body posture (``posture``), turned into the 18 joint angles by the closed-form IK
   (or by the thesis' differential IK, Eq. 8, re-homed every ``rehome_every`` cycles), and the
   body (``tigerbug.sim``, kinematic or MuJoCo) takes them for 1 / ``rate_hz`` s;
3. the distance is measured from where the body stood after the hold ("a line was struck ...
   the distance was measured with a tape measure": the straight line in the ground plane).

The result is deterministic for a given set of arguments (``seed`` goes to the body: terrain,
noise); all arguments and the result pickle, so walks run in worker processes (``run_walks``,
``concurrent.futures``, Dask).
"""
from __future__ import annotations

import collections
import hashlib
import math
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Sequence

import numpy as np

from ..body import BodyPose
from ..convergence import TRIPOD_GROUPS, settled_pattern, support_sequence
from ..gait import make_gait
from ..control import Touchdown
from ..controller import ControllerConfig
from ..gait.base import STANCE, SWING, BodyStep, GaitParams, stability_margin
from ..gait.free import FreeGait
from ..kinematics import IK_METHODS, IKResult, inverse_kinematics, walk_ik
from ..model import LEG_COUNT, TIGERBUG
from ..posture import GroundFollower, PostureController, supporting
from ..workspace import STANDING_HEIGHT, home_feet, resting_feet

#: bodies a walk runs on; 'none': the gait alone (no body, no IK: fast convergence sweeps; the
#: distance is then what the gait fed, ``fed``)
PHYSICS = ('kinematic', 'mujoco', 'none')
#: Where a leg that "starts in swing" (Table 4) is when the walk begins:
#:   ground  on the ground at home, in swing mode, its swing not yet begun (the thesis' robot
#:           stood on all six feet while it was held at its starting position: the only reading
#:           under which a start with five or six legs in swing can stand; primary)
#:   apex    in the middle of its swing, at the apex above home (half a swing to go)
START_READINGS = ('ground', 'apex')
#: The thesis' own rate (Table 4: 367 cycles in 138.5 s ... 101 in 40 s): about 2.6 cycles/s.
THESIS_RATE_HZ = 2.6
DEFAULT_RATE_HZ = 20.0
RESTING_HEIGHT = 0.04
_CONTROLLER = ControllerConfig()


@dataclass(frozen=True)
class Velocity:
    """A body velocity (m/s, m/s, rad/s, base_link); becomes one ``BodyStep`` per cycle of
    1 / rate_hz."""
    vx: float = 0.0
    vy: float = 0.0
    wz: float = 0.0

    def step(self, rate_hz: float) -> BodyStep:
        return BodyStep(self.vx / rate_hz, self.vy / rate_hz, self.wz / rate_hz)


@dataclass
class WalkResult:
    """What one walk measured. Distances in m, angles in rad, ``cycles`` algorithm cycles."""
    gait: str
    cycles: int
    displacement: tuple[float, float, float]   # x, y (m) and yaw (rad) of the body after the
    #                                            hold -> end, in the start frame (base_link then)
    distance: float                 # m: straight line walked in the ground plane
    fed: float                      # m: what the gait moved the body (sum of body_moved), ideal
    falls: int                      # fall events of the body during the walk
    tipovers: int                   # ... of them tip-overs (the MuJoCo body's stricter reading,
    #                                 ``SimState.tipovers``; a body without it: = falls)
    min_margin: float               # m: least static stability margin (4.2.2) of the commanded feet
    slip: float                     # m: the stance feet's slide on the ground, all legs (body model)
    dragged: int                    # leg-cycles a blocked stance leg was held while the body moved
    support_sequence: tuple[int, ...]   # masks of legs in the air (bit k = leg k+1), 5.4.1
    support_starts: tuple[int, ...]     # cycle each state of the sequence began
    pattern: str                    # tripod | wave | ripple | periodic | '' (none settled)
    pattern_unit: tuple[int, ...]   # one period of the settled pattern's support sequence
    period_cycles: int              # cycles of one period of it (0: none)
    onset: int | None               # first cycle of the settled pattern (looking back)
    recognised_cycle: int | None    # cycle its ``repeats``-th whole period completed (5.4.1)
    recognised_step_cycle: int | None   # ... its ``repeats``-th tripod step (half period) instead
    wall_time: float                # s the walk took to compute
    traces: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    #: per-cycle traces (when ``traces=True``): modes (n, 6), restrictedness (n, 6), pose (n, 6:
    #: x, y, z, roll, pitch, yaw in the start frame), margin (n,), moved (n, 3: the BodyStep made),
    #: contacts (n, 6), slip (n,), angles (n, 6, 3), body_margin (n,: the body's static stability
    #: margin over the feet really in contact, m; NaN on no body), falls (n,: the walk's fall
    #: events so far), tipovers (n,: its tip-overs so far)

    def efficiency(self, step_length: float) -> float:
        """distance / (cycles x step_length): the share of the nominal travel made (5.3.2)."""
        return self.distance / (self.cycles * step_length) if self.cycles and step_length > 0 else math.nan

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready summary (no traces)."""
        d = {k: v for k, v in self.__dict__.items() if k != 'traces'}
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in d.items()}


def make_body(physics: str = 'kinematic', terrain: Any = None, seed: int = 0, **options):
    """The body a walk runs on: ``tigerbug.sim.make_body`` ('kinematic': the quasi-static ideal
    robot; 'mujoco': rigid-body physics with the servos, friction and losses of its defaults)."""
    if physics not in PHYSICS or physics == 'none':
        raise ValueError(f"physics must be one of {PHYSICS[:2]}, got {physics!r}")
    from ..sim import make_body as sim_make_body
    return sim_make_body(physics=physics, terrain=terrain, seed=seed, **options)


def start_state(start: Sequence[int] | None, params: GaitParams, reading: str = 'ground',
                ground_z: float = -STANDING_HEIGHT) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feet (6, 3), modes (6,) and swing progress (6,) of a starting combination (1 = the leg
    starts in swing), under ``reading`` (``START_READINGS``)."""
    if reading not in START_READINGS:
        raise ValueError(f'start reading must be one of {START_READINGS}, got {reading!r}')
    modes = np.zeros(LEG_COUNT, dtype=np.uint8) if start is None else \
        np.array([SWING if b else STANCE for b in start], dtype=np.uint8).reshape(LEG_COUNT)
    feet = home_feet(TIGERBUG, ground_z)
    progress = np.zeros(LEG_COUNT)
    if reading == 'apex':
        feet[modes == SWING, 2] += params.foot_height
        progress[modes == SWING] = 0.5
    return feet, modes, progress


def _cosine(u: float) -> float:
    u = min(max(u, 0.0), 1.0)
    return 0.5 - 0.5 * math.cos(math.pi * u)


def _planar(rot: np.ndarray) -> float:
    return math.atan2(rot[1, 0], rot[0, 0])


def run_walk(gait: str = 'free', params: GaitParams | None = None,
             command: BodyStep | Velocity | Sequence[BodyStep] = BodyStep(0.005, 0.0, 0.0),
             cycles: int = 250, physics: str = 'kinematic', terrain: Any = None, seed: int = 0, *,
             start: Sequence[int] | None = None, start_reading: str = 'ground',
             gait_options: dict | None = None, posture: BodyPose | None = None,
             rate_hz: float = DEFAULT_RATE_HZ, stand_time: float = 1.0, hold_time: float = 2.0,
             ik: str = 'closed', rehome_every: int = 0, repeats: int = 4,
             body_options: dict | None = None, traces: bool = True,
             stop_distance: float | None = None, stop_on_fall: bool = False, stop_on_tipover: bool = False,
             follow_ground: bool = False, contacts: bool = False, follow_attitude: bool = False,
             level: bool = False, contact_delay: int = 0) -> WalkResult:
    """One walk (see the module docstring).

    gait            a registered gait (``tigerbug.gait.gait_names``)
    params          GaitParams (default: GaitParams())
    command         the body's motion per cycle: a BodyStep (every cycle), a Velocity (m/s, rad/s:
                    / rate_hz per cycle) or a sequence of BodyStep, one per cycle (the last repeats)
    physics         'kinematic' | 'mujoco' | 'none' (the gait alone); ``terrain``, ``seed`` and
                    ``body_options`` (e.g. ``friction=0.5``) go to ``tigerbug.sim.make_body``
    start           the modes at the start, 1 = swing (Table 4's combinations); None: all stance
    start_reading   where a leg starting in swing is (``START_READINGS``)
    gait_options    keywords for the gait's constructor (the free gait: ``rules=...`` etc.)
    posture         body posture to walk under (5.2.1), None: neutral
    ik              'closed' (exact) | 'differential' (Eq. 8, the thesis' 3.2.4; with
                    ``rehome_every`` > 0 the angles are reset from the closed form every that many
                    cycles, the thesis' 3.3 remedy)
    repeats         repetitions that make a pattern recognised (5.4.1: 4)
    traces          keep the per-cycle traces (``WalkResult.traces``)
    stop_distance   end the walk (before ``cycles``) the cycle the body is this far (m) ahead of
                    where it stood, along the start frame's +x (a course's finish line)
    stop_on_fall    end the walk at its first fall (``falls`` is then 0 or 1)
    stop_on_tipover end the walk at its first tip-over (``SimState.tipovers``: down on its plate,
                    upset or not standing again after a fall; a body without that rule: its first
                    fall); with ``stop_on_fall`` too: once it has had both (each rule's first event)
    follow_ground   the body follows the plane of the stance feet (``posture`` on top), as the gait
                    controller's ``follow_ground`` (``tigerbug.posture.GroundFollower``, at its
                    default posture speeds); a no-op while the stance feet are at the nominal ground.
                    ``follow_attitude`` False (default): its height only -- in the node graph the
                    posture controller's levelling takes the attitude back to level, and a walk here
                    has no levelling (followed unopposed, the tilt to the touched feet's plane made
                    the free gait with contact fall on the terrain course, even on flat ground)
    level           the posture controller's levelling (``tigerbug.posture.PostureController``, its
                    defaults) on the body's measured roll and pitch every cycle, ``posture`` its
                    operator offset, as posture_controller does for gait_controller in the node
                    graph (``follow_ground`` on top). Without it nothing here levels the body: a
                    free gait with contact, its feet landing where they touch, walked rubble
                    pitched up to 0.26 rad
    contact_delay   with ``contacts``: the contacts reach the gait this many cycles late (as over
                    DDS: the command's path to the servos and the contact's way back), stamped with
                    the time of the body's state they are of (``SimState.time``; the commands with
                    the time of the state they are given to), so the gait matches them to the
                    cycle they are of (``Footing.lag``); 0: those of the body after the last
                    cycle's command
    contacts        feed the body's foot contacts of the last step (``SimState.contacts`` and
                    ``.forces``) to the gait every cycle as its ``Footing``, as the gait controller
                    does with `foot_contacts`: a stance leg's touchdown is complete while its foot
                    touches and a leg lifts only while both neighbours' is (the lift rule), and the
                    free gait uses contact (``tigerbug.gait.free``). False: blind (the gait alone,
                    a leg may lift in the cycle its neighbours land: the thesis' gaits)
    """
    t_wall = time.perf_counter()
    if physics not in PHYSICS:
        raise ValueError(f'physics must be one of {PHYSICS}, got {physics!r}')
    if ik not in IK_METHODS:
        raise ValueError(f'ik must be one of {IK_METHODS}, got {ik!r}')
    if not (isinstance(cycles, int) and cycles >= 0):
        raise ValueError(f'cycles must be an integer >= 0, got {cycles!r}')
    if not (isinstance(contact_delay, int) and contact_delay >= 0):
        raise ValueError(f'contact_delay must be an integer >= 0 (cycles), got {contact_delay!r}')
    if not (math.isfinite(rate_hz) and rate_hz > 0):
        raise ValueError(f'rate_hz must be > 0, got {rate_hz!r}')
    if stop_distance is not None and not (math.isfinite(stop_distance) and stop_distance > 0):
        raise ValueError(f'stop_distance must be > 0 m, got {stop_distance!r}')
    params = params if params is not None else GaitParams()
    steps = _steps(command, rate_hz)
    pose = posture if posture is not None else BodyPose()
    ground_z = -STANDING_HEIGHT
    feet0, modes0, progress0 = start_state(start, params, start_reading, ground_z)
    kw = dict(gait_options or {})
    if gait == 'free':
        kw.setdefault('swing_progress', progress0)
    g = make_gait(gait, feet0, modes0, params, TIGERBUG, ground_z=ground_z, **kw)
    g.posture = posture                 # tigerbug.gait.base.Gait: step() reads the angles under it
    dt = 1.0 / rate_hz

    # 1. rise (all feet down at home) and lift the legs that start in the air, then hold
    rest = resting_feet(RESTING_HEIGHT)
    stand = home_feet(TIGERBUG, ground_z)
    start_feet = np.array(g.feet)
    n_rise = max(1, int(round(stand_time * rate_hz)))
    rise_feet = []
    for i in range(n_rise):
        w = _cosine((i + 1) / n_rise)
        rise_feet.append(pose.scaled(w).feet_in_body(rest + (stand - rest) * w))
    n_lift = max(1, int(round(0.25 * rate_hz)))
    for i in range(n_lift):
        rise_feet.append(pose.feet_in_body(stand + (start_feet - stand) * _cosine((i + 1) / n_lift)))
    # one batch (the same angles as stance by stance, kinematics.inverse_kinematics)
    rise = [a.copy() for a in inverse_kinematics(np.array(rise_feet)).angles]
    angles = inverse_kinematics(pose.feet_in_body(start_feet)).angles
    n_hold = max(0, int(round(hold_time * rate_hz)))
    if physics == 'none':
        body: Any = _NoBody(rate_hz)
        for a in rise + [angles] * n_hold:
            body.step(a, dt)
    else:
        body = _risen_body(physics, terrain, seed, body_options or {}, rise, angles, n_hold, dt)
    state = body.state
    p0 = np.array(state.position, dtype=float)
    r0 = np.array(state.rotation, dtype=float)
    yaw0 = _planar(r0)
    falls0 = int(state.falls)
    tipovers0 = _tipovers(state)
    slip0 = float(np.sum(state.slip_total))

    # 2. the walk
    n = cycles
    # what the result needs every cycle: the modes (support sequence, pattern) and the margins
    # (their least); the other traces only when they are kept (``traces``: a tune evaluation
    # reads none of them, and the pose and slip it reports are those after the last cycle)
    modes_t = np.empty((n, LEG_COUNT), dtype=np.uint8)
    margin_t = np.empty(n)
    kept = _Traces(n) if traces else None
    fed = 0.0
    dragged = 0
    body_feet_prev = pose.feet_in_body(start_feet)
    q = angles
    follower = GroundFollower(attitude=follow_attitude) if follow_ground else None
    touchdown = None
    if contacts:                        # the gait controller's touchdown tracking, its defaults
        # (stamped as the body's clock: a command at the time of the state it is given to, a
        # reading at the time of the state it is of, which reflects the command a step before)
        touchdown = Touchdown(rate_hz, _CONTROLLER.max_joint_speed, _CONTROLLER.touchdown_margin,
                              _CONTROLLER.foot_contacts_timeout, 0.5 * dt, _CONTROLLER.foot_contacts_max_age)
        touchdown.observe(q, g.modes, state.time - dt)
        late: collections.deque = collections.deque(maxlen=contact_delay + 1)
    walk_pose = pose
    leveller = None
    if level:                           # posture_controller's levelling on the measured attitude
        leveller = PostureController()
        leveller.set_command(pose)
    for i in range(n):
        footing = None
        if touchdown is not None:
            late.append((state.contacts, state.forces, state.time))
            touchdown.set_contacts(*late[0])    # contact_delay cycles old (the oldest kept), its stamp
            footing = touchdown.footing(i * dt)
        base_pose = pose
        if leveller is not None:
            roll, pitch, _ = state.rpy
            leveller.update_attitude(roll, pitch, dt)
            base_pose = leveller.step(dt).pose
        if follower is not None:
            follower.update(g.feet, supporting(g.modes, footing), g.ground_z, dt)
            walk_pose = follower.posture(base_pose)
        else:
            walk_pose = base_pose
        if follower is not None or leveller is not None:
            g.posture = None if walk_pose == BodyPose() else walk_pose
        out = g.step(steps[min(i, len(steps) - 1)], footing=footing)
        fb = walk_pose.feet_in_body(out.feet)
        if not (physics == 'none' and ik == 'closed'):     # no body: the angles are not needed
            known = _known_ik(g, fb) if ik == 'closed' and i > 0 else None     # (cycle 0: walk_ik checks its arguments)
            q = known.angles if known is not None else walk_ik(fb, ik, q, body_feet_prev, i, rehome_every).angles
        body_feet_prev = fb
        if touchdown is not None:
            touchdown.observe(q, out.modes, state.time)     # (the state the command is given to)
        moved = g.body_moved
        if isinstance(body, _NoBody):
            body.advance(moved)
        state = body.step(q, dt)
        fed += math.hypot(moved.dx, moved.dy)
        dr = getattr(g, 'dragged', None)
        if dr is not None:
            dragged += int(np.count_nonzero(dr))
        modes_t[i] = out.modes
        margin_t[i] = stability_margin(out.feet, out.modes, (walk_pose.x, walk_pose.y))
        where = _pose(state, p0, r0, yaw0) if kept is not None or stop_distance is not None else None
        falls_i = tipovers_i = 0
        if kept is not None or stop_on_fall or stop_on_tipover:
            falls_i, tipovers_i = int(state.falls) - falls0, _tipovers(state) - tipovers0
        if kept is not None:
            assert where is not None
            kept.record(i, out, where, moved, state, float(np.add.reduce(state.slip_total)) - slip0,
                        falls_i, tipovers_i, q)      # (np.add.reduce = .sum(), without its wrapper)
        if (stop_on_fall and stop_on_tipover and falls_i and tipovers_i) or \
                (stop_on_fall != stop_on_tipover and (falls_i if stop_on_fall else tipovers_i)) or \
                (stop_distance is not None and where is not None and where[0] >= stop_distance):
            n = i + 1                           # the walk ends here: keep the cycles walked
            modes_t, margin_t = modes_t[:n], margin_t[:n]
            if kept is not None:
                kept.cut(n)
            break

    # 3. measure
    if n:
        last = kept.pose[n - 1] if kept is not None else _pose(state, p0, r0, yaw0)
        disp = (float(last[0]), float(last[1]), float(last[5]))
    else:
        disp = (0.0, 0.0, 0.0)
    seq, begins = _sequence(modes_t)
    pat = settled_pattern(modes_t, repeats=repeats) if n else None
    step_rec = None
    if pat is not None and pat.name == 'tripod' and repeats % 2 == 0 and repeats >= 4:
        # a tripod period is two steps: the repeats-th step completes with the (repeats/2)-th period
        half = settled_pattern(modes_t, repeats=repeats // 2)
        step_rec = half.detected_at if half is not None and half.name == 'tripod' else None
    result = WalkResult(
        gait=gait, cycles=n, displacement=disp, distance=math.hypot(disp[0], disp[1]), fed=fed,
        falls=int(state.falls) - falls0, tipovers=_tipovers(state) - tipovers0, min_margin=float(np.min(margin_t)) if n else math.nan,
        slip=(float(kept.slip[n - 1]) if kept is not None else float(np.add.reduce(state.slip_total)) - slip0)
        if n else 0.0, dragged=dragged,
        support_sequence=tuple(seq), support_starts=tuple(begins),
        pattern=pat.name if pat else '', pattern_unit=tuple(pat.unit) if pat else (),
        period_cycles=int(pat.cycles) if pat else 0, onset=pat.onset if pat else None,
        recognised_cycle=pat.detected_at if pat else None, recognised_step_cycle=step_rec,
        wall_time=time.perf_counter() - t_wall)
    if kept is not None:
        result.traces = kept.traces(modes_t, margin_t)
    return result


def _pose(state, p0: np.ndarray, r0: np.ndarray, yaw0: float) -> tuple:
    """The body's pose (x, y, z, roll, pitch, yaw) in the start frame (``p0``, ``r0``, ``yaw0``:
    the body's position, rotation and heading after the hold)."""
    rel = r0.T @ (np.asarray(state.position) - p0)
    roll, pitch, _ = state.rpy
    return (rel[0], rel[1], float(state.position[2]), roll, pitch, _wrap(_planar(np.asarray(state.rotation)) - yaw0))


class _Traces:
    """The per-cycle traces of a walk that keeps them (``WalkResult.traces``) besides the modes
    and margins every walk records."""

    def __init__(self, n: int):
        self.restrictedness = np.empty((n, LEG_COUNT))
        self.pose = np.empty((n, 6))
        self.moved = np.empty((n, 3))
        self.contacts = np.empty((n, LEG_COUNT), dtype=bool)
        self.slip = np.empty(n)
        self.body_margin = np.empty(n)
        self.falls = np.empty(n, dtype=np.int64)
        self.tipovers = np.empty(n, dtype=np.int64)
        self.angles = np.empty((n, LEG_COUNT, 3))

    def record(self, i: int, out, pose: tuple, moved: BodyStep, state, slip: float, falls: int,
               tipovers: int, angles: np.ndarray) -> None:
        self.restrictedness[i] = out.restrictedness
        self.pose[i] = pose
        self.moved[i] = (moved.dx, moved.dy, moved.dyaw)
        self.contacts[i] = state.contacts
        self.slip[i] = slip
        self.body_margin[i] = state.margin
        self.falls[i] = falls
        self.tipovers[i] = tipovers
        self.angles[i] = angles

    def cut(self, n: int) -> None:
        """Keep the first ``n`` cycles (a walk that ended early)."""
        for k, v in vars(self).items():
            setattr(self, k, v[:n])

    def traces(self, modes: np.ndarray, margin: np.ndarray) -> dict[str, np.ndarray]:
        return dict(modes=modes, restrictedness=self.restrictedness, pose=self.pose, margin=margin,
                    moved=self.moved, contacts=self.contacts, slip=self.slip, angles=self.angles,
                    body_margin=self.body_margin, falls=self.falls, tipovers=self.tipovers)


class _Bodies(threading.local):
    """This thread's bodies, by how they were made, each with its snapshot as made and the
    snapshots after the rises it has simulated (a study's walks share their rise and hold: one
    terrain, seed and starting pose, only the gait's parameters differ)."""

    def __init__(self):
        self.bodies: dict[Any, tuple[Any, Any]] = {}
        self.risen: dict[Any, Any] = {}


_BODIES = _Bodies()
_KEEP_BODIES = 4
_KEEP_RISEN = 16


def forget_bodies() -> None:
    """Drop the bodies and rises this thread keeps for later walks (``_risen_body``)."""
    _BODIES.bodies.clear()
    _BODIES.risen.clear()


def _risen_body(physics: str, terrain: Any, seed: int, options: dict, rise: list[np.ndarray],
                hold: np.ndarray, n_hold: int, dt: float):
    """The body after the walk's rise (``rise``, then ``hold`` for ``n_hold`` cycles of ``dt``).

    A performance measure, not a change of what is simulated: a body made as before (same
    ``make_body`` arguments) is reused, restored to its state as made (``Body.snapshot`` /
    ``restore``: bit-identical), and a rise it has simulated before (the same angles, cycle by
    cycle) is not simulated again: the body is restored to the state that rise ended in. The walk
    that follows is the same bit for bit as on a fresh body (tested)."""
    try:
        key: Any = _frozen((physics, terrain, seed, options))
        hash(key)
    except TypeError:                           # arguments that cannot be keys: a fresh body
        key = None
    if key is None:
        body = make_body(physics, terrain, seed, **options)
        for a in rise + [hold] * n_hold:
            body.step(a, dt)
        return body
    kept = _BODIES.bodies.get(key)
    if kept is None:
        body = make_body(physics, terrain, seed, **options)
        if len(_BODIES.bodies) >= _KEEP_BODIES:
            forget_bodies()
        _BODIES.bodies[key] = kept = (body, body.snapshot())
    body, made = kept
    digest = hashlib.sha1(np.ascontiguousarray(np.array(rise + [hold], dtype=float)).tobytes())
    digest.update(repr((n_hold, dt)).encode())
    rkey = (key, digest.digest())
    risen = _BODIES.risen.get(rkey)
    if risen is not None:
        body.restore(risen)
        return body
    body.restore(made)
    for a in rise + [hold] * n_hold:
        body.step(a, dt)
    if len(_BODIES.risen) >= _KEEP_RISEN:
        _BODIES.risen.clear()
    _BODIES.risen[rkey] = body.snapshot()
    return body


def _frozen(v: Any) -> Any:
    """``v`` as a hashable key (dicts as sorted items, lists as tuples, arrays as bytes)."""
    if isinstance(v, dict):
        return ('dict',) + tuple(sorted((str(k), _frozen(x)) for k, x in v.items()))
    if isinstance(v, (list, tuple)):
        return (type(v).__name__,) + tuple(_frozen(x) for x in v)
    if isinstance(v, np.ndarray):
        return ('array', v.dtype.str, v.shape, v.tobytes())
    return v


def run_walks(walks: Sequence[dict], workers: int = 1) -> list[WalkResult]:
    """Several walks (each a dict of ``run_walk`` keywords), in ``workers`` processes (1: here),
    the results in the order of ``walks``. Each worker takes the next walk when it is done with
    one (walks differ up to tenfold in length: in chunks, one worker could be left with the long
    ones while the others wait)."""
    if workers <= 1 or len(walks) <= 1:
        return [run_walk(**w) for w in walks]
    from concurrent.futures import ProcessPoolExecutor
    with ProcessPoolExecutor(max_workers=workers) as ex:
        return list(ex.map(_run_kw, walks, chunksize=1))


def _run_kw(kw: dict) -> WalkResult:
    return run_walk(**kw)


class _NoBody:
    """``physics='none'``: the body goes exactly where the gait moved it (dead reckoning of the
    BodyStep made), never falls, never slips."""

    def __init__(self, rate_hz: float):
        from ..sim import SimState
        self._make = SimState
        self.x = self.y = self.yaw = 0.0
        self.time = 0.0
        self.state = self._now()

    def _now(self):
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        rot = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        z6 = np.zeros(LEG_COUNT)
        return self._make(self.time, np.array([self.x, self.y, STANDING_HEIGHT]), rot, np.zeros(3),
                          np.zeros(3), np.ones(LEG_COUNT, dtype=bool), False, math.nan, z6, z6.copy(),
                          False, 0, np.ones(LEG_COUNT, dtype=bool))

    def advance(self, moved: BodyStep) -> None:
        c, s = math.cos(self.yaw), math.sin(self.yaw)
        self.x += c * moved.dx - s * moved.dy
        self.y += s * moved.dx + c * moved.dy
        self.yaw += moved.dyaw

    def step(self, angles, dt: float):
        self.time += dt
        self.state = self._now()
        return self.state


def _known_ik(g: Any, feet_body: np.ndarray) -> IKResult | None:
    """The closed-form IK of ``feet_body`` when the gait computed exactly it this cycle (the free
    gait's restrictedness reads the joint angles of its new feet, ``RestrictednessResult.ik``:
    the same call on the same numbers, bit for bit, gives the same angles), else None."""
    if not isinstance(g, FreeGait):
        return None
    known = g.result
    if known.ik is None or known.ik_feet is None or known.ik_feet.shape != feet_body.shape \
            or known.ik_feet.tobytes() != np.ascontiguousarray(feet_body, dtype=float).tobytes():
        return None
    return known.ik


def _tipovers(state) -> int:
    """The body's tip-overs so far (``SimState.tipovers``); its falls where it has no such rule."""
    return int(state.falls if state.tipovers is None else state.tipovers)


def _steps(command, rate_hz: float) -> list[BodyStep]:
    if isinstance(command, BodyStep):
        steps = [command]
    elif isinstance(command, Velocity):
        steps = [command.step(rate_hz)]
    else:
        steps = list(command)
        if not steps or not all(isinstance(s, BodyStep) for s in steps):
            raise ValueError('command must be a BodyStep, a Velocity or a non-empty sequence of BodyStep')
    for s in steps:
        if not s.is_finite():
            raise ValueError(f'command {s} is not finite')
    return steps


def support_sequence_of(modes: np.ndarray) -> list[int]:
    """The support sequence (5.4.1: masks of the legs in the air) of per-cycle ``modes`` (n, 6)."""
    return _sequence(modes)[0]


def _sequence(modes: np.ndarray) -> tuple[list[int], list[int]]:
    if not len(modes):
        return [], []
    masks = modes.astype(np.int64) @ (1 << np.arange(LEG_COUNT))
    change = np.flatnonzero(np.diff(masks)) + 1
    starts = np.concatenate([[0], change])
    return support_sequence(masks[starts].tolist(), starts.tolist())


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def is_clean_tripod(modes: Sequence[int]) -> bool:
    """The legs in the air are exactly one of the two tripods."""
    air = frozenset(k for k, m in enumerate(modes) if m == SWING)
    return air in TRIPOD_GROUPS


__all__ = ['DEFAULT_RATE_HZ', 'IK_METHODS', 'PHYSICS', 'START_READINGS', 'THESIS_RATE_HZ', 'Velocity',
           'WalkResult', 'is_clean_tripod', 'make_body', 'run_walk', 'run_walks', 'start_state',
           'support_sequence_of']
