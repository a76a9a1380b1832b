"""Convergence of the free gait (thesis 5.4.1): recognise the periodic pattern the legs settle into
(tripod, ripple, wave, ...) once it has repeated at least four times in a row.

The legs' modes are reduced to their *support sequence*: the run-length encoding of the six-leg
mode vector (which legs are in the air), durations dropped, so a pattern is recognised whatever the
walking speed or the pauses of the body. Dropping durations includes a duration of zero: when in
one cycle some legs land and others lift (one tripod down, the other up), the state between --
the legs that stay in the air, all stance if none -- is in the sequence, zero cycles long, as it
is when the cycles happen to split those events (an all-stance cycle between the tripods' swings
at a duty factor just above 1/2, or where the swing timing is quantised to cycles); so a steady
gait repeats exactly either way. A pattern is a unit of that sequence, repeated; it
counts as a gait when every leg swings in it at least once. The smallest unit that the recent
sequence repeats ``repeats`` times (4, 5.4.1) is the pattern. It is named from the legs' swings
in one unit:

  tripod    legs 1, 3, 5 swing together and 2, 4, 6 together (two groups, each leg once)
  wave      each leg swings once, never two in the air at a time
  ripple    each leg swings once, at most two in the air at a time
  periodic  any other repeating pattern (e.g. a leg swinging twice per unit)

``onset`` is the first cycle from which the modes follow the pattern (the cycles "before
convergence" of Table 4); ``detected_at`` the cycle at which its ``repeats``-th repetition
completed (when an online observer can say so).
"""
from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from typing import Iterable, Sequence

import numpy as np

from .model import LEG_COUNT

TRIPOD_GROUPS = (frozenset({0, 2, 4}), frozenset({1, 3, 5}))     # legs 1,3,5 and 2,4,6
DEFAULT_REPEATS = 4         # 5.4.1: "at least 4 times in a row"


def mode_mask(modes: Sequence[int] | np.ndarray) -> int:
    """The legs in the air as a bit mask (bit k = leg k+1 in swing)."""
    m = 0
    for k, v in enumerate(modes.tolist() if isinstance(modes, np.ndarray) else modes):   # (ints, not numpy's scalars)
        if v:
            m |= 1 << k
    return m


def legs_of(mask: int) -> frozenset[int]:
    return frozenset(k for k in range(LEG_COUNT) if mask >> k & 1)


def between(before: int, after: int) -> int | None:
    """The support state a change ``before`` -> ``after`` (masks) passes through for zero cycles
    when some legs land and others lift in the same cycle: the legs in the air throughout (0: all
    stance). None when the change only lifts or only lands legs."""
    kept = before & after
    return kept if kept != before and kept != after else None


def support_sequence(masks: Sequence[int], starts: Sequence[int]) -> tuple[list[int], list[int]]:
    """The support sequence of run-length encoded states (``masks`` with the cycle each began,
    consecutive masks differ), with the zero-cycle states of ``between`` inserted."""
    seq: list[int] = []
    begin: list[int] = []
    for mask, start in zip(masks, starts):
        if seq:
            mid = between(seq[-1], mask)
            if mid is not None:
                seq.append(mid)
                begin.append(int(start))
        seq.append(int(mask))
        begin.append(int(start))
    return seq, begin


@dataclass(frozen=True)
class Pattern:
    name: str                   # tripod | wave | ripple | periodic
    unit: tuple[int, ...]       # one period of the support sequence (masks)
    cycles: int                 # length of the last period in algorithm cycles
    onset: int                  # first cycle of the pattern
    detected_at: int            # cycle at which it had repeated ``repeats`` times

    def describe(self) -> str:
        groups = ' '.join('{' + ','.join(str(k + 1) for k in sorted(legs_of(m))) + '}'
                          for m in self.unit if m)
        return f'{self.name} ({groups}; {self.cycles} cycles per period)'


