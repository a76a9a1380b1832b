"""Convergence recognition (5.4.1) of the fixed gaits as they really step: a steady tripod, ripple
or wave walk of ``PeriodicGait`` at 50 Hz is recognised by name once its pattern has repeated four
times, at any speed; the gait lifts every leg in the cycle its swing window opens (no stray
all-stance cycle between the tripods' swings); a one-cycle transition state between swings (all
stance, or the legs that stay in the air) and none at all are the same support sequence; a
sequence that does not repeat is still not recognised (no ROS)."""
import numpy as np
import pytest

from tigerbug.controller import Controller, ControllerConfig
from tigerbug.convergence import (ConvergenceDetector, detect, legs_of, mode_mask,
                                  settled_pattern)
from tigerbug.cli.demo import Segment
from tigerbug.gait.base import BodyStep
from tigerbug.gait.periodic import PATTERNS, PeriodicGait
from tigerbug.model import TIGERBUG
from tigerbug.cli.report import Walk, convergence
from tigerbug.workspace import STANDING_HEIGHT, home_feet

RATE = 50.0
PARAMS = ControllerConfig(rate_hz=RATE).effective_gait_params()   # swings of 12.5 .. 40 cycles
SPEEDS = (0.01, 0.03, 0.05)                                       # m/s
#: `tigerbug demo --short`'s course when the report said "did not converge" (tigerbug.cli.demo)
SHORT_COURSE = (Segment('forward', 0.05, 0.0, 0.0, 150),
                Segment('sideways', 0.0, 0.05, 0.0, 100),
                Segment('turn', 0.0, 0.0, 0.3, 100))


def m(*legs):
    return sum(1 << (k - 1) for k in legs)


#: the support states of each pattern's steady walk (legs in the air)
STATES = {'tripod': {m(1, 3, 5), m(2, 4, 6)},
          'ripple': {m(1, 3), m(3, 5), m(5, 2), m(2, 6), m(6, 4), m(4, 1)},
          'wave': {m(k) for k in range(1, 7)}}


def modes_of(mask):
    return np.array([mask >> k & 1 for k in range(6)], dtype=np.uint8)


def walk(name, speed, cycles):
    g = PeriodicGait(PATTERNS[name], home_feet(TIGERBUG, -STANDING_HEIGHT), np.zeros(6, np.uint8), PARAMS)
    return [g.step(BodyStep(speed / RATE, 0.0, 0.0)).modes for _ in range(cycles)]


@pytest.mark.parametrize('speed', SPEEDS)
@pytest.mark.parametrize('name', ['tripod', 'ripple', 'wave'])
def test_a_steady_fixed_gait_is_recognised_by_name_after_four_repetitions(name, speed):
    modes = walk(name, speed, 1600)
    det = ConvergenceDetector()
    first = None
    for i, mo in enumerate(modes):
        p = det.update(mo)
        if p is not None and first is None:
            first = (i, p)
    assert first is not None, name
    i, p = first
    assert p.name == name and det.name == name          # and it stays recognised
    assert p.detected_at == i
    # four repetitions (the first one from where the walk began), not three
    assert 3 * p.cycles < p.detected_at - p.onset <= 4 * p.cycles, (p, i)
    assert settled_pattern(np.array(modes)).name == name


@pytest.mark.parametrize('speed', SPEEDS + (0.08, 0.12))
@pytest.mark.parametrize('name', ['tripod', 'ripple', 'wave'])
def test_the_fixed_gait_lifts_each_leg_when_its_window_opens(name, speed):
    """After the first period only the pattern's own support states occur: a leg never lifts a
    cycle late (which left an all-stance cycle between the tripods' swings, a single leg between
    two ripple pairs) and its swings all take as long (within the one cycle of quantisation)."""
    modes = np.array(walk(name, speed, 1600))[400:]
    seen = {mode_mask(mo) for mo in modes}
    stray = {tuple(sorted(k + 1 for k in legs_of(s))) for s in seen - STATES[name]}
    assert not stray, stray
    for leg in range(6):
        air = modes[:, leg].astype(int)
        edges = np.flatnonzero(np.diff(air))
        lifts, lands = edges[air[edges + 1] == 1], edges[air[edges + 1] == 0]
        lands = lands[lands > lifts[0]]
        n = min(len(lifts), len(lands))
        durations = lands[:n] - lifts[:n]
        assert n >= 2 and np.ptp(durations) <= 1, (leg, durations)


