"""Is a stamped command fresh? (the header of TwistStamped on cmd_vel, honoured)."""
from __future__ import annotations


def stamp_problem(stamp: float, now: float, max_age: float, max_future: float) -> str | None:
    """None if a message stamped ``stamp`` (s, the sender's clock) may be used at ``now`` (s, this
    node's clock), else why not: a zero stamp (never set), older than ``max_age`` or more than
    ``max_future`` ahead (the clocks of two machines disagree; synchronise them, e.g. chrony)."""
    if stamp == 0.0:
        return ('header.stamp is 0 (never set): stamp it with the time of sending '
                '(ros2 topic pub: header: {stamp: now}, or "auto")')
    age = now - stamp
    if age > max_age:
        return f'stamped {age:.3f} s ago, older than {max_age:g} s (stale)'
    if -age > max_future:
        return (f'stamped {-age:.3f} s in the future, more than {max_future:g} s ahead (are the '
                'clocks of the two machines synchronised?)')
    return None