def _swing_events(unit: Sequence[int]) -> list[tuple[int, int, int]]:
    """(leg, first index, last index) of every swing in one unit, treated cyclically."""
    n = len(unit)
    events = []
    for leg in range(LEG_COUNT):
        air = [bool(unit[i] >> leg & 1) for i in range(n)]
        if all(air):
            events.append((leg, 0, n - 1))
            continue
        for i in range(n):
            if air[i] and not air[i - 1]:
                j = i
                while air[(j + 1) % n] and (j + 1) % n != i:
                    j += 1
                events.append((leg, i, j))
    return events


def classify(unit: Sequence[int]) -> str:
    """Name a support-sequence unit (see the module docstring)."""
    events = _swing_events(unit)
    per_leg = [sum(1 for e in events if e[0] == leg) for leg in range(LEG_COUNT)]
    if any(c == 0 for c in per_leg):
        return ''                               # not a gait: some leg never steps
    if any(c != 1 for c in per_leg):
        return 'periodic'
    in_air = max(bin(m).count('1') for m in unit)
    groups = {legs_of(m) for m in unit if m}
    # Tripod: the swings fall into the two alternating tripods (a group may lift over a few
    # cycles, so every support state is a subset of one tripod, and each tripod is reached).
    if all(any(g <= t for t in TRIPOD_GROUPS) for g in groups) and \
            all(any(g == t for g in groups) for t in TRIPOD_GROUPS):
        return 'tripod'
    if in_air == 1:
        return 'wave'
    if in_air == 2:
        return 'ripple'
    return 'periodic'


