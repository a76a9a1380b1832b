"""The free gait's rules beyond the thesis, one named switch each, and the thesis preset.

``FreeRules`` travels in ``GaitParams.free_rules`` (so it changes between cycles like any gait
parameter); the gait controller declares each field as the ROS parameter ``free.<field>`` and
``free_rules`` (``default`` | ``thesis``) sets them all at once. Each field's metadata holds its
description, its allowed values and its value under the thesis' literal reading (``thesis``).

Where the thesis is ambiguous, the preset takes this reading (docs/free_gait.md says why):

* near the maximum (4.4.3 "legRestrct ~ maxRestrct"): R >= max_restrictedness, i.e. a band of
  0 -- 6.1.2: "once a leg became too restricted during stance mode to move any further, it was
  transitioned into swing mode at the first possible opportunity";
* the LRU (4.5.4): the legs are checked least recently swung first. The FIFO as written (every
  checked leg appended to the bottom, switched or not) would give the same order after every
  pass of six, i.e. a fixed priority, which is what 5.3.1 says the LRU replaced ("certain legs
  always being checked first"); so the preset keeps the name's and the stated aim's reading;
* yielding, stagger, moving while R falls, the landing clamp, waiting while unsupported, lifting
  as a neighbour lands, the start in step: not in the thesis, off.
"""
from __future__ import annotations

from dataclasses import MISSING, dataclass, field, fields, replace
from typing import Any

#: Orders in which the legs are checked for the stance -> swing switch (4.5.4, 6.3.4).
PRIORITIES = ('lru', 'fixed', 'adaptive')
PRESETS = ('default', 'thesis')


def _rule(default, description: str, thesis, **limits) -> Any:
    return field(default=default, metadata=dict(description=description, thesis=thesis, **limits))


@dataclass(frozen=True)
class FreeRules:
    """Switches of the free gait's rules; the defaults are TigerBug's, ``thesis()`` the thesis'."""
    near_band: float = _rule(
        0.15, 'a stance leg may swing once R >= max_restrictedness - near_band ("near the maximum", '
        '4.4.3); thesis: 0 (at the maximum)', 0.0, min=0.0, max=1.0)
    priority: str = _rule(
        'lru', 'order the legs are checked for a swing: lru (least recently swung first, 4.5.4), '
        'fixed (legs 1..6), adaptive (most restricted first, 6.3.4)', 'lru', choices=PRIORITIES)
    swing_pace: float = _rule(
        1.0, 'a swing foot travels this many times as fast as the stance feet (within the swing-time '
        'bounds); thesis: 1 (the swing advances by the stance motion, 4.5.3)', 1.0, min=1.0, max=4.0)
    follow_landing: bool = _rule(
        True, 'a stance leg also wants to swing in the cycle after a neighbour landed (its R at '
        'least follow_floor), so legs lift as their neighbours come down', False)
    follow_floor: float = _rule(
        0.0, 'least R at which follow_landing lifts a leg', 0.0, min=0.0, max=5.0)
    yield_to_restricted: bool = _rule(
        True, 'a leg does not take the swing from a neighbour that also wants it, could take it and '
        'is more restricted', False)
    stagger: bool = _rule(
        True, 'opposite legs (k, k+3) never lift in the same cycle (breaks the half-turn symmetry '
        'of a start that would lock into pairs)', False)
    move_while_relieved: bool = _rule(
        True, 'a stance leg over the maximum keeps moving while its last move lowered R (the '
        'thesis allows only the first move after landing, 4.5.2)', False)
    landing_clamp: bool = _rule(
        True, 'a swing lands within reach of home (and of the posture); the thesis swings its set '
        'distance whatever the workspace (5.3.1)', False)
    wait_unsupported: bool = _rule(
        True, 'the body does not move while two neighbours are in the air (only a starting state '
        'can be like that)', False)
    start_in_step: bool = _rule(
        True, 'a walk from standing begins in the tripod\'s phase: once the start\'s swings are down '
        '(those of one tripod carry on), one tripod takes a half step (half swing_distance, from mid-stroke '
        'to the front of its stroke) and the other lifts as it lands; then the other rules decide',
        False)

    def __post_init__(self):
        if self.priority not in PRIORITIES:
            raise ValueError(f'priority must be one of {PRIORITIES}, got {self.priority!r}')
        for name, lo, hi in (('near_band', 0.0, 1.0), ('swing_pace', 1.0, 4.0), ('follow_floor', 0.0, 5.0)):
            b = getattr(self, name)
            if isinstance(b, bool) or not isinstance(b, (int, float)) or not (lo <= b <= hi):
                raise ValueError(f'{name} must be a number in [{lo:g}, {hi:g}], got {b!r}')
        for f in fields(self):
            if f.type in ('bool', bool) and not isinstance(getattr(self, f.name), bool):
                raise ValueError(f'{f.name} must be true or false, got {getattr(self, f.name)!r}')

    @classmethod
    def thesis(cls) -> 'FreeRules':
        """The thesis' literal reading (module docstring)."""
        return cls(**{f.name: f.metadata['thesis'] for f in fields(cls)})

    @classmethod
    def preset(cls, name: str) -> 'FreeRules':
        if name == 'default':
            return cls()
        if name == 'thesis':
            return cls.thesis()
        raise ValueError(f'free_rules must be one of {PRESETS}, got {name!r}')

    def with_values(self, values: dict[str, Any]) -> 'FreeRules':
        """A copy with the named switches changed (unknown names are refused)."""
        known = {f.name for f in fields(self)}
        bad = set(values) - known
        if bad:
            raise ValueError(f"unknown free gait rule(s): {', '.join(sorted(bad))}")
        return replace(self, **values)

    def differences(self, other: 'FreeRules') -> dict[str, tuple[Any, Any]]:
        return {f.name: (getattr(self, f.name), getattr(other, f.name)) for f in fields(self)
                if getattr(self, f.name) != getattr(other, f.name)}


def rule_fields() -> list[tuple[str, Any, str, dict]]:
    """(name, default, description, limits) of every switch (for parameter declarations)."""
    out = []
    for f in fields(FreeRules):
        default = f.default if f.default is not MISSING else None
        limits = {k: v for k, v in f.metadata.items() if k in ('min', 'max', 'choices')}
        out.append((f.name, default, f.metadata['description'], limits))
    return out


__all__ = ['FreeRules', 'PRESETS', 'PRIORITIES', 'rule_fields']
