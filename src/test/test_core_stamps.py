"""A TwistStamped's header honoured (tigerbug.ros.stamps): zero, stale and future stamps refused
with the reason; fresh ones within the tolerances taken."""
from tigerbug.ros.stamps import stamp_problem


def test_stamp_problem():
    assert stamp_problem(100.0, 100.1, 0.5, 0.2) is None
    assert stamp_problem(100.15, 100.0, 0.5, 0.2) is None          # a little ahead: clock skew
    assert 'never set' in stamp_problem(0.0, 100.0, 0.5, 0.2)
    assert 'stale' in stamp_problem(99.0, 100.0, 0.5, 0.2)
    assert 'in the future' in stamp_problem(101.0, 100.0, 0.5, 0.2)
