"""`tigerbug up` and `tigerbug run` as command lines, against a stand-in ament prefix.

The prefix holds small Python scripts at ``lib/<pkg>/<exe>`` (as colcon installs the real nodes),
registered in the ament index, so this tests how the command resolves executables, builds the
``--ros-args`` of each node, waits for the virtual robot's port, and stops the graph on SIGINT --
without ROS. The real graph: tigerbug_driver/test/test_driver_cli_up.py.
"""
import os
import shlex
import signal
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import pytest

import tigerbug
from tigerbug.cli.supervisor import parse_node_param, tigerbug_graph

STANDIN = textwrap.dedent('''\
    #!{python}
    import os, signal, sys, time
    name = os.path.basename(sys.argv[0])
    with open(os.environ['STANDIN_LOG'], 'a') as f:
        f.write(name + ' ' + repr(sys.argv[1:]) + '\\n')
    args = sys.argv[1:]
    if name == 'virtual_tigerbug':
        link = [a.split(':=', 1)[1] for a in args if a.startswith('port_link:=')][0]
        time.sleep(0.3)
        os.symlink('/dev/null', link)
    def bye(*_):
        print(name, 'shutting down', flush=True)
        sys.exit(0)
    signal.signal(signal.SIGINT, bye)
    signal.pthread_sigmask(signal.SIG_UNBLOCK, {{signal.SIGINT}})   # as a TigerBug node does: `up` blocks it
    print(name, 'up', flush=True)
    while True:
        time.sleep(0.05)
''')

EXECUTABLES = {'tigerbug_driver': ['ssc32_driver', 'virtual_tigerbug', 'state_publisher'],
               'tigerbug_control': ['gait_controller', 'posture_controller'],
               'tigerbug_teleop': ['teleop_keyboard']}


@pytest.fixture
def prefix(tmp_path):
    root = tmp_path / 'prefix'
    for pkg, exes in EXECUTABLES.items():
        index = root / 'share' / 'ament_index' / 'resource_index' / 'packages'
        index.mkdir(parents=True, exist_ok=True)
        (index / pkg).write_text('')
        (root / 'lib' / pkg).mkdir(parents=True)
        for exe in exes:
            path = root / 'lib' / pkg / exe
            path.write_text(STANDIN.format(python=sys.executable))
            path.chmod(0o755)
    return root


def cli_env(prefix, tmp_path):
    env = dict(os.environ)
    env['AMENT_PREFIX_PATH'] = str(prefix)
    env['PYTHONPATH'] = os.pathsep.join([str(Path(tigerbug.__file__).parent.parent), env.get('PYTHONPATH', '')])
    env['STANDIN_LOG'] = str(tmp_path / 'argv.log')
    env['PYTHONUNBUFFERED'] = '1'
    return env


def tigerbug_cmd(*args):
    return [sys.executable, '-m', 'tigerbug.cli', *args]


def test_dry_run_shows_ros2_run_command_lines_with_ros_args(prefix, tmp_path):
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters: {}\n')
    out = subprocess.run(tigerbug_cmd('up', '--sim', '--gait', 'free', '--namespace', 'bug1', '--params', str(params),
                                      '-p', 'gait_controller:rate_hz:=40', '-p', 'use_sim_time:=false', '--dry-run'),
                         env=cli_env(prefix, tmp_path), capture_output=True, text=True, timeout=60)
    assert out.returncode == 0, out.stderr
    cmds = {line.split(': ', 1)[0]: shlex.split(line.split(': ', 1)[1]) for line in out.stdout.splitlines()}
    assert list(cmds) == ['virtual_tigerbug', 'ssc32_driver', 'state_publisher', 'posture_controller',
                          'gait_controller']
    gait = cmds['gait_controller']
    assert gait[0] == str(prefix / 'lib' / 'tigerbug_control' / 'gait_controller')
    assert gait[1] == '--ros-args'
    ros = gait[2:]
    assert ['-r', '__ns:=/bug1'] == ros[0:2]
    assert ros[2] == '--params-file' and Path(ros[3]).name == 'params.yaml'   # the namespaced copy
    assert {'gait:=free', 'rate_hz:=40', 'use_sim_time:=false', 'frame_prefix:=bug1/'} == {
        ros[i + 1] for i in range(4, len(ros), 2)}
    assert 'frame_prefix:=bug1/' not in cmds['ssc32_driver']      # it has no frames
    link = [a for a in cmds['virtual_tigerbug'] if a.startswith('port_link:=')][0].split(':=')[1]
    assert f'port:={link}' in cmds['ssc32_driver']
    assert 'rate_hz:=40' not in cmds['ssc32_driver']          # a per-node parameter stays on its node


