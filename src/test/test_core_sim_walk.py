"""The virtual body walked by a minimal tripod: odometry follows the feet, no slip, no falls;
a slowly lifting foot (the sine swing of Eq. 14 starts gently) leaves the support cleanly."""
import math

import numpy as np
import pytest

from tigerbug.body import BodyPose
from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import STANDING_ANGLES
from tigerbug.sim import Ground, VirtualBody

HOME = foot_positions(STANDING_ANGLES)


def tripod(vx, vy, wz, rate=50.0, seconds=10.0, stride=0.04, height=0.03, ground=None,
           posture=BodyPose()):
    """Legs 1, 3, 5 and 2, 4, 6 alternate; stance feet move against the commanded body motion
    (as tigerbug.gait.base.BodyStep.ground_motion), swing feet follow a sine arc (Eq. 14)."""
    dt = 1.0 / rate
    feet = HOME.copy()
    body = VirtualBody(ground=ground)
    body.step(inverse_kinematics(posture.feet_in_body(feet)).angles, dt)
    speed = math.hypot(vx, vy) + abs(wz) * 0.24
    half = max(2, int(round(stride / max(speed, 1e-9) * rate)))
    group = np.array([0, 1, 0, 1, 0, 1])
    start = feet.copy()
    states = []
    c, s = math.cos(wz * dt), math.sin(wz * dt)
    for i in range(int(seconds * rate)):
        phase, swinging = (i % half + 1) / half, (i // half) % 2
        if i % half == 0:
            start = feet.copy()
        for k in range(6):
            if group[k] != swinging:                      # stance
                px, py = feet[k, 0] - vx * dt, feet[k, 1] - vy * dt
                feet[k, 0], feet[k, 1] = c * px + s * py, -s * px + c * py
            else:                                         # swing to home + half a stroke ahead
                c2, s2 = math.cos(wz * half * dt / 2), math.sin(wz * half * dt / 2)
                hx, hy = HOME[k, 0], HOME[k, 1]
                target = np.array([c2 * hx - s2 * hy + vx * half * dt / 2,
                                   s2 * hx + c2 * hy + vy * half * dt / 2])
                feet[k, :2] = start[k, :2] + (target - start[k, :2]) * phase
                feet[k, 2] = HOME[k, 2] + height * math.sin(math.pi * phase)
        ik = inverse_kinematics(posture.feet_in_body(feet))
        assert ik.reachable.all()
        states.append(body.step(ik.angles, dt))
    return states


def test_walking_forward_follows_the_feet():
    states = tripod(0.02, 0.0, 0.0)
    s = states[-1]
    # 10 s at 0.02 m/s; the stance feet moved 0.2 m minus the swings' last unfinished half
    assert s.position[0] == pytest.approx(0.2, abs=0.005)
    assert abs(s.position[1]) < 1e-6 and abs(s.rpy[2]) < 1e-6
    assert s.position[2] == pytest.approx(0.106, abs=1e-9)
    assert s.falls == 0 and not any(x.fell for x in states)
    assert s.slip_total.max() == 0.0
    assert min(x.margin for x in states) > 0.07
    # tripod: three feet carry the body at any time, alternately 1-3-5 and 2-4-6
    counts = {int(x.contacts.sum()) for x in states}
    assert counts <= {3, 6}
    assert any(x.contacts.tolist() == [True, False] * 3 for x in states)
    assert any(x.contacts.tolist() == [False, True] * 3 for x in states)


def test_turning_and_an_arc():
    s = tripod(0.0, 0.0, 0.2)[-1]
    assert s.rpy[2] == pytest.approx(2.0, abs=1e-6)
    assert np.linalg.norm(s.position[:2]) < 1e-6
    states = tripod(0.02, 0.0, 0.1)
    s = states[-1]
    # an arc of radius v / w = 0.2 m through 1 rad: chord end (r sin 1, r (1 - cos 1))
    assert s.rpy[2] == pytest.approx(1.0, abs=1e-6)
    assert s.position[0] == pytest.approx(0.2 * math.sin(1.0), abs=0.01)
    assert s.position[1] == pytest.approx(0.2 * (1 - math.cos(1.0)), abs=0.01)
    assert s.falls == 0


def test_walking_on_a_slope_with_the_body_levelled():
    ground = Ground(0.0, math.radians(10))
    level = BodyPose(pitch=-math.radians(10))
    states = tripod(0.02, 0.0, 0.0, ground=ground, posture=level)
    assert all(math.hypot(*x.attitude) < 1e-6 for x in states[1:])
    assert states[-1].falls == 0 and states[-1].slip_total.max() == 0.0
    # walked ~0.2 m along the slope; a positive pitch about y tilts +x downwards: it descended
    start, end = states[0].position, states[-1].position
    along = np.linalg.norm(end - start)
    assert along == pytest.approx(0.2, abs=0.005)
    assert end[2] - start[2] == pytest.approx(-math.sin(math.radians(10)) * along, abs=1e-4)


def test_slow_lift_leaves_the_support_without_dragging_the_body():
    body = VirtualBody()
    body.step(STANDING_ANGLES, 0.02)
    feet = HOME.copy()
    for _ in range(40):                  # legs 2, 4, 6 rise 0.3 mm per step
        feet[1::2, 2] += 0.0003
        s = body.step(inverse_kinematics(feet).angles, 0.02)
    assert s.contacts.tolist() == [True, False] * 3
    assert np.linalg.norm(s.position - [0, 0, 0.106]) < 1e-4
    assert math.hypot(*s.attitude) < 1e-3 and s.falls == 0
