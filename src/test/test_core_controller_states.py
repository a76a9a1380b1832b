"""The gait controller core: resting -> rising -> standing <-> walking -> sitting, command ramps,
cmd_vel timeout, homing, gait switches, configuration checks (no ROS)."""
import math
from dataclasses import replace

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig, validate_config
from tigerbug.gait.base import STANCE, SWING, GaitParams
from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import STANDING_ANGLES, TIGERBUG
from tigerbug.workspace import home_feet, resting_feet

RATE = 50.0
DT = 1.0 / RATE
#: RS-1270 servo: 545.5 deg/s at 7.4 V (thesis 2.2.2): the most a joint can move in one cycle.
SERVO_STEP = math.radians(545.5) * DT


class Run:
    """Drives a Controller with a simulated clock and records every output."""

    def __init__(self, **cfg):
        self.c = Controller(ControllerConfig(**cfg))
        self.t = 0.0
        self.outs = []

    def tick(self, n=1, cmd=None):
        for _ in range(n):
            if cmd is not None:
                self.c.set_cmd_vel(*cmd, self.t)
            self.outs.append(self.c.tick(self.t))
            self.t += 1.0 / self.c.config.rate_hz
        return self.outs[-1]

    def until(self, state, limit=2000, cmd=None):
        for _ in range(limit):
            if self.tick(cmd=cmd).state == state:
                return self.outs[-1]
        raise AssertionError(f'never {state}; last {self.outs[-1].state}')

    def angles(self):
        return np.array([o.angles for o in self.outs])

    def max_joint_step(self):
        a = self.angles()
        return float(np.abs(np.diff(a, axis=0)).max()) if len(a) > 1 else 0.0


def standing(**cfg):
    r = Run(stand_time=1.0, **cfg)
    r.tick(3)
    r.c.request_stand()
    r.until('standing')
    return r


def test_resting_pose_first_and_kept_until_stand():
    r = Run()
    out = r.tick(cmd=(0.1, 0.0, 0.0))
    assert out.state == 'resting'
    np.testing.assert_allclose(out.angles, inverse_kinematics(resting_feet(0.04)).angles)
    np.testing.assert_allclose(foot_positions(out.angles), resting_feet(0.04), atol=1e-9)
    r.tick(50, cmd=(0.1, 0.0, 0.3))                  # cmd_vel does not move a resting robot
    assert all(o.state == 'resting' for o in r.outs)
    assert np.ptp(r.angles(), axis=0).max() == 0.0


def test_rise_is_smooth_over_stand_time_and_ends_at_the_servo_centres():
    r = Run(stand_time=1.5)
    r.tick(2)
    assert r.c.request_stand() == 'rising'
    out = r.until('standing')
    rising = [o for o in r.outs if o.state == 'rising']
    assert abs(len(rising) - 1.5 * RATE) <= 2
    z = np.array([o.feet_body[:, 2] for o in r.outs])
    assert np.all(np.diff(z, axis=0) <= 1e-12)           # the body only goes up (feet down)
    xy = np.array([o.feet_body[:, :2] for o in r.outs])
    assert np.ptp(xy, axis=0).max() < 1e-9              # over fixed feet: nothing slides
    np.testing.assert_allclose(out.angles, STANDING_ANGLES, atol=1e-9)  # every servo at its centre
    assert r.max_joint_step() < 0.02


def test_walk_then_timeout_stops_and_stands():
    r = standing()
    for _ in range(150):
        r.tick(cmd=(0.1, 0.0, 0.0))
    walking = r.outs[-1]
    assert walking.state == 'walking' and walking.velocity[0] == pytest.approx(0.1)
    t_last = r.t - DT
    n0 = len(r.outs)
    r.until('standing', limit=200)
    after = r.outs[n0:]
    times = t_last + DT * np.arange(1, len(after) + 1)
    v = np.array([o.velocity[0] for o in after])
    # full speed until cmd_vel_timeout has passed, then decelerating within the limit
    assert np.all(v[times - t_last < 0.5 - 1e-9] == pytest.approx(0.1))
    assert np.all(np.diff(v) <= 1e-12) and np.all(-np.diff(v) <= 0.3 * DT + 1e-9)
    assert np.all(after[-1].modes == STANCE)
    final = r.tick(20)
    assert final.state == 'standing' and np.ptp(r.angles()[-20:], axis=0).max() == 0.0
    assert r.max_joint_step() < SERVO_STEP


