"""Unreachable posture requests (body_pose z = -10 m, x = 10 m, a 1.5 rad roll, a fake 1.5 rad IMU
roll) are clamped to the legs' reach before use: the walk never freezes, neutral recovers at once,
the posture controller's correction never exceeds max_tilt."""
import math

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.controller import Controller, ControllerConfig
from tigerbug.posture import PostureController, PostureParams

RATE = 50.0


def walking_controller():
    c = Controller(ControllerConfig(stand_time=0.5))
    c.request_stand()
    t = 0.0
    for _ in range(40):
        c.tick(t)
        t += 1 / RATE
    return c, t


@pytest.mark.parametrize('pose', [BodyPose(z=-10.0), BodyPose(x=10.0), BodyPose(roll=1.5),
                                  BodyPose(x=-3.0, y=2.0, z=5.0, roll=-1.4, pitch=1.4, yaw=3.0)])
def test_an_unreachable_body_pose_never_freezes_the_walk(pose):
    c, t = walking_controller()
    assert c.set_body_pose(pose) is None and c.posture_limited
    outs = []
    for _ in range(250):                      # 5 s: walking, the posture going to the clamped pose
        c.set_cmd_vel(0.1, 0.0, 0.0, t)
        outs.append(c.tick(t))
        t += 1 / RATE
    assert not any(o.held for o in outs)
    # at the reach limit (x = 10 m clamped: the body shifted forward as far as it goes) a lift that
    # waits for its neighbours' touchdown (the lift rule) runs a stance stroke a few mm longer, and
    # the step is scaled down for that (71 of 250 cycles); the others are never scaled down
    limit = 100 if pose == BodyPose(x=10.0) else 10
    assert sum(o.scale < 1.0 for o in outs) < limit, 'the walk was scaled down for the posture'
    assert outs[-1].state == 'walking'
    moved = [o.velocity[0] for o in outs[-100:]]
    assert np.mean(moved) > 0.08                     # still walking at the commanded speed
    # neutral again: the walk goes on while the posture returns
    c.set_body_pose(BodyPose())
    assert not c.posture_limited
    back = []
    for _ in range(150):
        c.set_cmd_vel(0.1, 0.0, 0.0, t)
        back.append(c.tick(t))
        t += 1 / RATE
    assert not any(o.held for o in back) and back[-1].state == 'walking'
    assert np.allclose(back[-1].posture.as_array(), 0.0, atol=1e-6)


def test_posture_controller_clamps_the_command_and_the_correction():
    p = PostureController(PostureParams())
    p.set_command(BodyPose(z=-10.0))
    assert p.command_limited and p.command.z > -0.1 and p.reach.ok(p.command)
    p.set_command(BodyPose())
    assert not p.command_limited
    worst = 0.0
    for _ in range(150):                               # 3 s of a fake, constant 1.5 rad roll
        p.update_attitude(1.5, 0.0, 0.02)
        out = p.step(0.02)
        worst = max(worst, float(np.max(np.abs(out.correction))))
        assert p.reach.ok(out.pose)
    assert worst <= PostureParams().max_tilt + 1e-12
    assert math.isclose(abs(p.correction[0]), PostureParams().max_tilt) or p.limited
