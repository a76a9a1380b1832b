"""The `tigerbug` command and the tools behind it (the tools layer).

    tigerbug.cli.main        argument parsing of `tigerbug` (the console script: ``tigerbug.cli:main``)
    tigerbug.cli.supervisor  `tigerbug up`: the node graph, each node its own process
    tigerbug.cli.record      `tigerbug record`: topics to a rosbag2 bag (rosbags, rclpy)
    tigerbug.cli.report      `tigerbug report`: plots and a summary of a bag (rosbags, matplotlib)
    tigerbug.cli.demo        `tigerbug demo`: the virtual TigerBug walks a course, recorded and reported

Layering: the tools may import the core library (``tigerbug``) and the ROS glue (``tigerbug.ros``);
neither of those imports the tools. rclpy is imported inside the functions that run a node.
"""
import signal as _signal
import sys as _sys

#: signals that arrived while `tigerbug up` was still importing (its first second under load):
#: remembered here, before the imports, and honoured by main() (a clean exit, no traceback)
EARLY_SIGNALS: list[int] = []


def _remember(signum, _frame) -> None:
    EARLY_SIGNALS.append(signum)


if _sys.argv[1:2] == ['up']:
    for _sig in (_signal.SIGINT, _signal.SIGTERM, _signal.SIGHUP):
        _signal.signal(_sig, _remember)

from .main import main  # noqa: E402 - after the handlers above

__all__ = ['main']