def test_acceleration_limits_and_clamping():
    r = standing(max_linear_speed=0.12, max_angular_speed=0.4)
    for _ in range(80):
        r.tick(cmd=(5.0, 5.0, -9.0))                 # far beyond the maxima
    v = np.array([o.velocity for o in r.outs if o.state == 'walking'])
    assert np.hypot(v[:, 0], v[:, 1]).max() <= 0.12 + 1e-9
    assert np.abs(v[:, 2]).max() <= 0.4 + 1e-9
    dv = np.diff(np.vstack([[0, 0, 0], v]), axis=0)
    assert np.hypot(dv[:, 0], dv[:, 1]).max() <= 0.3 * DT + 1e-9
    assert np.abs(dv[:, 2]).max() <= 1.5 * DT + 1e-9
    # direction kept while clamping: vx == vy
    assert v[-1, 0] == pytest.approx(v[-1, 1])


def test_non_finite_cmd_vel_is_ignored_whole():
    r = standing()
    r.tick(60, cmd=(0.05, 0.0, 0.0))
    for bad in [(math.nan, 0.0, 0.0), (0.0, math.inf, 0.0), (0.0, 0.0, -math.inf)]:
        assert 'non-finite' in r.c.set_cmd_vel(*bad, r.t)
        out = r.tick()
        assert out.velocity[0] == pytest.approx(0.05) and out.velocity[2] == 0.0
        assert np.all(np.isfinite(out.angles))


def test_step_per_cycle_is_capped_at_step_length():
    r = standing(gait_params=GaitParams(step_length=0.002))
    r.tick(200, cmd=(0.15, 0.0, 0.5))
    outs = [o for o in r.outs if o.state == 'walking']
    for a, b in zip(outs, outs[1:]):
        both = (a.modes == STANCE) & (b.modes == STANCE)
        d = np.linalg.norm(b.feet[both] - a.feet[both], axis=1)
        assert d.size == 0 or d.max() <= 0.002 + 1e-12
    assert max(np.hypot(o.velocity[0], o.velocity[1]) for o in outs) < 0.1     # the cap slows it


@pytest.mark.parametrize('new', ['ripple', 'wave', 'tripod'])
def test_gait_switch_mid_walk_keeps_joints_continuous(new):
    r = standing(gait='tripod' if new != 'tripod' else 'wave')
    r.tick(77, cmd=(0.04, 0.02, 0.1))
    before = r.outs[-1]
    assert r.c.set_gait(new) is None
    out = r.tick(cmd=(0.04, 0.02, 0.1))
    assert out.gait == new and r.c.gait.name == new
    r.tick(300, cmd=(0.04, 0.02, 0.1))
    assert r.max_joint_step() < SERVO_STEP
    assert np.abs(out.angles - before.angles).max() < SERVO_STEP
    assert r.outs[-1].pattern == new and r.outs[-1].converged_cycle > 0
    assert r.c.set_gait('gallop').startswith('unknown gait')


def test_home_steps_the_legs_back_one_tripod_at_a_time():
    r = standing()
    r.tick(120, cmd=(0.08, -0.04, 0.2))
    ok, msg = r.c.request_home()
    assert ok
    n0 = len(r.outs)
    r.until('homing', limit=300)
    r.until('standing', limit=300)
    homing = [o for o in r.outs[n0:] if o.state == 'homing']
    for o in homing:
        air = set(np.flatnonzero(o.modes == SWING))
        assert air <= {0, 2, 4} or air <= {1, 3, 5}
    np.testing.assert_allclose(r.outs[-1].feet, home_feet(), atol=1e-9)
    np.testing.assert_allclose(r.outs[-1].angles, STANDING_ANGLES, atol=1e-9)
    assert r.max_joint_step() < SERVO_STEP
    assert Run().c.request_home()[0] is False          # resting: stand first


def test_sit_from_walking_stops_homes_and_lowers():
    r = standing()
    r.tick(100, cmd=(0.0, 0.1, 0.0))
    r.c.request_sit()
    r.until('resting', limit=1000, cmd=(0.0, 0.1, 0.0))       # cmd_vel no longer obeyed
    states = [o.state for o in r.outs]
    order = [s for i, s in enumerate(states) if i == 0 or s != states[i - 1]]
    assert order[-4:] == ['walking', 'standing', 'homing', 'sitting'] or order[-3:] == ['standing', 'sitting', 'resting'] \
        or order[-4:] == ['standing', 'homing', 'sitting', 'resting']
    np.testing.assert_allclose(r.outs[-1].angles, inverse_kinematics(resting_feet(0.04)).angles, atol=1e-9)
    assert r.max_joint_step() < SERVO_STEP


