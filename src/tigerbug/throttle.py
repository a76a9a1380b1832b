"""Log throttling per reason: each kind of message gets its own interval, so three different
problems give three lines, and a flood of one gives one line per interval with a count."""
from __future__ import annotations

import re

_VARIABLE = re.compile(r"'[^']*'|\"[^\"]*\"|[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?|nan|inf")


def reason_key(text: str) -> str:
    """The kind of a message: its text with numbers and quoted names taken out."""
    return _VARIABLE.sub('#', text)


class ReasonThrottle:
    """``allow(text, now)`` -> None (suppress) or the number of messages of this kind suppressed
    since it last allowed one (0 the first time)."""

    def __init__(self, interval: float = 2.0, max_kinds: int = 256):
        self.interval = interval
        self.max_kinds = max_kinds
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def allow(self, text: str, now: float) -> int | None:
        key = reason_key(text)
        last = self._last.get(key)
        if last is not None and now - last < self.interval:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return None
        if key not in self._last and len(self._last) >= self.max_kinds:   # bounded memory
            oldest = min(self._last, key=lambda k: self._last[k])
            del self._last[oldest]
            self._suppressed.pop(oldest, None)
        self._last[key] = now
        return self._suppressed.pop(key, 0)
