"""`tigerbug demo --short`: end to end on the real graph (virtual TigerBug), as a user runs it.

The demo leases its own ROS_DOMAIN_ID; it starts the nodes, walks forward, sideways and turns for
a fixed number of algorithm cycles, records a bag, writes the report and prints the summary. The
bag is read back with rosbags (embedded definitions only) and checked against the summary.
"""
import json
import math
import re
import shutil

import numpy as np
from rosbags.highlevel import AnyReader

from tigerbug.cli.demo import SHORT_COURSE
from tigerbug_testing import NodeProcess, ros_domain  # noqa: F401

TOPICS = ('cmd_vel', 'imu', 'body_pose', 'joint_targets', 'joint_states', 'gait_state', 'odom',
          'ground_truth/odom', 'diagnostics')
FIGURES = ('gait_diagram.png', 'restrictedness.png', 'path.png', 'speed.png', 'stability.png', 'odometry.png')


def test_demo_short_course_end_to_end(ros_domain, tmp_path):
    exe = shutil.which('tigerbug')
    assert exe, 'the tigerbug command is not on PATH (source install/setup.bash)'
    out = tmp_path / 'demo'
    demo = NodeProcess([exe, 'demo', '--short', '-o', str(out)], env=ros_domain.env(), name='demo')
    try:
        code = demo.proc.wait(240)
    finally:
        demo.stop()
    text = demo.output
    assert code == 0, text
    assert re.search(r'ROS_DOMAIN_ID \d+ \(localhost only\)', text)
    for seg in SHORT_COURSE:                        # progress, and each segment ran to its end
        assert re.search(rf'^{seg.label}\s+{seg.cycles}/{seg.cycles} cycles', text, re.M), text
    assert 'WARNING' not in text, text

    # The bag: every topic of the graph, the counts in metadata.yaml match what is in it.
    bag = out / 'bag'
    with AnyReader([bag]) as reader:
        declared = {c.topic: c.msgcount for c in reader.connections}
        types = {c.topic: c.msgtype for c in reader.connections}
        read = {}
        cycles = []
        for conn, _t, raw in reader.messages():
            read[conn.topic] = read.get(conn.topic, 0) + 1
            if conn.topic == '/gait_state':
                cycles.append(reader.deserialize(raw, conn.msgtype).cycle)
    assert types['/gait_state'] == 'tigerbug_msgs/msg/GaitState'
    for topic in TOPICS:
        assert declared.get('/' + topic, 0) > 0, f'/{topic} missing from the bag: {declared}'
    assert read == declared
    steps = set(np.diff(cycles).tolist())
    assert steps <= {0, 1}, f'gait_state cycles jump by {steps - {0, 1}}: messages were lost'
    walked = cycles[-1] - cycles[0]
    assert walked >= sum(s.cycles for s in SHORT_COURSE)

    # The report and the printed summary agree.
    summary = json.loads((out / 'report' / 'summary.json').read_text())
    for name in FIGURES:
        assert (out / 'report' / name).stat().st_size > 5000, name
    assert (out / 'report' / 'report.md').is_file()
    assert summary['distance_m'] > 0.1            # 150 cycles forward at 50 mm/s, 100 sideways
    assert summary['falls'] == 0
    assert math.degrees(summary['turned_rad']) > 10.0
    m = re.search(r'distance walked\s+([\d.]+) m', text)
    assert m and float(m.group(1)) == round(summary['distance_m'], 3)
    assert re.search(r'falls\s+0$', text, re.M)
    assert re.search(r'convergence\s+\S', text)
    # the leg odometry (gait_controller's odom) against the virtual robot's ground truth
    drift = summary['odometry_drift']
    assert summary['odom_source'] == 'ground truth'
    # within what its covariance claims (it grows with the distance and the turn: honest, not tight)
    assert 0.0 < drift['end_error_m'] < 2 * drift['end_sigma_m'], drift
    # the robot model replaying the walk (MuJoCo offscreen); only a machine without OpenGL may lack it
    if summary['filmstrip_skipped'] is None:
        assert (out / 'report' / 'filmstrip.png').stat().st_size > 20000
        assert (out / 'report' / 'walk.gif').stat().st_size > 20000
    else:
        assert 'no OpenGL' in summary['filmstrip_skipped'], summary['filmstrip_skipped']
