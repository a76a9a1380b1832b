"""The MuJoCo body is physics (issue 11's evidence, headless): the gait controller's tripod on flat
carpet goes where the controller sent it (within 10 %); on a slippery floor (friction 0.05) the
feet slip, and where the walk needs traction (up a 10 deg slope: tan 10 deg = 0.18 > 0.05) the
odometry falls far short; a body pushed off its support tips over and that is a fall; the posture
controller levels a 10 deg slope within 1 deg on the physics model as on the kinematic one."""
import math

import numpy as np
import pytest

from tigerbug.controller import Controller, ControllerConfig
from tigerbug.kinematics import foot_positions, inverse_kinematics
from tigerbug.model import STANDING_ANGLES, TIGERBUG
from tigerbug.posture import PostureController
from tigerbug.sim import make_body

RATE = 50.0
DT = 1.0 / RATE
HOME = foot_positions(STANDING_ANGLES)


def controller_walk(body, vx, seconds=3.0):
    """Controller (tripod) -> body: stand up, walk at ``vx`` for ``seconds``, stop. Returns the
    distance the body made in the ground plane and the distance the controller applied (the sum of
    its applied velocity / rate, which is how far its stance feet pushed)."""
    c = Controller(ControllerConfig(gait='tripod', rate_hz=RATE, stand_time=0.5))
    t = 0.0
    c.request_stand()
    for _ in range(int(3 * RATE)):
        out = c.tick(t)
        body.step(out.angles, DT)
        t += DT
        if out.state == 'standing':
            break
    for _ in range(10):
        body.step(c.tick(t).angles, DT)
        t += DT
    p0 = body.state.position.copy()
    applied = 0.0
    n = int(seconds * RATE)
    for i in range(n + int(RATE)):
        c.set_cmd_vel(vx if i < n else 0.0, 0.0, 0.0, t)
        out = c.tick(t)
        applied += out.velocity[0] * DT
        body.step(out.angles, DT)
        t += DT
    s = body.state
    return float(np.linalg.norm(s.position - p0)), applied, s


def test_the_tripod_on_carpet_goes_where_the_controller_sent_it_and_slips_on_a_slippery_floor():
    made, applied, s = controller_walk(make_body('mujoco'), 0.05)
    assert applied == pytest.approx(0.15, rel=0.05)
    assert made == pytest.approx(applied, rel=0.10) and s.falls == 0
    carpet_slip = s.slip_total.sum()
    made_ice, applied_ice, s_ice = controller_walk(make_body('mujoco', friction=0.05), 0.05)
    assert s_ice.slip_total.sum() > 4 * carpet_slip and s_ice.falls == 0
    # Flat and level, this gentle walk (0.3 m/s^2 at most) needs little traction: it still gets
    # there. Up a 10 deg slope it needs tan(10 deg) = 0.18 of the weight as friction: carpet
    # holds, 0.05 cannot, and the robot slides back down whatever its legs do.
    uphill = dict(terrain='slope', pitch=-math.radians(10))
    made_up, applied_up, s_up = controller_walk(make_body('mujoco', **uphill), 0.05)
    assert made_up == pytest.approx(applied_up, rel=0.15) and s_up.falls == 0
    body = make_body('mujoco', friction=0.05, **uphill)
    made_ice_up, applied_ice_up, s_ice_up = controller_walk(body, 0.05)
    uphill_progress = body.terrain.to_terrain(s_ice_up.position)[0]
    assert uphill_progress < 0.5 * applied_ice_up and s_ice_up.slip_total.sum() > 10 * s_up.slip_total.sum()


def test_a_body_pushed_off_its_support_tips_over_and_falls():
    for physics in ('mujoco', 'kinematic'):
        body = make_body(physics)
        for _ in range(25):
            body.step(STANDING_ANGLES, DT)
        feet = HOME.copy()
        feet[2:, 2] += 0.04                            # only legs 1 and 2 stay down
        states = [body.step(inverse_kinematics(feet).angles, DT) for _ in range(30)]
        assert states[-1].falls == 1 and any(s.fell for s in states), physics
        assert min(s.margin for s in states) < 0
        assert not states[-1].powered_down


def test_the_posture_controller_levels_a_10_degree_slope_on_the_physics_model():
    for roll, pitch in ((math.radians(-7), math.radians(7)),):          # 10 deg, diagonal
        body = make_body('mujoco', terrain='slope', roll=roll, pitch=pitch)
        pc = PostureController()
        for _ in range(25):
            state = body.step(STANDING_ANGLES, DT)
        tilt = []
        for _ in range(int(8.0 / DT)):
            r, p = state.attitude                       # the inclinometer: the physics' attitude
            pc.update_attitude(r, p, DT)
            out = pc.step(DT)
            ik = inverse_kinematics(out.pose.feet_in_body(HOME))
            assert TIGERBUG.within_limits(ik.angles).all()
            state = body.step(ik.angles, DT)
            tilt.append(math.degrees(math.hypot(*state.attitude)))
        assert max(tilt[int(4.0 / DT):]) < 1.0, (roll, pitch, max(tilt[int(4.0 / DT):]))
        assert state.falls == 0 and state.contacts.all()
