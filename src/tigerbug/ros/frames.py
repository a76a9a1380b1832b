"""Frame names under a prefix, so that two robots in one graph do not share TF frames.

Every TigerBug node declares ``frame_prefix`` (like robot_state_publisher's parameter of that name;
`tigerbug up --namespace NS` sets it to ``NS/``) and puts ``frame(prefix, name)`` in every header
and transform it publishes.
"""
from __future__ import annotations

from .params import Param


def _valid_prefix(value: str) -> str | None:
    if value and (value.startswith('/') or ' ' in value):
        return f'frame_prefix {value!r} must not start with / nor contain spaces (e.g. robot1/)'
    return None


FRAME_PREFIX = Param('frame_prefix', '', 'prefix of every frame id this node publishes (e.g. robot1/; '
                     '`tigerbug up --namespace NS` sets NS/)', read_only=True, validator=_valid_prefix)


def frame(prefix: str, name: str) -> str:
    """``name`` under ``prefix`` (a name that already carries the prefix is left alone)."""
    if not prefix or name.startswith(prefix):
        return name
    return prefix + name


def unprefixed(prefix: str, name: str) -> str:
    """``name`` without ``prefix`` (and without a leading /, as tf2 strips it)."""
    name = name.lstrip('/')
    return name[len(prefix):] if prefix and name.startswith(prefix) else name
