"""The sample parameter files shipped in each package's config/ (shown in the README): every key
is a node of that package and a parameter that node declares, and every value is one it accepts."""
import importlib
from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]
NODES = {'gait_controller': 'tigerbug_control.gait_controller',
         'posture_controller': 'tigerbug_control.posture_controller',
         'ssc32_driver': 'tigerbug_driver.ssc32_driver', 'state_publisher': 'tigerbug_driver.state_publisher',
         'virtual_tigerbug': 'tigerbug_driver.virtual_tigerbug',
         'teleop_keyboard': 'tigerbug_teleop.teleop_keyboard', 'teleop_joy': 'tigerbug_teleop.teleop_joy'}


@pytest.mark.parametrize('package', ['tigerbug_control', 'tigerbug_driver', 'tigerbug_teleop'])
def test_sample_parameter_files(package):
    data = yaml.safe_load((ROOT / package / 'config' / 'params.yaml').read_text())
    assert data
    for node, section in data.items():
        module = importlib.import_module(NODES[node])
        assert module.__name__.startswith(package), f'{node} is not a node of {package}'
        declared = {p.name: p for p in module.PARAMS}
        for name, value in section['ros__parameters'].items():
            assert name in declared, f'{package}/config/params.yaml: {node} has no parameter {name!r}'
            declared[name].coerce(value)           # raises ValueError if the node would refuse it
