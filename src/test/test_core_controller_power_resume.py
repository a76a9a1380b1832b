"""The gait controller core after a restart (resume_from the last commanded pose) and under the
driver's servo power state (relaxed / disconnected / powered): never a jump, no rise without power."""
import math

import numpy as np

from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait.base import SWING
from tigerbug.kinematics import foot_positions
from tigerbug.workspace import STANDING_HEIGHT

RATE = 50.0
STEP = math.radians(545.5) / RATE          # the most a joint may move in one cycle


def run(c, n, t0=0.0, cmd=None):
    outs = []
    for k in range(n):
        t = t0 + k / RATE
        if cmd is not None:
            c.set_cmd_vel(*cmd, t)
        outs.append(c.tick(t))
    return outs


def max_joint_step(first, outs):
    q = [np.asarray(first).reshape(6, 3)] + [o.angles for o in outs]
    return max(float(np.max(np.abs(b - a))) for a, b in zip(q, q[1:]))


def walking_pose():
    """The joint angles of a controller killed mid-walk (legs in the air)."""
    c = Controller(ControllerConfig(stand_time=0.5))
    c.request_stand()
    outs = run(c, 60)
    outs += run(c, 200, t0=60 / RATE, cmd=(0.1, 0.03, 0.2))
    k = next(i for i in range(len(outs) - 1, 0, -1) if np.any(outs[i].modes == SWING))
    return outs[k].angles


def test_a_restarted_controller_starts_from_the_last_pose_mid_walk():
    last = walking_pose()
    c = Controller()
    why = c.resume_from(last)
    assert why.startswith('homing from the last pose'), why
    outs = run(c, 200)
    assert max_joint_step(last, outs) <= STEP + 1e-9          # no snap, from the very first cycle
    assert outs[-1].state == 'standing'
    # the body stayed up: every foot at the height it was (no drop to the resting pose)
    feet0 = foot_positions(last)
    assert min(o.feet_body[:, 2].min() for o in outs) >= feet0[:, 2].min() - 1e-3
    assert np.allclose(outs[-1].feet_body[:, 2], feet0[:, 2].min(), atol=1e-3)
    # and it walks on
    outs = run(c, 100, t0=4.0, cmd=(0.1, 0.0, 0.0))
    assert outs[-1].state == 'walking'


def test_a_restart_from_a_lying_pose_moves_to_resting_within_the_cap():
    c0 = Controller(ControllerConfig(stand_time=1.0))
    c0.request_stand()
    low = run(c0, 12)[-1].angles                                 # just began rising: body low
    start = low + np.array([0.0, -0.3, 0.2])                     # and a pose off the resting one
    c = Controller()
    assert c.resume_from(start).startswith('resting')
    outs = run(c, 50)
    assert max_joint_step(start, outs) <= STEP + 1e-9
    assert np.allclose(outs[-1].angles, c.resting_angles())
    # the old behaviour: the resting pose at once, a jump of the knees
    assert float(np.max(np.abs(Controller().tick(0.0).angles - start))) > 2 * STEP


def test_relaxed_servos_mean_resting_and_power_means_rising_again():
    c = Controller(ControllerConfig(stand_time=0.5))
    c.set_power('powered')
    c.request_stand()
    outs = run(c, 40)
    assert outs[-1].state == 'standing'
    assert c.set_power('relaxed').startswith('servos relaxed: sitting down')
    sat = run(c, 60, t0=1.0)
    assert sat[-1].state == 'resting' and np.allclose(sat[-1].angles, c.resting_angles())
    assert max_joint_step(outs[-1].angles, sat) <= STEP + 1e-9      # no jump, also for a false relax
    assert c.request_stand().startswith('waiting for the servos to be powered')
    assert run(c, 20, t0=2.3)[-1].state == 'resting'
    assert c.set_power('powered') == 'servos powered: rising'
    rise = run(c, 40, t0=3.0)
    assert rise[-1].state == 'standing'
    assert max_joint_step(sat[-1].angles, rise) <= STEP + 1e-9


def test_no_rise_while_the_driver_cannot_reach_the_board():
    c = Controller(ControllerConfig(stand_time=0.5))
    c.set_power('disconnected')
    assert c.request_stand().startswith('waiting')
    assert run(c, 30)[-1].state == 'resting'
    c.set_power('powered')
    outs = run(c, 10, t0=1.0)
    assert outs[-1].state == 'rising'
    c.set_power('disconnected')                                  # mid-rise: pause where it is
    held = run(c, 10, t0=2.0)
    assert all(o.state == 'rising' for o in held)
    assert np.allclose(held[0].angles, held[-1].angles)
    c.set_power('powered')
    assert run(c, 40, t0=3.0)[-1].state == 'standing'
    assert abs(-run(c, 1, t0=4.0)[0].feet_body[:, 2].mean() - STANDING_HEIGHT) < 1e-3
