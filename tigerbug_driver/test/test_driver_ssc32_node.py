"""ssc32_driver over DDS, writing to the SSC-32 emulator's pty: the bytes on the wire."""
import math
import random
import signal

import pytest
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from sensor_msgs.msg import JointState
from std_srvs.srv import Trigger

from tigerbug.model import JOINT_NAMES
from tigerbug.ssc32 import protocol as p
from tigerbug.ssc32.emulator import Ssc32Emulator

# Thesis Appendix B: Table B1 pins, Table B2 centres (all min 1050, max 1950); Table 1 limits.
PINS = dict(zip(JOINT_NAMES, (0, 1, 10, 17, 18, 19, 20, 21, 22, 23, 24, 25, 6, 7, 8, 3, 4, 5)))
CENTRES = dict(zip(JOINT_NAMES, (1500, 1470, 1500, 1470, 1500, 1500, 1500, 1475, 1500,
                                 1500, 1475, 1500, 1570, 1500, 1500, 1500, 1475, 1500)))
LIMITS = {'hip': 1.05, 'knee': 0.785, 'ankle': 0.785}


def eq_b1(name, angle):
    """Eq. B1 rounded to the nearest us, but never to a pulse past the joint limit."""
    lim = LIMITS[name.split('_')[1]]
    a = min(max(angle, -lim), lim)
    pw = math.floor(286.48 * a + CENTRES[name] + 0.5)
    pw = min(max(pw, math.ceil(CENTRES[name] - 286.48 * lim)), math.floor(CENTRES[name] + 286.48 * lim))
    return min(max(pw, 1050), 1950)


def capped_t(old, new, move_time=20):
    """T of a group from pulses ``old`` to ``new`` ({ch: us}): move_time_ms, or longer when the
    farthest servo needs more at max_joint_speed (9.5208 rad/s * 286.48 us/rad)."""
    need = max(abs(new[ch] - old[ch]) for ch in new) / (math.radians(545.5) * 286.48) * 1000
    return max(move_time, math.ceil(need))


def moves(emu, since=0):
    return [p.parse_group_move(line) for _, line in emu.lines(since) if line.startswith(b'#')]


class Wire:
    """Publishes joint_targets from the probe and waits for the resulting group moves."""

    def __init__(self, probe, emu):
        self.probe = probe
        self.emu = emu
        self.pub = probe.publisher(JointState, 'joint_targets')
        assert probe.wait_for(lambda: self.pub.get_subscription_count() > 0, 20), 'driver not subscribed'

    def send(self, names, positions, expect=1, timeout=10.0):
        n = self.emu.line_count
        self.pub.publish(JointState(name=list(names), position=[float(x) for x in positions]))
        if expect:
            assert self.probe.wait_for(lambda: len(moves(self.emu, n)) >= expect, timeout), \
                self.emu.lines(n)
        return moves(self.emu, n)


def last_status(diags):
    return diags[-1].status[0] if diags else None


def values(status):
    return {kv.key: kv.value for kv in status.values}


def wait_diag(probe, diags, predicate, timeout=15.0):
    ok = probe.wait_for(lambda: bool(diags) and predicate(last_status(diags)), timeout)
    assert ok, last_status(diags)
    return last_status(diags)


