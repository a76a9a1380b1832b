"""The physics-based virtual TigerBug: the robot model in MuJoCo (``physics='mujoco'``).

    body = MujocoBody(terrain=load_terrain('rubble', seed=1), friction=0.9)
    state = body.step(angles18, dt=0.02)           # a SimState, like the kinematic VirtualBody's

The MJCF is GENERATED (``mjcf``) from the one robot model (``tigerbug.model``: Table C1 lengths,
Table 1 limits, Table 2 frames with the zero offsets; the link frames are ``tigerbug.urdf``'s
``joint_origins``), so foot positions at any joint angles equal ``kinematics.foot_positions``
(tested). What the thesis gives is used as given, the rest is a parameter (``MujocoParams``) whose
default and its source are stated there.

Servos (RS-1270, thesis 2.2.2): each joint is a position servo whose output torque is
clip(kp (target - angle) - kv velocity, +-stall) minus the motor's back-EMF damping
stall/no-load-speed times velocity: a DC motor at its voltage limit, so under no load it turns at
most 545.5 deg/s, under load slower, and it stalls at 3.43 N m (a stalled servo shows as
``SimState.stall``, commanded minus actual). A NaN angle (a relaxed channel, the SSC-32's P0) makes
that servo limp: no torque, only gear friction. Gear play (2.3) is an optional free play of
``backlash`` rad in series with each servo; the ankle link's deflection (6.3.1) a passive hinge of
``ankle_stiffness`` N m/rad in the foot link at the ankle.

Contacts: the feet are spheres of ``foot_radius`` whose lowest point is the foot tip when the foot
link is vertical (the standing pose); the femur, foot link and body plate collide with a plane or
box ground too (on a height field the feet and seven belly spheres under the plate do, see
``_terrain_xml``); the legs do not collide with each other. Every contact is an explicit MuJoCo
contact pair of a robot geom and a ground geom (``_contact_pairs``), in the order MuJoCo's broad
phase would find them, so the broad phase has nothing to sweep. Coulomb friction ``friction`` (carpet by default).
Each foot has a touch sensor: the normal force (N) on it; it is in contact above
``contact_threshold`` N.

Terrain: ``flat``/``slope`` a plane; ``steps`` and ``gap`` boxes (a height field would bevel their
edges over one grid cell); ``rubble`` and ``ramp`` a MuJoCo height field; all inside a terrain
frame tilted by the terrain's roll/pitch, with a catch floor below the extent.

Falls: the body has fallen when, having stood on its feet (three or more in contact, the centre
of mass over them, the belly off the ground, for STOOD_S) and with a servo powered, the centre of mass is
outside the support polygon of the feet in contact (margin < 0) and the body has tilted more than
``fall_angle`` away from its attitude the last time it stood (it tipped over: the angle between the
two up axes, so a turn about the vertical -- a body yawing while a slipping foot flickers out of
contact in a tight turn -- is no fall), or it is tilted
more than 60 deg (it lies on its side or back). Rising from the belly is not a fall. A body whose
servos are all relaxed sinks onto its belly: that is ``powered_down``, never a fall.

Tip-overs, counted beside the falls (``tipovers``; ``falls`` is unchanged): the body, powered and
having stood, comes down on its plate (the belly touches the ground: going down after a fall, or
striking the ground as it walks), or it is tilted more than 60 deg, or after a fall it has not
stood on its feet (three or more in contact, the centre of mass over them, the belly off the
ground) within ``tipover_s``. Rising from the belly is no tip-over either. Leg links striking the
ground are not counted (a swinging tibia grazes the ground without load). On rubble most falls of
the free gait with contact were the body rocking 2-10 deg onto the next foot and standing on
three or more feet again 0-9 cycles later (docs/free_gait.md).

Determinism: no randomness inside (the IMU noise is ``tigerbug.sim.imu``'s, seeded); the same
terrain, parameters and angle sequence give the same trajectory bit for bit on one machine.
MuJoCo failures (the XML refused, the simulation diverging: MuJoCo warnings or non-finite state)
raise ``PhysicsError`` naming the parameters that set it up.
"""
from __future__ import annotations

import copy
import math
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, fields, replace
from itertools import chain
from operator import itemgetter

import mujoco
import numpy as np

from ..body import rotation_rpy
from ..kinematics import foot_positions
from ..model import (
    JOINT_NAMES,
    JOINTS,
    LEG_COUNT,
    LEGS,
    STANDING_ANGLES,
    TIGERBUG,
    RobotModel,
)
from ..support import float_points_margin, float_points_shortfall
from ..urdf import BODY_MASS, SERVO_EFFORT, SERVO_MASS, SERVO_VELOCITY, joint_origins
from .body_motion import LINK_MASS, SimState
from .terrain import FLOOR_DEPTH, Terrain, load_terrain

#: MuJoCo's last warning text. MuJoCo's default handler prints warnings and appends them to
#: MUJOCO_LOG.TXT in the working directory; here they are kept and go into ``PhysicsError``.
LAST_WARNING: list[str] = ['']


def _on_warning(text: str) -> None:
    LAST_WARNING[0] = str(text).strip()


mujoco.set_mju_user_warning(_on_warning)

#: the warnings that mean the simulation diverged (``MujocoBody._check``)
_DIVERGED = (int(mujoco.mjtWarning.mjWARN_BADQACC), int(mujoco.mjtWarning.mjWARN_BADQPOS),
             int(mujoco.mjtWarning.mjWARN_BADQVEL))
_DIVERGED_IDX: slice | np.ndarray = (slice(min(_DIVERGED), max(_DIVERGED) + 1)
                                     if sorted(_DIVERGED) == list(range(min(_DIVERGED), max(_DIVERGED) + 1))
                                     else np.array(_DIVERGED))
#: MuJoCo's flag that skips the sensor computations ("sensor values remain constant", option/flag
#: docs): sensors are outputs only, so the substeps before the last of a chunk skip them
_NO_SENSOR = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)


#: s: the longest stretch of simulated time between two support / fall checks within one step.
FALL_WATCH_S = 0.02
#: s the body must have stood statically on its feet before it can fall (a rise from the belly,
#: legs landing one by one, rocks it without being a fall)
STOOD_S = 0.25


