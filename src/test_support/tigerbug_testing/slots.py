"""Machine-wide test slots: two test suites on one machine share its cores, not double its load.

Every test runs holding one of ``TIGERBUG_TEST_SLOTS`` slots (an flock'ed file per slot under
``TIGERBUG_TEST_SLOT_DIR``, default /tmp/tigerbug-test-slots), taken before pytest-timeout's clock
starts and given back when the test's teardown ends. One suite's xdist workers (3 by default) never
wait; a second suite started on the same machine (another clone, another user's CI job) waits for
free slots instead of running six tests at once on two cores, where the suite's DDS, serial and
physics tests miss their deadlines. A process that dies gives its slot back (the kernel drops the
lock).

Loaded by the repository's top-level conftest.py (``pytest_plugins``).
"""
from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path

import pytest

SLOT_DIR = Path(os.environ.get('TIGERBUG_TEST_SLOT_DIR', '/tmp/tigerbug-test-slots'))


def slot_count() -> int:
    """Tests that may run at once on this machine: ``TIGERBUG_TEST_SLOTS``, else one more than its
    cores, at least 3 (the test command's default xdist workers)."""
    raw = os.environ.get('TIGERBUG_TEST_SLOTS', '')
    if raw:
        n = int(raw) if raw.strip().lstrip('-').isdigit() else 0
        if n < 1:
            raise pytest.UsageError(f'TIGERBUG_TEST_SLOTS={raw!r}: expected a whole number >= 1')
        return n
    return max(3, (os.cpu_count() or 1) + 1)


class Slot:
    """``weight`` held slots of ``count``: ``acquire`` blocks (polling) until that many are free at
    once (a partial set is given back before the next try, so two heavy takers never deadlock)."""

    def __init__(self, directory: Path = SLOT_DIR, count: int | None = None, weight: int = 1):
        self.directory = directory
        self.count = slot_count() if count is None else count
        self.weight = max(1, min(weight, self.count))
        self._fds: list[int] = []

    def acquire(self, poll: float = 0.05) -> int:
        """Take the slots; returns the index of the first one taken."""
        self.directory.mkdir(parents=True, exist_ok=True)
        while True:
            taken: list[tuple[int, int]] = []
            for i in range(self.count):
                fd = os.open(self.directory / f'slot-{i}', os.O_RDWR | os.O_CREAT, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    continue
                taken.append((i, fd))
                if len(taken) == self.weight:
                    self._fds = [f for _, f in taken]
                    return taken[0][0]
            for _, fd in taken:                    # not enough free: give the partial set back
                fcntl.flock(fd, fcntl.LOCK_UN)
                os.close(fd)
            time.sleep(poll)

    def release(self) -> None:
        for fd in self._fds:
            fcntl.flock(fd, fcntl.LOCK_UN)
            os.close(fd)
        self._fds = []


def pytest_configure(config) -> None:
    slot_count()                                   # a bad TIGERBUG_TEST_SLOTS: one clear usage error
    config.addinivalue_line('markers', 'hold_slot(weight=1): the module\'s tests keep their slots from the '
                            'first to the last (module fixtures that keep processes running between them); '
                            'weight: how many slots (a test that loads the machine like that many)')


_held: Slot | None = None                          # this worker's slot, between two tests of a hold_slot module
acquired = 0                                       # slots this worker took so far


@pytest.hookimpl(hookwrapper=True, tryfirst=True)
def pytest_runtest_protocol(item, nextitem):
    """Hold a machine-wide slot around a test's setup, call and teardown (outermost, so the wait
    is not counted in the test's timeout). In a module marked ``hold_slot`` (its module fixtures
    keep robot graphs running between its tests) the slot is kept until its last test is done, so
    those graphs never run while the worker waits for a slot; ``hold_slot(weight)`` takes that many."""
    global _held, acquired
    if _held is None:
        mark = item.get_closest_marker('hold_slot')
        _held = Slot(weight=int(mark.args[0]) if mark is not None and mark.args else 1)
        _held.acquire()
        acquired += 1
    try:
        yield
    finally:
        keep = (item.get_closest_marker('hold_slot') is not None and nextitem is not None
                and nextitem.module is item.module)
        if not keep:
            _held.release()
            _held = None
