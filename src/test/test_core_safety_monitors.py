"""SourceMonitor (publishers counted from their messages' sequence numbers) and ReasonThrottle."""
from tigerbug.ssc32.driver import SourceMonitor
from tigerbug.throttle import ReasonThrottle, reason_key


def test_one_publisher_is_one_stream_even_after_a_restart_or_drops():
    m = SourceMonitor(window=1.0)
    assert [m.feed(s, 0.01 * s) for s in (1, 2, 3, 5, 9)] == [1] * 5
    assert m.feed(1, 0.2) == 2                    # a restarted publisher: a second stream ...
    assert m.active(1.3) == 0 and m.feed(2, 1.3) == 1   # ... the old one expires after the window


def test_two_interleaved_publishers_are_two_streams():
    m = SourceMonitor(window=1.0)
    counts = []
    for k in range(1, 50):
        counts.append(m.feed(1000 + k, 0.02 * k))          # an old controller
        counts.append(m.feed(k, 0.02 * k + 0.01))          # a new one, started later
    assert max(counts[2:]) == 2 and m.active(1.0) == 2
    m2 = SourceMonitor()
    both = [m2.feed(k, 0.02 * k) + 0 * m2.feed(k, 0.02 * k + 0.001) for k in range(1, 20)]   # equal
    assert m2.active(0.4) == 2 and both[-1] == 2
    # the second one stops: one stream remains once the window passes
    for k in range(50, 120):
        m.feed(1000 + k, 1.0 + 0.02 * (k - 50))
    assert m.active(2.4) == 1


def test_reason_throttle_is_per_kind_with_counts():
    t = ReasonThrottle(2.0)
    assert reason_key("leg1_hip: position nan is not finite") == reason_key("leg3_hip: position inf is not finite")
    assert t.allow("unknown joint 'leg9_hip'", 0.0) == 0
    assert t.allow('2 names but 1 positions', 0.1) == 0        # another kind: its own line
    assert t.allow("unknown joint 'leg7_knee'", 0.2) is None    # same kind within 2 s
    assert t.allow("unknown joint 'x'", 0.3) is None
    assert t.allow("unknown joint 'x'", 2.5) == 2               # then one line with the count