class PhysicsError(RuntimeError):
    """MuJoCo refused the model or the simulation became unstable; the message names the cause
    and the parameters to look at."""


@dataclass(frozen=True)
class MujocoParams:
    """Physical parameters of the MuJoCo TigerBug. Source of each default in its comment:
    thesis = given in the thesis; derived = computed from thesis numbers; estimate = an engineering
    estimate for this build (carbon-fibre plates, hobby servos); assumption = a modelling choice."""
    # -- masses (thesis 2.2.2: 70 g per RS-1270; BODY_MASS in tigerbug.urdf) --
    body_mass: float = BODY_MASS        # kg, plates + SSC-32 + two LiPo packs, without servos (estimate)
    com: tuple[float, float, float] = (0.0, 0.0, -0.01)  # m, body's centre of mass in base_link (assumption: symmetric, batteries low)
    servo_mass: float = SERVO_MASS      # kg per servo (thesis 2.2.2)
    link_mass: float = LINK_MASS        # kg per carbon-fibre leg link (estimate)
    belly_height: float = 0.03          # m, base_link above the body plate's underside (as the kinematic body)
    # -- servos (RS-1270 at 7.4 V, thesis 2.2.2) --
    stall_torque: float = SERVO_EFFORT  # N m, 486 oz-in (thesis)
    max_speed: float = SERVO_VELOCITY   # rad/s, 545.5 deg/s no-load (thesis)
    servo_kp: float = 60.0              # N m/rad: stall torque at ~3.3 deg error (estimate for a digital servo)
    servo_kv: float = 0.3               # N m s/rad, the servo's own derivative term (estimate: well damped)
    armature: float = 0.004             # kg m^2, rotor inertia through the gearbox (estimate)
    gear_friction: float = 0.02         # N m, dry friction of the gear train, felt by a relaxed servo (estimate)
    limp_damping: float = 0.05          # N m s/rad, a relaxed servo turned by hand (estimate)
    backlash: float = 0.0               # rad, gear play per servo (thesis 2.3 reports play, no figure; 0 = off)
    ankle_stiffness: float = 30.0       # N m/rad, foot-link deflection at the ankle (6.3.1; estimate: ~1.5 deg under a third of the weight); 0 = rigid
    # -- contact --
    friction: float = 0.9               # Coulomb coefficient foot-ground: rubber on carpet (estimate; thesis 5.1 walked on carpet)
    foot_radius: float = 0.008          # m, the rounded foot tip (estimate)
    contact_threshold: float = 0.5      # N, normal force above which a foot counts as touching (assumption)
    # -- simulation --
    timestep: float = 0.002             # s, physics step (assumption; 2 ms is stable for these gains)
    fall_angle: float = 0.05            # rad, tilt off the last supported attitude that is a fall (assumption)
    tipover_s: float = 1.0              # s, a fall not supported again on the feet within this is a tip-over (assumption; see the module docstring)
    cone: str = 'pyramidal'             # MuJoCo's friction cone: pyramidal (on a height field 1.6x the speed of elliptic, same walks within 2 %) or elliptic; assumption
    impratio: float = 10.0              # MuJoCo's friction-to-normal impedance ratio: the soft contacts' creep under shear (standing on 10 deg for 5 s: 25 mm at 1; at 10: 3 mm pyramidal, 1 mm elliptic); assumption
    noslip_iterations: int = 0          # MuJoCo's no-slip post-solver passes (3 stop the creep entirely, at +45 % CPU); assumption
    slip_tolerance: float = 0.0005      # m per step, a contact foot sliding further is slipping (as the kinematic body)

    def __post_init__(self):
        if self.cone not in CONES:
            raise PhysicsError(f'cone: {self.cone!r} is not a friction cone (one of {", ".join(CONES)})')
        for f in fields(self):
            if f.name == 'cone':
                continue
            v = getattr(self, f.name)
            vals = v if isinstance(v, tuple) else (v,)
            if len(vals) != (3 if f.name == 'com' else 1) or not all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x) for x in vals):
                raise PhysicsError(f'{f.name}: must be {"3 finite numbers" if f.name == "com" else "a finite number"}, got {v!r}')
            if f.name != 'com' and vals[0] < 0:
                raise PhysicsError(f'{f.name}: must be >= 0, got {v!r}')
        for name in ('body_mass', 'servo_mass', 'stall_torque', 'max_speed', 'servo_kp', 'armature',
                     'foot_radius', 'timestep'):
            if getattr(self, name) <= 0:
                raise PhysicsError(f'{name}: must be > 0, got {getattr(self, name)!r}')
        if self.timestep > 0.01:
            raise PhysicsError(f'timestep: {self.timestep} s is too coarse for the servos (at most 0.01 s)')
        if self.backlash > 0.2:
            raise PhysicsError(f'backlash: {self.backlash} rad is not gear play (at most 0.2 rad)')

    @property
    def emf_damping(self) -> float:
        """N m s/rad: the motor's back-EMF damping, stall torque / no-load speed (derived)."""
        return self.stall_torque / self.max_speed


CONES = ('pyramidal', 'elliptic')
PARAM_NAMES = tuple(f.name for f in fields(MujocoParams))


# ---------------------------------------------------------------------------- MJCF generation
def _n(v: float) -> str:
    v = float(v)
    if not math.isfinite(v):
        raise PhysicsError(f'a non-finite number ({v}) would go into the MJCF: check the robot model '
                           f'and the parameters')
    return '0' if abs(v) < 1e-15 else repr(v)


def _vec(v) -> str:
    return ' '.join(_n(x) for x in v)


def _quat(r: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(r, dtype=float).reshape(9))
    return q


def _frame(m: np.ndarray) -> str:
    return f'pos="{_vec(m[:3, 3])}" quat="{_vec(_quat(m[:3, :3]))}"'


#: a geom's collision bits: none (every contact is an explicit pair, ``_contact_pairs``)
_NO_BITS = 'contype="0" conaffinity="0"'


