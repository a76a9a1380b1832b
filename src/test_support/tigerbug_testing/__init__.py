"""Test support of the TigerBug packages (not installed, not part of the ``tigerbug`` library).

The pytest fixtures and helpers every package's tests and the benchmarks under bench/ share: a leased
ROS domain (``ros_domain``), an rclpy probe node on it (``ros_probe``, ``RosProbe``), a node in its
own process with its output collected (``NodeProcess``), polling (``wait_until``) and a standing
``Controller`` (``standing_controller``). It lives in src/test_support/ and is put on sys.path by
pytest.ini (``pythonpath``); package test suites import the fixtures into their conftest.py:

    from tigerbug_testing import ros_domain, ros_probe  # noqa: F401

ROS-free at import time; rclpy is imported inside the fixtures that need it.

Isolation: every test that uses DDS leases a ROS_DOMAIN_ID no other process on this machine holds
(``tigerbug.ros.domain.DomainLease``), and discovery is limited to localhost, so two runs of the
suite in parallel on one machine never see each other's topics.
"""
from __future__ import annotations

import os
import re
import shutil
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Callable, Iterable

import pytest

from tigerbug.ros.ament import find_executable
from tigerbug.ros.domain import DomainLease

__all__ = ['DomainLease', 'NodeProcess', 'RosProbe', 'body_values', 'ros_domain', 'ros_probe',
           'standing_controller', 'tigerbug_exe', 'wait_until']


#: every NodeProcess started (stopped at the end of the test that leased the domain: see ros_domain)
_STARTED: list['NodeProcess'] = []