def test_one_process_gives_each_robot_side_node_its_own_command_line(prefix, tmp_path):
    """--one-process: one robot_side process whose --node groups are exactly the arguments the
    three separate processes get (namespace, parameter file, remaps, per-node -p), in start order."""
    standin = prefix / 'lib' / 'tigerbug_control' / 'robot_side'
    standin.write_text(STANDIN.format(python=sys.executable))
    standin.chmod(0o755)
    params = tmp_path / 'p.yaml'
    params.write_text('/**:\n  ros__parameters: {}\n')
    common = ('up', '--sim', '--gait', 'free', '--namespace', 'bug1', '--params', str(params), '-r', 'cmd_vel:=/nav/cmd_vel',
              '-p', 'gait_controller:rate_hz:=40', '-p', 'use_sim_time:=false', '--dry-run')

    def commands(*extra):
        out = subprocess.run(tigerbug_cmd(*common, *extra), env=cli_env(prefix, tmp_path), capture_output=True,
                             text=True, timeout=60)
        assert out.returncode == 0, out.stderr
        return {line.split(': ', 1)[0]: shlex.split(line.split(': ', 1)[1]) for line in out.stdout.splitlines()}
    apart, together = commands(), commands('--one-process')
    assert list(together) == ['virtual_tigerbug', 'robot_side', 'state_publisher']
    robot = together['robot_side']
    assert robot[0] == str(prefix / 'lib' / 'tigerbug_control' / 'robot_side')
    starts = [i for i, a in enumerate(robot) if a == '--node'] + [len(robot)]
    groups = {robot[i + 1]: robot[i + 2:j] for i, j in zip(starts, starts[1:])}
    assert list(groups) == ['ssc32_driver', 'posture_controller', 'gait_controller']

    def same_but_workdir(args):      # each run has its own work directory (port link, params copy)
        return [Path(a).name if '/tigerbug-' in a else a.split('/tigerbug-')[0] for a in args]
    for name, args in groups.items():
        assert same_but_workdir(args) == same_but_workdir(apart[name][1:]), name
    assert together['virtual_tigerbug'][1:] and same_but_workdir(together['virtual_tigerbug']) == \
        same_but_workdir(apart['virtual_tigerbug'])
    specs = tigerbug_graph(sim=True, one_process=True, teleop=True, ament_prefix_path=str(prefix),
                           params=['ssc32_driver:on_exit:=relax'])
    by_name = {s.name: s for s in specs}
    assert set(by_name) == {'virtual_tigerbug', 'robot_side', 'state_publisher', 'teleop_keyboard'}
    assert by_name['teleop_keyboard'].stage < by_name['robot_side'].stage < by_name['virtual_tigerbug'].stage
    assert by_name['robot_side'].python_node and 'on_exit:=relax' in by_name['robot_side'].command
    with pytest.raises(ValueError, match='unknown node'):
        tigerbug_graph(sim=True, one_process=True, ament_prefix_path=str(prefix), params=['robot_sid:x:=1'])


def test_port_goes_to_the_driver_and_teleop_is_in_the_foreground(prefix):
    specs = tigerbug_graph(port='/dev/ttyACM3', teleop=True, on_exit='relax', ament_prefix_path=str(prefix))
    by_name = {s.name: s for s in specs}
    assert 'virtual_tigerbug' not in by_name
    assert by_name['ssc32_driver'].command[-4:] == ['-p', 'port:=/dev/ttyACM3', '-p', 'on_exit:=relax']
    assert by_name['teleop_keyboard'].foreground and not by_name['gait_controller'].foreground
    assert by_name['teleop_keyboard'].stage < by_name['gait_controller'].stage < by_name['ssc32_driver'].stage