def test_commands_follow_eq_b1_tables_and_limits(ros_probe, ssc32_emulator, start_ssc32_driver):
    emu = ssc32_emulator
    node = start_ssc32_driver(emu.port)
    node.wait_for_output('connected to SSC32-V2.03XE')
    states = ros_probe.subscribe(JointState, 'joint_states')
    diags = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
    wire = Wire(ros_probe, emu)
    assert emu.received.startswith(b'\x1b\rVER\r')

    # the standing pose: every servo at its Table B2 centre, on its Table B1 pin, first move: no T
    (pose, t), = wire.send(JOINT_NAMES, [0.0] * 18)
    assert t is None and pose == {PINS[n]: CENTRES[n] for n in JOINT_NAMES}

    # chosen angles in a shuffled order, two of them beyond the Table 1 limits
    rng = random.Random(4)
    angles = {n: rng.uniform(-0.7, 0.7) for n in JOINT_NAMES}
    angles['leg2_knee'] = 1.3
    angles['leg4_hip'] = -2.0
    names = list(JOINT_NAMES)
    rng.shuffle(names)
    (group, t), = wire.send(names, [angles[n] for n in names])
    # move_time_ms 20, lengthened by the speed cap (a 0.7 rad step takes 74 ms at 9.52 rad/s)
    assert t == capped_t({PINS[n]: CENTRES[n] for n in JOINT_NAMES}, group) > 20
    assert group == {PINS[n]: eq_b1(n, angles[n]) for n in JOINT_NAMES}
    # 1500 + 224.9 and 1500 - 300.8, rounded inwards (1725 and 1199 would be past the limits)
    assert group[PINS['leg2_knee']] == 1500 + 224 and group[PINS['leg4_hip']] == 1500 - 300
    # only what changed goes out next time
    (group, t), = wire.send(['leg6_ankle', 'leg1_hip'], [0.5, angles['leg1_hip']])
    assert group == {5: 1643}

    # joint_states: what was commanded (clamped, in 1 us steps)
    assert ros_probe.wait_for(lambda: states and dict(zip(states[-1].name, states[-1].position))
                              .get('leg6_ankle', 0) > 0.49, 10)
    got = dict(zip(states[-1].name, states[-1].position))
    assert sorted(got) == sorted(JOINT_NAMES)
    assert got['leg2_knee'] == pytest.approx(0.785, abs=1 / 286.48)
    assert got['leg4_hip'] == pytest.approx(-1.05, abs=1 / 286.48)
    assert got['leg3_ankle'] == pytest.approx(angles['leg3_ankle'], abs=0.5 / 286.48 + 1e-6)

    # clamping is logged and diagnostics WARN while it goes on
    st = wait_diag(ros_probe, diags, lambda s: s.level == DiagnosticStatus.WARN)
    assert 'clamped' in st.message and 'leg2_knee 1.300 rad -> 0.782' in st.message, st.message
    node.wait_for_output('joint_targets clamped to the joint limits: ')
    assert 'leg4_hip -2.000 rad -> -1.047' in node.output

    # bad messages: nothing is sent for them; the node lives on; each kind of reason is logged
    n = emu.line_count
    wire.send(['leg1_hip'], [float('nan')], expect=0)
    wire.send(['leg1_hip', 'leg1_knee'], [0.1], expect=0)
    wire.send(['leg1_hip', 'leg9_knee'], [0.1, 0.1], expect=0)
    wire.send(['leg1_hip'], [float('inf')], expect=0)
    (group, t), = wire.send(['leg3_hip'], [0.2])
    assert group == {20: 1557} and moves(emu, n) == [(group, t)]
    for reason in ('leg1_hip: position nan is not finite', '2 names but 1 positions',
                   "unknown joint 'leg9_knee'"):
        node.wait_for_output(f'joint_targets rejected, nothing sent: {reason}')
    assert 'position inf' not in node.output          # the same kind as nan within 2 s: throttled

    # relax: sit down (speed-capped groups), then one line, #<ch>P0 for the 18 channels
    n = emu.line_count
    resp = ros_probe.call(Trigger, 'ssc32_driver/relax', Trigger.Request(), timeout=10)
    assert resp.success, resp.message
    assert ros_probe.wait_for(lambda: not emu.pulse_widths().any(), 2)
    sent = [line for _, line in emu.lines(n) if line.startswith(b'#')]
    assert sent[-1] == b''.join(b'#%dP0' % c for c in sorted(PINS.values())) + b'\r'
    assert all(b'T' in line for line in sent[:-1])
    # relaxed stays relaxed: targets send nothing until ~/enable
    n = emu.line_count
    wire.send(JOINT_NAMES, [0.0] * 18, expect=0)
    ros_probe.spin_for(0.3)
    assert moves(emu, n) == [] and not emu.pulse_widths().any()
    resp = ros_probe.call(Trigger, 'ssc32_driver/enable', Trigger.Request())
    assert resp.success, resp.message
    (pose, t), = wire.send(JOINT_NAMES, [0.0] * 18)
    assert t is None and pose == {PINS[n]: CENTRES[n] for n in JOINT_NAMES}

    st = wait_diag(ros_probe, diags, lambda s: values(s).get('rejected_messages') == '4'
                   and s.level == DiagnosticStatus.OK and values(s)['power'] == 'powered')
    v = values(st)
    assert st.name == 'ssc32_driver: SSC-32 link' and v['power'] == 'powered'
    assert v['link'] == 'connected' and v['port'] == emu.port and v['baud'] == '115200'
    assert v['version'] == 'SSC32-V2.03XE' and v['errors'] == '0'
    assert v['clamped_targets'] == '2' and v['last_clamp_age_s'] != 'never'

    # on_exit: hold (default) leaves the servos alone
    wire.send(JOINT_NAMES, [0.05] * 18)
    n = emu.line_count
    assert node.stop(signal.SIGINT) == 0
    # no servo command after the stop (a QP read-back query may still have gone out)
    assert moves(emu, n) == [] and emu.pulse_widths().any()


