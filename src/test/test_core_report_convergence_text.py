"""The report's convergence line agrees with the walk: a fixed gait reports its pattern, also
when the walk was too short for four repetitions (never "did not converge"); the free gait's
line is the detector's."""
import numpy as np

from tigerbug.cli.report import Walk, convergence, convergence_text
from tigerbug.controller import Controller, ControllerConfig


def walk(gait, cycles):
    c = Controller(ControllerConfig(gait=gait, stand_time=0.5))
    c.request_stand()
    t, outs = 0.0, []
    for i in range(cycles):
        if i > 30:
            c.set_cmd_vel(0.05, 0.0, 0.0, t)
        outs.append(c.tick(t))
        t += 0.02
    return Walk(cycle=np.array([o.cycle for o in outs]), modes=np.array([o.modes for o in outs]),
                state=[o.state for o in outs], pattern=[o.pattern for o in outs], gait=[o.gait for o in outs],
                converged_cycle=np.array([o.converged_cycle for o in outs]))


def test_fixed_gait_reports_its_pattern_short_or_long():
    short = convergence(walk('wave', 150))
    assert convergence_text(short).startswith('wave: a fixed gait, periodic from its first step')
    assert 'fewer than 4 repetitions' in convergence_text(short)
    long = convergence(walk('tripod', 700))
    assert "tripod: a fixed gait" in convergence_text(long) and 'repeated 4 times by cycle' in convergence_text(long)


def test_free_gait_line_is_the_detectors():
    conv = convergence(walk('free', 120))
    assert not conv['fixed_gait'] and convergence_text(conv) == 'did not converge to a periodic gait'
