"""Subscriptions whose callback gets each message's ``MessageInfo`` on every rclpy executor.

    subscribe_with_info(node, JointState, 'joint_targets', on_targets, 10)
    def on_targets(msg, info): info['publication_sequence_number'] ...

rclpy decides from a callback's signature whether it takes (msg, info). Its wait-set executors
then call ``callback(msg, info)``; the events executor of rclpy 7.1 (Jazzy,
``rclpy.experimental.EventsExecutor``, what ``tigerbug.ros.main.run_node`` spins nodes with) calls
such a callback with one argument, the (msg, info) pair, and a two-argument callback fails inside
it ("SystemError: null argument to internal routine"). The adapter here takes either form, and
the subscription is marked as one with message info, so the sequence numbers arrive under both
executors without giving up the events executor's lower cost per message.
"""
from __future__ import annotations

from typing import Any, Callable


def subscribe_with_info(node, msg_type, topic: str, callback: Callable[[Any, Any], None], qos, **kw):
    """``node.create_subscription`` for a ``callback(msg, info)`` (``info`` the MessageInfo dict,
    None where the executor gave none)."""
    def adapter(msg, info=None):
        if info is None and isinstance(msg, tuple) and len(msg) == 2:
            msg, info = msg                 # the events executor's one argument: (msg, info)
        callback(msg, info)

    sub = node.create_subscription(msg_type, topic, adapter, qos, **kw)
    with_info = getattr(type(sub), 'CallbackType', None)
    if with_info is not None and hasattr(sub, '_callback_type'):
        sub._callback_type = with_info.WithMessageInfo     # the adapter binds one argument or two
    return sub
