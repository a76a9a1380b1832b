"""Publishing diagnostic_msgs/DiagnosticArray on `diagnostics`, the way diagnostic_updater does."""
from __future__ import annotations

from typing import Callable

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue

OK = DiagnosticStatus.OK
WARN = DiagnosticStatus.WARN
ERROR = DiagnosticStatus.ERROR
STALE = DiagnosticStatus.STALE


def status(name: str, level, message: str, hardware_id: str = 'tigerbug', **values) -> DiagnosticStatus:
    """A DiagnosticStatus; ``level`` is OK / WARN / ERROR / STALE (or 0..3)."""
    if not isinstance(level, bytes):
        level = bytes([int(level)])
    s = DiagnosticStatus(level=level, name=name, message=message, hardware_id=hardware_id)
    s.values = [KeyValue(key=k, value=str(v)) for k, v in values.items()]
    return s


class Diagnostics:
    """Calls ``report()`` every ``period`` s and publishes what it returns on `diagnostics`.

    ``report`` returns a DiagnosticStatus or a list of them (see ``status``)."""

    def __init__(self, node, report: Callable[[], DiagnosticStatus | list[DiagnosticStatus]],
                 period: float = 1.0):
        self._node = node
        self._report = report
        self._pub = node.create_publisher(DiagnosticArray, 'diagnostics', 10)
        self._timer = node.create_timer(period, self.publish)

    def publish(self) -> None:
        statuses = self._report()
        if isinstance(statuses, DiagnosticStatus):
            statuses = [statuses]
        msg = DiagnosticArray()
        msg.header.stamp = self._node.get_clock().now().to_msg()
        msg.status = list(statuses)
        self._pub.publish(msg)