def history(states, durations):
    out = []
    for s, n in zip(states, durations):
        out += [modes_of(s)] * n
    return out


@pytest.mark.parametrize('name', ['tripod', 'ripple', 'wave'])
def test_a_one_cycle_transition_state_or_none_is_the_same_sequence(name):
    """Between two swings the cycle may fall on the landing and the lift (no state between) or
    split them (one cycle of the legs that stay in the air: all stance for the tripod and the
    wave). Chosen at random per transition, the walk is still recognised, after four periods."""
    order = {'tripod': [m(1, 3, 5), m(2, 4, 6)],
             'ripple': [m(1, 3), m(3, 5), m(5, 2), m(2, 6), m(6, 4), m(4, 1)],
             'wave': [m(k) for k in range(1, 7)]}[name]
    rng = np.random.default_rng(7)
    states, durations = [0], [20]                       # standing first
    for _period in range(6):
        for a, b in zip(order, order[1:] + order[:1]):
            states.append(a)
            durations.append(9)
            if rng.random() < 0.5:
                states.append(a & b)                   # the legs between: one cycle
                durations.append(1)
    hist = history(states, durations)
    per_period = len(hist[20:]) / 6
    det = ConvergenceDetector()
    found_at = None
    for i, mo in enumerate(hist):
        if det.update(mo) is not None and found_at is None:
            found_at = i
    assert det.name == name
    assert 3.5 * per_period < found_at - 20 <= 4.5 * per_period
    assert settled_pattern(np.array(hist)).name == name
    # three periods are not enough
    assert detect(hist[:20 + int(3 * per_period)]) is None


def test_a_sequence_that_does_not_repeat_is_not_recognised():
    """Random support states (1..3 legs in the air, never two neighbours), random durations,
    direct or through an all-stance cycle: no pattern, however long."""
    rng = np.random.default_rng(3)
    allowed = [s for s in range(1, 64)
               if bin(s).count('1') <= 3 and not any(s >> k & 1 and s >> ((k + 1) % 6) & 1 for k in range(6))]
    states, durations = [], []
    for _ in range(600):
        s = int(rng.choice(allowed))
        if states and s == states[-1]:
            continue
        states.append(s)
        durations.append(int(rng.integers(1, 12)))
        if rng.random() < 0.3:
            states.append(0)
            durations.append(1)
    hist = history(states, durations)
    det = ConvergenceDetector()
    assert all(det.update(mo) is None for mo in hist)
    assert settled_pattern(np.array(hist)) is None
    # a tripod for three periods, then a wave for three, then a tripod for three: never four
    tri = [m(1, 3, 5), 0, m(2, 4, 6), 0]
    wave = [m(k) for k in range(1, 7)]
    hist = history(tri * 3 + wave * 3 + tri * 3 + wave, [10] * 46)
    assert detect(hist) is None


def test_report_recognises_the_fixed_tripod_on_the_short_demo_course():
    """What `tigerbug report` said "did not converge" for: the gait controller walking the short
    demo course (forward, sideways, turn) with the fixed tripod, as recorded in gait_state."""
    c = Controller(ControllerConfig(gait='tripod', rate_hz=RATE, stand_time=0.5))
    t = 0.0
    c.request_stand()
    outs = []
    for _ in range(200):
        outs.append(c.tick(t))
        t += 1.0 / RATE
        if c.state == 'standing':
            break
    for seg in SHORT_COURSE:
        for _ in range(seg.cycles):
            c.set_cmd_vel(seg.vx, seg.vy, seg.wz, t)
            outs.append(c.tick(t))
            t += 1.0 / RATE
    for _ in range(60):                                 # stop: the last swings finish
        outs.append(c.tick(t))
        t += 1.0 / RATE
    w = Walk(cycle=np.arange(len(outs)), modes=np.array([o.modes for o in outs]),
             state=[o.state for o in outs], pattern=[o.pattern for o in outs],
             converged_cycle=np.array([o.converged_cycle for o in outs]))
    conv = convergence(w)
    assert conv['pattern'] == 'tripod', conv
    assert conv['cycles_to_converge'] <= sum(s.cycles for s in SHORT_COURSE)
