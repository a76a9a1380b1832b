"""Fixtures of the tigerbug_driver tests: leased ROS domains, an SSC-32 emulator on a pty, the node."""
import pytest

from tigerbug.ssc32.emulator import Ssc32Emulator
from tigerbug_testing import NodeProcess, ros_domain, ros_probe  # noqa: F401


@pytest.fixture
def ssc32_emulator(tmp_path):
    """A started SSC-32 emulator; ``.port`` is a symlink in the test's tmp_path."""
    with Ssc32Emulator(link_path=str(tmp_path / 'ssc32')) as emu:
        yield emu


@pytest.fixture
def start_ssc32_driver(ros_domain):
    """``start(port, **params)`` runs `ros2 run tigerbug_driver ssc32_driver` on the leased domain;
    every node it started is stopped (SIGINT) at the end of the test."""
    procs = []

    def start(port, **params):
        args = ['--ros-args', '-p', f'port:={port}']
        for key, value in params.items():
            if isinstance(value, bool):
                value = str(value).lower()
            args += ['-p', f'{key}:={value}']
        proc = NodeProcess.ros_run('tigerbug_driver', 'ssc32_driver', args, env=ros_domain.env())
        procs.append(proc)
        return proc

    yield start
    for proc in procs:
        proc.stop()
