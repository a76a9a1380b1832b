"""The parameter file `tigerbug tune` writes (tigerbug.tune.report.write_params_file) is one that a
real gait_controller, started as `ros2 run ... --ros-args --params-file FILE` (what `tigerbug up
--params FILE` does for every node), loads: in a namespace too, every value as written."""
from __future__ import annotations

from tigerbug.tune.report import node_parameters, write_params_file
from tigerbug_testing import NodeProcess

TUNED = {'gait': 'free', 'max_restrictedness': 1.137, 'step_length': 0.00712, 'swing_distance': 0.04436,
         'foot_height': 0.02651, 'smoothing': 0.0831, 'rate_hz': 20.0, 'free.near_band': 0.1234,
         'free.priority': 'adaptive', 'free.swing_pace': 1.5, 'free.yield_to_restricted': False, 'free.stagger': True}


def test_gait_controller_loads_the_tuned_parameter_file(tmp_path, ros_probe, ros_domain):
    from rcl_interfaces.msg import ParameterType
    from rcl_interfaces.srv import GetParameters
    from tigerbug_msgs.msg import GaitState
    path = tmp_path / 'best_params.yaml'
    write_params_file(path, TUNED, ['tuned by a test'])
    expected = node_parameters(TUNED)
    assert expected['max_linear_speed'] >= 0.00712 * 20.0
    states = ros_probe.subscribe(GaitState, '/tuned/gait_state')
    proc = NodeProcess.ros_run('tigerbug_control', 'gait_controller',
                               ['--ros-args', '-r', '__ns:=/tuned', '--params-file', str(path),
                                '-p', 'stand_time:=0.6', '-p', 'startup_hold:=0.2'], env=ros_domain.env())
    try:
        req = GetParameters.Request(names=list(expected))
        values = ros_probe.call(GetParameters, '/tuned/gait_controller/get_parameters', req, timeout=30.0).values
        got = {}
        for name, v in zip(expected, values):
            got[name] = {ParameterType.PARAMETER_STRING: v.string_value, ParameterType.PARAMETER_BOOL: v.bool_value,
                         ParameterType.PARAMETER_DOUBLE: v.double_value}[v.type]
        assert got == expected
        # the controller runs with them: the free gait, at 20 Hz, nothing refused
        assert ros_probe.wait_for(lambda: any(s.gait == 'free' for s in states), 30.0), proc.output
        assert 'rejected' not in proc.output and 'using the default' not in proc.output, proc.output
    finally:
        code = proc.stop()
    assert code == 0, proc.output
    assert 'Traceback' not in proc.output, proc.output
