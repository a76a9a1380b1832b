"""`tigerbug report` on a bag of a walk whose figures are known by construction (ROS-free).

The bag is written with rosbags (definitions embedded, GaitState from the repository's .msg), so
the report reads only what any rosbag2 reader could: 20 cycles of standing, 30 cycles of irregular
stepping, then a tripod gait (legs 1,3,5 / 2,4,6, 10 cycles per swing) from cycle 50 on, the body
moving at 40 mm/s along x then turning; the virtual robot's diagnostics report one fall.
"""
import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer

import tigerbug
from tigerbug.cli.record import typestore_for
from tigerbug.cli.report import load, report, summarize

REPO = Path(__file__).resolve().parents[2]
GAIT_MSG = REPO / 'tigerbug_msgs' / 'msg' / 'GaitState.msg'
RATE = 50.0
CYCLES = 300
A, B = (0, 2, 4), (1, 3, 5)          # legs 1,3,5 and 2,4,6 (0-based)
MESSY = [((0,), 20, 24), ((3,), 27, 31), ((1, 2), 33, 38), ((4, 5), 40, 45)]


def modes_at(c):
    m = [0] * 6
    if c < 50:
        for legs, a, b in MESSY:
            if a <= c <= b:
                for k in legs:
                    m[k] = 1
        return m
    group = A if ((c - 50) // 10) % 2 == 0 else B
    for k in group:
        m[k] = 1
    return m


def body_at(t):
    """x, y, yaw: 40 mm/s along x from t = 0.4 s to 4 s, then turning at 0.2 rad/s on the spot."""
    x = 0.04 * min(max(t - 0.4, 0.0), 3.6)
    yaw = 0.2 * max(t - 4.0, 0.0)
    return x, 0.0, yaw


def write_bag(path, storage=StoragePlugin.MCAP, namespace=''):
    store = typestore_for(['tigerbug_msgs/msg/GaitState', 'nav_msgs/msg/Odometry',
                           'diagnostic_msgs/msg/DiagnosticArray'], msg_files={'tigerbug_msgs/msg/GaitState': GAIT_MSG})
    T = store.types
    Time = T['builtin_interfaces/msg/Time']
    Header = T['std_msgs/msg/Header']

    def header(t):
        return Header(stamp=Time(sec=int(t), nanosec=int((t % 1) * 1e9)), frame_id='base_link')
    t0 = 1_700_000_000 * 10**9
    with Writer(path, version=9, storage_plugin=storage) as bag:
        gait = bag.add_connection(f'{namespace}/gait_state', 'tigerbug_msgs/msg/GaitState', typestore=store)
        odom = bag.add_connection(f'{namespace}/odom', 'nav_msgs/msg/Odometry', typestore=store)
        diag = bag.add_connection(f'{namespace}/diagnostics', 'diagnostic_msgs/msg/DiagnosticArray', typestore=store)
        for c in range(CYCLES):
            t = c / RATE
            walking = c >= 20
            msg = T['tigerbug_msgs/msg/GaitState'](
                header=header(t), gait='free', leg_mode=np.array(modes_at(c), dtype=np.uint8),
                restrictedness=np.array([0.1 + 0.001 * ((c + 7 * k) % 100) for k in range(6)]),
                cycle=c, pattern='tripod' if c >= 130 else '', stability_margin=0.03 - 0.0001 * (c % 10),
                state='walking' if walking else 'standing', vx=0.04 if walking else 0.0, vy=0.0, wz=0.0,
                phase=np.full(6, np.nan), converged_cycle=130 if c >= 130 else 0)
            bag.write(gait, t0 + int(t * 1e9), store.serialize_cdr(msg, 'tigerbug_msgs/msg/GaitState'))
            if c % 2 == 0:
                x, y, yaw = body_at(t)
                pose = T['geometry_msgs/msg/Pose'](
                    position=T['geometry_msgs/msg/Point'](x=x, y=y, z=0.1),
                    orientation=T['geometry_msgs/msg/Quaternion'](x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)))
                V3 = T['geometry_msgs/msg/Vector3']
                twist = T['geometry_msgs/msg/Twist'](linear=V3(x=0.04, y=0.0, z=0.0), angular=V3(x=0.0, y=0.0, z=0.0))
                o = T['nav_msgs/msg/Odometry'](
                    header=header(t), child_frame_id='base_link',
                    pose=T['geometry_msgs/msg/PoseWithCovariance'](pose=pose, covariance=np.zeros(36)),
                    twist=T['geometry_msgs/msg/TwistWithCovariance'](twist=twist, covariance=np.zeros(36)))
                bag.write(odom, t0 + int(t * 1e9) + 1000, store.serialize_cdr(o, 'nav_msgs/msg/Odometry'))
            if c % 50 == 0:
                KV = T['diagnostic_msgs/msg/KeyValue']
                status = T['diagnostic_msgs/msg/DiagnosticStatus'](
                    level=0, name='virtual_tigerbug: body', message='ok', hardware_id='sim',
                    values=[KV(key='falls', value=str(1 if c >= 150 else 0))])
                d = T['diagnostic_msgs/msg/DiagnosticArray'](header=header(t), status=[status])
                bag.write(diag, t0 + int(t * 1e9) + 2000, store.serialize_cdr(d, 'diagnostic_msgs/msg/DiagnosticArray'))
    return path


