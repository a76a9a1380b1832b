"""Every executable of docs/interface.md is installed where `ros2 run` looks for it and starts and stops
cleanly on SIGINT; the `tigerbug` command is on PATH."""
import os
import pty
import shutil
import signal
import subprocess
import time

import pytest

from tigerbug.ros.ament import ExecutableNotFound, find_executable, package_prefix
from tigerbug_testing import NodeProcess

EXECUTABLES = [
    ('tigerbug_teleop', 'teleop_keyboard'),
    ('tigerbug_control', 'gait_controller'),
    ('tigerbug_control', 'posture_controller'),
    ('tigerbug_driver', 'ssc32_driver'),
    ('tigerbug_driver', 'virtual_tigerbug'),
    ('tigerbug_driver', 'state_publisher'),
    ('tigerbug_teleop', 'teleop_joy'),
]


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_executable_is_where_ros2_run_finds_it(package, executable):
    path = find_executable(package, executable)
    assert path == package_prefix(package) / 'lib' / package / executable
    assert (package_prefix(package) / 'share' / 'ament_index' / 'resource_index' / 'packages' / package).is_file()
    assert os.access(path, os.X_OK)


def test_robot_side_is_where_ros2_run_finds_it_and_refuses_a_bad_command_line():
    """robot_side (`tigerbug up --one-process`) takes ``--node NAME [ARGS]`` groups only."""
    path = find_executable('tigerbug_control', 'robot_side')
    assert path == package_prefix('tigerbug_control') / 'lib' / 'tigerbug_control' / 'robot_side'
    for argv, why in [([], 'no --node given'), (['--node', 'teleop_joy'], "unknown node 'teleop_joy'"),
                      (['--ros-args', '-p', 'x:=1'], 'expected --node NAME'),
                      (['--node', 'gait_controller', '--node', 'gait_controller'], 'given twice')]:
        out = subprocess.run([str(path), *argv], capture_output=True, text=True, timeout=60)
        assert out.returncode == 2 and why in out.stderr and 'usage: robot_side' in out.stderr, out.stderr
        assert 'Traceback' not in out.stderr


def test_unknown_executable_is_a_clear_error():
    with pytest.raises(ExecutableNotFound, match='gait_controller'):
        find_executable('tigerbug_control', 'no_such_node')
    with pytest.raises(ExecutableNotFound, match='AMENT_PREFIX_PATH'):
        find_executable('no_such_package', 'x')


def test_tigerbug_command_is_on_path():
    assert shutil.which('tigerbug'), 'tigerbug not on PATH after sourcing install/setup.bash'
    out = subprocess.run(['tigerbug', '--help'], capture_output=True, text=True, timeout=60)
    assert out.returncode == 0 and 'usage' in out.stdout.lower()


def node_args(executable, tmp_path):
    if executable == 'virtual_tigerbug':
        return ['--ros-args', '-p', f'port_link:={tmp_path / "ssc32"}']
    if executable == 'ssc32_driver':
        return ['--ros-args', '-p', f'port:={tmp_path / "no_such_port"}']
    return []


@pytest.mark.parametrize('package,executable', EXECUTABLES)
def test_node_starts_and_stops_cleanly_on_sigint(package, executable, ros_probe, ros_domain, tmp_path):
    args = node_args(executable, tmp_path)
    if executable == 'teleop_keyboard':           # needs a terminal
        master, slave = pty.openpty()
        proc = NodeProcess.ros_run(package, executable, args, env=ros_domain.env(), stdin=slave)
        os.close(slave)
    else:
        master = None
        proc = NodeProcess.ros_run(package, executable, args, env=ros_domain.env())
    try:
        up = ros_probe.wait_for(lambda: executable in ros_probe.node.get_node_names(), timeout=30)
        assert up, f'{executable} never appeared on the ROS graph; output:\n{proc.output}'
        time.sleep(0.5)
        assert proc.proc.poll() is None, f'{executable} exited early:\n{proc.output}'
        t0 = time.monotonic()
        code = proc.stop(signal.SIGINT, timeout=10)
        assert code == 0, f'{executable} exit code {code} on SIGINT; output:\n{proc.output}'
        assert time.monotonic() - t0 < 10
        assert 'Traceback' not in proc.output, proc.output
    finally:
        proc.stop(signal.SIGKILL)
        if master is not None:
            os.close(master)