def test_custom_calibration_and_relax_on_exit(ros_probe, ssc32_emulator, start_ssc32_driver, tmp_path):
    from tigerbug.ssc32.calibration import Calibration
    cal = (Calibration.default().with_joint('leg1_hip', direction=-1, offset_us=10)
           .with_joint('leg2_hip', min_us=1400, max_us=1600))
    path = tmp_path / 'cal.yaml'
    path.write_text(cal.to_yaml())
    emu = ssc32_emulator
    node = start_ssc32_driver(emu.port, calibration=str(path), on_exit='relax', move_time_ms=0,
                              readback_hz=0.0)
    node.wait_for_output('connected to')
    wire = Wire(ros_probe, emu)
    wire.send(JOINT_NAMES, [0.0] * 18)
    (group, t), = wire.send(['leg1_hip', 'leg2_hip'], [0.3, 0.9])
    assert t == 48                # move_time_ms 0: no T, but leg2_hip's 130 us need 48 ms at the cap
    assert group == {0: round(1500 + 10 - 286.48 * 0.3), 17: 1600}
    n = emu.line_count
    assert node.stop(signal.SIGINT) == 0
    assert emu.wait_for(lambda e: e.line_count > n, 2)             # the emulator reads in its own thread
    assert emu.lines(n)[-1][1] == b''.join(b'#%dP0' % c for c in sorted(PINS.values())) + b'\r'
    assert 'on exit: servos powered down' in node.output


def test_broken_calibration_is_refused_naming_the_line(ros_domain, ssc32_emulator, start_ssc32_driver,
                                                       tmp_path):
    from tigerbug.ssc32.calibration import Calibration
    text = Calibration.default().to_yaml().replace('channel: 18', 'channel: 17')
    path = tmp_path / 'cal.yaml'
    path.write_text(text)
    line = next(i for i, s in enumerate(text.splitlines(), 1) if s.strip().startswith('leg2_knee'))
    node = start_ssc32_driver(ssc32_emulator.port, calibration=str(path))
    node.proc.wait(30)
    assert node.proc.returncode == 1
    assert f'calibration refused: {path}:{line}: leg2_knee: duplicate channel 17' in node.output
    assert 'Traceback' not in node.output
    assert not moves(ssc32_emulator) and ssc32_emulator.received == b''   # the port was never touched


