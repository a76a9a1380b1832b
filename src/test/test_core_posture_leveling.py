"""Posture leveling core (6.1.3): converges, rate limited, clamped to the legs' reach; closed loop
with the virtual body on a tilted ground."""
import math

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import STANDING_ANGLES, TIGERBUG
from tigerbug.posture import LowPass, PostureController, PostureParams, Reach
from tigerbug.sim import Ground, VirtualBody

DT = 0.02
HOME = foot_positions(STANDING_ANGLES)


def closed_loop(slope_roll, slope_pitch, seconds=8.0, params=None, noise=0.0, command=BodyPose(),
                seed=1):
    """Posture controller -> IK of the home stance -> virtual body on the slope -> inclinometer."""
    rng = np.random.default_rng(seed)
    pc = PostureController(params or PostureParams())
    pc.set_command(command)
    body = VirtualBody(ground=Ground(slope_roll, slope_pitch))
    state = body.step(STANDING_ANGLES, DT)
    log = []
    for _ in range(int(seconds / DT)):
        roll, pitch = state.attitude
        pc.update_attitude(roll + rng.normal(0, noise) if noise else roll,
                           pitch + rng.normal(0, noise) if noise else pitch, DT)
        out = pc.step(DT)
        ik = inverse_kinematics(out.pose.feet_in_body(HOME))
        assert TIGERBUG.within_limits(ik.angles).all()
        state = body.step(ik.angles, DT)
        log.append((out, state))
    return log


@pytest.mark.parametrize('slope', [(0.0, math.radians(10)), (math.radians(10), 0.0),
                                   (math.radians(-7), math.radians(7))])
def test_levels_the_body_on_a_10_degree_slope(slope):
    log = closed_loop(*slope)
    tilt = [math.degrees(math.hypot(*s.attitude)) for _, s in log]
    settled = int(4.0 / DT)
    assert max(tilt[settled:]) < 1.0                 # within 1 degree of level, and it stays
    assert tilt[-1] < 0.05
    assert not any(o.limited for o, _ in log)
    assert all(s.falls == 0 for _, s in log)


def test_leveling_off_leaves_the_body_on_the_slope():
    log = closed_loop(0.0, math.radians(10), seconds=3.0, params=PostureParams(leveling=False))
    assert all(math.degrees(math.hypot(*s.attitude)) == pytest.approx(10.0, abs=1e-6) for _, s in log)


def test_steeper_slope_levels_as_far_as_the_legs_reach():
    log = closed_loop(0.0, math.radians(18), seconds=8.0)
    out, s = log[-1]
    assert out.limited
    tilt = math.degrees(math.hypot(*s.attitude))
    assert 3.0 < tilt < 10.0                          # levelled part of the way
    reach = Reach(margin=PostureParams().reach_margin)
    assert all(reach.ok(o.pose) for o, _ in log)      # never past the reach (within limits above)
    assert abs(out.correction[1]) < math.radians(18)  # no wind-up beyond what it reached
    assert abs(out.correction[1] - out.pose.pitch) < 1e-12


def test_rate_limited_and_smooth_against_noise():
    params = PostureParams(max_rate=0.1)
    log = closed_loop(math.radians(10), 0.0, seconds=6.0, params=params, noise=math.radians(0.5))
    poses = np.array([[o.pose.roll, o.pose.pitch] for o, _ in log])
    steps = np.abs(np.diff(poses, axis=0))
    assert steps.max() <= params.max_rate * DT + 1e-12
    # the first second is rate limited: a straight ramp
    assert poses[int(1.0 / DT), 0] == pytest.approx(-0.1 * (1.0 + DT), abs=1e-9)
    # settled despite 0.5 deg of noise per reading: the body stays within 1 deg
    tilt = [math.degrees(math.hypot(*s.attitude)) for _, s in log[int(4.0 / DT):]]
    assert max(tilt) < 1.0


def test_operator_offset_is_relative_to_level():
    cmd = BodyPose(z=0.01, roll=math.radians(3), yaw=0.1)
    log = closed_loop(0.0, math.radians(8), seconds=6.0, command=cmd)
    out, s = log[-1]
    roll, pitch = s.attitude
    assert math.degrees(roll) == pytest.approx(3.0, abs=0.1)
    assert math.degrees(pitch) == pytest.approx(0.0, abs=0.1)
    assert out.pose.z == pytest.approx(0.01) and out.pose.yaw == pytest.approx(0.1)


def test_clamps_an_operator_offset_out_of_reach():
    pc = PostureController()
    pc.set_command(BodyPose(z=-0.2))                  # 0.2 m down: the legs cannot
    for _ in range(300):
        out = pc.step(DT)
    assert pc.command_limited and -0.2 < out.pose.z < -0.01     # clamped before use (issue 18)
    assert Reach().ok(out.pose)
    assert pc.set_command(BodyPose(roll=math.nan)) is not None
    assert pc.update_attitude(math.nan, 0.0, DT) is not None


def test_no_fresh_attitude_holds_the_correction():
    pc = PostureController()
    pc.update_attitude(0.0, 0.1, DT)
    for _ in range(10 + int(PostureParams().imu_timeout / DT) + 1):
        pc.step(DT)                                   # integrates until the reading is too old
    held = pc.correction.copy()
    assert held[1] < 0
    for _ in range(100):                              # the inclinometer stays silent
        out = pc.step(DT)
    assert not out.imu_fresh
    np.testing.assert_allclose(pc.correction, held)


def test_low_pass():
    f = LowPass(0.2)
    f.update(0.0, 0.0)
    for _ in range(10):                               # 0.2 s = one time constant
        v = f.update(1.0, 0.02)
    assert float(v) == pytest.approx(1 - math.exp(-1), rel=1e-9)


def test_hold_keeps_the_correction_while_the_legs_cannot_pose():
    pc = PostureController()
    pc.update_attitude(0.0, 0.15, DT)
    for _ in range(20):
        out = pc.step(DT, hold=True)               # lying / rising: nothing to integrate
        pc.update_attitude(0.0, 0.15, DT)
    assert out.correction == (0.0, 0.0) and out.pose == BodyPose()
    out = pc.step(DT)
    assert out.correction[1] < 0.0