def test_physics_and_terrain_go_to_the_virtual_robot(prefix, tmp_path, monkeypatch):
    course = tmp_path / 'course.yaml'
    course.write_text('kind: steps\nheight: 0.04\n')
    monkeypatch.chdir(tmp_path)
    specs = tigerbug_graph(sim=True, physics='kinematic', terrain='course.yaml', workdir=str(tmp_path),
                           ament_prefix_path=str(prefix))
    vt = {s.name: s for s in specs}['virtual_tigerbug'].command
    assert 'physics:=kinematic' in vt and f'terrain:={course}' in vt       # a file by its full path
    specs = tigerbug_graph(sim=True, terrain='rubble', workdir=str(tmp_path), ament_prefix_path=str(prefix))
    assert 'terrain:=rubble' in {s.name: s for s in specs}['virtual_tigerbug'].command
    with pytest.raises(ValueError, match='need --sim'):
        tigerbug_graph(terrain='rubble', ament_prefix_path=str(prefix))


def test_bad_arguments_are_refused(prefix):
    with pytest.raises(ValueError):
        tigerbug_graph(sim=True, port='/dev/ttyUSB0', ament_prefix_path=str(prefix))
    with pytest.raises(ValueError, match='unknown node'):
        tigerbug_graph(params=['gait_controler:rate_hz:=5'], ament_prefix_path=str(prefix))
    with pytest.raises(ValueError):
        parse_node_param('rate_hz=5')
    assert parse_node_param('gait_controller:gait:=free') == ('gait_controller', 'gait', 'free')
    assert parse_node_param('port:=/dev/tty:X') == (None, 'port', '/dev/tty:X')


def test_up_sim_starts_the_graph_waits_for_the_port_and_stops_on_sigint(prefix, tmp_path):
    env = cli_env(prefix, tmp_path)
    proc = subprocess.Popen(tigerbug_cmd('up', '--sim', '--gait', 'wave'), env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True)
    lines = []
    threading.Thread(target=lambda: lines.extend(proc.stdout), daemon=True).start()
    deadline = time.monotonic() + 30
    while sum(line.rstrip().endswith(' up') for line in lines) < 5 and time.monotonic() < deadline:
        time.sleep(0.05)
    proc.send_signal(signal.SIGINT)
    assert proc.wait(30) == 0, ''.join(lines)
    text = ''.join(lines)
    for name in ('virtual_tigerbug', 'ssc32_driver', 'state_publisher', 'posture_controller', 'gait_controller'):
        assert f'[{name}]' in text and f'{name} shutting down' in text
    started = [line.split()[0] for line in (tmp_path / 'argv.log').read_text().splitlines()]
    assert started[0] == 'virtual_tigerbug'          # the driver only starts once the port exists
    assert 'all 5 running nodes stopped cleanly' in text


def test_up_exits_non_zero_when_a_node_is_missing(prefix, tmp_path):
    (prefix / 'lib' / 'tigerbug_control' / 'posture_controller').unlink()
    out = subprocess.run(tigerbug_cmd('up', '--sim'), env=cli_env(prefix, tmp_path),
                         capture_output=True, text=True, timeout=60)
    assert out.returncode == 1
    assert "no executable 'posture_controller' in package 'tigerbug_control' (found: gait_controller)" in out.stderr
    assert not (tmp_path / 'argv.log').exists()          # nothing was started
    # --teleop reads the keyboard: without a terminal it is refused up front
    out = subprocess.run(tigerbug_cmd('up', '--sim', '--teleop'), env=cli_env(prefix, tmp_path),
                         capture_output=True, text=True, timeout=60, stdin=subprocess.DEVNULL)
    assert out.returncode == 1 and '--teleop needs a terminal' in out.stderr