class ConvergenceDetector:
    """Feed the modes of every cycle (``update``); ``pattern`` is the recognised pattern or None.

    Each call is O(1) amortised except when the support state changes, when the recent sequence
    is searched for a unit of up to ``max_unit`` states."""

    def __init__(self, repeats: int = DEFAULT_REPEATS, max_unit: int = 24, start_cycle: int = 0):
        if repeats < 2:
            raise ValueError('repeats must be >= 2')
        self.repeats = repeats
        self.max_unit = max_unit
        self.cycle = start_cycle            # cycle number of the next update
        self._masks: list[int] = []         # support sequence
        self._starts: list[int] = []        # cycle at which each state began
        self.pattern: Pattern | None = None

    @property
    def name(self) -> str:
        return self.pattern.name if self.pattern else ''

    def reset(self) -> None:
        self._masks.clear()
        self._starts.clear()
        self.pattern = None

    def update(self, modes: Sequence[int] | np.ndarray) -> Pattern | None:
        mask = mode_mask(modes)
        if not self._masks or self._masks[-1] != mask:
            if self._masks:
                mid = between(self._masks[-1], mask)
                if mid is not None:                 # landings and lifts in one cycle
                    self._begin(mid)
            self._begin(mask)
        self.cycle += 1
        return self.pattern

    def _begin(self, mask: int) -> None:
        """A new support state begins this cycle: the one before it is complete."""
        self._masks.append(mask)
        self._starts.append(self.cycle)
        self._search()
        # keep memory bounded: enough history for the search and the onset
        keep = self.max_unit * (self.repeats + 2) * 4
        if len(self._masks) > 2 * keep and self.pattern is None:
            del self._masks[:-keep]
            del self._starts[:-keep]

    def _search(self) -> None:
        # The newest state has just begun: the completed states are all but the last, seq[:n]
        # (read in place: every state change searches).
        seq = self._masks
        n = len(seq) - 1
        found = None
        for p in range(1, min(self.max_unit, n // self.repeats) + 1):
            begin = n - p * self.repeats
            unit = seq[begin:begin + p]
            if seq[begin:n] == unit * self.repeats:          # the last p * repeats states repeat it
                name = _classified(tuple(unit))
                if name:
                    found = (p, tuple(unit), name)
                    break
        if found is None:
            if self.pattern is not None and not self._continues(self.pattern.unit):
                self.pattern = None
            return
        p, unit, name = found
        # The unit as it stood when the pattern began, and how far back it goes.
        if self.pattern is not None and self._same_cycle(self.pattern.unit, unit):
            return
        i = n - p * self.repeats
        while i > 0 and seq[i - 1] == seq[i - 1 + p]:
            i -= 1
        onset_unit = tuple(seq[i:i + p])
        cycles = self._starts[n] - self._starts[n - p]
        self.pattern = Pattern(name, onset_unit, cycles, _onset(seq, self._starts, i),
                               self._starts[n])

    def _continues(self, unit: tuple[int, ...]) -> bool:
        """The sequence still follows ``unit`` (some rotation of it) over its last completed states."""
        n = len(self._masks) - 1
        p = len(unit)
        if n < p:
            return False
        tail = tuple(self._masks[n - p:n])
        return self._same_cycle(tail, unit)

    @staticmethod
    def _same_cycle(a: Sequence[int], b: Sequence[int]) -> bool:
        if len(a) != len(b):
            return False
        a, b = tuple(a), tuple(b)
        return any(a[i:] + a[:i] == b for i in range(len(a)))


def _onset(seq: Sequence[int], starts: Sequence[int], i: int) -> int:
    """First cycle of the pattern that begins with state ``i``: its first swing (an all-stance
    state that opens it may have lasted any time, e.g. the all-stance start)."""
    if seq[i] == 0 and i + 1 < len(starts):
        return int(starts[i + 1])
    return int(starts[i])


@lru_cache(maxsize=1024)
def _classified(unit: tuple[int, ...]) -> str:
    """``classify`` of a unit, remembered (the detector meets the same few units at every state change)."""
    return classify(unit)


def detect(modes_history: Iterable[Sequence[int]], repeats: int = DEFAULT_REPEATS,
           max_unit: int = 24) -> Pattern | None:
    """The pattern of a whole recorded run (modes per cycle), as the online detector ends it."""
    det = ConvergenceDetector(repeats, max_unit)
    for modes in modes_history:
        det.update(modes)
    return det.pattern


def settled_pattern(modes_history: np.ndarray, repeats: int = DEFAULT_REPEATS,
                    max_unit: int = 24) -> Pattern | None:
    """Offline: the pattern the run ends in, with its onset, or None if the end of the run does
    not repeat a gait ``repeats`` times. ``modes_history`` is (cycles, 6)."""
    hist = np.asarray(modes_history)
    if hist.ndim != 2 or hist.shape[1] != LEG_COUNT:
        raise ValueError('modes_history must be (cycles, 6)')
    masks = hist.astype(np.int64) @ (1 << np.arange(LEG_COUNT))
    change = np.flatnonzero(np.diff(masks)) + 1
    state_starts = np.concatenate([[0], change])
    seq, starts = support_sequence(masks[state_starts].tolist(), state_starts.tolist())
    # the last state may be incomplete: leave it out of the unit search
    body = seq[:-1]
    n = len(body)
    for p in range(1, min(max_unit, n // repeats) + 1):
        tail = body[n - p * repeats:]
        unit = tuple(tail[:p])
        if all(tail[i] == unit[i % p] for i in range(len(tail))):
            name = _classified(unit)
            if not name:
                continue
            i = n - p * repeats
            while i > 0 and body[i - 1] == body[i - 1 + p]:
                i -= 1
            first = _onset(body, starts, i)
            detected = int(starts[i + p * repeats]) if i + p * repeats < len(starts) else len(hist)
            cycles = int(starts[n] - starts[n - p])
            return Pattern(name, tuple(body[i:i + p]), cycles, first, detected)
    return None


__all__ = ['ConvergenceDetector', 'DEFAULT_REPEATS', 'Pattern', 'TRIPOD_GROUPS', 'between', 'classify',
           'detect', 'legs_of', 'mode_mask', 'settled_pattern', 'support_sequence']