def _terrain_xml(t: Terrain, friction: float) -> tuple[str, str, np.ndarray | None, list[tuple[str, int]]]:
    """(asset XML, worldbody XML, height-field data or None, the ground geoms and the collision
    bits each meets) for the terrain."""
    # collision bits: 1 = leg links, feet and body plate; 2 = feet and the belly points. Planes and
    # boxes meet bit 1; a height field bit 2 (a capsule or the plate against a fine height field
    # costs a convex prism per cell under it, several times the whole step: on a height field the
    # body rests on seven belly spheres under the plate instead, as the kinematic body on its
    # belly points, and the leg links pass through it). The bits decide the contact pairs (mjcf)
    g = f'{_NO_BITS} condim="3" friction="{_n(friction)} 0.005 0.0001" rgba="0.55 0.5 0.4 1"'
    half_y = t.breadth / 2
    tilt = rotation_rpy(t.roll, t.pitch, 0.0)
    head = f'<body name="terrain" quat="{_vec(_quat(tilt))}">\n'
    floor = (f'<geom name="catch_floor" type="plane" size="0 0 0.05" pos="0 0 {_n(-FLOOR_DEPTH)}" {g}/>\n')
    if t.planar:
        return '', head + f'<geom name="ground" type="plane" size="0 0 0.05" {g}/>\n</body>\n', None, [('ground', 1)]
    if t.kind in ('steps', 'gap'):
        # boxes from the top surface down to the catch floor, one per constant-height piece
        if t.kind == 'steps':
            edges = [t.x_min] + [t.start + i * t.run for i in range(2 * t.count + 1)] + [t.x_max]
        else:
            edges = [t.x_min, t.start, t.start + t.width, t.x_max]
        edges = sorted(e for e in set(min(max(e, t.x_min), t.x_max) for e in edges))
        boxes = []
        grounds = []
        for i, (a, b) in enumerate(zip(edges[:-1], edges[1:])):
            if b - a < 1e-9:
                continue
            top = float(t.elevation((a + b) / 2, 0.0))
            half_z = (top + FLOOR_DEPTH) / 2
            if half_z <= 1e-6:
                continue
            boxes.append(f'<geom name="ground{i}" type="box" size="{_n((b - a) / 2)} {_n(half_y)} '
                         f'{_n(half_z)}" pos="{_n((a + b) / 2)} 0 {_n(top - half_z)}" {g}/>\n')
            grounds.append((f'ground{i}', 1))
        return '', head + ''.join(boxes) + floor + '</body>\n', None, grounds + [('catch_floor', 1)]
    # height field: rubble, ramp
    hm = t.heightmap()
    lo, hi = float(hm.min()), float(hm.max())
    span = max(hi - lo, 1e-4)
    data = ((hm - lo) / span).astype(np.float32)
    nrow, ncol = hm.shape
    cx = (t.x_min + t.x_max) / 2
    asset = (f'<hfield name="terrain" nrow="{nrow}" ncol="{ncol}" '
             f'size="{_n((t.x_max - t.x_min) / 2)} {_n(half_y)} {_n(span)} {_n(lo + FLOOR_DEPTH + 0.01)}"/>\n')
    # the catch floor under a height field meets what the height field meets (feet and belly
    # points; the leg links pass through both): 13 capsule/cylinder-plane tests per step fewer
    body = head + (f'<geom name="ground" type="hfield" hfield="terrain" pos="{_n(cx)} 0 {_n(lo)}" {g}/>\n'
                   + floor + '</body>\n')
    return asset, body, data, [('ground', 2), ('catch_floor', 2)]


def _contact_pairs(colliders: Sequence[tuple[str, str, int]], grounds: Sequence[tuple[str, int]],
                   friction: float) -> str:
    """The ``<contact>`` section: a pair of every robot geom (body, geom, bits) with every ground
    geom (geom, bits) their bits let meet, in the order MuJoCo's broad phase would find them
    (robot body by body, and within one: ground geom by ground geom, each over the body's
    geoms), with the friction MuJoCo would mix from the two geoms' (the element-wise larger:
    both are ``friction`` 0.005 0.0001). No geom has collision bits itself, so MuJoCo's broad and
    mid phase have nothing to sweep: the same contacts, in the same order, bit for bit."""
    bodies: dict[str, list[tuple[str, int]]] = {}
    for body, geom, bits in colliders:
        bodies.setdefault(body, []).append((geom, bits))
    fr = f'friction="{_n(friction)} {_n(friction)} 0.005 0.0001 0.0001"'
    rows = [f'<pair geom1="{ground}" geom2="{geom}" condim="3" {fr}/>\n'
            for geoms in bodies.values() for ground, affinity in grounds
            for geom, bits in geoms if bits & affinity]
    return '<contact>\n' + ''.join(rows) + '</contact>\n'


