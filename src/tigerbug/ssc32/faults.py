"""Fault injection for the SSC-32 emulator (docs/ssc32.md §4.7): what a bad link or a bad board does
to the bytes. The emulator's transport applies it; the firmware model (firmware.py) knows nothing
of it. A reset (brownout) is the transport's, since it also drops the replies on the wire.
"""
from __future__ import annotations

import random


class FaultInjector:
    """Byte faults with one seeded random source (``seed`` makes a run repeatable)."""

    def __init__(self, seed: int | None = None):
        self._rng = random.Random(seed)
        self.drop_p = 0.0            # each received byte lost with this probability
        self.garble_p = 0.0          # each reply byte replaced by a random one with this probability
        self.reply_delay_s = 0.0     # every reply delayed by this much more
        self.rx_paused = False       # the board stops reading: a writer's bytes back up

    def drop(self, data: bytes) -> tuple[bytes, int]:
        """The received bytes that survive ``drop_p``, and how many were lost."""
        if not self.drop_p:
            return data, 0
        kept = bytes(c for c in data if not self._rng.random() < self.drop_p)
        return kept, len(data) - len(kept)

    def garble(self, data: bytes) -> bytes:
        """A reply with each byte replaced by a random one with probability ``garble_p``."""
        if not self.garble_p:
            return data
        return bytes(self._rng.randrange(256) if self._rng.random() < self.garble_p else b
                     for b in data)

    def noise(self, data: bytes) -> bytes:
        """What a line at the wrong baud rate makes of ``data``: as many random bytes."""
        return bytes(self._rng.randrange(256) for _ in data)
