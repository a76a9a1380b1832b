"""Leveling works with every gait (6.1.3 says it was tried with the tripod only): the ROS-free
gait controller core walks the virtual body on a 10 deg slope with the posture controller's
body_pose; the body stays within 1 deg of level, walks, and never falls."""
import math

import numpy as np
import pytest

from tigerbug.controller import Controller, ControllerConfig
from tigerbug.gait import gait_names
from tigerbug.posture import PostureController
from tigerbug.sim import Ground, VirtualBody

DT = 0.02


@pytest.mark.parametrize('gait', gait_names())
def test_levelled_walk_with_every_gait(gait):
    ctl = Controller(ControllerConfig(gait=gait, rate_hz=1 / DT))
    ctl.request_stand()
    posture = PostureController()
    body = VirtualBody(ground=Ground(math.radians(-6), math.radians(8)))     # 10 deg, diagonal
    s = body.state
    t = 0.0
    tilts, start = [], None
    for i in range(int(9.0 / DT)):
        if s.powered.any():
            posture.update_attitude(*s.attitude, DT)
        ctl.set_body_pose(posture.step(DT).pose)
        if i >= int(4.0 / DT):
            if start is None:
                start = s.position.copy()
            ctl.set_cmd_vel(0.02, 0.0, 0.05, t)
            tilts.append(math.degrees(math.hypot(*s.attitude)))
        out = ctl.tick(t)
        t += DT
        s = body.step(out.angles, DT)
    assert out.state == 'walking'
    assert np.linalg.norm(s.position - start) > 0.06
    assert max(tilts) < 1.0
    assert s.falls == 0