def mjcf(params: MujocoParams = MujocoParams(), terrain: Terrain = Terrain(),
         model: RobotModel = TIGERBUG) -> tuple[str, np.ndarray | None]:
    """The MJCF of the robot on ``terrain``, and the height field's data (or None)."""
    p = params
    lengths = (model.coxa, model.femur, model.tibia)
    for name in ('body_radius', 'coxa', 'femur', 'tibia'):
        v = getattr(model, name)
        if not (math.isfinite(v) and 0.0 < v < 1.0):
            raise PhysicsError(f'robot model: {name} = {v!r} m is not a link length')
    rad = 0.008                                    # m, capsule radius of the leg links (visual/collision)
    r = model.body_radius
    plate_half = 0.01
    plate_z = -p.belly_height + plate_half
    asset, ground, data, grounds = _terrain_xml(terrain, p.friction)
    # collision bits (see _terrain_xml's): leg links and plate 1, the belly points 2, the feet both
    # (every ground). They only decide the contact pairs (_contact_pairs): every geom is written
    # without bits of its own
    colliders: list[tuple[str, str, int]] = []          # (body, geom, bits)
    link_bits, belly_bits, foot_bits = 1, 2, 3
    fr = f'{_NO_BITS} condim="3" friction="{_n(p.friction)} 0.005 0.0001"'
    # body: plate + electronics (a uniform cylinder about ``com``) and the six hip servos (point
    # masses at the hips): one inertial, since MuJoCo ignores geom masses beside an inertial
    m_p, m_s = p.body_mass, p.servo_mass
    m_b = m_p + LEG_COUNT * m_s
    com = np.asarray(p.com) * m_p / m_b
    c = np.asarray(p.com) - com
    ixx = m_p * (3 * r * r + (2 * plate_half) ** 2) / 12 + m_p * (c[1] ** 2 + c[2] ** 2) \
        + 3 * m_s * r * r + LEG_COUNT * m_s * com[2] ** 2
    izz = m_p * r * r / 2 + m_p * (c[0] ** 2 + c[1] ** 2) + LEG_COUNT * m_s * r * r
    out = ['<mujoco model="tigerbug">\n',
           '<!-- Generated by tigerbug.sim.mujoco_body.mjcf from tigerbug.model; do not edit. -->\n',
           '<compiler angle="radian" autolimits="true"/>\n',
           f'<option timestep="{_n(p.timestep)}" integrator="implicitfast" cone="{p.cone}" '
           f'impratio="{_n(p.impratio)}" noslip_iterations="{int(p.noslip_iterations)}">\n',
           # cheaper, same physics (MuJoCo's option/flag docs; the walks are bit-identical with and
           # without them, see docs/simulation.md "Speed"): one robot is one constraint island, so
           # island discovery is pure overhead (-3 to -4 % of mj_step); the mid-phase BVH only
           # prunes geom pairs, and with 1-9 geoms per body testing them all is cheaper (-3 to -6 %)
           '<flag island="disable" midphase="disable"/>\n</option>\n',
           '<visual><global offwidth="640" offheight="480"/></visual>\n']
    out.append('<asset>\n' + asset + '</asset>\n' if asset else '')
    out.append('<worldbody>\n<light pos="0 0 3" dir="0 0 -1" directional="true"/>\n')
    out.append(ground)
    out.append('<body name="base_link" pos="0 0 0.2">\n<freejoint name="base"/>\n')
    out.append(f'<inertial pos="{_vec(com)}" mass="{_n(m_b)}" diaginertia="{_n(ixx)} {_n(ixx)} {_n(izz)}"/>\n')
    out.append(f'<geom name="plate" type="cylinder" size="{_n(r)} {_n(plate_half)}" pos="0 0 {_n(plate_z)}" '
               f'{fr} rgba="0.9 0.55 0.1 1"/>\n')
    colliders.append(('base_link', 'plate', link_bits))
    belly = [(0.0, 0.0)] + [(0.75 * h[0], 0.75 * h[1]) for h in model.hip_positions]
    for i, (bx, by) in enumerate(belly):
        out.append(f'<geom name="belly{i}" type="sphere" size="0.01" pos="{_n(bx)} {_n(by)} {_n(-p.belly_height + 0.01)}" '
                   f'mass="0" {fr} rgba="0 0 0 0"/>\n')
        colliders.append(('base_link', f'belly{i}', belly_bits))
    out.append('<site name="imu" pos="0 0 0" size="0.005"/>\n')
    for k, hip in enumerate(model.hip_positions):
        out.append(f'<geom name="leg{k + 1}_hip_servo" type="sphere" size="0.012" pos="{_vec(hip)}" '
                   f'mass="0" {_NO_BITS} rgba="0.2 0.2 0.2 1"/>\n')
    m_link = (p.servo_mass + p.link_mass, p.servo_mass + p.link_mass, p.link_mass)
    com_x = (lengths[0] * 0.8, lengths[1] * 0.85, lengths[2] * 0.5)   # the next servo sits near the link's end
    for leg in LEGS:
        origins = joint_origins(leg, model)
        close = []
        for i, joint in enumerate(JOINTS):
            name = f'leg{leg}_{joint}'
            link = ('coxa', 'femur', 'tibia')[i]
            lim = model.joint_limits[i]
            hard = max(abs(lim.lower), abs(lim.upper)) + 0.5     # mechanical stop beyond Table 1
            out.append(f'<body name="leg{leg}_{link}" {_frame(origins[i])}>\n')
            out.append(f'<joint name="{name}" type="hinge" axis="0 0 1" range="{_n(-hard)} {_n(hard)}" '
                       f'armature="{_n(p.armature)}" frictionloss="0" '
                       f'damping="{_n(p.emf_damping)}"/>\n')
            if p.backlash > 0:
                out.append(f'<joint name="{name}_play" type="hinge" axis="0 0 1" '
                           f'range="{_n(-p.backlash / 2)} {_n(p.backlash / 2)}" armature="2e-4" damping="0.002"/>\n')
            if i == 2 and p.ankle_stiffness > 0:
                out.append(f'<joint name="leg{leg}_ankle_flex" type="hinge" axis="0 0 1" '
                           f'stiffness="{_n(p.ankle_stiffness)}" damping="0.05" armature="5e-4" range="-0.3 0.3"/>\n')
            L = lengths[i]
            mass = m_link[i]
            inertia = max(mass * L * L / 12, 1e-7)
            out.append(f'<inertial pos="{_n(com_x[i])} 0 0" mass="{_n(mass)}" '
                       f'diaginertia="{_n(1e-6)} {_n(inertia)} {_n(inertia)}"/>\n')
            end = L - p.foot_radius if i == 2 else L
            out.append(f'<geom name="leg{leg}_{link}" type="capsule" fromto="0 0 0 {_n(end)} 0 0" size="{_n(rad * 0.75)}" '
                       f'mass="0" {fr if i > 0 else _NO_BITS} rgba="0.25 0.25 0.25 1"/>\n')
            if i > 0:                                   # the coxa link never meets the ground
                colliders.append((f'leg{leg}_{link}', f'leg{leg}_{link}', link_bits))
            close.append('</body>\n')
        fr_foot = p.foot_radius
        out.append(f'<geom name="leg{leg}_foot" type="sphere" size="{_n(fr_foot)}" pos="{_n(lengths[2] - fr_foot)} 0 0" '
                   f'mass="0" {fr} rgba="0.8 0.1 0.1 1"/>\n')
        colliders.append((f'leg{leg}_tibia', f'leg{leg}_foot', foot_bits))
        out.append(f'<site name="leg{leg}_foot" pos="{_n(lengths[2])} 0 0" size="0.003"/>\n')
        out.append(f'<site name="leg{leg}_touch" type="sphere" pos="{_n(lengths[2] - fr_foot)} 0 0" '
                   f'size="{_n(fr_foot * 1.6)}" rgba="0 0 0 0"/>\n')
        out.extend(close)
    out.append('</body>\n</worldbody>\n')
    out.append(_contact_pairs(colliders, grounds, p.friction))
    out.append('<actuator>\n')
    for name in JOINT_NAMES:
        out.append(f'<position name="{name}" joint="{name}" kp="{_n(p.servo_kp)}" kv="{_n(p.servo_kv)}" '
                   f'forcerange="{_n(-p.stall_torque)} {_n(p.stall_torque)}"/>\n')
    out.append('</actuator>\n<sensor>\n<gyro name="gyro" site="imu"/>\n'
               '<accelerometer name="accelerometer" site="imu"/>\n')
    for leg in LEGS:
        out.append(f'<touch name="leg{leg}_touch" site="leg{leg}_touch"/>\n')
    out.append('</sensor>\n</mujoco>\n')
    return ''.join(out), data