@pytest.mark.parametrize('case', ['not a file', 'slope', 'hip range'])
def test_unusable_calibration_is_refused_and_nothing_sent(ros_domain, ssc32_emulator, start_ssc32_driver,
                                                          tmp_path, case):
    from tigerbug.ssc32.calibration import Calibration
    text = Calibration.default().to_yaml()
    path = tmp_path / 'cal.yaml'
    if case == 'not a file':
        value, expect = '123', 'calibration'        # an integer, not a path: no default file instead
    elif case == 'slope':
        path.write_text(text.replace('pwm_per_rad: 286.48', 'pwm_per_rad: 1.0e+308'))
        value, expect = str(path), f'{path}:5: pwm_per_rad must be a number of us/rad in 100..2000'
    else:
        path.write_text(text.replace('leg3_hip:    {channel: 20, centre_us: 1500, min_us: 1050, max_us: 1950,'
                                     ' direction:  1, offset_us: 0}',
                                     'leg3_hip:    {channel: 20, centre_us: 1500, min_us: 1050, max_us: 1950,'
                                     ' direction:  1, offset_us: 0, min_rad: 0.3, max_rad: 1.0}'))
        line = next(i for i, s in enumerate(text.splitlines(), 1) if s.strip().startswith('leg3_hip'))
        value, expect = str(path), f'{path}:{line}: leg3_hip: the standing pose (0 rad) is outside min_rad..max_rad'
    node = start_ssc32_driver(ssc32_emulator.port, calibration=value)
    node.proc.wait(30)
    assert node.proc.returncode == 1, node.output
    assert expect in node.output and 'refused' in node.output
    assert 'Traceback' not in node.output
    assert ssc32_emulator.received == b''            # the port was never touched


def test_reconnects_when_the_pty_comes_back(ros_probe, tmp_path, start_ssc32_driver):
    link = str(tmp_path / 'ssc32')
    emu = Ssc32Emulator(link_path=link).start()
    try:
        node = start_ssc32_driver(link, diagnostics_period=0.2, reconnect_max=0.5)
        node.wait_for_output('connected to')
        diags = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
        wire = Wire(ros_probe, emu)
        wire.send(JOINT_NAMES, [0.1] * 18)
        emu.stop()                                                     # unplugged
        # (under load a read-back timeout may show 'connected, recent error' first)
        st = wait_diag(ros_probe, diags, lambda s: s.level == DiagnosticStatus.ERROR
                       and values(s)['link'] != 'connected')
        wire.pub.publish(JointState(name=['leg1_knee'], position=[0.2]))   # while it is gone
        ros_probe.spin_for(0.3)
        emu = wire.emu = Ssc32Emulator(link_path=link).start()         # plugged in again
        assert ros_probe.wait_for(lambda: moves(emu), 10), emu.lines()
        (pose, t), = moves(emu)
        want = [0.1] * 18
        want[1] = 0.2
        assert t is None and pose == {PINS[n]: eq_b1(n, a) for n, a in zip(JOINT_NAMES, want)}
        assert emu.received.startswith(b'\x1b\rVER\r')
        (group, t), = wire.send(['leg1_knee'], [0.0])
        assert (group, t) == ({1: 1470}, 21)          # 57 us: 20.9 ms at the speed cap
        st = wait_diag(ros_probe, diags, lambda s: values(s)['link'] == 'connected')
        assert values(st)['connects'] == '2'
        node.wait_for_output('link lost')
    finally:
        emu.stop()


def test_missing_port_at_startup_then_the_port_appears(ros_probe, tmp_path, start_ssc32_driver):
    link = str(tmp_path / 'ssc32')
    node = start_ssc32_driver(link, diagnostics_period=0.2, reconnect_max=0.5)
    diags = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
    st = wait_diag(ros_probe, diags, lambda s: True)
    assert st.level == DiagnosticStatus.ERROR and 'No such file' in st.message
    node.wait_for_output('cannot open')
    assert node.proc.poll() is None                                    # still running
    with Ssc32Emulator(link_path=link) as emu:
        wait_diag(ros_probe, diags, lambda s: values(s)['link'] == 'connected')
        wire = Wire(ros_probe, emu)
        (pose, t), = wire.send(['leg5_hip'], [0.0])
        assert (pose, t) == ({6: 1570}, None)


