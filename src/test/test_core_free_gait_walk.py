"""The free gait walking: it converges to the tripod from every one of the 64 starting states
(thesis 5.4, Table 4), omnidirectionally (x, y, yaw, arcs; 6.2.2 point 1) with changes of
direction at any time and no reset of the legs, and it carries the virtual TigerBug."""
import itertools
import math

import numpy as np
import pytest

from tigerbug.convergence import settled_pattern
from tigerbug.gait.base import SWING, BodyStep, GaitParams
from tigerbug.gait.free import FreeGait
from tigerbug.kinematics import inverse_kinematics
from tigerbug.sim import VirtualBody
from tigerbug.workspace import home_feet

HOME = home_feet()
P5 = GaitParams(step_length=0.005)          # the thesis' 5 mm differential leg motion
THESIS_TABLE4 = {0: 367, 1: 213, 2: 115, 3: 177, 4: 101, 5: 147, 6: 181}


def start(bits, params=P5, **kw):
    modes = np.array(bits, dtype=np.uint8)
    feet = HOME.copy()
    feet[modes == SWING, 2] += params.foot_height
    return FreeGait(feet, modes, params, swing_progress=0.5 * modes, **kw)


def walk(g, step, cycles):
    hist = np.empty((cycles, 6), dtype=np.uint8)
    for i in range(cycles):
        hist[i] = g.step(step).modes
    return hist


def test_every_start_converges_to_the_tripod_faster_than_the_thesis():
    """All 64 combinations of legs starting in stance or in (the middle of a) swing, walking
    forward (+x): the tripod, recognised by its 4 repetitions, from a cycle before the thesis'
    count for that number of swing legs; the online detector agrees."""
    worst = {}
    for bits in itertools.product((0, 1), repeat=6):
        g = start(bits)
        hist = walk(g, BodyStep(0.005, 0.0, 0.0), 260)
        pat = settled_pattern(hist)
        assert pat is not None and pat.name == 'tripod', (bits, pat)
        n = sum(bits)
        assert pat.onset < THESIS_TABLE4[n], (bits, pat)
        worst[n] = max(worst.get(n, 0), pat.onset)
        assert g.pattern_name == 'tripod' and g.pattern.onset == pat.onset
        assert 0 < g.converged_cycle <= 260
    assert set(worst) == set(range(7))


@pytest.mark.parametrize('step', [BodyStep(0.0, 0.005, 0.0), BodyStep(-0.005, 0.0, 0.0),
                                  BodyStep(0.0035, -0.0035, 0.0), BodyStep(0.0, 0.0, 0.005 / 0.239),
                                  BodyStep(0.004, 0.0, 0.01), BodyStep(0.0, -0.004, -0.015)],
                         ids=['y', '-x', 'diagonal', 'yaw', 'arc', 'arc2'])
def test_omnidirectional_from_standing(step):
    """Straight lines and turning in place settle within 100 cycles; arcs (feet at different
    speeds) can take several hundred."""
    g = start((0,) * 6)
    hist = walk(g, step, 800)
    assert g.pattern_name == 'tripod', settled_pattern(hist)
    pat = settled_pattern(hist)
    arc = step.dyaw != 0.0 and (step.dx != 0.0 or step.dy != 0.0)
    assert pat.name == 'tripod' and pat.onset < (650 if arc else 100)


def test_direction_changes_without_resetting_the_legs():
    """x, then y, a turn, backwards and an arc, switched every 70 cycles at whatever phase the
    legs are in: no foot jumps (stance feet move with the ground, swing feet by at most one swing
    increment and the Eq. 14 rise), no reset to home, and the tripod holds or comes back."""
    g = start((0,) * 6)
    steps = [BodyStep(0.005, 0, 0), BodyStep(0, 0.005, 0), BodyStep(0, 0, 0.02),
             BodyStep(-0.005, 0, 0), BodyStep(0.004, 0.0, 0.01), BodyStep(0.005, 0, 0)]
    feet = g.feet
    biggest = 0.0
    at_home = 0
    for _i, step in enumerate(steps):
        for _ in range(70):
            out = g.step(step)
            jump = np.linalg.norm(out.feet - feet, axis=1)
            biggest = max(biggest, float(jump.max()))
            if np.allclose(out.feet, HOME, atol=1e-4):
                at_home += 1
            feet = out.feet
            sw = out.modes.astype(bool)
            assert not np.any(sw & np.roll(sw, -1))
            assert inverse_kinematics(out.feet).reachable.all()
    # one cycle: 5 mm of ground or swing progress plus the first rise of Eq. 14 (30 sin(pi/12) mm)
    assert biggest < 0.005 + 0.03 * math.sin(math.pi / 12) + 0.003
    assert at_home == 0
    hist = walk(g, BodyStep(0.005, 0, 0), 150)
    assert settled_pattern(hist).name == 'tripod'


def test_walks_the_virtual_tigerbug():
    """On the virtual body (tigerbug.sim): standing start, 250 cycles at 5 mm forward: no fall,
    a positive stability margin, and the odometry matches the body motion the feet made."""
    g = start((0,) * 6)
    body = VirtualBody()
    body.step(inverse_kinematics(g.feet).angles, 0.05)
    commanded = 0.0
    margins = []
    for _ in range(250):
        out = g.step(BodyStep(0.005, 0.0, 0.0))
        commanded += g.body_moved.dx
        s = body.step(inverse_kinematics(out.feet).angles, 0.05)
        margins.append(s.margin)
    assert s.falls == 0
    assert min(m for m in margins if np.isfinite(m)) > 0.0
    # the body waits in a cycle in which every stance leg is over the maximum (4.5.2)
    assert 0.95 * 250 * 0.005 < commanded <= 250 * 0.005 + 1e-9
    # while converging some stance feet are held (4.5.2) and slide: the odometry is a little short
    assert 0.9 * commanded < s.position[0] <= commanded + 1e-6
    assert abs(s.position[1]) < 0.02