_MODEL_CACHE: dict[tuple, mujoco.MjModel] = {}


def compile_model(params: MujocoParams, terrain: Terrain, model: RobotModel = TIGERBUG) -> mujoco.MjModel:
    """Compiled MjModel (cached per parameters and terrain; callers get their own copy)."""
    key = (params, terrain, id(model))
    base = _MODEL_CACHE.get(key)
    if base is None:
        xml, data = mjcf(params, terrain, model)
        base = compile_xml(xml, f'parameters: {asdict(params)}, terrain: {terrain.describe()}')
        if data is not None:
            base.hfield_data[:] = data.reshape(-1)
        if len(_MODEL_CACHE) > 16:
            _MODEL_CACHE.clear()
        _MODEL_CACHE[key] = base
    return _copy_model(base)


def compile_xml(xml: str, context: str) -> mujoco.MjModel:
    """MuJoCo's compile of ``xml``; a refusal is a PhysicsError with MuJoCo's reason and ``context``."""
    try:
        return mujoco.MjModel.from_xml_string(xml)
    except ValueError as exc:
        raise PhysicsError(f'MuJoCo refused the generated model ({exc}); {context}') from None


def _copy_model(m: mujoco.MjModel) -> mujoco.MjModel:
    return copy.copy(m)


# ---------------------------------------------------------------------------- the body
class MujocoBody:
    """The MuJoCo backend of ``tigerbug.sim.Body`` (see the module docstring).

    Keyword options: every ``MujocoParams`` field (e.g. ``friction=0.05``, ``backlash=0.01``), or
    ``params=MujocoParams(...)``; ``terrain`` a Terrain (or preset name / YAML path); ``seed``
    fills in a random terrain's missing seed.
    """
    physics = 'mujoco'

    def __init__(self, terrain: Terrain | str = 'flat', seed: int = 0, model: RobotModel = TIGERBUG,
                 params: MujocoParams | None = None, **options):
        unknown = [k for k in options if k not in PARAM_NAMES]
        if unknown:
            raise TypeError(f'MujocoBody: unknown option(s) {", ".join(unknown)} (known: '
                            f'{", ".join(PARAM_NAMES)}, params, terrain, seed)')
        if 'com' in options:
            options['com'] = tuple(float(v) for v in options['com'])
        self.params = replace(params or MujocoParams(), **options)
        self._terrain = load_terrain(terrain).with_seed(seed)
        self.model = model
        self.m = compile_model(self.params, self._terrain, model)
        self.d = mujoco.MjData(self.m)
        m = self.m
        jid = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_JOINT, n) for n in JOINT_NAMES]
        self._qadr = np.array([m.jnt_qposadr[j] for j in jid])
        self._dadr = np.array([m.jnt_dofadr[j] for j in jid])
        # the base's position or velocity and the joints' in one read each (SimState's views)
        self._pos_angles = np.concatenate([np.arange(3), self._qadr])
        self._vel_rates = np.concatenate([np.arange(3), self._dadr])
        self._base = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, 'base_link')
        self._feet = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_SITE, f'leg{k}_foot') for k in LEGS])
        foot_geoms = [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f'leg{k}_foot') for k in LEGS]
        self._foot_geoms = np.array(foot_geoms)
        self._belly_geoms = np.array([mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, 'plate')]
                                     + [mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_GEOM, f'belly{i}') for i in range(7)])
        # views into MjData, made once (each attribute access builds a new array object); MjData
        # keeps its buffers for its lifetime (mj_copyData copies into them)
        d = self.d
        self._qpos, self._qvel, self._sensordata = d.qpos, d.qvel, d.sensordata
        self._site_xpos, self._xmat, self._subtree_com = d.site_xpos, d.xmat, d.subtree_com
        self._actuator_force, self._ctrl, self._warnings = d.actuator_force, d.ctrl, d.warning.number
        self._base_xmat = d.xmat[self._base].reshape(3, 3)             # views of the base's rows
        self._base_com = d.subtree_com[self._base]
        self._opt = m.opt
        sadr = m.sensor_adr
        self._gyro = slice(sadr[0], sadr[0] + 3)
        self._acc = slice(sadr[1], sadr[1] + 3)
        self._touch = _index([sadr[2 + k] for k in range(LEG_COUNT)])     # a slice: a view
        # the touch sensors' values picked from a list of all (``_reading``: one numpy call where
        # a view, a comparison and a copy were three); the foot sites' rows: a strided slice (a view)
        self._touch_of = _picker(self._touch)
        self._feet_at = _index(self._feet)
        diverged = self._warnings[_DIVERGED_IDX]
        self._diverged = diverged if isinstance(_DIVERGED_IDX, slice) else None     # a view, or read each time
        self._kp, self._kv = self.params.servo_kp, self.params.servo_kv
        # per-step constants (read once: attribute lookups on MjModel and the params each step
        # are a tenth of the Python around mj_step)
        self._h = float(m.opt.timestep)
        self._chunk_steps = max(1, int(round(FALL_WATCH_S / self._h)))
        self._threshold = self.params.contact_threshold
        self._slip_tolerance = self.params.slip_tolerance
        self._fall_angle = self.params.fall_angle
        self._tipover_s = self.params.tipover_s
        self._tilt = self._terrain.rotation
        self._normal = self._tilt[:, 2].copy()
        self._normal_row = self._normal[None, :]
        self._level = bool(np.array_equal(self._normal, (0.0, 0.0, 1.0)))      # an untilted terrain
        self._belly_ids = frozenset(int(g) for g in self._belly_geoms)
        self._powered = np.zeros(3 * LEG_COUNT, dtype=bool)
        self._set_power(np.zeros(3 * LEG_COUNT, dtype=bool))
        self.reset()

    # ---- Body protocol ----
    @property
    def terrain(self) -> Terrain:
        return self._terrain

    def reset(self, x: float = 0.0, y: float = 0.0, yaw: float = 0.0) -> None:
        """The body at rest at terrain-plane (x, y) heading ``yaw``: legs at the servo centres with
        the feet on the ground, servos relaxed (it sinks onto its belly unless a pose comes)."""
        m, d = self.m, self.d
        mujoco.mj_resetData(m, d)
        rot = self._tilt @ rotation_rpy(0.0, 0.0, yaw)
        feet = foot_positions(STANDING_ANGLES, self.model) @ rot.T            # relative to base origin
        origin_xy = np.array([x, y])
        # base height in the terrain frame so that the highest ground under a foot meets that foot
        local_feet = feet @ self._tilt                                       # in the terrain frame
        fx = origin_xy[0] + local_feet[:, 0]
        fy = origin_xy[1] + local_feet[:, 1]
        ground = self._terrain.elevation(fx, fy)
        z = float(np.max(ground - local_feet[:, 2] + self.params.foot_radius * 0.0))
        pos = self._tilt @ np.array([x, y, z + 1e-4])
        d.qpos[0:3] = pos
        q = _quat(rot)
        d.qpos[3:7] = q
        d.qpos[self._qadr] = STANDING_ANGLES.reshape(-1)
        d.ctrl[:] = STANDING_ANGLES.reshape(-1)
        self._set_power(np.zeros(3 * LEG_COUNT, dtype=bool))
        mujoco.mj_forward(m, d)
        self._carry = 0.0
        self.time = 0.0
        self.falls = 0
        self._falling = False
        self.tipovers = 0
        self._episode_since = math.inf          # a fall episode began (inf: none)
        self._tipped_over = False               # down on the plate, upset or not recovered
        self.slip_total = np.zeros(LEG_COUNT)
        self._stable_R = self._rotation()
        self._stood = False
        self._support_since = math.inf
        self._last_contact = [False] * LEG_COUNT
        feet = self._feet_world()
        self._last_feet = feet.tolist() if self._level else feet       # what _slide compares with
        self._commanded = np.full(3 * LEG_COUNT, math.nan)
        self.state = self._make_state(np.zeros(LEG_COUNT), False, math.nan)

    def step(self, angles, dt: float) -> SimState:
        q = np.asarray(angles, dtype=float).reshape(-1)
        if q.shape != (3 * LEG_COUNT,):
            raise ValueError(f'angles: expected 18 joint angles, got shape {np.shape(angles)}')
        if not dt > 0 or not math.isfinite(dt):
            raise ValueError(f'dt: must be a positive number of seconds, got {dt!r}')
        ctrl = self._ctrl
        if math.isfinite(sum(q.tolist())):      # every servo driven, the common case (a NaN or inf
            if not self._all_powered:           # anywhere makes the sum non-finite; an overflow
                self._set_power(np.ones(3 * LEG_COUNT, dtype=bool))     # takes the general way)
            ctrl[:] = q
        else:
            powered = np.isfinite(q)
            if not np.array_equal(powered, self._powered):
                self._set_power(powered)
            ctrl[:] = np.where(powered, q, ctrl)
        self._commanded = q.copy()
        h = self._h
        steps = int((dt + self._carry) / h + 1e-9)
        self._carry = dt + self._carry - steps * h
        self.time += dt
        # a long step (a starved timer) is watched in pieces of at most FALL_WATCH_S: a tip-over
        # that ends on other feet within one long step would otherwise pass unseen
        chunk = self._chunk_steps
        if steps <= chunk:
            if steps:
                self._advance(steps)
            return self._update(dt)
        fell = False
        slide = [0.0] * LEG_COUNT
        done = 0
        # each chunk's state is read as it ends and watched after the last (the watches in their
        # order: the same bookkeeping; run back to back, their code is not evicted by mj_step)
        readings = []
        try:
            while True:
                n = min(chunk, steps - done)
                self._advance(n)
                done += n
                if done >= steps:
                    break
                readings.append(self._reading())
        finally:                                    # (a PhysicsError: the chunks before it watched)
            for reading in readings:
                watched = self._watch(reading, False)       # a chunk's falls and slip; no SimState
                fell |= watched[0]
                slide = [a + b for a, b in zip(slide, watched[1])]
        return self._update(n * h, fell, slide)       # the last chunk's state, the step's falls and slip

    def snapshot(self) -> MujocoSnapshot:
        """Everything a later ``restore`` needs to continue exactly from here (the whole MjData,
        the servos' power and the fall/slip bookkeeping): the same angles after ``restore`` give
        the same trajectory bit for bit as they would have now."""
        data = mujoco.MjData(self.m)
        mujoco.mj_copyData(data, self.m, self.d)
        return MujocoSnapshot(self, data, {k: _copied(getattr(self, k)) for k in _BOOKKEEPING})

    def restore(self, snapshot: MujocoSnapshot) -> None:
        """Back to a ``snapshot`` of this body (a PhysicsError for another body's)."""
        if not isinstance(snapshot, MujocoSnapshot) or snapshot.owner is not self:
            raise PhysicsError('restore: the snapshot was not taken of this body')
        mujoco.mj_copyData(self.d, self.m, snapshot.data)
        self._set_power(snapshot.bookkeeping['_powered'])
        for k, v in snapshot.bookkeeping.items():
            setattr(self, k, _copied(v))

    # ---- internals ----
    def _advance(self, n: int) -> None:
        """``n`` physics steps; the sensors only in the last (the state the caller reads)."""
        m, d = self.m, self.d
        if n > 1:
            opt = self._opt
            flags = opt.disableflags
            opt.disableflags = flags | _NO_SENSOR
            try:
                mujoco.mj_step(m, d, nstep=n - 1)
            finally:
                opt.disableflags = flags
        mujoco.mj_step(m, d)
        self._check()

    def _set_power(self, powered: np.ndarray) -> None:
        """Powered servos: position control with back-EMF damping; relaxed: limp (gear friction)."""
        m = self.m
        p = self.params
        self._powered = powered.copy()
        m.actuator_gainprm[:, 0] = np.where(powered, self._kp, 0.0)
        m.actuator_biasprm[:, 1] = np.where(powered, -self._kp, 0.0)
        m.actuator_biasprm[:, 2] = np.where(powered, -self._kv, 0.0)
        m.dof_damping[self._dadr] = np.where(powered, p.emf_damping, p.limp_damping)
        # gear friction matters where nothing drives the joint; a powered servo's loop absorbs it
        # (and 18 friction rows fewer in the constraint solver is 15 % of the step)
        m.dof_frictionloss[self._dadr] = np.where(powered, 0.0, p.gear_friction)
        self._legs_powered = np.asarray(self._powered.reshape(LEG_COUNT, 3).all(axis=1))
        self._any_powered = bool(self._powered.any())
        self._all_powered = bool(self._powered.all())

    def _check(self) -> None:
        # (a sum of finite positions is finite; a NaN or inf anywhere makes it non-finite; an
        # overflow of the sum only sends it to the exact test below. Python's sum and any on the
        # lists: numpy's reductions cost more than the whole list for these few values)
        diverged = self._diverged if self._diverged is not None else self._warnings[_DIVERGED_IDX]
        if math.isfinite(sum(self._qpos.tolist())) and not any(diverged.tolist()):
            return
        d = self.d
        bad = [mujoco.mjtWarning(i).name for i in _DIVERGED if d.warning[i].number > 0]
        if bad or not np.isfinite(d.qpos).all():
            raise PhysicsError(
                f'the MuJoCo simulation became unstable at t={self.time:.3f} s ({", ".join(bad) or "non-finite state"}'
                f'{": " + LAST_WARNING[0] if LAST_WARNING[0] else ""}); '
                f'check timestep={self.params.timestep}, servo_kp={self.params.servo_kp}, '
                f'servo_kv={self.params.servo_kv}, armature={self.params.armature}, '
                f'ankle_stiffness={self.params.ankle_stiffness}, backlash={self.params.backlash}')

    def _rotation(self) -> np.ndarray:
        return self._base_xmat.copy()

    def _feet_world(self) -> np.ndarray:
        return self.d.site_xpos[self._feet].copy()

    def _update(self, dt: float, fell_before: bool = False, slide_before: list[float] | None = None) -> SimState:
        """The state now; ``fell``/``slip`` include the earlier chunks' of the same step."""
        fell, slide, contact, contact_l, belly, margin, forces, feet, rot = self._watch(self._reading())
        if slide_before is not None:
            fell = fell_before | fell
            slide = [a + b for a, b in zip(slide_before, slide)]
        # one copy or read for several fields each (views of it)
        sensors = self._sensordata.copy()       # gyro, accelerometer, touch
        pos = self._qpos.take(self._pos_angles)     # the base's position, the joint angles
        vel = self._qvel.take(self._vel_rates)      # its linear velocity, the joints' velocities
        per_foot = np.array(slide + [f if c else 0.0 for f, c in zip(forces, contact_l)])
        self.state = SimState(
            self.time, pos[:3], rot, vel[:3], sensors[self._gyro],
            contact, belly, margin, per_foot[:LEG_COUNT], self.slip_total.copy(), fell,
            self.falls, self._legs_powered.copy(), feet, forces=per_foot[LEG_COUNT:],
            joint_angles=pos[3:], commanded=self._commanded, joint_velocities=vel[3:],
            joint_torques=self._actuator_force.copy(), specific_force=sensors[self._acc],
            tipovers=self.tipovers)
        return self.state

    def _reading(self) -> tuple:
        """What ``_watch`` reads of the state the physics is in now: the touch sensors' forces
        and the feet (lists), the centre of mass (a list), the attitude (a copy) and whether the
        plate touches."""
        return (self._touch_of(self._sensordata.tolist()), self._site_xpos[self._feet_at].tolist(),
                self._base_com.tolist(), self._base_xmat.copy(), self._plate_touches())

    def _watch(self, reading: tuple, full: bool = True) -> tuple:
        """The slip and fall bookkeeping of a state the physics was in (its ``_reading``, the
        watches in the order of the states): (fell, slide, contact, contact as a list, belly,
        margin, forces as a list, feet, rotation). ``full`` False (a chunk within a step, of which
        only the falls and slip count): (fell, slide) only, the margin's sign only, and ``belly``
        only where the fall check needs it. Python lists of six where numpy's per-call cost would
        be most of the time."""
        forces, feet_l, com, rot, plate = reading
        threshold = self._threshold
        contact_l = [f > threshold for f in forces]
        feet = np.array(feet_l) if full or not self._level else None     # (the array only where read)
        slide = self._slide(feet, feet_l, contact_l)
        if any(slide):
            self.slip_total += slide
        self._last_feet, self._last_contact = feet_l if self._level else feet, contact_l
        # static stability margin: centre of mass over the feet in contact (horizontal plane)
        # (not full: only its sign is read, ``float_points_shortfall``: the margin where it is
        # negative, 0 where it is not -- inside the polygon no distance is computed)
        points = {(p[0], p[1]) for p, c in zip(feet_l, contact_l) if c}
        margin = float_points_margin(points, com) if full else float_points_shortfall(points, com)
        fell = False
        in_contact = sum(contact_l)
        on_feet = margin >= 0.0 and in_contact >= 3     # the feet in contact hold the centre of mass
        # (not full: where ``belly`` is left None the two tests below that read it are False
        # whatever it is: feet in contact, and not a standing support)
        episode = self._episode_since < math.inf
        belly = plate if full or episode or not in_contact or on_feet else None
        if not self._any_powered or (belly and not in_contact):
            self._stood = False                      # lying or powered down: nothing to fall from
            self._support_since = math.inf
        elif on_feet and not belly:
            # standing on its feet: the attitude to keep; it has stood once that lasted STOOD_S
            self._support_since = min(self._support_since, self.time)
            self._stood |= self.time - self._support_since >= STOOD_S
            self._stable_R = rot
        elif not self._stood:
            self._support_since = math.inf
        else:
            tipped = _tilt_between(self._stable_R, rot) > self._fall_angle
            upset = rot[2, 2] < 0.5                  # tilted more than 60 deg
            fell = (tipped and margin < 0.0) or upset
        if fell and not self._falling:
            self.falls += 1
        self._watch_tipover(fell, bool(belly), on_feet and not belly, rot)
        if not fell and self._falling and margin >= 0.0:
            self._stable_R = rot
        self._falling = fell
        if not full:
            return fell, slide
        return fell, slide, np.array(contact_l), contact_l, belly, margin, forces, feet, rot

    def _slide(self, feet: np.ndarray | None, feet_l: list, contact_l: list) -> list[float]:
        """Slip: how far each foot in contact at the last watch and now slid along the ground
        since (0 where it did not touch both times or moved no more than the slip tolerance)."""
        tol = self._slip_tolerance
        last, last_contact = self._last_feet, self._last_contact
        if not self._level:
            assert feet is not None
            moved = feet - last
            moved -= (moved @ self._normal)[:, None] * self._normal_row     # np.outer's arithmetic
            dist = np.sqrt(np.einsum('ij,ij->i', moved, moved)).tolist()
            return [x if c and c0 and x > tol else 0.0 for x, c, c0 in zip(dist, contact_l, last_contact)]
        # the normal is z: the slide is dropping z (einsum's sum above, (dx^2 + 0) + dy^2, bit for bit)
        out = []
        for p, p0, c, c0 in zip(feet_l, last, contact_l, last_contact):
            x = 0.0
            if c and c0:
                dx, dy = p[0] - p0[0], p[1] - p0[1]
                x = math.sqrt(dx * dx + dy * dy)
            out.append(x if x > tol else 0.0)
        return out

    def _watch_tipover(self, fell: bool, belly: bool, standing: bool, rot: np.ndarray) -> None:
        """The tip-over rule (module docstring): the body down on its plate after it stood, upset,
        or a fall not followed by a moment of support within ``tipover_s``; each time the body
        comes to be so counts once in ``tipovers``."""
        if fell and self._episode_since == math.inf:
            self._episode_since = self.time
        if standing or not self._any_powered:
            self._episode_since = math.inf
        tipped = self._any_powered and (rot[2, 2] < 0.5 or (belly and self._stood)
                                        or self.time - self._episode_since > self._tipover_s)
        if tipped and not self._tipped_over:
            self.tipovers += 1
        self._tipped_over = tipped

    def _make_state(self, slide, fell, margin) -> SimState:
        d = self.d
        forces = d.sensordata[self._touch].copy()
        contact = forces > self.params.contact_threshold
        self.state = SimState(
            self.time, d.qpos[0:3].copy(), self._rotation(), d.qvel[0:3].copy(),
            d.sensordata[self._gyro].copy(), contact, self._plate_touches(), margin,
            np.asarray(slide, dtype=float), self.slip_total.copy(), bool(fell), self.falls,
            np.asarray(self._powered.reshape(LEG_COUNT, 3).all(axis=1)), self._feet_world(),
            forces=np.where(contact, forces, 0.0), joint_angles=d.qpos[self._qadr],
            commanded=self._commanded.copy(), joint_velocities=d.qvel[self._dadr],
            joint_torques=d.actuator_force.copy(), specific_force=d.sensordata[self._acc].copy(),
            tipovers=self.tipovers)
        return self.state

    def _plate_touches(self) -> bool:
        # (the contacts' geom pairs, none where there is no contact; two attribute reads fewer than
        # asking ncon first and flattening them)
        return not self._belly_ids.isdisjoint(chain.from_iterable(self.d.contact.geom.tolist()))

    # ---- for tests and tools ----
    def foot_sites(self, angles) -> np.ndarray:
        """Foot tips (6, 3) in base_link from the MJCF's kinematic tree at ``angles`` (compliance
        and play joints at rest): what the test against ``foot_positions`` compares."""
        m = self.m
        d = mujoco.MjData(m)
        d.qpos[0:3] = 0.0
        d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
        d.qpos[self._qadr] = np.asarray(angles, dtype=float).reshape(-1)
        mujoco.mj_kinematics(m, d)
        return d.site_xpos[self._feet].copy()


