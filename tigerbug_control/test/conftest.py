"""Fixtures of the tigerbug_control tests: a leased ROS domain and probe (tigerbug_testing), and
``gait_controller``: start the real node exactly as `ros2 run` does and read what it publishes.

What the node's joint targets do to the feet is read back through the forward kinematics
(tigerbug.kinematics.foot_positions, Eq. A2) of the published joint_targets, paired by header
stamp with the gait_state of the same cycle.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
import pytest

from tigerbug.kinematics import foot_positions
from tigerbug.model import JOINT_NAMES
from tigerbug_testing import NodeProcess, ros_domain, ros_probe  # noqa: F401

GROUND = -0.106
AIR = 1e-6                                  # m above the ground: a foot counts as in the air
NEIGHBOURS = [(k, (k + 1) % 6) for k in range(6)]
SERVO_SPEED = math.radians(545.5)           # RS-1270 at 7.4 V (thesis 2.2.2), rad/s


@dataclass
class Sample:
    t: float                    # header stamp, s
    q: np.ndarray               # (6, 3) joint targets
    feet: np.ndarray            # (6, 3) FK of q, base_link
    modes: np.ndarray           # (6,) from gait_state
    state: str
    gait: str
    v: tuple                    # vx, vy, wz from gait_state
    pattern: str
    margin: float


def _stamp(h) -> float:
    return h.stamp.sec + h.stamp.nanosec * 1e-9


class GaitNode:
    """The running node, the probe's view of it and helpers to drive it."""

    def __init__(self, probe, proc):
        from geometry_msgs.msg import Twist
        self.probe, self.proc = probe, proc
        self.joints = probe.received['joint_targets']
        self.states = probe.received['gait_state']
        self._twist = None
        self._Twist = Twist

    def publisher(self, msg_type=None):
        if msg_type is None and self._twist is None:
            self._twist = self.probe.publisher(self._Twist, 'cmd_vel')
        return self._twist if msg_type is None else self.probe.publisher(msg_type, 'cmd_vel')

    def drive(self, vx=0.0, vy=0.0, wz=0.0, seconds=1.0, rate=20.0, pub=None, make=None):
        """Publish cmd_vel at ``rate`` for ``seconds`` (spinning the probe meanwhile); returns
        the wall-clock time (as in header stamps) of the last message published."""
        pub = pub or self.publisher()
        end = time.monotonic() + seconds
        last = time.time()
        while time.monotonic() < end:
            if make is not None:
                msg = make(vx, vy, wz)
            else:
                msg = self._Twist()
                msg.linear.x, msg.linear.y, msg.angular.z = float(vx), float(vy), float(wz)
            last = time.time()
            pub.publish(msg)
            self.probe.spin_for(1.0 / rate)
        return last

    def wait_state(self, state, timeout=30.0):
        ok = self.probe.wait_for(lambda: self.states and self.states[-1].state == state, timeout)
        assert ok, f'never {state!r} (last {self.states[-1].state if self.states else None}); ' \
                   f'output:\n{self.proc.output}'

    def call(self, srv_type, name, **fields):
        req = srv_type.Request()
        for k, v in fields.items():
            setattr(req, k, v)
        return self.probe.call(srv_type, name, req, timeout=20.0)

    def samples(self, since: float = -math.inf, until: float = math.inf) -> list[Sample]:
        """joint_targets paired with the gait_state of the same cycle, in stamp order."""
        by_stamp = {_stamp(m.header): m for m in list(self.states)}
        out = []
        for js in list(self.joints):
            t = _stamp(js.header)
            gs = by_stamp.get(t)
            if gs is None or not since <= t <= until:
                continue
            assert list(js.name) == list(JOINT_NAMES)
            q = np.array(js.position, dtype=float).reshape(6, 3)
            out.append(Sample(t, q, foot_positions(q), np.array(gs.leg_mode, dtype=np.uint8), gs.state, gs.gait,
                              (gs.vx, gs.vy, gs.wz), gs.pattern, gs.stability_margin))
        return sorted(out, key=lambda s: s.t)