def test_board_reset_is_reported_and_the_pose_resent(ros_probe, ssc32_emulator, start_ssc32_driver):
    emu = ssc32_emulator
    node = start_ssc32_driver(emu.port, readback_hz=10.0, diagnostics_period=0.2)
    node.wait_for_output('connected to')
    readback = ros_probe.subscribe(JointState, 'joint_states_readback')
    diags = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
    wire = Wire(ros_probe, emu)
    wire.send(JOINT_NAMES, [-0.2] * 18)
    assert ros_probe.wait_for(lambda: readback and not any(map(math.isnan, readback[-1].position)), 10)
    got = dict(zip(readback[-1].name, readback[-1].position))
    assert sorted(got) == sorted(JOINT_NAMES)
    assert all(abs(got[n] - (-0.2)) < 6 / 286.48 for n in JOINT_NAMES)   # QP: 10 us steps
    n = emu.line_count
    emu.brownout()
    assert ros_probe.wait_for(lambda: moves(emu, n), 10)
    (pose, t), = moves(emu, n)
    assert t is None and pose == {PINS[j]: eq_b1(j, -0.2) for j in JOINT_NAMES}
    st = wait_diag(ros_probe, diags, lambda s: values(s)['board_resets'] == '1')
    # WARN for the reset (ERROR if, on a loaded machine, a read-back also timed out meanwhile)
    assert st.level in (DiagnosticStatus.WARN, DiagnosticStatus.ERROR), st
    if st.level == DiagnosticStatus.WARN:
        assert 'board reset' in st.message
    node.wait_for_output('board reset detected')


def test_servo_power_is_latched_and_rival_publishers_hold_the_pose(ros_probe, ssc32_emulator,
                                                                   start_ssc32_driver):
    from rclpy.qos import DurabilityPolicy, QoSProfile
    from std_msgs.msg import String
    emu = ssc32_emulator
    node = start_ssc32_driver(emu.port, diagnostics_period=0.2)
    node.wait_for_output('connected to')
    diags = ros_probe.subscribe(DiagnosticArray, 'diagnostics')
    wire = Wire(ros_probe, emu)
    ros_probe.spin_for(0.5)
    # a late subscriber still gets the state (transient local)
    power = ros_probe.subscribe(String, 'servo_power',
                                QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL))
    assert ros_probe.wait_for(lambda: power and power[-1].data == 'powered', 10), power
    wire.send(JOINT_NAMES, [0.0] * 18)
    # a second publisher streams into joint_targets: nothing new goes out while both do
    rival = ros_probe.node.create_publisher(JointState, 'joint_targets', 10)   # a second DDS writer
    assert ros_probe.wait_for(lambda: rival.get_subscription_count() > 0, 10)
    n = emu.line_count
    for k in range(40):
        wire.pub.publish(JointState(name=list(JOINT_NAMES), position=[0.01] * 18))
        rival.publish(JointState(name=list(JOINT_NAMES), position=[-0.3 + 0.01 * (k % 2)] * 18))
        ros_probe.spin_for(0.02)
    assert len(moves(emu, n)) <= 1          # at most the first message, before the rival's second
    st = wait_diag(ros_probe, diags, lambda s: s.level == DiagnosticStatus.ERROR)
    assert '2 publishers on joint_targets: holding' in st.message
    node.wait_for_output('2 publishers are streaming into joint_targets')
    # the rival stops: after the window the remaining publisher drives again
    ros_probe.node.destroy_publisher(rival)
    ros_probe.spin_for(1.2)
    n = emu.line_count
    wire.send(JOINT_NAMES, [0.05] * 18)
    node.wait_for_output('one publisher on joint_targets again')
    # relax / enable publish the state
    ros_probe.call(Trigger, 'ssc32_driver/relax', Trigger.Request())
    assert ros_probe.wait_for(lambda: power[-1].data == 'relaxed', 5)
    ros_probe.call(Trigger, 'ssc32_driver/enable', Trigger.Request())
    assert ros_probe.wait_for(lambda: power[-1].data == 'powered', 5)
    emu.stop()
    assert ros_probe.wait_for(lambda: power[-1].data == 'disconnected', 5)