def test_run_resolves_and_execs_like_ros2_run(prefix, tmp_path):
    env = cli_env(prefix, tmp_path)
    proc = subprocess.Popen(tigerbug_cmd('run', 'tigerbug_control', 'gait_controller', '--ros-args', '-p', 'gait:=wave'),
                            env=env, stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == 'gait_controller up'
    proc.send_signal(signal.SIGINT)          # the same process: exec, not a child
    assert proc.wait(20) == 0
    assert (tmp_path / 'argv.log').read_text().split(maxsplit=1) == [
        'gait_controller', "['--ros-args', '-p', 'gait:=wave']\n"]
    missing = subprocess.run(tigerbug_cmd('run', 'tigerbug_control', 'nope'), env=env, capture_output=True,
                             text=True, timeout=30)
    assert missing.returncode == 1 and "no executable 'nope'" in missing.stderr


def test_remaps_and_a_parameter_file_under_a_namespace(prefix, tmp_path):
    """-r goes to every node; plain node-name keys of --params name the nodes in the namespace
    (rcl matches the fully qualified name: `gait_controller:` alone would set nothing under /bug1);
    a key that matches no node is reported."""
    import yaml
    params = tmp_path / 'p.yaml'
    params.write_text('gait_controller:\n  ros__parameters: {rate_hz: 40}\n'
                      'gait_controler:\n  ros__parameters: {gait: wave}\n'
                      '/**:\n  ros__parameters: {use_sim_time: false}\n')
    warnings = []
    specs = tigerbug_graph(sim=True, namespace='bug1', params_file=str(params), remaps=['cmd_vel:=/nav/cmd_vel'],
                           workdir=str(tmp_path), ament_prefix_path=str(prefix), warn=warnings.append)
    for spec in specs:
        i = spec.command.index('cmd_vel:=/nav/cmd_vel')
        assert spec.command[i - 1] == '-r'
    used = yaml.safe_load((tmp_path / 'params.yaml').read_text())
    assert used['/bug1/gait_controller'] == {'ros__parameters': {'rate_hz': 40}}
    assert used['/**'] == {'ros__parameters': {'use_sim_time': False}}
    assert len(warnings) == 1 and "'gait_controler' matches no node" in warnings[0]
    with pytest.raises(ValueError, match='FROM:=TO'):
        tigerbug_graph(sim=True, remaps=['cmd_vel=/x'], workdir=str(tmp_path), ament_prefix_path=str(prefix))
    params.write_text('gait_controller: {rate_hz: 40}\n')            # no ros__parameters
    with pytest.raises(ValueError, match='ros__parameters'):
        tigerbug_graph(sim=True, params_file=str(params), workdir=str(tmp_path), ament_prefix_path=str(prefix))


def test_robot_state_publisher_is_used_where_installed(prefix, tmp_path):
    """A full Jazzy has robot_state_publisher: it gets the installed URDF and the frame prefix."""
    import yaml
    index = prefix / 'share' / 'ament_index' / 'resource_index' / 'packages'
    (index / 'robot_state_publisher').write_text('')
    exe = prefix / 'lib' / 'robot_state_publisher' / 'robot_state_publisher'
    exe.parent.mkdir(parents=True)
    exe.write_text(STANDIN.format(python=sys.executable))
    exe.chmod(0o755)
    (prefix / 'share' / 'tigerbug_driver' / 'urdf').mkdir(parents=True)
    (prefix / 'share' / 'tigerbug_driver' / 'urdf' / 'tigerbug.urdf').write_text('<robot name="tigerbug"/>')
    specs = {s.name: s for s in tigerbug_graph(namespace='bug2', workdir=str(tmp_path),
                                               ament_prefix_path=str(prefix))}
    assert 'state_publisher' not in specs
    cmd = specs['robot_state_publisher'].command
    rsp = yaml.safe_load(Path(cmd[cmd.index('--params-file') + 1]).read_text())['/**']['ros__parameters']
    assert rsp == {'robot_description': '<robot name="tigerbug"/>', 'frame_prefix': 'bug2/'}