@pytest.fixture(scope='module')
def bag(tmp_path_factory):
    return write_bag(tmp_path_factory.mktemp('bags') / 'walk')


def test_the_walk_is_read_back_from_the_bag(bag):
    w = load(bag)
    assert w.topics == {'/gait_state': CYCLES, '/odom': CYCLES // 2, '/diagnostics': CYCLES // 50}
    assert list(w.cycle) == list(range(CYCLES))
    assert w.modes.shape == (CYCLES, 6) and list(w.modes[55]) == modes_at(55)
    assert w.falls == 1


def test_summary_figures_match_the_construction(bag):
    s = summarize(load(bag))
    conv = s['convergence']
    # 5.4.1: the tripod support sequence (A, B) repeated 4 times from cycle 50: 8 swings of 10 cycles
    assert conv['pattern'] == 'tripod'
    assert conv['onset_cycle'] == 50 and conv['detected_cycle'] == 130
    assert conv['cycles_to_converge'] == 130 - 20            # counted from the first walking cycle
    assert conv['controller_pattern'] == 'tripod' and conv['controller_converged_cycle'] == 130
    assert s['distance_m'] == pytest.approx(0.04 * 3.6, abs=1e-3)
    assert s['turned_rad'] == pytest.approx(0.2 * (298 / RATE - 4.0), abs=1e-3)
    assert s['walking_cycles'] == CYCLES - 20
    # tripod: each leg half of the time in stance (the irregular start pulls it up a little)
    assert all(0.5 <= b <= 0.62 for b in s['duty_factor']), s['duty_factor']
    assert s['stability_margin_min_m'] == pytest.approx(0.0291)
    assert s['unstable_cycles'] == 0 and s['falls'] == 1
    assert s['max_speed_m_s'] == pytest.approx(0.04, rel=0.05)


def test_report_writes_plots_and_a_one_page_summary(bag, tmp_path):
    out, summary = report(bag, tmp_path / 'rep')
    for name in ('gait_diagram.png', 'restrictedness.png', 'path.png', 'speed.png', 'stability.png'):
        data = (out / name).read_bytes()
        assert data[:8] == b'\x89PNG\r\n\x1a\n' and len(data) > 5000, name
        assert name in summary['figures']
    md = (out / 'report.md').read_text()
    assert 'tripod after 110 cycles' in md and '| falls | 1 |' in md and '![gait_diagram](gait_diagram.png)' in md
    assert json.loads((out / 'summary.json').read_text())['convergence']['onset_cycle'] == 50


def test_report_command_on_a_namespaced_sqlite3_bag(tmp_path):
    bag = write_bag(tmp_path / 'ns_walk', storage=StoragePlugin.SQLITE3, namespace='/bug2')
    env = {'PYTHONPATH': str(Path(tigerbug.__file__).parent.parent), 'PATH': '/usr/bin:/bin',
           'MPLBACKEND': 'Agg', 'HOME': str(tmp_path)}
    out = subprocess.run([sys.executable, '-m', 'tigerbug.cli', 'report', str(bag), '-o', str(tmp_path / 'r')],
                         capture_output=True, text=True, timeout=120, env=env)
    assert out.returncode == 0, out.stderr
    assert 'convergence: tripod after 110 cycles' in out.stdout and 'falls: 1' in out.stdout
    assert (tmp_path / 'r' / 'path.png').is_file()
    bad = subprocess.run([sys.executable, '-m', 'tigerbug.cli', 'report', str(tmp_path / 'nope')],
                         capture_output=True, text=True, timeout=60, env=env)
    assert bad.returncode == 1 and 'tigerbug report' in bad.stderr
