"""A ROS_DOMAIN_ID of one's own: `tigerbug demo`, the test suites and the benchmarks lease one.

Every process that must not cross-talk with another on this machine leases a ROS_DOMAIN_ID no other
process holds (an flock'ed file per id under ``TIGERBUG_DOMAIN_LOCK_DIR``, default
/tmp/tigerbug-ros-domains) and limits discovery to localhost (``DomainLease.env``). ROS-free.
"""
from __future__ import annotations

import fcntl
import os
import time
from pathlib import Path

DOMAIN_LOCK_DIR = Path(os.environ.get('TIGERBUG_DOMAIN_LOCK_DIR', '/tmp/tigerbug-ros-domains'))
DOMAIN_RANGE = range(1, 102)     # 0..101 are safe domain ids on Linux; 0 is everybody's default


class DomainLease:
    """A ROS_DOMAIN_ID held exclusively by this process until ``release``."""

    def __init__(self, domain_id: int, fd: int):
        self.id = domain_id
        self._fd = fd

    @classmethod
    def acquire(cls, timeout: float = 60.0) -> 'DomainLease':
        DOMAIN_LOCK_DIR.mkdir(parents=True, exist_ok=True)
        deadline = time.monotonic() + timeout
        start = (os.getpid() * 7) % len(DOMAIN_RANGE)
        ids = list(DOMAIN_RANGE)
        ids = ids[start:] + ids[:start]
        while True:
            for domain_id in ids:
                fd = os.open(DOMAIN_LOCK_DIR / f'{domain_id}.lock', os.O_CREAT | os.O_RDWR, 0o666)
                try:
                    fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                except BlockingIOError:
                    os.close(fd)
                    continue
                return cls(domain_id, fd)
            if time.monotonic() > deadline:
                raise RuntimeError('no free ROS_DOMAIN_ID on this machine')
            time.sleep(0.2)

    def release(self) -> None:
        if self._fd >= 0:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
            os.close(self._fd)
            self._fd = -1

    def env(self, base: dict | None = None) -> dict:
        env = dict(os.environ if base is None else base)
        env['ROS_DOMAIN_ID'] = str(self.id)
        env['ROS_AUTOMATIC_DISCOVERY_RANGE'] = 'LOCALHOST'
        env.setdefault('PYTHONUNBUFFERED', '1')
        return env
