"""Fixtures of the tigerbug_teleop tests: the shared DDS fixtures and a pseudo-terminal."""
import pytest

from teleop_pty import PtyTeleop
from tigerbug_testing import ros_domain, ros_probe  # noqa: F401


@pytest.fixture
def teleop(ros_domain):  # noqa: F811 - the fixture imported above
    """``teleop(*ros_args)`` starts teleop_keyboard in a pty on the test's ROS domain."""
    started: list[PtyTeleop] = []

    def start(*args: str) -> PtyTeleop:
        node = PtyTeleop(ros_domain.env(), ['--ros-args', *args] if args else [])
        started.append(node)
        return node

    yield start
    for node in started:
        node.close()