def test_stand_during_sitting_rises_back_smoothly():
    r = standing()
    r.c.request_sit()
    r.until('sitting')
    r.tick(20)
    assert r.c.request_stand() == 'rising'
    r.until('standing')
    assert r.max_joint_step() < 0.05


def test_posture_on_top_of_the_walk():
    r = standing()
    pose = BodyPose(0.01, -0.01, 0.01, 0.08, -0.05, 0.1)
    r.c.set_body_pose(pose)
    r.tick(200, cmd=(0.06, 0.0, 0.1))
    out = r.outs[-1]
    # the posture is reached (rate limited) and applied on top: base_link feet = pose(neutral feet)
    np.testing.assert_allclose(out.feet_body, pose.feet_in_body(out.feet), atol=1e-12)
    np.testing.assert_allclose(foot_positions(out.angles), out.feet_body, atol=1e-6)
    assert out.state == 'walking' and out.velocity[0] > 0.03
    assert r.max_joint_step() < SERVO_STEP
    assert r.c.set_body_pose(BodyPose(math.nan)) is not None


def test_unreachable_posture_is_scaled_not_sent():
    r = standing()
    r.c.set_body_pose(BodyPose(0.0, 0.0, 0.2, 0.6, 0.0, 0.0))      # far beyond the workspace
    r.tick(300, cmd=(0.05, 0.0, 0.0))
    for o in r.outs:
        assert np.all(TIGERBUG.within_limits(o.angles))
        np.testing.assert_allclose(foot_positions(o.angles), o.feet_body, atol=1e-6)
    assert r.c.posture_limited                  # the target was clamped to the reach before use
    assert not any(o.held for o in r.outs) and r.outs[-1].state == 'walking'
    assert r.max_joint_step() < SERVO_STEP


def test_rate_change_takes_effect_next_cycle():
    r = standing()
    r.tick(150, cmd=(0.1, 0.0, 0.0))
    cfg = replace(r.c.config, rate_hz=20.0)
    r.c.configure(cfg)
    a = r.tick(cmd=(0.1, 0.0, 0.0))
    b = r.tick(cmd=(0.1, 0.0, 0.0))
    both = (a.modes == STANCE) & (b.modes == STANCE)
    d = np.linalg.norm(b.feet[both] - a.feet[both], axis=1)
    assert d.max() == pytest.approx(0.1 / 20.0, rel=0.05)        # v / rate_hz per cycle


def test_invalid_configurations_are_refused_with_a_reason():
    ok = ControllerConfig()
    assert validate_config(ok) is None
    bad = [
        (replace(ok, gait='gallop'), 'unknown gait'),
        (replace(ok, min_swing_time=1.0, max_swing_time=0.5), 'min_swing_time'),
        (replace(ok, resting_height=0.12), 'resting_height'),
        (replace(ok, standing_height=0.14, gait_params=GaitParams(stride_length=0.11)), 'workspace'),
        (replace(ok, gait_params=GaitParams(step_length=0.02, stride_length=0.01)), 'step_length'),
    ]
    for cfg, word in bad:
        reason = validate_config(cfg)
        assert reason and word in reason, (cfg, reason)
        with pytest.raises(ValueError, match=word):
            Controller(cfg)
    c = Controller(ok)
    with pytest.raises(ValueError):
        c.configure(bad[3][0])
    assert c.config == ok


def test_standing_height_change_moves_the_body_smoothly():
    r = standing()
    r.c.configure(replace(r.c.config, standing_height=0.09))
    r.tick(100, cmd=(0.05, 0.0, 0.0))
    out = r.tick(100)
    assert out.state == 'standing'
    stance = out.modes == STANCE
    np.testing.assert_allclose(out.feet_body[stance, 2], -0.09, atol=1e-9)
    assert r.max_joint_step() < SERVO_STEP
    r.c.request_sit()
    r.until('resting', limit=600)
    np.testing.assert_allclose(r.outs[-1].angles, inverse_kinematics(resting_feet(0.04)).angles, atol=1e-9)
    assert r.max_joint_step() < SERVO_STEP
