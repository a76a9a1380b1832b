"""SSC-32 ASCII protocol: encoding commands and decoding replies (docs/ssc32.md §1, §2).

Rules this module encodes:
- a command group ends with CR; LF does not end it (§2.1);
- ``T`` goes after the servos: a ``T`` before the first ``#..P..`` is lost (§2.3);
- queries go on their own line (the last command type in a line wins, §2.2) and their replies are
  raw bytes without terminator, so the caller reads a fixed count (§2.6; VER ends with CR);
- ``#<ch>P0`` holds the output low: the servo is powered down (§2.4).
"""
from __future__ import annotations

from typing import Iterable, Mapping

CR = b'\r'
ESC = b'\x1b'
#: Sent on connect to drop a half-sent line another process may have left (ssc32.md §3.1).
CANCEL_LINE = ESC + CR
QUERY_VERSION = b'VER' + CR          # reply: version string + CR, e.g. b'SSC32-V2.03XE\r'
QUERY_MOVING = b'Q' + CR             # reply: one byte, b'.' done or b'+' moving
MOVE_DONE = b'.'
MOVE_RUNNING = b'+'

CHANNELS = 32
PULSE_OFF = 0                        # output held low: no pulses, servo limp
PULSE_HIGH = 65535                   # output held high
PULSE_MIN_US = 500                   # extended-range firmware (XE, SSC-32U) clamps to 500..2500
PULSE_MAX_US = 2500
MAX_TIME_MS = 65535
MAX_GROUP = 32                       # a 33rd entry in one group overwrites the first (§2.1)

FRAME_S = 0.020                      # the board's servo frame: 50 Hz (section 4)
BITS_PER_BYTE = 10                   # 8N1
TX_DELAY_S = 600e-6                  # first reply byte 600 us after the CR (§1)
TX_PACING_S = 70e-6                  # and 70 us between reply bytes


def wire_time(nbytes: int, baud: int) -> float:
    """Seconds ``nbytes`` take on an 8N1 line at ``baud`` (§1: 10 bits per byte)."""
    return nbytes * BITS_PER_BYTE / baud


def reply_time(nbytes: int, baud: int) -> float:
    """Seconds from the query's CR to the last reply byte (§1: 600 us delay, 70 us pacing)."""
    if nbytes <= 0:
        return 0.0
    return TX_DELAY_S + wire_time(nbytes, baud) + (nbytes - 1) * TX_PACING_S


def _check_channel(ch: int) -> int:
    if isinstance(ch, bool) or not isinstance(ch, int) or not 0 <= ch < CHANNELS:
        raise ValueError(f'SSC-32 channel must be an integer 0..{CHANNELS - 1}, got {ch!r}')
    return ch


def _check_pulse(pw: int) -> int:
    if isinstance(pw, bool) or not isinstance(pw, int):
        raise ValueError(f'pulse width must be an integer number of microseconds, got {pw!r}')
    if pw not in (PULSE_OFF, PULSE_HIGH) and not PULSE_MIN_US <= pw <= PULSE_MAX_US:
        raise ValueError(f'pulse width {pw} us outside {PULSE_MIN_US}..{PULSE_MAX_US} (or 0 = off)')
    return pw


def group_move(pulses: Mapping[int, int] | Iterable[tuple[int, int]], time_ms: int | None = None,
               speeds: Mapping[int, int] | None = None) -> bytes:
    """One group move, compact: ``#<ch>P<pw>[S<spd>]...[T<ms>]\\r`` (§2.3).

    ``pulses``: channel -> integer pulse width in us (500..2500, or 0 = off), sent in the given
    order. ``time_ms``: the group's move time; None or 0 leaves T out (a jump at the next frame).
    ``speeds``: optional per-channel maximum speed in us/s (S0 would mean a 65 s move: refused)."""
    items = list(pulses.items() if isinstance(pulses, Mapping) else pulses)
    if not items:
        raise ValueError('a group move needs at least one servo')
    if len(items) > MAX_GROUP:
        raise ValueError(f'at most {MAX_GROUP} servos per group, got {len(items)}')
    seen = set()
    parts = []
    for ch, pw in items:
        # the common case inline (a plain int in range: the driver's 900 values a second); anything
        # else (a bool, 0 = off, out of range) gets the full check, which names the problem
        if type(ch) is not int or not 0 <= ch < CHANNELS:
            _check_channel(ch)
        if type(pw) is not int or not PULSE_MIN_US <= pw <= PULSE_MAX_US:
            _check_pulse(pw)
        if ch in seen:
            raise ValueError(f'channel {ch} twice in one group')
        seen.add(ch)
        parts.append(f'#{ch}P{pw}')
        if speeds and ch in speeds:
            spd = speeds[ch]
            if isinstance(spd, bool) or not isinstance(spd, int) or not 1 <= spd <= 65535:
                raise ValueError(f'speed must be an integer 1..65535 us/s, got {spd!r}')
            parts.append(f'S{spd}')
    if time_ms:
        if isinstance(time_ms, bool) or not isinstance(time_ms, int) or not 1 <= time_ms <= MAX_TIME_MS:
            raise ValueError(f'move time must be an integer 1..{MAX_TIME_MS} ms, got {time_ms!r}')
        parts.append(f'T{time_ms}')     # after the servos, or the board loses it (§2.3)
    return ''.join(parts).encode('ascii') + CR


def power_off(channels: Iterable[int]) -> bytes:
    """``#<ch>P0`` for every channel, in one line: the servos go limp (§2.4, §3.5)."""
    chans = [_check_channel(c) for c in channels]
    if not chans:
        raise ValueError('no channels to power off')
    return group_move([(c, PULSE_OFF) for c in chans])


def query_pulse_widths(channels: Iterable[int]) -> bytes:
    """``QP<ch>QP<ch>...\\r``: one reply byte per channel, width / 10 (§2.6)."""
    chans = [_check_channel(c) for c in channels]
    if not chans:
        raise ValueError('no channels to query')
    if len(chans) > 32:
        raise ValueError('a query result holds at most 32 bytes (§2.1)')
    return ''.join(f'QP{c}' for c in chans).encode('ascii') + CR


def decode_pulse_widths(reply: bytes) -> list[int]:
    """QP reply bytes -> widths in us (byte * 10; 0 = off, 2550 = held high)."""
    return [b * 10 for b in reply]


def plausible_qp_byte(b: int) -> bool:
    """A QP byte a working board can send: 0 (off), 50..250 (500..2500 us) or 255 (high) (§2.6)."""
    return b == 0 or b == 255 or 50 <= b <= 250


def decode_version(reply: bytes) -> str | None:
    """The VER reply as text if it looks like an SSC-32 (``SSC32...``\\r), else None."""
    text = reply.rstrip(b'\r\n')
    if not text.startswith(b'SSC32') or not all(32 <= c < 127 for c in text):
        return None
    return text.decode('ascii')


def parse_group_move(line: bytes) -> tuple[dict[int, int], int | None]:
    """Inverse of ``group_move`` for the compact form this module writes (used by tests, bench):
    ``b'#0P1500#1P1470T20\\r'`` -> ({0: 1500, 1: 1470}, 20)."""
    text = line.decode('ascii').strip('\r')
    pulses: dict[int, int] = {}
    time_ms = None
    body, sep, t = text.partition('T')
    if sep:
        time_ms = int(t)
    for entry in filter(None, body.split('#')):
        ch, _, rest = entry.partition('P')
        pw = rest.split('S')[0]
        pulses[int(ch)] = int(pw)
    return pulses, time_ms
