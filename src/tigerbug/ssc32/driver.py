"""The SSC-32 driver's serial thread: newest joint targets -> group moves, read-back, faults.

ROS-free; the ``ssc32_driver`` node feeds it JointState targets and publishes what it reports.
All serial I/O happens in one thread (ssc32.md §3). Behaviour:

- Targets: the newest angle per joint is kept (partial messages update only their joints); nothing
  is queued. When the line is free (the previous group has left at 10 bits per byte) the thread
  sends one group with every servo whose pulse (Eq. B1, clamped) changed since it was last sent.
- The first command of a servo after connect, a board reset or enable goes without S/T (the board
  ignores them then and snaps, §2.3): nobody knows where a limp servo is, so that one move goes at the
  servo's own speed (the gait controller's first pose, the resting pose, is where a robot lies after
  power-up or a relax). Every later move is speed-capped by the driver itself, whatever the
  publisher sends: the group's T is ``move_time_ms`` or, if longer, the time the farthest servo needs
  at ``max_joint_speed`` from where the board's pulse is at that moment (the driver models the
  board's linear T interpolation per servo, so a new group that interrupts a move is timed from the
  interpolated pulse, not from the old target).
- Servo power is a state (``power_state``: disconnected / relaxed / powered). ``relax()`` sits the
  robot down (the feet straight down to the resting height over ``sit_time_s``, speed-capped), then
  powers every servo down (``#<ch>P0``); the servos stay relaxed, whatever targets arrive, until
  ``enable()``. Targets that arrive while relaxed are kept (the newest only, from after the relax)
  and the newest is the first move after enable. ``stop('relax')`` sits down and powers off too.
- Read-back: ``readback_hz`` times a second it reads the 18 widths with ``QP``, 6 channels per query
  (a short line), collecting the raw reply bytes while commands go on. A 0
  on a servo it has driven (confirmed by a second query) means the board reset (brown-out, §3.3):
  the pose is re-sent without S/T. Implausible bytes or short replies count as errors; three in a
  row close the link.
- Faults (port missing or vanished, write timeout, no/garbled VER): the link is closed and opened
  again with exponential back-off; targets that arrived meanwhile are sent on reconnect.
"""
from __future__ import annotations

import collections
import math
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable, Sequence

import numpy as np

from . import protocol as p
from ..config import parameter
from .calibration import Calibration
from .link import LinkError, Ssc32Link

EXIT_ACTIONS = ('hold', 'relax')


@dataclass(frozen=True)
class DriverConfig:
    """The driver's settings; those declared with ``parameter`` are ssc32_driver parameters."""
    port: str = parameter('/dev/ttyUSB0', 'serial device of the SSC-32', read_only=True)
    baud: int = parameter(115200, 'baud rate the SSC-32 is set to (8N1)', min=300, max=4_000_000,
                          read_only=True)
    move_time_ms: int = parameter(20, 'T of each group move in ms (the controller period); 0 = no T',
                                  min=0, max=65535)
    readback_hz: float = parameter(2.0, 'QP read-back rate (joint_states_readback, reset detection); '
                                   '0 = off', min=0.0, max=50.0)
    max_rate_hz: float = parameter(0.0, 'cap on group moves per second; 0 = as fast as the line '
                                   'carries them', min=0.0, max=1000.0)
    require_version: bool = parameter(True, "refuse a port whose VER reply does not start with 'SSC32'",
                                      read_only=True)
    write_timeout_s: float = parameter(0.5, 'serial write timeout in s', min=0.01, max=10.0, read_only=True,
                                       name='write_timeout')
    reconnect_min_s: float = 0.25
    reconnect_max_s: float = parameter(2.0, 'longest back-off between reconnect attempts in s', min=0.1,
                                       max=60.0, read_only=True, name='reconnect_max')
    error_hold_s: float = 5.0         # an error keeps the status at ERROR this long
    write_lead_s: float = 0.002       # write the next group this long before the line is free
    readback_chunk: int = 6           # channels per QP query (a cycle of 18 = 3 short queries)
    # RS-1270 at 7.4 V: 545.5 deg/s
    max_joint_speed: float = parameter(round(math.radians(545.5), 4), 'rad/s: no servo is moved faster, '
                                       'whatever joint_targets asks (the group move T is lengthened)',
                                       min=0.1, max=50.0)
    powered_on_start: bool = parameter(True, 'power the servos with the first target; false: relaxed '
                                       'until ~/enable', read_only=True)
    sit_time_s: float = parameter(1.5, 's: relax and on_exit relax lower the body this long before '
                                  'powering off', min=0.0, max=10.0, name='sit_time')
    resting_height: float = 0.04      # m: the feet below base_link after sitting down