#: MujocoBody's attributes besides MjData that a snapshot keeps
_BOOKKEEPING = ('_powered', '_carry', 'time', 'falls', '_falling', 'tipovers', '_episode_since', '_tipped_over', 'slip_total', '_stable_R', '_stood',
                '_support_since', '_last_contact', '_last_feet', '_commanded', 'state')


@dataclass(frozen=True, eq=False)
class MujocoSnapshot:
    """``MujocoBody.snapshot()``: a copy of the body's MjData and bookkeeping (opaque)."""
    owner: MujocoBody
    data: mujoco.MjData
    bookkeeping: dict


def _copied(v):
    """A copy of a snapshot's array or state (what a caller of ``step`` is handed may be kept)."""
    if isinstance(v, SimState):
        return copy.deepcopy(v)
    return v.copy() if isinstance(v, np.ndarray) else v


def _picker(index: slice | np.ndarray) -> Callable[[list], list]:
    """The rows ``index`` (``_index``'s) of a list: a slice of it, or the rows one by one."""
    if isinstance(index, slice):
        return itemgetter(index)
    rows = [int(i) for i in index]
    return lambda values: [values[i] for i in rows]


def _index(ids) -> slice | np.ndarray:
    """Indices as a slice where they are evenly spaced, ascending (a slice reads a view, no copy),
    else an array."""
    ids = [int(i) for i in ids]
    step = ids[1] - ids[0] if len(ids) > 1 else 1
    if step > 0 and ids == list(range(ids[0], ids[0] + step * len(ids), step)):
        return slice(ids[0], ids[0] + step * (len(ids) - 1) + 1, step if step > 1 else None)
    return np.array(ids)


def _tilt_between(r0: np.ndarray, r1: np.ndarray) -> float:
    """Angle (rad) between the up axes (body z) of the attitudes ``r0`` and ``r1``: a tilt; a
    rotation about the vertical is none."""
    (_, _, a0), (_, _, a1), (_, _, a2) = r0.tolist()
    (_, _, b0), (_, _, b1), (_, _, b2) = r1.tolist()
    # (the dot product of the third columns in plain floats: numpy's, term by term in order; tested)
    return math.acos(max(-1.0, min(1.0, a0 * b0 + a1 * b1 + a2 * b2)))

