"""Whatever it is told, the controller core only ever sends joint targets inside the Table 1
limits that put the feet exactly where it says (never an unreachable target), moves no joint
faster than the servos can, and keeps the robot statically stable (property tests)."""
import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait.base import STANCE, SWING
from tigerbug.kinematics import foot_positions
from tigerbug.model import TIGERBUG

DT = 1.0 / 50.0
SERVO_STEP = math.radians(545.5) * DT          # RS-1270 at 7.4 V, per 50 Hz cycle
NEIGHBOURS = [(k, (k + 1) % 6) for k in range(6)]

speeds = st.floats(-0.3, 0.3)
cmds = st.tuples(speeds, speeds, st.floats(-1.5, 1.5))
nasty = st.sampled_from([(math.nan, 0.0, 0.0), (math.inf, 0.0, 0.0), (0.0, -math.inf, 1.0), (50.0, -50.0, 50.0)])
poses = st.builds(BodyPose, st.floats(-0.05, 0.05), st.floats(-0.05, 0.05), st.floats(-0.05, 0.05),
                  st.floats(-0.4, 0.4), st.floats(-0.4, 0.4), st.floats(-0.5, 0.5))
actions = st.one_of(
    st.tuples(st.just('cmd'), cmds, st.integers(1, 60)),
    st.tuples(st.just('cmd'), nasty, st.integers(1, 5)),
    st.tuples(st.just('pose'), poses, st.integers(1, 60)),
    st.tuples(st.just('gait'), st.sampled_from(['tripod', 'ripple', 'wave']), st.integers(1, 30)),
    st.tuples(st.just('quiet'), st.none(), st.integers(1, 60)),       # no cmd_vel: the timeout
    st.tuples(st.just('home'), st.none(), st.integers(1, 40)),
    st.tuples(st.just('sit'), st.none(), st.integers(1, 80)),
    st.tuples(st.just('stand'), st.none(), st.integers(1, 80)),
)


@settings(max_examples=30, deadline=None)
@given(plan=st.lists(actions, min_size=1, max_size=8))
def test_any_command_sequence_is_safe(plan):
    c = Controller(ControllerConfig(stand_time=0.4))
    t = 0.0
    prev = c.tick(t)
    c.request_stand()
    cmd = None
    for kind, arg, n in [('stand', None, 25)] + plan:
        if kind == 'cmd':
            cmd = arg
        elif kind == 'quiet':
            cmd = None
        elif kind == 'pose':
            c.set_body_pose(arg)
        elif kind == 'gait':
            c.set_gait(arg)
        elif kind == 'home':
            c.request_home()
        elif kind == 'sit':
            c.request_sit()
        elif kind == 'stand':
            c.request_stand()
        for _ in range(n):
            t += DT
            if cmd is not None:
                c.set_cmd_vel(*cmd, t)
            out = c.tick(t)
            q = out.angles
            assert np.all(np.isfinite(q))
            assert np.all(TIGERBUG.within_limits(q))
            # the angles reach exactly the feet the controller meant (never a clamped target)
            np.testing.assert_allclose(foot_positions(q), out.feet_body, atol=1e-6)
            assert np.abs(q - prev.angles).max() <= SERVO_STEP
            air = out.modes == SWING
            assert not any(air[a] and air[b] for a, b in NEIGHBOURS)
            assert np.count_nonzero(out.modes == STANCE) >= 3
            assert out.stability_margin > 0.0
            v = out.velocity
            assert math.hypot(v[0], v[1]) <= c.config.max_linear_speed + 1e-9
            assert abs(v[2]) <= c.config.max_angular_speed + 1e-9
            prev = out