def check_targets(names: Sequence[str], positions: Sequence[float], calibration: Calibration) -> str | None:
    """Why a JointState target must be rejected, or None if it is fine."""
    if len(names) != len(positions):
        return f'{len(names)} names but {len(positions)} positions'
    seen = set()
    for name, pos in zip(names, positions):
        if name not in calibration:
            return f"unknown joint '{name}'"
        if name in seen:
            return f'joint {name} given twice'
        seen.add(name)
        if not math.isfinite(pos):
            return f'{name}: position {pos} is not finite'
    return None


@dataclass
class _Stats:
    groups: int = 0
    bytes: int = 0
    rejected: int = 0
    clamped: int = 0
    errors: int = 0
    last_error: str = ''
    last_error_t: float = -math.inf
    board_resets: int = 0
    last_reset_t: float = -math.inf
    last_clamp: str = ''
    last_clamp_t: float = -math.inf
    slowed: int = 0                   # groups whose T was lengthened by the speed cap
    readbacks: int = 0
    connects: int = 0
    connected_t: float = -math.inf
    send_times: collections.deque = field(default_factory=lambda: collections.deque(maxlen=512))


@dataclass
class _Query:
    idx: np.ndarray                 # joint indices asked for, in reply order
    driven: np.ndarray              # which of them were driven when the query was written
    deadline: float
    confirm: bool = False
    buf: bytearray = field(default_factory=bytearray)