def stop_leftovers(since: int = 0) -> list[str]:
    """Stop (SIGKILL, process group) every NodeProcess started after the first ``since`` that is
    still running; returns their names. A test that fails half way must not leave a node alive on
    a domain the next test is leased."""
    names = []
    for p in _STARTED[since:]:
        if p.proc.poll() is None:
            names.append(p.name)
            try:
                os.killpg(p.proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            p.proc.wait(10)
    del _STARTED[since:]
    return names


#: set to a token unique to each ros_domain lease, in the test's environment (so in every process
#: it starts, and theirs): how the lease's teardown finds the processes the test left behind
LEASE_ENV = 'TIGERBUG_TEST_LEASE'


def stop_descendants(token: str) -> list[int]:
    """SIGKILL every process of this user whose environment holds ``LEASE_ENV=token`` (except
    this one); returns their pids. Finds what stop_leftovers cannot: a grandchild in its own
    session whose parent (e.g. `tigerbug up`) was killed by the test."""
    needle = f'{LEASE_ENV}={token}'.encode()
    killed = []
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit() or int(entry.name) == os.getpid():
            continue
        try:
            if needle not in (entry / 'environ').read_bytes().split(b'\0'):
                continue
            os.kill(int(entry.name), signal.SIGKILL)
            killed.append(int(entry.name))
        except (OSError, ValueError):
            continue        # gone, or not ours
    return killed


def tigerbug_exe() -> str:
    """The installed `tigerbug` command (the workspace's install/ must be sourced)."""
    exe = shutil.which('tigerbug')
    assert exe, 'the tigerbug command is not on PATH (source install/setup.bash)'
    return exe


def body_values(diag) -> dict | None:
    """The key/values of the newest 'virtual_tigerbug: body' status in the DiagnosticArray
    messages ``diag`` (oldest first), or None if there is none yet."""
    for arr in reversed(diag):
        for s in arr.status:
            if s.name == 'virtual_tigerbug: body':
                return {kv.key: kv.value for kv in s.values}
    return None


class NodeProcess:
    """A node (or any command) in its own process, its output collected line by line."""

    def __init__(self, cmd: list[str], env: dict | None = None, name: str | None = None,
                 stdin=subprocess.DEVNULL, cwd: str | None = None):
        self.name = name or Path(cmd[0]).name
        self.cmd = cmd
        self.lines: list[str] = []
        self._cond = threading.Condition()
        self.proc = subprocess.Popen(cmd, env=env, stdin=stdin, stdout=subprocess.PIPE,
                                     stderr=subprocess.STDOUT, text=True, bufsize=1, cwd=cwd,
                                     start_new_session=True)
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        _STARTED.append(self)

    @classmethod
    def ros_run(cls, package: str, executable: str, args: Iterable[str] = (), env: dict | None = None,
                **kw) -> 'NodeProcess':
        """Start ``<prefix>/lib/<package>/<executable>`` exactly as `ros2 run` would."""
        path = find_executable(package, executable)
        return cls([str(path), *args], env=env, name=executable, **kw)

    def _read(self):
        assert self.proc.stdout is not None
        for line in self.proc.stdout:
            with self._cond:
                self.lines.append(line.rstrip('\n'))
                self._cond.notify_all()
        with self._cond:
            self._cond.notify_all()

    @property
    def output(self) -> str:
        with self._cond:
            return '\n'.join(self.lines)

    def wait_for_output(self, pattern: str, timeout: float = 20.0) -> re.Match:
        """Block until a line matches ``pattern`` (regex); AssertionError with the output if not."""
        rx = re.compile(pattern)
        deadline = time.monotonic() + timeout
        seen = 0
        with self._cond:
            while True:
                for line in self.lines[seen:]:
                    m = rx.search(line)
                    if m:
                        return m
                seen = len(self.lines)
                left = deadline - time.monotonic()
                if left <= 0 or (self.proc.poll() is not None and not self._reader.is_alive()):
                    raise AssertionError(
                        f'{self.name}: no output matching {pattern!r} within {timeout} s '
                        f'(exit code {self.proc.poll()}); output:\n{self.output}')
                self._cond.wait(min(left, 0.2))

    def send_signal(self, sig: int) -> None:
        if self.proc.poll() is None:
            self.proc.send_signal(sig)

    def stop(self, sig: int = signal.SIGINT, timeout: float = 10.0) -> int:
        """Send ``sig`` and wait; SIGKILL the process group if it does not exit in time.
        Returns the exit code (negative: killed by a signal)."""
        if self.proc.poll() is None:
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(5)
        self._reader.join(5)
        return self.proc.returncode

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.stop()


def wait_until(predicate: Callable[[], bool], timeout: float, spin: Callable[[], None] | None = None,
               interval: float = 0.02) -> bool:
    """Poll ``predicate`` (calling ``spin`` between polls) until true or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while True:
        if predicate():
            return True
        if time.monotonic() > deadline:
            return False
        if spin is not None:
            spin()
        else:
            time.sleep(interval)


class RosProbe:
    """An rclpy node inside the test process on the leased domain: subscribe, publish, call."""

    def __init__(self, domain_id: int, name: str = 'test_probe'):
        import rclpy
        from rclpy.executors import SingleThreadedExecutor
        self._rclpy = rclpy
        self.context = rclpy.context.Context()
        rclpy.init(context=self.context, domain_id=domain_id)
        self.node = rclpy.create_node(name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.received: dict[str, list] = {}

    def subscribe(self, msg_type, topic: str, qos=10) -> list:
        """Collect every message on ``topic`` into the returned list."""
        bucket = self.received.setdefault(topic, [])
        self.node.create_subscription(msg_type, topic, bucket.append, qos)
        return bucket

    def publisher(self, msg_type, topic: str, qos=10):
        return self.node.create_publisher(msg_type, topic, qos)

    def spin_once(self, timeout: float = 0.02) -> None:
        self.executor.spin_once(timeout_sec=timeout)

    def spin_for(self, seconds: float) -> None:
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.spin_once(min(0.05, max(0.0, deadline - time.monotonic())))

    def wait_for(self, predicate: Callable[[], bool], timeout: float = 10.0) -> bool:
        return wait_until(predicate, timeout, spin=self.spin_once)

    def call(self, srv_type, name: str, request, timeout: float = 10.0):
        """Call a service and return its response; AssertionError on timeout."""
        client = self.node.create_client(srv_type, name)
        try:
            assert self.wait_for(client.service_is_ready, timeout), f'service {name} not available'
            future = client.call_async(request)
            assert self.wait_for(future.done, timeout), f'service {name} did not answer'
            return future.result()
        finally:
            self.node.destroy_client(client)

    def close(self) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self._rclpy.shutdown(context=self.context)


@pytest.fixture
def ros_domain(monkeypatch):
    """A leased ROS_DOMAIN_ID, also set (with localhost discovery) in os.environ for the test."""
    lease = DomainLease.acquire()
    for k, v in lease.env({}).items():
        monkeypatch.setenv(k, v)
    token = f'{os.getpid()}-{lease.id}-{time.monotonic_ns()}'
    monkeypatch.setenv(LEASE_ENV, token)    # inherited by everything the test starts
    started = len(_STARTED)
    yield lease
    stop_leftovers(started)     # nothing the test started outlives it on this domain
    stop_descendants(token)     # nor what those started (a node orphaned by its supervisor)
    lease.release()


@pytest.fixture
def ros_probe(ros_domain):
    """A RosProbe on the test's leased domain."""
    probe = RosProbe(ros_domain.id)
    yield probe
    probe.close()


def standing_controller(gait: str = 'tripod', rate_hz: float = 50.0, stand_time: float = 0.5, **config):
    """A ``tigerbug.controller.Controller`` ticked from rest until it stands; returns (controller, t),
    t being the time of the first standing tick."""
    from tigerbug.controller import Controller, ControllerConfig
    c = Controller(ControllerConfig(gait=gait, rate_hz=rate_hz, stand_time=stand_time, **config))
    t = 0.0
    c.request_stand()
    for _ in range(int(10 * rate_hz)):
        if c.tick(t).state == 'standing':
            break
        t += 1.0 / rate_hz
    assert c.state == 'standing', c.state
    return c, t


def python_executable() -> str:
    return sys.executable
