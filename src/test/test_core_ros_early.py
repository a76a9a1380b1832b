"""A Ctrl-C while a node package is still importing (tigerbug.ros.early): a node's process exits 0
at once without a traceback; the same package imported as a library keeps Python's handler."""
import subprocess
import sys

import pytest

CODE = """
import os, signal, sys, time
sys.argv[0] = sys.argv[1]
import {package}
os.kill(os.getpid(), signal.{signal})
time.sleep(2)
print('still running')
"""


@pytest.mark.parametrize('package', ['tigerbug_control', 'tigerbug_driver', 'tigerbug_teleop'])
@pytest.mark.parametrize('sig', ['SIGINT', 'SIGTERM'])
def test_a_signal_while_a_node_imports_exits_zero(package, sig):
    node = f'/opt/ws/install/{package}/lib/{package}/some_node'        # how `ros2 run` starts it
    run = subprocess.run([sys.executable, '-c', CODE.format(package=package, signal=sig), node],
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and run.stdout == '' and 'Traceback' not in run.stderr, run


def test_imported_as_a_library_the_handlers_stay():
    run = subprocess.run([sys.executable, '-c', CODE.format(package='tigerbug_driver', signal='SIGINT'),
                          '/usr/bin/pytest'], capture_output=True, text=True, timeout=60)
    assert run.returncode != 0 and 'KeyboardInterrupt' in run.stderr, run