@pytest.fixture
def gait_controller(ros_probe, ros_domain):
    """``start(*params, stand=True)``: run gait_controller with ``-p`` params; wait until standing."""
    from diagnostic_msgs.msg import DiagnosticArray
    from sensor_msgs.msg import JointState
    from tigerbug_msgs.msg import GaitState
    ros_probe.subscribe(JointState, 'joint_targets', 1000)
    ros_probe.subscribe(GaitState, 'gait_state', 1000)
    ros_probe.subscribe(DiagnosticArray, 'diagnostics', 100)
    procs = []

    def start(*params, stand=True, defaults=('stand_time:=0.6', 'startup_hold:=0.2')):
        args = ['--ros-args']
        for p in (*defaults, *params):
            args += ['-p', p]
        proc = NodeProcess.ros_run('tigerbug_control', 'gait_controller', args, env=ros_domain.env())
        procs.append(proc)
        node = GaitNode(ros_probe, proc)
        if stand:
            node.wait_state('standing', timeout=60.0)
        return node

    yield start
    for proc in procs:
        code = proc.stop()
        assert code == 0, f'gait_controller exit code {code}:\n{proc.output}'
        assert 'Traceback' not in proc.output, proc.output


# ---- checks on what the feet did ----
def consecutive(samples, period):
    """Pairs of samples one control period apart."""
    return [(a, b) for a, b in zip(samples, samples[1:]) if abs((b.t - a.t) - period) < 0.4 * period]


def rigid_fit(p, p2):
    """Planar rigid motion p2 = R(phi) p + c of >= 2 points: (phi, c, residual)."""
    a, b = p[:, :2], p2[:, :2]
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    h = (a - ca).T @ (b - cb)
    phi = math.atan2(h[0, 1] - h[1, 0], h[0, 0] + h[1, 1])
    r = np.array([[math.cos(phi), -math.sin(phi)], [math.sin(phi), math.cos(phi)]])
    c = cb - r @ ca
    res = float(np.abs(a @ r.T + c - b).max())
    return phi, c, res


def check_walk(samples, period, ground=GROUND):
    """The invariants of a correct fixed gait in every published cycle; returns the body
    motion (dx, dy, dyaw per cycle) measured from the stance feet of each consecutive pair."""
    assert samples, 'no samples'
    motions = []
    for s in samples:
        on = s.feet[:, 2] <= ground + AIR                                    # on the ground
        assert np.all(s.feet[:, 2] >= ground - AIR)                         # nothing below it
        air = ~on
        assert np.all(s.modes[air] == 1), (s.t, s.modes, s.feet[:, 2])      # in the air = SWING
        assert np.count_nonzero(on) >= 3 and np.count_nonzero(s.modes == 0) >= 3
        for a, b in NEIGHBOURS:
            assert not (air[a] and air[b]), f'neighbours {a + 1} and {b + 1} in the air at {s.t}'
            assert not (s.modes[a] and s.modes[b]), f'neighbours {a + 1} and {b + 1} in swing at {s.t}'
        assert s.margin > 0.0
    for a, b in consecutive(samples, period):
        assert np.abs(b.q - a.q).max() <= SERVO_SPEED * period + 1e-9, 'a joint jumps'
        both = (a.modes == 0) & (b.modes == 0) & (a.feet[:, 2] <= ground + AIR) & (b.feet[:, 2] <= ground + AIR)
        if np.count_nonzero(both) >= 2:
            phi, c, res = rigid_fit(a.feet[both], b.feet[both])
            assert res < 1e-6, f'stance feet not rigid: {res}'
            # the feet make p' = Rz(-dyaw)(p - d): the body moved d, dyaw
            dyaw = -phi
            d = -np.array([[math.cos(dyaw), -math.sin(dyaw)], [math.sin(dyaw), math.cos(dyaw)]]) @ c
            motions.append((b.t, d[0], d[1], dyaw, b.v))
    return motions


def lift_order(samples):
    """Legs (1-based) in the order they lift off."""
    order = []
    for a, b in zip(samples, samples[1:]):
        for k in np.flatnonzero((a.modes == 0) & (b.modes == 1)):
            order.append(int(k) + 1)
    return order


@pytest.fixture
def gait_checks():
    """The checks above, for test modules (a test cannot import a conftest by name safely:
    every package's test directory has one)."""
    from types import SimpleNamespace
    return SimpleNamespace(check_walk=check_walk, lift_order=lift_order, consecutive=consecutive,
                           rigid_fit=rigid_fit, GROUND=GROUND, AIR=AIR, SERVO_SPEED=SERVO_SPEED)
