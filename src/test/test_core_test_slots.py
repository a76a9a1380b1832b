"""The machine-wide test slots (tigerbug_testing.slots): a second suite waits for a free slot."""
import subprocess
import sys
import time

import pytest

from tigerbug_testing.slots import Slot, slot_count

HOLD = '''
import sys, time
from pathlib import Path
from tigerbug_testing.slots import Slot
s = Slot(Path(sys.argv[1]), count=1)
s.acquire()
print('held', flush=True)
time.sleep(float(sys.argv[2]))
'''


def _holder(directory, seconds):
    proc = subprocess.Popen([sys.executable, '-c', HOLD, str(directory), str(seconds)], stdout=subprocess.PIPE,
                            text=True, env={'PYTHONPATH': ':'.join(sys.path)})
    assert proc.stdout.readline().strip() == 'held'
    return proc


def test_a_taken_slot_makes_the_next_test_wait_and_a_dead_holder_gives_it_back(tmp_path):
    holder = _holder(tmp_path, 1.5)                 # another suite's test holds the only slot
    t0 = time.monotonic()
    mine = Slot(tmp_path, count=1)
    assert mine.acquire() == 0
    waited = time.monotonic() - t0
    assert waited >= 0.8, waited                   # it waited for the holder to finish
    mine.release()
    holder.wait(10)

    killed = _holder(tmp_path, 60)
    killed.kill()                                   # a killed suite's slot is free again
    killed.wait(10)
    t0 = time.monotonic()
    again = Slot(tmp_path, count=1)
    again.acquire()
    assert time.monotonic() - t0 < 5
    again.release()


def test_two_slots_run_two_tests_at_once(tmp_path):
    holder = _holder(tmp_path, 30)
    try:
        other = Slot(tmp_path, count=2)
        t0 = time.monotonic()
        assert other.acquire() == 1                 # the second slot is free: no wait
        assert time.monotonic() - t0 < 1
        other.release()
    finally:
        holder.kill()
        holder.wait(10)


def test_the_slot_count_comes_from_the_environment_and_bad_values_are_refused(monkeypatch):
    monkeypatch.setenv('TIGERBUG_TEST_SLOTS', '5')
    assert slot_count() == 5
    monkeypatch.delenv('TIGERBUG_TEST_SLOTS')
    assert slot_count() >= 3
    for bad in ('0', 'many', '-2'):
        monkeypatch.setenv('TIGERBUG_TEST_SLOTS', bad)
        with pytest.raises(pytest.UsageError, match='TIGERBUG_TEST_SLOTS'):
            slot_count()


INNER = '''
import pytest
from tigerbug_testing import slots
seen = []
pytestmark = pytest.mark.hold_slot

def test_held_first():
    seen.append(slots.acquired)

def test_held_second():
    seen.append(slots.acquired)
    assert seen[0] == seen[1]                       # the same slot, never given back in between
'''

INNER_LAST = '''
from tigerbug_testing import slots
import test_a

def test_after_the_module():
    assert slots.acquired == test_a.seen[1] + 1     # given back after its module's last test

def test_unmarked_tests_take_a_slot_each():
    assert slots.acquired == test_a.seen[1] + 2
'''


def test_a_hold_slot_module_keeps_its_slot_between_its_tests(tmp_path):
    (tmp_path / 'test_a.py').write_text(INNER)
    (tmp_path / 'test_b.py').write_text(INNER_LAST)
    env = {'PYTHONPATH': ':'.join([str(tmp_path), *sys.path]), 'TIGERBUG_TEST_SLOT_DIR': str(tmp_path / 'slots'),
           'TIGERBUG_TEST_SLOTS': '1'}
    run = subprocess.run([sys.executable, '-m', 'pytest', '-q', '-p', 'no:cacheprovider', '-p', 'tigerbug_testing.slots',
                          '--rootdir', str(tmp_path), '-c', '/dev/null', str(tmp_path / 'test_a.py'),
                          str(tmp_path / 'test_b.py')], capture_output=True, text=True, env=env, timeout=120)
    assert run.returncode == 0 and '4 passed' in run.stdout, run.stdout + run.stderr


def test_a_heavy_taker_waits_for_as_many_free_slots_as_its_weight(tmp_path):
    holder = _holder(tmp_path, 1.5)                 # slot 0 of 2 taken
    try:
        heavy = Slot(tmp_path, count=2, weight=2)
        t0 = time.monotonic()
        heavy.acquire()
        assert time.monotonic() - t0 >= 0.8         # both free only once the holder is done
        light = Slot(tmp_path, count=2)
        t1 = time.monotonic()
        got = []
        import threading
        th = threading.Thread(target=lambda: got.append(light.acquire()))
        th.start()
        th.join(0.5)
        assert not got                              # the heavy one holds both
        heavy.release()
        th.join(5)
        assert got and time.monotonic() - t1 < 5
        light.release()
    finally:
        holder.kill()
        holder.wait(10)