class Ssc32Driver:
    """Owns the serial thread. Thread-safe API: ``set_targets``, ``relax``, ``configure``, ``status``."""

    def __init__(self, calibration: Calibration, config: DriverConfig = DriverConfig(),
                 on_command: Callable[[list[str], list[float]], None] | None = None,
                 on_readback: Callable[[list[str], list[float]], None] | None = None,
                 on_event: Callable[[str, str], None] | None = None):
        self.cal = calibration
        self.config = config
        self.on_command = on_command
        self.on_readback = on_readback
        self.on_event = on_event
        self._cond = threading.Condition()
        n = len(calibration.names)
        # The state per servo is kept in plain lists, in JOINT_NAMES order, and a group is computed
        # servo by servo (JointCalibration's Eq. B1): at 18 servos and 50 groups a second, the
        # interpreter's per-element work costs less than numpy's per-call cost on arrays this small
        # (whose code is cold again each time the thread wakes).
        self._target = [math.nan] * n                 # the newest target angle per joint, NaN = none
        self._target_seq = 0
        self._relax_req: list[Any] | None = None      # [done Event, ok, message] of a relax() call
        self._powered = bool(config.powered_on_start)
        self._stopping = False
        self._exit_action = 'hold'
        self._state = 'disconnected'
        self._version = ''
        self.stats = _Stats()
        # serial-thread state
        self._link = Ssc32Link(config.port, config.baud, config.write_timeout_s, config.require_version)
        self._sent = [0] * n                            # last pulse sent per joint, 0 = off
        # the board's T interpolation per servo (pulse from, to, start time, duration)
        self._move_from = [0.0] * n
        self._move_to = [0.0] * n
        self._move_t0 = [0.0] * n
        self._move_dur = [0.0] * n
        self._us_per_rad = [calibration.joint(nm).pwm_per_rad for nm in calibration.names]
        self.last_clamped: list[str] = []      # the joints clamped in the last set_targets
        self._sent_seq = 0
        self._last_group_t = -math.inf
        self._next_readback = 0.0
        self._readback_failures = 0
        self._rb_pending: _Query | None = None          # the QP query whose reply is on its way
        self._rb_cursor = 0
        self._rb_widths = np.zeros(len(calibration.names))
        self._rb_covered = np.zeros(len(calibration.names), dtype=bool)
        self._channels = np.array(calibration.channels)
        # joint indices in channel order (a group's order on the line; equal channels by joint)
        self._by_channel = sorted(range(n), key=lambda i: calibration.channels[i])
        self._joints = [calibration.joint(n) for n in calibration.names]
        self._name_index: dict[tuple[str, ...], list[int]] = {}      # valid name lists -> indices
        self._reported: tuple[list[int], tuple[str, ...]] = ([], ())  # _driven's last answer
        self._byte_log: collections.deque = collections.deque(maxlen=1024)   # (time, bytes) written
        self._thread: threading.Thread | None = None

    # ------------------------------------------------------------------ API (any thread)
    def start(self) -> None:
        self._thread = threading.Thread(target=self._run, name='ssc32-serial', daemon=True)
        self._thread.start()

    def stop(self, exit_action: str = 'hold', timeout: float = 3.0) -> None:
        """End the thread; ``relax`` powers the servos down first, ``hold`` leaves them driven."""
        if exit_action not in EXIT_ACTIONS:
            raise ValueError(f'exit action must be one of {EXIT_ACTIONS}')
        with self._cond:
            self._exit_action = exit_action
            self._stopping = True
            self._cond.notify_all()
        if self._thread is not None:
            self._thread.join(timeout)

    def configure(self, **changes) -> None:
        """Change move_time_ms, readback_hz, max_rate_hz, max_joint_speed while running."""
        allowed = {'move_time_ms', 'readback_hz', 'max_rate_hz', 'max_joint_speed'}
        bad = set(changes) - allowed
        if bad:
            raise ValueError(f'cannot change {", ".join(sorted(bad))} while running')
        with self._cond:
            self.config = replace(self.config, **changes)
            self._cond.notify_all()

    def set_targets(self, names: Sequence[str], positions: Sequence[float]) -> str | None:
        """Take a target (any subset of the joints, any order). Returns why it was rejected, or
        None. A rejected message changes nothing."""
        positions = list(positions)
        idx = self._target_indices(names, positions)
        if isinstance(idx, str):
            with self._cond:
                self.stats.rejected += 1
            return idx
        if not names:
            return None
        clamped = []
        for i, a in zip(idx, positions):
            j = self._joints[i]
            if j.clamps(a):
                clamped.append(f'{j.name} {a:.3f} rad -> {j.to_angle(j.to_pulse(a)):.3f}')
        with self._cond:
            for i, a in zip(idx, positions):
                self._target[i] = float(a)
            self._target_seq += 1
            self.last_clamped = clamped
            if clamped:
                self.stats.clamped += len(clamped)
                self.stats.last_clamp = ', '.join(clamped)
                self.stats.last_clamp_t = time.monotonic()
            self._cond.notify_all()
        return None

    def _target_indices(self, names: Sequence[str], positions: list[float]) -> list[int] | str:
        """The joint index of each name of a valid target, or why it is rejected (check_targets).
        A name list once found valid is remembered (the controller sends the same 18 names every
        cycle): then only the count and the finiteness are checked, and check_targets, joint by
        joint, runs only to name a problem."""
        key = tuple(names)
        idx = self._name_index.get(key)
        if idx is not None and len(positions) == len(idx) and all(map(math.isfinite, positions)):
            return idx
        reason = check_targets(names, positions, self.cal)
        if reason is not None:
            return reason
        if len(self._name_index) >= 64:              # a publisher of ever new subsets: start over
            self._name_index.clear()
        idx = self._name_index[key] = [self.cal.index(n) for n in names]
        return idx

    def relax(self, timeout: float | None = None) -> tuple[bool, str]:
        """Sit the robot down (``sit_time_s``), then power all servos down (``#<ch>P0`` for the 18
        channels in one line). They stay relaxed until ``enable()``."""
        if timeout is None:
            timeout = 2.0 + self.config.sit_time_s
        req: list[Any] = [threading.Event(), False, '']
        with self._cond:
            self._relax_req = req
            self._cond.notify_all()
        if not req[0].wait(timeout):
            return False, 'the serial thread did not answer'
        return req[1], req[2]

    def enable(self) -> tuple[bool, str]:
        """Power the servos again after a relax: the newest target received since goes out as the
        first move (without T: the board ignores it then)."""
        with self._cond:
            if self._state != 'connected':
                return False, f'not connected to the SSC-32 ({self._state})'
            if self._powered:
                return True, 'already powered'
            self._powered = True
            if any(map(math.isfinite, self._target)):
                self._sent_seq = self._target_seq - 1
            self._cond.notify_all()
        self._event('info', 'enabled: servos powered by the next target')
        return True, 'powered: the next target drives the servos'

    @property
    def power_state(self) -> str:
        """'disconnected' (no link to the board), 'relaxed' (servos off) or 'powered'."""
        with self._cond:
            if self._state != 'connected':
                return 'disconnected'
            return 'powered' if self._powered else 'relaxed'

    def status(self) -> dict:
        now = time.monotonic()
        with self._cond:
            s = self.stats
            recent = [t for t in s.send_times if now - t <= 2.0]
            window = min(2.0, now - s.connected_t) if s.connected_t > -math.inf else 2.0
            rate = len(recent) / window if window > 0.2 else 0.0
            return {
                'link': self._state, 'power': ('disconnected' if self._state != 'connected' else
                                               'powered' if self._powered else 'relaxed'),
                'port': self.config.port, 'baud': self.config.baud,
                'version': self._version, 'command_rate_hz': rate,
                'line_utilisation': (self._line_bytes(now) / (self.config.baud / p.BITS_PER_BYTE)),
                'groups_sent': s.groups, 'bytes_sent': s.bytes, 'rejected_messages': s.rejected,
                'clamped_targets': s.clamped, 'last_clamp': s.last_clamp,
                'last_clamp_age_s': now - s.last_clamp_t, 'speed_capped_groups': s.slowed,
                'errors': s.errors, 'last_error': s.last_error,
                'last_error_age_s': now - s.last_error_t, 'board_resets': s.board_resets,
                'last_reset_age_s': now - s.last_reset_t, 'readbacks': s.readbacks,
                'connects': s.connects, 'move_time_ms': self.config.move_time_ms,
                'readback_hz': self.config.readback_hz, 'error_hold_s': self.config.error_hold_s,
            }

    # ------------------------------------------------------------------ serial thread
    def _line_bytes(self, now: float) -> float:
        """Bytes per second written over the last 2 s (call with the lock held)."""
        return sum(n for t, n in self._byte_log if now - t <= 2.0) / 2.0

    def _event(self, level: str, message: str) -> None:
        if self.on_event is not None:
            try:
                self.on_event(level, message)
            except Exception:  # noqa: BLE001 - a logging hook must not kill the serial thread
                pass

    def _error(self, message: str) -> None:
        with self._cond:
            self.stats.errors += 1
            self.stats.last_error = message
            self.stats.last_error_t = time.monotonic()

    def _set_state(self, state: str) -> None:
        with self._cond:
            self._state = state

    def _run(self) -> None:
        backoff = self.config.reconnect_min_s
        last_failure = ''
        while True:
            with self._cond:
                if self._stopping:
                    break
            if not self._link.is_open:
                self._set_state('connecting')
                try:
                    version = self._link.open()
                except LinkError as exc:
                    msg = str(exc)
                    self._error(msg)
                    self._set_state('disconnected')
                    if msg != last_failure:
                        self._event('error', f'{msg}; retrying (back-off up to {self.config.reconnect_max_s} s)')
                        last_failure = msg
                    self._fail_relax('not connected to the SSC-32: ' + msg)
                    with self._cond:
                        if not self._stopping:
                            self._cond.wait(backoff)
                    backoff = min(backoff * 2, self.config.reconnect_max_s)
                    continue
                backoff = self.config.reconnect_min_s
                last_failure = ''
                self._on_connected(version)
            try:
                self._serve()
            except LinkError as exc:
                self._error(str(exc))
                self._link.close()
                self._set_state('disconnected')
                self._event('error', f'link lost: {exc}; reconnecting')
            except Exception as exc:  # noqa: BLE001 - the serial thread must survive a bug
                self._error(f'internal error: {exc!r}')
                self._link.close()
                self._set_state('disconnected')
                self._event('error', f'internal error in the serial thread: {exc!r}; reconnecting')
                time.sleep(self.config.reconnect_max_s)
        self._exit()

    def _on_connected(self, version: str) -> None:
        self._sent[:] = [0] * len(self._sent)   # board state unknown: first moves go without S/T
        self._readback_failures = 0
        self._next_readback = time.monotonic() + 0.1
        self._rb_pending = None
        self._rb_covered[:] = False
        self._rb_cursor = 0
        with self._cond:
            self._version = version
            self._state = 'connected'
            self.stats.connects += 1
            self.stats.connected_t = time.monotonic()
            self._sent_seq = (self._target_seq - 1 if any(map(math.isfinite, self._target))
                              else self._target_seq)
        self._event('info', f'connected to {version} on {self.config.port} at {self.config.baud} baud')

    def _fail_relax(self, message: str) -> None:
        with self._cond:
            req, self._relax_req = self._relax_req, None
        if req is not None:
            req[1], req[2] = False, message
            req[0].set()

    def _serve(self) -> None:
        """One pass: wait for work, then send the newest targets / relax / a read-back query."""
        cfg = self.config
        if self._link.vanished():           # checked on every pass, also when idle (<= 0.25 s)
            raise LinkError(f'{cfg.port} went away (unplugged, or the device was replaced)')
        now = time.monotonic()
        if self._rb_pending is not None:
            self._poll_reply(now)
        polling = 0.002 if self._rb_pending is not None else math.inf
        with self._cond:
            pending = self._target_seq != self._sent_seq and self._powered
            relax = self._relax_req is not None
            readback_due = (cfg.readback_hz > 0 and self._rb_pending is None
                            and now >= self._next_readback)
            if not (pending or relax or readback_due or self._stopping):
                timeout = min(0.25, polling)
                if cfg.readback_hz > 0:
                    timeout = min(timeout, max(0.0, self._next_readback - now))
                self._cond.wait(timeout)
                return
            if self._stopping:
                return
        # Never write (much) ahead of the line: wait until the previous bytes have (almost) left,
        # so that nothing stale waits in the OS buffers and the newest target goes next.
        free_at = self._link.line_free_at - cfg.write_lead_s
        if cfg.max_rate_hz > 0 and pending and not relax:
            free_at = max(free_at, self._last_group_t + 1.0 / cfg.max_rate_hz)
        if free_at > now:
            with self._cond:
                if not self._stopping:
                    self._cond.wait(min(free_at - now, polling))
            return
        # A read-back overdue by 100 ms goes first, so that streaming cannot starve it.
        overdue = readback_due and now - self._next_readback > 0.1
        if relax:
            self._do_relax()
        elif pending and not overdue:
            self._send_targets()
        elif readback_due:
            self._start_query()

    def _send_targets(self) -> None:
        with self._cond:
            target = list(self._target)
            seq = self._target_seq
            move_time = self.config.move_time_ms
        # Eq. B1 of each joint with a target (clamped: never 0, the calibration's pulses are >= 500)
        pulses = [j.to_pulse(a) if math.isfinite(a) else 0 for j, a in zip(self._joints, target)]
        fresh, moving = self._changed(pulses)
        if fresh or moving:
            start = max(time.monotonic(), self._link.line_free_at)   # when the board gets the line
            board = [self._board_pulse(i, start) for i in moving]
            t_ms = self._group_time(pulses, moving, board, move_time)
            data = b''
            for group, t in ((fresh, None), (moving, t_ms or None)):
                if group:
                    data += p.group_move([(self.cal.channels[i], pulses[i]) for i in group], time_ms=t)
            self._link.write(data)
            self._track_moves(pulses, fresh, moving, board, start, t_ms)
            for i in fresh + moving:
                self._sent[i] = pulses[i]
            now = time.monotonic()
            self._last_group_t = now
            with self._cond:
                self.stats.groups += 1
                self.stats.bytes += len(data)
                self.stats.send_times.append(now)
                self._byte_log.append((now, len(data)))
        with self._cond:
            self._sent_seq = seq
        self._report_command()

    def _changed(self, pulses: list[int]) -> tuple[list[int], list[int]]:
        """The joints whose pulse (0 = no target) differs from the one sent, in channel order:
        those powered from off (no S/T, ssc32.md §2.3) and those moving."""
        fresh: list[int] = []
        moving: list[int] = []
        for i in self._by_channel:
            pw, sent = pulses[i], self._sent[i]
            if pw and pw != sent:
                (moving if sent else fresh).append(i)
        return fresh, moving

    def _board_pulse(self, i: int, now: float) -> float:
        """Where the board's pulse of servo ``i`` is at ``now`` (its linear T interpolation)."""
        dur = self._move_dur[i]
        u = min(max((now - self._move_t0[i]) / dur, 0.0), 1.0) if dur > 0 else 1.0
        return self._move_from[i] + (self._move_to[i] - self._move_from[i]) * u

    def _group_time(self, pulses: list[int], moving: list[int], board: list[float], move_time: int) -> int:
        """T (ms) of a group: move_time_ms, or longer if a servo would exceed max_joint_speed
        from where the board's pulse is when the group arrives (``board``: _board_pulse then, of
        each of ``moving``); 0 = no T (a jump within a frame)."""
        if not moving:
            return move_time
        speed = self.config.max_joint_speed
        need_s = max(abs(pulses[i] - b) / (speed * self._us_per_rad[i])        # cap: us/s per servo
                     for i, b in zip(moving, board))
        if move_time == 0 and need_s <= p.FRAME_S:
            return 0                                    # within one frame: the jump is slow enough
        t = max(move_time, math.ceil(need_s * 1000.0))
        if t > move_time:
            with self._cond:
                self.stats.slowed += 1
        return min(t, p.MAX_TIME_MS)

    def _track_moves(self, pulses: list[int], fresh: list[int], moving: list[int], board: list[float],
                     start: float, t_ms: int) -> None:
        """The board's interpolation of the group sent at ``start`` (``board``: where each of
        ``moving`` was then)."""
        for i in fresh:                                 # a fresh servo's pulse jumps (no T)
            self._move_from[i] = self._move_to[i] = float(pulses[i])
            self._move_t0[i] = start
            self._move_dur[i] = 0.0
        for i, b in zip(moving, board):
            self._move_from[i] = b
            self._move_to[i] = float(pulses[i])
            self._move_t0[i] = start
            self._move_dur[i] = t_ms / 1000.0

    def _report_command(self) -> None:
        if self.on_command is None:
            return
        driven, names = self._driven()
        angles = [self._joints[i].to_angle(self._sent[i]) for i in driven]
        try:
            self.on_command(list(names), angles)
        except Exception as exc:  # noqa: BLE001
            self._event('warn', f'publishing joint_states failed: {exc}')

    def _driven(self) -> tuple[list[int], tuple[str, ...]]:
        """The indices and names of the servos driven (pulse sent, not off); the same as last
        time unless a servo was powered or switched off since."""
        driven = [i for i, pw in enumerate(self._sent) if pw]
        if driven != self._reported[0]:
            self._reported = (driven, tuple(self.cal.names[i] for i in driven))
        return self._reported

    def _do_relax(self) -> None:
        with self._cond:
            req, self._relax_req = self._relax_req, None
        assert req is not None                          # called only with a relax pending
        try:
            sat = self._sit_down()
            self._power_off()
        except LinkError as exc:
            req[1], req[2] = False, f'relax failed: {exc}'
            req[0].set()
            raise
        req[1], req[2] = True, (f'sat down and powered down {len(self._channels)} servos' if sat else
                                f'powered down {len(self._channels)} servos')
        req[0].set()
        self._event('info', 'relaxed: ' + ('sat down, ' if sat else '') + 'all servos powered down; '
                    'call enable to power them again')

    def _sit_down(self) -> bool:
        """Lower the body onto the ground before the servos go limp: the feet (forward kinematics of
        the pulses sent) straight down to ``resting_height`` below base_link in steps of one
        frame, each speed-capped like any move, stopping at the last reachable pose. False if there
        is nothing to lower (a servo off, or the body already down)."""
        from ..kinematics import foot_positions, inverse_kinematics
        if 0 in self._sent or self.config.sit_time_s <= 0:
            return False
        angles = np.array([j.to_angle(pw) for j, pw in zip(self._joints, self._sent)]).reshape(6, 3)
        feet = foot_positions(angles)
        z0, z1 = feet[:, 2].copy(), -abs(self.config.resting_height)
        if np.all(z0 >= z1 - 1e-3):
            return False
        steps = max(1, int(round(self.config.sit_time_s / p.FRAME_S)))
        for k in range(1, steps + 1):
            w = 0.5 - 0.5 * math.cos(math.pi * k / steps)
            trial = feet.copy()
            trial[:, 2] = np.where(z0 < z1, z0 + (z1 - z0) * w, z0)
            ik = inverse_kinematics(trial)
            if not np.all(ik.reachable):
                break
            with self._cond:
                if self._stopping and self._exit_action != 'relax':
                    break
            self._write_pose(ik.angles.ravel())
            time.sleep(max(0.0, self._link.line_free_at - time.monotonic()) + p.FRAME_S)
        return True

    def _write_pose(self, angles: np.ndarray) -> None:
        """One speed-capped group of every servo (the relax's sit-down)."""
        pulses = [j.to_pulse(a) for j, a in zip(self._joints, angles)]
        changed = [i for i in self._by_channel if pulses[i] != self._sent[i]]
        if not changed:
            return
        start = max(time.monotonic(), self._link.line_free_at)
        board = [self._board_pulse(i, start) for i in changed]
        t_ms = self._group_time(pulses, changed, board, max(self.config.move_time_ms, 20))
        self._link.write(p.group_move([(self.cal.channels[i], pulses[i]) for i in changed],
                                      time_ms=t_ms or None))
        self._track_moves(pulses, [], changed, board, start, t_ms)
        for i in changed:
            self._sent[i] = pulses[i]
        self._report_command()

    def _power_off(self) -> None:
        self._link.write(p.power_off(sorted(self._channels.tolist())))
        self._sent[:] = [0] * len(self._sent)
        with self._cond:
            self._powered = False
            self._target[:] = [math.nan] * len(self._target)   # only targets received after the relax go out on enable
            self._sent_seq = self._target_seq
        self._report_command()

    # ---- read-back: QP queries of a few channels, the reply collected while commands go on
    def _start_query(self, idx: np.ndarray | None = None, confirm: bool = False) -> None:
        cfg = self.config
        n = len(self._channels)
        if idx is None:
            k = max(1, min(cfg.readback_chunk, n))
            idx = np.arange(self._rb_cursor, min(self._rb_cursor + k, n))
            self._rb_cursor = int(idx[-1] + 1) % n
            interval = 1.0 / (cfg.readback_hz * math.ceil(n / k))
            now = time.monotonic()
            self._next_readback = max(self._next_readback + interval, now + 0.5 * interval)
        cmd = p.query_pulse_widths(self._channels[idx].tolist())
        self._link.send_query(cmd)
        deadline = self._link.line_free_at + p.reply_time(len(idx), self._link.baud) + 0.2
        self._rb_pending = _Query(idx, np.array([self._sent[i] != 0 for i in idx]), deadline, confirm)

    def _poll_reply(self, now: float) -> None:
        q = self._rb_pending
        assert q is not None                            # called only with a query pending
        q.buf += self._link.read_available()
        if len(q.buf) >= len(q.idx):
            self._rb_pending = None
            self._handle_reply(q, bytes(q.buf[:len(q.idx)]))
        elif now > q.deadline:
            self._rb_pending = None
            self._readback_problem(f'QP read-back: {len(q.buf)} of {len(q.idx)} bytes'
                                   + (' (no reply)' if not q.buf else ''))

    def _readback_problem(self, message: str) -> None:
        self._error(message)
        self._readback_failures += 1
        self._event('warn', message)
        if self._readback_failures >= 3:
            raise LinkError(f'{message}, {self._readback_failures} times in a row')

    def _handle_reply(self, q: '_Query', reply: bytes) -> None:
        if not all(p.plausible_qp_byte(b) for b in reply):
            self._readback_problem(f'QP read-back: garbage from the board {reply!r}')
            return
        self._readback_failures = 0
        widths = np.array(p.decode_pulse_widths(reply), dtype=float)
        # driven when queried and still driven now (no relax meanwhile), yet the board says off
        lost = q.driven & (widths == 0) & np.array([self._sent[i] != 0 for i in q.idx])
        if lost.any() and not q.confirm:
            self._start_query(q.idx[lost], confirm=True)     # a garbled byte is no reset: ask again
            return
        if lost.any():
            self._board_reset([self.cal.names[i] for i in q.idx[lost]])
            return
        if q.confirm:
            return
        self._rb_widths[q.idx] = widths
        self._rb_covered[q.idx] = True
        if self._rb_covered.all():
            self._rb_covered[:] = False
            with self._cond:
                self.stats.readbacks += 1
            if self.on_readback is not None:
                angles = [j.to_angle(w) for j, w in zip(self._joints, self._rb_widths)]
                try:
                    self.on_readback(list(self.cal.names), angles)
                except Exception as exc:  # noqa: BLE001
                    self._event('warn', f'publishing the read-back failed: {exc}')

    def _board_reset(self, names: list[str]) -> None:
        """QP reads 0 on servos we drive: the board reset (brown-out, ssc32.md §2.8)."""
        with self._cond:
            self.stats.board_resets += 1
            self.stats.last_reset_t = time.monotonic()
            self._sent_seq = self._target_seq - 1      # re-send the whole pose ...
        self._sent[:] = [0] * len(self._sent)          # ... without S/T (all servos "fresh")
        self._rb_covered[:] = False
        self._event('warn', f'board reset detected (QP reads 0 on driven {", ".join(names[:3])}'
                    f'{"..." if len(names) > 3 else ""}): re-sending the pose without S/T')

    def _exit(self) -> None:
        self._fail_relax('the driver is shutting down')
        if self._link.is_open and self._exit_action == 'relax':
            try:
                if self._powered:
                    self._sit_down()
                self._power_off()
                # let the line carry the bytes before the port closes
                time.sleep(max(0.0, self._link.line_free_at - time.monotonic()) + 0.005)
                self._event('info', 'on exit: servos powered down')
            except LinkError as exc:
                self._event('error', f'on exit: could not power the servos down: {exc}')
        self._link.close()
        self._set_state('stopped')


class SourceMonitor:
    """How many publishers are streaming into one topic, from the messages themselves.

    A DDS publisher numbers its messages 1, 2, 3, ...; two publishers interleaved give a sequence
    that steps back. Each message extends the stream whose last number is the largest below its
    own, or starts a new stream; a stream heard of for ``window`` s is active. (The graph's
    publisher count cannot serve: a SIGKILLed publisher stays in it for many seconds.)"""

    def __init__(self, window: float = 1.0):
        self.window = window
        self._streams: list[list[float]] = []        # [last sequence number, last time]

    def feed(self, seq: int | None, now: float) -> int:
        """Count a message; returns the number of active streams."""
        self._expire(now)
        if seq is None or seq <= 0:                  # no sequence number: cannot tell
            return max(1, len(self._streams))
        below = [s for s in self._streams if s[0] < seq]
        if below:
            best = max(below, key=lambda s: s[0])
            best[0], best[1] = seq, now
        else:
            self._streams.append([seq, now])
        return len(self._streams)

    def active(self, now: float) -> int:
        self._expire(now)
        return len(self._streams)

    def _expire(self, now: float) -> None:
        self._streams = [s for s in self._streams if now - s[1] <= self.window]
